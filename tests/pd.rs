//! The Projective Dynamics integrator (`cloth::pd`) through `Simulation`: a sheet draped on a
//! sphere ends outside it (exact judge) with the stretch strain of a converged drape, the
//! result does not depend on the thread count, and the divergence guard covers it.

use glam::Vec3;
use tryon::bake::bake_cpu;
use tryon::body::shapes::uv_sphere;
use tryon::cloth::sheet::sheet_cloth;
use tryon::mesh::exact::ExactBody;
use tryon::params::{Integrator, SimParams};
use tryon::report::{measure, strain};
use tryon::sim::Simulation;

fn pd() -> SimParams {
    SimParams {
        integrator: Integrator::Pd,
        map_size: 256,
        ..SimParams::default()
    }
}

/// A 900-particle sheet dropped on a sphere of radius 0.2 m, `frames` frames.
fn sheet_on_sphere(p: &SimParams, frames: usize) -> (Simulation, ExactBody, tryon::mesh::Aabb) {
    let body = uv_sphere(Vec3::new(0.0, 0.5, 0.0), 0.2, 24, 48);
    let maps = bake_cpu(&body, p.epsilon_m, p.map_size).expect("bake");
    let cloth = sheet_cloth(&body.aabb(), 900, p);
    let mut sim = Simulation::new(cloth, maps, p.clone());
    for _ in 0..frames {
        sim.step_frame();
    }
    (sim, ExactBody::new(&body), body.aabb())
}

#[test]
fn sheet_on_sphere_ends_outside_with_small_strain_and_the_scheduled_steps() {
    let p = pd();
    let (sim, exact, bbox) = sheet_on_sphere(&p, 120);
    assert!(!sim.cloth.has_nan());
    let acc = measure(&exact, &bbox, &sim.cloth, p.epsilon_m);
    assert_eq!(acc.penetrating_particles, 0, "inside the sphere: {acc:?}");
    let s = strain(&sim.cloth);
    assert!(s.mean <= 0.04 && s.p99 <= 0.5, "strain {s:?}");
    // the large steps: the first frame takes the placement steps, then (the sheet is never
    // torn) `pd_substeps` a frame, or none once at rest
    let n = p.pd_substeps as u64;
    let most = sim.totals.frames * n + tryon::cloth::pd::PLACEMENT_STEPS as u64 - n;
    assert!(sim.totals.steps <= most, "{} steps", sim.totals.steps);
    assert_eq!(sim.totals.recoveries, 0);
    // it rests on the sphere: some particles in contact, none falling fast
    assert!(sim.cloth.in_contact.iter().any(|&c| c));
    assert!(sim.cloth.max_speed() < 0.5, "{} m/s", sim.cloth.max_speed());
}

#[test]
fn result_does_not_depend_on_the_thread_count() {
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("pool");
        pool.install(|| sheet_on_sphere(&pd(), 30).0.cloth.pos.clone())
    };
    assert_eq!(run(1), run(2));
}

#[test]
fn stiffer_stretch_springs_strain_less() {
    // 2 s simulated on the sphere: the sheet hangs over it, held by its stretch springs
    let soft = SimParams {
        stretch_stiffness_n_per_m: 15.0,
        ..pd()
    };
    let (a, ..) = sheet_on_sphere(&soft, 120);
    let (b, ..) = sheet_on_sphere(&pd(), 120);
    let (sa, sb) = (strain(&a.cloth), strain(&b.cloth));
    assert!(sa.mean > sb.mean, "15 N/m {sa:?} vs 60 N/m {sb:?}");
}

/// Bend springs as stiff as the range allows (100 kN/m, against 60 N/m stretch) go into the
/// system matrix (`pd::bend_in_matrix`); left out of it, they act explicitly inside each
/// iteration and the guard stops the drape (the stress case `bend=100000` did at frame 18).
#[test]
fn the_stiffest_bend_springs_do_not_stop_the_drape() {
    let p = SimParams {
        bend_stiffness_n_per_m: 100_000.0,
        ..pd()
    };
    assert!(tryon::cloth::pd::bend_in_matrix(&p));
    assert!(!tryon::cloth::pd::bend_in_matrix(&pd()));
    let (sim, _, _) = sheet_on_sphere(&p, 40);
    assert!(!sim.cloth.has_nan());
    assert!(
        !sim.totals.stopped,
        "the guard stopped: {:?}",
        sim.totals.last_fault
    );
}
