//! Frame-time instrumentation of the viewer, switched on by the `TRYON_TIMING` environment
//! variable: `1` prints each redraw's CPU phases to stderr; `gpu` also waits for the GPU after
//! the scene pass and after the egui pass (a diagnostic: it serialises CPU and GPU, so frames get
//! slower, but it says where the GPU time goes, since lavapipe has no timestamp queries).
//! At exit a summary (median and 95th percentile per phase, frames per second) is printed,
//! separately for redraws while the cloth was moving and while it was idle.
//!
//! Wall times on a shared 2-core machine mostly measure the other processes, so each redraw
//! also records the CPU time every thread group of this process got since the previous redraw
//! and the time it waited for a core (Linux `/proc/self/task/*/schedstat`): lavapipe's
//! rasteriser threads (`llvmpipe-*`: the GPU work), the UI thread, the simulation thread and the rest
//! (rayon workers, the driver's queue thread, X11).

use std::time::{Duration, Instant};

/// Thread groups whose CPU time is accounted separately.
pub const GROUPS: [&str; 4] = ["ui", "llvmpipe", "sim", "other"];

/// Nanoseconds on a CPU and waiting for one, per group of [`GROUPS`].
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct CpuSample {
    /// Run time per group, ns.
    pub run_ns: [u64; 4],
    /// Runqueue wait per group, ns (ready to run, but every core was busy).
    pub wait_ns: [u64; 4],
}

impl CpuSample {
    /// Reads every thread of this process (Linux; all zero elsewhere or when /proc is missing).
    pub fn now() -> CpuSample {
        let mut s = CpuSample::default();
        let me = std::process::id().to_string();
        let Ok(dir) = std::fs::read_dir("/proc/self/task") else {
            return s;
        };
        for e in dir.flatten() {
            let tid = e.file_name().to_string_lossy().to_string();
            let path = e.path();
            let Ok(stat) = std::fs::read_to_string(path.join("schedstat")) else {
                continue;
            };
            let mut it = stat
                .split_whitespace()
                .map(|v| v.parse::<u64>().unwrap_or(0));
            let (run, wait) = (it.next().unwrap_or(0), it.next().unwrap_or(0));
            let comm = std::fs::read_to_string(path.join("comm")).unwrap_or_default();
            let g = if tid == me {
                0
            } else if comm.starts_with("llvmpipe") {
                1
            } else if comm.starts_with("tryon-sim") {
                2
            } else {
                3
            };
            s.run_ns[g] += run;
            s.wait_ns[g] += wait;
        }
        s
    }

    /// `self - earlier` in milliseconds per group (threads that ended make it saturate at 0).
    pub fn since_ms(&self, earlier: &CpuSample) -> ([f64; 4], [f64; 4]) {
        let d = |a: &[u64; 4], b: &[u64; 4]| {
            std::array::from_fn(|i| a[i].saturating_sub(b[i]) as f64 * 1e-6)
        };
        (
            d(&self.run_ns, &earlier.run_ns),
            d(&self.wait_ns, &earlier.wait_ns),
        )
    }
}

/// How much the viewer measures.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TimingMode {
    /// Nothing printed (counters for the stats panel are still kept).
    Off,
    /// CPU phases per redraw and a summary at exit.
    Log,
    /// As `Log`, plus a GPU wait after each pass to time it (slows the frame down).
    Gpu,
}

impl TimingMode {
    /// From `TRYON_TIMING` (`gpu` → [`TimingMode::Gpu`], any other value → [`TimingMode::Log`]).
    pub fn from_env() -> TimingMode {
        match std::env::var("TRYON_TIMING") {
            Ok(v) if v.eq_ignore_ascii_case("gpu") => TimingMode::Gpu,
            Ok(_) => TimingMode::Log,
            Err(_) => TimingMode::Off,
        }
    }
}

/// One redraw's phases, milliseconds of wall time.
#[derive(Debug, Clone, Copy, Default)]
pub struct FrameRecord {
    /// Since the previous redraw started (the frame period).
    pub interval_ms: f64,
    /// Taking the newest snapshot from the worker.
    pub poll_ms: f64,
    /// Building the egui panels (CPU).
    pub ui_ms: f64,
    /// Uploading changed cloth/avatar data and recording the scene passes (CPU).
    pub record_ms: f64,
    /// egui tessellation and texture updates (CPU).
    pub tess_ms: f64,
    /// Waiting for the next swapchain image.
    pub acquire_ms: f64,
    /// GPU time of the scene passes: CPU milliseconds lavapipe's rasteriser threads spent on
    /// them (only in [`TimingMode::Gpu`], else 0).
    pub gpu_scene_ms: f64,
    /// GPU time of the egui pass, likewise (only in [`TimingMode::Gpu`], else 0).
    pub gpu_egui_ms: f64,
    /// `queue.present` (on lavapipe this includes the copy to the X server).
    pub present_ms: f64,
    /// Whole redraw.
    pub total_ms: f64,
    /// Scene passes drawn this redraw (0 when the lane textures were current).
    pub scene_passes: u32,
    /// CPU milliseconds each thread group of [`GROUPS`] ran since the previous redraw started.
    pub cpu_ms: [f64; 4],
    /// Milliseconds each group waited for a core since the previous redraw started.
    pub wait_ms: [f64; 4],
    /// The cloth was being simulated (playing and not at rest) at this redraw.
    pub draping: bool,
}

/// Reads one phase of a record.
type Field = fn(&FrameRecord) -> f64;

/// Redraw records of one run and the counters shown in the stats panel.
#[derive(Debug)]
pub struct FrameTimes {
    /// What is printed.
    pub mode: TimingMode,
    records: Vec<FrameRecord>,
    last_start: Option<Instant>,
    last_cpu: Option<CpuSample>,
    /// Redraws so far.
    pub redraws: u64,
    /// Scene passes drawn so far (one per lane whose picture changed).
    pub scene_passes: u64,
    /// Cloth uploads (positions, normals) so far: one per lane and new snapshot.
    pub cloth_uploads: u64,
    /// Avatar uploads so far.
    pub avatar_uploads: u64,
    /// Wall time of the last redraw's render phases, ms: uploads, recording, waiting for the
    /// swapchain image and `present` (which waits for the rasteriser), so on a software
    /// adapter it is the real cost of drawing a frame.
    pub last_render_ms: f64,
}

impl FrameTimes {
    /// An empty log in `mode`.
    pub fn new(mode: TimingMode) -> FrameTimes {
        FrameTimes {
            mode,
            records: Vec::new(),
            last_start: None,
            last_cpu: None,
            redraws: 0,
            scene_passes: 0,
            cloth_uploads: 0,
            avatar_uploads: 0,
            last_render_ms: 0.0,
        }
    }

    /// Gives the newest simulated frame in `history` the render time of the last redraw. A
    /// sample arrives before the redraw that shows it has rendered, so without this the stats
    /// panel would show the new sample's empty render time (0.00 ms) on every frame while
    /// draping.
    pub fn stamp_render(
        &self,
        history: &mut std::collections::VecDeque<super::model::FrameSample>,
    ) {
        if let Some(s) = history.back_mut() {
            s.render_ms = self.last_render_ms;
        }
    }

    /// A redraw starts now; returns the time since the previous one (None for the first) and,
    /// when logging, the CPU and wait milliseconds per thread group since then.
    pub fn start(&mut self, now: Instant) -> (Option<Duration>, [f64; 4], [f64; 4]) {
        let d = self.last_start.map(|t| now - t);
        self.last_start = Some(now);
        self.redraws += 1;
        let (mut cpu, mut wait) = ([0.0; 4], [0.0; 4]);
        if self.mode != TimingMode::Off {
            let c = CpuSample::now();
            if let Some(prev) = &self.last_cpu {
                (cpu, wait) = c.since_ms(prev);
            }
            self.last_cpu = Some(c);
        }
        (d, cpu, wait)
    }

    /// Stores one finished redraw (and prints it in the logging modes).
    pub fn push(&mut self, r: FrameRecord) {
        self.scene_passes += r.scene_passes as u64;
        if self.mode == TimingMode::Off {
            return;
        }
        eprintln!(
            "tryon: redraw: interval {:.1} ms | poll {:.1} ui {:.1} record {:.1} tess {:.1} \
             acquire {:.1} gpu-scene {:.1} gpu-egui {:.1} present {:.1} | total {:.1} ms, \
             {} scene pass(es){} | cpu ms ui/llvmpipe/sim/other {:.1}/{:.1}/{:.1}/{:.1}, \
             waited {:.1}/{:.1}/{:.1}/{:.1}",
            r.interval_ms,
            r.poll_ms,
            r.ui_ms,
            r.record_ms,
            r.tess_ms,
            r.acquire_ms,
            r.gpu_scene_ms,
            r.gpu_egui_ms,
            r.present_ms,
            r.total_ms,
            r.scene_passes,
            if r.draping { ", draping" } else { "" },
            r.cpu_ms[0],
            r.cpu_ms[1],
            r.cpu_ms[2],
            r.cpu_ms[3],
            r.wait_ms[0],
            r.wait_ms[1],
            r.wait_ms[2],
            r.wait_ms[3],
        );
        self.records.push(r);
    }

    /// Median and 95th percentile of every phase, for the redraws while draping and the rest;
    /// the first `skip` redraws (start-up: shader compilation, first uploads) are left out.
    pub fn summary(&self, skip: usize) -> String {
        let mut out = String::new();
        for (label, draping) in [("draping", true), ("idle/other", false)] {
            let rs: Vec<&FrameRecord> = self
                .records
                .iter()
                .skip(skip)
                .filter(|r| r.draping == draping)
                .collect();
            if rs.is_empty() {
                continue;
            }
            let col = |f: fn(&FrameRecord) -> f64| -> (f64, f64) {
                let mut v: Vec<f64> = rs.iter().map(|r| f(r)).collect();
                v.sort_by(|a, b| a.total_cmp(b));
                (percentile(&v, 0.5), percentile(&v, 0.95))
            };
            let (im, ip) = col(|r| r.interval_ms);
            out.push_str(&format!(
                "tryon: timing summary ({label}, {} redraws, {:.1} fps by median interval): \
                 median/p95 ms: interval {im:.1}/{ip:.1}",
                rs.len(),
                if im > 0.0 { 1000.0 / im } else { 0.0 }
            ));
            let phases: [(&str, Field); 10] = [
                ("total", |r| r.total_ms),
                ("poll", |r| r.poll_ms),
                ("ui", |r| r.ui_ms),
                ("record", |r| r.record_ms),
                ("tess", |r| r.tess_ms),
                ("acquire", |r| r.acquire_ms),
                ("gpu-scene", |r| r.gpu_scene_ms),
                ("gpu-egui", |r| r.gpu_egui_ms),
                ("present", |r| r.present_ms),
                ("scene-passes", |r| r.scene_passes as f64),
            ];
            for (name, f) in phases {
                let (m, p) = col(f);
                out.push_str(&format!(", {name} {m:.1}/{p:.1}"));
            }
            // CPU per redraw: means (they add up), from the per-interval accounting
            let n = rs.len() as f64;
            let span_ms: f64 = rs.iter().map(|r| r.interval_ms).sum();
            out.push_str(&format!(
                "\ntryon:   CPU per redraw (mean ms; {:.2} cores busy of this process):",
                rs.iter().map(|r| r.cpu_ms.iter().sum::<f64>()).sum::<f64>() / span_ms.max(1e-9)
            ));
            for (g, name) in GROUPS.iter().enumerate() {
                let run: f64 = rs.iter().map(|r| r.cpu_ms[g]).sum::<f64>() / n;
                let wait: f64 = rs.iter().map(|r| r.wait_ms[g]).sum::<f64>() / n;
                out.push_str(&format!(" {name} {run:.1} (+{wait:.1} waiting for a core)"));
            }
            out.push('\n');
        }
        out.push_str(&format!(
            "tryon: counters: {} redraws, {} scene passes, {} cloth uploads, {} avatar uploads\n",
            self.redraws, self.scene_passes, self.cloth_uploads, self.avatar_uploads
        ));
        out
    }
}

/// The `q` quantile (0..1, nearest rank) of sorted `v`; 0 for an empty slice.
pub fn percentile(v: &[f64], q: f64) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    let i = ((q * v.len() as f64).ceil() as usize).clamp(1, v.len()) - 1;
    v[i]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_by_nearest_rank() {
        let v: Vec<f64> = (1..=100).map(f64::from).collect();
        assert_eq!(percentile(&v, 0.5), 50.0);
        assert_eq!(percentile(&v, 0.95), 95.0);
        assert_eq!(percentile(&v, 1.0), 100.0);
        assert_eq!(percentile(&[7.0], 0.95), 7.0);
        assert_eq!(percentile(&[], 0.5), 0.0);
    }

    #[test]
    fn a_new_sample_shows_the_last_render_time_not_zero() {
        let mut t = FrameTimes::new(TimingMode::Off);
        let mut history = std::collections::VecDeque::new();
        history.push_back(super::super::model::FrameSample::default());
        t.last_render_ms = 42.5;
        t.stamp_render(&mut history);
        assert_eq!(history.back().map(|s| s.render_ms), Some(42.5));
    }

    #[test]
    fn summary_splits_draping_from_idle_and_counts_passes() {
        let mut t = FrameTimes::new(TimingMode::Log);
        for i in 0..10 {
            t.push(FrameRecord {
                interval_ms: 16.0 + i as f64,
                total_ms: 5.0,
                scene_passes: 1,
                draping: i < 6,
                ..Default::default()
            });
        }
        let s = t.summary(0);
        assert!(s.contains("draping, 6 redraws"), "{s}");
        assert!(s.contains("idle/other, 4 redraws"), "{s}");
        assert!(s.contains("10 scene passes"), "{s}");
    }
}
