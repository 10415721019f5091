//! The numerical stability suite behind `tryon stress`: extreme but valid parameters, fast
//! impacts and bad input, each checked for blow-up (energy growth), NaN and penetration.

use crate::bake::bake_cpu;
use crate::body::shapes::uv_sphere;
use crate::cloth::{sheet::sheet_cloth, Cloth};
use crate::mesh::exact::ExactBody;
use crate::params::{CollisionMode, SimParams};
use crate::report::measure;
use crate::sim::Simulation;
use glam::Vec3;
use serde::Serialize;

/// The worst values a case reached.
#[derive(Debug, Clone, Copy, Default, Serialize)]
pub struct Worst {
    /// Largest rise of total energy (kinetic + gravity + springs) above its start, as a
    /// fraction of `m g r` (total mass, gravity, sphere radius). Damped cloth should not gain.
    pub energy_growth: f64,
    /// Deepest particle inside the body at any checked frame, millimetres (exact test).
    pub max_penetration_mm: f64,
    /// Largest particle speed seen, metres per second.
    pub max_speed_m_per_s: f64,
    /// Integration steps per frame the code chose.
    pub substeps: u32,
}

/// One case's outcome.
#[derive(Debug, Clone, Serialize)]
pub struct CaseResult {
    /// Case name.
    pub name: String,
    /// Whether every check held.
    pub passed: bool,
    /// Worst values.
    pub worst: Worst,
    /// What was checked, and what failed.
    pub note: String,
}

/// The `stress --report` JSON.
#[derive(Debug, Clone, Serialize)]
pub struct StressReport {
    /// Cases run.
    pub cases: usize,
    /// Cases that passed.
    pub passed: usize,
    /// Cases that failed.
    pub failed: usize,
    /// Every case.
    pub results: Vec<CaseResult>,
}

/// Total mechanical energy: kinetic + gravitational (y above 0) + elastic (active springs).
fn energy(c: &Cloth, p: &SimParams) -> f64 {
    let mut e = c.kinetic_energy();
    for (q, m) in c.pos.iter().zip(&c.mass) {
        e += (*m as f64) * p.gravity_m_per_s2 as f64 * q.y as f64;
    }
    for s in &c.stretch {
        let l = c.pos[s.i as usize].distance(c.pos[s.j as usize]);
        if l > s.rest_m {
            e += 0.5 * p.stretch_stiffness_n_per_m as f64 * ((l - s.rest_m) as f64).powi(2);
        }
    }
    for s in &c.bend {
        let l = c.pos[s.i as usize].distance(c.pos[s.j as usize]);
        if l < s.rest_m {
            e += 0.5 * p.bend_stiffness_n_per_m as f64 * ((l - s.rest_m) as f64).powi(2);
        }
    }
    e
}

impl Case {
    /// A case that must not blow up (energy growth up to 2 % of `m g r`) nor penetrate.
    fn new(name: &'static str, params: SimParams, particles: usize, frames: u32) -> Case {
        Case {
            name,
            params,
            particles,
            frames,
            v0: Vec3::ZERO,
            max_growth: 0.02,
            no_penetration: true,
            allowance_px: 0.0,
        }
    }
    /// Every particle starts with velocity `v0`.
    fn impact(self, v0: Vec3) -> Case {
        Case {
            v0,
            max_growth: 0.0,
            ..self
        }
    }
    /// Allowed energy growth, fraction of `m g r`.
    fn growth(self, max_growth: f64) -> Case {
        Case { max_growth, ..self }
    }
    /// Penetration is reported, not failed.
    fn may_penetrate(self) -> Case {
        Case {
            no_penetration: false,
            ..self
        }
    }
    /// Penetration up to this many pixels is allowed.
    fn allow_px(self, allowance_px: f64) -> Case {
        Case {
            allowance_px,
            ..self
        }
    }
}

struct Case {
    name: &'static str,
    params: SimParams,
    particles: usize,
    frames: u32,
    /// Initial velocity of every particle, m/s.
    v0: Vec3,
    /// Allowed energy growth (fraction of m g r).
    max_growth: f64,
    /// Require zero penetration at the end.
    no_penetration: bool,
    /// Instead of zero, allow penetration up to this many map pixels (ε = 0 has no margin for
    /// the pixel staircase, which is why the paper offsets the body).
    allowance_px: f64,
}

/// Runs the suite; `quick` uses fewer particles and frames (for CI).
pub fn run_suite(quick: bool, mut progress: impl FnMut(&str)) -> StressReport {
    let d = SimParams::default();
    let (n, f) = if quick { (400, 60) } else { (2500, 240) };
    let cases = vec![
        Case::new("defaults", d.clone(), n, f),
        Case::new(
            "discrete_defaults",
            SimParams {
                collision: CollisionMode::Discrete,
                ..d.clone()
            },
            n,
            f,
        ),
        Case::new(
            "stiffest_springs",
            SimParams {
                stretch_stiffness_n_per_m: 1e5,
                bend_stiffness_n_per_m: 1e5,
                ..d.clone()
            },
            n / 4,
            f / 4,
        ),
        Case::new(
            "no_damping",
            SimParams {
                spring_damping_ratio: 0.0,
                air_drag_per_s: 0.0,
                friction: 0.0,
                ..d.clone()
            },
            n,
            f,
        )
        .growth(0.05),
        Case::new(
            "largest_frame_step",
            SimParams {
                frame_dt_s: 0.1,
                max_step_s: 0.1,
                ..d.clone()
            },
            n,
            f / 4,
        ),
        Case::new("fast_impact_20m_per_s", d.clone(), n, f / 2).impact(Vec3::new(0.0, -20.0, 0.0)),
        Case::new(
            "full_restitution_no_friction",
            SimParams {
                restitution: 1.0,
                friction: 0.0,
                ..d.clone()
            },
            n,
            f,
        )
        .growth(0.05),
        Case::new(
            "epsilon_zero",
            SimParams {
                epsilon_m: 0.0,
                ..d.clone()
            },
            n,
            f,
        )
        .allow_px(1.0),
        Case::new(
            "epsilon_largest",
            SimParams {
                epsilon_m: 0.1,
                ..d.clone()
            },
            n,
            f,
        ),
        Case::new(
            "map_size_16_bounded",
            SimParams {
                map_size: 16,
                ..d.clone()
            },
            n,
            f,
        )
        .growth(1.0)
        .may_penetrate(),
        Case::new(
            "map_size_4096",
            SimParams {
                map_size: 4096,
                ..d.clone()
            },
            n,
            f / 2,
        ),
        Case::new(
            "nan_parameters_are_clamped",
            SimParams {
                friction: f32::NAN,
                stretch_stiffness_n_per_m: f32::INFINITY,
                epsilon_m: -1.0,
                ..d.clone()
            },
            n,
            f / 4,
        ),
    ];
    let body = uv_sphere(Vec3::new(0.0, 1.0, 0.0), 0.3, 96, 192);
    let exact = ExactBody::new(&body);
    let bbox = body.aabb();
    let mut results = Vec::new();
    for case in cases {
        progress(case.name);
        results.push(run_case(&case, &body, &exact, &bbox));
    }
    let passed = results.iter().filter(|r| r.passed).count();
    StressReport {
        cases: results.len(),
        passed,
        failed: results.len() - passed,
        results,
    }
}

fn run_case(
    case: &Case,
    body: &crate::mesh::TriMesh,
    exact: &ExactBody,
    bbox: &crate::mesh::Aabb,
) -> CaseResult {
    let p = case.params.clamped();
    let mut notes = Vec::new();
    if case.params.validate().is_err() {
        notes.push("invalid input parameters were clamped".to_string());
    }
    let maps = match bake_cpu(body, p.epsilon_m, p.map_size) {
        Ok(m) => m,
        Err(e) => {
            return CaseResult {
                name: case.name.into(),
                passed: false,
                worst: Worst::default(),
                note: format!("bake failed: {e}"),
            };
        }
    };
    let pixel_mm = maps.frame.pixel_m(maps.size) as f64 * 1e3;
    let mut cloth = sheet_cloth(bbox, case.particles, &p);
    cloth.vel.iter_mut().for_each(|v| *v = case.v0);
    let mut sim = Simulation::new(cloth, maps, p.clone());
    let mass: f64 = sim.cloth.mass.iter().map(|m| *m as f64).sum();
    let scale = mass * (p.gravity_m_per_s2.abs().max(1.0) as f64) * 0.3;
    let e0 = energy(&sim.cloth, &p);
    let mut worst = Worst {
        substeps: sim.plan().substeps,
        ..Default::default()
    };
    let mut ok = true;
    for frame in 0..case.frames {
        sim.step_frame();
        if sim.cloth.has_nan() {
            notes.push(format!("NaN at frame {frame}"));
            ok = false;
            break;
        }
        worst.max_speed_m_per_s = worst.max_speed_m_per_s.max(sim.cloth.max_speed() as f64);
        worst.energy_growth = worst
            .energy_growth
            .max((energy(&sim.cloth, &p) - e0) / scale);
        if frame % 10 == 9 || frame + 1 == case.frames {
            let acc = measure(exact, bbox, &sim.cloth, p.epsilon_m);
            worst.max_penetration_mm = worst.max_penetration_mm.max(acc.max_penetration_mm);
            let allowed_mm = case.allowance_px * pixel_mm;
            if case.no_penetration
                && frame + 1 == case.frames
                && acc.penetrating_particles > 0
                && acc.max_penetration_mm > allowed_mm
            {
                notes.push(format!(
                    "{} particles inside the body at the end, deepest {:.2} mm (allowed {:.2} mm)",
                    acc.penetrating_particles, acc.max_penetration_mm, allowed_mm
                ));
                ok = false;
            }
        }
    }
    // a fast impact adds its initial kinetic energy on purpose: judge growth above that
    let allowed = case.max_growth + 0.5 * mass * case.v0.length_squared() as f64 / scale;
    if worst.energy_growth > allowed {
        notes.push(format!(
            "energy grew by {:.3} (allowed {:.3})",
            worst.energy_growth, allowed
        ));
        ok = false;
    }
    if notes.is_empty() || ok {
        notes.push(format!(
            "{} frames, {} particles, {} steps/frame",
            case.frames,
            sim.cloth.len(),
            worst.substeps
        ));
    }
    CaseResult {
        name: case.name.into(),
        passed: ok,
        worst,
        note: notes.join("; "),
    }
}
