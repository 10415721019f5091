//! GPU tests on whatever adapter exists (lavapipe in CI): GPU vs CPU bake agreement, the
//! offscreen scene renderer against a golden image, and the real app under Xvfb.
//! Without an adapter they skip with a notice, except in CI (`CI` set), where they fail.
#![cfg(feature = "viewer")]

use glam::{Quat, Vec3};
use tryon::bake::bake_cpu;
use tryon::body::shapes::uv_sphere;
use tryon::collide::maps::{decode_normal, BodyMaps, FAR};
use tryon::collide::Side;
use tryon::gpu::bake::{bake_gpu, GpuBakeError, GpuBaker};
use tryon::gpu::test_gpu;
use tryon::mesh::TriMesh;

/// Appends `m` to `acc`, scaled per axis, rotated and moved.
fn add_part(acc: &mut TriMesh, m: &TriMesh, scale: Vec3, rot: Quat, at: Vec3) {
    let base = acc.positions.len() as u32;
    acc.positions
        .extend(m.positions.iter().map(|p| at + rot * (*p * scale)));
    acc.triangles
        .extend(m.triangles.iter().map(|t| t.map(|i| i + base)));
}

/// A crude standing person (about 1.75 m) made of overlapping ellipsoids: torso, hips, head,
/// neck, arms and legs, so the maps have overlaps, concavities and silhouettes like a body.
fn test_body() -> TriMesh {
    let s = uv_sphere(Vec3::ZERO, 1.0, 24, 48);
    let mut b = TriMesh::default();
    let id = Quat::IDENTITY;
    add_part(
        &mut b,
        &s,
        Vec3::new(0.17, 0.28, 0.11),
        id,
        Vec3::new(0.0, 1.25, 0.0),
    );
    add_part(
        &mut b,
        &s,
        Vec3::new(0.16, 0.14, 0.11),
        id,
        Vec3::new(0.0, 0.95, 0.0),
    );
    add_part(
        &mut b,
        &s,
        Vec3::new(0.09, 0.115, 0.1),
        id,
        Vec3::new(0.0, 1.63, 0.01),
    );
    add_part(
        &mut b,
        &s,
        Vec3::new(0.05, 0.08, 0.05),
        id,
        Vec3::new(0.0, 1.5, 0.0),
    );
    for side in [-1.0f32, 1.0] {
        let arm = Quat::from_rotation_z(side * 0.25);
        add_part(
            &mut b,
            &s,
            Vec3::new(0.045, 0.33, 0.05),
            arm,
            Vec3::new(side * 0.26, 1.18, 0.0),
        );
        add_part(
            &mut b,
            &s,
            Vec3::new(0.075, 0.45, 0.08),
            id,
            Vec3::new(side * 0.085, 0.45, 0.0),
        );
    }
    b.compute_normals();
    b
}

/// Bodies to compare on: the bundled mannequin when it exists, and the procedural one.
fn bodies() -> Vec<(String, TriMesh)> {
    let mut v = vec![("procedural body".to_string(), test_body())];
    let glb = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/mannequin.glb");
    if glb.exists() {
        match tryon::mesh::import::load_mesh(&glb, tryon::mesh::import::Units::M) {
            Ok(m) => v.push(("assets/mannequin.glb".to_string(), m.mesh)),
            Err(e) => eprintln!("could not load the mannequin ({e}); testing the procedural body"),
        }
    }
    v
}

/// Agreement statistics between two bakes of the same body.
#[derive(Debug, Default)]
struct Agreement {
    both: usize,
    only_one: usize,
    covered_cpu: usize,
    depth_ok: usize,
    normal_ok: usize,
    worst_depth: f32,
    worst_normal_deg: f32,
}

fn compare(cpu: &BodyMaps, gpu: &BodyMaps) -> Agreement {
    let mut a = Agreement::default();
    for side in [Side::Front, Side::Back] {
        let (c, g) = (cpu.side(side), gpu.side(side));
        for i in 0..c.depth.len() {
            let (cz, gz) = (c.depth[i], g.depth[i]);
            a.covered_cpu += (cz < FAR) as usize;
            match (cz < FAR, gz < FAR) {
                (true, true) => {
                    a.both += 1;
                    let dz = (cz - gz).abs();
                    a.worst_depth = a.worst_depth.max(dz);
                    a.depth_ok += (dz <= 1e-3) as usize;
                    let (nc, ng) = (decode_normal(c.normal[i]), decode_normal(g.normal[i]));
                    let deg = nc.dot(ng).clamp(-1.0, 1.0).acos().to_degrees();
                    a.worst_normal_deg = a.worst_normal_deg.max(deg);
                    a.normal_ok += (deg <= 2.0) as usize;
                }
                (false, false) => {}
                _ => a.only_one += 1,
            }
        }
    }
    a
}

#[test]
fn gpu_bake_matches_cpu_bake() {
    let Some(gpu) = test_gpu() else { return };
    let baker = GpuBaker::new(gpu).expect("bake pipeline");
    for (name, body) in bodies() {
        for size in [64u32, 256, 1024] {
            let eps = 0.005;
            let t0 = std::time::Instant::now();
            let cpu = bake_cpu(&body, eps, size).expect("cpu bake");
            let t1 = std::time::Instant::now();
            let g = baker.bake(gpu, &body, eps, size).expect("gpu bake");
            let t2 = std::time::Instant::now();
            assert_eq!(g.frame, cpu.frame);
            assert_eq!(g.size, size);
            let a = compare(&cpu, &g);
            let depth_pct = 100.0 * a.depth_ok as f64 / a.both.max(1) as f64;
            let normal_pct = 100.0 * a.normal_ok as f64 / a.both.max(1) as f64;
            let mismatch_pct = 100.0 * a.only_one as f64 / a.covered_cpu.max(1) as f64;
            eprintln!(
                "{name} {size}²: covered {} px, depth within 1e-3 {depth_pct:.3}% (worst {:.2e}), \
                 normal within 2° {normal_pct:.3}% (worst {:.2}°), coverage mismatch {} px \
                 ({mismatch_pct:.3}%); cpu {:.1} ms, gpu {:.1} ms",
                a.covered_cpu,
                a.worst_depth,
                a.worst_normal_deg,
                a.only_one,
                (t1 - t0).as_secs_f64() * 1e3,
                (t2 - t1).as_secs_f64() * 1e3,
            );
            assert!(a.covered_cpu > 0);
            assert!(
                depth_pct >= 99.5,
                "{name} {size}: depth agreement {depth_pct}%"
            );
            assert!(
                normal_pct >= 99.5,
                "{name} {size}: normal agreement {normal_pct}%"
            );
            assert!(
                mismatch_pct <= 0.5,
                "{name} {size}: coverage mismatch {mismatch_pct}%"
            );
        }
    }
}

/// The layered maps by GPU depth peeling against the CPU layered bake (issue 17): the same
/// number of slabs and of pixels whose ray the body crosses more than twice (within 0.5 %),
/// every slab's maps agreeing as the two-map bakes must, and the same side-view decision; on
/// the procedural body and the bundled mannequin, and a hand in front of a torso (two spheres,
/// four crossings on the rays through both).
#[test]
fn gpu_layered_bake_matches_cpu_layered_bake() {
    let Some(gpu) = test_gpu() else { return };
    let baker = GpuBaker::new(gpu).expect("bake pipeline");
    let mut bodies = bodies();
    bodies.push((
        "hand in front of a torso".into(),
        tryon::body::shapes::merged(&[
            uv_sphere(Vec3::ZERO, 0.15, 32, 64),
            uv_sphere(Vec3::new(0.0, 0.1, 0.25), 0.05, 16, 32),
        ]),
    ));
    // and the MakeHuman male, whose front/back layers miss points under edge-on surfaces: the
    // side view, peeled on the GPU too
    let male = tryon::bench::queries::default_data_dir().join("avatars/makehuman-male.glb");
    match tryon::scene::load_avatar(&male, tryon::mesh::import::Units::M) {
        Ok(m) => bodies.push(("MakeHuman male".into(), m.mesh)),
        Err(_) => eprintln!(
            "NOTICE: {} not found: the side view is not compared",
            male.display()
        ),
    }
    for (name, body) in bodies {
        for size in [256u32, 1024] {
            let eps = 0.005;
            let t0 = std::time::Instant::now();
            let cpu = tryon::bake::bake_for_collision(&body, eps, size).expect("cpu bake");
            let t1 = std::time::Instant::now();
            let two = baker.bake(gpu, &body, eps, size).expect("gpu bake");
            let g = baker
                .bake_for_collision_on(gpu, &body, two)
                .expect("gpu layered bake");
            let t2 = std::time::Instant::now();
            eprintln!(
                "{name} {size}²: cpu {:?} side {:?}, {:.0} ms; gpu {:?} side {:?}, {:.0} ms",
                cpu.stats,
                cpu.side().map(|s| s.stats),
                (t1 - t0).as_secs_f64() * 1e3,
                g.stats,
                g.side().map(|s| s.stats),
                (t2 - t1).as_secs_f64() * 1e3
            );
            assert_eq!(g.slabs.len(), cpu.slabs.len(), "{name} {size}: slabs");
            let multi = |m: usize| m as f64;
            assert!(
                (multi(g.stats.multi_pixels) - multi(cpu.stats.multi_pixels)).abs()
                    <= 0.005 * multi(cpu.stats.multi_pixels) + 2.0,
                "{name} {size}: {:?} against {:?}",
                g.stats,
                cpu.stats
            );
            for (j, (c, s)) in cpu.slabs.iter().zip(&g.slabs).enumerate() {
                let a = compare(c, s);
                let covered = a.covered_cpu.max(1) as f64;
                let depth_pct = 100.0 * a.depth_ok as f64 / a.both.max(1) as f64;
                let normal_pct = 100.0 * a.normal_ok as f64 / a.both.max(1) as f64;
                let mismatch_pct = 100.0 * a.only_one as f64 / covered;
                eprintln!(
                    "  slab {j}: covered {} px, depth {depth_pct:.3} % (worst {:.1e}), normal {normal_pct:.3} %, mismatch {} px",
                    a.covered_cpu, a.worst_depth, a.only_one
                );
                // an extra slab covers a few hundred pixels, where one pixel is a large share
                let slack = if j == 0 {
                    0.5
                } else {
                    100.0 * 4.0 / covered + 1.0
                };
                assert!(
                    depth_pct >= 99.5 - slack,
                    "{name} {size} slab {j}: depth {depth_pct}%"
                );
                assert!(
                    normal_pct >= 99.5 - slack,
                    "{name} {size} slab {j}: normal {normal_pct}%"
                );
                assert!(
                    mismatch_pct <= 0.5 + slack,
                    "{name} {size} slab {j}: coverage mismatch {mismatch_pct}%"
                );
            }
            assert_eq!(
                g.side().is_some(),
                cpu.side().is_some(),
                "{name} {size}: side view"
            );
            if let (Some(c), Some(s)) = (cpu.side(), g.side()) {
                // the probes are the same, but a few of slab 0's pixels differ (at 256², 3 at
                // the feet, where the peeling and the CPU rasteriser pair a ray's crossings
                // differently), and a pixel column holds dozens of probes: within a fifth
                let (c, s) = (c.stats, s.stats);
                assert!(
                    s.missed_front.abs_diff(c.missed_front) * 5 <= c.missed_front
                        && s.missed_both.abs_diff(c.missed_both) * 5 <= c.missed_both + 25,
                    "{name} {size}: side view {s:?} against {c:?}"
                );
            }
        }
    }
}

#[test]
fn gpu_bake_refuses_bad_input_and_oversized_maps() {
    let Some(gpu) = test_gpu() else { return };
    let body = test_body();
    assert!(matches!(
        bake_gpu(gpu, &body, 0.0, 8),
        Err(GpuBakeError::Input(_))
    ));
    assert!(matches!(
        bake_gpu(gpu, &body, f32::NAN, 64),
        Err(GpuBakeError::Input(_))
    ));
    assert!(matches!(
        bake_gpu(gpu, &TriMesh::default(), 0.0, 64),
        Err(GpuBakeError::Input(_))
    ));
    let max = gpu.max_texture_side();
    if max < 8192 {
        let e = bake_gpu(gpu, &body, 0.0, 8192).expect_err("too large");
        assert!(matches!(e, GpuBakeError::TooLarge { .. }), "{e}");
        assert!(e.to_string().contains("largest texture"));
    }
}

#[test]
fn gpu_bake_timings_by_size() {
    let Some(gpu) = test_gpu() else { return };
    let baker = GpuBaker::new(gpu).expect("bake pipeline");
    let body = test_body();
    for size in [64u32, 512, 1024, 2048, 4096] {
        if size > gpu.max_texture_side() {
            continue;
        }
        let t0 = std::time::Instant::now();
        let maps = baker.bake(gpu, &body, 0.005, size).expect("bake");
        let ms = t0.elapsed().as_secs_f64() * 1e3;
        eprintln!(
            "gpu bake {size}²: {ms:.1} ms, front coverage {:.1}%",
            100.0 * maps.coverage(Side::Front)
        );
        assert!(maps.coverage(Side::Front) > 0.05);
    }
}

/// A fixed cloth: a 24 × 32 grid curved around the front of the torso and hips, with every
/// seventh particle flagged as colliding.
fn test_cloth() -> (Vec<Vec3>, Vec<[u32; 3]>, Vec<bool>) {
    let (nx, ny) = (24u32, 32u32);
    let mut pos = Vec::new();
    for j in 0..ny {
        for i in 0..nx {
            let u = i as f32 / (nx - 1) as f32;
            let v = j as f32 / (ny - 1) as f32;
            let a = (u - 0.5) * 2.6; // angle around the body, radians
            let y = 0.78 + 0.72 * v;
            let r = 0.2 + 0.015 * (9.0 * v + 3.0 * u).sin();
            pos.push(Vec3::new(r * a.sin(), y, 0.02 + 0.8 * r * a.cos()));
        }
    }
    let mut tris = Vec::new();
    for j in 0..ny - 1 {
        for i in 0..nx - 1 {
            let a = j * nx + i;
            let (b, c, d) = (a + 1, a + nx, a + nx + 1);
            tris.push([a, b, d]);
            tris.push([a, d, c]);
        }
    }
    let flags = (0..pos.len()).map(|k| k % 7 == 0).collect();
    (pos, tris, flags)
}

/// Mean absolute channel difference and the % of pixels with a channel off by more than 24.
fn image_diff(a: &image::RgbaImage, b: &image::RgbaImage) -> (f64, f64) {
    let mut sum = 0u64;
    let mut bad = 0usize;
    for (pa, pb) in a.pixels().zip(b.pixels()) {
        let d: Vec<i32> = (0..3)
            .map(|k| (pa[k] as i32 - pb[k] as i32).abs())
            .collect();
        sum += d.iter().sum::<i32>() as u64;
        bad += (d.iter().copied().max().unwrap_or(0) > 24) as usize;
    }
    let n = (a.width() * a.height()) as f64;
    (sum as f64 / (3.0 * n), 100.0 * bad as f64 / n)
}

#[test]
fn scene_render_matches_golden_image() {
    use tryon::gpu::render::{render_offscreen, ClothDraw, OrbitCamera, RenderOptions, Scene};
    let Some(gpu) = test_gpu() else { return };
    let body = test_body();
    let (pos, tris, flags) = test_cloth();
    let scene = Scene {
        avatar: Some(&body),
        cloth: Some(ClothDraw {
            positions: &pos,
            triangles: &tris,
            colliding: &flags,
        }),
        options: RenderOptions {
            wireframe: true,
            particles: true,
            point_radius_px: 1.5,
            ..RenderOptions::default()
        },
    };
    let camera = OrbitCamera {
        yaw: 0.6,
        pitch: 0.15,
        distance: 3.2,
        target: Vec3::new(0.0, 0.9, 0.0),
        fov_y: 35f32.to_radians(),
    };
    let t0 = std::time::Instant::now();
    let img = render_offscreen(gpu, &scene, &camera, 320, 240).expect("render");
    eprintln!(
        "offscreen 320x240 render: {:.1} ms",
        t0.elapsed().as_secs_f64() * 1e3
    );
    // the picture has content: avatar skin, cloth front (blue) and back (orange) are visible
    let count = |f: &dyn Fn(&image::Rgba<u8>) -> bool| img.pixels().filter(|p| f(p)).count();
    let blue = count(&|p| p[2] as i32 > p[0] as i32 + 40);
    let orange = count(&|p| p[0] as i32 > p[2] as i32 + 60 && p[1] > 60);
    eprintln!("blue (cloth front) px {blue}, orange (cloth back) px {orange}");
    let _ = img.save(std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("scene-last.png"));
    assert!(blue > 500, "cloth front barely visible: {blue} px");
    assert!(orange > 100, "cloth back barely visible: {orange} px");

    let golden = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden/scene.png");
    if !golden.exists() {
        img.save(&golden).expect("write golden");
        panic!(
            "golden image {} was missing: wrote it from this run. Look at it, commit it, \
             and rerun the test.",
            golden.display()
        );
    }
    let want = image::open(&golden).expect("read golden").to_rgba8();
    assert_eq!(want.dimensions(), img.dimensions(), "golden image size");
    let (mean, pct) = image_diff(&img, &want);
    eprintln!("golden diff: mean {mean:.3}/255, {pct:.3}% pixels off by > 24");
    if mean > 2.0 || pct > 1.0 {
        let actual = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("scene-actual.png");
        let _ = img.save(&actual);
        panic!(
            "render differs from {}: mean {mean:.3}, {pct:.3}% pixels (actual: {})",
            golden.display(),
            actual.display()
        );
    }
}

/// Runs the viewer in this (child) process; started by [`app_runs_under_xvfb`].
#[test]
#[ignore = "started in a child process by app_runs_under_xvfb"]
fn app_child() {
    let secs: f64 = std::env::var("TRYON_EXIT_AFTER_S")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(10.0);
    tryon::app::run(tryon::app::AppOptions {
        exit_after: Some(std::time::Duration::from_secs_f64(secs)),
        any_thread: true,
        window_size: Some((1600, 960)),
        ..Default::default()
    })
    .expect("the viewer ran");
}

fn have(cmd: &str) -> bool {
    std::process::Command::new("sh")
        .args(["-c", &format!("command -v {cmd} >/dev/null")])
        .status()
        .is_ok_and(|s| s.success())
}

/// A virtual X server for one test, stopped (SIGTERM, so that it removes its lock and socket)
/// when dropped, also when the test fails.
struct Xvfb {
    child: std::process::Child,
    /// Its standard output, kept open (the display number was read from it).
    _out: Option<std::io::BufReader<std::process::ChildStdout>>,
}

impl Drop for Xvfb {
    fn drop(&mut self) {
        let pid = self.child.id().to_string();
        let term = std::process::Command::new("kill").arg(&pid).status();
        if !term.is_ok_and(|s| s.success()) {
            let _ = self.child.kill();
        }
        let _ = self.child.wait();
    }
}

/// Starts Xvfb on a display it finds free itself (`-displayfd`: it writes the number once it
/// accepts connections, so a stale socket of an earlier run can neither collide nor fool a
/// wait); returns the server and the display name.
fn start_xvfb() -> (Xvfb, String) {
    use std::io::BufRead;
    use std::process::{Command, Stdio};
    let mut child = Command::new("Xvfb")
        .args([
            "-displayfd",
            "1",
            "-screen",
            "0",
            "1600x960x24",
            "-nolisten",
            "tcp",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("start Xvfb");
    let mut line = String::new();
    let mut out = child.stdout.take().map(std::io::BufReader::new);
    if let Some(out) = out.as_mut() {
        let _ = out.read_line(&mut line);
    }
    let n: u32 = match line.trim().parse() {
        Ok(n) => n,
        Err(_) => {
            let _ = child.kill();
            let _ = child.wait();
            panic!("Xvfb did not report a display (it printed {line:?})");
        }
    };
    (Xvfb { child, _out: out }, format!(":{n}"))
}

/// Xvfb and ImageMagick are there (else: a notice, or a failure under CI).
fn have_display_tools(what: &str) -> bool {
    if !have("Xvfb") || !have("import") {
        assert!(
            std::env::var_os("CI").is_none(),
            "CI is set but Xvfb / ImageMagick `import` are not installed"
        );
        eprintln!("NOTICE: skipping {what}: install xvfb xauth imagemagick");
        return false;
    }
    true
}

/// Starts the real viewer on a virtual X display, lets it drape, screenshots the screen and
/// checks the picture has content (not blank, cloth-coloured pixels present). Set
/// `TRYON_UPDATE_SCREENSHOT=1` to also copy the screenshot to docs/screenshot-viewer.png.
#[test]
fn app_runs_under_xvfb() {
    use std::process::Command;
    if !have_display_tools("the app test") {
        return;
    }
    if test_gpu().is_none() {
        return;
    }
    let (xvfb, display) = start_xvfb();
    let tmp = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("app-test");
    let _ = std::fs::remove_dir_all(&tmp);
    std::fs::create_dir_all(&tmp).expect("tmp dir");
    let run_s = 24.0;
    let mut child = Command::new(std::env::current_exe().expect("test exe"))
        .args([
            "app_child",
            "--exact",
            "--ignored",
            "--nocapture",
            "--test-threads",
            "1",
        ])
        .env("DISPLAY", &display)
        .env_remove("WAYLAND_DISPLAY")
        .env("XDG_CONFIG_HOME", &tmp)
        .env("TRYON_EXIT_AFTER_S", run_s.to_string())
        .spawn()
        .expect("start the viewer");
    std::thread::sleep(std::time::Duration::from_secs_f64(run_s - 6.0));
    let shot = tmp.join("viewer.png");
    let import = Command::new("import")
        .args([
            "-display",
            &display,
            "-window",
            "root",
            shot.to_str().unwrap_or("viewer.png"),
        ])
        .status();
    let status = child.wait().expect("viewer exit");
    drop(xvfb);
    assert!(status.success(), "the viewer failed: {status}");
    assert!(import.is_ok_and(|s| s.success()), "screenshot failed");
    let img = image::open(&shot).expect("read screenshot").to_rgba8();
    let n = (img.width() * img.height()) as f64;
    let mean: f64 = img.pixels().map(|p| p[1] as f64).sum::<f64>() / n;
    let var: f64 = img
        .pixels()
        .map(|p| (p[1] as f64 - mean).powi(2))
        .sum::<f64>()
        / n;
    let blue = img
        .pixels()
        .filter(|p| p[2] as i32 > p[0] as i32 + 50 && p[2] > 120)
        .count();
    eprintln!(
        "viewer screenshot {}: green mean {mean:.1}, variance {var:.1}, cloth-blue px {blue}",
        shot.display()
    );
    assert!(var > 100.0, "the screenshot looks blank (variance {var})");
    assert!(
        blue > 2000,
        "no cloth visible ({blue} cloth-coloured pixels)"
    );
    let settings = tmp.join("tryon/settings.json");
    assert!(
        settings.exists(),
        "settings were not saved to {}",
        settings.display()
    );
    if std::env::var_os("TRYON_UPDATE_SCREENSHOT").is_some() {
        let docs = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("docs");
        std::fs::create_dir_all(&docs).expect("docs dir");
        std::fs::copy(&shot, docs.join("screenshot-viewer.png")).expect("copy screenshot");
    }
}

/// Reads a state file the viewer's script wrote.
fn state(path: &std::path::Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("the script wrote no {}: {e}", path.display()));
    serde_json::from_str(&text).expect("state JSON")
}

fn vec3(v: &serde_json::Value) -> Vec3 {
    let a: Vec<f32> = serde_json::from_value(v.clone()).expect("a position");
    Vec3::new(a[0], a[1], a[2])
}

/// The real `tryon` binary under Xvfb, driven by a script of UI actions (`TRYON_SCRIPT`): it
/// types 256 into the map-size field, grabs a cloth particle and drags it, Shift+clicks to pin
/// one, resets, saves the scene, changes the parameters and the camera, and re-opens the scene;
/// the state files it writes on the way must show each of those took effect.
#[test]
fn app_scripted_session_under_xvfb() {
    use std::process::Command;
    if !have_display_tools("the scripted app test") || test_gpu().is_none() {
        return;
    }
    let (xvfb, display) = start_xvfb();
    let tmp = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("app-script");
    let _ = std::fs::remove_dir_all(&tmp);
    std::fs::create_dir_all(&tmp).expect("tmp dir");
    let t = |name: &str| tmp.join(name).display().to_string();
    let scene = t("session.scene.json");
    let script = format!(
        "wait-jobs 120\nwait 1\ncamera front\nstate {s0}\n\
         focus map-size\nkey ctrl+a\ntype 256\nkey enter\nwait 0.2\nwait-jobs 60\nstate {s1}\n\
         hover-particle 450\nstate {s2} all\nmouse-down\ndrag-by 0 -60 8\nwait 2\nstate {s3}\nmouse-up\n\
         hover-particle 200\nclick shift\nwait 0.3\nreset\nwait 0.3\nstate {s4}\n\
         save-scene {scene}\nreset-params\ncamera back\nwait 0.2\nwait-jobs 60\nstate {s5}\n\
         open-scene {scene}\nwait 0.2\nwait-jobs 120\nwait 0.5\nstate {s6}\nquit\n",
        s0 = t("s0.json"),
        s1 = t("s1.json"),
        s2 = t("s2.json"),
        s3 = t("s3.json"),
        s4 = t("s4.json"),
        s5 = t("s5.json"),
        s6 = t("s6.json"),
    );
    std::fs::write(tmp.join("session.txt"), script).expect("write the script");
    let avatar = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/mannequin.glb");
    let out = Command::new(env!("CARGO_BIN_EXE_tryon"))
        .args(["--garment", "sheet:900", "--avatar"]) // top-level viewer flags, no subcommand
        .arg(&avatar)
        .env("DISPLAY", &display)
        .env_remove("WAYLAND_DISPLAY")
        .env("XDG_CONFIG_HOME", &tmp)
        .env("TRYON_SCRIPT", tmp.join("session.txt"))
        .env("TRYON_EXIT_AFTER_S", "400")
        .output()
        .expect("start the viewer");
    drop(xvfb);
    let log = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "the viewer failed: {log}");
    let s0 = state(&tmp.join("s0.json"));
    assert_eq!(s0["particles"], 900, "{s0}");
    assert!(s0["error"].is_null(), "{s0}");
    // typing 256 gives 256-pixel maps, baked
    let s1 = state(&tmp.join("s1.json"));
    assert_eq!(s1["params"]["map_size"], 256, "{s1}");
    assert_eq!(s1["baked_map_size"], 256, "{s1}");
    // the press on the cloth grabbed a particle; the drag moved it towards the cursor
    let s2 = state(&tmp.join("s2.json"));
    let s3 = state(&tmp.join("s3.json"));
    let grabbed = &s3["grab"];
    assert!(grabbed.is_object(), "no particle grabbed: {s3}");
    let i = grabbed["particle"].as_u64().expect("particle") as usize;
    let (p0, p1) = (
        vec3(&s2["positions"][i]["position"]),
        vec3(&grabbed["position"]),
    );
    let target = vec3(&grabbed["target"]);
    assert!(
        p1.y - p0.y > 0.05,
        "the grabbed particle did not follow the upward drag: {p0} -> {p1}"
    );
    assert!(
        p1.distance(target) < 0.25 * p0.distance(target),
        "the grabbed particle is not near the cursor: at {p1}, target {target}, started {p0}"
    );
    // Shift+click pinned one particle; the pin survived the reset
    let s4 = state(&tmp.join("s4.json"));
    let pins: Vec<usize> = serde_json::from_value(s4["pins"].clone()).expect("pins");
    assert_eq!(pins.len(), 1, "{s4}");
    let in_sim: Vec<usize> =
        serde_json::from_value(s4["pinned_in_simulation"].clone()).expect("pinned");
    assert!(
        in_sim.contains(&pins[0]),
        "the pin did not survive the reset: {s4}"
    );
    assert!(s4["grab"].is_null(), "{s4}");
    // the scene file says what was there; re-opening it restores what changed since
    let file: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&scene).expect("scene file")).expect("JSON");
    assert_eq!(file["params"]["map_size"], 256);
    assert_eq!(file["pins"], s4["pins"]);
    assert_eq!(file["garment"], "sheet:900");
    let s5 = state(&tmp.join("s5.json"));
    assert_eq!(s5["params"]["map_size"], 512, "reset-params: {s5}");
    let s6 = state(&tmp.join("s6.json"));
    assert_eq!(s6["params"]["map_size"], 256, "{s6}");
    assert_eq!(s6["baked_map_size"], 256, "{s6}");
    assert_eq!(s6["pins"], s4["pins"], "{s6}");
    assert_eq!(s6["camera"]["yaw"], s4["camera"]["yaw"], "{s6}");
    assert!(s6["error"].is_null(), "{s6}");
}

/// The viewer paces the simulation to the wall clock, settles on demand, reports its
/// real-time factor and the integrator's iterations, applies a fabric preset through the
/// parameter table and the undo stack, and draws the garment colour: the real `tryon` binary
/// under Xvfb, driven by a script (`settle`, `fabric`, `garment-colour`, `strain`).
#[test]
fn app_realtime_settle_fabric_colour_under_xvfb() {
    use std::process::Command;
    if !have_display_tools("the real-time app test") || test_gpu().is_none() {
        return;
    }
    let (xvfb, display) = start_xvfb();
    let tmp = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("app-realtime");
    let _ = std::fs::remove_dir_all(&tmp);
    std::fs::create_dir_all(&tmp).expect("tmp dir");
    let t = |name: &str| tmp.join(name).display().to_string();
    let script = format!(
        "wait-jobs 120\ncamera front\nstate {s0}\nwait 3\nstate {s1}\n\
         settle\nwait-rest 150\nwait 0.5\nstate {s2}\n\
         fabric denim\nwait 0.3\nstate {s3}\nundo\nwait 0.3\nstate {s4}\n\
         garment-colour 20 200 40\nwait 0.5\nscreenshot {green}\n\
         strain on\nwait 0.5\nstate {s5}\nscreenshot {strain}\nquit\n",
        s0 = t("s0.json"),
        s1 = t("s1.json"),
        s2 = t("s2.json"),
        s3 = t("s3.json"),
        s4 = t("s4.json"),
        s5 = t("s5.json"),
        green = t("green.png"),
        strain = t("strain.png"),
    );
    std::fs::write(tmp.join("script.txt"), script).expect("write the script");
    let out = Command::new(env!("CARGO_BIN_EXE_tryon"))
        .args(["--garment", "sheet:900"])
        .env("DISPLAY", &display)
        .env_remove("WAYLAND_DISPLAY")
        .env("XDG_CONFIG_HOME", &tmp)
        .env("TRYON_SCRIPT", tmp.join("script.txt"))
        .env("TRYON_EXIT_AFTER_S", "400")
        .output()
        .expect("start the viewer");
    drop(xvfb);
    let log = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "the viewer failed: {log}");
    let (s0, s1) = (state(&tmp.join("s0.json")), state(&tmp.join("s1.json")));
    assert!(s1["error"].is_null(), "{s1}");
    // paced: never more simulated time than wall time passed (a slow machine simulates less),
    // except the lag the pacing may catch up on (`MAX_LAG`: a simulation behind at s0 runs its
    // frames back to back until it is on time again)
    let f = |v: &serde_json::Value| v.as_f64().unwrap_or(f64::NAN);
    let sim = f(&s1["time_s"]) - f(&s0["time_s"]);
    let wall = f(&s1["wall_s"]) - f(&s0["wall_s"]);
    let frame_s = f(&s1["params"]["frame_dt_s"]);
    let lag_s = tryon::app::worker::MAX_LAG.as_secs_f64();
    assert!(sim > 0.0, "nothing was simulated: {s0} {s1}");
    assert!(
        sim <= wall + lag_s + 3.0 * frame_s,
        "the simulation ran ahead of the wall clock: {sim} s simulated in {wall} s"
    );
    // the factor is measured over the last `RATE_WINDOW`, which may hold that caught-up lag
    let window_s = tryon::app::worker::RATE_WINDOW.as_secs_f64();
    let rate = f(&s1["realtime_factor"]);
    let rate_max = 1.0 + (lag_s + 3.0 * frame_s) / (window_s - 3.0 * frame_s);
    assert!(
        rate > 0.0 && rate <= rate_max,
        "real-time factor {rate} (at most {rate_max}): {s1}"
    );
    assert!(s1["iterations"].as_u64().is_some_and(|i| i >= 1), "{s1}");
    assert_eq!(s1["integrator"], s1["params"]["integrator"], "{s1}");
    // Settle now ran until rest and said so
    let s2 = state(&tmp.join("s2.json"));
    assert_eq!(s2["at_rest"], true, "{s2}");
    assert_eq!(s2["settled"]["rested"], true, "{s2}");
    assert!(s2["settling"].is_null(), "{s2}");
    // the fabric preset set its parameters (one undo step), and undo took them back
    let s3 = state(&tmp.join("s3.json"));
    assert_eq!(s3["fabric"], "denim", "{s3}");
    let denim = tryon::params::FABRICS
        .iter()
        .find(|f| f.name == "denim")
        .expect("denim");
    let want = denim.apply(&serde_json::from_value(s2["params"].clone()).expect("params"));
    assert_eq!(
        serde_json::to_value(&want).expect("params JSON"),
        s3["params"],
        "{s3}"
    );
    assert_eq!(
        s3["undo_redo"][0],
        s2["undo_redo"][0].as_u64().unwrap_or(0) + 1
    );
    let s4 = state(&tmp.join("s4.json"));
    assert_eq!(s4["params"], s2["params"], "undo: {s4}");
    assert!(s4["fabric"].is_null(), "{s4}");
    // the garment colour is drawn: green cloth where the default is blue and orange
    let green = image::open(tmp.join("green.png"))
        .expect("read the screenshot")
        .to_rgba8();
    let n = green
        .pixels()
        .filter(|p| p[1] as i32 > 2 * p[0] as i32 && p[1] as i32 > 2 * p[2] as i32)
        .count();
    assert!(n > 2000, "no green garment in the screenshot ({n} px)");
    let s5 = state(&tmp.join("s5.json"));
    assert_eq!(s5["render"]["strain"], true, "{s5}");
    assert!(s5["strain"]["max"].as_f64().is_some(), "{s5}");
}

/// A real mouse drag on a cloth particle, from the X server (`xdotool` presses, moves and
/// releases the button on the paused viewer's window): the cloth under the cursor follows the
/// drag upwards, and stays there once let go (the simulation is paused).
#[test]
fn app_xdotool_drag_moves_the_cloth_under_xvfb() {
    use std::process::Command;
    if !have_display_tools("the xdotool drag test") || test_gpu().is_none() {
        return;
    }
    if !have("xdotool") {
        assert!(
            std::env::var_os("CI").is_none(),
            "CI is set but xdotool is not installed"
        );
        eprintln!("NOTICE: skipping the xdotool drag test: install xdotool");
        return;
    }
    let (xvfb, display) = start_xvfb();
    let tmp = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("app-xdotool");
    let _ = std::fs::remove_dir_all(&tmp);
    std::fs::create_dir_all(&tmp).expect("tmp dir");
    let (s0, s1) = (tmp.join("s0.json"), tmp.join("s1.json"));
    let particle = 465; // near the middle of sheet:900
    let script = format!(
        "wait-jobs 120\ncamera front\nwait 2\npause\nwait 0.5\nstate {} {particle}\n\
         wait 12\nstate {} {particle}\nquit\n",
        s0.display(),
        s1.display()
    );
    std::fs::write(tmp.join("script.txt"), script).expect("write the script");
    let mut child = Command::new(env!("CARGO_BIN_EXE_tryon"))
        .args(["--garment", "sheet:900"])
        .env("DISPLAY", &display)
        .env_remove("WAYLAND_DISPLAY")
        .env("XDG_CONFIG_HOME", &tmp)
        .env("TRYON_SCRIPT", tmp.join("script.txt"))
        .env("TRYON_EXIT_AFTER_S", "400")
        .spawn()
        .expect("start the viewer");
    // wait for the first state file, then drag from the particle's place on screen
    let t0 = std::time::Instant::now();
    while !s0.exists() && t0.elapsed().as_secs() < 300 {
        std::thread::sleep(std::time::Duration::from_millis(200));
    }
    std::thread::sleep(std::time::Duration::from_millis(300));
    let first = state(&s0);
    let at = &first["positions"][0]["screen"];
    let (x, y) = (
        at[0].as_f64().expect("the particle is on screen") as i64,
        at[1].as_f64().expect("the particle is on screen") as i64,
    );
    let xdo = |args: &[String]| {
        let ok = Command::new("xdotool")
            .args(args)
            .env("DISPLAY", &display)
            .status()
            .is_ok_and(|s| s.success());
        assert!(ok, "xdotool {args:?} failed");
    };
    let win = String::from_utf8_lossy(
        &Command::new("xdotool")
            .args(["search", "--sync", "--name", "tryon"])
            .env("DISPLAY", &display)
            .output()
            .expect("xdotool search")
            .stdout,
    )
    .lines()
    .next()
    .expect("the viewer's window")
    .to_string();
    let s = |v: i64| v.to_string();
    xdo(&[
        "mousemove".into(),
        "--window".into(),
        win.clone(),
        s(x),
        s(y),
    ]);
    std::thread::sleep(std::time::Duration::from_millis(400));
    xdo(&["mousedown".into(), "1".into()]);
    for k in 1..=12 {
        std::thread::sleep(std::time::Duration::from_millis(150));
        xdo(&[
            "mousemove".into(),
            "--window".into(),
            win.clone(),
            s(x),
            s(y - 8 * k),
        ]);
    }
    std::thread::sleep(std::time::Duration::from_millis(1500));
    xdo(&["mouseup".into(), "1".into()]);
    let status = child.wait().expect("viewer exit");
    drop(xvfb);
    assert!(status.success(), "the viewer failed: {status}");
    let last = state(&s1);
    let (p0, p1) = (
        vec3(&first["positions"][0]["position"]),
        vec3(&last["positions"][0]["position"]),
    );
    assert!(
        p1.y - p0.y > 0.03,
        "the dragged particle did not move up: {p0} -> {p1}"
    );
    assert!(last["grab"].is_null(), "the button was released: {last}");
}
