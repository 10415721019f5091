//! The simulation loop: integrate the cloth, then collide every particle against the body maps,
//! once per integration step; keeps per-stage timers for the UI and the reports.

use crate::cloth::sleep::SleepState;
use crate::cloth::{step, Cloth, StepPlan};
use crate::collide::{collide_particles, BodyMaps, CollisionStats, ContactParams, ParticleView};
use crate::params::SimParams;
use glam::Vec3;
use std::time::Instant;

pub mod guard;
pub use guard::{Fault, GuardConfig};

/// What one frame did and cost.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct FrameStats {
    /// Integration steps taken this frame.
    pub substeps: u32,
    /// Integration step, seconds.
    pub dt_s: f32,
    /// Collision detection + response time this frame, milliseconds.
    pub collision_ms: f64,
    /// Cloth forces + integration time this frame, milliseconds.
    pub cloth_ms: f64,
    /// Particle collisions resolved this frame (summed over steps).
    pub contacts: usize,
    /// Of those, resolved by the ±z fallback.
    pub degenerate: usize,
    /// Particles in contact at the end of the frame.
    pub particles_in_contact: usize,
    /// Seam pairs welded this frame.
    pub welded: usize,
    /// Divergence guard: times this frame was rolled back and redone with a halved step.
    pub recoveries: u32,
    /// Divergence guard: step halvings in effect (substeps = planned × 2^halvings).
    pub halvings: u32,
    /// Divergence guard: the fault this frame recovered from (or stopped on).
    pub fault: Option<Fault>,
    /// Divergence guard: stepping has stopped (the fault persisted at the smallest step).
    pub stopped: bool,
    /// Particles asleep at the end of the frame (`SimParams::sleep_speed_m_per_s`).
    pub asleep: usize,
}

/// Running totals over all frames.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Totals {
    /// Frames simulated.
    pub frames: u64,
    /// Integration steps simulated.
    pub steps: u64,
    /// Summed collision time, milliseconds.
    pub collision_ms: f64,
    /// Summed cloth time, milliseconds.
    pub cloth_ms: f64,
    /// Summed contacts.
    pub contacts: u64,
    /// Summed contacts resolved by the ±z fallback.
    pub degenerate: u64,
    /// Divergence guard: frames rolled back and redone with a halved step.
    pub recoveries: u64,
    /// Divergence guard: most step halvings a frame needed.
    pub max_halvings: u32,
    /// Divergence guard: the most recent fault.
    pub last_fault: Option<Fault>,
    /// Divergence guard: stepping stopped on a fault that halving did not cure.
    pub stopped: bool,
}

/// Seam welding hook: called once per frame, returns how many pairs it welded.
pub type WeldFn = fn(&mut Cloth, &SimParams) -> usize;

/// A cloth colliding with one baked body.
pub struct Simulation {
    /// Parameters (validated; the UI writes them through [`Simulation::set_params`]).
    params: SimParams,
    /// The body maps the collision reads.
    maps: BodyMaps,
    /// The cloth being simulated.
    pub cloth: Cloth,
    /// The cloth as it started, for [`Simulation::reset`].
    initial: Cloth,
    plan: StepPlan,
    plan_dirty: bool,
    /// Simulated time since the start, seconds.
    pub time_s: f64,
    /// Totals since the start.
    pub totals: Totals,
    /// Optional welding of close seam pairs (set by garment loading).
    pub weld: Option<WeldFn>,
    /// XPBD constraints, built on the first XPBD frame and whenever the topology changes.
    xpbd: Option<crate::cloth::xpbd::XpbdSolver>,
    /// Divergence guard state ([`guard`]).
    guard: guard::GuardState,
    /// Which particles sleep (see `cloth::sleep`).
    sleep: SleepState,
}

impl Simulation {
    /// New simulation; `params` are clamped into their valid ranges.
    pub fn new(cloth: Cloth, maps: BodyMaps, params: SimParams) -> Simulation {
        let params = params.clamped();
        let plan = step::stable_step(&cloth, &params);
        Simulation {
            initial: cloth.clone(),
            cloth,
            maps,
            params,
            plan,
            plan_dirty: false,
            time_s: 0.0,
            totals: Totals::default(),
            weld: None,
            xpbd: None,
            guard: guard::GuardState::default(),
            sleep: SleepState::default(),
        }
    }

    /// Current parameters.
    pub fn params(&self) -> &SimParams {
        &self.params
    }

    /// Replaces the parameters (clamped); the step is re-planned on the next frame. The maps are
    /// not re-baked here: the caller re-bakes when ε or the map size change and calls
    /// [`Simulation::set_maps`].
    pub fn set_params(&mut self, params: SimParams) {
        let params = params.clamped();
        if params != self.params {
            self.params = params;
            self.plan_dirty = true;
            self.sleep.wake_all();
        }
    }

    /// The body maps in use.
    pub fn maps(&self) -> &BodyMaps {
        &self.maps
    }

    /// Swaps in freshly baked maps.
    pub fn set_maps(&mut self, maps: BodyMaps) {
        self.maps = maps;
        self.sleep.wake_all();
    }

    /// True when sleeping is on and every particle sleeps: the cloth is at rest and
    /// [`Simulation::step_frame`] only advances the clock.
    pub fn at_rest(&self) -> bool {
        self.params.sleep_speed_m_per_s > 0.0
            && self.sleep.all_asleep()
            && self.cloth.pin_until_s.iter().all(|&t| t <= 0.0)
    }

    /// Particles asleep now.
    pub fn sleeping_particles(&self) -> usize {
        self.sleep.sleeping
    }

    /// The current step plan (step size, substeps).
    pub fn plan(&mut self) -> &StepPlan {
        self.replan();
        &self.plan
    }

    fn replan(&mut self) {
        if self.plan_dirty
            || self.plan.stretch_c.len() != self.cloth.stretch.len()
            || self.plan.bend_c.len() != self.cloth.bend.len()
        {
            self.plan = step::stable_step(&self.cloth, &self.params);
            self.plan_dirty = false;
        }
    }

    /// Back to the starting cloth; time and totals restart.
    pub fn reset(&mut self) {
        self.cloth = self.initial.clone();
        self.time_s = 0.0;
        self.totals = Totals::default();
        self.plan_dirty = true;
        self.sleep.wake_all();
    }

    /// The frame of a cloth at rest: it stays so until something changes (parameters, maps,
    /// reset), so only the clock advances.
    fn rest_frame(&mut self) -> FrameStats {
        self.time_s += self.params.frame_dt_s as f64;
        self.totals.frames += 1;
        FrameStats {
            dt_s: self.plan.dt_s,
            particles_in_contact: self.cloth.in_contact.iter().filter(|&&c| c).count(),
            asleep: self.sleep.sleeping,
            ..Default::default()
        }
    }

    /// One frame without the divergence guard: substeps of forces, Eq. (1), collision, Eq. (5)
    /// (or the XPBD frame, by `params.integrator`). [`Simulation::step_frame`] (in [`guard`])
    /// wraps it.
    fn step_frame_unguarded(&mut self) -> FrameStats {
        if self.params.integrator == crate::params::Integrator::Xpbd {
            return self.step_frame_xpbd();
        }
        self.replan();
        let p = &self.params;
        let mut fs = FrameStats {
            substeps: self.plan.substeps,
            dt_s: self.plan.dt_s,
            ..Default::default()
        };
        let sleeping = p.sleep_speed_m_per_s > 0.0;
        if !self.cloth.pin_until_s.is_empty() && self.cloth.release_pins(self.time_s) > 0 {
            self.sleep.wake_all();
        }
        // sleeping particles keep their contact flag; they are neither moved nor collided
        let mut skip = Vec::new();
        if sleeping {
            self.sleep.begin_frame(&self.cloth);
            let (c, a) = (&mut self.cloth, &self.sleep.asleep);
            c.in_contact.iter_mut().zip(a).for_each(|(f, &s)| *f &= s);
            skip = c.pinned.iter().zip(a).map(|(&p, &s)| p || s).collect();
        } else {
            self.cloth.in_contact.iter_mut().for_each(|c| *c = false);
        }
        let asleep = sleeping.then_some(&self.sleep.asleep[..]);
        let mut t = self.time_s;
        for k in 0..self.plan.substeps {
            let ease = if p.gravity_ease_s > 0.0 {
                (t / p.gravity_ease_s as f64).min(1.0) as f32
            } else {
                1.0
            };
            let t0 = Instant::now();
            let last = k + 1 == self.plan.substeps;
            step::advance(&mut self.cloth, p, &self.plan, ease, asleep, last);
            let t1 = Instant::now();
            let c = &mut self.cloth;
            let CollisionStats {
                contacts,
                degenerate,
            } = collide_particles(
                &self.maps,
                &ContactParams::from(p),
                ParticleView {
                    prev: &c.prev,
                    pos: &mut c.pos,
                    vel: &mut c.vel,
                    pinned: if sleeping { &skip } else { &c.pinned },
                    in_contact: &mut c.in_contact,
                },
            );
            let t2 = Instant::now();
            fs.cloth_ms += (t1 - t0).as_secs_f64() * 1e3;
            fs.collision_ms += (t2 - t1).as_secs_f64() * 1e3;
            fs.contacts += contacts;
            fs.degenerate += degenerate;
            t += self.plan.dt_s as f64;
        }
        if sleeping {
            let p = &self.params;
            self.sleep.end_frame(
                &mut self.cloth,
                &self.plan.layout,
                p.sleep_speed_m_per_s,
                p.frame_dt_s,
                p.gravity_m_per_s2,
            );
            fs.asleep = self.sleep.sleeping;
        }
        if let Some(weld) = self.weld {
            fs.welded = weld(&mut self.cloth, &self.params);
            if fs.welded > 0 {
                self.plan_dirty = true;
                self.sleep.wake_all();
            }
        }
        fs.particles_in_contact = self.cloth.in_contact.iter().filter(|&&c| c).count();
        self.time_s = t;
        self.totals.frames += 1;
        self.totals.steps += fs.substeps as u64;
        self.totals.collision_ms += fs.collision_ms;
        self.totals.cloth_ms += fs.cloth_ms;
        self.totals.contacts += fs.contacts as u64;
        self.totals.degenerate += fs.degenerate as u64;
        fs
    }
}

impl Simulation {
    /// One frame with XPBD (`cloth::xpbd`): `xpbd_substeps` substeps, each predict, one
    /// constraint pass, velocities from positions, then the same collision as the explicit path.
    fn step_frame_xpbd(&mut self) -> FrameStats {
        use crate::cloth::xpbd;
        let p = &self.params;
        // the divergence guard halves the step by doubling the substeps
        let n = p
            .xpbd_substeps
            .max(1)
            .saturating_mul(1u32 << self.guard_halvings().min(16))
            .min(crate::cloth::step::MAX_SUBSTEPS);
        let h = p.frame_dt_s / n as f32;
        let mut fs = FrameStats {
            substeps: n,
            dt_s: h,
            ..Default::default()
        };
        self.cloth.in_contact.iter_mut().for_each(|c| *c = false);
        if !self.cloth.pin_until_s.is_empty() {
            self.cloth.release_pins(self.time_s);
        }
        let t0 = Instant::now();
        let solver = match self.xpbd.take() {
            Some(s) if s.fits(&self.cloth, p) => s,
            _ => xpbd::XpbdSolver::new(&self.cloth, p),
        };
        let solver = self.xpbd.insert(solver);
        let mut inv_mass = Vec::new();
        xpbd::inverse_masses(&self.cloth, &mut inv_mass);
        fs.cloth_ms += t0.elapsed().as_secs_f64() * 1e3;
        let mut t = self.time_s;
        for _ in 0..n {
            let ease = if p.gravity_ease_s > 0.0 {
                (t / p.gravity_ease_s as f64).min(1.0) as f32
            } else {
                1.0
            };
            let (c, ms) = xpbd::substep(&mut self.cloth, solver, &inv_mass, &self.maps, p, h, ease);
            fs.cloth_ms += ms.cloth_ms;
            fs.collision_ms += ms.collision_ms;
            fs.contacts += c.contacts;
            fs.degenerate += c.degenerate;
            t += h as f64;
        }
        if let Some(weld) = self.weld {
            fs.welded = weld(&mut self.cloth, &self.params);
            if fs.welded > 0 {
                self.plan_dirty = true;
            }
        }
        fs.particles_in_contact = self.cloth.in_contact.iter().filter(|&&c| c).count();
        self.time_s = t;
        self.totals.frames += 1;
        self.totals.steps += fs.substeps as u64;
        self.totals.collision_ms += fs.collision_ms;
        self.totals.cloth_ms += fs.cloth_ms;
        self.totals.contacts += fs.contacts as u64;
        self.totals.degenerate += fs.degenerate as u64;
        fs
    }
}

/// Particle speed, measured as displacement over a frame divided by the frame time, under which
/// the cloth counts as still, metres per second.
pub const REST_SPEED_M_PER_S: f32 = 0.02;
/// Simulated seconds the cloth must stay still to be at rest.
pub const REST_SECONDS: f64 = 1.0;

/// Decides when a cloth has come to rest: every particle moved less than
/// [`REST_SPEED_M_PER_S`] × frame time per frame, for [`REST_SECONDS`] of simulated time.
/// Displacement, not the velocity field, is what counts: a particle held at a contact can carry
/// a velocity that the response cancels every step without ever moving.
#[derive(Debug, Clone, Default)]
pub struct RestTracker {
    last: Vec<Vec3>,
    still_s: f64,
    /// Fastest particle of the last frame, metres per second (displacement / frame time).
    pub speed_m_per_s: f32,
}

impl RestTracker {
    /// Starts over (after a reset, a new scene or a parameter change).
    pub fn restart(&mut self) {
        self.last.clear();
        self.still_s = 0.0;
        self.speed_m_per_s = f32::INFINITY;
    }

    /// Records the positions after a frame of `frame_dt_s` seconds; true when at rest.
    pub fn update(&mut self, pos: &[Vec3], frame_dt_s: f32) -> bool {
        if self.last.len() != pos.len() {
            self.last = pos.to_vec();
            self.still_s = 0.0;
            self.speed_m_per_s = f32::INFINITY;
            return false;
        }
        let moved = self
            .last
            .iter()
            .zip(pos)
            .map(|(a, b)| a.distance_squared(*b))
            .fold(0.0f32, f32::max)
            .sqrt();
        self.last.copy_from_slice(pos);
        self.speed_m_per_s = moved / frame_dt_s.max(1e-9);
        if self.speed_m_per_s < REST_SPEED_M_PER_S {
            self.still_s += frame_dt_s as f64;
        } else {
            self.still_s = 0.0;
        }
        self.at_rest()
    }

    /// True once the cloth has been still for [`REST_SECONDS`].
    pub fn at_rest(&self) -> bool {
        self.still_s >= REST_SECONDS
    }
}
