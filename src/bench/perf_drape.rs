//! `tryon perf` area `drape`: wall time for the default garment on the default mannequin to
//! come to rest ([`RestTracker`]), the number the designer waits for.

use super::perf::{PerfConfig, PerfRow};
use crate::bake::bake_cpu;
use crate::params::SimParams;
use crate::sim::{RestTracker, Simulation};
use std::time::Instant;

/// Longest simulated drape, seconds, before giving up on rest.
const MAX_SIMULATED_S: f64 = 20.0;

/// Drapes the bundled t-shirt on the bundled mannequin with default parameters until at rest,
/// with sleeping off (`sleep_speed_m_per_s = 0`) and on (the default threshold).
pub fn run(cfg: &PerfConfig) -> anyhow::Result<Vec<PerfRow>> {
    let defaults = SimParams::default();
    let mut rows = Vec::new();
    for sleep in [0.0, defaults.sleep_speed_m_per_s] {
        let params = SimParams {
            sleep_speed_m_per_s: sleep,
            ..defaults.clone()
        };
        rows.push(drape_to_rest(cfg, &params)?);
    }
    Ok(rows)
}

/// One drape until [`RestTracker`] says at rest (or [`MAX_SIMULATED_S`]).
fn drape_to_rest(cfg: &PerfConfig, params: &SimParams) -> anyhow::Result<PerfRow> {
    let params = params.clone();
    let t_load = Instant::now();
    let scene = super::perf_scene::default_scene(&params)?;
    let load_s = t_load.elapsed().as_secs_f64();
    let t_bake = Instant::now();
    let maps = bake_cpu(&scene.body, params.epsilon_m, params.map_size)?;
    let bake_s = t_bake.elapsed().as_secs_f64();
    let particles = scene.cloth.len();
    let mut sim = Simulation::new(scene.cloth, maps, params.clone());
    sim.weld = scene.weld;
    let mut rest = RestTracker::default();
    let max_frames = if cfg.quick {
        30
    } else {
        (MAX_SIMULATED_S / params.frame_dt_s as f64) as u64
    };
    let t0 = Instant::now();
    let mut frames = 0u64;
    let mut at_rest = false;
    while frames < max_frames {
        sim.step_frame();
        frames += 1;
        if rest.update(&sim.cloth.pos, params.frame_dt_s) {
            at_rest = true;
            break;
        }
    }
    let wall_s = t0.elapsed().as_secs_f64();
    let note = format!(
        "{} after {:.2} s simulated ({} frames, {} steps, {} of {} particles asleep); load {:.2} s, CPU bake {:.3} s; last-frame speed {:.3} m/s",
        if at_rest { "at rest" } else { "NOT at rest" },
        sim.time_s,
        frames,
        sim.totals.steps,
        sim.sleeping_particles(),
        sim.cloth.len(),
        load_s,
        bake_s,
        rest.speed_m_per_s
    );
    Ok(PerfRow {
        area: "drape".into(),
        case: format!("mannequin + tshirt, {particles} particles"),
        variant: if params.sleep_speed_m_per_s > 0.0 {
            format!(
                "{}, sleeping under {} m/s",
                params.collision.name(),
                params.sleep_speed_m_per_s
            )
        } else {
            format!("{}, sleeping off", params.collision.name())
        },
        threads: rayon::current_num_threads(),
        items: frames,
        unit: "frame".into(),
        median_s: wall_s,
        reps: 1,
        note,
    })
}
