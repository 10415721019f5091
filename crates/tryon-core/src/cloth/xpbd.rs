//! A second integrator behind the same springs and collision: XPBD with small steps (Macklin et
//! al. 2019, "Small Steps in Physics Simulation"), because explicit Euler's stability bound
//! needs ~143 substeps per frame on the default garment (issue "Performance").
//!
//! Each frame is split into `xpbd_substeps` substeps of `h = frame_dt_s / n`, each with one
//! constraint iteration (the multipliers start at zero every substep):
//!
//! 1. `v += h (g·ease - drag·v)`, `P' = P`, `P = P' + h v` (pinned particles stay);
//! 2. one Gauss–Seidel pass over the constraints made from the cloth's springs, with
//!    compliance `α = 1/k` (metres per newton) from the same stiffness parameters, so that a
//!    converged solve reaches the same elastic equilibrium as the explicit springs:
//!    - stretch springs: `C = |x_j - x_i| - L`, active only when `C > 0` (tension only);
//!    - bend springs: the same `C`, active only when `C < 0` (compression only);
//!    - seams: `C = |x_j - x_i|` (zero rest length), the force `|λ|/h²` clamped at
//!      `seam_max_force_n` like the explicit seam spring;
//!
//!    `Δλ = (-C - γ ∇C·(x - P')) / ((1 + γ) Σ w |∇C|² + α/h²)`, `γ = α β / h`, where `β` is the
//!    explicit spring's damping coefficient (`spring_damping_ratio` of critical);
//! 3. `v = (P - P') / h`;
//! 4. (the frame pipeline's collide stage, `sim`) the same collision as every integrator,
//!    continuous between `P'` and the solved `P` (or discrete).
//!
//! The constraints are graph-coloured (no two constraints of one colour share a particle) and
//! the colours are solved one after another: within a colour every constraint reads and writes
//! only its own two particles, so solving a colour in parallel gives exactly the serial result
//! and the drape does not depend on the thread count.

use super::Cloth;
use crate::params::SimParams;
use glam::Vec3;
use rayon::prelude::*;

/// Colours tracked per particle with a bit mask; constraints that find all of them taken go to
/// a last, serially solved group (cloth meshes need about 20).
const MAX_COLOURS: usize = 64;
/// Constraints per parallel task; smaller colours are solved on the calling thread.
const PAR_CHUNK: usize = 2048;
/// Shortest constraint length that still has a direction, metres.
const MIN_LEN_M: f32 = 1e-9;

use super::ConstraintKind as Kind;

/// One distance constraint between particles `i` and `j`.
#[derive(Debug, Clone, Copy)]
struct Constraint {
    i: u32,
    j: u32,
    /// Rest length, metres (0 for seams).
    rest_m: f32,
    /// Compliance `α = 1/k`, metres per newton.
    compliance_m_per_n: f32,
    /// `α β` (seconds): the damping coefficient `β` (N·s/m) times the compliance; divided by
    /// the substep it gives XPBD's `γ`.
    damping_s: f32,
    kind: Kind,
}

/// The coloured constraints of one cloth topology and parameter set, cached between frames.
#[derive(Debug, Clone)]
pub struct XpbdSolver {
    /// Constraints, sorted by colour.
    cons: Vec<Constraint>,
    /// `cons[colours[c]..colours[c + 1]]` is colour `c`; the last group may share particles and
    /// is solved serially.
    colours: Vec<usize>,
    /// Whether the last group is the serial overflow group.
    overflow: bool,
    /// Fingerprint of the topology, rest lengths and masses the solver was built for.
    key: u64,
    /// The parameters it was built for.
    params: SimParams,
    /// Scratch: the correction `Δλ ∇C` of every constraint of the colour being solved.
    corr: Vec<Vec3>,
}

/// FNV-1a over 32-bit words.
pub(super) fn fingerprint(cloth: &Cloth) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |w: u32| {
        h ^= w as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    };
    eat(cloth.len() as u32);
    for m in &cloth.mass {
        eat(m.to_bits());
    }
    for springs in [&cloth.stretch, &cloth.bend] {
        eat(springs.len() as u32);
        for s in springs.iter() {
            eat(s.i);
            eat(s.j);
            eat(s.rest_m.to_bits());
        }
    }
    eat(cloth.seams.len() as u32);
    for &[i, j] in &cloth.seams {
        eat(i);
        eat(j);
    }
    h
}

impl XpbdSolver {
    /// Builds the constraints of `cloth` under `p` and colours them (greedy, in spring order:
    /// stretch, bend, seams; deterministic). Springs with zero stiffness are left out.
    pub fn new(cloth: &Cloth, p: &SimParams) -> XpbdSolver {
        let n = cloth.len();
        let mut raw =
            Vec::with_capacity(cloth.stretch.len() + cloth.bend.len() + cloth.seams.len());
        let valid = |i: u32, j: u32| i != j && (i as usize) < n && (j as usize) < n;
        let mut push_spring = |i: u32, j: u32, rest_m: f32, k: f32, kind: Kind, ratio: f32| {
            if k <= 0.0 || !valid(i, j) {
                return;
            }
            let (mi, mj) = (cloth.mass[i as usize], cloth.mass[j as usize]);
            let mu = mi * mj / (mi + mj);
            // the explicit spring's damping coefficient, N·s/m (step::damping_coeffs)
            let beta = ratio * 2.0 * (k * mu).sqrt();
            raw.push(Constraint {
                i,
                j,
                rest_m,
                compliance_m_per_n: 1.0 / k,
                damping_s: beta / k,
                kind,
            });
        };
        for s in &cloth.stretch {
            push_spring(
                s.i,
                s.j,
                s.rest_m,
                p.stretch_stiffness_n_per_m,
                Kind::Tension,
                p.spring_damping_ratio,
            );
        }
        for s in &cloth.bend {
            push_spring(
                s.i,
                s.j,
                s.rest_m,
                p.bend_stiffness_n_per_m,
                Kind::Compression,
                p.spring_damping_ratio,
            );
        }
        // the explicit seam spring has no damping
        for &[i, j] in &cloth.seams {
            push_spring(i, j, 0.0, p.seam_stiffness_n_per_m, Kind::Seam, 0.0);
        }
        // greedy colouring with a per-particle mask of colours already used
        let mut used = vec![0u64; n];
        let mut colour_of = Vec::with_capacity(raw.len());
        let mut overflow = false;
        for c in &raw {
            let taken = used[c.i as usize] | used[c.j as usize];
            let col = (!taken).trailing_zeros() as usize;
            if col < MAX_COLOURS {
                used[c.i as usize] |= 1 << col;
                used[c.j as usize] |= 1 << col;
                colour_of.push(col);
            } else {
                overflow = true;
                colour_of.push(MAX_COLOURS);
            }
        }
        let groups = colour_of.iter().copied().max().map_or(0, |m| m + 1);
        let mut count = vec![0usize; groups];
        for &c in &colour_of {
            count[c] += 1;
        }
        // drop empty colours (only the overflow index can leave a gap) and keep the order
        let mut colours = vec![0usize];
        let mut start = vec![0usize; groups];
        for (c, &k) in count.iter().enumerate() {
            if k > 0 {
                start[c] = *colours.last().unwrap_or(&0);
                colours.push(start[c] + k);
            }
        }
        let mut cons = raw.clone();
        let mut next = start;
        for (c, &col) in raw.iter().zip(&colour_of) {
            cons[next[col]] = *c;
            next[col] += 1;
        }
        XpbdSolver {
            corr: vec![Vec3::ZERO; cons.len()],
            cons,
            colours,
            overflow,
            key: fingerprint(cloth),
            params: p.clone(),
        }
    }

    /// True when this solver was built for `cloth`'s current topology and masses and for `p`.
    pub fn fits(&self, cloth: &Cloth, p: &SimParams) -> bool {
        self.params == *p && self.key == fingerprint(cloth)
    }

    /// Number of colour groups (the last may be the serial overflow group).
    pub fn colour_count(&self) -> usize {
        self.colours.len() - 1
    }

    /// Number of constraints.
    pub fn constraint_count(&self) -> usize {
        self.cons.len()
    }

    /// One Gauss–Seidel pass over every constraint for a substep of `h_s` seconds. `prev`
    /// holds the positions at the start of the substep (for damping); pinned particles do not
    /// move.
    pub fn solve(
        &mut self,
        pos: &mut [Vec3],
        prev: &[Vec3],
        inv_mass: &[f32],
        h_s: f32,
        p: &SimParams,
    ) {
        let inv_h2 = 1.0 / (h_s * h_s);
        let max_lambda = p.seam_max_force_n * h_s * h_s;
        let groups = self.colour_count();
        for g in 0..groups {
            let range = self.colours[g]..self.colours[g + 1];
            if self.overflow && g + 1 == groups {
                // particles may repeat: solve serially
                for c in &self.cons[range] {
                    let d = correction(c, pos, prev, inv_mass, h_s, inv_h2, max_lambda);
                    apply(c, d, pos, inv_mass);
                }
                continue;
            }
            let cons = &self.cons[range.clone()];
            let corr = &mut self.corr[range];
            {
                let pos: &[Vec3] = pos;
                let one = |(c, d): (&Constraint, &mut Vec3)| {
                    *d = correction(c, pos, prev, inv_mass, h_s, inv_h2, max_lambda);
                };
                if cons.len() >= 2 * PAR_CHUNK {
                    cons.par_iter()
                        .zip(corr.par_iter_mut())
                        .with_min_len(PAR_CHUNK)
                        .for_each(one);
                } else {
                    cons.iter().zip(corr.iter_mut()).for_each(one);
                }
            }
            // no two constraints of a colour share a particle: the order of these writes does
            // not matter, and each reads only what it wrote itself
            for (c, d) in cons.iter().zip(corr.iter()) {
                apply(c, *d, pos, inv_mass);
            }
        }
    }
}

/// `Δλ ∇_j C` of one constraint (zero when inactive): `x_j += w_j ·`, `x_i -= w_i ·` it.
#[inline]
fn correction(
    c: &Constraint,
    pos: &[Vec3],
    prev: &[Vec3],
    inv_mass: &[f32],
    h_s: f32,
    inv_h2: f32,
    max_lambda: f32,
) -> Vec3 {
    let (i, j) = (c.i as usize, c.j as usize);
    let (wi, wj) = (inv_mass[i], inv_mass[j]);
    let w = wi + wj;
    if w <= 0.0 {
        return Vec3::ZERO;
    }
    let d = pos[j] - pos[i];
    let len = d.length();
    if len <= MIN_LEN_M {
        return Vec3::ZERO;
    }
    let cval = len - c.rest_m;
    let active = match c.kind {
        Kind::Tension => cval > 0.0,
        Kind::Compression => cval < 0.0,
        Kind::Seam => true,
    };
    if !active {
        return Vec3::ZERO;
    }
    let n = d / len;
    let alpha = c.compliance_m_per_n * inv_h2;
    let gamma = c.damping_s / h_s;
    let rel = n.dot((pos[j] - prev[j]) - (pos[i] - prev[i]));
    let mut dl = (-cval - gamma * rel) / ((1.0 + gamma) * w + alpha);
    if c.kind == Kind::Seam {
        dl = dl.clamp(-max_lambda, max_lambda);
    }
    dl * n
}

#[inline]
fn apply(c: &Constraint, d: Vec3, pos: &mut [Vec3], inv_mass: &[f32]) {
    let (i, j) = (c.i as usize, c.j as usize);
    pos[i] -= inv_mass[i] * d;
    pos[j] += inv_mass[j] * d;
}

/// Inverse masses (1/kg), zero for frozen particles (pinned, or asleep: `frozen[i]`).
pub fn inverse_masses(cloth: &Cloth, frozen: &[bool], out: &mut Vec<f32>) {
    out.clear();
    out.extend(cloth.mass.iter().zip(frozen).map(
        |(m, &f)| {
            if f || *m <= 0.0 {
                0.0
            } else {
                1.0 / m
            }
        },
    ));
}

/// Step 1: external forces and prediction, `v += h (g·gravity_scale - drag·v)`, `P' = P`,
/// `P += h v`. Frozen particles (pinned or asleep) keep their position and get zero velocity.
pub fn predict(cloth: &mut Cloth, p: &SimParams, h_s: f32, gravity_scale: f32, frozen: &[bool]) {
    let g = Vec3::new(0.0, -p.gravity_m_per_s2 * gravity_scale, 0.0);
    let drag = p.air_drag_per_s;
    for (i, &f) in frozen.iter().enumerate().take(cloth.len()) {
        cloth.prev[i] = cloth.pos[i];
        if f {
            cloth.vel[i] = Vec3::ZERO;
            continue;
        }
        let v = cloth.vel[i];
        cloth.vel[i] = v + h_s * (g - drag * v);
        cloth.pos[i] += h_s * cloth.vel[i];
    }
}

/// Step 3: velocities from the solved positions, `v = (P - P') / h` (frozen: zero).
pub fn update_velocities(cloth: &mut Cloth, h_s: f32, frozen: &[bool]) {
    let inv_h = 1.0 / h_s;
    for (i, &f) in frozen.iter().enumerate().take(cloth.len()) {
        cloth.vel[i] = if f {
            Vec3::ZERO
        } else {
            (cloth.pos[i] - cloth.prev[i]) * inv_h
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cloth::Spring;

    /// Two free particles 1 m apart (a degenerate triangle's cloth with its springs replaced).
    fn pair() -> Cloth {
        let mut c = Cloth::from_mesh(
            vec![Vec3::ZERO, Vec3::X, Vec3::new(0.5, 1.0, 0.0)],
            vec![[0, 1, 2]],
            1.0,
        );
        c.stretch.clear();
        c.bend.clear();
        c.mass = vec![0.1, 0.1, 0.1];
        c
    }

    fn one_solve(c: &mut Cloth, p: &SimParams, h: f32) {
        let solver = &mut XpbdSolver::new(c, p);
        let mut w = Vec::new();
        inverse_masses(c, &c.pinned, &mut w);
        c.prev.copy_from_slice(&c.pos);
        let mut pos = c.pos.clone();
        solver.solve(&mut pos, &c.prev, &w, h, p);
        c.pos = pos;
    }

    #[test]
    fn stretch_constraint_pulls_back_only_in_tension() {
        let p = SimParams::default();
        let h = p.frame_dt_s / 10.0;
        let spring = Spring {
            i: 0,
            j: 1,
            rest_m: 1.0,
        };
        // stretched 10 %: one XPBD step leaves C' = C α̃ / (w + α̃) (no velocity, no damping)
        let mut c = pair();
        c.stretch.push(spring);
        c.pos[1] = Vec3::new(1.1, 0.0, 0.0);
        one_solve(&mut c, &p, h);
        let alpha = 1.0 / (p.stretch_stiffness_n_per_m * h * h);
        let w = 2.0 / 0.1;
        let expect = 1.0 + 0.1 * alpha / (w + alpha);
        let len = c.pos[0].distance(c.pos[1]);
        assert!((len - expect).abs() < 1e-5, "{len} vs {expect}");
        assert!(len < 1.1 && len > 1.0);
        // the centre of mass stays
        assert!((0.5 * (c.pos[0] + c.pos[1]) - Vec3::new(0.55, 0.0, 0.0)).length() < 1e-6);
        // compressed 10 %: left alone
        let mut c = pair();
        c.stretch.push(spring);
        c.pos[1] = Vec3::new(0.9, 0.0, 0.0);
        one_solve(&mut c, &p, h);
        assert_eq!(c.pos[1], Vec3::new(0.9, 0.0, 0.0));
        assert_eq!(c.pos[0], Vec3::ZERO);
    }

    #[test]
    fn bend_constraint_pushes_only_in_compression() {
        let p = SimParams::default();
        let h = p.frame_dt_s / 10.0;
        let spring = Spring {
            i: 0,
            j: 1,
            rest_m: 1.0,
        };
        let mut c = pair();
        c.bend.push(spring);
        c.pos[1] = Vec3::new(0.9, 0.0, 0.0);
        one_solve(&mut c, &p, h);
        let alpha = 1.0 / (p.bend_stiffness_n_per_m * h * h);
        let expect = 1.0 - 0.1 * alpha / (20.0 + alpha);
        let len = c.pos[0].distance(c.pos[1]);
        assert!((len - expect).abs() < 1e-5, "{len} vs {expect}");
        assert!(len > 0.9 && len < 1.0);
        let mut c = pair();
        c.bend.push(spring);
        c.pos[1] = Vec3::new(1.1, 0.0, 0.0);
        one_solve(&mut c, &p, h);
        assert_eq!(c.pos[1], Vec3::new(1.1, 0.0, 0.0));
    }

    #[test]
    fn seam_force_is_clamped_and_pinned_particles_stay() {
        let p = SimParams::default();
        let h = p.frame_dt_s / 10.0;
        let mut c = pair();
        c.seams.push([0, 1]);
        c.pinned[1] = true;
        c.pos[1] = Vec3::new(0.5, 0.0, 0.0);
        one_solve(&mut c, &p, h);
        assert_eq!(c.pos[1], Vec3::new(0.5, 0.0, 0.0));
        // |Δλ| <= f_max h², so particle 0 (w = 10 /kg) moves at most w f_max h² (toward 1)
        let moved = c.pos[0].x;
        let most = 10.0 * p.seam_max_force_n * h * h;
        assert!(
            moved > 0.0 && moved <= most * (1.0 + 1e-4),
            "{moved} vs {most}"
        );
        assert!(
            (moved - most).abs() < 1e-4 * most,
            "clamp reached: {moved} vs {most}"
        );
    }

    #[test]
    fn colouring_separates_constraints_sharing_a_particle() {
        let mut pos = Vec::new();
        for y in 0..12 {
            for x in 0..12 {
                pos.push(Vec3::new(x as f32 * 0.01, 0.0, y as f32 * 0.01));
            }
        }
        let mut tris = Vec::new();
        for y in 0..11u32 {
            for x in 0..11u32 {
                let i = y * 12 + x;
                tris.push([i, i + 12, i + 1]);
                tris.push([i + 1, i + 12, i + 13]);
            }
        }
        let mut c = Cloth::from_mesh(pos, tris, 0.15);
        c.seams.push([0, 143]);
        let s = XpbdSolver::new(&c, &SimParams::default());
        assert_eq!(s.constraint_count(), c.stretch.len() + c.bend.len() + 1);
        assert!(!s.overflow);
        assert!(s.colour_count() < 30, "{} colours", s.colour_count());
        for g in 0..s.colour_count() {
            let mut seen = vec![false; c.len()];
            for k in &s.cons[s.colours[g]..s.colours[g + 1]] {
                for v in [k.i, k.j] {
                    assert!(!seen[v as usize], "colour {g} uses particle {v} twice");
                    seen[v as usize] = true;
                }
            }
        }
        assert!(s.fits(&c, &SimParams::default()));
        c.stretch[3].rest_m *= 1.01;
        assert!(!s.fits(&c, &SimParams::default()));
    }
}
