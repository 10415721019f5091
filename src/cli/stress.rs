//! `tryon stress`: the numerical stability suite (parameter sweeps to every slider's extremes,
//! fast impacts on thin parts, cloth inside the body, degenerate input, scaled avatars, soak).

use std::path::PathBuf;
use tryon::stress::CaseResult;

/// Options of `tryon stress`.
#[derive(Debug, clap::Args)]
pub struct StressArgs {
    /// The CI subset: fewer particles and frames, no 8192 map, a 10,000-step soak (under
    /// three minutes in a release build).
    #[arg(long)]
    quick: bool,
    /// Write the JSON report here (default: print it).
    #[arg(long)]
    report: Option<PathBuf>,
    /// Only the cases whose name contains this.
    #[arg(long, default_value = "")]
    filter: String,
    /// Run only shard K of N (`K/N`, case index modulo N), to share the suite between
    /// processes.
    #[arg(long, default_value = "0/1", value_parser = parse_shard)]
    shard: (usize, usize),
    /// Run every case under this integrator (explicit, xpbd or pd) instead of the default.
    #[arg(long)]
    integrator: Option<tryon::params::Integrator>,
}

fn parse_shard(s: &str) -> Result<(usize, usize), String> {
    let bad = || format!("'{s}': expected K/N with 0 <= K < N");
    let (k, n) = s.split_once('/').ok_or_else(bad)?;
    let (k, n): (usize, usize) = (
        k.trim().parse().map_err(|_| bad())?,
        n.trim().parse().map_err(|_| bad())?,
    );
    if n == 0 || k >= n {
        return Err(bad());
    }
    Ok((k, n))
}

fn row(c: &CaseResult) -> String {
    let w = &c.worst;
    format!(
        "{:<4} {:<40} {:>9.4} {:>8.2} {:>8.2} {:>6} {:>5} {:>5} {:>7.1}  {}",
        if c.passed { "pass" } else { "FAIL" },
        c.name,
        w.energy_growth,
        w.max_penetration_mm,
        w.max_speed_m_per_s,
        w.substeps,
        w.recoveries,
        w.tunnelled,
        c.wall_s,
        c.note
    )
}

/// Runs `tryon stress`; fails when any case fails.
pub fn run(a: StressArgs) -> anyhow::Result<()> {
    let report_out = match &a.report {
        Some(p) => Some(super::output::Outputs::default().plan("--report", p, &[])?),
        None => None,
    };
    eprintln!(
        "{:<4} {:<40} {:>9} {:>8} {:>8} {:>6} {:>5} {:>5} {:>7}  note",
        "", "case", "E growth", "pen mm", "v m/s", "steps", "recov", "tunnl", "wall s"
    );
    let integrator = a
        .integrator
        .unwrap_or(tryon::params::SimParams::default().integrator);
    let r = tryon::stress::run_suite_sharded(a.quick, &a.filter, a.shard, integrator, |c| {
        eprintln!("{}", row(c))
    });
    let json = serde_json::to_string_pretty(&r)?;
    match report_out {
        Some(out) => out.write(json.as_bytes())?,
        None => super::print_stdout(&json)?,
    }
    let w = &r.worst;
    eprintln!(
        "stress ({}, {}): {} of {} cases passed in {:.1} s; worst energy growth {:.4} m g r, penetration {:.2} mm, speed {:.1} m/s, {} substeps/frame, {} guard recoveries (at most {} halvings), {} particles tunnelled in continuous mode",
        if r.quick { "quick" } else { "full" },
        r.integrator.name(),
        r.passed, r.cases, r.wall_s, w.energy_growth, w.max_penetration_mm, w.max_speed_m_per_s,
        w.substeps, w.recoveries, w.max_halvings, w.tunnelled
    );
    if r.failed > 0 {
        let names: Vec<&str> = r
            .results
            .iter()
            .filter(|c| !c.passed)
            .map(|c| c.name.as_str())
            .collect();
        anyhow::bail!(
            "{} of {} stress cases failed: {}",
            r.failed,
            r.cases,
            names.join(", ")
        );
    }
    Ok(())
}
