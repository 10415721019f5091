//! `tryon drape`: load, bake (CPU reference baker), simulate N frames, report.

use super::SceneArgs;
use std::path::PathBuf;
use std::time::Instant;
use tryon::mesh::exact::ExactBody;
use tryon::report::{self, AvatarInfo, DrapeReport, GarmentInfo, GuardInfo, ParamInfo, Timing};
use tryon::scene::SceneFile;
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
    /// A scene saved by the viewer (avatar, garment, parameters, pins); the other flags
    /// override what it says.
    #[arg(long = "scene", value_name = "FILE")]
    scene_file: Option<PathBuf>,
    /// Simulate until the garment is at rest (every particle slower than 2 cm/s for 1 simulated
    /// second, or all asleep) or MAX_SIMULATED_S seconds have been simulated (default 30);
    /// replaces --frames.
    #[arg(long, value_name = "MAX_SIMULATED_S", num_args = 0..=1, default_missing_value = "30")]
    until_rest: Option<f64>,
}

/// Runs `tryon drape`.
pub fn run(a: DrapeArgs) -> anyhow::Result<()> {
    let wall = Instant::now();
    if let Some(cap) = a.until_rest {
        if !(cap.is_finite() && cap > 0.0) {
            anyhow::bail!(
                "--until-rest {cap}: the cap must be a positive number of simulated seconds"
            );
        }
    }
    let file = a.scene_file.as_deref().map(SceneFile::load).transpose()?;
    let params = match &file {
        Some(f) => a.scene.sim_params_over(f.params.clone())?,
        None => a.scene.sim_params()?,
    };
    // the scene file names the avatar and garment the flags leave out
    let mut args = a.scene.clone();
    if let Some(f) = &file {
        if args.avatar.is_none() {
            args.avatar = f.avatar.clone();
        }
        if args.garment.is_none() {
            args.garment = Some(f.garment.clone());
        }
    }
    // every output checked before the work
    let mut outs = args.outputs();
    let report_out = match &a.report {
        Some(p) => Some(outs.plan("--report", p, &[])?),
        None => None,
    };
    let export_out = match &a.export {
        Some(p) => Some(outs.plan("--export", p, &["glb", "obj"])?),
        None => None,
    };
    let shot_out = match &a.screenshot {
        Some(p) => {
            let out = outs.plan("--screenshot", p, &["png"])?;
            screenshot_available()?;
            Some(out)
        }
        None => None,
    };
    let mut scene = args.load_scene(&params)?;
    if let Some(f) = file.as_ref().filter(|_| a.scene.garment.is_none()) {
        f.apply_pins(&mut scene.cloth)?;
    }
    let t = Instant::now();
    let spinner = super::progress::bake_spinner(params.map_size);
    let layers = if a.two_maps {
        None
    } else {
        match tryon::bake::bake_for_collision(&scene.body, params.epsilon_m, params.map_size) {
            Ok(l) => Some(l),
            Err(e) => {
                spinner.finish_and_clear();
                return Err(e.into());
            }
        }
    };
    let maps = match &layers {
        Some(l) => Ok(l.slabs[0].clone()),
        None => tryon::bake::bake_cpu(&scene.body, params.epsilon_m, params.map_size),
    };
    spinner.finish_and_clear();
    let maps = maps?;
    let bake_ms = t.elapsed().as_secs_f64() * 1e3;
    if let Some(l) = &layers {
        eprintln!(
            "tryon: layered maps: {} layers, {} pixels with more than two crossings (max {} crossings){}",
            l.stats.layers,
            l.stats.multi_pixels,
            l.stats.max_crossings,
            if l.needs_layers() { "" } else { ": two maps suffice" }
        );
        if let Some(s) = l.side() {
            eprintln!(
                "tryon: side view: the front/back maps miss {} of {} points under the surface, the side maps catch {} of them; read in {} tiles",
                s.stats.missed_front,
                s.stats.probes,
                s.stats.missed_front - s.stats.missed_both,
                s.stats.tiles
            );
        }
    }
    let mut sim = Simulation::new(scene.cloth, maps, params.clone());
    sim.set_layers(layers.map(std::sync::Arc::new));
    sim.weld = scene.weld;
    let mut last = Default::default();
    let mut diverged = false;
    let body_box = scene.body.aabb();
    let limit = body_box.padded(body_box.size().max_element().max(0.1) * 3.0);
    let frames = match a.until_rest {
        Some(cap) => (cap / params.frame_dt_s as f64).ceil() as u32,
        None => a.frames,
    };
    let mut rest_tracker = tryon::sim::RestTracker::default();
    let mut rest = report::RestInfo::default();
    let mut frame_ms = Vec::with_capacity(frames as usize);
    let loop_start = Instant::now();
    let bar = super::progress::frames(frames, "draping");
    for f in 0..frames {
        let t0 = Instant::now();
        last = sim.step_frame();
        bar.inc(1);
        frame_ms.push(t0.elapsed().as_secs_f64() * 1e3);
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
                "frame {:>5}  contacts {:>6}  substeps {:>4}  iterations {:>4}  collision {:.2} ms  cloth {:.2} ms  self {:.1} ms / {} contacts  KE {:.3e} J  max speed {:.2} m/s  seam gap {:.1} mm  max strain {:.3}",
                f + 1, last.particles_in_contact, last.substeps, last.stages.iterations, last.collision_ms, last.cloth_ms, last.stages.self_ms, last.stages.self_contacts, sim.cloth.kinetic_energy(), sim.cloth.max_speed(), sim.cloth.max_seam_gap_m() * 1e3, report::strain(&sim.cloth).max
            );
        }
        let still = rest_tracker.update(&sim.cloth.pos, params.frame_dt_s);
        if a.until_rest.is_some() && (still || sim.at_rest()) {
            rest.reached = true;
            break;
        }
    }
    rest.simulated_s = sim.time_s;
    rest.wall_s = loop_start.elapsed().as_secs_f64();
    if a.until_rest.is_some() {
        eprintln!(
            "tryon: {} after {:.2} s simulated, {:.2} s wall",
            if rest.reached {
                "at rest"
            } else {
                "NOT at rest"
            },
            rest.simulated_s,
            rest.wall_s
        );
    }
    bar.finish_and_clear();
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
        tryon::params::Integrator::Pd => (
            params.frame_dt_s / params.pd_substeps as f32,
            params.pd_substeps,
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
            frame_p50: report::quantile(&frame_ms, 0.5),
            frame_p95: report::quantile(&frame_ms, 0.95),
        },
        penetrating_particles: acc.penetrating_particles,
        max_penetration_mm: acc.max_penetration_mm,
        contact_distance_mm: acc.contact_distance_mm,
        contact_layer_mm: report::contact_layer(&exact, &sim.cloth),
        max_seam_gap_mm: sim.cloth.max_seam_gap_m() as f64 * 1e3,
        strain: report::strain(&sim.cloth),
        rest,
        contacts_last_frame: last.particles_in_contact,
        degenerate_contacts: sim.totals.degenerate,
        nan: sim.cloth.has_nan(),
        diverged,
        kinetic_energy_j: sim.cloth.kinetic_energy(),
        guard: GuardInfo::from_totals(&sim.totals),
        quality: report::quality(&sim.cloth, &params),
    };
    let json = serde_json::to_string_pretty(&r)?;
    match report_out {
        Some(out) => {
            let path = out.path().to_path_buf();
            out.write(json.as_bytes())?;
            eprintln!(
                "tryon: {} frames, {} particles, penetrating {}, contact distance std {:.3} mm, collision {:.3} ms/step, cloth {:.3} ms/step; report in {}",
                r.frames, r.garment.particles, r.penetrating_particles, r.contact_distance_mm.std,
                r.timing_ms.collision_per_step, r.timing_ms.cloth_per_step, path.display()
            );
        }
        None => super::print_stdout(&json)?,
    }
    if let Some(out) = export_out {
        let path = out.path().to_path_buf();
        out.write_with(|tmp| {
            tryon::export::export_garment(tmp, &sim.cloth.pos, &sim.cloth.triangles, &sim.cloth.uvs)
        })?;
        eprintln!("tryon: garment exported to {}", path.display());
    }
    if let Some(out) = shot_out {
        let path = out.path().to_path_buf();
        out.write_with(|tmp| screenshot(&scene.body, &sim, tmp))?;
        eprintln!("tryon: screenshot written to {}", path.display());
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
    Ok(())
}

/// Whether this build can render `--screenshot` (checked before the work).
fn screenshot_available() -> anyhow::Result<()> {
    if cfg!(feature = "viewer") {
        Ok(())
    } else {
        anyhow::bail!("--screenshot needs the `viewer` feature (the offscreen renderer)")
    }
}

#[cfg(not(feature = "viewer"))]
fn screenshot(_: &tryon::mesh::TriMesh, _: &Simulation, _: &std::path::Path) -> anyhow::Result<()> {
    screenshot_available()
}
