//! `tryon bench [--quick] [--out DIR]`: run time against error of the collision methods
//! (continuous, discrete, exact) on query sets recorded from real drapes; writes
//! `DIR/results.csv`, `DIR/results.md` and PNG plots (see `tryon::bench`).

use std::path::PathBuf;
use tryon::bench::{run_bench, BenchConfig};

/// Options of `tryon bench`.
#[derive(Debug, Clone, clap::Args)]
pub struct BenchArgs {
    /// The quick suite (3 map sizes, short drapes, 2 particle counts; CI).
    #[arg(long)]
    pub quick: bool,
    /// Output folder for results.csv, results.md and the plots.
    #[arg(long, default_value = "bench-out")]
    pub out: PathBuf,
    /// Shared data folder (objects/, avatars/, patterns/); default ../shared/data or $TRYON_DATA.
    #[arg(long)]
    pub data: Option<PathBuf>,
    /// Map sizes to compare, comma separated (default 64..4096, quick 64,256,1024).
    #[arg(long, value_delimiter = ',')]
    pub map_sizes: Option<Vec<u32>>,
    /// Only these scenes, comma separated (bunny, human, ours).
    #[arg(long, value_delimiter = ',')]
    pub scenes: Option<Vec<String>>,
    /// Frames per drape (overrides both the bunny and the garment default).
    #[arg(long)]
    pub frames: Option<u32>,
    /// Record the query sets from the exact drape (neutral to the map size) instead of the
    /// continuous drape at map 1024.
    #[arg(long)]
    pub record_exact: bool,
    /// Particle counts of the scaling curve, comma separated (0 alone: skip it).
    #[arg(long, value_delimiter = ',')]
    pub particle_counts: Option<Vec<usize>>,
    /// No progress bar.
    #[arg(long)]
    pub no_progress: bool,
}

/// Runs `tryon bench`.
pub fn run(a: BenchArgs) -> anyhow::Result<()> {
    let mut cfg = BenchConfig::new(a.quick, a.out);
    if let Some(d) = a.data {
        cfg.data = d;
    }
    if let Some(m) = a.map_sizes {
        for &s in &m {
            let (lo, hi) = tryon::params::MAP_SIZE_RANGE;
            if !(lo..=hi).contains(&s) {
                anyhow::bail!("--map-sizes: {s} is outside {lo}..={hi} pixels");
            }
        }
        if !m.contains(&cfg.main_map_size) {
            cfg.main_map_size = m.iter().copied().max().unwrap_or(cfg.main_map_size);
        }
        cfg.map_sizes = m;
    }
    if let Some(s) = a.scenes {
        use tryon::bench::queries::SCENE_NAMES;
        if let Some(bad) = s.iter().find(|n| !SCENE_NAMES.contains(&n.as_str())) {
            anyhow::bail!(
                "--scenes: unknown scene {bad:?}; the scenes are {}",
                SCENE_NAMES.join(", ")
            );
        }
        cfg.scenes = s;
    }
    if let Some(f) = a.frames {
        cfg.frames_bunny = f.max(1);
        cfg.frames_garment = f.max(1);
    }
    if let Some(n) = a.particle_counts {
        cfg.particle_counts = n.into_iter().filter(|&n| n > 0).collect();
    }
    cfg.record_exact = a.record_exact;
    cfg.progress = !a.no_progress;
    // the output folder checked (created, writable) before the work
    super::output::Outputs::default().plan("--out", &cfg.out.join("results.csv"), &[])?;
    let res = run_bench(&cfg)?;
    eprintln!(
        "tryon: bench finished in {:.1} s: {} rows in {}",
        res.wall_s,
        res.rows.len(),
        cfg.out.join("results.csv").display()
    );
    for n in &res.notes {
        eprintln!("tryon: note: {n}");
    }
    Ok(())
}
