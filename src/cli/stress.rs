//! `tryon stress`: the numerical stability suite (extreme parameters, fast impacts, bad input).

use std::path::PathBuf;

/// Options of `tryon stress`.
#[derive(Debug, clap::Args)]
pub struct StressArgs {
    /// Fewer particles and frames (about a minute in a debug build).
    #[arg(long)]
    quick: bool,
    /// Write the JSON report here (default: print it).
    #[arg(long)]
    report: Option<PathBuf>,
}

/// Runs `tryon stress`; fails when any case fails.
pub fn run(a: StressArgs) -> anyhow::Result<()> {
    let r = tryon::stress::run_suite(a.quick, |name| eprintln!("stress: {name}"));
    let json = serde_json::to_string_pretty(&r)?;
    match &a.report {
        Some(p) => std::fs::write(p, &json)
            .map_err(|e| anyhow::anyhow!("cannot write {}: {e}", p.display()))?,
        None => super::print_stdout(&json)?,
    }
    for c in &r.results {
        eprintln!(
            "{} {:<30} energy growth {:>8.4}  max penetration {:>6.2} mm  {}",
            if c.passed { "pass" } else { "FAIL" },
            c.name,
            c.worst.energy_growth,
            c.worst.max_penetration_mm,
            c.note
        );
    }
    if r.failed > 0 {
        anyhow::bail!("{} of {} stress cases failed", r.failed, r.cases);
    }
    Ok(())
}
