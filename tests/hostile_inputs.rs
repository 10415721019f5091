//! Hostile and careless input (issue 14), against the real `tryon` binary: every kind of input
//! is crafted at run time (special files, FIFOs, symlinks to devices, glTF URIs that leave the
//! model's folder, outputs that would overwrite inputs, read-only folders, absurd sizes and
//! parameters, misnamed files), and each run must end with the expected exit code and message,
//! within a time limit (no hang), and with no file changed other than the named outputs.
//! Every case is tiny: the suite takes seconds.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Longest any case may run: a hang (FIFO) or runaway read shows as a timeout.
const TIMEOUT: Duration = Duration::from_secs(60);

fn tryon() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_tryon"));
    c.stdin(Stdio::null());
    c
}

/// A fresh, empty folder for one case.
fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("tryon-hostile-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

/// Size, content hash and permissions of every file under `d` (symlinks by target text).
fn snapshot(d: &Path) -> BTreeMap<PathBuf, String> {
    let mut out = BTreeMap::new();
    let mut stack = vec![d.to_path_buf()];
    while let Some(p) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&p) else {
            continue;
        };
        for e in entries.flatten() {
            let path = e.path();
            let Ok(meta) = std::fs::symlink_metadata(&path) else {
                continue;
            };
            let state = if meta.file_type().is_symlink() {
                format!("link {:?}", std::fs::read_link(&path).ok())
            } else if meta.is_dir() {
                stack.push(path.clone());
                "dir".to_string()
            } else if meta.is_file() {
                let bytes = std::fs::read(&path).unwrap_or_default();
                let hash = bytes.iter().fold(0xcbf29ce484222325u64, |h, b| {
                    (h ^ *b as u64).wrapping_mul(0x100000001b3)
                });
                format!(
                    "file {} {hash:x} ro={}",
                    bytes.len(),
                    meta.permissions().readonly()
                )
            } else {
                "special".to_string()
            };
            out.insert(path, state);
        }
    }
    out
}

/// What one run did.
struct Run {
    code: Option<i32>,
    stderr: String,
}

/// Runs `cmd` with the time limit (killed past it, which fails the test).
fn run(mut cmd: Command) -> Run {
    let mut child = cmd
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run tryon");
    let start = Instant::now();
    loop {
        if let Some(status) = child.try_wait().expect("wait") {
            let mut stderr = String::new();
            if let Some(mut e) = child.stderr.take() {
                use std::io::Read;
                let _ = e.read_to_string(&mut stderr);
            }
            return Run {
                code: status.code(),
                stderr,
            };
        }
        if start.elapsed() > TIMEOUT {
            let _ = child.kill();
            let _ = child.wait();
            panic!("{cmd:?} did not finish within {TIMEOUT:?} (hung or runaway)");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Runs `args` in folder `d`; asserts exit code 1 (an error, not a crash or a usage error),
/// every needle in stderr, no panic, and that no file under `d` changed except `outputs`.
fn refused(d: &Path, args: &[&str], needles: &[&str], outputs: &[&Path]) -> String {
    let before = snapshot(d);
    let mut c = tryon();
    c.current_dir(d).args(args);
    let r = run(c);
    assert_eq!(r.code, Some(1), "{args:?} should fail with 1: {}", r.stderr);
    assert!(
        !r.stderr.contains("panicked"),
        "{args:?} panicked: {}",
        r.stderr
    );
    for n in needles {
        assert!(
            r.stderr.contains(n),
            "{args:?}: stderr should mention {n:?}: {}",
            r.stderr
        );
    }
    unchanged_except(d, &before, outputs);
    r.stderr
}

fn unchanged_except(d: &Path, before: &BTreeMap<PathBuf, String>, outputs: &[&Path]) {
    let after = snapshot(d);
    let keys: std::collections::BTreeSet<&PathBuf> = before.keys().chain(after.keys()).collect();
    for k in keys {
        if outputs
            .iter()
            .any(|o| d.join(o) == **k || k.starts_with(d.join(o)))
        {
            continue;
        }
        assert_eq!(before.get(k), after.get(k), "{} changed", k.display());
    }
}

/// A closed box body as OBJ, `h` metres tall.
fn box_obj(d: &Path, name: &str, h: f32) -> PathBuf {
    let p = d.join(name);
    let mut text = String::new();
    for (x, y, z) in [
        (-0.2, 0.0, -0.1),
        (0.2, 0.0, -0.1),
        (-0.2, h, -0.1),
        (0.2, h, -0.1),
        (-0.2, 0.0, 0.1),
        (0.2, 0.0, 0.1),
        (-0.2, h, 0.1),
        (0.2, h, 0.1),
    ] {
        text += &format!("v {x} {y} {z}\n");
    }
    text += "f 1 3 2\nf 2 3 4\nf 5 6 7\nf 6 8 7\nf 1 2 5\nf 2 6 5\n\
             f 3 7 4\nf 4 7 8\nf 1 5 3\nf 3 5 7\nf 2 4 6\nf 4 8 6\n";
    std::fs::write(&p, text).expect("write obj");
    p
}

/// A one-triangle glTF (1 m tall) whose buffer is `uri`, with an optional image `image_uri`.
fn gltf(d: &Path, name: &str, uri: &str, image_uri: Option<&str>) -> PathBuf {
    let images = match image_uri {
        Some(u) => format!(r#","images":[{{"uri":{u:?}}}]"#),
        None => String::new(),
    };
    let text = format!(
        r#"{{"asset":{{"version":"2.0"}},"scene":0,"scenes":[{{"nodes":[0]}}],"nodes":[{{"mesh":0}}],
"meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}}}}]}}],
"accessors":[{{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[1,1,0]}}],
"bufferViews":[{{"buffer":0,"byteLength":36}}],
"buffers":[{{"uri":{uri:?},"byteLength":36}}]{images}}}"#
    );
    let p = d.join(name);
    std::fs::write(&p, text).expect("write gltf");
    p
}

/// The 36 bytes of the triangle (0,0,0), (1,0,0), (0,1,0).
fn triangle_bin(path: &Path) {
    let v: [f32; 9] = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0];
    let bytes: Vec<u8> = v.iter().flat_map(|f| f.to_le_bytes()).collect();
    std::fs::write(path, bytes).expect("write bin");
}

/// A one-panel square pattern, `side_cm` centimetres a side.
fn square_pattern(d: &Path, name: &str, side_cm: f64) -> PathBuf {
    let s = side_cm;
    let text = format!(
        r#"{{"pattern":{{"panels":{{"sq":{{"vertices":[[0,0],[{s},0],[{s},{s}],[0,{s}]],
"edges":[{{"endpoints":[0,1]}},{{"endpoints":[1,2]}},{{"endpoints":[2,3]}},{{"endpoints":[3,0]}}],
"translation":[0,80,25],"rotation":[0,0,0]}}}},"stitches":[]}},
"properties":{{"units_in_meter":100}}}}"#
    );
    let p = d.join(name);
    std::fs::write(&p, text).expect("write pattern");
    p
}

#[cfg(unix)]
fn symlink(target: &str, link: &Path) {
    std::os::unix::fs::symlink(target, link).expect("symlink");
}

fn as_refs(v: &[String]) -> Vec<&str> {
    v.iter().map(String::as_str).collect()
}

/// Makes a FIFO with the system's `mkfifo`; false (case skipped, said so) where there is none.
#[cfg(unix)]
fn mkfifo(p: &Path) -> bool {
    let ok = Command::new("mkfifo")
        .arg(p)
        .status()
        .is_ok_and(|s| s.success());
    if !ok {
        eprintln!("skipped: no mkfifo on this system");
    }
    ok
}

/// Class 1: devices, symlinks to devices, FIFOs and oversized files, for every input kind.
#[cfg(unix)]
#[test]
fn special_files_are_refused_without_reading_or_blocking() {
    let d = dir("special");
    let body = box_obj(&d, "box.obj", 1.7);
    symlink("/dev/zero", &d.join("zero.glb"));
    symlink("/dev/urandom", &d.join("random.json"));
    let fifo = d.join("pipe.json");
    let have_fifo = mkfifo(&fifo);
    let drape = |extra: &[&str]| {
        let mut v = vec![
            "drape",
            "--frames",
            "1",
            "--map-size",
            "16",
            "--garment",
            "sheet:16",
        ];
        v.extend_from_slice(extra);
        v.into_iter().map(String::from).collect::<Vec<_>>()
    };
    let cases: Vec<(Vec<String>, &str)> = vec![
        (drape(&["--avatar", "zero.glb"]), "character device"),
        (drape(&["--avatar", "/dev/zero"]), "character device"),
        (
            drape(&["--avatar", "box.obj", "--params", "random.json"]),
            "character device",
        ),
        (
            vec!["inspect".into(), "random.json".into()],
            "character device",
        ),
        (drape(&["--avatar", "."]), "a directory"),
    ];
    for (args, needle) in &cases {
        refused(&d, &as_refs(args), &[needle], &[]);
    }
    if have_fifo {
        refused(&d, &["inspect", "pipe.json"], &["FIFO"], &[]);
        refused(
            &d,
            &as_refs(&drape(&["--avatar", "box.obj", "--params", "pipe.json"])),
            &["FIFO"],
            &[],
        );
        refused(
            &d,
            &["drape", "--avatar", "box.obj", "--garment", "pipe.json"],
            &["FIFO"],
            &[],
        );
    }
    // over the cap of its kind (sparse: no disk used), the limit in the message
    let big = std::fs::File::create(d.join("big.json")).expect("create");
    big.set_len(5 << 20).expect("sparse file");
    refused(
        &d,
        &as_refs(&drape(&["--avatar", "box.obj", "--params", "big.json"])),
        &["big.json", "MiB limit"],
        &[],
    );
    let _ = body;
}

/// Class 2: glTF buffers and images may only be files inside the model's folder.
#[cfg(unix)]
#[test]
fn gltf_uris_must_stay_beside_the_model() {
    let d = dir("uris");
    let model = d.join("model");
    std::fs::create_dir_all(&model).expect("model dir");
    triangle_bin(&model.join("tri.bin"));
    triangle_bin(&d.join("outside.bin"));
    symlink("/dev/zero", &model.join("zero.bin"));
    symlink("../outside.bin", &model.join("escape.bin"));
    // the honest model loads
    gltf(&model, "ok.gltf", "tri.bin", Some("skin.png"));
    let mut c = tryon();
    c.arg("inspect").arg(model.join("ok.gltf"));
    let r = run(c);
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    for (i, (uri, image, needle)) in [
        ("/etc/passwd", None, "absolute path"),
        ("file:///etc/passwd", None, "scheme 'file:'"),
        ("../outside.bin", None, "climbs out"),
        ("sub/../../outside.bin", None, "climbs out"),
        ("%2e%2e/outside.bin", None, "climbs out"),
        ("escape.bin", None, "symbolic link"),
        ("http://example.com/a.bin", None, "scheme 'http:'"),
        ("tri.bin", Some("/etc/hostname"), "image 0"),
        ("zero.bin", None, "symbolic link"),
    ]
    .into_iter()
    .enumerate()
    {
        let name = format!("bad{i}.gltf");
        gltf(&model, &name, uri, image);
        let shown = image.unwrap_or(uri);
        let path = format!("model/{name}");
        refused(&d, &["inspect", &path], &[needle, shown], &[]);
    }
    // a FIFO beside the model is refused without blocking
    if mkfifo(&model.join("pipe.bin")) {
        gltf(&model, "fifo.gltf", "pipe.bin", None);
        refused(
            &d,
            &["inspect", "model/fifo.gltf"],
            &["FIFO", "pipe.bin"],
            &[],
        );
    }
}

/// Class 3: no command writes over its inputs; outputs are checked before the work, written
/// whole or not at all, and their folders created the same way.
#[test]
fn outputs_never_destroy_files() {
    let d = dir("outputs");
    let body = box_obj(&d, "box.obj", 1.7);
    let pattern = square_pattern(&d, "X.json", 30.0);
    std::fs::write(d.join("shot.jpg"), b"an old picture").expect("write");
    let _ = (&body, &pattern);
    let quick = ["--frames", "1", "--map-size", "16", "--garment", "sheet:16"];
    let with = |extra: &[&'static str]| -> Vec<&'static str> {
        let mut v = vec!["drape", "--avatar", "box.obj"];
        v.extend_from_slice(&quick);
        v.extend_from_slice(extra);
        v
    };
    // an output that is an input
    refused(
        &d,
        &with(&["--report", "box.obj"]),
        &["avatar", "overwritten"],
        &[],
    );
    refused(&d, &with(&["--export", "./box.obj"]), &["avatar"], &[]);
    #[cfg(feature = "viewer")]
    refused(
        &d,
        &[
            "compare",
            "--avatar",
            "box.obj",
            "--garment",
            "X.json",
            "--out",
            "X.png",
        ],
        &["X.json", "garment pattern", "overwritten"],
        &[],
    );
    // the same output twice
    refused(
        &d,
        &with(&["--report", "out.obj", "--export", "out.obj"]),
        &["another output"],
        &[],
    );
    // bad names refused before the work, the old file intact
    refused(
        &d,
        &with(&["--screenshot", "shot.jpg"]),
        &["shot.jpg", ".png"],
        &[],
    );
    refused(&d, &with(&["--export", "g.stl"]), &[".glb or .obj"], &[]);
    std::fs::write(d.join("afile"), "").expect("write");
    refused(
        &d,
        &with(&["--report", "afile/r.json"]),
        &["not a folder"],
        &[],
    );
    // a read-only folder (not for root, who may write anywhere)
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let ro = d.join("ro");
        std::fs::create_dir_all(&ro).expect("ro");
        std::fs::set_permissions(&ro, std::fs::Permissions::from_mode(0o555)).expect("chmod");
        if std::fs::write(ro.join("probe"), "").is_ok() {
            let _ = std::fs::remove_file(ro.join("probe"));
            eprintln!("skipped the read-only folder case: this user writes anywhere (root)");
        } else {
            let t = Instant::now();
            refused(
                &d,
                &with(&["--report", "ro/r.json"]),
                &["cannot write in folder"],
                &[],
            );
            assert!(t.elapsed() < Duration::from_secs(30));
        }
        std::fs::set_permissions(&ro, std::fs::Permissions::from_mode(0o755)).expect("chmod");
    }
    // every output's folders are created; only the named outputs appear
    let before = snapshot(&d);
    let mut c = tryon();
    c.current_dir(&d).args(with(&[
        "--report",
        "new/a/r.json",
        "--export",
        "new/b/g.obj",
    ]));
    let r = run(c);
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    assert!(d.join("new/a/r.json").is_file() && d.join("new/b/g.obj").is_file());
    unchanged_except(&d, &before, &[Path::new("new")]);
    let left: Vec<String> = std::fs::read_dir(d.join("new/a"))
        .expect("dir")
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(left, ["r.json"], "no temporary file is left behind");
    // make-mannequin: --out is required and names the format
    let mut c = tryon();
    c.current_dir(&d).arg("make-mannequin");
    let r = run(c);
    assert_eq!(r.code, Some(2), "--out is required: {}", r.stderr);
    assert!(r.stderr.contains("--out"), "{}", r.stderr);
    let e = refused(
        &d,
        &["make-mannequin", "--out", "m.stl"],
        &[".glb or .obj"],
        &[],
    );
    assert_eq!(e.matches("m.stl").count(), 1, "the path once: {e}");
}

/// Class 4: garbage is an error, not silently the defaults.
#[test]
fn garbage_parameters_and_bodies_are_errors() {
    let d = dir("garbage");
    box_obj(&d, "box.obj", 1.7);
    std::fs::write(d.join("typo.json"), r#"{"map_sise": 64}"#).expect("write");
    let quick = [
        "drape",
        "--frames",
        "1",
        "--map-size",
        "16",
        "--garment",
        "sheet:16",
    ];
    let with = |extra: &[&'static str]| -> Vec<&'static str> {
        let mut v = quick.to_vec();
        v.extend_from_slice(extra);
        v
    };
    refused(
        &d,
        &with(&["--avatar", "box.obj", "--params", "typo.json"]),
        &["map_sise", "did you mean \"map_size\""],
        &[],
    );
    // a whole drape report as --params: its params.all is taken
    let mut c = tryon();
    c.current_dir(&d).args(with(&[
        "--avatar",
        "box.obj",
        "--friction",
        "0.25",
        "--report",
        "r.json",
    ]));
    assert_eq!(run(c).code, Some(0));
    let mut c = tryon();
    c.current_dir(&d).args([
        "drape",
        "--frames",
        "1",
        "--garment",
        "sheet:16",
        "--avatar",
        "box.obj",
        "--params",
        "r.json",
    ]);
    let mut c2 = c;
    c2.stdout(Stdio::piped());
    let out = c2.output().expect("run");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(err.contains("drape report"), "{err}");
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).expect("report");
    assert_eq!(report["params"]["friction"], serde_json::json!(0.25));
    assert_eq!(report["params"]["map_size"], serde_json::json!(16));
    // a zero-size body, and a 204 m one
    let zero = "v 1 1 1\nv 1 1 1\nv 1 1 1\nf 1 2 3\n";
    std::fs::write(d.join("zero.obj"), zero).expect("write");
    refused(&d, &with(&["--avatar", "zero.obj"]), &["zero size"], &[]);
    box_obj(&d, "giant.obj", 204.0);
    refused(
        &d,
        &with(&["--avatar", "giant.obj"]),
        &["giant.obj", "implausible", "--allow-any-size"],
        &[],
    );
    for ok in [["--allow-any-size", "--"], ["--units", "m"]] {
        let mut c = tryon();
        let mut args = with(&["--avatar", "giant.obj"]);
        args.extend(ok.iter().filter(|a| **a != "--"));
        c.current_dir(&d).args(args);
        let r = run(c);
        assert_eq!(r.code, Some(0), "{ok:?}: {}", r.stderr);
    }
}

/// Class 5: work is estimated first; above the limit the message names the flag.
#[test]
fn huge_work_is_refused_before_it_starts() {
    let d = dir("work");
    box_obj(&d, "box.obj", 1.7);
    square_pattern(&d, "tent.json", 1000.0);
    let t = Instant::now();
    refused(
        &d,
        &["inspect", "tent.json"],
        &["--max-particles", "tent.json"],
        &[],
    );
    refused(
        &d,
        &["drape", "--avatar", "box.obj", "--garment", "sheet:4000000"],
        &["--max-particles"],
        &[],
    );
    refused(
        &d,
        &["drape", "--avatar", "box.obj", "--garment", "tent.json"],
        &["--max-particles"],
        &[],
    );
    assert!(
        t.elapsed() < Duration::from_secs(20),
        "refusals should come before the work: {:?}",
        t.elapsed()
    );
}

/// Class 7: messages say what is wrong.
#[test]
fn messages_name_the_real_problem() {
    let d = dir("messages");
    let mut glb = b"glTF".to_vec();
    glb.extend_from_slice(&[2, 0, 0, 0, 20, 0, 0, 0]);
    glb.extend_from_slice(&[0; 8]);
    std::fs::write(d.join("glb.obj"), &glb).expect("write");
    let noise: Vec<u8> = (0..4096u32)
        .map(|i| (i.wrapping_mul(2_654_435_761) >> 13) as u8)
        .collect();
    std::fs::write(d.join("noise.obj"), &noise).expect("write");
    refused(
        &d,
        &["inspect", "glb.obj"],
        &["GLB", "rename it to .glb"],
        &[],
    );
    refused(
        &d,
        &["inspect", "noise.obj"],
        &["binary data, not OBJ text"],
        &[],
    );
    refused(
        &d,
        &["bench", "--scenes", "martian", "--out", "b"],
        &["martian", "bunny"],
        &[],
    );
    assert!(
        !d.join("b").exists(),
        "no output folder for a refused bench"
    );
}

/// Class 3 and 7 with the GPU: a screenshot into a new folder is written whole, and a
/// successful GPU command prints no `XDG_RUNTIME_DIR is invalid` noise. Skips (said so) when
/// no adapter is available.
#[cfg(feature = "viewer")]
#[test]
fn screenshots_succeed_quietly() {
    let d = dir("gpu");
    box_obj(&d, "box.obj", 1.7);
    let mut c = tryon();
    c.current_dir(&d)
        .args([
            "drape",
            "--avatar",
            "box.obj",
            "--frames",
            "1",
            "--map-size",
            "16",
            "--garment",
            "sheet:16",
            "--screenshot",
            "shots/new/s.png",
        ])
        .env_remove("XDG_RUNTIME_DIR")
        .env_remove("WAYLAND_DISPLAY");
    let r = run(c);
    if r.code != Some(0) && (r.stderr.contains("adapter") || r.stderr.contains("GPU")) {
        eprintln!("skipped: no GPU adapter ({})", r.stderr.trim());
        return;
    }
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    assert!(!r.stderr.contains("XDG_RUNTIME_DIR"), "{}", r.stderr);
    let png = std::fs::read(d.join("shots/new/s.png")).expect("screenshot");
    assert!(png.starts_with(b"\x89PNG"), "a whole PNG");
}

/// Issue 15: the viewer's flags work without the `view` subcommand (no display here, so the
/// viewer itself fails to start, but the flags are accepted).
#[test]
fn viewer_flags_work_without_the_subcommand() {
    let d = dir("toplevel");
    let mut c = tryon();
    c.current_dir(&d)
        .args(["--avatar", "missing.glb", "--garment", "sheet:16"])
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY");
    let r = run(c);
    assert_ne!(r.code, Some(2), "a usage error: {}", r.stderr);
    assert!(!r.stderr.contains("unexpected argument"), "{}", r.stderr);
}

/// Class 6: absurd saved viewer settings fall back to defaults, each named; an unparsable
/// settings file is kept as `settings.json.bad`.
#[cfg(feature = "viewer")]
#[test]
fn absurd_settings_fall_back_and_bad_files_are_kept() {
    use tryon::app::model::Settings;
    let d = dir("settings");
    let path = d.join("settings.json");
    std::fs::write(
        &path,
        r#"{"params": {"map_size": 1e9, "epsilon_m": 1e9, "particle_spacing_m": 1e-9, "frame_dt_s": 0}}"#,
    )
    .expect("write");
    let (s, warnings) = Settings::load_from(&path);
    assert_eq!(s, Settings::default());
    assert_eq!(warnings.len(), 4, "{warnings:?}");
    std::fs::write(&path, "{ not json").expect("write");
    let (s, warnings) = Settings::load_from(&path);
    assert_eq!(s, Settings::default());
    assert!(!path.exists(), "the bad file is moved aside");
    assert_eq!(
        std::fs::read_to_string(d.join("settings.json.bad")).expect("kept"),
        "{ not json"
    );
    assert!(warnings[0].contains("settings.json.bad"), "{warnings:?}");
    #[cfg(unix)]
    {
        symlink("/dev/zero", &path);
        let (s, warnings) = Settings::load_from(&path);
        assert_eq!(s, Settings::default());
        assert!(warnings[0].contains("character device"), "{warnings:?}");
    }
}
