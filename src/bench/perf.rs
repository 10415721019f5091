//! `tryon perf`: throughput of the hot paths (collision, cloth solver, CPU bake, integrators,
//! drape to rest), each optimised path measured side by side with the straightforward one in
//! the same process run, so that ratios hold on a noisy shared machine; and the measurements
//! behind three choices (`self`: self-collision's share of the frame, `layers`: the layered
//! maps' cost, `side`: what a side camera pair would see).
//!
//! Each area lives in its own `perf_*` module and returns [`PerfRow`]s; [`run_perf`] collects
//! them and [`markdown`] prints the table that BENCHMARKS.md quotes.

use serde::Serialize;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// One measured variant of one case.
#[derive(Debug, Clone, Serialize)]
pub struct PerfRow {
    /// Area (`collide`, `cloth`, `bake`, `integrator`, `drape`, `self`, `layers`, `side`).
    pub area: String,
    /// The scene or input (`ours 20k`, `bunny 1024`, ...).
    pub case: String,
    /// Which implementation (`reference`, `optimised`, `exact`, ...).
    pub variant: String,
    /// Worker threads the variant ran with.
    pub threads: usize,
    /// Work items per repetition (particles, particle-substeps, pixels...).
    pub items: u64,
    /// What an item is (`particle`, `particle-substep`, `bake`...).
    pub unit: String,
    /// Median wall time of one repetition, seconds.
    pub median_s: f64,
    /// Repetitions timed.
    pub reps: usize,
    /// Free-form remark (errors, checks, the reference's ratio...).
    pub note: String,
}

impl PerfRow {
    /// Nanoseconds per item (median).
    pub fn ns_per_item(&self) -> f64 {
        self.median_s * 1e9 / self.items.max(1) as f64
    }
    /// Items per second (median).
    pub fn items_per_s(&self) -> f64 {
        self.items as f64 / self.median_s.max(1e-12)
    }
}

/// What `tryon perf` runs.
#[derive(Debug, Clone)]
pub struct PerfConfig {
    /// Shared data folder (bunny, avatars, patterns).
    pub data: PathBuf,
    /// Fewer repetitions and smaller scenes (smoke test).
    pub quick: bool,
    /// Only these areas (empty: all).
    pub only: Vec<String>,
}

/// Median of `reps` timed calls of `f` (seconds), after one untimed warm-up call.
pub fn median_time(reps: usize, mut f: impl FnMut()) -> f64 {
    f();
    let mut t: Vec<f64> = (0..reps.max(1))
        .map(|_| {
            let t0 = Instant::now();
            f();
            t0.elapsed().as_secs_f64()
        })
        .collect();
    t.sort_unstable_by(f64::total_cmp);
    t[t.len() / 2]
}

/// Runs `f` on a rayon pool of exactly `threads` workers.
pub fn with_threads<R: Send>(threads: usize, f: impl FnOnce() -> R + Send) -> anyhow::Result<R> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.max(1))
        .build()?;
    Ok(pool.install(f))
}

/// How an area measures: the rows of every case and variant it runs.
pub type AreaFn = fn(&PerfConfig) -> anyhow::Result<Vec<PerfRow>>;

/// The areas `tryon perf` knows, in run order, each with its measuring function. An area adds
/// itself here with one line.
pub const AREAS: &[(&str, AreaFn)] = &[
    ("collide", super::perf_collide::run),
    ("cloth", super::perf_cloth::run),
    ("bake", super::perf_bake::run),
    ("integrator", super::perf_integrator::run),
    ("drape", super::perf_drape::run),
    ("self", super::perf_self::run),
    ("layers", super::perf_layers::run),
    ("side", super::perf_side::run),
];

/// Runs the selected areas and returns every row.
pub fn run_perf(cfg: &PerfConfig, mut progress: impl FnMut(&str)) -> anyhow::Result<Vec<PerfRow>> {
    let want = |a: &str| cfg.only.is_empty() || cfg.only.iter().any(|o| o == a);
    if let Some(bad) = cfg
        .only
        .iter()
        .find(|o| !AREAS.iter().any(|(a, _)| a == &o.as_str()))
    {
        let known: Vec<&str> = AREAS.iter().map(|(a, _)| *a).collect();
        anyhow::bail!("unknown perf area {bad:?} (known: {})", known.join(", "));
    }
    let mut rows = Vec::new();
    for (area, f) in AREAS {
        if !want(area) {
            continue;
        }
        progress(area);
        rows.extend(f(cfg)?);
    }
    Ok(rows)
}

/// The markdown table of `rows`, with each variant's speed-up over the first row of its case.
pub fn markdown(rows: &[PerfRow]) -> String {
    let mut s = String::from(
        "| area | case | variant | threads | items | median ms | ns/item | items/s | vs first | note |\n|---|---|---|---|---|---|---|---|---|---|\n",
    );
    let mut first: Option<(&str, &str, f64)> = None;
    for r in rows {
        let base = match first {
            Some((a, c, t)) if a == r.area && c == r.case => t,
            _ => {
                first = Some((&r.area, &r.case, r.median_s));
                r.median_s
            }
        };
        s += &format!(
            "| {} | {} | {} | {} | {} | {:.3} | {:.2} | {:.3e} | {:.2}x | {} |\n",
            r.area,
            r.case,
            r.variant,
            r.threads,
            r.items,
            r.median_s * 1e3,
            r.ns_per_item(),
            r.items_per_s(),
            base / r.median_s.max(1e-12),
            r.note
        );
    }
    s
}

/// Writes `perf.json` and `perf.md` into `dir`.
pub fn write(dir: &Path, rows: &[PerfRow]) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir)
        .map_err(|e| anyhow::anyhow!("cannot create {}: {e}", dir.display()))?;
    let j = dir.join("perf.json");
    let json = serde_json::to_string_pretty(rows)?;
    crate::write::write_via_temp(&j, |t| Ok(std::fs::write(t, &json)?))?;
    let m = dir.join("perf.md");
    crate::write::write_via_temp(&m, |t| Ok(std::fs::write(t, markdown(rows))?))?;
    Ok(())
}
