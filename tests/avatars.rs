//! Avatar import, topology facts and default-mannequin tests against real files and broken inputs.

#![allow(clippy::unwrap_used)]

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
    for (file, height) in [
        ("makehuman-female.glb", 1.590f32),
        ("makehuman-male.glb", 1.730),
    ] {
        let l = load_mesh(&d.join("avatars").join(file), Units::M).unwrap();
        let f = facts(&l.mesh);
        eprintln!("{file}: {f:?} warnings {:?}", l.warnings);
        assert!(!l.skinned);
        assert_eq!(f.unique_positions, 13_380, "{file}");
        assert_eq!(f.triangles, 26_756, "{file}");
        assert!(
            (f.height_m - height).abs() < 1e-3,
            "{file}: height {}",
            f.height_m
        );
        assert!(f.bbox_min_m[1].abs() < 1e-3, "{file}: feet at y=0");
        assert!(f.closed && f.non_manifold_edges == 0, "{file}: {f:?}");
        assert!(l.warnings.is_empty(), "{file}: {:?}", l.warnings);
        // normals from the file are unit length
        assert!(l
            .mesh
            .normals
            .iter()
            .all(|n| (n.length() - 1.0).abs() < 1e-3));
    }
}

#[test]
fn obj_in_decimetres_matches_glb() {
    let Some(d) = data_dir() else { return };
    let glb = load_mesh(&d.join("avatars/makehuman-male.glb"), Units::M).unwrap();
    let obj = load_mesh(&d.join("avatars/makehuman-male-dm.obj"), Units::Dm).unwrap();
    let (fg, fo) = (facts(&glb.mesh), facts(&obj.mesh));
    eprintln!("obj: {fo:?}");
    // the OBJ has its origin elsewhere on y (feet at -8.19 dm): compare sizes, and x/z exactly
    for k in 0..3 {
        let (sg, so) = (
            fg.bbox_max_m[k] - fg.bbox_min_m[k],
            fo.bbox_max_m[k] - fo.bbox_min_m[k],
        );
        assert!((sg - so).abs() < 1e-3, "axis {k}: {fg:?} vs {fo:?}");
        if k != 1 {
            assert!(
                (fg.bbox_min_m[k] - fo.bbox_min_m[k]).abs() < 1e-3,
                "{fg:?} vs {fo:?}"
            );
        }
    }
    assert!((fo.height_m - 1.730).abs() < 1e-3);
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
    // upright: Y is the tallest axis (arms in A-pose make it wide, but it is thin along Z)
    let size = [0, 1, 2].map(|k| f.bbox_max_m[k] - f.bbox_min_m[k]);
    assert!(size[1] > size[0] && size[1] > 4.0 * size[2], "{size:?}");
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

// ---------------------------------------------------------------------------------------------
// broken and synthetic inputs (no shared data needed)

fn tetra() -> tryon::TriMesh {
    use glam::Vec3;
    tryon::TriMesh::new(
        vec![
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
            Vec3::new(0.0, 0.0, 1.0),
        ],
        vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]],
    )
}

fn b64(data: &[u8]) -> String {
    const T: &[u8] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::new();
    for c in data.chunks(3) {
        let n = (c[0] as u32) << 16
            | (*c.get(1).unwrap_or(&0) as u32) << 8
            | *c.get(2).unwrap_or(&0) as u32;
        for k in 0..4 {
            if k <= c.len() {
                s.push(T[(n >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                s.push('=');
            }
        }
    }
    s
}

/// A .gltf with one embedded (data URI) buffer: 4 positions, u8 indices, given mode.
fn gltf_json(indices: &[u8], mode: u32, extra: &str) -> String {
    let mut bin = Vec::new();
    for p in [[0f32, 0., 0.], [1., 0., 0.], [0., 1., 0.], [1., 1., 0.]] {
        for v in p {
            bin.extend_from_slice(&v.to_le_bytes());
        }
    }
    bin.extend_from_slice(indices);
    while bin.len() % 4 != 0 {
        bin.push(0);
    }
    format!(
        r#"{{"asset":{{"version":"2.0"}},{extra}"scene":0,"scenes":[{{"nodes":[0]}}],
        "nodes":[{{"mesh":0,"translation":[0,2,0]}}],
        "meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}},"indices":1,"mode":{mode}}}]}}],
        "accessors":[{{"bufferView":0,"componentType":5126,"count":4,"type":"VEC3","min":[0,0,0],"max":[1,1,0]}},
                     {{"bufferView":1,"componentType":5121,"count":{n},"type":"SCALAR"}}],
        "bufferViews":[{{"buffer":0,"byteOffset":0,"byteLength":48}},{{"buffer":0,"byteOffset":48,"byteLength":{n}}}],
        "buffers":[{{"byteLength":{len},"uri":"data:application/octet-stream;base64,{data}"}}]}}"#,
        n = indices.len(),
        len = bin.len(),
        data = b64(&bin)
    )
}

#[test]
fn glb_writer_round_trips() {
    let d = tmp_dir("glb");
    let p = d.join("tetra.glb");
    tryon::mesh::gltf_write::write_glb(&p, &tetra(), Some(&[[0.0, 0.0]; 4])).unwrap();
    let l = load_mesh(&p, Units::M).unwrap();
    let f = facts(&l.mesh);
    assert_eq!((f.vertices, f.triangles), (4, 4));
    assert!(f.is_closed_manifold());
    assert!(!l.skinned);
    assert!(l.warnings.is_empty(), "{:?}", l.warnings);
}

#[test]
fn embedded_gltf_lists_strips_fans_and_node_transform() {
    let d = tmp_dir("emb");
    for (name, idx, mode, tris) in [
        ("list", vec![0u8, 1, 2, 2, 1, 3], 4, 2),
        ("strip", vec![0u8, 1, 2, 3], 5, 2),
        ("fan", vec![0u8, 1, 3, 2], 6, 2),
    ] {
        let p = d.join(format!("{name}.gltf"));
        std::fs::write(&p, gltf_json(&idx, mode, "")).unwrap();
        let l = load_mesh(&p, Units::M).unwrap();
        assert_eq!(l.mesh.triangles.len(), tris, "{name}");
        let b = l.mesh.aabb();
        assert!(
            (b.min.y - 2.0).abs() < 1e-6,
            "{name}: node translation applied"
        );
        // all triangles face +Z (consistent winding after strip/fan conversion)
        for t in &l.mesh.triangles {
            let [a, b, c] = t.map(|i| l.mesh.positions[i as usize]);
            assert!((b - a).cross(c - a).z > 0.0, "{name}: winding");
        }
    }
}

fn expect_err(path: &Path, units: Units) -> (ImportError, String) {
    let e = load_mesh(path, units).expect_err("should fail");
    let msg = e.to_string();
    eprintln!("{msg}");
    assert!(
        msg.contains(&path.display().to_string()),
        "message names the file: {msg}"
    );
    (e, msg)
}

#[test]
fn broken_inputs_give_clear_errors() {
    let d = tmp_dir("broken");
    // truncated GLB
    let glb = tryon::mesh::gltf_write::glb_bytes(&tetra(), None).unwrap();
    let p = d.join("truncated.glb");
    std::fs::write(&p, &glb[..glb.len() / 2]).unwrap();
    let (e, m) = expect_err(&p, Units::M);
    assert!(
        matches!(e, ImportError::Malformed { .. }) && m.contains("truncated"),
        "{m}"
    );
    // every truncation length: an error, never a panic
    for n in 0..glb.len() {
        std::fs::write(&p, &glb[..n]).unwrap();
        assert!(load_mesh(&p, Units::M).is_err(), "length {n}");
    }
    // GLB extension without GLB magic
    let p = d.join("notglb.glb");
    std::fs::write(&p, b"hello world, not a glb").unwrap();
    let (e, _) = expect_err(&p, Units::M);
    assert!(matches!(e, ImportError::NotAMeshFormat { .. }));
    // bad JSON
    let p = d.join("bad.gltf");
    std::fs::write(&p, r#"{"asset": {"version": "2.0"}, "meshes": [ "#).unwrap();
    let (e, m) = expect_err(&p, Units::M);
    assert!(
        matches!(e, ImportError::Malformed { .. }) && m.contains("JSON"),
        "{m}"
    );
    // OBJ with an index past the end
    let p = d.join("badidx.obj");
    std::fs::write(&p, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n").unwrap();
    let (e, _) = expect_err(&p, Units::M);
    assert!(
        matches!(
            e,
            ImportError::IndexOutOfRange {
                index: 9,
                count: 3,
                ..
            }
        ),
        "{e:?}"
    );
    // NaN vertex
    let p = d.join("nan.obj");
    std::fs::write(&p, "v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
    let (e, _) = expect_err(&p, Units::M);
    assert!(
        matches!(e, ImportError::NonFinite { index: 1, .. }),
        "{e:?}"
    );
    // OBJ without faces
    let p = d.join("nofaces.obj");
    std::fs::write(&p, "v 0 0 0\nv 1 0 0\n").unwrap();
    let (e, _) = expect_err(&p, Units::M);
    assert!(matches!(e, ImportError::NoTriangles { .. }), "{e:?}");
    // required Draco compression
    let p = d.join("draco.gltf");
    let ext = r#""extensionsUsed":["KHR_draco_mesh_compression"],"extensionsRequired":["KHR_draco_mesh_compression"],"#;
    std::fs::write(&p, gltf_json(&[0, 1, 2], 4, ext)).unwrap();
    let (e, m) = expect_err(&p, Units::M);
    assert!(
        matches!(e, ImportError::UnsupportedExtension { .. }),
        "{e:?}"
    );
    assert!(m.contains("KHR_draco_mesh_compression"), "{m}");
    // index out of range in glTF
    let p = d.join("gltfidx.gltf");
    std::fs::write(&p, gltf_json(&[0, 1, 7], 4, "")).unwrap();
    let (e, _) = expect_err(&p, Units::M);
    assert!(
        matches!(e, ImportError::IndexOutOfRange { index: 7, .. }),
        "{e:?}"
    );
    // empty scene
    let p = d.join("empty.gltf");
    std::fs::write(
        &p,
        r#"{"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[]}]}"#,
    )
    .unwrap();
    let (e, _) = expect_err(&p, Units::M);
    assert!(matches!(e, ImportError::EmptyScene { .. }), "{e:?}");
    // missing file
    let p = d.join("nope.glb");
    let (e, m) = expect_err(&p, Units::M);
    assert!(
        matches!(e, ImportError::NotFound { .. }) && m.contains("not found"),
        "{m}"
    );
    // unknown extension
    let p = d.join("body.xyz");
    std::fs::write(&p, "whatever").unwrap();
    let (e, m) = expect_err(&p, Units::M);
    assert!(
        matches!(e, ImportError::NotAMeshFormat { .. }) && m.contains(".xyz"),
        "{m}"
    );
}

#[test]
fn units_parse() {
    assert_eq!("dm".parse::<Units>().unwrap(), Units::Dm);
    assert_eq!(" CM ".parse::<Units>().unwrap(), Units::Cm);
    assert_eq!("mm".parse::<Units>().unwrap().to_metres(), 0.001);
    assert!("inch".parse::<Units>().is_err());
}

// ---------------------------------------------------------------------------------------------
// mannequin

use tryon::body::mannequin::{make_mannequin, Measurements};
use tryon::body::measure::{body_girths, slice_loops};

fn check_mannequin(mesh: &tryon::TriMesh, m: &Measurements) {
    let f = facts(mesh);
    let g = body_girths(mesh);
    eprintln!("mannequin {f:?}\n  girths {g:?} asked {m:?}");
    assert!(f.is_closed_manifold(), "{f:?}");
    assert_eq!(f.degenerate_triangles, 0);
    assert!((10_000..=40_000).contains(&f.vertices), "{}", f.vertices);
    assert!((f.height_m - m.height_m).abs() < 0.01);
    assert!(f.bbox_min_m[1].abs() < 1e-4, "feet on y=0");
    assert!((g.chest_m - m.chest_m).abs() < 0.01, "chest {g:?}");
    assert!((g.waist_m - m.waist_m).abs() < 0.01, "waist {g:?}");
    assert!((g.hips_m - m.hips_m).abs() < 0.01, "hips {g:?}");
    // arms separate from the torso at chest height (A-pose) or above it (T-pose), legs
    // separate at knee height
    let big = |y: f32| {
        slice_loops(mesh, y)
            .iter()
            .filter(|l| l.closed && l.area_m2 > 1e-3)
            .count()
    };
    if m.arm_angle_deg >= 30.0 {
        assert_eq!(
            big(0.72 * m.height_m),
            3,
            "torso + two arms at chest height"
        );
    } else {
        assert_eq!(big(0.72 * m.height_m), 1, "only the torso at chest height");
        // the arms reach out at shoulder height: the fingertips are level with the shoulders
        // to within the arm's drop at the asked angle (plus the hand's half-thickness)
        let tips = mesh
            .positions
            .iter()
            .filter(|p| p.x.abs() > f.bbox_max_m[0] - 0.05)
            .map(|p| p.y)
            .fold(0.0f32, f32::max);
        let drop = 0.805 * m.height_m - tips;
        let allowed = m.arm_length_m * m.arm_angle_deg.to_radians().sin() + 0.08;
        assert!(
            drop.abs() < allowed,
            "fingertips {drop} m below the shoulders at {} degrees",
            m.arm_angle_deg
        );
    }
    assert_eq!(big(0.30 * m.height_m), 2, "two legs at knee height");
    // facing +Z: the feet stick out forwards
    assert!(f.bbox_max_m[2] > -f.bbox_min_m[2]);
}

#[test]
fn shipped_mannequin_asset_matches_defaults() {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/mannequin.glb");
    let l = load_mesh(&p, Units::M).unwrap();
    assert!(std::fs::metadata(&p).unwrap().len() < 2_000_000);
    check_mannequin(&l.mesh, &Measurements::default());
}

#[test]
fn mannequin_follows_other_measurements() {
    let m = Measurements {
        height_m: 1.60,
        chest_m: 0.88,
        waist_m: 0.72,
        hips_m: 1.00,
        shoulder_width_m: 0.37,
        inseam_m: 0.74,
        arm_length_m: 0.52,
        arm_angle_deg: 45.0,
    };
    let mesh = make_mannequin(&m).unwrap();
    check_mannequin(&mesh, &m);
    let bad = Measurements {
        height_m: 0.5,
        ..Measurements::default()
    };
    assert!(make_mannequin(&bad).is_err());
    let arms_down = Measurements {
        arm_angle_deg: 90.0,
        ..Measurements::default()
    };
    let e = make_mannequin(&arms_down).unwrap_err();
    assert!(e.contains("arm_angle_deg"), "{e}");
}

#[test]
fn shipped_t_posed_mannequin_asset_has_horizontal_arms() {
    // `tryon make-mannequin --arm-angle 0 --out assets/mannequin-tpose.glb`
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/mannequin-tpose.glb");
    let l = load_mesh(&p, Units::M).unwrap();
    assert!(std::fs::metadata(&p).unwrap().len() < 2_000_000);
    let m = Measurements {
        arm_angle_deg: 0.0,
        ..Measurements::default()
    };
    check_mannequin(&l.mesh, &m);
    // wider than the A-pose: the arms reach out sideways
    let a = load_mesh(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/mannequin.glb"),
        Units::M,
    )
    .unwrap();
    assert!(l.mesh.aabb().max.x > a.mesh.aabb().max.x + 0.1);
}
