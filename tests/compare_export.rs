//! Garment export round trips (GLB and OBJ back through `mesh::import::load_mesh`, and the
//! `gltf` crate's own import/validation) and a smoke test of `tryon compare` on a small scene
//! (GPU: skipped with a notice where no adapter exists, never in CI).

#![allow(clippy::unwrap_used)]

use glam::Vec3;
use std::path::PathBuf;
use tryon::mesh::import::{load_mesh, Units};
use tryon::params::SimParams;

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("tryon-compare-export-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// A draped-looking cloth: a sheet dropped for a few frames onto a sphere, with its UVs.
fn draped_cloth() -> tryon::cloth::Cloth {
    let body = tryon::body::shapes::uv_sphere(Vec3::new(0.0, 1.0, 0.0), 0.3, 24, 48);
    let params = SimParams {
        map_size: 128,
        ..SimParams::default()
    };
    let mut cloth = tryon::cloth::sheet::sheet_cloth(&body.aabb(), 400, &params);
    if cloth.uvs.len() != cloth.len() {
        // give the sheet pattern coordinates if the builder did not
        cloth.uvs = cloth.pos.iter().map(|p| [p.x, p.z]).collect();
    }
    let maps = tryon::bake::bake_cpu(&body, params.epsilon_m, params.map_size).unwrap();
    let mut sim = tryon::sim::Simulation::new(cloth, maps, params);
    for _ in 0..20 {
        sim.step_frame();
    }
    assert!(!sim.cloth.has_nan());
    sim.into_cloth()
}

fn check_round_trip(ext: &str) {
    let cloth = draped_cloth();
    let path = tmp(&format!("garment.{ext}"));
    tryon::export::export_garment(&path, &cloth.pos, &cloth.triangles, &cloth.uvs).unwrap();
    let loaded = load_mesh(&path, Units::M).unwrap();
    assert_eq!(
        loaded.mesh.positions.len(),
        cloth.pos.len(),
        "{ext}: vertex count"
    );
    assert_eq!(
        loaded.mesh.triangles.len(),
        cloth.triangles.len(),
        "{ext}: triangle count"
    );
    let ex = tryon::export::export_mesh(&cloth.pos, &cloth.triangles, &cloth.uvs).unwrap();
    // a sheet uses every particle: the export keeps them all
    assert_eq!(ex.mesh.positions.len(), cloth.pos.len());
    for (a, b) in loaded.mesh.positions.iter().zip(&ex.mesh.positions) {
        assert!((*a - *b).abs().max_element() <= 1e-5, "{ext}: {a} vs {b}");
    }
    assert_eq!(loaded.mesh.triangles, ex.mesh.triangles, "{ext}: triangles");
    // every triangle corner is where its particle was
    for (lt, ct) in loaded.mesh.triangles.iter().zip(&cloth.triangles) {
        for k in 0..3 {
            let (a, b) = (
                loaded.mesh.positions[lt[k] as usize],
                cloth.pos[ct[k] as usize],
            );
            assert!(
                (a - b).abs().max_element() <= 1e-5,
                "{ext}: corner {a} vs {b}"
            );
        }
    }
    assert!(loaded
        .mesh
        .normals
        .iter()
        .all(|n| (n.length() - 1.0).abs() < 1e-3));
}

#[test]
fn glb_export_round_trips_and_validates() {
    check_round_trip("glb");
    let cloth = draped_cloth();
    let path = tmp("validate.glb");
    tryon::export::export_garment(&path, &cloth.pos, &cloth.triangles, &cloth.uvs).unwrap();
    // the gltf crate validates the document and resolves every accessor
    let (doc, buffers, _) = gltf::import(&path).unwrap();
    let prim = doc.meshes().next().unwrap().primitives().next().unwrap();
    let reader = prim.reader(|b| Some(&buffers[b.index()]));
    assert_eq!(reader.read_positions().unwrap().count(), cloth.len());
    assert_eq!(reader.read_normals().unwrap().count(), cloth.len());
    let uvs: Vec<[f32; 2]> = reader.read_tex_coords(0).unwrap().into_f32().collect();
    assert_eq!(uvs.len(), cloth.len());
    let ex = tryon::export::export_mesh(&cloth.pos, &cloth.triangles, &cloth.uvs).unwrap();
    for (a, b) in uvs.iter().zip(ex.uvs.as_deref().unwrap()) {
        assert!((a[0] - b[0]).abs() < 1e-6 && (a[1] - b[1]).abs() < 1e-6);
    }
}

#[test]
fn obj_export_round_trips_with_uvs_and_normals() {
    check_round_trip("obj");
    let cloth = draped_cloth();
    let path = tmp("lines.obj");
    tryon::export::export_garment(&path, &cloth.pos, &cloth.triangles, &cloth.uvs).unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    let count = |prefix: &str| text.lines().filter(|l| l.starts_with(prefix)).count();
    assert_eq!(count("v "), cloth.len());
    assert_eq!(count("vt "), cloth.len());
    assert_eq!(count("vn "), cloth.len());
    assert_eq!(count("f "), cloth.triangles.len());
}

#[test]
fn export_rejects_bad_input_without_panicking() {
    let p = tmp("bad.stl");
    assert!(tryon::export::export_garment(&p, &[Vec3::ZERO; 3], &[[0, 1, 2]], &[]).is_err());
    let p = tmp("empty.glb");
    assert!(tryon::export::export_garment(&p, &[], &[], &[]).is_err());
    let p = tmp("nan.obj");
    let pts = [Vec3::ZERO, Vec3::X, Vec3::splat(f32::NAN)];
    assert!(tryon::export::export_garment(&p, &pts, &[[0, 1, 2]], &[]).is_err());
    let p = tmp("range.obj");
    assert!(
        tryon::export::export_garment(&p, &[Vec3::ZERO, Vec3::X, Vec3::Y], &[[0, 1, 7]], &[])
            .is_err()
    );
}

/// A rendered half has many distinct colours; an empty (cleared) one has a few.
#[cfg(feature = "viewer")]
fn has_content(img: &image::RgbaImage, x0: u32, x1: u32) -> bool {
    let mut distinct = std::collections::HashSet::new();
    for y in (0..img.height()).step_by(7) {
        for x in (x0..x1).step_by(7) {
            let p = img.get_pixel(x, y).0;
            distinct.insert([p[0] / 16, p[1] / 16, p[2] / 16]);
        }
    }
    distinct.len() > 12
}

#[cfg(feature = "viewer")]
#[test]
fn compare_writes_two_halves_a_zoom_and_json() {
    if tryon::gpu::test_gpu().is_none() {
        return; // notice printed
    }
    let out = tmp("cmp.png");
    let status = std::process::Command::new(env!("CARGO_BIN_EXE_tryon"))
        .args([
            "compare",
            "--garment",
            "sheet:400",
            "--frames",
            "30",
            "--map-size",
            "256",
        ])
        .args(["--width", "240", "--height", "240", "--avatar"])
        .arg(tryon::scene::default_avatar_path())
        .arg("--out")
        .arg(&out)
        .status()
        .unwrap();
    assert!(status.success());
    let img = image::open(&out).unwrap().to_rgba8();
    assert!(
        img.width() >= 480 && img.height() == 240,
        "{}x{}",
        img.width(),
        img.height()
    );
    let half = img.width() / 2;
    assert!(has_content(&img, 0, half - 4), "left half is empty");
    assert!(
        has_content(&img, half + 4, img.width()),
        "right half is empty"
    );
    let zoom = out.with_file_name("cmp-zoom.png");
    assert!(image::open(&zoom).is_ok());
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.with_file_name("cmp.json")).unwrap())
            .unwrap();
    assert_eq!(json["discrete"]["collision"], "discrete");
    assert_eq!(json["continuous"]["collision"], "continuous");
    assert!(json["continuous"]["contact_distance_mm"]["std"].is_number());
}

#[test]
fn export_drops_unreferenced_particles() {
    let pts = [Vec3::ZERO, Vec3::splat(9.0), Vec3::X, Vec3::Y];
    let ex = tryon::export::export_mesh(&pts, &[[3, 0, 2]], &[[0.0, 0.0]; 4]).unwrap();
    assert_eq!(ex.source, vec![3, 0, 2]);
    assert_eq!(ex.mesh.triangles, vec![[0, 1, 2]]);
    assert_eq!(ex.mesh.positions, vec![Vec3::Y, Vec3::ZERO, Vec3::X]);
    let path = tmp("compact.obj");
    tryon::export::export_garment(&path, &pts, &[[3, 0, 2]], &[]).unwrap();
    let loaded = load_mesh(&path, Units::M).unwrap();
    assert_eq!(loaded.mesh.positions, ex.mesh.positions);
}
