//! Time integration: the explicit stability bound that picks the step (automatic substeps),
//! force accumulation, and symplectic Euler, Eq. (1).
//!
//! Stability: for one degree of freedom `x'' = -ω² x - γ x'`, symplectic Euler is stable iff
//! `ω² h² + 2 γ h < 4`, i.e. `h < (-γ + sqrt(γ² + 4 ω²)) / ω²`. The cloth's largest `ω²` and
//! `γ` are bounded with Gershgorin's theorem on `M^-1/2 K M^-1/2` (and the same for damping):
//! `ω²_max <= max_i Σ_j k_ij (1/m_i + 1/sqrt(m_i m_j))`. The step is a safety fraction of that
//! bound, capped by `max_step_s`, and the frame is split into equal substeps. Power iteration
//! on the same operator tightens the Gershgorin bound (taken when smaller, with a 15 % margin).

use super::layout::{ForceLayout, SpringRow, J_END};
use super::{Cloth, Spring};
use crate::params::SimParams;
use glam::Vec3;
use rayon::prelude::*;

/// Step size and per-spring damping coefficients for one cloth and parameter set.
#[derive(Debug, Clone, PartialEq)]
pub struct StepPlan {
    /// Integration step, seconds.
    pub dt_s: f32,
    /// Steps per frame (`frame_dt_s / dt_s`).
    pub substeps: u32,
    /// The stability bound itself (before the safety factor), seconds.
    pub bound_s: f32,
    /// Damping coefficient of each stretch spring, N·s/m.
    pub stretch_c: Vec<f32>,
    /// Damping coefficient of each bend spring, N·s/m.
    pub bend_c: Vec<f32>,
    /// The springs packed for the optimised solver (built for the cloth the plan was made for).
    pub layout: ForceLayout,
    /// Median particle mass, kg (0 for an empty cloth): the large-step integrator's bound
    /// (`pd::stiffness_steps`) reads it.
    pub median_mass_kg: f32,
}

/// Most substeps a frame may take; parameters are range-checked so this is never reached by a
/// valid setting, it only keeps a corrupted one from hanging the program.
pub const MAX_SUBSTEPS: u32 = 20_000;

fn damping_coeffs(springs: &[Spring], mass: &[f32], k: f32, ratio: f32) -> Vec<f32> {
    springs
        .iter()
        .map(|s| {
            let (mi, mj) = (mass[s.i as usize], mass[s.j as usize]);
            let mu = mi * mj / (mi + mj);
            ratio * 2.0 * (k * mu).sqrt()
        })
        .collect()
}

/// Safety factor on the power-iteration eigenvalue estimate (it converges from below).
const POWER_MARGIN: f64 = 1.15;
/// Power iterations: enough for the estimate to be within a few per cent on cloth meshes.
const POWER_ITERATIONS: usize = 40;

/// Largest eigenvalue of `M^-1/2 K M^-1/2` for springs `(i, j, k)` acting along their current
/// directions (the linearised stiffness of all springs active), by power iteration.
fn largest_eigenvalue(cloth: &Cloth, springs: &[(u32, u32, f64)]) -> f64 {
    let n = cloth.len();
    if n == 0 || springs.is_empty() {
        return 0.0;
    }
    let inv_sqrt_m: Vec<f64> = cloth
        .mass
        .iter()
        .map(|m| 1.0 / (*m as f64).sqrt())
        .collect();
    let dirs: Vec<[f64; 3]> = springs
        .iter()
        .map(|&(i, j, _)| {
            let d = (cloth.pos[j as usize] - cloth.pos[i as usize]).normalize_or(Vec3::X);
            [d.x as f64, d.y as f64, d.z as f64]
        })
        .collect();
    // a deterministic, high-frequency start vector (the stiffest modes alternate sign)
    let mut v: Vec<[f64; 3]> = (0..n)
        .map(|i| {
            let h = (i as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 40;
            let a = (h % 1000) as f64 / 1000.0 - 0.5;
            [a + 0.5, -a + 0.25, 0.5 * a - 0.3]
        })
        .collect();
    let mut w = vec![[0.0f64; 3]; n];
    let mut lambda = 0.0;
    for _ in 0..POWER_ITERATIONS {
        let norm = v
            .iter()
            .map(|x| x[0] * x[0] + x[1] * x[1] + x[2] * x[2])
            .sum::<f64>()
            .sqrt();
        if norm <= 0.0 {
            return lambda;
        }
        v.iter_mut()
            .for_each(|x| x.iter_mut().for_each(|c| *c /= norm));
        w.iter_mut().for_each(|x| *x = [0.0; 3]);
        for (&(i, j, k), d) in springs.iter().zip(&dirs) {
            let (i, j) = (i as usize, j as usize);
            // y = M^-1/2 v; f = k d d^T (y_i - y_j); w_i += M^-1/2 f, w_j -= M^-1/2 f
            let dy = [
                v[i][0] * inv_sqrt_m[i] - v[j][0] * inv_sqrt_m[j],
                v[i][1] * inv_sqrt_m[i] - v[j][1] * inv_sqrt_m[j],
                v[i][2] * inv_sqrt_m[i] - v[j][2] * inv_sqrt_m[j],
            ];
            let s = k * (d[0] * dy[0] + d[1] * dy[1] + d[2] * dy[2]);
            for c in 0..3 {
                w[i][c] += inv_sqrt_m[i] * s * d[c];
                w[j][c] -= inv_sqrt_m[j] * s * d[c];
            }
        }
        lambda = v
            .iter()
            .zip(&w)
            .map(|(a, b)| a[0] * b[0] + a[1] * b[1] + a[2] * b[2])
            .sum::<f64>();
        std::mem::swap(&mut v, &mut w);
    }
    lambda
}

/// Chooses the step from the explicit stability bound (see the module docs).
pub fn stable_step(cloth: &Cloth, p: &SimParams) -> StepPlan {
    let n = cloth.len();
    let stretch_c = damping_coeffs(
        &cloth.stretch,
        &cloth.mass,
        p.stretch_stiffness_n_per_m,
        p.spring_damping_ratio,
    );
    let bend_c = damping_coeffs(
        &cloth.bend,
        &cloth.mass,
        p.bend_stiffness_n_per_m,
        p.spring_damping_ratio,
    );
    let mut kk = vec![0.0f64; n]; // Gershgorin row sums for stiffness
    let mut cc = vec![0.0f64; n]; // and for damping
    let mut add = |i: u32, j: u32, k: f32, c: f32| {
        let (mi, mj) = (cloth.mass[i as usize] as f64, cloth.mass[j as usize] as f64);
        let off = 1.0 / (mi * mj).sqrt();
        kk[i as usize] += k as f64 * (1.0 / mi + off);
        kk[j as usize] += k as f64 * (1.0 / mj + off);
        cc[i as usize] += c as f64 * (1.0 / mi + off);
        cc[j as usize] += c as f64 * (1.0 / mj + off);
    };
    for (s, &c) in cloth.stretch.iter().zip(&stretch_c) {
        add(s.i, s.j, p.stretch_stiffness_n_per_m, c);
    }
    for (s, &c) in cloth.bend.iter().zip(&bend_c) {
        add(s.i, s.j, p.bend_stiffness_n_per_m, c);
    }
    for &[i, j] in &cloth.seams {
        add(i, j, p.seam_stiffness_n_per_m, 0.0);
    }
    // Gershgorin is a guaranteed bound; power iteration on the same operator gives the actual
    // largest eigenvalue (from below), which we inflate by POWER_MARGIN. Take the smaller.
    let gersh_w2 = kk.iter().cloned().fold(0.0f64, f64::max);
    let gersh_g = cc.iter().cloned().fold(0.0f64, f64::max);
    let ks: Vec<(u32, u32, f64)> = cloth
        .stretch
        .iter()
        .map(|s| (s.i, s.j, p.stretch_stiffness_n_per_m as f64))
        .chain(
            cloth
                .bend
                .iter()
                .map(|s| (s.i, s.j, p.bend_stiffness_n_per_m as f64)),
        )
        .chain(
            cloth
                .seams
                .iter()
                .map(|&[i, j]| (i, j, p.seam_stiffness_n_per_m as f64)),
        )
        .collect();
    let cs: Vec<(u32, u32, f64)> = cloth
        .stretch
        .iter()
        .zip(&stretch_c)
        .map(|(s, c)| (s.i, s.j, *c as f64))
        .chain(
            cloth
                .bend
                .iter()
                .zip(&bend_c)
                .map(|(s, c)| (s.i, s.j, *c as f64)),
        )
        .collect();
    let w2 = gersh_w2.min(POWER_MARGIN * largest_eigenvalue(cloth, &ks));
    let g = gersh_g.min(POWER_MARGIN * largest_eigenvalue(cloth, &cs)) + p.air_drag_per_s as f64;
    let bound = if w2 > 0.0 {
        (-g + (g * g + 4.0 * w2).sqrt()) / w2
    } else if g > 0.0 {
        2.0 / g
    } else {
        f64::INFINITY
    };
    let h = (bound * p.step_safety as f64)
        .min(p.max_step_s as f64)
        .max(1e-9);
    let substeps = ((p.frame_dt_s as f64 / h).ceil() as u32).clamp(1, MAX_SUBSTEPS);
    let mut masses = cloth.mass.clone();
    let median_mass_kg = if masses.is_empty() {
        0.0
    } else {
        let mid = masses.len() / 2;
        *masses.select_nth_unstable_by(mid, f32::total_cmp).1
    };
    StepPlan {
        median_mass_kg,
        dt_s: p.frame_dt_s / substeps as f32,
        substeps,
        bound_s: bound.min(f32::MAX as f64) as f32,
        layout: ForceLayout::new(cloth, &stretch_c, &bend_c),
        stretch_c,
        bend_c,
    }
}

/// The straightforward serial solver, kept verbatim for side-by-side measurement and as the
/// oracle of the optimised one: forces scattered spring by spring, then integrated.
pub mod reference {
    use super::super::{Cloth, Spring};
    use super::StepPlan;
    use crate::params::SimParams;
    use glam::Vec3;

    /// Adds the force of one spring, active only when `active(len, rest)`; damping acts along the
    /// spring while it is active.
    #[inline]
    fn spring_force(cloth: &mut Cloth, s: &Spring, k: f32, c: f32, tension: bool) {
        let (i, j) = (s.i as usize, s.j as usize);
        let d = cloth.pos[j] - cloth.pos[i];
        let len = d.length();
        let active = if tension {
            len > s.rest_m
        } else {
            len < s.rest_m
        };
        if !active || len <= 1e-12 {
            return;
        }
        let dir = d / len;
        let rel_v = (cloth.vel[j] - cloth.vel[i]).dot(dir);
        let f = (k * (len - s.rest_m) + c * rel_v) * dir;
        cloth.force[i] += f;
        cloth.force[j] -= f;
    }

    /// Computes every force on every particle into `cloth.force` (newtons).
    /// `gravity_scale` eases gravity in (0..1).
    pub fn accumulate_forces_reference(
        cloth: &mut Cloth,
        p: &SimParams,
        plan: &StepPlan,
        gravity_scale: f32,
    ) {
        let g = Vec3::new(0.0, -p.gravity_m_per_s2 * gravity_scale, 0.0);
        for i in 0..cloth.len() {
            cloth.force[i] = cloth.mass[i] * (g - p.air_drag_per_s * cloth.vel[i]);
        }
        let stretch = std::mem::take(&mut cloth.stretch);
        for (s, &c) in stretch.iter().zip(&plan.stretch_c) {
            spring_force(cloth, s, p.stretch_stiffness_n_per_m, c, true);
        }
        cloth.stretch = stretch;
        let bend = std::mem::take(&mut cloth.bend);
        for (s, &c) in bend.iter().zip(&plan.bend_c) {
            spring_force(cloth, s, p.bend_stiffness_n_per_m, c, false);
        }
        cloth.bend = bend;
        for k in 0..cloth.seams.len() {
            let [i, j] = cloth.seams[k];
            let (i, j) = (i as usize, j as usize);
            let d = cloth.pos[j] - cloth.pos[i];
            let f = (p.seam_stiffness_n_per_m * d).clamp_length_max(p.seam_max_force_n);
            cloth.force[i] += f;
            cloth.force[j] -= f;
        }
    }

    /// One symplectic Euler step, Eq. (1): `v += h F/m`, `P' = P`, `P += h v`. Pinned particles
    /// keep their position and get zero velocity.
    pub fn integrate_reference(cloth: &mut Cloth, dt_s: f32) {
        for i in 0..cloth.len() {
            cloth.prev[i] = cloth.pos[i];
            if cloth.pinned[i] {
                cloth.vel[i] = Vec3::ZERO;
                continue;
            }
            cloth.vel[i] += dt_s / cloth.mass[i] * cloth.force[i];
            cloth.pos[i] += dt_s * cloth.vel[i];
        }
    }
}

/// Particles (or springs) per parallel work item: large enough that rayon's scheduling is
/// noise, small enough that two threads share the work evenly on a 10k-particle garment.
const CHUNK: usize = 1024;

/// Force of one spring on its first end (the second gets the opposite), active only in
/// tension (`tension`) or only in compression; damping acts along the spring while it is
/// active. The same float operations as the reference's scatter, so the results are equal.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn spring_pair_force(
    pi: Vec3,
    pj: Vec3,
    vi: Vec3,
    vj: Vec3,
    rest_m: f32,
    k: f32,
    c: f32,
    tension: bool,
) -> Vec3 {
    let d = pj - pi;
    let len = d.length();
    let active = if tension { len > rest_m } else { len < rest_m };
    if !active || len <= 1e-12 {
        return Vec3::ZERO;
    }
    let dir = d / len;
    let rel_v = (vj - vi).dot(dir);
    (k * (len - rest_m) + c * rel_v) * dir
}

/// Springs computed together: the arithmetic of a batch is written lane by lane over plain
/// arrays so the compiler vectorises it (square roots and divisions included), with a select
/// instead of a branch for the tension/compression test.
const LANES: usize = 8;

/// [`spring_pair_force`] for `LANES` springs at once, the same float operations lane by lane.
#[inline(always)]
fn spring_batch(
    rows: &[SpringRow; LANES],
    pos: &[Vec3],
    vel: &[Vec3],
    k: f32,
    tension: bool,
) -> [Vec3; LANES] {
    let mut d = [[0.0f32; LANES]; 3];
    let mut rv = [[0.0f32; LANES]; 3];
    let mut rest = [0.0f32; LANES];
    let mut c = [0.0f32; LANES];
    for (l, r) in rows.iter().enumerate() {
        let (i, j) = (r.i as usize, r.j as usize);
        let dd = pos[j] - pos[i];
        let vv = vel[j] - vel[i];
        (d[0][l], d[1][l], d[2][l]) = (dd.x, dd.y, dd.z);
        (rv[0][l], rv[1][l], rv[2][l]) = (vv.x, vv.y, vv.z);
        rest[l] = r.rest_m;
        c[l] = r.c;
    }
    let mut out = [[0.0f32; LANES]; 3];
    for l in 0..LANES {
        let len = ((d[0][l] * d[0][l]) + (d[1][l] * d[1][l]) + (d[2][l] * d[2][l])).sqrt();
        let active = if tension {
            len > rest[l]
        } else {
            len < rest[l]
        } && len > 1e-12;
        let (dx, dy, dz) = (d[0][l] / len, d[1][l] / len, d[2][l] / len);
        let rel_v = (rv[0][l] * dx) + (rv[1][l] * dy) + (rv[2][l] * dz);
        let s = k * (len - rest[l]) + c[l] * rel_v;
        out[0][l] = if active { s * dx } else { 0.0 };
        out[1][l] = if active { s * dy } else { 0.0 };
        out[2][l] = if active { s * dz } else { 0.0 };
    }
    std::array::from_fn(|l| Vec3::new(out[0][l], out[1][l], out[2][l]))
}

/// Fills `out[s]` with the force of spring `rows[s]` on its first end (serially). With
/// `asleep`, springs whose two ends both sleep keep their last value (their ends have not moved
/// since).
fn spring_rows(
    rows: &[SpringRow],
    out: &mut [Vec3],
    pos: &[Vec3],
    vel: &[Vec3],
    k: f32,
    tension: bool,
    asleep: Option<&[bool]>,
) {
    let mut oc = out.chunks_exact_mut(LANES);
    let mut rc = rows.chunks_exact(LANES);
    for (o, r) in (&mut oc).zip(&mut rc) {
        let r: &[SpringRow; LANES] = r.try_into().expect("LANES rows");
        let f = spring_batch(r, pos, vel, k, tension);
        match asleep {
            None => o.copy_from_slice(&f),
            Some(a) => {
                for ((o, f), r) in o.iter_mut().zip(f).zip(r) {
                    if !(a[r.i as usize] && a[r.j as usize]) {
                        *o = f;
                    }
                }
            }
        }
    }
    for (f, r) in oc.into_remainder().iter_mut().zip(rc.remainder()) {
        let (i, j) = (r.i as usize, r.j as usize);
        if asleep.is_some_and(|a| a[i] && a[j]) {
            continue;
        }
        *f = spring_pair_force(pos[i], pos[j], vel[i], vel[j], r.rest_m, k, r.c, tension);
    }
}

/// Every spring's force on its first end, into `cloth.spring_force` (stretch, bend, seams).
fn spring_pass(cloth: &mut Cloth, p: &SimParams, layout: &ForceLayout, asleep: Option<&[bool]>) {
    let total = layout.springs();
    if cloth.spring_force.len() != total {
        cloth.spring_force = vec![Vec3::ZERO; total];
    }
    let (ns, nb) = (layout.stretch.len(), layout.bend.len());
    let (sf_springs, sf_seam) = cloth.spring_force.split_at_mut(ns + nb);
    let (pos, vel) = (&cloth.pos[..], &cloth.vel[..]);
    let (k_stretch, k_bend) = (p.stretch_stiffness_n_per_m, p.bend_stiffness_n_per_m);
    // stretch and bend springs in one parallel pass (one synchronisation per step, not two)
    sf_springs
        .par_chunks_mut(CHUNK)
        .enumerate()
        .for_each(|(ci, out)| {
            let (s0, s1) = (ci * CHUNK, ci * CHUNK + out.len());
            let (a0, a1) = (s0.min(ns), s1.min(ns));
            let (tension, rest) = out.split_at_mut(a1 - a0);
            let rows = &layout.stretch[a0..a1];
            spring_rows(rows, tension, pos, vel, k_stretch, true, asleep);
            let b0 = s0.max(ns);
            if s1 > b0 {
                let rows = &layout.bend[b0 - ns..s1 - ns];
                spring_rows(rows, rest, pos, vel, k_bend, false, asleep);
            }
        });
    let (ks, fmax) = (p.seam_stiffness_n_per_m, p.seam_max_force_n);
    for (f, &[i, j]) in sf_seam.iter_mut().zip(&layout.seams) {
        let d = pos[j as usize] - pos[i as usize];
        *f = (ks * d).clamp_length_max(fmax);
    }
}

/// The net force on particle `i`: gravity and drag, then its springs in ascending order.
#[inline(always)]
fn gather_one(
    layout: &ForceLayout,
    sf: &[Vec3],
    i: usize,
    m: f32,
    v: Vec3,
    g: Vec3,
    drag: f32,
) -> Vec3 {
    let mut f = m * (g - drag * v);
    let (a, b) = (layout.offsets[i] as usize, layout.offsets[i + 1] as usize);
    for &e in &layout.incident[a..b] {
        // `f - s` is `f + (-s)` exactly: flip the sign bits instead of branching
        let s = sf[(e & !J_END) as usize];
        let flip = e & J_END;
        f += Vec3::new(
            f32::from_bits(s.x.to_bits() ^ flip),
            f32::from_bits(s.y.to_bits() ^ flip),
            f32::from_bits(s.z.to_bits() ^ flip),
        );
    }
    f
}

/// Computes every force on every particle into `cloth.force` (newtons), `gravity_scale` easing
/// gravity in (0..1). Optimised: per-spring forces in parallel, then a per-particle gather over
/// the plan's [`ForceLayout`] in a fixed order, so the result is bit-identical to
/// [`reference::accumulate_forces_reference`] whatever the thread count. Falls back to the
/// reference when the plan was built for other springs.
pub fn accumulate_forces(cloth: &mut Cloth, p: &SimParams, plan: &StepPlan, gravity_scale: f32) {
    let layout = &plan.layout;
    if !layout.matches(cloth) {
        return reference::accumulate_forces_reference(cloth, p, plan, gravity_scale);
    }
    spring_pass(cloth, p, layout, None);
    let g = Vec3::new(0.0, -p.gravity_m_per_s2 * gravity_scale, 0.0);
    let drag = p.air_drag_per_s;
    let (sf, mass, vel) = (&cloth.spring_force[..], &cloth.mass[..], &cloth.vel[..]);
    cloth
        .force
        .par_chunks_mut(CHUNK)
        .enumerate()
        .for_each(|(ci, out)| {
            let base = ci * CHUNK;
            for (k, f) in out.iter_mut().enumerate() {
                let i = base + k;
                *f = gather_one(layout, sf, i, mass[i], vel[i], g, drag);
            }
        });
}

/// One symplectic Euler step, Eq. (1): `v += h F/m`, `P' = P`, `P += h v`. Pinned particles
/// keep their position and get zero velocity. Parallel over particles; the same operations as
/// [`reference::integrate_reference`].
pub fn integrate(cloth: &mut Cloth, dt_s: f32) {
    let (mass, pinned, force) = (&cloth.mass[..], &cloth.pinned[..], &cloth.force[..]);
    cloth
        .pos
        .par_chunks_mut(CHUNK)
        .zip(cloth.prev.par_chunks_mut(CHUNK))
        .zip(cloth.vel.par_chunks_mut(CHUNK))
        .enumerate()
        .for_each(|(ci, ((pos, prev), vel))| {
            let base = ci * CHUNK;
            for k in 0..pos.len() {
                let i = base + k;
                prev[k] = pos[k];
                if pinned[i] {
                    vel[k] = Vec3::ZERO;
                    continue;
                }
                vel[k] += dt_s / mass[i] * force[i];
                pos[k] += dt_s * vel[k];
            }
        });
}

/// Forces and one integration step fused into two parallel passes (springs, then a gather that
/// integrates each particle as soon as its force is summed): the same result as
/// [`accumulate_forces`] then [`integrate`]. With `asleep`, sleeping particles are not moved
/// (`P' = P`, zero velocity) and springs between two sleeping particles are not recomputed;
/// their net force is still gathered when `sleeping_forces` is set (the wake test reads it),
/// and left as it was otherwise.
pub fn advance(
    cloth: &mut Cloth,
    p: &SimParams,
    plan: &StepPlan,
    dt_s: f32,
    gravity_scale: f32,
    asleep: Option<&[bool]>,
    sleeping_forces: bool,
) {
    let layout = &plan.layout;
    if !layout.matches(cloth) || asleep.is_some_and(|a| a.len() != cloth.len()) {
        reference::accumulate_forces_reference(cloth, p, plan, gravity_scale);
        return reference::integrate_reference(cloth, dt_s);
    }
    spring_pass(cloth, p, layout, asleep);
    let g = Vec3::new(0.0, -p.gravity_m_per_s2 * gravity_scale, 0.0);
    let drag = p.air_drag_per_s;
    let (sf, mass, pinned) = (&cloth.spring_force[..], &cloth.mass[..], &cloth.pinned[..]);
    cloth
        .pos
        .par_chunks_mut(CHUNK)
        .zip(cloth.prev.par_chunks_mut(CHUNK))
        .zip(cloth.vel.par_chunks_mut(CHUNK))
        .zip(cloth.force.par_chunks_mut(CHUNK))
        .enumerate()
        .for_each(|(ci, (((pos, prev), vel), force))| {
            let base = ci * CHUNK;
            for k in 0..pos.len() {
                let i = base + k;
                if asleep.is_some_and(|a| a[i]) {
                    if sleeping_forces {
                        force[k] = gather_one(layout, sf, i, mass[i], vel[k], g, drag);
                    }
                    prev[k] = pos[k];
                    vel[k] = Vec3::ZERO;
                    continue;
                }
                let f = gather_one(layout, sf, i, mass[i], vel[k], g, drag);
                force[k] = f;
                prev[k] = pos[k];
                if pinned[i] {
                    vel[k] = Vec3::ZERO;
                    continue;
                }
                vel[k] += dt_s / mass[i] * f;
                pos[k] += dt_s * vel[k];
            }
        });
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(n: usize, spacing: f32) -> Cloth {
        let mut pos = Vec::new();
        for y in 0..n {
            for x in 0..n {
                pos.push(Vec3::new(x as f32 * spacing, 0.0, y as f32 * spacing));
            }
        }
        let mut tris = Vec::new();
        for y in 0..n - 1 {
            for x in 0..n - 1 {
                let i = (y * n + x) as u32;
                let n = n as u32;
                tris.push([i, i + n, i + 1]);
                tris.push([i + 1, i + n, i + n + 1]);
            }
        }
        Cloth::from_mesh(pos, tris, 0.15)
    }

    /// A crumpled, moving grid with seams: every spring kind active or inactive somewhere.
    fn busy_grid(n: usize) -> (Cloth, SimParams) {
        let mut c = grid(n, 0.01);
        for (i, q) in c.pos.iter_mut().enumerate() {
            let h = (i as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 40;
            let a = (h % 1000) as f32 / 1000.0 - 0.5;
            *q = Vec3::new(q.x * (1.0 + 0.1 * a), 0.004 * a, q.z * (1.0 - 0.08 * a));
        }
        for (i, v) in c.vel.iter_mut().enumerate() {
            let a = ((i * 7919) % 101) as f32 / 101.0 - 0.5;
            *v = Vec3::new(a, -0.5 * a, 0.25 * a);
        }
        let m = n as u32;
        c.seams = (0..m).map(|k| [k, (m - 1) * m + k]).collect();
        c.pinned[3] = true;
        (c, SimParams::default())
    }

    #[test]
    fn optimised_forces_and_step_equal_the_reference_and_do_not_depend_on_threads() {
        let (c0, p) = busy_grid(40);
        let plan = stable_step(&c0, &p);
        let mut r = c0.clone();
        reference::accumulate_forces_reference(&mut r, &p, &plan, 0.7);
        let mut o = c0.clone();
        accumulate_forces(&mut o, &p, &plan, 0.7);
        assert_eq!(r.force, o.force, "gather in the scatter's order is exact");
        let scale = r.force.iter().map(|f| f.length()).fold(0.0f32, f32::max);
        assert!(scale > 0.0);
        reference::integrate_reference(&mut r, plan.dt_s);
        integrate(&mut o, plan.dt_s);
        assert_eq!((&r.pos, &r.vel, &r.prev), (&o.pos, &o.vel, &o.prev));
        // fused, on 1 and 2 threads, 30 steps
        let run = |threads: usize| {
            let mut c = c0.clone();
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .expect("pool");
            pool.install(|| {
                for _ in 0..30 {
                    advance(&mut c, &p, &plan, plan.dt_s, 0.7, None, false);
                }
            });
            c
        };
        let (a, b) = (run(1), run(2));
        assert_eq!((&a.pos, &a.vel), (&b.pos, &b.vel), "1 vs 2 threads");
        let mut r = c0.clone();
        for _ in 0..30 {
            reference::accumulate_forces_reference(&mut r, &p, &plan, 0.7);
            reference::integrate_reference(&mut r, plan.dt_s);
        }
        let err = r
            .pos
            .iter()
            .zip(&a.pos)
            .map(|(x, y)| x.distance(*y))
            .fold(0.0f32, f32::max);
        assert!(err <= 1e-6, "fused drifted {err} m from the reference");
    }

    #[test]
    fn a_stale_plan_falls_back_to_the_reference() {
        let (c0, p) = busy_grid(12);
        let plan = stable_step(&c0, &p);
        let mut c = c0.clone();
        c.seams.pop();
        assert!(!plan.layout.matches(&c));
        let mut r = c.clone();
        accumulate_forces(&mut c, &p, &plan, 1.0);
        reference::accumulate_forces_reference(&mut r, &p, &plan, 1.0);
        assert_eq!(c.force, r.force);
    }

    #[test]
    fn step_respects_the_bound_and_stiffer_means_more_substeps() {
        let c = grid(10, 0.01);
        let p = SimParams::default();
        let a = stable_step(&c, &p);
        assert!(a.dt_s <= a.bound_s * p.step_safety + 1e-9);
        assert!((a.dt_s * a.substeps as f32 - p.frame_dt_s).abs() < 1e-6);
        let stiff = SimParams {
            stretch_stiffness_n_per_m: 4.0 * p.stretch_stiffness_n_per_m,
            ..p
        };
        let b = stable_step(&c, &stiff);
        assert!(b.substeps > a.substeps, "{} vs {}", b.substeps, a.substeps);
    }

    #[test]
    fn stretch_springs_pull_only_and_bend_springs_push_only() {
        let mut c = grid(2, 1.0);
        let p = SimParams {
            gravity_m_per_s2: 0.0,
            air_drag_per_s: 0.0,
            ..SimParams::default()
        };
        let plan = stable_step(&c, &p);
        // compress everything by 10 %: stretch springs inactive, bend spring pushes apart
        for q in &mut c.pos {
            *q *= 0.9;
        }
        accumulate_forces(&mut c, &p, &plan, 1.0);
        let b = c.bend[0];
        let f = c.force[b.i as usize];
        let away = (c.pos[b.i as usize] - c.pos[b.j as usize]).normalize();
        assert!(
            f.dot(away) > 0.0,
            "bend spring must push apart when compressed"
        );
        let expect = p.bend_stiffness_n_per_m * 0.1 * b.rest_m;
        assert!(
            (f.length() - expect).abs() < 1e-4 * expect.max(1.0),
            "{} vs {expect}",
            f.length()
        );
        // stretch by 10 %: bend inactive, stretch pulls in
        for q in &mut c.pos {
            *q *= 1.1 / 0.9;
        }
        accumulate_forces(&mut c, &p, &plan, 1.0);
        let toward_centre = (Vec3::new(0.55, 0.0, 0.55) - c.pos[0]).normalize();
        assert!(c.force[0].dot(toward_centre) > 0.0);
    }

    #[test]
    fn free_fall_matches_symplectic_euler() {
        let mut c = grid(3, 0.1);
        let p = SimParams {
            air_drag_per_s: 0.0,
            ..SimParams::default()
        };
        let plan = stable_step(&c, &p);
        let y0 = c.pos[0].y;
        let h = plan.dt_s;
        for _ in 0..10 {
            accumulate_forces(&mut c, &p, &plan, 1.0);
            integrate(&mut c, h);
        }
        // v_n = n g h, y_n = y0 - g h² n(n+1)/2
        let expect = y0 - p.gravity_m_per_s2 * h * h * 55.0;
        assert!(
            (c.pos[0].y - expect).abs() < 1e-6,
            "{} vs {expect}",
            c.pos[0].y
        );
    }
}
