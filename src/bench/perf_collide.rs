//! `tryon perf` area `collide`: one step of collision + response on recorded draped states,
//! the collision kernel through the packed map view ([`PackedMaps`], what
//! [`collide_particles`] uses; 1 and 2 threads) beside the same kernel through the plain maps
//! (1 thread), for both modes, and the exact mesh reference, in one process run so the ratios
//! hold on a noisy machine. Every packed row is checked bit-for-bit against the plain view's
//! answer on the same input (one kernel, two views: they must agree).

use super::perf::{with_threads, PerfConfig, PerfRow};
use super::queries::{self, DrapeCollider, QuerySet, Snapshot};
use super::{collide_exact, Collider, ExactRef};
use crate::bake::bake_cpu;
use crate::collide::{
    collide_particles_with, is_inside, BodyMaps, CollisionStats, ContactParams, MapView,
    PackedMaps, ParticleView, Side,
};
use crate::params::{CollisionMode, Integrator, SimParams};
use glam::Vec3;
use std::time::Instant;

/// Particles of the resampled draped garment (the 20k-particle garment).
const PARTICLES: usize = 20_000;

/// The outcome of one pass, for the bit-for-bit comparison.
#[derive(PartialEq)]
struct Outcome {
    pos: Vec<Vec3>,
    vel: Vec<Vec3>,
    in_contact: Vec<bool>,
    stats: Vec<CollisionStats>,
}

/// One pass of the kernel through `view` on the slices of one snapshot (or piece of one).
fn pass<V: MapView>(
    view: &V,
    params: &ContactParams,
    prev: &[Vec3],
    pos: &mut [Vec3],
    vel: &mut [Vec3],
    pinned: &[bool],
    in_contact: &mut [bool],
) -> CollisionStats {
    collide_particles_with(
        view,
        params,
        ParticleView {
            prev,
            pos,
            vel,
            pinned,
            in_contact,
        },
    )
}

/// Runs the kernel through `view` on every snapshot of `snaps` from fresh copies (one step
/// each).
fn outcome<V: MapView>(view: &V, params: &ContactParams, snaps: &[Snapshot]) -> Outcome {
    let mut o = Outcome {
        pos: Vec::new(),
        vel: Vec::new(),
        in_contact: Vec::new(),
        stats: Vec::new(),
    };
    for s in snaps {
        let (mut pos, mut vel) = (s.pos.clone(), s.vel.clone());
        let mut c = vec![false; s.pos.len()];
        o.stats.push(pass(
            view, params, &s.prev, &mut pos, &mut vel, &s.pinned, &mut c,
        ));
        o.pos.extend(pos);
        o.vel.extend(vel);
        o.in_contact.extend(c);
    }
    o
}

/// Particles per separately timed piece of a pass (see [`time_pass`]).
const PIECE: usize = 4096;

/// Median and robust seconds of one pass over all of `snaps` with `f` (state reset before each
/// timed repetition, outside the timing), after one untimed warm-up. The pass is timed in pieces
/// of [`PIECE`] particles (every particle is independent, so the pieces give the pass's exact
/// result); the robust figure is the sum over pieces of each piece's fastest repetition, the
/// figure least disturbed by other load on a shared machine (a piece is short enough to run
/// between two preemptions).
fn time_pass(
    reps: usize,
    snaps: &[Snapshot],
    mut f: impl FnMut(&[Vec3], &mut [Vec3], &mut [Vec3], &[bool], &mut [bool]),
) -> (f64, f64) {
    let mut bufs: Vec<(Vec<Vec3>, Vec<Vec3>, Vec<bool>)> = snaps
        .iter()
        .map(|s| (s.pos.clone(), s.vel.clone(), vec![false; s.pos.len()]))
        .collect();
    let pieces: Vec<(usize, std::ops::Range<usize>)> = snaps
        .iter()
        .enumerate()
        .flat_map(|(k, s)| {
            (0..s.pos.len())
                .step_by(PIECE)
                .map(move |a| (k, a..(a + PIECE).min(s.pos.len())))
        })
        .collect();
    let mut best = vec![f64::INFINITY; pieces.len()];
    let mut totals = Vec::with_capacity(reps + 1);
    for r in 0..=reps.max(1) {
        for (s, b) in snaps.iter().zip(bufs.iter_mut()) {
            b.0.copy_from_slice(&s.pos);
            b.1.copy_from_slice(&s.vel);
            b.2.iter_mut().for_each(|c| *c = false);
        }
        let mut total = 0.0;
        for (j, (k, rg)) in pieces.iter().enumerate() {
            let (s, b) = (&snaps[*k], &mut bufs[*k]);
            let t0 = Instant::now();
            f(
                &s.prev[rg.clone()],
                &mut b.0[rg.clone()],
                &mut b.1[rg.clone()],
                &s.pinned[rg.clone()],
                &mut b.2[rg.clone()],
            );
            let t = t0.elapsed().as_secs_f64();
            total += t;
            if r > 0 {
                best[j] = best[j].min(t);
            }
        }
        std::hint::black_box(&bufs);
        if r > 0 {
            totals.push(total);
        }
    }
    totals.sort_unstable_by(f64::total_cmp);
    (totals[totals.len() / 2], best.iter().sum())
}

/// `snap` with its particles reordered along a Morton curve of their front-map pixel (the
/// spatial order a garment mesh roughly has; the resampled set is in random order).
fn spatial_order(snap: &Snapshot, maps: &BodyMaps) -> Snapshot {
    let n = maps.size;
    let spread = |v: u32| {
        let mut x = v & 0xffff;
        x = (x | (x << 8)) & 0x00ff_00ff;
        x = (x | (x << 4)) & 0x0f0f_0f0f;
        x = (x | (x << 2)) & 0x3333_3333;
        (x | (x << 1)) & 0x5555_5555
    };
    let key = |p: Vec3| {
        let i = maps.frame.to_side_image(p, Side::Front, n);
        let c = |v: f32| (v.max(0.0) as u32).min(n - 1);
        spread(c(i.x)) | (spread(c(i.y)) << 1)
    };
    let mut idx: Vec<usize> = (0..snap.pos.len()).collect();
    idx.sort_by_key(|&i| key(snap.pos[i]));
    Snapshot {
        prev: idx.iter().map(|&i| snap.prev[i]).collect(),
        pos: idx.iter().map(|&i| snap.pos[i]).collect(),
        vel: idx.iter().map(|&i| snap.vel[i]).collect(),
        pinned: idx.iter().map(|&i| snap.pinned[i]).collect(),
    }
}

/// The first `n` particles of `snap`.
fn prefix(snap: &Snapshot, n: usize) -> Snapshot {
    let n = n.min(snap.pos.len());
    Snapshot {
        prev: snap.prev[..n].to_vec(),
        pos: snap.pos[..n].to_vec(),
        vel: snap.vel[..n].to_vec(),
        pinned: snap.pinned[..n].to_vec(),
    }
}

/// Measures every variant on one case; returns its rows.
#[allow(clippy::too_many_arguments)]
fn measure_case(
    cfg: &PerfConfig,
    case: &str,
    maps: &BodyMaps,
    packed: &PackedMaps,
    exact: &ExactRef,
    exact_particles: usize,
    p: &SimParams,
    snaps: &[Snapshot],
) -> anyhow::Result<Vec<PerfRow>> {
    let reps = if cfg.quick { 15 } else { 61 };
    let items: usize = snaps.iter().map(|s| s.pos.len()).sum();
    let free: usize = snaps
        .iter()
        .map(|s| s.pinned.iter().filter(|&&x| !x).count())
        .sum();
    let inside: usize = snaps
        .iter()
        .map(|s| {
            s.pos
                .iter()
                .zip(&s.pinned)
                .filter(|(&q, &pin)| !pin && is_inside(packed, q))
                .count()
        })
        .sum();
    let in_box: usize = snaps
        .iter()
        .map(|s| {
            let b = maps.frame.aabb();
            s.pos.iter().filter(|&&q| b.contains(q)).count()
        })
        .sum();
    let frac = format!(
        "{:.1} % of particles inside the body, {:.1} % in its box",
        100.0 * inside as f64 / free.max(1) as f64,
        100.0 * in_box as f64 / items.max(1) as f64
    );
    let mut rows = Vec::new();
    // (variant, threads, robust ns per particle) for the ratios
    let mut robust: Vec<(String, usize, f64)> = Vec::new();
    let row = |variant: &str, threads: usize, items: usize, median_s: f64, reps: usize| PerfRow {
        area: "collide".into(),
        case: case.into(),
        variant: variant.into(),
        threads,
        items: items as u64,
        unit: "particle".into(),
        median_s,
        reps,
        note: String::new(),
    };
    for mode in [CollisionMode::Continuous, CollisionMode::Discrete] {
        let params = ContactParams {
            mode,
            ..ContactParams::from(p)
        };
        let want = outcome(maps, &params, snaps);
        let (plain_s, plain_min) = with_threads(1, || {
            time_pass(reps, snaps, |prev, pos, vel, pinned, c| {
                std::hint::black_box(pass(maps, &params, prev, pos, vel, pinned, c));
            })
        })?;
        let name = mode.name();
        let mut r = row(&format!("{name} plain maps"), 1, items, plain_s, reps);
        robust.push((r.variant.clone(), 1, plain_min * 1e9 / items as f64));
        r.note = format!("robust {:.1} ns", plain_min * 1e9 / items as f64);
        if mode == CollisionMode::Continuous {
            r.note = format!("{}; {frac}", r.note);
        }
        rows.push(r);
        for threads in [1usize, 2] {
            let ((s, min), got) = with_threads(threads, || {
                (
                    time_pass(reps, snaps, |prev, pos, vel, pinned, c| {
                        std::hint::black_box(pass(packed, &params, prev, pos, vel, pinned, c));
                    }),
                    outcome(packed, &params, snaps),
                )
            })?;
            let mut r = row(&format!("{name} packed"), threads, items, s, reps);
            robust.push((r.variant.clone(), threads, min * 1e9 / items as f64));
            r.note = format!(
                "robust {:.1} ns = {:.3e} particles/s; {:.2}x the plain maps (median), {:.2}x (robust); {}",
                min * 1e9 / items as f64,
                items as f64 / min.max(1e-12),
                plain_s / s.max(1e-12),
                plain_min / min.max(1e-12),
                if got == want {
                    "bit-identical to the plain maps".to_string()
                } else {
                    let bad = (0..want.pos.len())
                        .filter(|&i| {
                            got.pos[i] != want.pos[i]
                                || got.vel[i] != want.vel[i]
                                || got.in_contact[i] != want.in_contact[i]
                        })
                        .count();
                    format!("DIFFERS from the plain maps ({bad} particles)")
                }
            );
            rows.push(r);
        }
    }
    // the exact reference, on a prefix of each snapshot (it is ~1000x slower)
    let sub: Vec<Snapshot> = snaps
        .iter()
        .map(|s| prefix(s, exact_particles / snaps.len().max(1)))
        .collect();
    let sub_items: usize = sub.iter().map(|s| s.pos.len()).sum();
    let exact_reps = if cfg.quick { 1 } else { 3 };
    let (exact_s, exact_min) = with_threads(1, || {
        time_pass(exact_reps, &sub, |prev, pos, vel, pinned, c| {
            std::hint::black_box(collide_exact(
                exact,
                false,
                &ContactParams::from(p),
                ParticleView {
                    prev,
                    pos,
                    vel,
                    pinned,
                    in_contact: c,
                },
            ));
        })
    })?;
    let mut r = row("exact", 1, sub_items, exact_s, exact_reps);
    let find = |v: &str, t: usize| {
        robust
            .iter()
            .find(|r| r.0 == v && r.1 == t)
            .map(|r| r.2)
            .unwrap_or(f64::NAN)
    };
    let exact_ns = exact_min * 1e9 / sub_items.max(1) as f64;
    r.note = format!(
        "first {sub_items} particles of each step, robust {exact_ns:.0} ns; robust ratios exact ÷ continuous packed: {:.0}x (1 thread), {:.0}x (2 threads); exact ÷ continuous plain maps {:.0}x",
        exact_ns / find("continuous packed", 1),
        exact_ns / find("continuous packed", 2),
        exact_ns / find("continuous plain maps", 1),
    );
    let ratio = format!(
        "{}; robust ratios continuous ÷ discrete: plain maps {:.2}, packed {:.2} (1 thread), {:.2} (2 threads)",
        rows.iter()
            .find(|r| r.variant == "discrete plain maps")
            .map_or(String::new(), |r| r.note.clone()),
        find("continuous plain maps", 1) / find("discrete plain maps", 1),
        find("continuous packed", 1) / find("discrete packed", 1),
        find("continuous packed", 2) / find("discrete packed", 2),
    );
    if let Some(d) = rows.iter_mut().find(|r| r.variant == "discrete plain maps") {
        d.note = ratio;
    }
    rows.push(r);
    Ok(rows)
}

/// Records draped states of the `ours` scene (and `human` unless quick) and measures every
/// variant on the resampled 20k-particle garment (random and spatial order) and on the recorded
/// full-cloth steps.
pub fn run(cfg: &PerfConfig) -> anyhow::Result<Vec<PerfRow>> {
    // the recorded explicit-Euler sets (the PD sets below set their integrator themselves)
    let params = SimParams {
        integrator: Integrator::ExplicitEuler,
        ..SimParams::default()
    };
    let (scenes, notes) = queries::load_scenes(&cfg.data, &params);
    for n in &notes {
        eprintln!("perf collide: note: {n}");
    }
    let wanted: &[&str] = if cfg.quick {
        &["ours"]
    } else {
        &["ours", "human"]
    };
    let (frames, snapshots) = if cfg.quick { (3, 2) } else { (20, 6) };
    // PD frames recorded from (after the 0.5 s placement phase) and how many
    let (pd_from, pd_frames) = if cfg.quick { (33, 6) } else { (33, 60) };
    let mut rows = Vec::new();
    for scene in scenes.iter().filter(|s| wanted.contains(&s.name.as_str())) {
        let eps = scene.params.epsilon_m;
        let maps = bake_cpu(&scene.body, eps, scene.params.map_size)?;
        let rec = queries::drape(
            scene,
            &DrapeCollider::Plain(Collider::Image(&maps, CollisionMode::Continuous)),
            frames,
            snapshots,
            &mut || {},
        );
        let packed = PackedMaps::new(&maps);
        let exact = ExactRef::new(&scene.body, eps);
        let near = rec.queries.near(&exact.aabb);
        if near.is_empty() {
            anyhow::bail!("{}: the drape left no particle near the body", scene.name);
        }
        let resampled = QuerySet::resample(&near, PARTICLES);
        let spatial = spatial_order(&resampled, &maps);
        let exact_particles = if cfg.quick { 400 } else { 4000 };
        let map = maps.size;
        let k = PARTICLES / 1000;
        rows.extend(measure_case(
            cfg,
            &format!("{} {k}k resampled, map {map}", scene.name),
            &maps,
            &packed,
            &exact,
            exact_particles,
            &params,
            std::slice::from_ref(&resampled),
        )?);
        rows.extend(measure_case(
            cfg,
            &format!("{} {k}k spatial order, map {map}", scene.name),
            &maps,
            &packed,
            &exact,
            exact_particles,
            &params,
            std::slice::from_ref(&spatial),
        )?);
        rows.extend(measure_case(
            cfg,
            &format!(
                "{} recorded steps ({} × {} particles, cloth order), map {map}",
                scene.name,
                rec.queries.snapshots.len(),
                rec.queries.particles()
            ),
            &maps,
            &packed,
            &exact,
            exact_particles,
            &params,
            &rec.queries.snapshots,
        )?);
        // the large steps of Projective Dynamics (`pd_substeps` steps a 1/60 s frame, 2 by
        // default), recorded after its placement phase, while the garment still falls onto the
        // body
        let pd_scene = queries::BenchScene {
            name: scene.name.clone(),
            label: scene.label.clone(),
            body: scene.body.clone(),
            cloth: scene.cloth.clone(),
            weld: scene.weld,
            params: SimParams {
                integrator: Integrator::Pd,
                ..scene.params.clone()
            },
            paper: None,
        };
        let pd = queries::drape_recording_from(
            &pd_scene,
            &DrapeCollider::Plain(Collider::Image(&maps, CollisionMode::Continuous)),
            pd_from + pd_frames,
            pd_from,
            snapshots,
            &mut || {},
        );
        if pd.queries.snapshots.is_empty() {
            anyhow::bail!("{}: the PD drape recorded no step", scene.name);
        }
        let mean_step_mm = {
            let (sum, n) = pd
                .queries
                .snapshots
                .iter()
                .fold((0.0f64, 0usize), |acc, s| {
                    let d: f64 = s
                        .prev
                        .iter()
                        .zip(&s.pos)
                        .map(|(a, b)| a.distance(*b) as f64)
                        .sum();
                    (acc.0 + d, acc.1 + s.pos.len())
                });
            1e3 * sum / n.max(1) as f64
        };
        rows.extend(measure_case(
            cfg,
            &format!(
                "{} recorded PD steps (frames {}..{}, {} × {} particles, mean step {mean_step_mm:.1} mm, cloth order), map {map}",
                scene.name,
                pd_from,
                pd_from + pd_frames,
                pd.queries.snapshots.len(),
                pd.queries.particles()
            ),
            &maps,
            &packed,
            &exact,
            exact_particles,
            &params,
            &pd.queries.snapshots,
        )?);
    }
    if rows.is_empty() {
        anyhow::bail!(
            "perf collide: no scene among {wanted:?} could be loaded from {} ({})",
            cfg.data.display(),
            notes.join("; ")
        );
    }
    Ok(rows)
}
