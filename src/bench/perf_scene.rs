//! The default scene (the bundled t-shirt on the bundled mannequin) draped for a fixed number
//! of frames: the perf areas that compare pipeline variants (`self`, `layers`) run it once per
//! variant and read the pipeline's own stage counters.

use crate::bake::{bake_cpu, bake_layered};
use crate::params::SimParams;
use crate::scene::{default_avatar_path, default_garment_path, GarmentSpec, Scene};
use crate::sim::{Simulation, StageCounters};
use std::sync::Arc;
use std::time::Instant;

/// One drape of the default scene.
pub struct Draped {
    /// Cloth particles.
    pub particles: usize,
    /// Wall time of the frames (not the load or the bake), seconds.
    pub wall_s: f64,
    /// The pipeline's stage counters over the frames.
    pub stages: StageCounters,
    /// Integration steps taken.
    pub steps: u64,
    /// Extra depth layers the collision read (0: the two maps).
    pub extra_layers: usize,
    /// Body and ground contacts over the frames.
    pub contacts: u64,
}

/// Drapes the default scene for `frames` frames under `params`, with the two depth maps or,
/// when `layered`, the layered maps of the same bake resolution (as `tryon drape` does).
pub fn drape_default(params: &SimParams, frames: u32, layered: bool) -> anyhow::Result<Draped> {
    let scene = Scene::load(
        &default_avatar_path(),
        "m",
        &GarmentSpec::Pattern(default_garment_path()),
        params,
    )?;
    let layers = if layered {
        Some(bake_layered(
            &scene.body,
            params.epsilon_m,
            params.map_size,
        )?)
    } else {
        None
    };
    let maps = match &layers {
        Some(l) => l.slabs[0].clone(),
        None => bake_cpu(&scene.body, params.epsilon_m, params.map_size)?,
    };
    let particles = scene.cloth.len();
    let mut sim = Simulation::new(scene.cloth, maps, params.clone());
    sim.set_layers(layers.map(Arc::new));
    sim.weld = scene.weld;
    let extra_layers = sim
        .layers()
        .map_or(0, |l| l.slabs.len().saturating_sub(1) * 2);
    let t0 = Instant::now();
    for _ in 0..frames {
        sim.step_frame();
    }
    Ok(Draped {
        particles,
        wall_s: t0.elapsed().as_secs_f64(),
        stages: sim.totals.stages,
        steps: sim.totals.steps,
        extra_layers,
        contacts: sim.totals.contacts,
    })
}
