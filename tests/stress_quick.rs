//! The quick numerical stability suite (`tryon stress --quick`) passes: extreme but valid
//! parameters, a 20 m/s impact and NaN parameters neither blow up nor tunnel.

#[test]
fn quick_stress_suite_passes() {
    let r = tryon::stress::run_suite(true, |_| {});
    for c in &r.results {
        eprintln!(
            "{} {:<30} {:?} {}",
            if c.passed { "pass" } else { "FAIL" },
            c.name,
            c.worst,
            c.note
        );
    }
    assert_eq!(r.cases, r.results.len());
    assert!(r.cases >= 10);
    assert_eq!(
        r.failed,
        0,
        "failed cases: {:?}",
        r.results
            .iter()
            .filter(|c| !c.passed)
            .map(|c| &c.name)
            .collect::<Vec<_>>()
    );
}
