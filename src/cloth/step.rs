//! Time integration: the explicit stability bound that picks the step (automatic substeps),
//! force accumulation, and symplectic Euler, Eq. (1).
//!
//! Stability: for one degree of freedom `x'' = -ω² x - γ x'`, symplectic Euler is stable iff
//! `ω² h² + 2 γ h < 4`, i.e. `h < (-γ + sqrt(γ² + 4 ω²)) / ω²`. The cloth's largest `ω²` and
//! `γ` are bounded with Gershgorin's theorem on `M^-1/2 K M^-1/2` (and the same for damping):
//! `ω²_max <= max_i Σ_j k_ij (1/m_i + 1/sqrt(m_i m_j))`. The step is a safety fraction of that
//! bound, capped by `max_step_s`, and the frame is split into equal substeps. Power iteration
//! on the same operator tightens the Gershgorin bound (taken when smaller, with a 15 % margin).

use super::{Cloth, Spring};
use crate::params::SimParams;
use glam::Vec3;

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
    StepPlan {
        dt_s: p.frame_dt_s / substeps as f32,
        substeps,
        bound_s: bound.min(f32::MAX as f64) as f32,
        stretch_c,
        bend_c,
    }
}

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
pub fn accumulate_forces(cloth: &mut Cloth, p: &SimParams, plan: &StepPlan, gravity_scale: f32) {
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
pub fn integrate(cloth: &mut Cloth, dt_s: f32) {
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
