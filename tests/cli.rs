//! The `tryon` binary as users run it: the report has the keys of `spec/cli.md`, `bake` writes
//! its four maps, and bad input (missing file, malformed JSON, NaN or out-of-range parameters)
//! ends with a clear message naming the problem and a non-zero exit, never a panic.

use std::path::{Path, PathBuf};
use std::process::Command;

fn tryon() -> Command {
    Command::new(env!("CARGO_BIN_EXE_tryon"))
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("tryon-cli-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

/// A closed box body as OBJ (0.4 × 0.3 × 0.2 m, feet on y = 0), outward faces.
fn box_obj(dir: &Path) -> PathBuf {
    let p = dir.join("box.obj");
    let text = "v -0.2 0 -0.1\nv 0.2 0 -0.1\nv -0.2 0.3 -0.1\nv 0.2 0.3 -0.1\n\
                v -0.2 0 0.1\nv 0.2 0 0.1\nv -0.2 0.3 0.1\nv 0.2 0.3 0.1\n\
                f 1 3 2\nf 2 3 4\nf 5 6 7\nf 6 8 7\nf 1 2 5\nf 2 6 5\n\
                f 3 7 4\nf 4 7 8\nf 1 5 3\nf 3 5 7\nf 2 4 6\nf 4 8 6\n";
    std::fs::write(&p, text).expect("write obj");
    p
}

fn fails_with(args: &[&str], needle: &str) {
    let out = tryon().args(args).output().expect("run tryon");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{args:?} should fail; stderr: {err}");
    assert!(!err.contains("panicked"), "{args:?} panicked: {err}");
    assert!(
        err.contains(needle),
        "{args:?}: stderr should mention '{needle}': {err}"
    );
}

#[test]
fn drape_report_has_the_contract_keys_and_no_penetration() {
    let d = tmp("drape");
    let body = box_obj(&d);
    let report = d.join("r.json");
    let out = tryon()
        .args(["drape", "--avatar"])
        .arg(&body)
        .args([
            "--garment",
            "sheet:400",
            "--frames",
            "40",
            "--map-size",
            "256",
            "--report",
        ])
        .arg(&report)
        .output()
        .expect("run tryon");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).expect("report")).expect("json");
    for k in [
        "avatar",
        "garment",
        "params",
        "frames",
        "timing_ms",
        "penetrating_particles",
        "max_penetration_mm",
        "contact_distance_mm",
        "max_seam_gap_mm",
        "nan",
        "diverged",
    ] {
        assert!(r.get(k).is_some(), "missing key {k}");
    }
    for k in ["bake", "collision_per_step", "cloth_per_step", "wall"] {
        assert!(r["timing_ms"].get(k).is_some(), "missing timing_ms.{k}");
    }
    for k in [
        "collision",
        "map_size",
        "epsilon_m",
        "friction",
        "restitution",
        "dt_s",
        "substeps",
    ] {
        assert!(r["params"].get(k).is_some(), "missing params.{k}");
    }
    assert_eq!(r["frames"], 40);
    assert_eq!(r["nan"], false);
    assert_eq!(r["penetrating_particles"], 0);
    assert_eq!(r["avatar"]["triangles"], 12);
}

#[test]
fn bake_writes_four_maps() {
    let d = tmp("bake");
    let body = box_obj(&d);
    let out = tryon()
        .args(["bake", "--avatar"])
        .arg(&body)
        .args(["--map-size", "64", "--out"])
        .arg(d.join("maps"))
        .output()
        .expect("run");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for f in [
        "front_depth.png",
        "back_depth.png",
        "front_normal.png",
        "back_normal.png",
    ] {
        let img = image::open(d.join("maps").join(f)).expect(f);
        assert_eq!((img.width(), img.height()), (64, 64));
    }
}

#[test]
fn bad_input_gives_clear_errors() {
    let d = tmp("bad");
    let body = box_obj(&d);
    let body = body.to_str().expect("utf8 path");
    fails_with(&["drape", "--avatar", "/nonexistent/body.glb"], "body.glb");
    fails_with(
        &[
            "drape",
            "--avatar",
            body,
            "--garment",
            "sheet:400",
            "--friction",
            "NaN",
        ],
        "friction",
    );
    fails_with(
        &[
            "drape",
            "--avatar",
            body,
            "--garment",
            "sheet:400",
            "--map-size",
            "3",
        ],
        "map_size",
    );
    fails_with(
        &[
            "drape",
            "--avatar",
            body,
            "--garment",
            "sheet:400",
            "--epsilon",
            "-1",
        ],
        "epsilon",
    );
    fails_with(
        &["drape", "--avatar", body, "--garment", "sheet:lots"],
        "sheet:N",
    );
    let bad_json = d.join("broken.json");
    std::fs::write(&bad_json, "{\"pattern\": {\"panels\": ").expect("write");
    fails_with(
        &["inspect", bad_json.to_str().expect("utf8")],
        "broken.json",
    );
    fails_with(
        &[
            "drape",
            "--avatar",
            body,
            "--garment",
            bad_json.to_str().expect("utf8"),
        ],
        "broken.json",
    );
    let bad_obj = d.join("bad.obj");
    std::fs::write(&bad_obj, "v 0 0 0\nv 1 0 0\nf 1 2 9\n").expect("write");
    fails_with(&["inspect", bad_obj.to_str().expect("utf8")], "bad.obj");
    let params = d.join("params.json");
    std::fs::write(&params, "{\"friction\": \"lots\"}").expect("write");
    fails_with(
        &[
            "drape",
            "--avatar",
            body,
            "--params",
            params.to_str().expect("utf8"),
        ],
        "params.json",
    );
}
