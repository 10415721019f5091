//! `tryon perf` area `integrator`: every integrator side by side, explicit Euler (the paper's
//! baseline), XPBD at several substep counts and Projective Dynamics, on the default t-shirt and
//! on a 20k-particle shared GarmentCode pattern (long trousers): time against stretch error and
//! against collision error (issues "Performance" and "Drape in real time").
//!
//! Every variant starts from the same cloth on the same baked maps. Each is timed to a fixed
//! simulated time (where its errors are measured, so that all variants are compared at the
//! same moment of the drape); the XPBD variants then go on to rest ([`RestTracker`]) or a
//! simulated-time cap. Explicit Euler stops at the measuring time: at ~143 substeps per frame
//! its drape to rest takes minutes (area `drape` times it).

use super::perf::{PerfConfig, PerfRow};
use crate::bake::bake_cpu;
use crate::cloth::Cloth;
use crate::mesh::exact::ExactBody;
use crate::mesh::Aabb;
use crate::params::{Integrator, SimParams};
use crate::report::{contact_layer, measure, strain, Strain as StretchError};
use crate::scene::{default_avatar_path, default_garment_path, GarmentSpec, Scene};
use crate::sim::{RestTracker, Simulation};
use std::time::Instant;

/// Simulated time at which the errors are measured, seconds (gravity is eased in over the
/// first 0.5 s).
const MEASURE_AT_S: f64 = 1.5;
/// Longest simulated drape, seconds, before giving up on rest.
const MAX_SIMULATED_S: f64 = 6.0;
/// The same two for `--quick` (a smoke test).
const QUICK_MEASURE_AT_S: f64 = 0.25;
const QUICK_MAX_SIMULATED_S: f64 = 0.5;
/// XPBD substeps per frame compared.
pub const XPBD_SUBSTEPS: [u32; 4] = [5, 10, 20, 40];
/// Projective Dynamics (steps per frame, iterations per step) compared.
pub const PD_SCHEDULES: [(u32, u32); 4] = [(1, 5), (2, 3), (1, 10), (2, 10)];
/// The 20k-particle garment of the comparison (21,872 particles), in the shared data folder.
pub const LARGE_GARMENT: &str = "patterns/garmentcode/pants-long.json";
/// Everything measured on one cloth state.
#[derive(Debug, Clone, Copy)]
struct Errors {
    stretch: StretchError,
    penetrating: usize,
    max_depth_mm: f64,
    layer_std_mm: f64,
    layer_mean_mm: f64,
    seam_gap_mm: f64,
    unwelded: usize,
    nan: bool,
}

fn errors(exact: &ExactBody, body_box: &Aabb, cloth: &Cloth, p: &SimParams) -> Errors {
    let acc = measure(exact, body_box, cloth, p.epsilon_m);
    let layer = contact_layer(exact, cloth);
    Errors {
        stretch: strain(cloth),
        penetrating: acc.penetrating_particles,
        max_depth_mm: acc.max_penetration_mm,
        layer_std_mm: layer.std,
        layer_mean_mm: layer.mean,
        seam_gap_mm: cloth.max_seam_gap_m() as f64 * 1e3,
        unwelded: cloth.seams.len(),
        nan: cloth.has_nan(),
    }
}

impl Errors {
    fn note(&self) -> String {
        format!(
            "strain mean {:.4} p99 {:.4} max {:.3}, {:.2} % edges >10 %; penetrating {} (max {:.2} mm); contact layer {:.2} ± {:.2} mm; seam gap {:.1} mm ({} unwelded){}",
            self.stretch.mean,
            self.stretch.p99,
            self.stretch.max,
            100.0 * self.stretch.over_10pct,
            self.penetrating,
            self.max_depth_mm,
            self.layer_mean_mm,
            self.layer_std_mm,
            self.seam_gap_mm,
            self.unwelded,
            if self.nan { "; NaN" } else { "" }
        )
    }
}

/// One variant draped: rows at the measuring time and at rest.
fn drape(
    garment: &str,
    label: &str,
    params: &SimParams,
    scene: &Scene,
    maps: &crate::collide::BodyMaps,
    exact: &ExactBody,
    (measure_at_s, max_s): (f64, f64),
) -> Vec<PerfRow> {
    let max_s = if params.integrator == Integrator::ExplicitEuler {
        measure_at_s
    } else {
        max_s
    };
    let body_box = scene.body.aabb();
    let particles = scene.cloth.len();
    let mut sim = Simulation::new(scene.cloth.clone(), maps.clone(), params.clone());
    sim.weld = scene.weld;
    let fdt = params.frame_dt_s as f64;
    let measure_frames = (measure_at_s / fdt).round() as u64;
    let max_frames = (max_s / fdt).round() as u64;
    let mut rest = RestTracker::default();
    let mut frames = 0u64;
    let mut at_rest = false;
    let mut wall_s = 0.0f64;
    let mut at_measure: Option<(f64, u64, Errors)> = None;
    let threads = rayon::current_num_threads();
    let row = |case: String, frames: u64, wall: f64, note: String| PerfRow {
        area: "integrator".into(),
        case,
        variant: label.to_string(),
        threads,
        items: frames,
        unit: "frame".into(),
        median_s: wall,
        reps: 1,
        note,
    };
    while frames < max_frames {
        let t0 = Instant::now();
        sim.step_frame();
        wall_s += t0.elapsed().as_secs_f64();
        frames += 1;
        if sim.cloth.has_nan() {
            break;
        }
        if frames == measure_frames {
            at_measure = Some((
                wall_s,
                sim.totals.steps,
                errors(exact, &body_box, &sim.cloth, params),
            ));
        }
        if rest.update(&sim.cloth.pos, params.frame_dt_s) {
            at_rest = true;
            if frames >= measure_frames {
                break;
            }
        }
    }
    let mut rows = Vec::new();
    if let Some((w, steps, e)) = &at_measure {
        let (w, steps) = (*w, *steps);
        rows.push(row(
            format!("{garment} {particles} p, to {measure_at_s:.2} s simulated"),
            measure_frames,
            w,
            format!(
                "{:.2} s wall per simulated s, {} steps; {}",
                w / measure_at_s,
                steps,
                e.note()
            ),
        ));
    }
    if max_frames <= measure_frames && !at_rest {
        return rows;
    }
    let e = errors(exact, &body_box, &sim.cloth, params);
    rows.push(row(
        format!("{garment} {particles} p, to rest (cap {max_s:.1} s)"),
        frames,
        wall_s,
        format!(
            "{} after {:.2} s simulated, {} steps, last-frame speed {:.3} m/s, KE {:.2e} J; {}",
            if at_rest { "at rest" } else { "NOT at rest" },
            sim.time_s,
            sim.totals.steps,
            rest.speed_m_per_s,
            sim.cloth.kinetic_energy(),
            e.note()
        ),
    ));
    rows
}

/// Drapes the bundled t-shirt and the shared 20k-particle trousers ([`LARGE_GARMENT`], when the
/// shared data is there) on the bundled mannequin with explicit Euler, XPBD at
/// [`XPBD_SUBSTEPS`] and Projective Dynamics at [`PD_SCHEDULES`], default parameters otherwise.
/// `--quick` drapes the t-shirt only, with two XPBD and one PD variant.
pub fn run(cfg: &PerfConfig) -> anyhow::Result<Vec<PerfRow>> {
    let base = SimParams::default();
    let mut garments = vec![("tshirt", GarmentSpec::Pattern(default_garment_path()))];
    let large = super::queries::default_data_dir().join(LARGE_GARMENT);
    if !cfg.quick && large.exists() {
        garments.push(("pants-long", GarmentSpec::Pattern(large)));
    }
    let times = if cfg.quick {
        (QUICK_MEASURE_AT_S, QUICK_MAX_SIMULATED_S)
    } else {
        (MEASURE_AT_S, MAX_SIMULATED_S)
    };
    let mut variants = vec![(
        "explicit".to_string(),
        SimParams {
            integrator: Integrator::ExplicitEuler,
            ..base.clone()
        },
    )];
    let subs: &[u32] = if cfg.quick {
        &XPBD_SUBSTEPS[..2]
    } else {
        &XPBD_SUBSTEPS
    };
    for &n in subs {
        variants.push((
            format!("xpbd {n}"),
            SimParams {
                integrator: Integrator::Xpbd,
                xpbd_substeps: n,
                ..base.clone()
            },
        ));
    }
    let pds: &[(u32, u32)] = if cfg.quick {
        &PD_SCHEDULES[1..2]
    } else {
        &PD_SCHEDULES
    };
    for &(n, k) in pds {
        variants.push((
            format!("pd {n}x{k}"),
            SimParams {
                integrator: Integrator::Pd,
                pd_substeps: n,
                pd_iterations: k,
                ..base.clone()
            },
        ));
    }
    let mut rows = Vec::new();
    for (name, garment) in &garments {
        let scene = Scene::load(&default_avatar_path(), "m", garment, &base)?;
        let maps = bake_cpu(&scene.body, base.epsilon_m, base.map_size)?;
        let exact = ExactBody::new(&scene.body);
        for (label, p) in &variants {
            // on the large garment: the baseline, the default XPBD and the PD variants
            if *name != "tshirt"
                && p.integrator == Integrator::Xpbd
                && p.xpbd_substeps != base.xpbd_substeps
            {
                continue;
            }
            let label = if p.integrator == Integrator::ExplicitEuler {
                let plan = crate::cloth::stable_step(&scene.cloth, p);
                format!("{label} ({} substeps)", plan.substeps)
            } else {
                label.clone()
            };
            eprintln!("perf: integrator: {name}: {label}");
            rows.extend(drape(name, &label, p, &scene, &maps, &exact, times));
        }
    }
    // the measuring-time rows first, then the to-rest rows, each group a case of its own
    rows.sort_by_key(|r| !r.case.contains("simulated"));
    Ok(rows)
}
