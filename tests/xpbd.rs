//! The XPBD integrator (`cloth::xpbd`) through `Simulation`: free fall equals the analytic XPBD
//! result, a sheet draped on a sphere ends outside it (exact test) with bounded energy, the
//! result does not depend on the thread count, and the default garment drapes sewn and outside
//! the mannequin.

use glam::Vec3;
use tryon::bake::bake_cpu;
use tryon::body::shapes::uv_sphere;
use tryon::cloth::sheet::sheet_cloth;
use tryon::mesh::exact::ExactBody;
use tryon::params::{Integrator, SimParams};
use tryon::report::measure;
use tryon::scene::{default_avatar_path, default_garment_path, GarmentSpec, Scene};
use tryon::sim::Simulation;

fn xpbd(substeps: u32) -> SimParams {
    SimParams {
        integrator: Integrator::Xpbd,
        xpbd_substeps: substeps,
        map_size: 512,
        ..SimParams::default()
    }
}

#[test]
fn free_fall_matches_the_analytic_xpbd_result() {
    let body = uv_sphere(Vec3::new(0.0, 1.0, 0.0), 0.3, 24, 48);
    let p = SimParams {
        air_drag_per_s: 0.0,
        gravity_ease_s: 0.0,
        map_size: 64,
        // falling freely below the body: no floor under it
        ground: false,
        ..xpbd(10)
    };
    let maps = bake_cpu(&body, p.epsilon_m, p.map_size).expect("bake");
    let mut cloth = sheet_cloth(&body.aabb(), 100, &p);
    // below the body, falling away from it: no collision, and a flat sheet falling as one
    // leaves every constraint at its rest length (inactive). At y = 0 the positions keep the
    // f32 precision that v = (P - P') / h needs.
    for q in cloth.pos.iter_mut().chain(cloth.prev.iter_mut()) {
        q.y = 0.0;
    }
    let y0 = cloth.pos[0].y;
    let mut sim = Simulation::new(cloth, maps, p.clone());
    let frames = 3;
    for _ in 0..frames {
        let fs = sim.step_frame();
        assert_eq!(fs.substeps, 10);
        assert_eq!(fs.contacts, 0);
    }
    // v_n = v_{n-1} - g h, y_n = y_{n-1} + h v_n: y_n = y0 - g h² n(n+1)/2, v_n = -n g h
    let h = p.frame_dt_s / 10.0;
    let n = (frames * 10) as f32;
    let y = y0 - p.gravity_m_per_s2 * h * h * n * (n + 1.0) / 2.0;
    let v = -n * p.gravity_m_per_s2 * h;
    for (q, w) in sim.cloth.pos.iter().zip(&sim.cloth.vel) {
        assert!((q.y - y).abs() < 1e-6, "y {} vs {y}", q.y);
        assert!((w.y - v).abs() < 1e-4, "v {} vs {v}", w.y);
        assert!(w.x.abs() < 1e-6 && w.z.abs() < 1e-6);
    }
    assert!((sim.time_s - frames as f64 * p.frame_dt_s as f64).abs() < 1e-6);
}

#[test]
fn sheet_on_sphere_ends_outside_with_bounded_energy() {
    let body = uv_sphere(Vec3::new(0.0, 1.0, 0.0), 0.3, 96, 192);
    let p = xpbd(10);
    let maps = bake_cpu(&body, p.epsilon_m, p.map_size).expect("bake");
    let cloth = sheet_cloth(&body.aabb(), 1600, &p);
    let mass: f64 = cloth.mass.iter().map(|m| *m as f64).sum();
    let y_top = cloth.aabb().max.y;
    let mut sim = Simulation::new(cloth, maps, p.clone());
    let exact = ExactBody::new(&body);
    let mut max_ke = 0.0f64;
    for f in 0..240 {
        sim.step_frame();
        assert!(!sim.cloth.has_nan(), "NaN at frame {f}");
        // no more kinetic energy than gravity can have released (drag and damping only take)
        let fallen = (y_top - sim.cloth.aabb().min.y).max(0.0) as f64;
        let ke = sim.cloth.kinetic_energy();
        assert!(
            ke <= mass * p.gravity_m_per_s2 as f64 * fallen + 1e-9,
            "frame {f}: KE {ke} J, at most {} J",
            mass * p.gravity_m_per_s2 as f64 * fallen
        );
        max_ke = max_ke.max(ke);
    }
    let acc = measure(&exact, &body.aabb(), &sim.cloth, p.epsilon_m);
    eprintln!(
        "xpbd sheet on sphere: {acc:?}, KE max {max_ke:.3e} J, end {:.3e} J",
        sim.cloth.kinetic_energy()
    );
    assert_eq!(acc.penetrating_particles, 0, "{acc:?}");
    assert!(
        acc.contact_distance_mm.count > 100,
        "the sheet rests on the sphere: {acc:?}"
    );
    assert!(
        sim.cloth.kinetic_energy() < 0.05 * max_ke,
        "the sheet settles: KE {} J of a {max_ke} J peak",
        sim.cloth.kinetic_energy()
    );
}

#[test]
fn result_does_not_depend_on_the_thread_count() {
    let body = uv_sphere(Vec3::new(0.0, 1.0, 0.0), 0.3, 48, 96);
    let p = xpbd(5);
    let maps = bake_cpu(&body, p.epsilon_m, p.map_size).expect("bake");
    // big enough that the largest colours are solved in parallel
    let cloth = sheet_cloth(&body.aabb(), 12_000, &p);
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("pool");
        pool.install(|| {
            let mut sim = Simulation::new(cloth.clone(), maps.clone(), p.clone());
            for _ in 0..40 {
                sim.step_frame();
            }
            (sim.cloth.pos.clone(), sim.totals.contacts)
        })
    };
    let (a, ca) = run(1);
    let (b, cb) = run(3);
    assert!(ca > 0, "the sheet reached the sphere");
    assert_eq!(ca, cb);
    assert!(a == b, "positions differ between 1 and 3 threads");
}

#[test]
fn default_garment_drapes_sewn_and_outside_the_body() {
    let p = SimParams {
        integrator: Integrator::Xpbd,
        xpbd_substeps: 10,
        ..SimParams::default()
    };
    let garment = GarmentSpec::Pattern(default_garment_path());
    let scene = Scene::load(&default_avatar_path(), "m", &garment, &p).expect("scene");
    let maps = bake_cpu(&scene.body, p.epsilon_m, p.map_size).expect("bake");
    let start_top = scene.cloth.aabb().max.y;
    let mut sim = Simulation::new(scene.cloth, maps, p.clone());
    sim.weld = scene.weld;
    for f in 0..90 {
        sim.step_frame();
        assert!(!sim.cloth.has_nan(), "NaN at frame {f}");
    }
    let body_box = scene.body.aabb();
    let exact = ExactBody::new(&scene.body);
    let acc = measure(&exact, &body_box, &sim.cloth, p.epsilon_m);
    let strain: f64 = sim
        .cloth
        .stretch
        .iter()
        .map(|s| {
            let l = sim.cloth.pos[s.i as usize].distance(sim.cloth.pos[s.j as usize]);
            ((l - s.rest_m) / s.rest_m).max(0.0) as f64
        })
        .sum::<f64>()
        / sim.cloth.stretch.len().max(1) as f64;
    let cb = sim.cloth.aabb();
    eprintln!(
        "xpbd default drape: {} particles, {acc:?}, seam gap {:.2} mm ({} unwelded), mean strain {strain:.4}, y {:.3}..{:.3}",
        sim.cloth.len(),
        sim.cloth.max_seam_gap_m() * 1e3,
        sim.cloth.seams.len(),
        cb.min.y,
        cb.max.y
    );
    assert_eq!(acc.penetrating_particles, 0, "{acc:?}");
    assert!(
        sim.cloth.max_seam_gap_m() < 2e-3 && sim.cloth.seams.is_empty(),
        "seams open: {} mm, {} pairs",
        sim.cloth.max_seam_gap_m() * 1e3,
        sim.cloth.seams.len()
    );
    // hangs on the shoulders: the top stays within 10 cm of where it started
    assert!(
        cb.max.y > start_top - 0.1 && cb.max.y < body_box.max.y,
        "top {} (started {start_top})",
        cb.max.y
    );
    assert!(strain < 0.15, "mean strain {strain}");
}

#[test]
fn drape_cli_takes_the_integrator_and_rejects_bad_values() {
    let dir = std::env::temp_dir().join(format!("tryon-xpbd-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let report = dir.join("r.json");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_tryon"))
        .args([
            "drape",
            "--garment",
            "sheet:100",
            "--frames",
            "3",
            "--map-size",
            "128",
            "--integrator",
            "xpbd",
            "--xpbd-substeps",
            "7",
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
    assert_eq!(r["params"]["all"]["integrator"], "xpbd");
    assert_eq!(r["params"]["substeps"], 7);
    assert_eq!(r["steps"], 21);
    for (flag, value, needle) in [
        ("--integrator", "verlet", "unknown integrator"),
        ("--xpbd-substeps", "0", "xpbd_substeps"),
    ] {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_tryon"))
            .args([
                "drape",
                "--garment",
                "sheet:100",
                "--frames",
                "1",
                flag,
                value,
            ])
            .output()
            .expect("run tryon");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{flag} {value} should fail");
        assert!(!err.contains("panicked"), "{err}");
        assert!(err.contains(needle), "{flag} {value}: {err}");
    }
}
