//! The quick numerical stability suite (`tryon stress --quick`): parameters at their slider
//! and range extremes, 20 m/s impacts on thin parts (continuous mode must not tunnel), cloth
//! starting inside the body and degenerate input neither blow up, panic nor penetrate.
//!
//! CI runs this in a debug build (opt-level 1), several times slower than release, so the
//! test runs the cases whose names match `STRESS_SUBSET` below (the cheap ones and every
//! tunnelling, inside and degenerate case); the whole quick suite is `tryon stress --quick`
//! (release, also in CI).

use tryon::params::Integrator;
use tryon::stress::{case_names, run_suite_filtered, run_suite_sharded};

/// Name fragments of the cases the debug-build test runs.
const STRESS_SUBSET: &[&str] = &[
    "impact_",
    "starts_inside",
    "degenerate_",
    "zero_area_pattern",
    "nan_parameters",
    "gravity=-100",
    "stretch=0",
    "friction=0",
    "restitution=1",
    "map_size=16",
    "avatar_100m",
];

#[test]
fn quick_stress_subset_passes() {
    let names = case_names(true);
    assert!(names.len() >= 60, "{} cases", names.len());
    let mut ran = 0;
    for frag in STRESS_SUBSET {
        let r = run_suite_filtered(true, frag, |c| {
            eprintln!(
                "{} {:<40} {:?} {}",
                if c.passed { "pass" } else { "FAIL" },
                c.name,
                c.worst,
                c.note
            )
        });
        assert!(r.cases > 0, "no case matches {frag}");
        ran += r.cases;
        assert_eq!(
            r.failed,
            0,
            "failed: {:?}",
            r.results
                .iter()
                .filter(|c| !c.passed)
                .map(|c| format!("{}: {}", c.name, c.note))
                .collect::<Vec<_>>()
        );
        // continuous mode never tunnels; discrete mode's tunnelling is only reported
        for c in &r.results {
            if c.name.contains("continuous") {
                assert_eq!(c.worst.tunnelled, 0, "{}", c.name);
            }
        }
    }
    assert!(ran >= 20, "{ran} cases");
}

#[test]
fn discrete_mode_tunnels_through_the_thin_plate_where_continuous_does_not() {
    // the reason the thin-plate case exists: with ε = 1 mm the offset plate is 4 mm thick and
    // a 20 m/s step is ~1 cm, so a method without a swept test must lose particles
    let r = run_suite_filtered(true, "impact_plate_edge_on_eps1mm", |_| {});
    assert_eq!(r.cases, 2);
    let by = |m: &str| {
        r.results
            .iter()
            .find(|c| c.name.ends_with(m))
            .map(|c| c.worst.tunnelled)
            .expect("case")
    };
    assert!(by("discrete") > 0);
    assert_eq!(by("continuous"), 0);
}

/// Runs the one case whose name contains `frag` (the quick or full suite's) under Projective
/// Dynamics and asserts it passes.
fn assert_passes_under_pd(quick: bool, frag: &str) {
    let r = run_suite_sharded(quick, frag, (0, 1), Integrator::Pd, |_| {});
    assert_eq!(r.cases, 1, "{frag}");
    assert_eq!(r.integrator, Integrator::Pd);
    let c = &r.results[0];
    assert!(c.passed, "{}: {}", c.name, c.note);
}

#[test]
fn projective_dynamics_passes_the_long_frame_and_inside_start_cases() {
    // under PD a 0.1 s frame at two steps stored 0.63 m g r of elastic energy in springs its
    // three iterations left under-resolved; the stiffness bound gives it more steps. Cloth that
    // starts inside is judged from 10 frames after PD's placement phase (its switch to large
    // steps moves the energy held in the springs the sphere keeps torn)
    for frag in ["frame_dt_s=0.1", "starts_inside"] {
        assert_passes_under_pd(true, frag);
    }
}

#[test]
fn projective_dynamics_passes_the_stiffest_bend_and_the_discrete_fingers_impact() {
    // the full suite's cases: the early exit at an absolute 0.1 mm ended the iterations of the
    // stiffness bound's short steps after the first (bend=100000 grew by 0.19; the tolerance now
    // follows the step), and in the non-continuous mode PD's 1 ms placement steps carried the
    // 20 m/s sheet 2 cm a step through the fingers (382 against 340 allowed; the travel bound
    // now keeps each step within ε)
    for frag in ["bend=100000", "impact_fingers_20m_s_discrete"] {
        assert_passes_under_pd(false, frag);
    }
}
