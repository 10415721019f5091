//! Avatar import, topology facts and default-mannequin tests against real files and broken inputs.

use std::path::{Path, PathBuf};

use tryon::mesh::import::{inspect_avatar_json, load_mesh, ImportError, Units};
use tryon::mesh::topology::facts;

fn data_dir() -> Option<PathBuf> {
    let d = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data");
    if d.is_dir() {
        Some(d)
    } else {
        eprintln!("skipping: ../shared/data not found");
        None
    }
}

fn tmp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("tryon-avatars-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn makehuman_glbs_load_with_expected_facts() {
    let Some(d) = data_dir() else { return };
    for (file, height) in [("makehuman-female.glb", 1.590f32), ("makehuman-male.glb", 1.730)] {
        let l = load_mesh(&d.join("avatars").join(file), Units::M).unwrap();
        let f = facts(&l.mesh);
        eprintln!("{file}: {f:?} warnings {:?}", l.warnings);
        assert!(!l.skinned);
        assert_eq!(f.unique_positions, 13_380, "{file}");
        assert_eq!(f.triangles, 26_756, "{file}");
        assert!((f.height_m - height).abs() < 1e-3, "{file}: height {}", f.height_m);
        assert!(f.bbox_min_m[1].abs() < 1e-3, "{file}: feet at y=0");
        assert!(f.closed && f.non_manifold_edges == 0, "{file}: {f:?}");
        assert!(l.warnings.is_empty(), "{file}: {:?}", l.warnings);
        // normals from the file are unit length
        assert!(l.mesh.normals.iter().all(|n| (n.length() - 1.0).abs() < 1e-3));
    }
}

#[test]
fn obj_in_decimetres_matches_glb() {
    let Some(d) = data_dir() else { return };
    let glb = load_mesh(&d.join("avatars/makehuman-male.glb"), Units::M).unwrap();
    let obj = load_mesh(&d.join("avatars/makehuman-male-dm.obj"), Units::Dm).unwrap();
    let (fg, fo) = (facts(&glb.mesh), facts(&obj.mesh));
    eprintln!("obj: {fo:?}");
    for k in 0..3 {
        assert!((fg.bbox_min_m[k] - fo.bbox_min_m[k]).abs() < 1e-3, "{fg:?} vs {fo:?}");
        assert!((fg.bbox_max_m[k] - fo.bbox_max_m[k]).abs() < 1e-3, "{fg:?} vs {fo:?}");
    }
    assert_eq!(fo.unique_positions, 13_380);
    assert!(obj.warnings.is_empty(), "{:?}", obj.warnings);
    // read in metres by mistake: a warning suggests decimetres
    let wrong = load_mesh(&d.join("avatars/makehuman-male-dm.obj"), Units::M).unwrap();
    let w = wrong.warnings.join("\n");
    assert!(w.contains("decimetres") && w.contains("--units dm"), "{w}");
}

#[test]
fn cesium_man_stands_in_bind_pose() {
    let Some(d) = data_dir() else { return };
    let l = load_mesh(&d.join("avatars/cesium-man.glb"), Units::M).unwrap();
    let f = facts(&l.mesh);
    eprintln!("cesium: {f:?} warnings {:?}", l.warnings);
    assert!(l.skinned);
    assert_eq!(f.triangles, 4_672);
    assert!((f.height_m - 1.507).abs() < 0.01, "height {}", f.height_m);
    assert!(f.bbox_min_m[1].abs() < 0.02, "feet near y=0: {f:?}");
    // upright: taller than wide or deep
    let size = [0, 1, 2].map(|k| f.bbox_max_m[k] - f.bbox_min_m[k]);
    assert!(size[1] > 1.5 * size[0] && size[1] > 1.5 * size[2], "{size:?}");
}

#[test]
fn inspect_json_has_the_keys() {
    let Some(d) = data_dir() else { return };
    let v = inspect_avatar_json(&d.join("avatars/makehuman-female.glb"), Units::M).unwrap();
    for k in [
        "vertices",
        "triangles",
        "unique_positions",
        "height_m",
        "bbox_min_m",
        "bbox_max_m",
        "closed",
        "boundary_edges",
        "non_manifold_edges",
        "skinned",
        "units",
        "warnings",
    ] {
        assert!(v.get(k).is_some(), "missing {k} in {v}");
    }
    assert_eq!(v["units"], "m");
    assert_eq!(v["closed"], true);
}
