//! The frame pipeline: every frame runs the same named stages whatever the integrator,
//! integrate → collide (once per step), then weld → sleep, all under the divergence guard,
//! which checkpoints the whole [`SimState`] and rolls it back on a fault. The integrator is a
//! strategy behind one trait ([`integrator::Integrator`]); the body is a [`BodyCollider`] (the
//! baked maps in the product, the exact mesh in the benchmark's reference drapes). Each stage
//! books its time and items in [`StageCounters`], and time spent in rolled-back attempts has its
//! own bucket.

use crate::cloth::self_collision::SelfCollision;
use crate::cloth::sleep::SleepState;
use crate::cloth::{step, Cloth, StepPlan};
use crate::collide::{collide_particles, BodyMaps, CollisionStats, ContactParams, ParticleView};
use crate::params::SimParams;
use glam::Vec3;
use std::sync::Arc;
use std::time::Instant;

pub mod guard;
pub mod integrator;
pub use guard::{Fault, GuardConfig};
pub use integrator::Integrator;

/// Time and items of each stage, for one frame or summed over many.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StageCounters {
    /// Integrate stage (forces / constraint solve and the position update), milliseconds.
    pub integrate_ms: f64,
    /// Integrator iterations (1 per step for direct steps).
    pub iterations: u64,
    /// Collide stage (detection and response, Eq. 4, §2.4, Eq. 5), milliseconds.
    pub collide_ms: f64,
    /// Particles the collide stage tested (awake, not pinned), summed over steps.
    pub collide_particles: u64,
    /// Self-collision stage (`cloth::self_collision`), milliseconds.
    pub self_ms: f64,
    /// Self-collision passes run (each after a step; see `SelfCollision::after_step`).
    pub self_passes: u64,
    /// Self-collision passes that tested every awake particle (the rest were partial).
    pub self_full_passes: u64,
    /// Particles the self-collision passes retested, summed over passes.
    pub self_tested: u64,
    /// Particle–triangle self-contacts resolved, summed over passes.
    pub self_contacts: u64,
    /// Weld stage, milliseconds.
    pub weld_ms: f64,
    /// Sleep stage, milliseconds.
    pub sleep_ms: f64,
    /// Guard stage (checkpoint and checks), milliseconds.
    pub guard_ms: f64,
    /// Time spent in attempts the guard rolled back (all stages), milliseconds.
    pub rolled_back_ms: f64,
}

impl StageCounters {
    /// Adds `o` to `self`.
    pub fn add(&mut self, o: &StageCounters) {
        self.integrate_ms += o.integrate_ms;
        self.iterations += o.iterations;
        self.collide_ms += o.collide_ms;
        self.collide_particles += o.collide_particles;
        self.self_ms += o.self_ms;
        self.self_passes += o.self_passes;
        self.self_full_passes += o.self_full_passes;
        self.self_tested += o.self_tested;
        self.self_contacts += o.self_contacts;
        self.weld_ms += o.weld_ms;
        self.sleep_ms += o.sleep_ms;
        self.guard_ms += o.guard_ms;
        self.rolled_back_ms += o.rolled_back_ms;
    }

    /// Time of the stages of the accepted attempt, milliseconds.
    pub fn accepted_ms(&self) -> f64 {
        self.integrate_ms + self.collide_ms + self.self_ms + self.weld_ms + self.sleep_ms
    }
}

/// What one frame did and cost.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct FrameStats {
    /// Integration steps taken this frame.
    pub substeps: u32,
    /// Integration step, seconds.
    pub dt_s: f32,
    /// Collision detection + response time this frame (the collide stage), milliseconds.
    pub collision_ms: f64,
    /// Cloth forces + integration time this frame (the integrate stage), milliseconds.
    pub cloth_ms: f64,
    /// Every stage's time and items.
    pub stages: StageCounters,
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
    /// The self-collision thickness this frame kept, metres: `self_thickness_m`, capped at
    /// half the cloth's mean edge length (`cloth::self_collision::SelfCollision::thickness_m`);
    /// 0 when the frame ran no self-collision (off, at rest, or stopped by the guard).
    pub self_thickness_m: f32,
}

/// Running totals over all frames.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Totals {
    /// Frames simulated.
    pub frames: u64,
    /// Integration steps simulated.
    pub steps: u64,
    /// Summed collision time (accepted attempts only), milliseconds.
    pub collision_ms: f64,
    /// Summed cloth time (accepted attempts only), milliseconds.
    pub cloth_ms: f64,
    /// Every stage's summed time and items; rolled-back attempts in their own bucket.
    pub stages: StageCounters,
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

impl Totals {
    /// Books an accepted frame.
    fn add_frame(&mut self, fs: &FrameStats) {
        self.frames += 1;
        self.steps += fs.substeps as u64;
        self.collision_ms += fs.collision_ms;
        self.cloth_ms += fs.cloth_ms;
        self.stages.add(&fs.stages);
        self.contacts += fs.contacts as u64;
        self.degenerate += fs.degenerate as u64;
    }
}

/// Seam welding hook: called once per frame, returns how many pairs it welded.
pub type WeldFn = fn(&mut Cloth, &SimParams) -> usize;

/// What the cloth collides with, in the collide stage.
pub trait BodyCollider: Sync {
    /// Detection and response between P' (`cloth.prev`) and P (`cloth.pos`) for every particle
    /// not in `skip`; sets `cloth.in_contact` for those that collided.
    fn collide(&self, p: &SimParams, cloth: &mut Cloth, skip: &[bool]) -> CollisionStats;

    /// Once a frame after the steps, for colliders that sweep what the per-step test cannot
    /// see; nothing by default.
    fn end_frame(&self, _p: &SimParams, _cloth: &mut Cloth) -> CollisionStats {
        CollisionStats::default()
    }

    /// Height of the floor under the body (its lowest point), metres, if it has one.
    fn floor_y_m(&self) -> Option<f32>;

    /// The body's size, the largest extent of its box, metres, if it has one (a large-step
    /// integrator takes smaller steps on a small body: `cloth::pd::stiffness_steps`).
    fn size_m(&self) -> Option<f32> {
        None
    }
}

impl BodyCollider for BodyMaps {
    fn collide(&self, p: &SimParams, c: &mut Cloth, skip: &[bool]) -> CollisionStats {
        collide_particles(
            self,
            &ContactParams::from(p),
            ParticleView::of_cloth(c, skip),
        )
    }

    fn floor_y_m(&self) -> Option<f32> {
        // the maps' box bounds the ε-offset body
        Some(self.frame.center.y - 0.5 * self.frame.size.y)
    }

    fn size_m(&self) -> Option<f32> {
        Some(self.frame.size.max_element())
    }
}

/// Every piece of state a frame changes, in one place: the guard checkpoints and restores it
/// whole (cloth, sleep state, clock and totals).
#[derive(Debug, Clone)]
pub struct SimState {
    /// The cloth being simulated.
    pub cloth: Cloth,
    /// Which particles sleep (see `cloth::sleep`).
    pub sleep: SleepState,
    /// Simulated time since the start, seconds.
    pub time_s: f64,
    /// Totals since the start.
    pub totals: Totals,
}

/// The frame pipeline over one cloth: its state, the step planner's facts, the integrator
/// strategy and the guard. [`Simulation`] drives it against baked maps; the benchmark drives it
/// against its own colliders.
pub struct Pipeline {
    /// The state the frames change.
    pub state: SimState,
    plan: StepPlan,
    plan_dirty: bool,
    integrator: Box<dyn Integrator>,
    /// Optional welding of close seam pairs (set by garment loading).
    pub weld: Option<WeldFn>,
    /// Divergence guard state ([`guard`]).
    guard: guard::GuardState,
    /// Self-collision stage scratch (re-anchored every frame, so not checkpointed).
    self_collision: SelfCollision,
}

impl std::ops::Deref for Pipeline {
    type Target = SimState;
    fn deref(&self) -> &SimState {
        &self.state
    }
}

impl std::ops::DerefMut for Pipeline {
    fn deref_mut(&mut self) -> &mut SimState {
        &mut self.state
    }
}

/// Gravity ease-in factor at time `t_s`.
fn gravity_scale(p: &SimParams, t_s: f64) -> f32 {
    if p.gravity_ease_s > 0.0 {
        (t_s / p.gravity_ease_s as f64).min(1.0) as f32
    } else {
        1.0
    }
}

fn ms_since(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

impl Pipeline {
    /// A pipeline over `cloth` with the integrator `params.integrator` names.
    pub fn new(cloth: Cloth, params: &SimParams) -> Pipeline {
        Pipeline {
            plan: step::stable_step(&cloth, params),
            plan_dirty: false,
            integrator: integrator::make(params.integrator),
            weld: None,
            guard: guard::GuardState::default(),
            self_collision: SelfCollision::default(),
            state: SimState {
                cloth,
                sleep: SleepState::default(),
                time_s: 0.0,
                totals: Totals::default(),
            },
        }
    }

    /// New parameters: the step is re-planned, sleepers wake, the integrator follows
    /// `params.integrator`.
    pub fn params_changed(&mut self, params: &SimParams) {
        self.plan_dirty = true;
        self.state.sleep.wake_all();
        if self.integrator.kind() != params.integrator {
            self.integrator = integrator::make(params.integrator);
        }
    }

    /// Which integrator runs.
    pub fn integrator(&self) -> &dyn Integrator {
        self.integrator.as_ref()
    }

    fn replan(&mut self, params: &SimParams) {
        if self.plan_dirty
            || self.plan.stretch_c.len() != self.state.cloth.stretch.len()
            || self.plan.bend_c.len() != self.state.cloth.bend.len()
        {
            self.plan = step::stable_step(&self.state.cloth, params);
            self.plan_dirty = false;
        }
    }

    /// True when sleeping is on and every particle sleeps.
    pub fn at_rest(&self, params: &SimParams) -> bool {
        params.sleep_speed_m_per_s > 0.0
            && self.state.sleep.all_asleep()
            && self.state.cloth.pin_until_s.iter().all(|&t| t <= 0.0)
    }

    /// The frame of a cloth at rest: only the clock advances.
    fn rest_frame(&mut self, params: &SimParams) -> FrameStats {
        self.state.time_s += params.frame_dt_s as f64;
        self.state.totals.frames += 1;
        FrameStats {
            dt_s: self.plan.dt_s,
            particles_in_contact: self.state.cloth.in_contact.iter().filter(|&&c| c).count(),
            asleep: self.state.sleep.sleeping,
            ..Default::default()
        }
    }

    /// One frame of the stages, without the guard, at `halvings` halvings of the step.
    /// `on_step` sees the cloth after each integrate stage, before it collides.
    fn run_stages(
        &mut self,
        params: &SimParams,
        body: &dyn BodyCollider,
        halvings: u32,
        on_step: &mut dyn FnMut(&Cloth),
    ) -> FrameStats {
        self.replan(params);
        let p = params;
        let mut fs = FrameStats::default();
        let st = &mut self.state;
        let sleeping = p.sleep_speed_m_per_s > 0.0;
        if !st.cloth.pin_until_s.is_empty() && st.cloth.release_pins(st.time_s) > 0 {
            st.sleep.wake_all();
        }
        // sleep stage, frame start: sleeping particles keep their contact flag and are neither
        // moved nor collided
        let t = Instant::now();
        let mut skip = Vec::new();
        if sleeping {
            st.sleep.begin_frame(&st.cloth);
            let (c, a) = (&mut st.cloth, &st.sleep.asleep);
            c.in_contact.iter_mut().zip(a).for_each(|(f, &s)| *f &= s);
            skip = c.pinned.iter().zip(a).map(|(&p, &s)| p || s).collect();
        } else {
            st.cloth.in_contact.iter_mut().for_each(|c| *c = false);
            skip.extend_from_slice(&st.cloth.pinned);
        }
        let awake = skip.iter().filter(|&&s| !s).count() as u64;
        fs.stages.sleep_ms += ms_since(t);
        let asleep = sleeping.then_some(&st.sleep.asleep[..]);
        let t = Instant::now();
        self.integrator.begin_frame(&st.cloth, p, asleep, st.time_s);
        fs.stages.integrate_ms += ms_since(t);
        let (substeps, h) = self
            .integrator
            .schedule(p, &self.plan, body.size_m(), halvings);
        fs.substeps = substeps;
        fs.dt_s = h;
        let floor = if p.ground { body.floor_y_m() } else { None };
        let self_on = p.self_thickness_m > 0.0;
        if self_on {
            let t = Instant::now();
            self.self_collision.begin_frame(&st.cloth);
            fs.self_thickness_m = self.self_collision.thickness_m(p);
            fs.stages.self_ms += ms_since(t);
        }
        let mut time = st.time_s;
        for k in 0..substeps {
            // integrate
            let t0 = Instant::now();
            fs.stages.iterations += self.integrator.step(integrator::StepInput {
                cloth: &mut st.cloth,
                params: p,
                plan: &self.plan,
                time_s: time,
                h_s: h,
                gravity_scale: gravity_scale(p, time),
                asleep,
                last: k + 1 == substeps,
            }) as u64;
            let t1 = Instant::now();
            on_step(&st.cloth);
            // self-collision, whenever the motion since the last pass reaches the bound; before
            // the body's collision, so that the body has the last word on every step (a push
            // off the cloth cannot leave a particle inside the body)
            if self_on {
                let sc = &mut self.self_collision;
                let last = k + 1 == substeps;
                if sc.after_step(p, &st.cloth, last) {
                    let s = sc.pass(p, &mut st.cloth, &skip, last);
                    fs.stages.self_passes += 1;
                    fs.stages.self_full_passes += s.full as u64;
                    fs.stages.self_tested += s.tested as u64;
                    fs.stages.self_contacts += s.contacts as u64;
                }
                fs.stages.self_ms += ms_since(t1);
            }
            // collide
            let t1b = Instant::now();
            let mut c = body.collide(p, &mut st.cloth, &skip);
            if let Some(y) = floor {
                let g = crate::collide::ground::collide_ground(p, &mut st.cloth, &skip, y);
                c.contacts += g.contacts;
            }
            let t2 = Instant::now();
            fs.stages.integrate_ms += (t1 - t0).as_secs_f64() * 1e3;
            fs.stages.collide_ms += (t2 - t1b).as_secs_f64() * 1e3;
            fs.stages.collide_particles += awake;
            fs.contacts += c.contacts;
            fs.degenerate += c.degenerate;
            time += h as f64;
        }
        let t = Instant::now();
        let c = body.end_frame(p, &mut st.cloth);
        fs.contacts += c.contacts;
        fs.degenerate += c.degenerate;
        fs.stages.collide_ms += ms_since(t);
        // sleep stage, frame end
        if sleeping {
            let t = Instant::now();
            if !self.integrator.gathers_forces() && st.sleep.sleeping + awake as usize > 0 {
                // the wake test reads the net force, which this integrator does not leave
                step::accumulate_forces(&mut st.cloth, p, &self.plan, gravity_scale(p, time));
            }
            st.sleep.end_frame(
                &mut st.cloth,
                &self.plan.layout,
                p.sleep_speed_m_per_s,
                p.frame_dt_s,
                p.gravity_m_per_s2,
            );
            fs.asleep = st.sleep.sleeping;
            fs.stages.sleep_ms += ms_since(t);
        }
        // weld
        if let Some(weld) = self.weld {
            let t = Instant::now();
            fs.welded = weld(&mut st.cloth, p);
            if fs.welded > 0 {
                self.plan_dirty = true;
                st.sleep.wake_all();
            }
            fs.stages.weld_ms += ms_since(t);
        }
        fs.cloth_ms = fs.stages.integrate_ms;
        fs.collision_ms = fs.stages.collide_ms;
        fs.particles_in_contact = st.cloth.in_contact.iter().filter(|&&c| c).count();
        st.time_s = time;
        st.totals.add_frame(&fs);
        fs
    }
}

/// A cloth colliding with one baked body: the [`Pipeline`] with its parameters, the maps and
/// the starting cloth (for [`Simulation::reset`]). Derefs to the pipeline's [`SimState`], so
/// `sim.cloth`, `sim.time_s` and `sim.totals` read the live state.
pub struct Simulation {
    /// Parameters (validated; the UI writes them through [`Simulation::set_params`]).
    params: SimParams,
    /// The body maps the collision reads (shared with the viewer's lanes and pictures).
    maps: Arc<BodyMaps>,
    /// Layered maps of the same body (issue 17), when the bake found rays that cross it more
    /// than twice: the collision reads these instead of `maps` ([`Simulation::set_layers`]).
    layers: Option<Arc<crate::bake::LayeredMaps>>,
    /// The cloth as it started, for [`Simulation::reset`].
    initial: Cloth,
    /// The frame pipeline.
    pub pipeline: Pipeline,
}

impl std::ops::Deref for Simulation {
    type Target = Pipeline;
    fn deref(&self) -> &Pipeline {
        &self.pipeline
    }
}

impl std::ops::DerefMut for Simulation {
    fn deref_mut(&mut self) -> &mut Pipeline {
        &mut self.pipeline
    }
}

impl Simulation {
    /// New simulation; `params` are clamped into their valid ranges.
    pub fn new(cloth: Cloth, maps: impl Into<Arc<BodyMaps>>, params: SimParams) -> Simulation {
        let params = params.clamped();
        Simulation {
            initial: cloth.clone(),
            pipeline: Pipeline::new(cloth, &params),
            maps: maps.into(),
            layers: None,
            params,
        }
    }

    /// The simulated cloth, consuming the simulation.
    pub fn into_cloth(self) -> Cloth {
        self.pipeline.state.cloth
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
            self.pipeline.params_changed(&self.params);
        }
    }

    /// The body maps in use.
    pub fn maps(&self) -> &BodyMaps {
        &self.maps
    }

    /// The body maps in use, shared.
    pub fn maps_arc(&self) -> Arc<BodyMaps> {
        self.maps.clone()
    }

    /// Swaps in freshly baked maps.
    pub fn set_maps(&mut self, maps: impl Into<Arc<BodyMaps>>) {
        self.maps = maps.into();
        self.layers = None;
        self.pipeline.state.sleep.wake_all();
    }

    /// Makes the collision read layered maps of the same body (None: the two maps). Layers
    /// that add nothing to the two maps ([`crate::bake::LayeredMaps::needs_layers`] false)
    /// are dropped, so such a body runs exactly the two-map collision.
    pub fn set_layers(&mut self, layers: Option<Arc<crate::bake::LayeredMaps>>) {
        self.layers = layers.filter(|l| l.needs_layers());
        self.pipeline.state.sleep.wake_all();
    }

    /// The layered maps the collision reads, if any.
    pub fn layers(&self) -> Option<&crate::bake::LayeredMaps> {
        self.layers.as_deref()
    }

    /// True when sleeping is on and every particle sleeps: the cloth is at rest and
    /// [`Simulation::step_frame`] only advances the clock.
    pub fn at_rest(&self) -> bool {
        self.pipeline.at_rest(&self.params)
    }

    /// Wakes every sleeping particle: the caller moved or pinned particles by hand (the
    /// viewer's grab and pins), which the sleep test cannot see.
    pub fn wake(&mut self) {
        self.sleep.wake_all();
    }

    /// Particles asleep now.
    pub fn sleeping_particles(&self) -> usize {
        self.pipeline.state.sleep.sleeping
    }

    /// The current step plan (step size, substeps).
    pub fn plan(&mut self) -> &StepPlan {
        self.pipeline.replan(&self.params);
        &self.pipeline.plan
    }

    /// Back to the starting cloth; time and totals restart.
    pub fn reset(&mut self) {
        let (weld, config) = (self.pipeline.weld, self.pipeline.guard.config);
        self.pipeline = Pipeline::new(self.initial.clone(), &self.params);
        self.pipeline.weld = weld;
        self.pipeline.guard.config = config;
    }

    /// Simulates one frame (`frame_dt_s`) through the pipeline's stages under the divergence
    /// guard ([`guard`]). Never leaves NaN in the cloth.
    pub fn step_frame(&mut self) -> FrameStats {
        let collider: &dyn BodyCollider = match &self.layers {
            Some(l) => l.as_ref(),
            None => self.maps.as_ref(),
        };
        self.pipeline
            .step_frame(&self.params, collider, &mut |_| {})
    }
}

/// Particle speed, measured as displacement over a frame divided by the frame time, under which
/// the cloth counts as still, metres per second.
pub const REST_SPEED_M_PER_S: f32 = 0.02;
/// Simulated seconds the cloth must stay still to be at rest.
pub const REST_SECONDS: f64 = 1.0;
/// A still frame may have this fraction of the particles (at least one) above
/// [`REST_SPEED_M_PER_S`], none of them above [`REST_TWITCH_FACTOR`] times it. Under Projective
/// Dynamics single contact particles (traced on the two-panel skirt and the trousers: at the
/// spine under the waistband) flicker between two contact points after everything else is still.
/// Measured at two steps a frame on the MakeHuman male, over the last 2 s of a 10 s drape: at
/// most 8 of 16,970 particles of the trousers moved, 9 of 8,662 of the two-panel skirt, 11 of
/// 21,872 of pants-long, at up to 0.57 m/s (a bound of 0.05 % and 0.2 m/s kept six of the nine
/// garments from ever reaching rest).
pub const REST_MOVING_FRACTION: f64 = 0.002;
/// See [`REST_MOVING_FRACTION`].
pub const REST_TWITCH_FACTOR: f32 = 30.0;

/// Decides when a cloth has come to rest: for [`REST_SECONDS`] of simulated time, every frame
/// moved each particle less than [`REST_SPEED_M_PER_S`] × frame time, but for at most
/// [`REST_MOVING_FRACTION`] of them, which moved less than [`REST_TWITCH_FACTOR`] times that.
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
        let still_m = REST_SPEED_M_PER_S * frame_dt_s.max(1e-9);
        let (mut moved, mut moving) = (0.0f32, 0usize);
        for (a, b) in self.last.iter().zip(pos) {
            let d = a.distance(*b);
            moved = moved.max(d);
            moving += usize::from(d >= still_m);
        }
        self.last.copy_from_slice(pos);
        self.speed_m_per_s = moved / frame_dt_s.max(1e-9);
        let allowed = ((pos.len() as f64 * REST_MOVING_FRACTION) as usize).max(1);
        let still = moving == 0
            || (moving <= allowed && self.speed_m_per_s < REST_TWITCH_FACTOR * REST_SPEED_M_PER_S);
        if still {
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

#[cfg(test)]
mod tests {
    use super::*;

    /// Frames of `frame(k)` positions until the tracker says at rest, at most `max`.
    fn frames_to_rest(n: usize, max: u32, mut frame: impl FnMut(u32, &mut [Vec3])) -> Option<u32> {
        let dt = 1.0 / 60.0;
        let mut t = RestTracker::default();
        let mut pos = vec![Vec3::ZERO; n];
        for k in 0..max {
            frame(k, &mut pos);
            if t.update(&pos, dt) {
                return Some(k);
            }
        }
        None
    }

    #[test]
    fn a_still_cloth_rests_after_rest_seconds_and_a_moving_one_never() {
        let still = frames_to_rest(10_000, 200, |_, _| {});
        // the first frame only records; then REST_SECONDS of still frames
        assert_eq!(still, Some(60));
        let falling = frames_to_rest(10_000, 200, |_, p| p.iter_mut().for_each(|x| x.y -= 0.01));
        assert_eq!(falling, None);
    }

    #[test]
    fn a_few_twitching_particles_do_not_hold_off_rest_but_a_visible_move_does() {
        // 3 of 10,000 particles move 1 mm every frame (3x the still threshold): at rest
        let twitch = frames_to_rest(10_000, 200, |k, p| {
            for x in &mut p[..3] {
                x.x = if k % 2 == 0 { 0.0 } else { 0.001 };
            }
        });
        assert_eq!(twitch, Some(60));
        // one particle moving 1 cm a frame (30x the threshold) is a visible motion
        let visible = frames_to_rest(10_000, 200, |k, p| p[0].x = 0.01 * k as f32);
        assert_eq!(visible, None);
        // a tenth of the cloth creeping at 1 mm a frame is not at rest
        let creep = frames_to_rest(10_000, 200, |k, p| {
            for x in &mut p[..1000] {
                x.x = 0.001 * k as f32;
            }
        });
        assert_eq!(creep, None);
    }
}
