//! A sheet dropped on an analytic sphere (finely meshed) settles with no particle inside the
//! sphere in both collision modes, and the continuous mode leaves a measurably smoother surface
//! than the discrete one (the paper's Fig. 7 claim as a number: std of the contact distance).

use glam::Vec3;
use tryon::bake::bake_cpu;
use tryon::body::shapes::uv_sphere;
use tryon::cloth::sheet::sheet_cloth;
use tryon::mesh::exact::ExactBody;
use tryon::params::{CollisionMode, SimParams};
use tryon::report::{measure, Accuracy};
use tryon::sim::Simulation;

fn drape(mode: CollisionMode, frames: u32) -> (Accuracy, f32) {
    let body = uv_sphere(Vec3::new(0.0, 1.0, 0.0), 0.3, 96, 192);
    let params = SimParams { collision: mode, map_size: 512, ..SimParams::default() };
    let maps = bake_cpu(&body, params.epsilon_m, params.map_size).expect("bake");
    let cloth = sheet_cloth(&body.aabb(), 1600, &params);
    let mut sim = Simulation::new(cloth, maps, params.clone());
    for _ in 0..frames {
        sim.step_frame();
        assert!(!sim.cloth.has_nan(), "NaN in {mode:?}");
    }
    let exact = ExactBody::new(&body);
    (measure(&exact, &body.aabb(), &sim.cloth, params.epsilon_m), sim.cloth.max_speed())
}

#[test]
fn sheet_on_sphere_no_penetration_and_continuous_is_smoother() {
    let (c, vc) = drape(CollisionMode::Continuous, 240);
    let (d, vd) = drape(CollisionMode::Discrete, 240);
    eprintln!("continuous: {c:?} max speed {vc}\ndiscrete:   {d:?} max speed {vd}");
    assert_eq!(c.penetrating_particles, 0, "continuous: {c:?}");
    assert_eq!(d.penetrating_particles, 0, "discrete: {d:?}");
    assert!(c.contact_distance_mm.count > 100, "the sheet rests on the sphere: {c:?}");
    assert!(d.contact_distance_mm.count > 100, "the sheet rests on the sphere: {d:?}");
    assert!(
        c.contact_distance_mm.std < d.contact_distance_mm.std,
        "continuous std {} mm should be below discrete {} mm",
        c.contact_distance_mm.std,
        d.contact_distance_mm.std
    );
}
