//! Sewing and draping on real data: GarmentCode patterns on the MakeHuman male (and our own
//! garments on our mannequin) are pre-wrapped, sewn and draped with the CPU baker, then checked
//! for closed seams (every pair welded, gap < 2 mm), no particle inside the body (exact test) and
//! a garment resting on the body (its box inside the body's height range).
//!
//! Coarse particle spacing and few frames keep the file within a few minutes in a debug build.
//! GarmentCode tests print a skip notice and return when `../shared/data` is absent; the tests
//! of our own garments on our mannequin need no shared data.

use std::path::{Path, PathBuf};
use std::time::Instant;
use tryon::garment::{build_garment, build_garment_with, read_pattern};
use tryon::mesh::exact::ExactBody;
use tryon::params::Integrator;
use tryon::scene::{GarmentSpec, Scene};
use tryon::sim::Simulation;
use tryon::SimParams;

fn shared_data() -> Option<PathBuf> {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data");
    if p.is_dir() {
        Some(p)
    } else {
        eprintln!(
            "skipping: {} not found (shared test data absent)",
            p.display()
        );
        None
    }
}

/// What a drape ended with.
struct Outcome {
    gap_mm: f32,
    unwelded: usize,
    penetrating: usize,
    min_y: f32,
    max_y: f32,
    body_min_y: f32,
    body_max_y: f32,
    start_max_y: f32,
    outward: f64,
    /// Pairs of the cloth's own triangles that cross at the end (the report's exact test).
    self_intersections: usize,
    /// The draped cloth's particles and the body's vertices, metres.
    positions: Vec<glam::Vec3>,
    body_positions: Vec<glam::Vec3>,
}

fn drape(avatar: &Path, pattern: &Path, spacing: f32, frames: u32) -> Outcome {
    let params = SimParams {
        particle_spacing_m: spacing,
        map_size: 512,
        ..SimParams::default()
    };
    drape_with(avatar, pattern, params, frames)
}

fn drape_with(avatar: &Path, pattern: &Path, params: SimParams, frames: u32) -> Outcome {
    let t = Instant::now();
    let spec = GarmentSpec::Pattern(pattern.to_path_buf());
    let scene = Scene::load(avatar, "m", &spec, &params).unwrap_or_else(|e| panic!("{e}"));
    // the product's collider: the layered maps and the side view (`tryon drape`, the viewer)
    let layers = tryon::bake::bake_for_collision(&scene.body, params.epsilon_m, params.map_size)
        .unwrap_or_else(|e| panic!("{e}"));
    let start_max_y = scene.cloth.aabb().max.y;
    let mut sim = Simulation::new(scene.cloth, layers.slabs[0].clone(), params.clone());
    sim.set_layers(Some(std::sync::Arc::new(layers)));
    sim.weld = scene.weld;
    for _ in 0..frames {
        sim.step_frame();
        assert!(!sim.cloth.has_nan(), "{}: NaN", pattern.display());
    }
    let body_box = scene.body.aabb();
    let exact = ExactBody::new(&scene.body);
    let acc = tryon::report::measure(&exact, &body_box, &sim.cloth, params.epsilon_m);
    let cb = sim.cloth.aabb();
    let o = Outcome {
        gap_mm: sim.cloth.max_seam_gap_m() * 1e3,
        unwelded: sim.cloth.seams.len(),
        penetrating: acc.penetrating_particles,
        min_y: cb.min.y,
        max_y: cb.max.y,
        body_min_y: body_box.min.y,
        body_max_y: body_box.max.y,
        start_max_y,
        outward: tryon::garment::fit::outward_fraction(
            &sim.cloth.pos,
            &sim.cloth.triangles,
            &exact,
        ),
        self_intersections: tryon::cloth::self_collision::self_intersections(&sim.cloth),
        positions: sim.cloth.pos.clone(),
        body_positions: scene.body.positions.clone(),
    };
    println!(
        "{}: {} particles, {frames} frames in {:.1} s: gap {:.1} mm ({} pairs unwelded), penetrating {}, garment y {:.3}..{:.3} (started at top {:.3}; body {:.3}..{:.3}), right side out {:.0} %",
        pattern.file_name().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default(),
        sim.cloth.len(),
        t.elapsed().as_secs_f32(),
        o.gap_mm,
        o.unwelded,
        o.penetrating,
        o.min_y,
        o.max_y,
        o.start_max_y,
        o.body_min_y,
        o.body_max_y,
        100.0 * o.outward
    );
    o
}

fn assert_worn(o: &Outcome, what: &str) {
    assert!(
        o.gap_mm < 2.0 && o.unwelded == 0,
        "{what}: seams open: gap {} mm, {} pairs",
        o.gap_mm,
        o.unwelded
    );
    assert_eq!(o.penetrating, 0, "{what}: particles inside the body");
    // resting, not fallen: the top ends above half the body's height and at most 15 cm below
    // where it started (a skirt put on at the waist settles on the hips), everything inside the
    // body's height range (long trousers may hang a few cm past the soles)
    let half = 0.5 * (o.body_min_y + o.body_max_y);
    assert!(
        o.max_y < o.body_max_y
            && o.max_y > half
            && o.max_y > o.start_max_y - 0.15
            && o.min_y > o.body_min_y - 0.05,
        "{what}: garment y {}..{} (top started at {}) is not resting on the body ({}..{})",
        o.min_y,
        o.max_y,
        o.start_max_y,
        o.body_min_y,
        o.body_max_y
    );
    assert!(
        o.outward > 0.9,
        "{what}: only {:.0} % of the fabric has its right side outward",
        100.0 * o.outward
    );
}

#[test]
fn prewrap_starts_seams_closer_than_the_flat_layout() {
    let Some(data) = shared_data() else { return };
    let body = tryon::garment::reference_body_aabb();
    for name in ["tshirt", "pants-long", "skirt-2panel", "shirt"] {
        let path = data
            .join("patterns/garmentcode")
            .join(format!("{name}.json"));
        let pattern = read_pattern(&path).unwrap_or_else(|e| panic!("{e}"));
        let (flat, _) =
            build_garment_with(&pattern, &body, 0.02, false).unwrap_or_else(|e| panic!("{e}"));
        let (wrapped, _) = build_garment(&pattern, &body, 0.02).unwrap_or_else(|e| panic!("{e}"));
        // mean gap over all pairs: the wrap closes most seams outright
        let mean = |g: &tryon::garment::Garment| {
            g.seams
                .iter()
                .map(|&[a, b]| g.positions[a as usize].distance(g.positions[b as usize]))
                .sum::<f32>()
                / g.seams.len().max(1) as f32
                * 1e3
        };
        let (mf, mw) = (mean(&flat), mean(&wrapped));
        println!("{name}: mean seam gap flat {mf:.0} mm, wrapped {mw:.0} mm");
        assert!(
            mw < 0.5 * mf,
            "{name}: wrap does not bring seams together ({mw} vs {mf} mm)"
        );
    }
}

/// Checks that the sleeves of a garment draped on the T-posed mannequin wrap its arms: the
/// fabric beyond the shoulders (|x| > 0.24 m) lies all around the arm (every 45-degree sector
/// about it holds fabric), centred on it within 4 cm (a loose sleeve sags under a horizontal arm) and within 9 cm of it on average. The arm
/// is measured on the body, slice by slice: each sleeve particle is compared with the centroid
/// of the body vertices within 1 cm of its x (beyond |x| = 0.22 m, where the T-pose has only
/// arm).
fn assert_sleeves_wrap_the_arms(o: &Outcome, what: &str) {
    for side in [-1.0f32, 1.0] {
        let mut d = Vec::new();
        for p in o.positions.iter().filter(|p| side * p.x > 0.24) {
            let slice: Vec<glam::Vec3> = o
                .body_positions
                .iter()
                .copied()
                .filter(|b| side * b.x > 0.22 && (b.x - p.x).abs() < 0.01)
                .collect();
            if slice.len() < 8 {
                continue; // past the hand
            }
            let c = slice.iter().copied().sum::<glam::Vec3>() / slice.len() as f32;
            d.push(glam::Vec2::new(p.y - c.y, p.z - c.z));
        }
        assert!(d.len() > 20, "{what}: no sleeve at side {side}");
        let mut sectors = [0usize; 8];
        for v in &d {
            let a = v.y.atan2(v.x).rem_euclid(std::f32::consts::TAU);
            sectors[((a / std::f32::consts::FRAC_PI_4) as usize).min(7)] += 1;
        }
        let mean = d.iter().copied().sum::<glam::Vec2>() / d.len() as f32;
        let radius = d.iter().map(|v| v.length()).sum::<f32>() / d.len() as f32;
        println!(
            "{what}, side {side}: {} sleeve particles, centre offset {:.1} mm, mean radius {:.1} mm, per 45 degrees {sectors:?}",
            d.len(),
            mean.length() * 1e3,
            radius * 1e3
        );
        assert!(
            sectors.iter().all(|&k| k > 0),
            "{what}, side {side}: the sleeve does not go round the arm: {sectors:?}"
        );
        assert!(
            mean.length() < 0.04 && radius < 0.09,
            "{what}, side {side}: the sleeve is not around the arm (centre {:.1} mm off, mean radius {:.1} mm)",
            mean.length() * 1e3,
            radius * 1e3
        );
    }
}

/// The bundled T-posed mannequin (`tryon make-mannequin --arm-angle 0`).
fn t_posed_mannequin() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/mannequin-tpose.glb")
}

#[test]
fn our_tshirt_sleeves_wrap_the_arms_of_a_t_posed_mannequin() {
    let o = drape(&t_posed_mannequin(), &ours("tshirt"), 0.03, 60);
    assert_worn(&o, "garments/tshirt on the T-pose");
    assert_sleeves_wrap_the_arms(&o, "garments/tshirt on the T-pose");
}

#[test]
fn garmentcode_shirt_and_tshirt_sleeves_wrap_the_arms_of_a_t_posed_mannequin() {
    let Some(data) = shared_data() else { return };
    for name in ["shirt", "tshirt"] {
        let what = format!("garmentcode {name} on the T-pose");
        let o = drape(
            &t_posed_mannequin(),
            &data.join(format!("patterns/garmentcode/{name}.json")),
            0.03,
            60,
        );
        assert_worn(&o, &what);
        assert_sleeves_wrap_the_arms(&o, &what);
    }
}

fn mannequin() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/mannequin.glb")
}

fn ours(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("garments/{name}.json"))
}

/// The two-panel skirt starts without crossings; draped without self-collision its folds pass
/// through each other, with it (3 mm) at most a tenth as many pairs cross (measured: 80 and 6
/// at 2 cm spacing), and the skirt is worn as without it: seams closed, nothing inside the body.
#[test]
fn garmentcode_skirt_folds_cross_themselves_a_tenth_as_often_with_self_collision() {
    let Some(data) = shared_data() else { return };
    let pattern = data.join("patterns/garmentcode/skirt-2panel.json");
    let run = |self_thickness_m: f32| {
        // explicit Euler: under Projective Dynamics (two steps a frame) the skirt's folds
        // crossed each other in 2 pairs only without self-collision, too few to show the stage
        // at work (the stage is the same for every integrator)
        let params = SimParams {
            integrator: Integrator::ExplicitEuler,
            particle_spacing_m: 0.02,
            map_size: 512,
            self_thickness_m,
            ..SimParams::default()
        };
        drape_with(&mannequin(), &pattern, params, 120)
    };
    let (off, on) = (run(0.0), run(0.003));
    assert_worn(&on, "skirt-2panel, self-collision on");
    assert!(
        off.self_intersections >= 20,
        "off: {} pairs",
        off.self_intersections
    );
    assert!(
        10 * on.self_intersections <= off.self_intersections,
        "on: {} pairs, off: {}",
        on.self_intersections,
        off.self_intersections
    );
}

#[test]
fn garmentcode_skirt_sews_and_drapes_on_makehuman() {
    let Some(data) = shared_data() else { return };
    let o = drape(
        &data.join("avatars/makehuman-male.glb"),
        &data.join("patterns/garmentcode/skirt-2panel.json"),
        0.03,
        60,
    );
    assert_worn(&o, "skirt-2panel");
}

#[test]
fn garmentcode_tshirt_sews_and_drapes_on_makehuman() {
    let Some(data) = shared_data() else { return };
    let o = drape(
        &data.join("avatars/makehuman-male.glb"),
        &data.join("patterns/garmentcode/tshirt.json"),
        0.03,
        60,
    );
    assert_worn(&o, "tshirt");
}

#[test]
fn garmentcode_pants_sew_and_drape_on_makehuman() {
    let Some(data) = shared_data() else { return };
    let o = drape(
        &data.join("avatars/makehuman-male.glb"),
        &data.join("patterns/garmentcode/pants-long.json"),
        0.03,
        60,
    );
    assert_worn(&o, "pants-long");
}

#[test]
fn our_tshirt_sews_and_drapes_on_our_mannequin() {
    let o = drape(&mannequin(), &ours("tshirt"), 0.03, 60);
    assert_worn(&o, "garments/tshirt");
}

#[test]
fn our_skirt_sews_and_drapes_on_our_mannequin() {
    let o = drape(&mannequin(), &ours("skirt"), 0.03, 60);
    assert_worn(&o, "garments/skirt");
}

#[test]
fn our_trousers_sew_and_drape_on_our_mannequin() {
    let o = drape(&mannequin(), &ours("trousers"), 0.03, 60);
    assert_worn(&o, "garments/trousers");
}

#[test]
fn our_dress_sews_and_drapes_on_our_mannequin() {
    let o = drape(&mannequin(), &ours("dress"), 0.03, 60);
    assert_worn(&o, "garments/dress");
}
