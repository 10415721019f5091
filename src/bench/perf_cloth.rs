//! `tryon perf` area `cloth`: throughput of the cloth solver (spring forces + symplectic Euler,
//! no collision) on the default garment and on a large sheet, the verbatim reference beside
//! the optimised solver on 1 and 2 threads, each in the original and in the spatial (Morton)
//! particle order. Items are particle-substeps.

use super::perf::{with_threads, PerfConfig, PerfRow};
use crate::bake::bake_cpu;
use crate::cloth::{sheet::sheet_cloth, step, Cloth};
use crate::params::{Integrator, SimParams};
use crate::scene::{default_avatar_path, default_garment_path};
use crate::sim::Simulation;

/// Frames simulated (with collision) before measuring, so springs are in a draped mix of
/// active and slack rather than all at rest length.
const SETTLE_FRAMES: usize = 8;

/// The default garment in its original particle order (as `scene::build_cloth` makes it,
/// without the spatial renumbering), with the body it drapes on.
fn default_garment(params: &SimParams) -> anyhow::Result<(Cloth, crate::mesh::TriMesh)> {
    let loaded = crate::scene::load_avatar(&default_avatar_path(), crate::mesh::import::Units::M)?;
    let body = loaded.mesh;
    let g = crate::garment::load_garment_on(&default_garment_path(), &body, params)?;
    let mut cloth = crate::garment::sew::garment_to_cloth(&g, params);
    crate::garment::sew::weld_close_seams(&mut cloth, params);
    Ok((cloth, body))
}

/// Drapes `cloth` for a few frames on `body` and returns the state reached.
fn settled(
    cloth: Cloth,
    body: &crate::mesh::TriMesh,
    params: &SimParams,
    frames: usize,
) -> anyhow::Result<Cloth> {
    let maps = bake_cpu(body, params.epsilon_m, params.map_size.min(512))?;
    let mut sim = Simulation::new(cloth, maps, params.clone());
    for _ in 0..frames {
        sim.step_frame();
    }
    Ok(sim.into_cloth())
}

/// Wall time of one call of `f`, seconds.
fn seconds(f: impl FnOnce()) -> f64 {
    let t0 = std::time::Instant::now();
    f();
    t0.elapsed().as_secs_f64()
}

/// Measures every variant on `cloth` (original order) and its Morton-ordered copy.
fn measure(
    case: &str,
    cloth: &Cloth,
    params: &SimParams,
    reps: usize,
) -> anyhow::Result<Vec<PerfRow>> {
    let mut spatial = cloth.clone();
    spatial.reorder_spatially();
    let mut rows = Vec::new();
    for (order, c0) in [("original order", cloth), ("Morton order", &spatial)] {
        let plan = step::stable_step(c0, params);
        let steps = plan.substeps as usize;
        let items = (c0.len() * steps) as u64;
        let reference = || {
            let mut c = c0.clone();
            for _ in 0..steps {
                step::reference::accumulate_forces_reference(&mut c, params, &plan, 1.0);
                step::reference::integrate_reference(&mut c, plan.dt_s);
            }
            c
        };
        let optimised = || {
            let mut c = c0.clone();
            for _ in 0..steps {
                step::advance(&mut c, params, &plan, plan.dt_s, 1.0, None, false);
            }
            c
        };
        // the variants are timed in turn, rep by rep, so that load from other processes on a
        // shared machine falls on all of them alike; each variant's median is reported
        let pools = [1usize, 2].map(|t| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(t)
                .build()
                .map_err(anyhow::Error::from)
        });
        let [p1, p2] = pools;
        let (p1, p2) = (p1?, p2?);
        let mut times: [Vec<f64>; 3] = Default::default();
        for rep in 0..=reps {
            let t: [f64; 3] = [
                p1.install(|| seconds(|| drop(reference()))),
                p1.install(|| seconds(|| drop(optimised()))),
                p2.install(|| seconds(|| drop(optimised()))),
            ];
            if rep > 0 {
                // rep 0 warms the caches and the pools
                for (v, t) in times.iter_mut().zip(t) {
                    v.push(t);
                }
            }
        }
        let median = |v: &mut Vec<f64>| {
            v.sort_unstable_by(f64::total_cmp);
            v[v.len() / 2]
        };
        let [mut tr, mut t1, mut t2] = times;
        let (t_ref, t_opt) = (median(&mut tr), [median(&mut t1), median(&mut t2)]);
        let r = reference();
        let o1 = with_threads(1, optimised)?;
        let o2 = with_threads(2, optimised)?;
        let same_threads = o1.pos == o2.pos && o1.vel == o2.vel;
        let drift = r
            .pos
            .iter()
            .zip(&o1.pos)
            .map(|(a, b)| a.distance(*b))
            .fold(0.0f32, f32::max);
        let row = |variant: &str, threads: usize, median_s: f64, note: String| PerfRow {
            area: "cloth".into(),
            case: format!("{case}, {} particles, {order}", c0.len()),
            variant: variant.into(),
            threads,
            items,
            unit: "particle-substep".into(),
            median_s,
            reps,
            note,
        };
        rows.push(row(
            "reference (scatter)",
            1,
            t_ref,
            format!("{steps} substeps of dt {:.3e} s", plan.dt_s),
        ));
        for (threads, t) in [1, 2].into_iter().zip(t_opt) {
            rows.push(row(
                "optimised (gather, fused)",
                threads,
                t,
                format!(
                    "max |P - P_ref| {drift:.1e} m after {steps} steps; 1 vs 2 threads {}",
                    if same_threads {
                        "bit-identical"
                    } else {
                        "DIFFER"
                    }
                ),
            ));
        }
    }
    Ok(rows)
}

/// The default garment (settled a few frames) and a square sheet, every variant.
pub fn run(cfg: &PerfConfig) -> anyhow::Result<Vec<PerfRow>> {
    // the explicit step's force and integration loop is what this area measures
    let params = SimParams {
        integrator: Integrator::ExplicitEuler,
        ..SimParams::default()
    };
    let reps = if cfg.quick { 2 } else { 7 };
    let (garment, body) = default_garment(&params)?;
    let settle = if cfg.quick { 2 } else { SETTLE_FRAMES };
    let garment = settled(garment, &body, &params, settle)?;
    let mut rows = measure("mannequin + tshirt", &garment, &params, reps)?;
    let n = if cfg.quick { 5_000 } else { 20_000 };
    let sheet = sheet_cloth(&body.aabb(), n, &params);
    rows.extend(measure("sheet", &sheet, &params, reps)?);
    Ok(rows)
}
