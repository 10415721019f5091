//! The benchmark itself: per scene, record a query set from a continuous drape, answer it with
//! the exact reference, then with each image-space method at each map size; time collision +
//! response per step; drape once with each method for the residual penetration; time the
//! methods against the particle count. Writes `results.csv`, `results.md` and the plots.
//!
//! Definitions (also printed in `results.md`):
//! - **exact hit**: `P` inside the ε-offset body (winding number) or `P' → P` entering it;
//! - **missed**: exact hit, method says Outside; `missed_rate` = missed / exact hits;
//! - **false**: no exact hit, method says Inside; `false_rate` = false / exact non-hits among
//!   the near queries (`P` or `P'` inside the offset body's box);
//! - **blind spot**: the exact contact point is seen by neither camera (a ray from it along +z
//!   and along −z both hit the offset surface); `missed_visible_rate` counts only hits outside it;
//! - **contact error**: distance between the method's and the exact contact point over queries
//!   both call hits (mm, and in pixels of that map size); **normal error**: angle between them.

use super::exact_ref::ExactRef;
use super::queries::{self, BenchScene, DrapeCollider, QuerySet, Snapshot};
use super::{Collider, Method};
use crate::bake::bake_cpu;
use crate::collide::{BodyMaps, Contact, Detection};
use crate::mesh::exact::ExactBody;
use crate::params::{Integrator, SimParams};
use glam::Vec3;
use indicatif::{ProgressBar, ProgressStyle};
use std::fmt::Write as _;
use std::path::PathBuf;
use std::time::Instant;

/// What to run.
#[derive(Debug, Clone)]
pub struct BenchConfig {
    /// The quick suite (CI): fewer map sizes, frames, snapshots and particle counts.
    pub quick: bool,
    /// Output folder.
    pub out: PathBuf,
    /// Shared data folder (`objects/`, `avatars/`, `patterns/`).
    pub data: PathBuf,
    /// Show a progress bar on stderr.
    pub progress: bool,
    /// Map sizes to compare (powers of two).
    pub map_sizes: Vec<u32>,
    /// Map size of the timing, scaling and residual-penetration runs.
    pub main_map_size: u32,
    /// Frames per drape, per scene name (`bunny`, others).
    pub frames_bunny: u32,
    /// Frames per drape of the garment scenes.
    pub frames_garment: u32,
    /// Snapshots (integration steps) recorded per scene.
    pub snapshots: usize,
    /// Particle counts of the scaling curve.
    pub particle_counts: Vec<usize>,
    /// Largest particle count the exact reference is timed at.
    pub exact_max_particles: usize,
    /// Only these scenes (empty: all).
    pub scenes: Vec<String>,
    /// Record the query sets from the exact drape instead of the continuous one at
    /// `main_map_size` (neutral to the map size: a continuous-recorded set has its particles
    /// resting on the `main_map_size` staircase, which flatters that size).
    pub record_exact: bool,
}

impl BenchConfig {
    /// The full suite, or the quick one.
    pub fn new(quick: bool, out: PathBuf) -> BenchConfig {
        if quick {
            BenchConfig {
                quick,
                out,
                data: queries::default_data_dir(),
                progress: true,
                map_sizes: vec![64, 256, 1024],
                main_map_size: 1024,
                frames_bunny: 14,
                frames_garment: 3,
                snapshots: 4,
                particle_counts: vec![1_000, 20_000],
                exact_max_particles: 20_000,
                scenes: Vec::new(),
                record_exact: false,
            }
        } else {
            BenchConfig {
                quick,
                out,
                data: queries::default_data_dir(),
                progress: true,
                map_sizes: vec![64, 128, 256, 512, 1024, 2048, 4096],
                main_map_size: 1024,
                frames_bunny: 150,
                frames_garment: 90,
                snapshots: 40,
                particle_counts: vec![
                    1_000, 1_851, 2_400, 10_000, 20_000, 100_000, 300_000, 1_000_000,
                ],
                exact_max_particles: 1_000_000,
                scenes: Vec::new(),
                record_exact: false,
            }
        }
    }
}

/// One CSV row. `None` fields are written empty.
#[derive(Debug, Clone, Default)]
pub struct Row {
    /// `scene` (error and timing on a recorded query set) or `scaling` (timing only).
    pub suite: &'static str,
    /// `continuous`, `discrete` or `exact`.
    pub method: &'static str,
    /// Scene name.
    pub scene: String,
    /// Map side in pixels (0 for the exact reference).
    pub map_size: u32,
    /// Particles per step.
    pub particles: usize,
    /// Collision + response, nanoseconds per particle.
    pub ns_per_particle: f64,
    /// Collision + response, milliseconds per step.
    pub ms_per_step: f64,
    /// Near queries evaluated.
    pub queries: usize,
    /// Exact hits among them.
    pub exact_hits: usize,
    /// Contact point error, mean, mm.
    pub contact_err_mean_mm: Option<f64>,
    /// Contact point error, 95th percentile, mm.
    pub contact_err_p95_mm: Option<f64>,
    /// Contact point error, max, mm.
    pub contact_err_max_mm: Option<f64>,
    /// Contact point error, mean, pixels.
    pub contact_err_mean_px: Option<f64>,
    /// Contact point error, 95th percentile, pixels.
    pub contact_err_p95_px: Option<f64>,
    /// Distance of the method's contact point from the exact offset surface, p95, mm.
    pub surface_dist_p95_mm: Option<f64>,
    /// Normal angle error, mean, degrees.
    pub normal_err_mean_deg: Option<f64>,
    /// Normal angle error, 95th percentile, degrees.
    pub normal_err_p95_deg: Option<f64>,
    /// Missed / exact hits.
    pub missed_rate: Option<f64>,
    /// False / exact non-hits.
    pub false_rate: Option<f64>,
    /// Missed outside the blind spot / exact hits outside the blind spot.
    pub missed_visible_rate: Option<f64>,
    /// Exact hits in the blind spot / exact hits.
    pub blind_hit_rate: Option<f64>,
    /// Missed in the blind spot / exact hits in the blind spot.
    pub blind_missed_rate: Option<f64>,
    /// Exact hits whose `P` is outside (tunnelling through in one step) / exact hits.
    pub tunnel_rate: Option<f64>,
    /// Contacts resolved by the nearest-surface fallback / method hits.
    pub degenerate_rate: Option<f64>,
    /// Exact hits whose `P'` was already inside the offset body (a resting, not a swept,
    /// contact: the particle sits within quantisation of the surface) / exact hits.
    pub resting_hit_rate: Option<f64>,
    /// Contact point error p95 over swept exact hits only (`P'` outside), mm.
    pub contact_err_p95_swept_mm: Option<f64>,
    /// Depth of `P` below the exact offset surface for missed hits, p95, mm.
    pub miss_depth_p95_mm: Option<f64>,
    /// Same, max, mm.
    pub miss_depth_max_mm: Option<f64>,
    /// Missed outside the blind spot **and deeper than one pixel** / exact hits outside the
    /// blind spot (misses shallower than a pixel are depth quantisation of the maps).
    pub missed_beyond_px_rate: Option<f64>,
    /// Missed in the blind spot and deeper than one pixel / exact hits in the blind spot.
    pub missed_beyond_px_blind_rate: Option<f64>,
    /// Distance of `P` outside the exact offset surface for false hits, p95, mm.
    pub false_dist_p95_mm: Option<f64>,
    /// CPU bake time of the maps, ms.
    pub bake_ms: Option<f64>,
    /// Collision + response ms/step measured inside the drape of this method.
    pub drape_collision_ms_per_step: Option<f64>,
    /// Cloth solver ms/step in that drape.
    pub drape_cloth_ms_per_step: Option<f64>,
    /// Particles inside the (un-offset) body at the end of that drape.
    pub resid_penetrating: Option<usize>,
    /// Deepest penetration at the end of that drape, mm.
    pub resid_max_pen_mm: Option<f64>,
    /// Std of the contact distance to the body at the end of that drape, mm (smoothness).
    pub contact_dist_std_mm: Option<f64>,
}

/// The CSV header (the contract's columns first).
pub const CSV_HEADER: &str = "method,scene,map_size,particles,ns_per_particle,ms_per_step,contact_err_mean_mm,contact_err_p95_mm,normal_err_mean_deg,missed_rate,false_rate,suite,queries,exact_hits,contact_err_max_mm,contact_err_mean_px,contact_err_p95_px,surface_dist_p95_mm,normal_err_p95_deg,missed_visible_rate,blind_hit_rate,blind_missed_rate,tunnel_rate,degenerate_rate,resting_hit_rate,contact_err_p95_swept_mm,miss_depth_p95_mm,miss_depth_max_mm,missed_beyond_px_rate,false_dist_p95_mm,bake_ms,drape_collision_ms_per_step,drape_cloth_ms_per_step,resid_penetrating,resid_max_pen_mm,contact_dist_std_mm,missed_beyond_px_blind_rate";

fn f(v: Option<f64>) -> String {
    match v {
        Some(x) if x.is_finite() => format!("{x:.6}"),
        _ => String::new(),
    }
}

impl Row {
    /// The row as CSV, in [`CSV_HEADER`] order.
    pub fn csv(&self) -> String {
        [
            self.method.to_string(),
            self.scene.clone(),
            self.map_size.to_string(),
            self.particles.to_string(),
            format!("{:.3}", self.ns_per_particle),
            format!("{:.6}", self.ms_per_step),
            f(self.contact_err_mean_mm),
            f(self.contact_err_p95_mm),
            f(self.normal_err_mean_deg),
            f(self.missed_rate),
            f(self.false_rate),
            self.suite.to_string(),
            self.queries.to_string(),
            self.exact_hits.to_string(),
            f(self.contact_err_max_mm),
            f(self.contact_err_mean_px),
            f(self.contact_err_p95_px),
            f(self.surface_dist_p95_mm),
            f(self.normal_err_p95_deg),
            f(self.missed_visible_rate),
            f(self.blind_hit_rate),
            f(self.blind_missed_rate),
            f(self.tunnel_rate),
            f(self.degenerate_rate),
            f(self.resting_hit_rate),
            f(self.contact_err_p95_swept_mm),
            f(self.miss_depth_p95_mm),
            f(self.miss_depth_max_mm),
            f(self.missed_beyond_px_rate),
            f(self.false_dist_p95_mm),
            f(self.bake_ms),
            f(self.drape_collision_ms_per_step),
            f(self.drape_cloth_ms_per_step),
            self.resid_penetrating
                .map(|v| v.to_string())
                .unwrap_or_default(),
            f(self.resid_max_pen_mm),
            f(self.contact_dist_std_mm),
            f(self.missed_beyond_px_blind_rate),
        ]
        .join(",")
    }
}

/// Facts about one scene, for the tables.
#[derive(Debug, Clone, Default)]
pub struct SceneInfo {
    /// Scene name.
    pub name: String,
    /// Avatar + garment.
    pub label: String,
    /// Cloth particles.
    pub particles: usize,
    /// Body vertices.
    pub body_verts: usize,
    /// Body triangles.
    pub body_faces: usize,
    /// Integration step, seconds.
    pub dt_s: f32,
    /// Steps per frame.
    pub substeps: u32,
    /// Frames draped.
    pub frames: u32,
    /// Recorded near queries.
    pub queries: usize,
    /// The paper's row.
    pub paper: Option<queries::PaperRow>,
}

/// Everything a run produced.
#[derive(Debug, Clone, Default)]
pub struct BenchResults {
    /// All CSV rows.
    pub rows: Vec<Row>,
    /// Scene facts.
    pub scenes: Vec<SceneInfo>,
    /// Notes (skipped scenes, fallbacks).
    pub notes: Vec<String>,
    /// Wall time of the whole run, seconds.
    pub wall_s: f64,
}

/// The exact answer to one query.
#[derive(Debug, Clone, Copy)]
struct ExactAnswer {
    contact: Option<Contact>,
    /// `P` itself is inside (false: a tunnelling step).
    p_inside: bool,
    /// The contact point is seen by neither camera.
    blind: bool,
    /// Distance of `P` to the offset surface when `P` is inside, metres (else 0).
    depth_m: f32,
}

/// Percentile (nearest rank) of unsorted values.
fn percentile(v: &mut [f64], q: f64) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(|a, b| a.total_cmp(b));
    let k = ((q * v.len() as f64).ceil() as usize).clamp(1, v.len()) - 1;
    Some(v[k])
}

fn mean(v: &[f64]) -> Option<f64> {
    (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
}

fn ratio(a: usize, b: usize) -> Option<f64> {
    (b > 0).then(|| a as f64 / b as f64)
}

/// Times one step of collision + response on `snap` (fresh copies each repetition); ms.
fn time_step(col: &Collider<'_>, p: &SimParams, snap: &Snapshot, min_ms: f64) -> f64 {
    let mut total = 0.0;
    let mut reps = 0u32;
    let mut in_contact = vec![false; snap.pos.len()];
    // one untimed warm-up pass (page faults, caches)
    {
        let (mut pos, mut vel) = (snap.pos.clone(), snap.vel.clone());
        let s = col.collide(
            p,
            &snap.prev,
            &mut pos,
            &mut vel,
            &snap.pinned,
            &mut in_contact,
        );
        std::hint::black_box(s);
    }
    while reps == 0 || (total < min_ms && reps < 1000) {
        let mut pos = snap.pos.clone();
        let mut vel = snap.vel.clone();
        let t = Instant::now();
        let s = col.collide(
            p,
            &snap.prev,
            &mut pos,
            &mut vel,
            &snap.pinned,
            &mut in_contact,
        );
        total += t.elapsed().as_secs_f64() * 1e3;
        std::hint::black_box((s, &pos));
        reps += 1;
    }
    total / reps as f64
}

/// Mean ms per step over all snapshots of a query set.
fn time_query_set(col: &Collider<'_>, p: &SimParams, qs: &QuerySet, quick: bool) -> f64 {
    let n = qs.snapshots.len().max(1) as f64;
    let min_ms = if quick { 0.0 } else { 5.0 };
    qs.snapshots
        .iter()
        .map(|s| time_step(col, p, s, min_ms))
        .sum::<f64>()
        / n
}

/// Error statistics of one method against the exact answers.
fn error_row(
    col: &Collider<'_>,
    near: &[(Vec3, Vec3)],
    exact: &[ExactAnswer],
    e: &ExactRef,
    pixel_mm: f64,
    row: &mut Row,
) {
    let (mut hits, mut missed, mut falses, mut nonhits) = (0usize, 0usize, 0usize, 0usize);
    let (mut blind_hits, mut blind_missed, mut tunnel, mut degenerate, mut method_hits) =
        (0usize, 0usize, 0usize, 0usize, 0usize);
    let mut err = Vec::new();
    let mut err_swept = Vec::new();
    let mut nerr = Vec::new();
    let mut surf = Vec::new();
    let mut miss_depth = Vec::new();
    let mut false_dist = Vec::new();
    let (mut resting, mut missed_deep, mut missed_deep_blind) = (0usize, 0usize, 0usize);
    let pixel_m = pixel_mm / 1e3;
    for (&(a, b), x) in near.iter().zip(exact) {
        let m = match col.detect(a, b) {
            Detection::Inside(c) => Some(c),
            Detection::Outside => None,
        };
        if let Some(c) = &m {
            method_hits += 1;
            if c.kind == crate::collide::ContactKind::NearestZ {
                degenerate += 1;
            }
        }
        match (&x.contact, &m) {
            (Some(xc), Some(mc)) => {
                hits += 1;
                blind_hits += x.blind as usize;
                tunnel += (!x.p_inside) as usize;
                let swept = xc.kind != crate::collide::ContactKind::NearestZ;
                resting += (!swept) as usize;
                let d = xc.point.distance(mc.point) as f64 * 1e3;
                err.push(d);
                if swept {
                    err_swept.push(d);
                }
                nerr.push(
                    xc.normal
                        .dot(mc.normal)
                        .clamp(-1.0, 1.0)
                        .acos()
                        .to_degrees() as f64,
                );
                surf.push(e.body.distance(mc.point) as f64 * 1e3);
            }
            (Some(xc), None) => {
                hits += 1;
                missed += 1;
                blind_hits += x.blind as usize;
                blind_missed += x.blind as usize;
                tunnel += (!x.p_inside) as usize;
                resting += (xc.kind == crate::collide::ContactKind::NearestZ) as usize;
                miss_depth.push(x.depth_m as f64 * 1e3);
                // a tunnelling miss (P outside again) counts as deep: the step crossed the body
                let deep = !x.p_inside || x.depth_m as f64 > pixel_m || pixel_m.is_nan();
                if deep && x.blind {
                    missed_deep_blind += 1;
                } else if deep {
                    missed_deep += 1;
                }
            }
            (None, Some(_)) => {
                nonhits += 1;
                falses += 1;
                false_dist.push(e.body.distance(b) as f64 * 1e3);
            }
            (None, None) => nonhits += 1,
        }
    }
    row.queries = near.len();
    row.exact_hits = hits;
    row.missed_rate = ratio(missed, hits);
    row.false_rate = ratio(falses, nonhits);
    row.missed_visible_rate = ratio(missed - blind_missed, hits - blind_hits);
    row.blind_hit_rate = ratio(blind_hits, hits);
    row.blind_missed_rate = ratio(blind_missed, blind_hits);
    row.tunnel_rate = ratio(tunnel, hits);
    row.degenerate_rate = ratio(degenerate, method_hits);
    row.resting_hit_rate = ratio(resting, hits);
    row.contact_err_p95_swept_mm = percentile(&mut err_swept, 0.95);
    row.miss_depth_max_mm = miss_depth.iter().cloned().reduce(f64::max);
    row.miss_depth_p95_mm = percentile(&mut miss_depth, 0.95);
    row.missed_beyond_px_rate = ratio(missed_deep, hits - blind_hits);
    row.missed_beyond_px_blind_rate = ratio(missed_deep_blind, blind_hits);
    row.false_dist_p95_mm = percentile(&mut false_dist, 0.95);
    row.contact_err_mean_mm = mean(&err);
    row.contact_err_max_mm = err.iter().cloned().reduce(f64::max);
    row.contact_err_p95_mm = percentile(&mut err, 0.95);
    row.contact_err_mean_px = row.contact_err_mean_mm.map(|v| v / pixel_mm);
    row.contact_err_p95_px = row.contact_err_p95_mm.map(|v| v / pixel_mm);
    row.normal_err_mean_deg = mean(&nerr);
    row.normal_err_p95_deg = percentile(&mut nerr, 0.95);
    row.surface_dist_p95_mm = percentile(&mut surf, 0.95);
}

/// Residual penetration etc. of a finished drape, into `row`.
fn residual(
    body: &ExactBody,
    scene: &BenchScene,
    run: &queries::DrapeRun,
    row: &mut Row,
    with_timing: bool,
) {
    let acc = crate::report::measure(body, &scene.body.aabb(), &run.cloth, scene.params.epsilon_m);
    row.resid_penetrating = Some(acc.penetrating_particles);
    row.resid_max_pen_mm = Some(acc.max_penetration_mm);
    row.contact_dist_std_mm = Some(acc.contact_distance_mm.std);
    if with_timing {
        let steps = run.steps.max(1) as f64;
        row.drape_collision_ms_per_step = Some(run.collision_ms / steps);
        row.drape_cloth_ms_per_step = Some(run.cloth_ms / steps);
    }
}

/// Scene name, near pairs, main maps and exact reference the scaling curve resamples.
type ScalingSource = (String, Vec<(Vec3, Vec3)>, BodyMaps, ExactRef);

/// Runs the benchmark and writes `results.csv`, `results.md` and the plots into `cfg.out`.
pub fn run_bench(cfg: &BenchConfig) -> anyhow::Result<BenchResults> {
    let wall = Instant::now();
    std::fs::create_dir_all(&cfg.out)
        .map_err(|e| anyhow::anyhow!("cannot create {}: {e}", cfg.out.display()))?;
    // the paper's integrator: the recorded drapes and their figures are explicit Euler's steps
    let params = SimParams {
        map_size: cfg.main_map_size,
        integrator: Integrator::ExplicitEuler,
        ..SimParams::default()
    };
    let (mut scenes, notes) = queries::load_scenes(&cfg.data, &params);
    if !cfg.scenes.is_empty() {
        scenes.retain(|s| cfg.scenes.contains(&s.name));
    }
    if scenes.is_empty() {
        anyhow::bail!(
            "no benchmark scene could be loaded from {} ({})",
            cfg.data.display(),
            notes.join("; ")
        );
    }
    let mut res = BenchResults {
        notes,
        ..Default::default()
    };
    // progress: frames of all drapes (4 per scene) + one unit per map size and method
    let frames_of = |s: &BenchScene| {
        if s.name == "bunny" {
            cfg.frames_bunny
        } else {
            cfg.frames_garment
        }
    };
    let total: u64 = scenes
        .iter()
        .map(|s| 3 * frames_of(s) as u64 + cfg.map_sizes.len() as u64 * 2 + 2)
        .sum::<u64>()
        + cfg.particle_counts.len() as u64 * 3;
    let pb = if cfg.progress {
        ProgressBar::new(total)
    } else {
        ProgressBar::hidden()
    };
    if let Ok(style) =
        ProgressStyle::with_template("{elapsed_precise} [{bar:40}] {pos}/{len} {msg}")
    {
        pb.set_style(style.progress_chars("=> "));
    }
    let mut scaling_source: Option<ScalingSource> = None;

    for scene in &scenes {
        let frames = frames_of(scene);
        let eps = scene.params.epsilon_m;
        pb.set_message(format!("{}: bake + record", scene.name));
        let main_maps = bake_cpu(&scene.body, eps, cfg.main_map_size)?;
        let exact = ExactRef::new(&scene.body, eps);
        let body_exact = ExactBody::new(&scene.body);
        let plan = crate::cloth::step::stable_step(&scene.cloth, &scene.params.clamped());

        // (1) record: continuous drape at the main map size (or the exact drape)
        let cont = Collider::Image(&main_maps, crate::params::CollisionMode::Continuous);
        let rec = queries::drape(
            scene,
            &DrapeCollider::Plain(cont),
            frames,
            if cfg.record_exact { 0 } else { cfg.snapshots },
            &mut || pb.inc(1),
        );
        // (2) drapes with the other methods for the residual penetration
        pb.set_message(format!("{}: discrete drape", scene.name));
        let disc_run = queries::drape(
            scene,
            &DrapeCollider::Plain(Collider::Image(
                &main_maps,
                crate::params::CollisionMode::Discrete,
            )),
            frames,
            0,
            &mut || pb.inc(1),
        );
        pb.set_message(format!("{}: exact drape", scene.name));
        let exact_run = queries::drape(
            scene,
            &DrapeCollider::ExactSwept(&exact),
            frames,
            if cfg.record_exact { cfg.snapshots } else { 0 },
            &mut || pb.inc(1),
        );
        let qs = if cfg.record_exact {
            exact_run.queries.clone()
        } else {
            rec.queries.clone()
        };
        let near = qs.near(&exact.aabb);
        pb.set_message(format!(
            "{}: exact answers ({} queries)",
            scene.name,
            near.len()
        ));
        let answers: Vec<ExactAnswer> = near
            .iter()
            .map(|&(a, b)| {
                let contact = match exact.detect(a, b) {
                    Detection::Inside(c) => Some(c),
                    Detection::Outside => None,
                };
                let p_inside = contact.is_some() && exact.is_inside(b);
                ExactAnswer {
                    contact,
                    p_inside,
                    blind: contact.is_some_and(|c| !exact.visible_from_a_camera(c.point)),
                    depth_m: if p_inside {
                        exact.body.distance(b)
                    } else {
                        0.0
                    },
                }
            })
            .collect();
        pb.inc(1);
        res.scenes.push(SceneInfo {
            name: scene.name.clone(),
            label: scene.label.clone(),
            particles: scene.cloth.len(),
            body_verts: scene.body.positions.len(),
            body_faces: scene.body.triangles.len(),
            dt_s: plan.dt_s,
            substeps: plan.substeps,
            frames,
            queries: near.len(),
            paper: scene.paper,
        });

        // one row of the scene suite: `col` timed on the recorded steps and judged on the near
        // queries (`map_size` 0 and `pixel_mm` NaN for the exact reference)
        let scene_row = |col: &Collider<'_>, method: Method, map_size: u32, bake_ms, pixel_mm| {
            let ms = time_query_set(col, &scene.params, &qs, cfg.quick);
            let mut row = Row {
                suite: "scene",
                method: method.name(),
                scene: scene.name.clone(),
                map_size,
                particles: qs.particles(),
                ms_per_step: ms,
                ns_per_particle: ms * 1e6 / qs.particles().max(1) as f64,
                bake_ms,
                ..Default::default()
            };
            error_row(col, &near, &answers, &exact, pixel_mm, &mut row);
            row
        };
        // (3) image-space methods at every map size
        for &size in &cfg.map_sizes {
            pb.set_message(format!("{}: map {size}", scene.name));
            let t = Instant::now();
            let maps = if size == cfg.main_map_size {
                main_maps.clone()
            } else {
                bake_cpu(&scene.body, eps, size)?
            };
            let bake_ms = if size == cfg.main_map_size {
                let t2 = Instant::now();
                let _ = std::hint::black_box(bake_cpu(&scene.body, eps, size)?);
                t2.elapsed().as_secs_f64() * 1e3
            } else {
                t.elapsed().as_secs_f64() * 1e3
            };
            let pixel_mm = maps.frame.pixel_m(size) as f64 * 1e3;
            for method in [Method::Continuous, Method::Discrete] {
                let Some(mode) = method.mode() else { continue };
                let col = Collider::Image(&maps, mode);
                let mut row = scene_row(&col, method, size, Some(bake_ms), pixel_mm);
                if size == cfg.main_map_size {
                    let run = if method == Method::Continuous {
                        &rec
                    } else {
                        &disc_run
                    };
                    residual(&body_exact, scene, run, &mut row, true);
                }
                res.rows.push(row);
                pb.inc(1);
            }
            // the layered maps with their side view, as `tryon drape` collides, at the main size
            if size == cfg.main_map_size {
                let t = Instant::now();
                let layered = crate::bake::bake_for_collision(&scene.body, eps, size)?;
                let bake_ms = t.elapsed().as_secs_f64() * 1e3;
                let col = Collider::Layered(&layered);
                res.rows.push(scene_row(
                    &col,
                    Method::Layered,
                    size,
                    Some(bake_ms),
                    pixel_mm,
                ));
            }
        }
        // (4) the exact reference on the same queries
        pb.set_message(format!("{}: exact timing", scene.name));
        let col = Collider::Exact(&exact);
        let mut row = scene_row(&col, Method::Exact, 0, None, f64::NAN);
        row.contact_err_mean_px = None;
        row.contact_err_p95_px = None;
        residual(&body_exact, scene, &exact_run, &mut row, true);
        res.rows.push(row);
        pb.inc(1);

        let prefer = scene.name == "human" || scaling_source.is_none();
        if prefer && !near.is_empty() {
            scaling_source = Some((scene.name.clone(), near, main_maps, exact));
        }
    }

    // (5) time against particle count (near trajectories resampled: a garment on a body)
    if let Some((name, near, maps, exact)) = &scaling_source {
        for &n in &cfg.particle_counts {
            pb.set_message(format!("scaling: {n} particles"));
            let snap = QuerySet::resample(near, n);
            for method in Method::ALL {
                if method == Method::Exact && n > cfg.exact_max_particles {
                    pb.inc(1);
                    continue;
                }
                let col = match method.mode() {
                    Some(mode) => Collider::Image(maps, mode),
                    None => Collider::Exact(exact),
                };
                let min_ms = if cfg.quick { 0.0 } else { 200.0 };
                let ms = time_step(&col, &params, &snap, min_ms);
                res.rows.push(Row {
                    suite: "scaling",
                    method: method.name(),
                    scene: name.clone(),
                    map_size: if method == Method::Exact {
                        0
                    } else {
                        maps.size
                    },
                    particles: n,
                    ms_per_step: ms,
                    ns_per_particle: ms * 1e6 / n.max(1) as f64,
                    ..Default::default()
                });
                pb.inc(1);
            }
        }
    }
    pb.finish_and_clear();
    res.wall_s = wall.elapsed().as_secs_f64();
    write_outputs(cfg, &res)?;
    Ok(res)
}

fn write_outputs(cfg: &BenchConfig, res: &BenchResults) -> anyhow::Result<()> {
    let mut csv = String::from(CSV_HEADER);
    csv.push('\n');
    for r in &res.rows {
        csv.push_str(&r.csv());
        csv.push('\n');
    }
    let path = cfg.out.join("results.csv");
    crate::write::write_via_temp(&path, |t| Ok(std::fs::write(t, &csv)?))?;
    let plots = super::plot::write_plots(&cfg.out, res)?;
    let md = markdown(cfg, res, &plots);
    let path = cfg.out.join("results.md");
    crate::write::write_via_temp(&path, |t| Ok(std::fs::write(t, &md)?))?;
    Ok(())
}

fn o(v: Option<f64>, digits: usize) -> String {
    match v {
        Some(x) if x.is_finite() => format!("{x:.digits$}"),
        _ => "–".into(),
    }
}

fn pct(v: Option<f64>) -> String {
    match v {
        Some(x) if x.is_finite() => format!("{:.3} %", x * 100.0),
        _ => "–".into(),
    }
}

/// The `results.md` tables.
pub fn markdown(cfg: &BenchConfig, res: &BenchResults, plots: &[String]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# tryon bench results{}\n\nWall time {:.1} s. CPU map baker; single-threaded collision. Query sets recorded from the {} drape. Definitions: see `src/bench/run.rs`.\n",
        if cfg.quick { " (--quick)" } else { "" },
        res.wall_s,
        if cfg.record_exact { "exact".to_string() } else { format!("continuous (map {})", cfg.main_map_size) }
    );
    for n in &res.notes {
        let _ = writeln!(s, "- note: {n}");
    }
    let _ = writeln!(s, "\n## Scenes\n\n| scene | avatar + garment | particles | body verts / faces | dt (ms) | steps/frame | frames | near queries |\n|---|---|---|---|---|---|---|---|");
    for sc in &res.scenes {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} / {} | {:.4} | {} | {} | {} |",
            sc.name,
            sc.label,
            sc.particles,
            sc.body_verts,
            sc.body_faces,
            sc.dt_s * 1e3,
            sc.substeps,
            sc.frames,
            sc.queries
        );
    }
    // Table 1 beside the paper
    let _ = writeln!(s, "\n## Paper Table 1 beside ours (map {0}, collision + response on the recorded full-cloth steps)\n\n| scene | particles (paper / ours) | bake ms (paper / ours, CPU) | collision ms/step (paper / ours) | cloth ms/step (paper / ours) |\n|---|---|---|---|---|", cfg.main_map_size);
    for sc in &res.scenes {
        let r = res.rows.iter().find(|r| {
            r.suite == "scene"
                && r.scene == sc.name
                && r.method == "continuous"
                && r.map_size == cfg.main_map_size
        });
        let Some(r) = r else { continue };
        let (pp, pb, pc, pcl) = match sc.paper {
            Some(p) => (
                p.particles.to_string(),
                format!("{:.0}", p.bake_ms),
                format!("{:.2}", p.collision_ms),
                format!("{:.2}", p.cloth_ms),
            ),
            None => ("–".into(), "–".into(), "–".into(), "–".into()),
        };
        let _ = writeln!(
            s,
            "| {} | {} / {} | {} / {} | {} / {:.3} | {} / {} |",
            sc.name,
            pp,
            sc.particles,
            pb,
            o(r.bake_ms, 1),
            pc,
            r.ms_per_step,
            pcl,
            o(r.drape_cloth_ms_per_step, 3)
        );
    }
    // Table 2 beside the paper
    let _ = writeln!(s, "\n## Paper Table 2 beside ours (collision + response ms/step, same recorded steps)\n\n| scene | method | paper | ours | ours ÷ continuous |\n|---|---|---|---|---|");
    for sc in &res.scenes {
        let cont = res
            .rows
            .iter()
            .find(|r| {
                r.suite == "scene"
                    && r.scene == sc.name
                    && r.method == "continuous"
                    && r.map_size == cfg.main_map_size
            })
            .map(|r| r.ms_per_step);
        for (m, paper) in queries::PAPER_TABLE2 {
            let r = res.rows.iter().find(|r| {
                r.suite == "scene"
                    && r.scene == sc.name
                    && r.method == m
                    && (r.map_size == cfg.main_map_size || m == "exact")
            });
            let Some(r) = r else { continue };
            let paper = if sc.name == "bunny" {
                format!("{paper:.2}")
            } else {
                "–".into()
            };
            let rel = cont.map(|c| r.ms_per_step / c.max(1e-12));
            let _ = writeln!(
                s,
                "| {} | {} | {} | {:.3} | {}× |",
                sc.name,
                m,
                paper,
                r.ms_per_step,
                o(rel, 2)
            );
        }
    }
    // Errors per scene and map size
    let _ = writeln!(s, "\n## Error against the exact reference\n\nContact error over queries both call collisions; rates over exact hits (missed) and exact non-hits (false).\n\n| scene | method | map | ns/particle | exact hits (resting) | contact mean / p95 / max (mm) | p95 (px) | p95 swept (mm) | normal mean / p95 (°) | missed | missed outside blind spot | of those deeper than 1 px | miss depth p95 / max (mm) | blind-spot hits | missed in blind spot | of those deeper than 1 px | false | false dist p95 (mm) |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for r in res.rows.iter().filter(|r| r.suite == "scene") {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {:.1} | {} ({}) | {} / {} / {} | {} | {} | {} / {} | {} | {} | {} | {} / {} | {} | {} | {} | {} | {} |",
            r.scene,
            r.method,
            if r.map_size == 0 { "–".into() } else { r.map_size.to_string() },
            r.ns_per_particle,
            r.exact_hits,
            pct(r.resting_hit_rate),
            o(r.contact_err_mean_mm, 3),
            o(r.contact_err_p95_mm, 3),
            o(r.contact_err_max_mm, 2),
            o(r.contact_err_p95_px, 2),
            o(r.contact_err_p95_swept_mm, 3),
            o(r.normal_err_mean_deg, 2),
            o(r.normal_err_p95_deg, 2),
            pct(r.missed_rate),
            pct(r.missed_visible_rate),
            pct(r.missed_beyond_px_rate),
            o(r.miss_depth_p95_mm, 3),
            o(r.miss_depth_max_mm, 3),
            pct(r.blind_hit_rate),
            pct(r.blind_missed_rate),
            pct(r.missed_beyond_px_blind_rate),
            pct(r.false_rate),
            o(r.false_dist_p95_mm, 3),
        );
    }
    let _ = writeln!(s, "\n## Residual penetration after a full drape (map {})\n\nMeasured exactly against the un-offset body (winding number).\n\n| scene | method | penetrating particles | max penetration (mm) | contact distance std (mm) | collision ms/step in the drape | cloth ms/step |\n|---|---|---|---|---|---|---|", cfg.main_map_size);
    for r in res
        .rows
        .iter()
        .filter(|r| r.suite == "scene" && r.resid_penetrating.is_some())
    {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {} |",
            r.scene,
            r.method,
            r.resid_penetrating.unwrap_or(0),
            o(r.resid_max_pen_mm, 2),
            o(r.contact_dist_std_mm, 3),
            o(r.drape_collision_ms_per_step, 3),
            o(r.drape_cloth_ms_per_step, 3)
        );
    }
    let _ = writeln!(s, "\n## Time against particle count (map {}, near-body trajectories resampled)\n\n| particles | continuous ms/step | discrete ms/step | exact ms/step | exact ÷ continuous | continuous ÷ discrete |\n|---|---|---|---|---|---|", cfg.main_map_size);
    for &n in &cfg.particle_counts {
        let get = |m: &str| {
            res.rows
                .iter()
                .find(|r| r.suite == "scaling" && r.method == m && r.particles == n)
                .map(|r| r.ms_per_step)
        };
        let (c, d, e) = (get("continuous"), get("discrete"), get("exact"));
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} |",
            n,
            o(c, 3),
            o(d, 3),
            o(e, 3),
            o(e.zip(c).map(|(e, c)| e / c.max(1e-12)), 1),
            o(c.zip(d).map(|(c, d)| c / d.max(1e-12)), 2)
        );
    }
    if !plots.is_empty() {
        let _ = writeln!(s, "\n## Plots\n");
        for p in plots {
            let _ = writeln!(s, "![{p}]({p})");
        }
    }
    s
}
