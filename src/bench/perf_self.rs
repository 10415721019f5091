//! `tryon perf` area `self`: what cloth self-collision costs on the default t-shirt, the same
//! drape run with the stage off and on, its share of the frame from the pipeline's own stage
//! counters (`StageCounters::self_ms` against `accepted_ms`).

use super::perf::{PerfConfig, PerfRow};
use super::perf_scene::default_scene;
use crate::bake::bake_cpu;
use crate::params::SimParams;
use crate::sim::Simulation;
use std::time::Instant;

/// Self-collision thickness measured, metres (3 mm at the default 1 cm spacing).
pub const THICKNESS_M: f32 = 0.003;

/// Drapes the bundled t-shirt on the bundled mannequin (two maps) for one simulated second
/// (quick: 10 frames) with self-collision off, then on at [`THICKNESS_M`].
pub fn run(cfg: &PerfConfig) -> anyhow::Result<Vec<PerfRow>> {
    let defaults = SimParams::default();
    let frames = if cfg.quick { 10 } else { 60 };
    let mut rows = Vec::new();
    for thickness in [0.0, THICKNESS_M] {
        let params = SimParams {
            self_thickness_m: thickness,
            ..defaults.clone()
        };
        let scene = default_scene(&params)?;
        let maps = bake_cpu(&scene.body, params.epsilon_m, params.map_size)?;
        let particles = scene.cloth.len();
        let mut sim = Simulation::new(scene.cloth, maps, params.clone());
        sim.weld = scene.weld;
        let t0 = Instant::now();
        for _ in 0..frames {
            sim.step_frame();
        }
        let wall_s = t0.elapsed().as_secs_f64();
        let st = sim.totals.stages;
        let share = 100.0 * st.self_ms / st.accepted_ms().max(1e-9);
        rows.push(PerfRow {
            area: "self".into(),
            case: format!("mannequin + tshirt, {particles} particles, {frames} frames"),
            variant: if thickness > 0.0 {
                format!("self-collision on, {} mm", thickness * 1e3)
            } else {
                "self-collision off".into()
            },
            threads: rayon::current_num_threads(),
            items: frames as u64,
            unit: "frame".into(),
            median_s: wall_s,
            reps: 1,
            note: format!(
                "self stage {:.1} ms = {share:.1} % of the stages' time; {} passes ({} full) over {} steps, {:.0} particles retested a pass, {} self-contacts",
                st.self_ms,
                st.self_passes,
                st.self_full_passes,
                sim.totals.steps,
                st.self_tested as f64 / st.self_passes.max(1) as f64,
                st.self_contacts
            ),
        });
    }
    Ok(rows)
}
