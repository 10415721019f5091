//! `tryon perf [--quick] [--only AREA,...] [--out DIR]`: throughput of the hot paths, each
//! optimised path side by side with its straightforward version in one run (see
//! `tryon::bench::perf`); prints the markdown table and writes `DIR/perf.json`, `DIR/perf.md`.

use std::path::PathBuf;
use tryon::bench::perf::{markdown, run_perf, write, PerfConfig};

/// Options of `tryon perf`.
#[derive(Debug, Clone, clap::Args)]
pub struct PerfArgs {
    /// Fewer repetitions and smaller scenes (a smoke test; figures are not meaningful).
    #[arg(long)]
    pub quick: bool,
    /// Only these areas, comma separated (see `tryon::bench::perf::AREAS`).
    #[arg(long, value_delimiter = ',')]
    pub only: Vec<String>,
    /// Output folder for perf.json and perf.md.
    #[arg(long, default_value = "perf-out")]
    pub out: PathBuf,
    /// Shared data folder (objects/, avatars/, patterns/); default ../shared/data or $TRYON_DATA.
    #[arg(long)]
    pub data: Option<PathBuf>,
}

/// Runs `tryon perf`.
pub fn run(a: PerfArgs) -> anyhow::Result<()> {
    // the output folder checked (created, writable) before the work
    super::output::Outputs::default().plan("--out", &a.out.join("perf.json"), &[])?;
    let cfg = PerfConfig {
        data: a
            .data
            .unwrap_or_else(tryon::bench::queries::default_data_dir),
        quick: a.quick,
        only: a.only,
    };
    let rows = run_perf(&cfg, |area| eprintln!("perf: {area}"))?;
    write(&a.out, &rows)?;
    super::print_stdout(&markdown(&rows))?;
    eprintln!("perf: wrote {}", a.out.join("perf.md").display());
    Ok(())
}
