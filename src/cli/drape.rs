//! `tryon drape`: load, bake (CPU reference baker), simulate N frames, report.

use super::SceneArgs;
use std::path::PathBuf;
use std::time::Instant;
use tryon::mesh::exact::ExactBody;
use tryon::report::{self, AvatarInfo, DrapeReport, GarmentInfo, GuardInfo, ParamInfo, Timing};
use tryon::scene::Scene;
use tryon::sim::Simulation;

/// A particle faster than this (metres per second) means the simulation has gone wrong.
const DIVERGED_SPEED_M_PER_S: f32 = 100.0;

/// Options of `tryon drape`.
#[derive(Debug, clap::Args)]
pub struct DrapeArgs {
    #[command(flatten)]
    scene: SceneArgs,
    /// Frames to simulate (1/60 s each).
    #[arg(long, default_value_t = 300)]
    frames: u32,
    /// Write the report JSON here.
    #[arg(long)]
    report: Option<PathBuf>,
    /// Print progress every this many frames (0: quiet).
    #[arg(long, default_value_t = 0)]
    progress: u32,
    /// Collide with the two depth maps only, even where the bake finds rays that cross the
    /// body more than twice (layered maps are used there by default; issue 17).
    #[arg(long)]
    two_maps: bool,
    /// Export the draped garment (.glb or .obj, with normals and pattern UVs).
    #[arg(long)]
    export: Option<PathBuf>,
    /// Render the draped scene offscreen to this PNG (1280x960).
    #[arg(long)]
    screenshot: Option<PathBuf>,
}

/// Runs `tryon drape`.
pub fn run(a: DrapeArgs) -> anyhow::Result<()> {
    let wall = Instant::now();
    let params = a.scene.sim_params()?;
    let scene = Scene::load(
        &a.scene.avatar_path(),
        &a.scene.units,
        &a.scene.garment_spec()?,
        &params,
    )?;
    let t = Instant::now();
    let layers = if a.two_maps {
        None
    } else {
        Some(tryon::bake::bake_layered(
            &scene.body,
            params.epsilon_m,
            params.map_size,
        )?)
    };
    let maps = match &layers {
        Some(l) => l.slabs[0].clone(),
        None => tryon::bake::bake_cpu(&scene.body, params.epsilon_m, params.map_size)?,
    };
    let bake_ms = t.elapsed().as_secs_f64() * 1e3;
    if let Some(l) = &layers {
        eprintln!(
            "tryon: layered maps: {} layers, {} pixels with more than two crossings (max {} crossings){}",
            l.stats.layers,
            l.stats.multi_pixels,
            l.stats.max_crossings,
            if l.needs_layers() { "" } else { ": two maps suffice" }
        );
    }
    let mut sim = Simulation::new(scene.cloth, maps, params.clone());
    sim.set_layers(layers.map(std::sync::Arc::new));
    sim.weld = scene.weld;
    let mut last = Default::default();
    let mut diverged = false;
    let body_box = scene.body.aabb();
    let limit = body_box.padded(body_box.size().max_element().max(0.1) * 3.0);
    for f in 0..a.frames {
        last = sim.step_frame();
        if last.stopped {
            diverged = true;
            eprintln!(
                "tryon: warning: {}",
                sim.stability_message().unwrap_or_default()
            );
            break;
        }
        if sim.cloth.has_nan()
            || sim.cloth.pos.iter().any(|p| !limit.contains(*p))
            || sim.cloth.max_speed() > DIVERGED_SPEED_M_PER_S
        {
            diverged = true;
            eprintln!("tryon: warning: the cloth diverged at frame {f}; stopping");
            break;
        }
        if a.progress > 0 && (f + 1) % a.progress == 0 {
            eprintln!(
                "frame {:>5}  contacts {:>6}  substeps {:>4}  collision {:.2} ms  cloth {:.2} ms  KE {:.3e} J  max speed {:.2} m/s  seam gap {:.1} mm",
                f + 1, last.particles_in_contact, last.substeps, last.collision_ms, last.cloth_ms, sim.cloth.kinetic_energy(), sim.cloth.max_speed(), sim.cloth.max_seam_gap_m() * 1e3
            );
        }
    }
    let exact = ExactBody::new(&scene.body);
    let acc = report::measure(&exact, &body_box, &sim.cloth, params.epsilon_m);
    let steps = sim.totals.steps.max(1) as f64;
    let frames = sim.totals.frames.max(1) as f64;
    let plan = sim.plan().clone();
    // the step actually taken: the explicit plan's, or XPBD's fixed substeps
    let (dt_s, substeps) = match params.integrator {
        tryon::params::Integrator::ExplicitEuler => (plan.dt_s, plan.substeps),
        tryon::params::Integrator::Xpbd => (
            params.frame_dt_s / params.xpbd_substeps as f32,
            params.xpbd_substeps,
        ),
    };
    let cb = sim.cloth.aabb();
    let r = DrapeReport {
        avatar: AvatarInfo::new(&scene.avatar_label, &scene.body),
        garment: GarmentInfo {
            path: scene.garment_label.clone(),
            particles: sim.cloth.len(),
            triangles: sim.cloth.triangles.len(),
            seams: sim.cloth.seams.len(),
            bbox_min_m: cb.min.to_array(),
            bbox_max_m: cb.max.to_array(),
        },
        params: ParamInfo {
            collision: params.collision.name().into(),
            map_size: params.map_size,
            epsilon_m: params.epsilon_m,
            friction: params.friction,
            restitution: params.restitution,
            dt_s,
            substeps,
            all: params.clone(),
        },
        frames: sim.totals.frames,
        steps: sim.totals.steps,
        timing_ms: Timing {
            bake: bake_ms,
            baker: "cpu".into(),
            collision_per_step: sim.totals.collision_ms / steps,
            cloth_per_step: sim.totals.cloth_ms / steps,
            per_frame: (sim.totals.collision_ms + sim.totals.cloth_ms) / frames,
            wall: wall.elapsed().as_secs_f64() * 1e3,
            paper_bunny_collision_per_step: 5.45,
            paper_bunny_cloth_per_step: 54.6,
        },
        penetrating_particles: acc.penetrating_particles,
        max_penetration_mm: acc.max_penetration_mm,
        contact_distance_mm: acc.contact_distance_mm,
        contact_layer_mm: report::contact_layer(&exact, &sim.cloth),
        max_seam_gap_mm: sim.cloth.max_seam_gap_m() as f64 * 1e3,
        contacts_last_frame: last.particles_in_contact,
        degenerate_contacts: sim.totals.degenerate,
        nan: sim.cloth.has_nan(),
        diverged,
        kinetic_energy_j: sim.cloth.kinetic_energy(),
        guard: GuardInfo::from_totals(&sim.totals),
    };
    let json = serde_json::to_string_pretty(&r)?;
    match &a.report {
        Some(path) => {
            std::fs::write(path, &json)
                .map_err(|e| anyhow::anyhow!("cannot write report {}: {e}", path.display()))?;
            eprintln!(
                "tryon: {} frames, {} particles, penetrating {}, contact distance std {:.3} mm, collision {:.3} ms/step, cloth {:.3} ms/step; report in {}",
                r.frames, r.garment.particles, r.penetrating_particles, r.contact_distance_mm.std,
                r.timing_ms.collision_per_step, r.timing_ms.cloth_per_step, path.display()
            );
        }
        None => super::print_stdout(&json)?,
    }
    if let Some(path) = &a.export {
        tryon::export::export_garment(path, &sim.cloth.pos, &sim.cloth.triangles, &sim.cloth.uvs)?;
        eprintln!("tryon: garment exported to {}", path.display());
    }
    if let Some(path) = &a.screenshot {
        screenshot(&scene.body, &sim, path)?;
    }
    if diverged {
        anyhow::bail!("the simulation diverged (see the report)");
    }
    Ok(())
}

#[cfg(feature = "viewer")]
fn screenshot(
    body: &tryon::mesh::TriMesh,
    sim: &Simulation,
    path: &std::path::Path,
) -> anyhow::Result<()> {
    use tryon::gpu::render::{screenshot_scene, ClothDraw, RenderOptions, Scene as DrawScene};
    let cloth = ClothDraw {
        positions: &sim.cloth.pos,
        triangles: &sim.cloth.triangles,
        colliding: &sim.cloth.in_contact,
    };
    screenshot_scene(
        &DrawScene {
            avatar: Some(body),
            cloth: Some(cloth),
            options: RenderOptions::default(),
        },
        1280,
        960,
        path,
    )?;
    eprintln!("tryon: screenshot written to {}", path.display());
    Ok(())
}

#[cfg(not(feature = "viewer"))]
fn screenshot(_: &tryon::mesh::TriMesh, _: &Simulation, _: &std::path::Path) -> anyhow::Result<()> {
    anyhow::bail!("--screenshot needs the `viewer` feature (the offscreen renderer)")
}
