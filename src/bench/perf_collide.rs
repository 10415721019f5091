//! `tryon perf` area `collide`: one step of collision + response on recorded draped states,
//! the optimised [`collide_particles`] (1 and 2 threads) beside the serial reference
//! ([`collide_particles_reference`]), the discrete mode and the exact mesh reference, in one
//! process run so the ratios hold on a noisy machine. Every optimised row is checked
//! bit-for-bit against the reference's answer on the same input.

use super::perf::{with_threads, PerfConfig, PerfRow};
use super::queries::{self, DrapeCollider, QuerySet, Snapshot};
use super::{collide_exact, Collider, ExactRef};
use crate::bake::bake_cpu;
use crate::collide::reference::{collide_particles_reference, CollideFn};
use crate::collide::{collide_particles, is_inside, BodyMaps, CollisionStats, Side};
use crate::params::{CollisionMode, SimParams};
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

/// Runs `f` on every snapshot of `snaps` from fresh copies (one step each).
fn outcome(
    f: CollideFn,
    maps: &BodyMaps,
    mode: CollisionMode,
    p: &SimParams,
    snaps: &[Snapshot],
) -> Outcome {
    let mut o = Outcome {
        pos: Vec::new(),
        vel: Vec::new(),
        in_contact: Vec::new(),
        stats: Vec::new(),
    };
    for s in snaps {
        let (mut pos, mut vel) = (s.pos.clone(), s.vel.clone());
        let mut c = vec![false; s.pos.len()];
        o.stats.push(f(
            maps,
            mode,
            p.friction,
            p.restitution,
            p.slide,
            &s.prev,
            &mut pos,
            &mut vel,
            &s.pinned,
            &mut c,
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
                .filter(|(&q, &pin)| !pin && is_inside(maps, q))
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
        let want = outcome(collide_particles_reference, maps, mode, p, snaps);
        let timed = |f: CollideFn| {
            time_pass(reps, snaps, |prev, pos, vel, pinned, c| {
                std::hint::black_box(f(
                    maps,
                    mode,
                    p.friction,
                    p.restitution,
                    p.slide,
                    prev,
                    pos,
                    vel,
                    pinned,
                    c,
                ));
            })
        };
        let (reference_s, reference_min) = with_threads(1, || timed(collide_particles_reference))?;
        let name = mode.name();
        let mut r = row(&format!("{name} reference"), 1, items, reference_s, reps);
        robust.push((r.variant.clone(), 1, reference_min * 1e9 / items as f64));
        r.note = format!("robust {:.1} ns", reference_min * 1e9 / items as f64);
        if mode == CollisionMode::Continuous {
            r.note = format!("{}; {frac}", r.note);
        }
        rows.push(r);
        for threads in [1usize, 2] {
            let ((s, min), got) = with_threads(threads, || {
                (
                    timed(collide_particles),
                    outcome(collide_particles, maps, mode, p, snaps),
                )
            })?;
            let mut r = row(&format!("{name} optimised"), threads, items, s, reps);
            robust.push((r.variant.clone(), threads, min * 1e9 / items as f64));
            r.note = format!(
                "robust {:.1} ns = {:.3e} particles/s; {:.2}x the reference (median), {:.2}x (robust); {}",
                min * 1e9 / items as f64,
                items as f64 / min.max(1e-12),
                reference_s / s.max(1e-12),
                reference_min / min.max(1e-12),
                if got == want {
                    "bit-identical to the reference".to_string()
                } else {
                    let bad = (0..want.pos.len())
                        .filter(|&i| {
                            got.pos[i] != want.pos[i]
                                || got.vel[i] != want.vel[i]
                                || got.in_contact[i] != want.in_contact[i]
                        })
                        .count();
                    format!("DIFFERS from the reference ({bad} particles)")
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
                p.friction,
                p.restitution,
                prev,
                pos,
                vel,
                pinned,
                c,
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
        "first {sub_items} particles of each step, robust {exact_ns:.0} ns; robust ratios exact ÷ continuous optimised: {:.0}x (1 thread), {:.0}x (2 threads); exact ÷ continuous reference {:.0}x",
        exact_ns / find("continuous optimised", 1),
        exact_ns / find("continuous optimised", 2),
        exact_ns / find("continuous reference", 1),
    );
    let ratio = format!(
        "{}; robust ratios continuous ÷ discrete: reference {:.2}, optimised {:.2} (1 thread), {:.2} (2 threads)",
        rows.iter()
            .find(|r| r.variant == "discrete reference")
            .map_or(String::new(), |r| r.note.clone()),
        find("continuous reference", 1) / find("discrete reference", 1),
        find("continuous optimised", 1) / find("discrete optimised", 1),
        find("continuous optimised", 2) / find("discrete optimised", 2),
    );
    if let Some(d) = rows.iter_mut().find(|r| r.variant == "discrete reference") {
        d.note = ratio;
    }
    rows.push(r);
    Ok(rows)
}

/// Records draped states of the `ours` scene (and `human` unless quick) and measures every
/// variant on the resampled 20k-particle garment (random and spatial order) and on the recorded
/// full-cloth steps.
pub fn run(cfg: &PerfConfig) -> anyhow::Result<Vec<PerfRow>> {
    let params = SimParams::default();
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
            &exact,
            exact_particles,
            &params,
            std::slice::from_ref(&resampled),
        )?);
        rows.extend(measure_case(
            cfg,
            &format!("{} {k}k spatial order, map {map}", scene.name),
            &maps,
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
            &exact,
            exact_particles,
            &params,
            &rec.queries.snapshots,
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
