//! `tryon compare`: the paper's comparison made headlessly. Two simulations of the same scene
//! with identical inputs, one Discrete (Vassilev 2001) and one Continuous (Lin et al. 2015), are
//! stepped in lockstep for N frames, measured exactly (`report::measure`), rendered side by side
//! with their figures burned in (`OUT.png`), plus a close-up where the bumpy-vs-smooth
//! difference shows (`OUT-zoom.png`: shaded, and coloured by the distance to the body, as in
//! the paper's Fig. 7), and a JSON summary (`OUT.json`).

use super::SceneArgs;
use glam::Vec3;
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::time::Instant;
use tryon::app::picture;
use tryon::gpu::render::{
    render_offscreen, scene_bounds, ClothDraw, OrbitCamera, RenderOptions, Scene as DrawScene,
};
use tryon::gpu::Gpu;
use tryon::mesh::exact::ExactBody;
use tryon::params::{CollisionMode, SimParams};
use tryon::report::{self, Accuracy};
use tryon::sim::Simulation;

/// Options of `tryon compare`.
#[derive(Debug, clap::Args)]
pub struct CompareArgs {
    #[command(flatten)]
    scene: SceneArgs,
    /// Frames to simulate (1/60 s each) before the picture.
    #[arg(long, default_value_t = 300)]
    frames: u32,
    /// Output PNG; `OUT-zoom.png` and `OUT.json` are written next to it.
    #[arg(long)]
    out: PathBuf,
    /// Width of each half, pixels.
    #[arg(long, default_value_t = 800)]
    width: u32,
    /// Height of the picture, pixels.
    #[arg(long, default_value_t = 900)]
    height: u32,
    /// Print progress every this many frames (0: quiet).
    #[arg(long, default_value_t = 0)]
    progress: u32,
}

/// One side's figures in the JSON.
#[derive(Debug, Serialize)]
struct Side {
    collision: String,
    penetrating_particles: usize,
    max_penetration_mm: f64,
    contact_distance_mm: report::Stats,
    contact_layer_mm: report::Stats,
    collision_ms_per_step: f64,
    cloth_ms_per_step: f64,
    frames: u64,
    diverged: bool,
}

/// The JSON summary.
#[derive(Debug, Serialize)]
struct Summary {
    avatar: String,
    garment: String,
    particles: usize,
    frames: u32,
    epsilon_m: f32,
    map_size: u32,
    friction: f32,
    discrete: Side,
    continuous: Side,
    image: String,
    zoom_image: String,
    zoom_target_m: [f32; 3],
    heat_max_mm: f32,
    wall_ms: f64,
}

fn draw(s: &Simulation) -> ClothDraw<'_> {
    ClothDraw {
        positions: &s.cloth.pos,
        triangles: &s.cloth.triangles,
        colliding: &s.cloth.in_contact,
    }
}

fn sibling(out: &Path, suffix: &str, ext: &str) -> PathBuf {
    let stem = out
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "compare".into());
    out.with_file_name(format!("{stem}{suffix}.{ext}"))
}

/// Runs `tryon compare`.
pub fn run(a: CompareArgs) -> anyhow::Result<()> {
    let wall = Instant::now();
    if a.width < 64 || a.height < 64 || a.width > 4096 || a.height > 4096 {
        anyhow::bail!("--width and --height must be within 64..=4096 pixels");
    }
    let params = a.scene.sim_params()?;
    // the three outputs checked before the work (none may be an input, e.g. X.json)
    let mut outs = a.scene.outputs();
    let image_out = outs.plan("--out", &a.out, &["png"])?;
    let zoom_path = sibling(&a.out, "-zoom", "png");
    let zoom_out = outs.plan("--out (its close-up)", &zoom_path, &["png"])?;
    let json_path = sibling(&a.out, "", "json");
    let json_out = outs.plan("--out (its JSON summary)", &json_path, &["json"])?;
    let scene = a.scene.load_scene(&params)?;
    let spinner = super::progress::bake_spinner(params.map_size);
    let maps = tryon::bake::bake_cpu(&scene.body, params.epsilon_m, params.map_size);
    spinner.finish_and_clear();
    let maps = maps?;
    let mk = |mode: CollisionMode| {
        let mut s = Simulation::new(
            scene.cloth.clone(),
            maps.clone(),
            SimParams {
                collision: mode,
                ..params.clone()
            },
        );
        s.weld = scene.weld;
        s
    };
    let mut sims = [mk(CollisionMode::Discrete), mk(CollisionMode::Continuous)];
    let mut diverged = [false, false];
    let body_box = scene.body.aabb();
    let limit = body_box.padded(body_box.size().max_element().max(0.1) * 3.0);
    let bar = super::progress::frames(a.frames, "draping both");
    for f in 0..a.frames {
        bar.inc(1);
        let [d, c] = &mut sims;
        let run_d = !diverged[0];
        let run_c = !diverged[1];
        rayon::join(
            || {
                if run_d {
                    d.step_frame();
                }
            },
            || {
                if run_c {
                    c.step_frame();
                }
            },
        );
        for (k, s) in sims.iter().enumerate() {
            if !diverged[k]
                && (s.cloth.has_nan() || s.cloth.pos.iter().any(|p| !limit.contains(*p)))
            {
                diverged[k] = true;
                eprintln!(
                    "tryon: warning: the {} cloth diverged at frame {f}; it stops there",
                    s.params().collision.name()
                );
            }
        }
        if diverged.iter().all(|&d| d) {
            break;
        }
        if a.progress > 0 && (f + 1) % a.progress == 0 {
            eprintln!(
                "frame {:>5}  max speed discrete {:.3} m/s, continuous {:.3} m/s",
                f + 1,
                sims[0].cloth.max_speed(),
                sims[1].cloth.max_speed()
            );
        }
    }
    bar.finish_and_clear();
    let exact = ExactBody::new(&scene.body);
    let acc: Vec<Accuracy> = sims
        .iter()
        .map(|s| report::measure(&exact, &body_box, &s.cloth, params.epsilon_m))
        .collect();
    let layer: Vec<report::Stats> = sims
        .iter()
        .map(|s| report::contact_layer(&exact, &s.cloth))
        .collect();
    let per_step = |s: &Simulation| {
        let steps = s.totals.steps.max(1) as f64;
        (s.totals.collision_ms / steps, s.totals.cloth_ms / steps)
    };
    let gpu = Gpu::new_headless()?;
    let options = RenderOptions::default();
    // one camera for both halves, framed on the avatar and both cloths
    let mut bounds = scene_bounds(&DrawScene {
        avatar: Some(&scene.body),
        cloth: Some(draw(&sims[0])),
        options,
    });
    let b1 = scene_bounds(&DrawScene {
        avatar: None,
        cloth: Some(draw(&sims[1])),
        options,
    });
    if b1.is_valid() {
        bounds.grow(b1.min);
        bounds.grow(b1.max);
    }
    let (w, h) = (a.width, a.height);
    let mut camera = OrbitCamera::default();
    camera.frame(&bounds, w as f32 / h as f32);
    let mut halves = Vec::new();
    for (k, s) in sims.iter().enumerate() {
        let mut img = render_offscreen(
            &gpu,
            &DrawScene {
                avatar: Some(&scene.body),
                cloth: Some(draw(s)),
                options,
            },
            &camera,
            w,
            h,
        )?;
        let (col, _) = per_step(s);
        let (_, cl) = per_step(s);
        let lines = picture::lane_lines(
            s.params().collision,
            Some(acc[k].contact_distance_mm.std),
            Some(acc[k].penetrating_particles),
            Some(col + cl),
        );
        picture::label_box(&mut img, 14, 14, 17.0, &lines);
        halves.push(img);
    }
    let mut full = picture::side_by_side(&halves[0], &halves[1]);
    let caption = format!(
        "{} on {}, {} frames, eps {:.1} mm, map {}, fric {}",
        Path::new(&scene.garment_label)
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default(),
        Path::new(&scene.avatar_label)
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default(),
        sims[1].totals.frames,
        params.epsilon_m * 1e3,
        params.map_size,
        params.friction
    );
    let ch = full.height() as i32;
    picture::label_box(&mut full, 14, ch - 44, 14.0, &[caption]);
    image_out.write_with(|tmp| Ok(full.save(tmp)?))?;

    // close-up: where the continuous cloth touches the body, upper part (shoulders / chest)
    let dist_mm: Vec<Vec<f32>> = sims
        .iter()
        .map(|s| {
            s.cloth
                .pos
                .iter()
                .map(|p| {
                    let d = exact.distance(*p) * 1e3;
                    if body_box.contains(*p) && exact.is_inside(*p) {
                        0.0
                    } else {
                        d
                    }
                })
                .collect()
        })
        .collect();
    let band_mm = (params.epsilon_m * 2.0 * 1e3).max(2.0);
    let near: Vec<Vec3> = sims[1]
        .cloth
        .pos
        .iter()
        .zip(&dist_mm[1])
        .filter(|(_, d)| **d <= band_mm)
        .map(|(p, _)| *p)
        .collect();
    let target = if near.is_empty() {
        bounds.center()
    } else {
        let (lo, hi) = near.iter().fold((f32::MAX, f32::MIN), |(lo, hi), p| {
            (lo.min(p.y), hi.max(p.y))
        });
        let cut = hi - 0.3 * (hi - lo);
        let top: Vec<Vec3> = near.iter().copied().filter(|p| p.y >= cut).collect();
        top.iter().copied().sum::<Vec3>() / top.len().max(1) as f32
    };
    let mut zoom = camera;
    zoom.target = target;
    zoom.distance = camera.distance * 0.35;
    let (zw, zh) = (w, (h * 2 / 3).max(64));
    let heat_max = (params.epsilon_m * 3.0 * 1e3).max(3.0);
    let mut shaded = Vec::new();
    let mut heat = Vec::new();
    for (k, s) in sims.iter().enumerate() {
        let mut img = render_offscreen(
            &gpu,
            &DrawScene {
                avatar: Some(&scene.body),
                cloth: Some(draw(s)),
                options,
            },
            &zoom,
            zw,
            zh,
        )?;
        picture::label_box(
            &mut img,
            12,
            12,
            16.0,
            &picture::lane_lines(
                s.params().collision,
                Some(acc[k].contact_distance_mm.std),
                None,
                None,
            ),
        );
        shaded.push(img);
        let mut hm = picture::heat_render(
            &s.cloth.pos,
            &s.cloth.triangles,
            &dist_mm[k],
            heat_max,
            zoom.clip_from_world(zw as f32 / zh as f32),
            zoom.eye(),
            zw,
            zh,
        );
        picture::heat_legend(
            &mut hm,
            heat_max,
            "mm",
            "cloth distance to the body surface",
        );
        heat.push(hm);
    }
    let zoom_img = picture::stacked(
        &picture::side_by_side(&shaded[0], &shaded[1]),
        &picture::side_by_side(&heat[0], &heat[1]),
    );
    zoom_out.write_with(|tmp| Ok(zoom_img.save(tmp)?))?;

    let side = |k: usize| {
        let (col, cl) = per_step(&sims[k]);
        Side {
            collision: sims[k].params().collision.name().into(),
            penetrating_particles: acc[k].penetrating_particles,
            max_penetration_mm: acc[k].max_penetration_mm,
            contact_distance_mm: acc[k].contact_distance_mm,
            contact_layer_mm: layer[k],
            collision_ms_per_step: col,
            cloth_ms_per_step: cl,
            frames: sims[k].totals.frames,
            diverged: diverged[k],
        }
    };
    let summary = Summary {
        avatar: scene.avatar_label.clone(),
        garment: scene.garment_label.clone(),
        particles: scene.cloth.len(),
        frames: a.frames,
        epsilon_m: params.epsilon_m,
        map_size: params.map_size,
        friction: params.friction,
        discrete: side(0),
        continuous: side(1),
        image: a.out.display().to_string(),
        zoom_image: zoom_path.display().to_string(),
        zoom_target_m: target.to_array(),
        heat_max_mm: heat_max,
        wall_ms: wall.elapsed().as_secs_f64() * 1e3,
    };
    json_out.write(serde_json::to_string_pretty(&summary)?.as_bytes())?;
    eprintln!(
        "tryon: contact-distance std: discrete {:.3} mm ({} penetrating), continuous {:.3} mm ({} penetrating); in-contact layer std: discrete {:.3} mm, continuous {:.3} mm; {} , {} and {}",
        acc[0].contact_distance_mm.std,
        acc[0].penetrating_particles,
        acc[1].contact_distance_mm.std,
        acc[1].penetrating_particles,
        layer[0].std,
        layer[1].std,
        a.out.display(),
        zoom_path.display(),
        json_path.display()
    );
    if diverged.iter().any(|&d| d) {
        anyhow::bail!("a simulation diverged (see {})", json_path.display());
    }
    Ok(())
}
