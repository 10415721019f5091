//! Debug tool for sewing and draping: loads an avatar and a pattern like `tryon drape`, simulates,
//! prints the seam gap / penetration / bounding box every few frames and writes orthographic
//! front and side PNGs of body (grey) and garment (orange, blue on its wrong side) at chosen
//! frames, so a drape can be looked at without a renderer.
//!
//! `cargo run --release --no-default-features --example garment_views -- AVATAR PATTERN
//!  [--frames N] [--spacing M] [--dump F1,F2,..] [--out DIR]`

use glam::Vec3;
use std::path::{Path, PathBuf};
use std::time::Instant;
use tryon::mesh::exact::ExactBody;
use tryon::scene::{GarmentSpec, Scene};
use tryon::sim::Simulation;
use tryon::{SimParams, TriMesh};

/// Orthographic render of body and garment; `side` looks along -X, else along -Z.
fn render(
    body: &TriMesh,
    cloth_pos: &[Vec3],
    cloth_tris: &[[u32; 3]],
    side: bool,
    px_h: u32,
    path: &Path,
) {
    let mut b = body.aabb();
    for p in cloth_pos {
        b.grow(*p);
    }
    let b = b.padded(0.02);
    let u_of = |p: Vec3| if side { p.z } else { p.x };
    let w_of = |p: Vec3| if side { p.x } else { p.z };
    let (umin, umax) = if side {
        (b.min.z, b.max.z)
    } else {
        (b.min.x, b.max.x)
    };
    let scale = px_h as f32 / b.size().y;
    let w = ((umax - umin) * scale).ceil() as u32;
    let h = px_h;
    let mut depth = vec![f32::NEG_INFINITY; (w * h) as usize];
    let mut img = image::RgbImage::from_pixel(w, h, image::Rgb([30, 30, 40]));
    let light = Vec3::new(0.4, 0.6, 1.0).normalize();
    let mut draw = |p: [Vec3; 3], garment: bool| {
        let n = (p[1] - p[0]).cross(p[2] - p[0]).normalize_or_zero();
        // the side view looks from -X toward +X (front to the right): view z is -x
        let nv = if side { Vec3::new(n.z, n.y, -n.x) } else { n };
        let facing = nv.z >= 0.0;
        let shade = (0.3 + 0.7 * nv.dot(light).abs()).min(1.0);
        let s = p.map(|q| {
            (
                (u_of(q) - umin) * scale,
                (b.max.y - q.y) * scale,
                w_of(q) * if side { -1.0 } else { 1.0 },
            )
        });
        let minx = s.iter().map(|v| v.0).fold(f32::INFINITY, f32::min).max(0.0) as u32;
        let maxx = (s.iter().map(|v| v.0).fold(0.0, f32::max).ceil() as u32).min(w - 1);
        let miny = s.iter().map(|v| v.1).fold(f32::INFINITY, f32::min).max(0.0) as u32;
        let maxy = (s.iter().map(|v| v.1).fold(0.0, f32::max).ceil() as u32).min(h - 1);
        let area = (s[1].0 - s[0].0) * (s[2].1 - s[0].1) - (s[2].0 - s[0].0) * (s[1].1 - s[0].1);
        if area.abs() < 1e-12 {
            return;
        }
        for y in miny..=maxy {
            for x in minx..=maxx {
                let (px, py) = (x as f32 + 0.5, y as f32 + 0.5);
                let e = |a: (f32, f32, f32), b: (f32, f32, f32)| {
                    (b.0 - a.0) * (py - a.1) - (px - a.0) * (b.1 - a.1)
                };
                let w0 = e(s[1], s[2]) / area;
                let w1 = e(s[2], s[0]) / area;
                let w2 = e(s[0], s[1]) / area;
                if w0 < 0.0 || w1 < 0.0 || w2 < 0.0 {
                    continue;
                }
                let z = w0 * s[0].2 + w1 * s[1].2 + w2 * s[2].2 + if garment { 0.002 } else { 0.0 };
                let k = (y * w + x) as usize;
                if z > depth[k] {
                    depth[k] = z;
                    let c = shade * 230.0;
                    let rgb = if !garment {
                        [c as u8, c as u8, (c * 0.92) as u8]
                    } else if facing {
                        [c as u8, (c * 0.55) as u8, (c * 0.2) as u8]
                    } else {
                        [(c * 0.2) as u8, (c * 0.45) as u8, c as u8]
                    };
                    img.put_pixel(x, y, image::Rgb(rgb));
                }
            }
        }
    };
    for t in &body.triangles {
        draw(t.map(|i| body.positions[i as usize]), false);
    }
    for t in cloth_tris {
        draw(t.map(|i| cloth_pos[i as usize]), true);
    }
    if let Err(e) = img.save(path) {
        eprintln!("cannot write {}: {e}", path.display());
    }
}

fn main() -> anyhow::Result<()> {
    let mut args = std::env::args().skip(1);
    let mut files = Vec::new();
    let mut frames = 120u32;
    let mut spacing = 0.02f32;
    let mut dump: Vec<u32> = vec![0];
    let mut out = PathBuf::from("/tmp/garment_views");
    let mut every = 10u32;
    let mut sets = serde_json::Map::new();
    while let Some(a) = args.next() {
        let mut val = || {
            args.next()
                .ok_or_else(|| anyhow::anyhow!("{a} needs a value"))
        };
        match a.as_str() {
            "--frames" => frames = val()?.parse()?,
            "--spacing" => spacing = val()?.parse()?,
            "--every" => every = val()?.parse()?,
            "--dump" => dump = val()?.split(',').filter_map(|s| s.parse().ok()).collect(),
            "--out" => out = PathBuf::from(val()?),
            "--set" => {
                let kv = val()?;
                let (k, v) = kv
                    .split_once('=')
                    .ok_or_else(|| anyhow::anyhow!("--set KEY=VALUE"))?;
                sets.insert(k.to_string(), serde_json::from_str(v)?);
            }
            _ => files.push(PathBuf::from(a)),
        }
    }
    anyhow::ensure!(
        files.len() == 2,
        "usage: garment_views AVATAR PATTERN [options]"
    );
    std::fs::create_dir_all(&out)?;
    sets.insert("particle_spacing_m".into(), serde_json::json!(spacing));
    let params: SimParams = serde_json::from_value(serde_json::Value::Object(sets))?;
    let wall = Instant::now();
    let scene = Scene::load(
        &files[0],
        "m",
        &GarmentSpec::Pattern(files[1].clone()),
        &params,
    )?;
    let maps = tryon::bake::bake_cpu(&scene.body, params.epsilon_m, params.map_size)?;
    let stem = files[1]
        .file_stem()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_default();
    let mut sim = Simulation::new(scene.cloth, maps, params.clone());
    sim.weld = scene.weld;
    let exact = ExactBody::new(&scene.body);
    let body_box = scene.body.aabb();
    println!(
        "{stem}: {} particles, {} seams, gap {:.1} mm, body y {:.3}..{:.3}",
        sim.cloth.len(),
        sim.cloth.seams.len(),
        sim.cloth.max_seam_gap_m() * 1e3,
        body_box.min.y,
        body_box.max.y
    );
    if let Ok(raw) = tryon::garment::load_garment(&files[1], &body_box, &params) {
        println!(
            "before fitting to the body: right side outward {:.1} % of the area",
            100.0 * tryon::garment::fit::outward_fraction(&raw.positions, &raw.triangles, &exact)
        );
    }
    println!(
        "right side outward: {:.1} % of the area",
        100.0 * tryon::garment::fit::outward_fraction(&sim.cloth.pos, &sim.cloth.triangles, &exact)
    );
    for f in 0..=frames {
        if dump.contains(&f) {
            for side in [false, true] {
                let name = format!("{stem}-{f:04}-{}.png", if side { "side" } else { "front" });
                render(
                    &scene.body,
                    &sim.cloth.pos,
                    &sim.cloth.triangles,
                    side,
                    700,
                    &out.join(name),
                );
            }
        }
        if f % every == 0 || f == frames {
            let acc = tryon::report::measure(&exact, &body_box, &sim.cloth, params.epsilon_m);
            let cb = sim.cloth.aabb();
            println!(
                "frame {f:4} t {:5.2}s  gap {:7.1} mm  seams {:4}  pen {:4}  y {:.3}..{:.3}  x {:.3}..{:.3}  z {:.3}..{:.3}  KE {:.2e}  wall {:.1}s",
                sim.time_s,
                sim.cloth.max_seam_gap_m() * 1e3,
                sim.cloth.seams.len(),
                acc.penetrating_particles,
                cb.min.y,
                cb.max.y,
                cb.min.x,
                cb.max.x,
                cb.min.z,
                cb.max.z,
                sim.cloth.kinetic_energy(),
                wall.elapsed().as_secs_f32()
            );
        }
        if f == frames {
            // how far the fabric is from its flat rest shape (tension only: stretch > 1)
            let mut strain: Vec<f32> = sim
                .cloth
                .stretch
                .iter()
                .map(|s| {
                    sim.cloth.pos[s.i as usize].distance(sim.cloth.pos[s.j as usize])
                        / s.rest_m.max(1e-9)
                })
                .collect();
            strain.sort_unstable_by(f32::total_cmp);
            let q = |x: f64| {
                strain
                    .get(((strain.len() as f64 - 1.0) * x) as usize)
                    .copied()
            };
            println!(
                "edge length / rest: median {:.3}, 99th percentile {:.3}, max {:.3}",
                q(0.5).unwrap_or(1.0),
                q(0.99).unwrap_or(1.0),
                q(1.0).unwrap_or(1.0)
            );
        }
        if f < frames {
            sim.step_frame();
        }
    }
    Ok(())
}
