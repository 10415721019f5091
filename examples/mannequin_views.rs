//! Debug tool for the default mannequin: builds it, prints its facts and girths, writes shaded
//! orthographic front/side PNGs (and optionally the GLB asset); also inspects other avatars.
//!
//! `cargo run --no-default-features --release --example mannequin_views -- [--asset assets/mannequin.glb] [--out DIR] [FILE...]`

#![allow(clippy::unwrap_used)]

use std::path::{Path, PathBuf};

use glam::Vec3;
use tryon::body::mannequin::{make_mannequin, Measurements};
use tryon::body::measure::body_girths;
use tryon::mesh::import::{load_mesh, Units};
use tryon::mesh::topology::facts;
use tryon::TriMesh;

/// Orthographic shaded render looking along `view` (front: -Z, side: -X), `px_h` pixels tall.
fn render(mesh: &TriMesh, side: bool, px_h: u32, path: &Path) {
    let b = mesh.aabb().padded(0.02);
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
    for t in &mesh.triangles {
        let p = t.map(|i| mesh.positions[i as usize]);
        let n = (p[1] - p[0]).cross(p[2] - p[0]).normalize_or_zero();
        let nv = if side { Vec3::new(n.z, n.y, n.x) } else { n };
        let shade = (0.25 + 0.75 * nv.dot(light).max(0.0)).min(1.0);
        let s = p.map(|q| ((u_of(q) - umin) * scale, (b.max.y - q.y) * scale, w_of(q)));
        let minx = s.iter().map(|v| v.0).fold(f32::INFINITY, f32::min).max(0.0) as u32;
        let maxx = (s.iter().map(|v| v.0).fold(0.0, f32::max).ceil() as u32).min(w - 1);
        let miny = s.iter().map(|v| v.1).fold(f32::INFINITY, f32::min).max(0.0) as u32;
        let maxy = (s.iter().map(|v| v.1).fold(0.0, f32::max).ceil() as u32).min(h - 1);
        let area = (s[1].0 - s[0].0) * (s[2].1 - s[0].1) - (s[2].0 - s[0].0) * (s[1].1 - s[0].1);
        if area.abs() < 1e-12 {
            continue;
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
                let z = w0 * s[0].2 + w1 * s[1].2 + w2 * s[2].2;
                let k = (y * w + x) as usize;
                if z > depth[k] {
                    depth[k] = z;
                    let c = (shade * 230.0) as u8;
                    img.put_pixel(x, y, image::Rgb([c, c, (c as f32 * 0.92) as u8]));
                }
            }
        }
    }
    img.save(path).expect("write png");
}

fn describe(name: &str, mesh: &TriMesh) {
    let f = facts(mesh);
    let g = body_girths(mesh);
    println!("{name}: {}", serde_json::to_string(&f).unwrap());
    println!("{name}: girths {}", serde_json::to_string(&g).unwrap());
    let h = f.height_m;
    for frac in [0.45, 0.48, 0.52, 0.56, 0.615, 0.67, 0.72, 0.76, 0.80, 0.83] {
        let loops = tryon::body::measure::slice_loops(mesh, f.bbox_min_m[1] + frac * h);
        let desc: Vec<String> = loops
            .iter()
            .filter(|l| l.area_m2 > 0.002)
            .map(|l| {
                let (mut x0, mut x1, mut z0, mut z1) = (f32::MAX, f32::MIN, f32::MAX, f32::MIN);
                for p in &l.points {
                    x0 = x0.min(p[0]);
                    x1 = x1.max(p[0]);
                    z0 = z0.min(p[1]);
                    z1 = z1.max(p[1]);
                }
                format!(
                    "[x {x0:.3}..{x1:.3} z {z0:.3}..{z1:.3} P {:.3}]",
                    l.perimeter_m
                )
            })
            .collect();
        println!("  {frac:.3}: {}", desc.join(" "));
    }
}

fn main() {
    let mut args = std::env::args().skip(1);
    let mut out = PathBuf::from("/tmp/mannequin");
    let mut asset: Option<PathBuf> = None;
    let mut files = Vec::new();
    while let Some(a) = args.next() {
        match a.as_str() {
            "--out" => out = PathBuf::from(args.next().expect("--out DIR")),
            "--asset" => asset = Some(PathBuf::from(args.next().expect("--asset FILE"))),
            f => files.push(PathBuf::from(f)),
        }
    }
    std::fs::create_dir_all(&out).expect("out dir");
    for f in &files {
        let units = if f.to_string_lossy().contains("-dm") {
            Units::Dm
        } else {
            Units::M
        };
        let l = load_mesh(f, units).unwrap_or_else(|e| panic!("{e}"));
        let stem = f.file_stem().unwrap().to_string_lossy().to_string();
        describe(&stem, &l.mesh);
        println!("{stem}: skinned {} warnings {:?}", l.skinned, l.warnings);
        render(&l.mesh, false, 700, &out.join(format!("{stem}-front.png")));
        render(&l.mesh, true, 700, &out.join(format!("{stem}-side.png")));
    }
    if files.is_empty() {
        let t = std::time::Instant::now();
        let m = Measurements::default();
        let mesh = make_mannequin(&m).unwrap_or_else(|e| panic!("{e}"));
        println!("built in {:.2} s", t.elapsed().as_secs_f32());
        describe("mannequin", &mesh);
        render(&mesh, false, 700, &out.join("mannequin-front.png"));
        render(&mesh, true, 700, &out.join("mannequin-side.png"));
        if let Some(a) = asset {
            tryon::mesh::gltf_write::write_glb(&a, &mesh, None).expect("write glb");
            println!("wrote {}", a.display());
        }
    }
}
