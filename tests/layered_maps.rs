//! Layered depth maps (issue 17) against the exact judge on a body whose camera rays cross it
//! four times: a "hand" sphere in front of a "torso" sphere. The two maps read the gap between
//! them as body; the layers must not, and a sheet dropped over both must end with no particle
//! inside the body by the exact (winding-number) judge, and lower in the gap than with the two
//! maps (which hold it on the hull of both parts).

use glam::Vec3;
use tryon::bake::{bake_cpu, bake_layered};
use tryon::body::shapes::{merged, uv_sphere};
use tryon::cloth::sheet::sheet_cloth;
use tryon::collide::is_inside;
use tryon::mesh::exact::ExactBody;
use tryon::mesh::TriMesh;
use tryon::params::SimParams;
use tryon::report::measure;
use tryon::sim::Simulation;

const MAP: u32 = 256;

/// Torso sphere (r 0.15 m) with a hand sphere (r 0.05 m) 0.1 m in front of it (+z), their
/// tops level.
fn hand_in_front_of_torso() -> TriMesh {
    merged(&[
        uv_sphere(Vec3::new(0.0, 1.0, 0.0), 0.15, 48, 96),
        uv_sphere(Vec3::new(0.0, 1.1, 0.3), 0.05, 32, 64),
    ])
}

#[test]
fn layered_inside_test_agrees_with_the_exact_judge_where_the_two_maps_do_not() {
    let body = hand_in_front_of_torso();
    let eps = SimParams::default().epsilon_m;
    let two = bake_cpu(&body, eps, MAP).expect("bake");
    let layered = bake_layered(&body, eps, MAP).expect("bake");
    assert_eq!(layered.stats.layers, 4, "{:?}", layered.stats);
    assert_eq!(layered.stats.unpaired_pixels, 0);
    let exact = ExactBody::new(&body);
    // points clearly inside the raw body or clearly outside the ε-offset body (three pixels
    // away from its surface), on a grid through the whole box
    let margin = 3.0 * two.frame.pixel_m(MAP);
    let b = two.frame.aabb();
    let (mut two_wrong, mut layered_wrong, mut tested) = (0, 0, 0);
    let n = 40;
    for i in 0..n {
        for j in 0..n {
            for k in 0..n {
                let t = Vec3::new(i as f32, j as f32, k as f32) / (n - 1) as f32;
                let p = b.min + (b.max - b.min) * t;
                let d = exact.distance(p);
                let inside = exact.is_inside(p);
                if !(inside && d > margin || !inside && d > eps + margin) {
                    continue;
                }
                tested += 1;
                two_wrong += (is_inside(&two, p) != inside) as usize;
                layered_wrong += (layered.is_inside(p) != inside) as usize;
            }
        }
    }
    assert!(tested > 10_000, "{tested}");
    assert!(two_wrong > 0, "the two maps fill the gap between the parts");
    assert_eq!(
        layered_wrong, 0,
        "layered maps disagree with the exact judge ({two_wrong} for the two maps, of {tested})"
    );
}

/// Drapes a sheet over the body for `frames` frames; with `layers` the collision reads the
/// layered maps. Returns (particles inside by the exact judge, lowest particle height in the
/// gap between the parts, metres).
fn drape(layers: bool, frames: u32) -> (usize, f32) {
    let body = hand_in_front_of_torso();
    let params = SimParams {
        map_size: MAP,
        ..SimParams::default()
    };
    let layered = bake_layered(&body, params.epsilon_m, params.map_size).expect("bake");
    let cloth = sheet_cloth(&body.aabb(), 900, &params);
    let mut sim = Simulation::new(cloth, layered.slabs[0].clone(), params.clone());
    if layers {
        sim.set_layers(Some(layered.into()));
        assert!(sim.layers().is_some());
    } else {
        sim.set_maps(bake_cpu(&body, params.epsilon_m, params.map_size).expect("bake"));
    }
    for _ in 0..frames {
        sim.step_frame();
        assert!(!sim.cloth.has_nan());
    }
    let exact = ExactBody::new(&body);
    let acc = measure(&exact, &body.aabb(), &sim.cloth, params.epsilon_m);
    let low = sim
        .cloth
        .pos
        .iter()
        .filter(|p| p.x.abs() < 0.03 && p.z > 0.17 && p.z < 0.23)
        .map(|p| p.y)
        .fold(f32::INFINITY, f32::min);
    (acc.penetrating_particles, low)
}

#[test]
fn a_sheet_over_a_hand_in_front_of_a_torso_ends_outside_and_falls_into_the_gap() {
    let frames = 150;
    let (inside_layered, low_layered) = drape(true, frames);
    let (_, low_two) = drape(false, frames);
    assert_eq!(inside_layered, 0, "particles inside with layered maps");
    assert!(
        low_layered < low_two - 0.005,
        "the layered sheet sinks into the gap ({low_layered} m) below the two-map hull ({low_two} m)"
    );
}

/// The bundled mannequin's mesh.
fn bundled_mannequin() -> TriMesh {
    tryon::scene::load_avatar(
        &tryon::scene::default_avatar_path(),
        tryon::mesh::import::Units::M,
    )
    .expect("the bundled mannequin")
    .mesh
}

/// The shared MakeHuman male, or None (with a notice) where the shared data is absent.
fn makehuman_male() -> Option<TriMesh> {
    let male = tryon::bench::queries::default_data_dir().join("avatars/makehuman-male.glb");
    if !male.exists() {
        eprintln!(
            "NOTICE: skipping the MakeHuman half: {} not found",
            male.display()
        );
        return None;
    }
    let m = tryon::scene::load_avatar(&male, tryon::mesh::import::Units::M);
    Some(m.expect("the MakeHuman male").mesh)
}

/// The side camera question of issue 17 (`tryon perf --only side`), as a property: on the
/// MakeHuman male, points 1-10 mm under the skin that the front/back layered maps call
/// outside are mostly seen inside by maps baked from the side, so the two views together miss
/// at most a tenth as many; on the bundled mannequin the front/back maps miss none. Exact
/// judge; skips with a notice when the shared data is absent.
#[test]
fn a_side_view_sees_inside_where_the_front_and_back_maps_do_not() {
    use tryon::bench::perf_side::side_figures;
    let eps = SimParams::default().epsilon_m;
    let mannequin = bundled_mannequin();
    let (m, _, _) = side_figures(&mannequin, eps, 1024, 4000).expect("mannequin");
    assert!(m.inside > 3000 && m.outside > 3000, "{m:?}");
    assert_eq!(m.missed_front, 0, "{m:?}");
    let Some(body) = makehuman_male() else {
        return;
    };
    let (f, _, _) = side_figures(&body, eps, 1024, 4000).expect("MakeHuman male");
    eprintln!("mannequin {m:?}\nMakeHuman male {f:?}");
    assert!(f.missed_both * 10 <= f.missed_front, "{f:?}");
    // and the side view adds few false hits: at most 0.5 % of the outside points more
    assert!((f.false_either - f.false_front) * 200 <= f.outside, "{f:?}");
}

/// The side view in the collision (issue 17): on the MakeHuman male, steps that end a few
/// millimetres under an edge-on surface (points the front/back layered maps call outside and
/// the exact judge inside), each starting beyond the ε offset straight out from the nearest
/// surface point: with the front/back maps the swept test catches most, but about a quarter
/// end inside by the exact judge (144 of 581 here); with the side view added, at most a tenth
/// of those (8). The bundled mannequin, which the front/back maps see
/// whole, gets no side view. Skips the MakeHuman half with a notice when the data is absent.
#[test]
fn the_side_view_stops_steps_the_front_and_back_maps_let_into_the_body() {
    use tryon::bake::side::surface_probes;
    use tryon::collide::{ContactParams, ParticleView};
    let p = SimParams::default();
    let eps = p.epsilon_m;
    let mannequin = bundled_mannequin();
    let mut m = bake_layered(&mannequin, eps, 1024).expect("bake");
    assert!(!m.add_side_view(&mannequin).expect("side bake"));
    let Some(body) = makehuman_male() else {
        return;
    };
    let front = bake_layered(&body, eps, 1024).expect("bake");
    let mut both = front.clone();
    assert!(both.add_side_view(&body).expect("side bake"));
    let exact = ExactBody::new(&body);
    let mut prev = Vec::new();
    let mut pos = Vec::new();
    for q in surface_probes(&body, 40_000, -1.0, eps) {
        if front.is_inside(q) || !exact.is_inside(q) {
            continue;
        }
        let Some(c) = exact.closest_point(q) else {
            continue;
        };
        let out = (c - q).normalize_or_zero();
        if out == Vec3::ZERO {
            continue;
        }
        prev.push(c + (eps + 0.003) * out);
        pos.push(q);
    }
    assert!(pos.len() > 200, "only {} missed points", pos.len());
    let run = |maps: &tryon::bake::LayeredMaps| {
        let mut x = pos.clone();
        let mut v: Vec<Vec3> = x.iter().zip(&prev).map(|(a, b)| (*a - *b) * 60.0).collect();
        let mut hit = vec![false; x.len()];
        maps.collide(
            &ContactParams::from(&p),
            ParticleView {
                prev: &prev,
                pos: &mut x,
                vel: &mut v,
                pinned: &vec![false; pos.len()],
                in_contact: &mut hit,
            },
        );
        x.iter().filter(|&&q| exact.is_inside(q)).count()
    };
    let (inside_front, inside_both) = (run(&front), run(&both));
    eprintln!(
        "{} steps into the body: inside after the front/back collision {inside_front}, with the side view {inside_both}",
        pos.len()
    );
    assert!(
        inside_front * 10 > pos.len(),
        "the front/back maps should leave a tenth inside"
    );
    assert!(
        inside_both * 10 <= inside_front,
        "the side view leaves {inside_both} of {} inside ({inside_front} without it)",
        pos.len()
    );
}
