//! The large-step integrator: Projective Dynamics (Bouaziz et al. 2014), a local-global solve
//! of implicit Euler behind the same springs and collision, because explicit Euler needs ~142
//! substeps a frame on the default t-shirt and XPBD 20 (issue "Drape in real time").
//!
//! Each frame is split into `n` steps of `h = frame_dt_s / n` (`pd_substeps`, or more while a
//! garment is being placed, [`placing`], where light or stiff cloth, a long frame or a small
//! body needs them, [`stiffness_steps`], and where fast cloth meets the non-continuous collision,
//! [`travel_steps`]). One step:
//!
//! 1. prediction: `v ← v / (1 + h·drag)`, `P' = P`, `y = P + h v + h² g·ease` (pinned: `y = P`);
//! 2. up to `pd_iterations` local-global iterations on the implicit-Euler energy
//!    `Σ m/(2h²) |x − y|² + Σ_c w_c/2 |x_j − x_i − p_c|²`, `w_c` the spring's stiffness:
//!    - local: each constraint's projection `p_c` from the current iterate `d = x_j − x_i`:
//!      stretch springs (tension only) `p = L d/|d|` when `|d| > L`, else `p = d` (no force);
//!      bend springs (compression only) `p = L d/|d|` when `|d| < L`, else `p = d`; seams
//!      (zero rest length, force clamped at `seam_max_force_n` like the explicit seam spring)
//!      `p = d · max(0, 1 − f_max / (k |d|))`, so the force `w (d − p)` is `min(k|d|, f_max)`
//!      along `d` exactly;
//!    - global: `(M/h² + Σ_c w_c A_cᵀA_c) Δ = g(x)`, `g` the energy's negative gradient at
//!      `x` (all constraints, bend springs included), one matrix for the three coordinates,
//!      prefactored once per topology and step (faer's AMD ordering and supernodal LLᵀ, then
//!      [`super::factor`]'s serial three-coordinate sweeps: bit-identical whatever the thread
//!      count). The matrix leaves the bend springs out: their weight (1 N/m against 60 N/m
//!      stretch) changes the iteration's convergence by little, and without their 2-ring
//!      couplings the factor holds 0.49 M entries instead of 1.09 M on the default t-shirt, so
//!      a solve reads half the memory (measured: 2.5 ms against 5-7 ms, loaded machine; strain
//!      at rest unchanged or lower). Bend springs whose stiffness is at least
//!      [`BEND_IN_MATRIX_RATIO`] times the stretch springs' go in after all. Solving for the
//!      change `Δ = x_new − x` means single precision loses digits of the change only, never of
//!      the position;
//!    - Chebyshev acceleration of the iterates (Wang 2015) and an early exit once the largest
//!      change of an iteration is under [`tolerance_m`] (0.1 mm at the default step, less on a
//!      shorter one);
//! 3. `v = (x − P') / h`, `P = x`;
//! 4. the same `collide::collide_particles` as the other integrators, continuous between `P'`
//!    and the solved `P`, which moves colliding particles and adjusts their velocity.
//!
//! The matrix does not depend on which springs are active: a spring outside its active side
//! projects onto its current length and so contributes no force at the fixed point. Implicit
//! Euler damps on its own; the springs' explicit damping coefficients are not used. During the
//! first [`SETTLE_S`] simulated seconds (the settling phase) an extra drag, held for
//! [`SETTLE_HOLD_S`] and then fading linearly to zero, settles the garment quickly; after that only `air_drag_per_s` acts, so the cloth at
//! rest answers a change as freely as without it. A garment still being placed (torn sewn
//! edges) takes more, smaller steps ([`placing`]).

use super::factor::Factor;
use super::Cloth;
use crate::params::SimParams;
use faer::sparse::{SparseColMat, Triplet};
use glam::Vec3;
use rayon::prelude::*;

/// An iteration whose largest particle move is under this ends the step's solve, metres.
pub const TOLERANCE_M: f32 = 1e-4;

/// The step length [`TOLERANCE_M`] holds for, seconds (the default schedule's: two steps of a
/// 1/60 s frame). A shorter step `h` exits at `TOLERANCE_M (h / this)²`, the same error of
/// force (an iteration's change is a force times `h² / m`): an absolute 0.1 mm would end the
/// iterations of the small steps that the stiffness bound asks for after the first one, whose
/// change is already that small. Measured: the stress case `bend=100000` under PD (37 steps a
/// frame) grew its energy by 0.191 with the absolute tolerance, 0.0000 with this one.
pub const TOLERANCE_STEP_S: f32 = 1.0 / 120.0;

/// The early exit's tolerance for a step of `h_s` seconds, metres: [`TOLERANCE_M`], scaled by
/// `(h_s / TOLERANCE_STEP_S)²` for a shorter step.
pub fn tolerance_m(h_s: f32) -> f32 {
    TOLERANCE_M * (h_s / TOLERANCE_STEP_S).min(1.0).powi(2)
}

/// Spectral radius estimate of the local-global iteration used by the Chebyshev weights.
/// Measured (BENCHMARKS.md, *Projective Dynamics, fourth pass*): at 0.9, two steps a frame
/// over-relax the crumpled regions (on the trousers, mostly free particles at the crotch), about
/// 110 particles keep moving at up to 0.37 m/s and the drape never rests; at 0.8 about 6 do.
pub const CHEBYSHEV_RHO: f64 = 0.8;
/// Pinned particles get their mass multiplied by this in the matrix (they stay put).
const PIN_MASS_FACTOR: f64 = 1e6;
/// Simulated seconds of the settling phase with extra drag (see the module docs).
pub const SETTLE_S: f64 = 2.0;
/// The settling drag holds its full value for this long, then fades linearly to zero at
/// [`SETTLE_S`], seconds.
pub const SETTLE_HOLD_S: f64 = 1.0;
/// Extra drag of the settling phase at full strength, per second. Measured on the default
/// t-shirt (1 × 5 iterations): 6/s fading from 0 reached rest after 4.3 s simulated, 12/s
/// held for 1 s after 3.25 s, with the same strain (p99 0.39–0.40).
pub const SETTLE_DRAG_PER_S: f32 = 12.0;
/// A stretch spring longer than `1 +` this times its rest length is torn: it marks a garment
/// still being placed (sewn seams pulled across the body), see [`placing`].
pub const PLACEMENT_STRAIN: f32 = 1.0;
/// The placement phase lasts while more than this fraction of the stretch springs is torn (a
/// few edges caught on the body do not hold it).
/// Measured on the default t-shirt (2.1 % torn at the start, under 0.03 % after 0.3 s):
/// placing until none is torn (the whole 0.5 s) and until 0.03 % gave the same strain at rest
/// (p99 0.41), 0.1 % a worse one (p99 0.47); 8 placement steps instead of 16, or none, left
/// p99 above 1.
pub const PLACEMENT_TORN_FRACTION: f32 = 0.0003;
/// The placement phase ends after this many simulated seconds in any case.
pub const PLACEMENT_MAX_S: f64 = 0.5;
/// Steps per frame (one local-global iteration each) in the placement phase.
pub const PLACEMENT_STEPS: u32 = 16;
/// Bend springs enter the system matrix when their stiffness is at least this fraction of the
/// stretch springs'. Left out, a bend spring acts through the right-hand side alone, like an
/// explicit spring inside each iteration: at the bend range's top (100 kN/m against 60 N/m
/// stretch) the stress case `bend=100000` under PD was stopped by the guard at frame 18 (kinetic
/// energy 8.6e-3 J to 1.7e4 J); in the matrix it drapes on. Real fabrics are far below
/// (docs/fabrics.md: bend / stretch about 1e-4), as is the default (1 / 60), so they keep the
/// smaller factor (module docs).
pub const BEND_IN_MATRIX_RATIO: f32 = 0.1;

/// True when `p`'s bend springs go into the system matrix ([`BEND_IN_MATRIX_RATIO`]).
pub fn bend_in_matrix(p: &SimParams) -> bool {
    p.bend_stiffness_n_per_m >= BEND_IN_MATRIX_RATIO * p.stretch_stiffness_n_per_m
}

/// Largest stiffness ratio `k h² / m` one step may take on a body of at least
/// [`STIFFNESS_REFERENCE_BODY_M`]: `k` the stiffer of the stretch and bend springs, newtons per
/// metre, `h` the step, seconds, `m` the median particle mass, kg ([`stiffness_steps`]; a smaller
/// body scales it down). A few local-global iterations resolve a spring only so far past the
/// inertia term `m / h²`, and the springs they leave under-resolved store elastic energy that
/// the drape never gives back. Measured (BENCHMARKS.md, *A stiffness bound on the step*,
/// stress cases under PD at 2 × 3): `density=0.01` (ratio 628 at two steps), `frame_dt_s=0.1`
/// (1507) and `all_sliders_max` (1192) gained 0.33-1.31 of `m g r` in energy and passed at
/// four or five steps. Every bundled and shared garment's mesh sits at 498-505 at two steps,
/// so on a human-sized body this value leaves their schedule as it was.
pub const MAX_STIFFNESS_RATIO: f64 = 510.0;

/// Body size (the largest extent of its box, metres) from which on the stiffness bound is
/// [`MAX_STIFFNESS_RATIO`]; on a smaller body of size `L` it is that times `L` over this. The
/// motion's own time scale, `sqrt(L / g)`, shrinks with the body, and with it the step that
/// resolves it: the energy an under-resolved spring stores does not shrink with the body, but
/// the body's potential energy `m g L` does. Measured (BENCHMARKS.md, *A stiffness bound on the
/// step*): on the 1 cm stress bodies PD at 16-18 steps a frame (ratio 480-750) wrapped the
/// whole sheet around the body and stored 10-29 `m g r`; 64 steps (ratio 38-47) passed. 1.5 m
/// is below every human body we use (`tryon inspect`: MakeHuman 1.59 and 1.73 m tall, the
/// mannequin 1.72 m, CesiumMan 1.51 m; the collider's box is 2 ε = 1 cm taller), so their
/// garments keep two steps.
pub const STIFFNESS_REFERENCE_BODY_M: f64 = 1.5;

/// Steps a frame of `p.frame_dt_s` needs so that each keeps `k h² / m` within the stiffness
/// bound ([`MAX_STIFFNESS_RATIO`], scaled down on a body smaller than
/// [`STIFFNESS_REFERENCE_BODY_M`]; `body_size_m` `None`: not scaled), for a cloth of median
/// particle mass `median_mass_kg`: at least 1, at most `step::MAX_SUBSTEPS`.
pub fn stiffness_steps(p: &SimParams, median_mass_kg: f32, body_size_m: Option<f32>) -> u32 {
    let k = p.stretch_stiffness_n_per_m.max(p.bend_stiffness_n_per_m) as f64;
    let m = median_mass_kg as f64;
    if !(k > 0.0 && m > 0.0 && k.is_finite()) {
        return 1;
    }
    let scale = body_size_m
        .filter(|l| l.is_finite() && *l > 0.0)
        .map_or(1.0, |l| (l as f64 / STIFFNESS_REFERENCE_BODY_M).min(1.0));
    // k (T / n)² / m <= R  <=>  n >= T sqrt(k / (R m))
    whole_steps(p.frame_dt_s as f64 * (k / (MAX_STIFFNESS_RATIO * scale * m)).sqrt())
}

/// Steps a frame needs in the non-continuous collision mode (Vassilev's: a particle found inside
/// goes back to where it was) so that a particle at `max_speed_m_per_s` moves at most the body
/// offset `epsilon_m` a step: a longer step can carry it through a thin part (a finger) and the
/// test then finds it out on the far side. The continuous mode needs no bound (its walk follows
/// the whole step). At least 1, at most `step::MAX_SUBSTEPS`.
pub fn travel_steps(p: &SimParams, max_speed_m_per_s: f32) -> u32 {
    if p.collision != crate::params::CollisionMode::Discrete {
        return 1;
    }
    let travel = p.epsilon_m.max(1e-4) as f64;
    whole_steps(p.frame_dt_s as f64 * max_speed_m_per_s as f64 / travel)
}

/// `n` steps rounded up, at least 1 and at most `step::MAX_SUBSTEPS` (also for an infinite or
/// NaN `n`: NaN reads as the most).
fn whole_steps(n: f64) -> u32 {
    let most = super::step::MAX_SUBSTEPS;
    if n.is_nan() {
        return most;
    }
    (n.ceil().min(most as f64) as u32).max(1)
}

/// Constraints per parallel task of the local step.
const CHUNK: usize = 4096;
/// Shortest constraint length that still has a direction, metres.
const MIN_LEN_M: f32 = 1e-9;
/// Marks an incident entry whose particle is the constraint's second end.
const J_END: u32 = 1 << 31;

use super::ConstraintKind as Kind;

/// One spring as a PD constraint between particles `i` and `j`.
#[derive(Debug, Clone, Copy)]
struct Constraint {
    i: u32,
    j: u32,
    /// Rest length, metres (0 for seams).
    rest_m: f32,
    /// Weight: the spring stiffness, newtons per metre.
    w: f32,
    kind: Kind,
}

/// The prefactored system of one topology, parameter set and step, cached between frames.
pub struct PdSolver {
    cons: Vec<Constraint>,
    /// `incident[offsets[i]..offsets[i + 1]]`: constraints touching particle `i`, ascending,
    /// [`J_END`] set where `i` is the second end.
    offsets: Vec<u32>,
    incident: Vec<u32>,
    /// `m_i / h²` (pinned: times [`PIN_MASS_FACTOR`]), kg/s².
    mass_h2: Vec<f32>,
    factor: Factor,
    /// What the factor was built for: topology fingerprint and pins, then step and
    /// stiffnesses.
    topology: TopologyKey,
    /// The step's length (its bits, seconds) and the stiffnesses.
    step: (u32, [u32; 4]),
    /// Scratch: each constraint's `w (p − A x)`, newtons.
    wp: Vec<Vec3>,
    /// Scratch: the right-hand side / the solved change, newtons / metres.
    rhs: Vec<Vec3>,
    /// Scratch: the two previous iterates (Chebyshev).
    prev_iter: Vec<Vec3>,
    prev_prev: Vec<Vec3>,
}

impl std::fmt::Debug for PdSolver {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PdSolver")
            .field("constraints", &self.cons.len())
            .field("particles", &self.mass_h2.len())
            .finish_non_exhaustive()
    }
}

fn pins_hash(cloth: &Cloth) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for (i, &p) in cloth.pinned.iter().enumerate() {
        if p {
            h ^= i as u64 + 1;
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    h
}

/// The part of a factor's key that depends on the cloth: topology fingerprint and pins (hashed
/// once a frame by the integrator, not at every step).
pub type TopologyKey = (u64, u64);

/// [`TopologyKey`] of `cloth`.
pub fn topology_key(cloth: &Cloth) -> TopologyKey {
    (super::xpbd::fingerprint(cloth), pins_hash(cloth))
}

/// The part of a factor's key that depends on the step and the parameters.
fn step_key(p: &SimParams, h_s: f32) -> (u32, [u32; 4]) {
    (
        h_s.to_bits(),
        [
            p.stretch_stiffness_n_per_m.to_bits(),
            p.bend_stiffness_n_per_m.to_bits(),
            p.seam_stiffness_n_per_m.to_bits(),
            p.seam_max_force_n.to_bits(),
        ],
    )
}

/// What one step's solve did.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SolveStats {
    /// Local-global iterations run.
    pub iterations: u32,
    /// Largest particle move of the last iteration, metres.
    pub last_change_m: f32,
}

impl PdSolver {
    /// Builds the constraints of `cloth` under `p` and factors the system matrix for steps of
    /// `h_s` seconds. Springs with zero stiffness are left out. Fails only if the matrix cannot
    /// be factored (it is positive definite for positive masses, so: out of memory).
    pub fn new(cloth: &Cloth, p: &SimParams, h_s: f32) -> Result<PdSolver, String> {
        let n = cloth.len();
        let valid = |i: u32, j: u32| i != j && (i as usize) < n && (j as usize) < n;
        let mut cons =
            Vec::with_capacity(cloth.stretch.len() + cloth.bend.len() + cloth.seams.len());
        let mut push = |i: u32, j: u32, rest_m: f32, w: f32, kind: Kind| {
            if w > 0.0 && w.is_finite() && valid(i, j) {
                cons.push(Constraint {
                    i,
                    j,
                    rest_m,
                    w,
                    kind,
                });
            }
        };
        for s in &cloth.stretch {
            push(
                s.i,
                s.j,
                s.rest_m,
                p.stretch_stiffness_n_per_m,
                Kind::Tension,
            );
        }
        for s in &cloth.bend {
            push(
                s.i,
                s.j,
                s.rest_m,
                p.bend_stiffness_n_per_m,
                Kind::Compression,
            );
        }
        for &[i, j] in &cloth.seams {
            push(i, j, 0.0, p.seam_stiffness_n_per_m, Kind::Seam);
        }
        // per-particle incidence, ascending constraint order
        let mut count = vec![0u32; n + 1];
        for c in &cons {
            count[c.i as usize + 1] += 1;
            count[c.j as usize + 1] += 1;
        }
        for k in 0..n {
            count[k + 1] += count[k];
        }
        let offsets = count;
        let mut fill = offsets.clone();
        let mut incident = vec![0u32; 2 * cons.len()];
        for (k, c) in cons.iter().enumerate() {
            for (v, tag) in [(c.i, 0), (c.j, J_END)] {
                incident[fill[v as usize] as usize] = k as u32 | tag;
                fill[v as usize] += 1;
            }
        }
        let inv_h2 = 1.0 / (h_s as f64 * h_s as f64);
        let mass_h2: Vec<f64> = cloth
            .mass
            .iter()
            .zip(&cloth.pinned)
            .map(|(&m, &pin)| m as f64 * inv_h2 * if pin { PIN_MASS_FACTOR } else { 1.0 })
            .collect();
        let mass_h2_f32: Vec<f32> = mass_h2.iter().map(|&m| m as f32).collect();
        // the matrix: diagonal masses plus each constraint's Laplacian block, duplicates summed
        let mut entries: Vec<(u32, u32, f64)> = Vec::with_capacity(n + 4 * cons.len());
        entries.extend(
            mass_h2
                .iter()
                .enumerate()
                .map(|(i, &m)| (i as u32, i as u32, m)),
        );
        // bend springs stay out of the matrix (see the module docs) unless they are stiff
        // against the stretch springs ([`BEND_IN_MATRIX_RATIO`]): they still act through the
        // right-hand side, so the fixed point is the same
        let bend_in = bend_in_matrix(p);
        for c in cons
            .iter()
            .filter(|c| bend_in || !matches!(c.kind, Kind::Compression))
        {
            let w = c.w as f64;
            entries.push((c.i, c.i, w));
            entries.push((c.j, c.j, w));
            entries.push((c.i, c.j, -w));
            entries.push((c.j, c.i, -w));
        }
        entries.sort_unstable_by_key(|&(r, c, _)| (c, r));
        let mut summed: Vec<Triplet<u32, u32, f64>> = Vec::with_capacity(entries.len() / 2);
        for (r, c, v) in entries {
            match summed.last_mut() {
                Some(t) if t.row == r && t.col == c => t.val += v,
                _ => summed.push(Triplet::new(r, c, v)),
            }
        }
        let triplets: Vec<Triplet<u32, u32, f32>> = summed
            .iter()
            .map(|t| Triplet::new(t.row, t.col, t.val as f32))
            .collect();
        let a = SparseColMat::<u32, f32>::try_new_from_triplets(n, n, &triplets)
            .map_err(|e| format!("projective dynamics matrix: {e:?}"))?;
        let factor = Factor::new(a.as_ref())?;
        Ok(PdSolver {
            wp: vec![Vec3::ZERO; cons.len()],
            cons,
            offsets,
            incident,
            mass_h2: mass_h2_f32,
            factor,
            topology: topology_key(cloth),
            step: step_key(p, h_s),
            rhs: vec![Vec3::ZERO; n],
            prev_iter: vec![Vec3::ZERO; n],
            prev_prev: vec![Vec3::ZERO; n],
        })
    }

    /// True when this factor was built for `cloth`'s topology, masses and pins, for `p`'s
    /// stiffnesses and for steps of `h_s` seconds.
    pub fn fits(&self, cloth: &Cloth, p: &SimParams, h_s: f32) -> bool {
        self.topology == topology_key(cloth) && self.fits_step(p, h_s)
    }

    /// True when this factor was built for a cloth of topology key `topology`.
    pub fn fits_topology(&self, topology: TopologyKey) -> bool {
        self.topology == topology
    }

    /// True when this factor was built for `p`'s stiffnesses and steps of `h_s` seconds (the
    /// cloth's side is [`PdSolver::fits_topology`]).
    pub fn fits_step(&self, p: &SimParams, h_s: f32) -> bool {
        self.step == step_key(p, h_s)
    }

    /// Number of constraints.
    pub fn constraint_count(&self) -> usize {
        self.cons.len()
    }

    /// The local step: every constraint's `w (p − A x)` from the iterate `x` (in parallel; each
    /// writes only its own entry).
    fn local(&mut self, x: &[Vec3], p: &SimParams) {
        let (k_seam, f_max) = (p.seam_stiffness_n_per_m, p.seam_max_force_n);
        self.wp
            .par_chunks_mut(CHUNK)
            .zip(self.cons.par_chunks(CHUNK))
            .for_each(|(out, cons)| {
                for (o, c) in out.iter_mut().zip(cons) {
                    let d = x[c.j as usize] - x[c.i as usize];
                    let len = d.length();
                    let q = match c.kind {
                        Kind::Tension if len > c.rest_m => d * (c.rest_m / len),
                        Kind::Compression if len < c.rest_m && len > MIN_LEN_M => {
                            d * (c.rest_m / len)
                        }
                        Kind::Seam if len > MIN_LEN_M => {
                            d * (1.0 - f_max / (k_seam * len)).max(0.0)
                        }
                        _ => d,
                    };
                    *o = c.w * (q - d);
                }
            });
    }

    /// The right-hand side of the change, `M (y − x) / h² + Σ w Aᵀ (p − A x)` (the negative
    /// gradient of the step's energy at `x`), gathered per particle in a fixed order.
    fn gather(&mut self, x: &[Vec3], y: &[Vec3]) {
        let (offsets, incident, wp, mass_h2) =
            (&self.offsets, &self.incident, &self.wp, &self.mass_h2);
        self.rhs
            .par_chunks_mut(CHUNK)
            .enumerate()
            .for_each(|(ci, out)| {
                for (k, o) in out.iter_mut().enumerate() {
                    let i = ci * CHUNK + k;
                    let mut b = mass_h2[i] * (y[i] - x[i]);
                    for &e in &incident[offsets[i] as usize..offsets[i + 1] as usize] {
                        let q = wp[(e & !J_END) as usize];
                        if e & J_END != 0 {
                            b += q;
                        } else {
                            b -= q;
                        }
                    }
                    *o = b;
                }
            });
    }

    /// Solves one implicit-Euler step: `x` holds the initial iterate on entry (the prediction
    /// `y`) and the solution on return. At most `max_iterations` local-global iterations.
    pub fn solve(
        &mut self,
        x: &mut [Vec3],
        y: &[Vec3],
        p: &SimParams,
        max_iterations: u32,
    ) -> SolveStats {
        let n = x.len();
        let mut stats = SolveStats::default();
        if n == 0 || self.mass_h2.len() != n {
            return stats;
        }
        self.prev_prev.copy_from_slice(x);
        let tolerance = tolerance_m(f32::from_bits(self.step.0));
        let mut omega = 1.0f64;
        for k in 0..max_iterations.max(1) {
            self.local(x, p);
            self.gather(x, y);
            self.factor.solve_in_place(&mut self.rhs);

            // Chebyshev weights: ω₁ = 1, ω₂ = 2 / (2 − ρ²), ωₖ₊₁ = 4 / (4 − ρ² ωₖ)
            let rho2 = CHEBYSHEV_RHO * CHEBYSHEV_RHO;
            omega = match k {
                0 => 1.0,
                1 => 2.0 / (2.0 - rho2),
                _ => 4.0 / (4.0 - rho2 * omega),
            };
            self.prev_iter.copy_from_slice(x);
            let mut change = 0.0f32;
            for ((xi, &d), &older) in x.iter_mut().zip(&self.rhs).zip(&self.prev_prev) {
                let solved = *xi + d;
                let next = if omega == 1.0 {
                    solved
                } else {
                    older + (solved - older) * omega as f32
                };
                change = change.max(next.distance_squared(*xi));
                *xi = next;
            }
            std::mem::swap(&mut self.prev_prev, &mut self.prev_iter);
            stats.iterations = k + 1;
            stats.last_change_m = change.sqrt();
            if stats.last_change_m < tolerance {
                break;
            }
        }
        stats
    }
}

/// Step 1: prediction. `v ← v / (1 + h·drag)`, `P' = P`, returns `y = P + h v + h² g·ease` into
/// `y` (pinned particles: `y = P`, zero velocity). `extra_drag_per_s` is the settling phase's.
pub fn predict(
    cloth: &mut Cloth,
    p: &SimParams,
    h_s: f32,
    gravity_scale: f32,
    extra_drag_per_s: f32,
    y: &mut Vec<Vec3>,
) {
    let g = Vec3::new(0.0, -p.gravity_m_per_s2 * gravity_scale, 0.0);
    let damp = 1.0 / (1.0 + h_s * (p.air_drag_per_s + extra_drag_per_s));
    y.clear();
    for i in 0..cloth.len() {
        cloth.prev[i] = cloth.pos[i];
        if cloth.pinned[i] {
            cloth.vel[i] = Vec3::ZERO;
            y.push(cloth.pos[i]);
            continue;
        }
        cloth.vel[i] *= damp;
        y.push(cloth.pos[i] + h_s * cloth.vel[i] + h_s * h_s * g);
    }
}

/// Fraction of `cloth`'s stretch springs strained beyond [`PLACEMENT_STRAIN`].
pub fn torn_fraction(cloth: &Cloth) -> f32 {
    let torn = cloth
        .stretch
        .iter()
        .filter(|s| {
            let len = cloth.pos[s.i as usize].distance(cloth.pos[s.j as usize]);
            len > (1.0 + PLACEMENT_STRAIN) * s.rest_m
        })
        .count();
    torn as f32 / cloth.stretch.len().max(1) as f32
}

/// True while a garment is being placed: before [`PLACEMENT_MAX_S`] simulated seconds, with
/// more than [`PLACEMENT_TORN_FRACTION`] of its stretch springs torn. A large step pulls a torn
/// edge's two ends straight at each other, through where the body is, and the continuous
/// collision stops them on the wrong side of an arm instead of letting them wrap around it, so
/// such frames take [`PLACEMENT_STEPS`] steps of one iteration ([`steps_and_iterations`]).
/// Measured on the default t-shirt: without them the largest strain stays at 12 and the p99
/// strain at rest at 0.55.
pub fn placing(cloth: &Cloth, t_s: f64) -> bool {
    t_s < PLACEMENT_MAX_S && torn_fraction(cloth) > PLACEMENT_TORN_FRACTION
}

/// Steps per frame and local-global iterations per step under `p` (before the stiffness bound,
/// [`stiffness_steps`], and the divergence guard's halvings): `pd_substeps` × `pd_iterations`,
/// or the placement phase's [`PLACEMENT_STEPS`] × 1 while `placing`.
pub fn steps_and_iterations(p: &SimParams, placing: bool) -> (u32, u32) {
    if placing {
        (PLACEMENT_STEPS.max(p.pd_substeps), 1)
    } else {
        (p.pd_substeps.max(1), p.pd_iterations.max(1))
    }
}

/// Extra drag of the settling phase at simulated time `t_s` (see the module docs), per second.
pub fn settle_drag_per_s(t_s: f64) -> f32 {
    if t_s < SETTLE_HOLD_S {
        SETTLE_DRAG_PER_S
    } else if t_s < SETTLE_S {
        SETTLE_DRAG_PER_S * ((SETTLE_S - t_s) / (SETTLE_S - SETTLE_HOLD_S)) as f32
    } else {
        0.0
    }
}

/// Step 3: `v = (x − P') / h`, `P = x` (pinned particles stay with zero velocity).
pub fn finish(cloth: &mut Cloth, x: &[Vec3], h_s: f32) {
    let inv_h = 1.0 / h_s;
    for (i, &xi) in x.iter().enumerate().take(cloth.len()) {
        if cloth.pinned[i] {
            cloth.pos[i] = cloth.prev[i];
            cloth.vel[i] = Vec3::ZERO;
        } else {
            cloth.pos[i] = xi;
            cloth.vel[i] = (xi - cloth.prev[i]) * inv_h;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cloth::Spring;

    /// Two particles 1 m apart joined by one spring of rest length 1 m, in the given role.
    fn pair(role: &str) -> Cloth {
        let mut c = Cloth::from_mesh(
            vec![Vec3::ZERO, Vec3::X, Vec3::new(0.5, 1.0, 0.0)],
            vec![[0, 1, 2]],
            1.0,
        );
        c.stretch.clear();
        c.bend.clear();
        c.mass = vec![0.001, 0.001, 0.001];
        let s = Spring {
            i: 0,
            j: 1,
            rest_m: 1.0,
        };
        match role {
            "stretch" => c.stretch.push(s),
            "bend" => c.bend.push(s),
            _ => c.seams.push([0, 1]),
        }
        c
    }

    /// One step with no velocity and no gravity from `x1` (particle 1's position): the new
    /// distance between the two particles.
    fn one_step(c: &mut Cloth, x1: Vec3, p: &SimParams, iterations: u32) -> f32 {
        c.pos[1] = x1;
        let h = p.frame_dt_s;
        let mut solver = PdSolver::new(c, p, h).expect("factor");
        let y = c.pos.clone();
        let mut x = y.clone();
        let s = solver.solve(&mut x, &y, p, iterations);
        assert!(s.iterations >= 1);
        x[0].distance(x[1])
    }

    #[test]
    fn stretch_springs_pull_only_in_tension() {
        let p = SimParams::default();
        let mut c = pair("stretch");
        // stretched 10 %: implicit Euler brings it most of the way back (k h² / m = 17)
        let len = one_step(&mut c, Vec3::new(1.1, 0.0, 0.0), &p, 50);
        assert!((1.0 - 1e-4..1.01).contains(&len), "{len}");
        // compressed 10 %: no force, nothing moves
        let len = one_step(&mut c, Vec3::new(0.9, 0.0, 0.0), &p, 50);
        assert!((len - 0.9).abs() < 1e-6, "{len}");
    }

    #[test]
    fn bend_springs_push_only_in_compression() {
        let p = SimParams::default();
        let mut c = pair("bend");
        let len = one_step(&mut c, Vec3::new(0.9, 0.0, 0.0), &p, 50);
        assert!(len > 0.9 && len <= 1.0 + 1e-4, "{len}");
        let len = one_step(&mut c, Vec3::new(1.1, 0.0, 0.0), &p, 50);
        assert!((len - 1.1).abs() < 1e-6, "{len}");
    }

    #[test]
    fn seam_force_is_clamped_like_the_explicit_seam_spring() {
        let p = SimParams::default();
        let mut c = pair("seam");
        // 1 m apart: the force is clamped at f_max, so converged each particle (1 g) moves
        // f_max h² / m in one step; the clamped (linear) energy converges slowly under the
        // seam's full matrix weight, so the iterations approach that from below and never pass
        let len = one_step(&mut c, Vec3::X, &p, 50);
        let most = p.seam_max_force_n * p.frame_dt_s * p.frame_dt_s / 0.001;
        let moved = 0.5 * (1.0 - len);
        assert!(
            moved > 0.5 * most && moved <= most * (1.0 + 1e-3),
            "moved {moved} m, clamp allows {most} m"
        );
        // an unclamped seam (stiffness × gap under f_max) would have moved 40x farther
        assert!(moved < 0.1 * p.seam_stiffness_n_per_m * 0.5 * p.frame_dt_s.powi(2) / 0.001);
    }

    #[test]
    fn the_early_exit_tightens_with_the_step_squared() {
        assert_eq!(tolerance_m(TOLERANCE_STEP_S), TOLERANCE_M);
        // a longer step keeps the tolerance, a step a tenth as long exits at a hundredth
        assert_eq!(tolerance_m(4.0 * TOLERANCE_STEP_S), TOLERANCE_M);
        let tenth = tolerance_m(0.1 * TOLERANCE_STEP_S);
        assert!(
            (tenth - 0.01 * TOLERANCE_M).abs() < 1e-9 * TOLERANCE_M.max(1.0),
            "{tenth}"
        );
    }

    #[test]
    fn the_travel_bound_acts_in_the_non_continuous_mode_only() {
        use crate::params::CollisionMode;
        let p = SimParams {
            collision: CollisionMode::Discrete,
            ..SimParams::default()
        };
        // 20 m/s over a 1/60 s frame is 333 mm: 67 steps of at most ε = 5 mm
        let n = travel_steps(&p, 20.0);
        assert_eq!(n, (p.frame_dt_s * 20.0 / p.epsilon_m).ceil() as u32);
        assert!(n >= 60, "{n}");
        assert_eq!(travel_steps(&p, 0.0), 1);
        assert_eq!(
            travel_steps(&p, f32::INFINITY),
            crate::cloth::step::MAX_SUBSTEPS
        );
        let continuous = SimParams {
            collision: CollisionMode::Continuous,
            ..p.clone()
        };
        assert_eq!(travel_steps(&continuous, 20.0), 1);
    }

    #[test]
    fn the_stiffness_bound_adds_steps_only_past_its_ratio() {
        let p = SimParams::default();
        let ratio = |m: f32, n: u32| {
            let k = p.stretch_stiffness_n_per_m.max(p.bend_stiffness_n_per_m) as f64;
            k * (p.frame_dt_s as f64 / n as f64).powi(2) / m as f64
        };
        // a garment-like particle (ratio 500 at two steps) on a human body keeps two steps
        let m_garment = (ratio(1.0, 2) / 500.0) as f32;
        let human = Some(1.8);
        assert_eq!(stiffness_steps(&p, m_garment, human), 2);
        assert_eq!(stiffness_steps(&p, m_garment, None), 2);
        // a hundredth of the mass: ten times the steps, and the ratio is kept at every count
        for m in [m_garment / 100.0, m_garment / 3.0, 1e-9] {
            let n = stiffness_steps(&p, m, human);
            assert!(
                ratio(m, n) <= MAX_STIFFNESS_RATIO + 1e-6,
                "{m} kg: {n} steps"
            );
            assert!(
                n == 1 || ratio(m, n - 1) > MAX_STIFFNESS_RATIO,
                "{m} kg: {n} steps"
            );
        }
        assert_eq!(stiffness_steps(&p, m_garment / 100.0, human), 20);
        // a body a hundredth of the reference size: the ratio allowed is a hundredth
        let tiny = Some((STIFFNESS_REFERENCE_BODY_M / 100.0) as f32);
        assert_eq!(stiffness_steps(&p, m_garment, tiny), 20);
        // a stiffer bend spring counts as well
        let stiff_bend = SimParams {
            bend_stiffness_n_per_m: 6000.0,
            ..p.clone()
        };
        assert_eq!(stiffness_steps(&stiff_bend, m_garment, human), 20);
        // no mass or no stiffness: no bound; absurd values stay within the step cap
        assert_eq!(stiffness_steps(&p, 0.0, human), 1);
        let soft = SimParams {
            stretch_stiffness_n_per_m: 0.0,
            bend_stiffness_n_per_m: 0.0,
            ..p.clone()
        };
        assert_eq!(stiffness_steps(&soft, m_garment, tiny), 1);
        assert_eq!(
            stiffness_steps(&p, f32::MIN_POSITIVE, human),
            super::super::step::MAX_SUBSTEPS
        );
    }

    #[test]
    fn the_factor_is_rebuilt_when_the_step_or_a_stiffness_changes() {
        let c = pair("stretch");
        let p = SimParams::default();
        let s = PdSolver::new(&c, &p, 0.01).expect("factor");
        assert!(s.fits(&c, &p, 0.01));
        assert!(!s.fits(&c, &p, 0.005));
        let stiffer = SimParams {
            stretch_stiffness_n_per_m: 120.0,
            ..p.clone()
        };
        assert!(!s.fits(&c, &stiffer, 0.01));
        // friction does not enter the matrix
        let slippery = SimParams { friction: 0.1, ..p };
        assert!(s.fits(&c, &slippery, 0.01));
    }
}
