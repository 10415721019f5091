//! The integrate stage's strategies: one trait, one implementation per time integrator, so the
//! frame pipeline (collide, weld, sleep, guard) is written once for all of them.

use crate::cloth::step::{self, StepPlan, MAX_SUBSTEPS};
use crate::cloth::{pd, xpbd, Cloth};
use crate::params::{Integrator as IntegratorKind, SimParams};

/// What the integrate stage may read and change in one step.
pub struct StepInput<'a> {
    /// The cloth: the step saves P' in `prev`, then moves `pos` and `vel` of the free particles.
    pub cloth: &'a mut Cloth,
    /// Parameters of the frame.
    pub params: &'a SimParams,
    /// The step planner's facts about the cloth (explicit bound, damping, spring layout).
    pub plan: &'a StepPlan,
    /// Simulated time at the start of this step, seconds (the pipeline's clock, which the
    /// guard checkpoints: strategies read time from here, never from a clock of their own).
    pub time_s: f64,
    /// This step's length, seconds.
    pub h_s: f32,
    /// Gravity ease-in factor, 0..1.
    pub gravity_scale: f32,
    /// Sleeping particles (not moved, `P' = P`), when sleeping is on.
    pub asleep: Option<&'a [bool]>,
    /// The frame's last step: leave the net force of every particle, sleeping ones too, in
    /// `cloth.force` (the sleep stage's wake test reads it).
    pub last: bool,
}

/// A time integrator behind the frame pipeline: it moves the cloth from P' to P for one step;
/// collision, welding, sleeping and the guard are the pipeline's stages, the same for all.
pub trait Integrator: Send {
    /// Which integrator this is.
    fn kind(&self) -> IntegratorKind;

    /// Steps this frame takes and their length in seconds, with the guard's `halvings`
    /// (each doubles the steps) applied; `body_size_m` is the collider's
    /// ([`crate::sim::BodyCollider::size_m`]).
    fn schedule(
        &self,
        p: &SimParams,
        plan: &StepPlan,
        body_size_m: Option<f32>,
        halvings: u32,
    ) -> (u32, f32);

    /// Called once a frame before [`Integrator::schedule`] and the steps, with the frame's
    /// start time: caches that depend on the pinned/sleeping sets or the topology, and any
    /// per-frame decision, are made here from the cloth and the clock, so that a rollback of
    /// the pipeline's state also rolls back the strategy.
    fn begin_frame(
        &mut self,
        _cloth: &Cloth,
        _p: &SimParams,
        _asleep: Option<&[bool]>,
        _time_s: f64,
    ) {
    }

    /// One step of `input.h_s` seconds: saves P', moves the free particles to P, sets their
    /// velocities. Returns the solver iterations it ran (1 for a direct step).
    fn step(&mut self, input: StepInput<'_>) -> u32;

    /// True when the last step left every particle's net force in `cloth.force`; otherwise the
    /// sleep stage gathers it itself.
    fn gathers_forces(&self) -> bool {
        false
    }

    /// True while the frames are a start-up phase with a schedule of their own (Projective
    /// Dynamics' placement steps), as decided at the last [`Integrator::begin_frame`].
    fn starting_up(&self) -> bool {
        false
    }
}

/// The strategy for `kind`.
pub fn make(kind: IntegratorKind) -> Box<dyn Integrator> {
    match kind {
        IntegratorKind::ExplicitEuler => Box::new(ExplicitEuler),
        IntegratorKind::Xpbd => Box::new(Xpbd::default()),
        IntegratorKind::Pd => Box::new(Pd::new()),
    }
}

/// `steps × 2^halvings`, capped at [`MAX_SUBSTEPS`].
fn halved(steps: u32, halvings: u32) -> u32 {
    steps
        .max(1)
        .saturating_mul(1u32 << halvings.min(16))
        .min(MAX_SUBSTEPS)
}

/// The paper's integrator: symplectic Euler, Eq. (1), at the step of the explicit stability
/// bound (`cloth::step`).
pub struct ExplicitEuler;

impl Integrator for ExplicitEuler {
    fn kind(&self) -> IntegratorKind {
        IntegratorKind::ExplicitEuler
    }

    fn schedule(
        &self,
        p: &SimParams,
        plan: &StepPlan,
        _: Option<f32>,
        halvings: u32,
    ) -> (u32, f32) {
        let n = halved(plan.substeps, halvings);
        let factor = 1u64 << halvings.min(16);
        if n as u64 == plan.substeps as u64 * factor {
            (n, plan.dt_s / factor as f32)
        } else {
            // capped at MAX_SUBSTEPS: the steps still cover the frame
            (n, p.frame_dt_s / n as f32)
        }
    }

    fn step(&mut self, s: StepInput<'_>) -> u32 {
        step::advance(
            s.cloth,
            s.params,
            s.plan,
            s.h_s,
            s.gravity_scale,
            s.asleep,
            s.last,
        );
        1
    }

    fn gathers_forces(&self) -> bool {
        true
    }
}

/// XPBD with small steps (Macklin et al. 2019) on constraints made from the same springs
/// (`cloth::xpbd`): `xpbd_substeps` steps a frame, one constraint iteration each.
#[derive(Default)]
pub struct Xpbd {
    solver: Option<xpbd::XpbdSolver>,
    /// Inverse masses, zero for pinned and sleeping particles (refreshed each frame).
    inv_mass: Vec<f32>,
    /// Pinned or sleeping: neither predicted nor solved.
    frozen: Vec<bool>,
}

impl Integrator for Xpbd {
    fn kind(&self) -> IntegratorKind {
        IntegratorKind::Xpbd
    }

    fn schedule(&self, p: &SimParams, _: &StepPlan, _: Option<f32>, halvings: u32) -> (u32, f32) {
        let n = halved(p.xpbd_substeps, halvings);
        (n, p.frame_dt_s / n as f32)
    }

    fn begin_frame(&mut self, cloth: &Cloth, p: &SimParams, asleep: Option<&[bool]>, _t: f64) {
        let solver = match self.solver.take() {
            Some(s) if s.fits(cloth, p) => s,
            _ => xpbd::XpbdSolver::new(cloth, p),
        };
        self.solver = Some(solver);
        self.frozen.clear();
        self.frozen
            .extend((0..cloth.len()).map(|i| cloth.pinned[i] || asleep.is_some_and(|a| a[i])));
        xpbd::inverse_masses(cloth, &self.frozen, &mut self.inv_mass);
    }

    fn step(&mut self, s: StepInput<'_>) -> u32 {
        if self.frozen.len() != s.cloth.len() {
            self.begin_frame(s.cloth, s.params, s.asleep, s.time_s);
        }
        let Some(solver) = self.solver.as_mut() else {
            return 0;
        };
        let c = s.cloth;
        xpbd::predict(c, s.params, s.h_s, s.gravity_scale, &self.frozen);
        solver.solve(&mut c.pos, &c.prev, &self.inv_mass, s.h_s, s.params);
        xpbd::update_velocities(c, s.h_s, &self.frozen);
        1
    }
}

/// Projective Dynamics (`cloth::pd`): `pd_substeps` implicit-Euler steps a frame of up to
/// `pd_iterations` local-global iterations on a prefactored sparse Cholesky, or the placement
/// phase's small steps while sewn edges are torn ([`pd::placing`], decided at the start of each
/// frame from the cloth and the clock). Sleeping particles take part in the solve and are put
/// back where they were after it.
///
/// Factors are kept for the last [`PD_FACTORS_KEPT`] step lengths, so that frames alternating
/// between placement steps and large steps (and the guard's halvings) do not refactor the
/// matrix at every switch (traced on the default t-shirt: about 30 ms a refactor, eleven
/// switches in the first half second). The pipeline calls [`Integrator::begin_frame`] before
/// every frame's steps, which drops the factors of another topology.
pub struct Pd {
    /// Most recently used first; all of the cloth's topology at the last frame start.
    solvers: Vec<pd::PdSolver>,
    /// The frame's steps are placement steps.
    placing: bool,
    /// The fastest particle at the frame's start, metres per second, in the non-continuous
    /// collision mode (0 in the continuous one, which needs no travel bound:
    /// [`pd::travel_steps`]).
    max_speed_m_per_s: f32,
    y: Vec<glam::Vec3>,
    x: Vec<glam::Vec3>,
}

/// Factors the PD strategy keeps, one per step length (placement, large, one halving).
pub const PD_FACTORS_KEPT: usize = 3;

impl Pd {
    /// A strategy for a garment that starts being placed.
    pub fn new() -> Pd {
        Pd {
            solvers: Vec::new(),
            placing: true,
            max_speed_m_per_s: 0.0,
            y: Vec::new(),
            x: Vec::new(),
        }
    }
}

impl Default for Pd {
    fn default() -> Self {
        Pd::new()
    }
}

impl Integrator for Pd {
    fn kind(&self) -> IntegratorKind {
        IntegratorKind::Pd
    }

    fn begin_frame(&mut self, cloth: &Cloth, p: &SimParams, _asleep: Option<&[bool]>, t: f64) {
        // a garment starts being placed; later frames place while sewn edges are torn
        self.placing = t <= 0.0 || pd::placing(cloth, t);
        self.max_speed_m_per_s = if p.collision == crate::params::CollisionMode::Discrete {
            cloth.max_speed()
        } else {
            0.0
        };
        let topology = pd::topology_key(cloth);
        self.solvers.retain(|s| s.fits_topology(topology));
    }

    fn schedule(
        &self,
        p: &SimParams,
        plan: &StepPlan,
        body_size_m: Option<f32>,
        halvings: u32,
    ) -> (u32, f32) {
        let steps = pd::steps_and_iterations(p, self.placing)
            .0
            .max(pd::stiffness_steps(p, plan.median_mass_kg, body_size_m))
            .max(pd::travel_steps(p, self.max_speed_m_per_s));
        let n = halved(steps, halvings);
        (n, p.frame_dt_s / n as f32)
    }

    fn starting_up(&self) -> bool {
        self.placing
    }

    fn step(&mut self, s: StepInput<'_>) -> u32 {
        let (c, p, h) = (s.cloth, s.params, s.h_s);
        let found = self.solvers.iter().position(|v| v.fits_step(p, h));
        let solver = match found {
            Some(k) => self.solvers.remove(k),
            None => match pd::PdSolver::new(c, p, h) {
                Ok(v) => v,
                Err(e) => {
                    // positive masses make the matrix positive definite: only out of memory
                    // gets here; the step then leaves the cloth where it is
                    eprintln!("tryon: {e}");
                    c.prev.copy_from_slice(&c.pos);
                    return 0;
                }
            },
        };
        self.solvers.insert(0, solver);
        self.solvers.truncate(PD_FACTORS_KEPT);
        let solver = &mut self.solvers[0];
        let iterations = pd::steps_and_iterations(p, self.placing).1;
        let drag = pd::settle_drag_per_s(s.time_s);
        pd::predict(c, p, h, s.gravity_scale, drag, &mut self.y);
        self.x.clone_from(&self.y);
        let st = solver.solve(&mut self.x, &self.y, p, iterations);
        pd::finish(c, &self.x, h);
        if let Some(a) = s.asleep {
            for (i, _) in a.iter().enumerate().filter(|(_, &z)| z) {
                c.pos[i] = c.prev[i];
                c.vel[i] = glam::Vec3::ZERO;
            }
        }
        st.iterations
    }
}
