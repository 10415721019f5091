//! The divergence guard around [`Simulation::step_frame`]: explicit mass-spring cloth blows up
//! when stiffness, mass and step do not fit (or a parameter changes behind the step planner's
//! back), so every frame is checkpointed, checked for NaN/Inf, energy growth and runaway
//! strain, and on a fault rolled back and redone with the step halved. The UI and the reports
//! read what happened from [`FrameStats`], [`Totals`] and [`Simulation::stability_message`].
//!
//! Checks, after a frame, against the state before it:
//! - **non-finite**: any position or velocity NaN or infinite;
//! - **energy growth**: kinetic energy of the free particles (neither pinned nor in contact
//!   this frame) after the frame above
//!   `ENERGY_FACTOR × (kinetic + elastic energy before) + ENERGY_FACTOR × W_g + floor`, where
//!   `W_g = M |g| (v_max T + |g| T²)` bounds the work gravity can do in the frame `T` (a damped
//!   cloth can only turn stored energy and gravity's work into motion; an unstable integrator
//!   multiplies it every step). Particles in contact are left out because the collision
//!   response may legitimately give them speed (cloth that starts inside the body is pushed out
//!   in one step), and the elastic energy after the frame of the springs touching them is
//!   allowed on top (the push-out stretches them, and they pull their free neighbours within
//!   the same frame); their energy is in the "before" of the next frame;
//! - **overstretch**: a stretch spring between two free particles (neither pinned nor in
//!   contact this frame; collision response may legitimately displace particles) longer than
//!   [`GuardConfig::max_strain`] × its rest length, where that ratio also exceeds what the whole
//!   cloth's weight could hold statically (`1 + M |g| / (k l_min)`, so that very soft cloth
//!   hanging under its weight is not a fault).
//!
//! Recovery: restore the checkpoint, double the substeps (halve the step), redo; up to
//! [`GuardConfig::max_halvings`] times. The smaller step is kept for
//! [`GuardConfig::relax_after_frames`] clean frames, then relaxed one halving at a time. If the
//! frame still fails at the smallest step, the last good state is restored and stepping stops
//! (every later frame is a no-op reporting the fault) until the parameters change or
//! [`Simulation::reset`].

use super::{ms_since, BodyCollider, FrameStats, Pipeline, StageCounters};
use crate::cloth::step::MAX_SUBSTEPS;
use crate::cloth::Cloth;
use crate::params::SimParams;
use serde::Serialize;
use std::time::Instant;

/// Why a frame was rejected.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Fault {
    /// A position or velocity became NaN or infinite.
    NonFinite,
    /// Kinetic energy rose beyond what stored energy and gravity can explain.
    EnergyGrowth {
        /// Kinetic energy before the frame, joules.
        before_j: f64,
        /// Kinetic energy of the free particles after the frame, joules.
        after_j: f64,
        /// The most the frame could legitimately reach, joules.
        allowed_j: f64,
    },
    /// A free stretch spring exceeded the strain limit.
    Overstretch {
        /// Largest length / rest length among free springs.
        ratio: f32,
        /// The limit it exceeded.
        limit: f32,
    },
}

impl std::fmt::Display for Fault {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match *self {
            Fault::NonFinite => write!(f, "NaN or infinite cloth state"),
            Fault::EnergyGrowth {
                before_j,
                after_j,
                allowed_j,
            } => write!(
                f,
                "kinetic energy jumped from {before_j:.3e} J to {after_j:.3e} J (at most {allowed_j:.3e} J is explicable)"
            ),
            Fault::Overstretch { ratio, limit } => write!(
                f,
                "a stretch spring reached {ratio:.1}x its rest length (limit {limit:.1}x)"
            ),
        }
    }
}

/// Thresholds of the guard.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GuardConfig {
    /// Checks and recovery on (true by default).
    pub enabled: bool,
    /// Most step halvings tried on one frame (each doubles the substeps).
    pub max_halvings: u32,
    /// Clean frames after which one halving is given back.
    pub relax_after_frames: u32,
    /// Strain limit (length / rest length) of free stretch springs.
    pub max_strain: f32,
}

impl Default for GuardConfig {
    fn default() -> Self {
        GuardConfig {
            enabled: true,
            max_halvings: 6,
            relax_after_frames: 60,
            max_strain: 3.0,
        }
    }
}

/// Factor on the energy a frame may end with (symplectic Euler's energy error is O(h), bounded;
/// an unstable mode grows by orders of magnitude within one frame).
const ENERGY_FACTOR: f64 = 2.0;

/// Guard state kept in the simulation.
#[derive(Debug, Clone, Default)]
pub struct GuardState {
    /// Thresholds.
    pub config: GuardConfig,
    /// Step halvings currently in effect.
    halvings: u32,
    /// Clean frames since the last fault.
    clean_frames: u32,
    /// Why stepping stopped, if it did.
    stopped: Option<Fault>,
    /// The most recent fault (recovered or not).
    last_fault: Option<Fault>,
    /// Simulated time of the most recent fault, seconds.
    last_fault_time_s: f64,
}

/// Energy and strain summary of a cloth state.
#[derive(Debug, Clone, Copy)]
struct Probe {
    kinetic_j: f64,
    /// Kinetic energy of the free particles (neither pinned nor in contact this frame).
    free_kinetic_j: f64,
    /// Elastic energy of the springs touching a particle in contact this frame.
    contact_elastic_j: f64,
    elastic_j: f64,
    max_speed: f64,
    mass_kg: f64,
    max_free_strain: f32,
    min_rest_m: f32,
}

fn probe(c: &Cloth, p: &SimParams) -> Probe {
    let free = |i: usize| {
        !c.pinned.get(i).copied().unwrap_or(false) && !c.in_contact.get(i).copied().unwrap_or(false)
    };
    let mut kinetic_j = 0.0;
    let mut free_kinetic_j = 0.0;
    let mut max_speed = 0.0f64;
    let mut mass_kg = 0.0;
    for (i, (v, m)) in c.vel.iter().zip(&c.mass).enumerate() {
        let s2 = v.length_squared() as f64;
        let e = 0.5 * *m as f64 * s2;
        kinetic_j += e;
        if free(i) {
            free_kinetic_j += e;
        }
        max_speed = max_speed.max(s2);
        mass_kg += *m as f64;
    }
    let touched = |i: u32| c.in_contact.get(i as usize).copied().unwrap_or(false);
    let mut elastic_j = 0.0;
    let mut contact_elastic_j = 0.0;
    c.for_each_spring_energy(p, |i, j, e| {
        elastic_j += e;
        if touched(i) || touched(j) {
            contact_elastic_j += e;
        }
    });
    let mut max_free_strain = 0.0f32;
    let mut min_rest_m = f32::INFINITY;
    for s in &c.stretch {
        if s.rest_m > 0.0 {
            min_rest_m = min_rest_m.min(s.rest_m);
            if free(s.i as usize) && free(s.j as usize) {
                let l = c.pos[s.i as usize].distance(c.pos[s.j as usize]);
                max_free_strain = max_free_strain.max(l / s.rest_m);
            }
        }
    }
    Probe {
        kinetic_j,
        free_kinetic_j,
        contact_elastic_j,
        elastic_j,
        max_speed: max_speed.sqrt(),
        mass_kg,
        max_free_strain,
        min_rest_m,
    }
}

/// The first fault of the frame that went from `before` to `after` (cloth `c`), if any.
fn check(c: &Cloth, p: &SimParams, cfg: &GuardConfig, before: &Probe) -> Option<Fault> {
    if c.has_nan() {
        return Some(Fault::NonFinite);
    }
    let after = probe(c, p);
    if !after.kinetic_j.is_finite() || !after.elastic_j.is_finite() {
        return Some(Fault::NonFinite);
    }
    let g = p.gravity_m_per_s2.abs() as f64;
    let t = p.frame_dt_s as f64;
    let gravity_work = before.mass_kg * g * (before.max_speed * t + g * t * t);
    // floor: the kinetic energy of the whole cloth at 1 cm/s, so a still cloth may start moving
    let floor = 0.5 * before.mass_kg * 1e-4;
    let allowed_j = ENERGY_FACTOR
        * (before.kinetic_j + before.elastic_j + gravity_work + after.contact_elastic_j)
        + floor;
    if after.free_kinetic_j > allowed_j {
        return Some(Fault::EnergyGrowth {
            before_j: before.kinetic_j,
            after_j: after.free_kinetic_j,
            allowed_j,
        });
    }
    let k = p.stretch_stiffness_n_per_m as f64;
    if k > 0.0 && after.min_rest_m.is_finite() {
        let hanging = 1.0 + before.mass_kg * g / (k * after.min_rest_m as f64);
        let limit = (cfg.max_strain as f64).max(hanging) as f32;
        if after.max_free_strain > limit && after.max_free_strain > before.max_free_strain {
            return Some(Fault::Overstretch {
                ratio: after.max_free_strain,
                limit,
            });
        }
    }
    None
}

impl Pipeline {
    /// One frame (`frame_dt_s`) of the stages against `body`, under the divergence guard
    /// (module docs): the whole [`super::SimState`] is checkpointed, and on a numerical fault
    /// restored and the frame redone with the step halved. `on_step` sees the cloth after each
    /// integrate stage (the benchmark records query sets there). Never leaves NaN in the cloth.
    pub fn step_frame(
        &mut self,
        params: &SimParams,
        body: &dyn BodyCollider,
        on_step: &mut dyn FnMut(&Cloth),
    ) -> FrameStats {
        if self.plan_dirty {
            // new parameters (or a reset): the planner starts over, so does the guard
            self.guard.halvings = 0;
            self.guard.clean_frames = 0;
            self.guard.stopped = None;
        }
        if self.at_rest(params) {
            return self.rest_frame(params);
        }
        self.replan(params);
        if let Some(fault) = self.guard.stopped {
            return FrameStats {
                dt_s: self.plan.dt_s,
                halvings: self.guard.halvings,
                fault: Some(fault),
                stopped: true,
                ..Default::default()
            };
        }
        if !self.guard.config.enabled {
            return self.run_stages(params, body, 0, on_step);
        }
        let t = Instant::now();
        let checkpoint = self.state.clone();
        let before = probe(&self.state.cloth, params);
        let mut guard_ms = ms_since(t);
        let mut recoveries = 0u32;
        let mut rolled_back_ms = 0.0;
        loop {
            let h = self.guard.halvings;
            let mut fs = self.run_stages(params, body, h, on_step);
            let t = Instant::now();
            let fault = check(&self.state.cloth, params, &self.guard.config, &before);
            guard_ms += ms_since(t);
            let Some(fault) = fault else {
                fs.recoveries = recoveries;
                fs.halvings = h;
                fs.fault = if recoveries > 0 {
                    self.guard.last_fault
                } else {
                    None
                };
                fs.stages.guard_ms = guard_ms;
                fs.stages.rolled_back_ms = rolled_back_ms;
                let totals = &mut self.state.totals;
                totals.stages.guard_ms += guard_ms;
                totals.stages.rolled_back_ms += rolled_back_ms;
                totals.recoveries += recoveries as u64;
                totals.max_halvings = totals.max_halvings.max(h);
                totals.last_fault = self.guard.last_fault;
                if recoveries == 0 && h > 0 {
                    self.guard.clean_frames += 1;
                    if self.guard.clean_frames >= self.guard.config.relax_after_frames {
                        self.guard.halvings -= 1;
                        self.guard.clean_frames = 0;
                    }
                }
                return fs;
            };
            // roll back everything the frame changed
            rolled_back_ms += fs.stages.accepted_ms();
            let t = Instant::now();
            self.state = checkpoint.clone();
            guard_ms += ms_since(t);
            let time0 = self.state.time_s;
            self.guard.last_fault = Some(fault);
            self.guard.last_fault_time_s = time0;
            self.guard.clean_frames = 0;
            if h >= self.guard.config.max_halvings || fs.substeps >= MAX_SUBSTEPS {
                self.guard.stopped = Some(fault);
                let totals = &mut self.state.totals;
                totals.recoveries += recoveries as u64;
                totals.last_fault = Some(fault);
                totals.stopped = true;
                totals.stages.rolled_back_ms += rolled_back_ms;
                totals.stages.guard_ms += guard_ms;
                return FrameStats {
                    dt_s: self.plan.dt_s,
                    halvings: h,
                    recoveries,
                    fault: Some(fault),
                    stopped: true,
                    stages: StageCounters {
                        rolled_back_ms,
                        guard_ms,
                        ..Default::default()
                    },
                    ..Default::default()
                };
            }
            self.guard.halvings = h + 1;
            recoveries += 1;
        }
    }

    /// Guard thresholds (tests and tools may tighten or disable them).
    pub fn guard_config_mut(&mut self) -> &mut GuardConfig {
        &mut self.guard.config
    }

    /// Step halvings the guard currently applies on top of the planned step.
    pub fn guard_halvings(&self) -> u32 {
        self.guard.halvings
    }

    /// Why stepping stopped, if the guard gave up (cleared by new parameters or a reset).
    pub fn guard_stopped(&self) -> Option<Fault> {
        self.guard.stopped
    }

    /// A one-line message for the UI about the guard's state: `None` while nothing happened
    /// since the start; otherwise what the last fault was and what was done about it.
    pub fn stability_message(&self) -> Option<String> {
        if let Some(f) = self.guard.stopped {
            return Some(format!(
                "simulation stopped at t = {:.2} s: {f}, even with the step halved {} times; change the parameters or reset",
                self.guard.last_fault_time_s, self.guard.halvings
            ));
        }
        let f = self.guard.last_fault?;
        Some(if self.guard.halvings > 0 {
            format!(
                "unstable step at t = {:.2} s ({f}): rolled back, now using {}x substeps",
                self.guard.last_fault_time_s,
                1u32 << self.guard.halvings
            )
        } else {
            format!(
                "recovered from an unstable step at t = {:.2} s ({f}); back to the planned step",
                self.guard.last_fault_time_s
            )
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bake::bake_cpu;
    use crate::body::shapes::uv_sphere;
    use crate::cloth::sheet::sheet_cloth;
    use crate::sim::Simulation;
    use glam::Vec3;

    /// Explicit Euler: the integrator with a stability bound to break (the guard covers PD
    /// too, through the same checks; `tests/pd.rs`).
    fn scene(particles: usize) -> (Simulation, SimParams) {
        let body = uv_sphere(Vec3::new(0.0, 1.0, 0.0), 0.3, 32, 64);
        let p = SimParams {
            map_size: 128,
            integrator: crate::params::Integrator::ExplicitEuler,
            ..SimParams::default()
        };
        let maps = bake_cpu(&body, p.epsilon_m, p.map_size).expect("bake");
        let cloth = sheet_cloth(&body.aabb(), particles, &p);
        (Simulation::new(cloth, maps, p.clone()), p)
    }

    /// Masses cut by 400x behind the planner's back: the planned step is 20x over the
    /// stability bound, which explodes without the guard.
    fn sabotage(sim: &mut Simulation) {
        sim.cloth.mass.iter_mut().for_each(|m| *m /= 400.0);
    }

    #[test]
    fn without_the_guard_the_sabotaged_step_diverges() {
        let (mut sim, _) = scene(400);
        sim.guard_config_mut().enabled = false;
        sabotage(&mut sim);
        let mut blew_up = false;
        for _ in 0..60 {
            sim.step_frame();
            if sim.cloth.has_nan() || sim.cloth.max_speed() > 1e3 {
                blew_up = true;
                break;
            }
        }
        assert!(blew_up, "the test setup must be unstable without the guard");
    }

    #[test]
    fn unstable_step_is_caught_rolled_back_and_recovered() {
        let (mut sim, _) = scene(400);
        sabotage(&mut sim);
        let mut recoveries = 0;
        for f in 0..120 {
            let fs = sim.step_frame();
            assert!(!sim.cloth.has_nan(), "NaN reached cloth.pos at frame {f}");
            assert!(!fs.stopped, "gave up at frame {f}: {:?}", fs.fault);
            recoveries += fs.recoveries;
            assert!(
                sim.cloth.max_speed() < 50.0,
                "speed {} at frame {f}",
                sim.cloth.max_speed()
            );
        }
        assert!(recoveries > 0);
        assert_eq!(sim.totals.recoveries, recoveries as u64);
        assert!(sim.totals.max_halvings >= 3, "{}", sim.totals.max_halvings);
        assert!(sim.totals.last_fault.is_some());
        assert_eq!(sim.totals.frames, 120);
        assert!(sim.stability_message().is_some());
        // the cloth still fell onto the sphere (it was simulated, not frozen)
        assert!(sim.cloth.pos.iter().any(|q| q.y < 1.25));
    }

    #[test]
    fn hopeless_step_stops_with_the_last_good_state_and_reason() {
        let (mut sim, _) = scene(100);
        sim.guard_config_mut().max_halvings = 1;
        sim.cloth.mass.iter_mut().for_each(|m| *m /= 1e6);
        // a small deterministic shake so the unstable modes start at once
        for (i, v) in sim.cloth.vel.iter_mut().enumerate() {
            *v = Vec3::new(0.0, if i % 2 == 0 { 0.01 } else { -0.01 }, 0.0);
        }
        for _ in 0..10 {
            sim.step_frame();
        }
        assert!(!sim.cloth.has_nan());
        let stopped = sim.guard_stopped().expect("must stop");
        // a million times lighter cloth overflows to infinity within the first attempted frame
        assert_eq!(stopped, Fault::NonFinite, "{stopped:?}");
        assert_eq!(sim.totals.last_fault, Some(stopped));
        let before = sim.cloth.pos.clone();
        let fs = sim.step_frame();
        assert!(fs.stopped && fs.substeps == 0);
        assert_eq!(before, sim.cloth.pos, "a stopped simulation must not move");
        assert!(sim.totals.stopped);
        let msg = sim.stability_message().expect("message");
        assert!(msg.contains("stopped"), "{msg}");
        // a reset clears the stop
        sim.reset();
        let fs = sim.step_frame();
        assert!(!fs.stopped);
    }

    /// The guard covers Projective Dynamics through the same checks: one step of two iterations
    /// of a very stiff sheet (100 kN/m, the range's top) at a 0.099 s frame (six times the
    /// default) leaves springs past the overstretch limit, and the frame is redone in halved
    /// steps instead. (At 20 kN/m it tripped with Chebyshev's ρ at 0.9, not at 0.8.)
    #[test]
    fn projective_dynamics_frames_are_guarded_too() {
        let body = uv_sphere(Vec3::new(0.0, 1.0, 0.0), 0.3, 32, 64);
        let p = SimParams {
            map_size: 128,
            integrator: crate::params::Integrator::Pd,
            pd_substeps: 1,
            pd_iterations: 2,
            frame_dt_s: 0.099,
            stretch_stiffness_n_per_m: 100000.0,
            ..SimParams::default()
        };
        let maps = bake_cpu(&body, p.epsilon_m, p.map_size).expect("bake");
        // PD's stiffness bound (`pd::stiffness_steps`) plans its steps from the masses the
        // cloth is planned with: planned 10⁵ times heavier, it allows one 0.1 s step a frame
        // for 100 kN/m springs; the masses are then cut back behind the planner's back
        const HEAVY: f32 = 1e5;
        let heavy = SimParams {
            density_kg_per_m2: p.density_kg_per_m2 * HEAVY,
            ..p.clone()
        };
        let cloth = sheet_cloth(&body.aabb(), 900, &heavy);
        let mut sim = Simulation::new(cloth, maps, p);
        sim.plan(); // planned now, from the heavy cloth
        sim.cloth.mass.iter_mut().for_each(|m| *m /= HEAVY);
        for _ in 0..40 {
            sim.step_frame();
        }
        assert!(!sim.cloth.has_nan());
        assert!(sim.totals.recoveries > 0, "the guard never tripped");
        assert!(sim.totals.max_halvings >= 1);
        assert!(
            matches!(sim.totals.last_fault, Some(Fault::Overstretch { .. })),
            "{:?}",
            sim.totals.last_fault
        );
        assert!(!sim.totals.stopped);
    }

    #[test]
    fn a_stable_drape_never_trips_the_guard() {
        let (mut sim, _) = scene(400);
        for _ in 0..120 {
            let fs = sim.step_frame();
            assert_eq!(fs.recoveries, 0, "{:?}", fs.fault);
        }
        assert_eq!(sim.totals.recoveries, 0);
        assert!(sim.stability_message().is_none());
    }

    #[test]
    fn a_rollback_restores_the_sleep_state_too() {
        let (mut sim, _) = scene(400);
        let mut frames = 0;
        while sim.sleeping_particles() == 0 && frames < 600 {
            sim.step_frame();
            frames += 1;
        }
        let asleep = sim.sleeping_particles();
        assert!(asleep > 0, "nothing fell asleep in {frames} frames");
        assert!(
            asleep < sim.cloth.len(),
            "everything asleep: nothing to diverge"
        );
        // sabotage the awake particles so the next frame diverges; the sleepers stay asleep
        let before = sim.state.clone();
        sim.guard_config_mut().max_halvings = 0;
        sim.cloth.mass.iter_mut().for_each(|m| *m /= 1e6);
        for (i, v) in sim.cloth.vel.iter_mut().enumerate() {
            *v = Vec3::new(0.0, if i % 2 == 0 { 0.01 } else { -0.01 }, 0.0);
        }
        let checkpoint = sim.state.clone();
        let fs = sim.step_frame();
        assert!(fs.stopped, "the sabotaged frame must fail: {fs:?}");
        assert_eq!(sim.state.sleep.asleep, checkpoint.sleep.asleep);
        assert_eq!(sim.state.sleep.sleeping, checkpoint.sleep.sleeping);
        assert_eq!(sim.cloth.pos, checkpoint.cloth.pos);
        assert_eq!(sim.time_s, checkpoint.time_s);
        assert_eq!(sim.totals.frames, before.totals.frames);
        assert!(fs.stages.rolled_back_ms > 0.0);
        assert_eq!(sim.totals.collision_ms, before.totals.collision_ms);
    }
}
