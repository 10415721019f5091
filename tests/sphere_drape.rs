//! A sheet dropped on an analytic sphere (finely meshed) settles with no particle inside the
//! sphere in both collision modes, and the continuous mode leaves a measurably smoother surface
//! than the discrete one (the paper's Fig. 7 claim as a number: std of the contact distance).

use glam::Vec3;
use tryon::bake::bake_cpu;
use tryon::body::shapes::uv_sphere;
use tryon::cloth::sheet::sheet_cloth;
use tryon::mesh::exact::ExactBody;
use tryon::params::{CollisionMode, SimParams};
use tryon::report::{measure, Accuracy, Stats};
use tryon::sim::Simulation;

/// Drapes and returns the end accuracy plus the std of the distance of the particles in contact,
/// sampled every 10 frames.
fn drape(mode: CollisionMode, frames: u32) -> (Accuracy, Vec<Stats>) {
    let body = uv_sphere(Vec3::new(0.0, 1.0, 0.0), 0.3, 96, 192);
    let params = SimParams {
        collision: mode,
        map_size: 512,
        ..SimParams::default()
    };
    let maps = bake_cpu(&body, params.epsilon_m, params.map_size).expect("bake");
    let cloth = sheet_cloth(&body.aabb(), 1600, &params);
    let mut sim = Simulation::new(cloth, maps, params.clone());
    let exact = ExactBody::new(&body);
    let mut series = Vec::new();
    for f in 0..frames {
        sim.step_frame();
        assert!(!sim.cloth.has_nan(), "NaN in {mode:?}");
        if f % 10 == 9 {
            let d: Vec<f64> = sim
                .cloth
                .pos
                .iter()
                .zip(&sim.cloth.in_contact)
                .filter(|(_, c)| **c)
                .map(|(p, _)| exact.distance(*p) as f64 * 1e3)
                .collect();
            series.push(Stats::of(&d));
        }
    }
    (
        measure(&exact, &body.aabb(), &sim.cloth, params.epsilon_m),
        series,
    )
}

#[test]
fn sheet_on_sphere_no_penetration_and_continuous_is_smoother() {
    let (c, cs) = drape(CollisionMode::Continuous, 240);
    let (d, ds) = drape(CollisionMode::Discrete, 240);
    eprintln!("continuous: {c:?}\ndiscrete:   {d:?}");
    for (a, b) in cs.iter().zip(&ds) {
        eprintln!(
            "in contact: continuous std {:.3} mean {:.3} n {}   discrete std {:.3} mean {:.3} n {}",
            a.std, a.mean, a.count, b.std, b.mean, b.count
        );
    }
    assert_eq!(c.penetrating_particles, 0, "continuous: {c:?}");
    assert_eq!(d.penetrating_particles, 0, "discrete: {d:?}");
    assert!(
        c.contact_distance_mm.count > 100,
        "the sheet rests on the sphere: {c:?}"
    );
    assert!(
        d.contact_distance_mm.count > 100,
        "the sheet rests on the sphere: {d:?}"
    );
    // Fig. 7 as a number: over the drape (impact, sliding, rest) the layer of particles in
    // contact is smoother with continuous detection; at rest both sit on the same surface.
    let avg = |s: &[Stats]| {
        let v: Vec<f64> = s.iter().filter(|x| x.count > 0).map(|x| x.std).collect();
        v.iter().sum::<f64>() / v.len().max(1) as f64
    };
    let (ac, ad) = (avg(&cs), avg(&ds));
    eprintln!("time-averaged contact-distance std: continuous {ac:.4} mm, discrete {ad:.4} mm");
    assert!(
        ac < ad,
        "continuous {ac} mm should be smoother than discrete {ad} mm"
    );
    // during the impact (the first second) the difference is large
    let early = |s: &[Stats]| s.iter().take(6).map(|x| x.std).fold(0.0, f64::max);
    assert!(
        early(&cs) < 0.8 * early(&ds),
        "impact: continuous {} vs discrete {}",
        early(&cs),
        early(&ds)
    );
}
