//! Smoke test of `tryon bench --quick`: runs the quick suite into a temporary folder and checks
//! that results.csv has the contract's columns, sane rows for every method, and that
//! results.md and the plots exist. No timing assertions. Skips when `../shared/data` is absent.

#[path = "../src/cli/bench.rs"]
#[allow(dead_code)]
mod bench_cli;
// bench.rs checks its output folder with the CLI's output rule (`super::output`)
#[path = "../src/cli/output.rs"]
#[allow(dead_code)]
mod output;

use clap::Parser;
use std::path::Path;

#[derive(Debug, Parser)]
struct Cli {
    #[command(flatten)]
    bench: bench_cli::BenchArgs,
}

const REQUIRED: [&str; 11] = [
    "method",
    "scene",
    "map_size",
    "particles",
    "ns_per_particle",
    "ms_per_step",
    "contact_err_mean_mm",
    "contact_err_p95_mm",
    "normal_err_mean_deg",
    "missed_rate",
    "false_rate",
];

#[test]
fn quick_bench_writes_sane_csv_markdown_and_plots() {
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data");
    if !data.join("objects/stanford-bunny.obj").is_file() {
        eprintln!("skipping: ../shared/data not found");
        return;
    }
    let out = std::env::temp_dir().join(format!("tryon-bench-smoke-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let out_s = out.to_string_lossy().into_owned();
    let cli = Cli::try_parse_from(["bench", "--quick", "--no-progress", "--out", &out_s])
        .expect("arguments parse");
    bench_cli::run(cli.bench).expect("quick bench runs");

    let csv = std::fs::read_to_string(out.join("results.csv")).expect("results.csv");
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    for c in REQUIRED {
        assert!(header.contains(&c), "missing column {c}");
    }
    let col = |name: &str| header.iter().position(|h| *h == name).expect("column");
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert!(!rows.is_empty());
    for r in &rows {
        assert_eq!(r.len(), header.len(), "row width: {r:?}");
        assert!(
            ["continuous", "discrete", "exact", "layered"].contains(&r[col("method")]),
            "{r:?}"
        );
        let particles: usize = r[col("particles")].parse().expect("particles");
        assert!(particles > 0);
        let ns: f64 = r[col("ns_per_particle")].parse().expect("ns_per_particle");
        let ms: f64 = r[col("ms_per_step")].parse().expect("ms_per_step");
        assert!(
            ns.is_finite() && ns > 0.0 && ms.is_finite() && ms > 0.0,
            "{r:?}"
        );
        for c in ["missed_rate", "false_rate"] {
            let v = r[col(c)];
            if !v.is_empty() {
                let x: f64 = v.parse().expect("rate");
                assert!((0.0..=1.0).contains(&x), "{c} = {x}");
            }
        }
        for c in [
            "contact_err_mean_mm",
            "contact_err_p95_mm",
            "normal_err_mean_deg",
        ] {
            let v = r[col(c)];
            if !v.is_empty() {
                let x: f64 = v.parse().expect("error");
                assert!(x.is_finite() && x >= 0.0, "{c} = {x}");
            }
        }
    }
    for m in ["continuous", "discrete", "exact", "layered"] {
        assert!(rows.iter().any(|r| r[col("method")] == m), "no {m} row");
    }
    // the bunny scene at 1024 answers queries with measured errors
    let cont = rows
        .iter()
        .find(|r| {
            r[col("scene")] == "bunny"
                && r[col("method")] == "continuous"
                && r[col("map_size")] == "1024"
        })
        .expect("bunny continuous 1024 row");
    assert!(
        !cont[col("contact_err_p95_mm")].is_empty(),
        "no collisions recorded on the bunny"
    );
    let md = std::fs::read_to_string(out.join("results.md")).expect("results.md");
    assert!(md.contains("Table 1") && md.contains("Table 2"));
    for p in [
        "pareto.png",
        "error_vs_map_size.png",
        "normal_vs_map_size.png",
        "time_vs_particles.png",
    ] {
        let bytes = std::fs::read(out.join(p)).expect("plot");
        assert!(bytes.starts_with(b"\x89PNG"), "{p} is a PNG");
    }
    if std::env::var_os("TRYON_BENCH_KEEP").is_none() {
        let _ = std::fs::remove_dir_all(&out);
    } else {
        eprintln!("kept {}", out.display());
    }
}

/// The full suite (minutes in release): `cargo test --release --no-default-features --test
/// bench_smoke -- --ignored full_bench`, output in `$TRYON_BENCH_OUT` (default `bench-out/`).
/// Equivalent to `tryon bench --out bench-out` once the subcommand is wired.
#[test]
#[ignore]
fn full_bench() {
    let out = std::env::var("TRYON_BENCH_OUT")
        .unwrap_or_else(|_| format!("{}/bench-out", env!("CARGO_MANIFEST_DIR")));
    let mut args = vec!["bench".to_string(), "--out".into(), out];
    if let Ok(extra) = std::env::var("TRYON_BENCH_ARGS") {
        args.extend(extra.split_whitespace().map(String::from));
    }
    let cli = Cli::try_parse_from(args).expect("arguments parse");
    bench_cli::run(cli.bench).expect("full bench runs");
}
