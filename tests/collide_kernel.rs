//! The collision kernel (`collide::detect`, `collide::response`, `collide::collide_particles`)
//! against judges that share none of its code, on states recorded from real drapes (the bundled
//! mannequin and t-shirt, a sheet on a sphere): the dense-sampling reference of
//! `collide::reference` (Eq. 4 straight from the map arrays at many points of P'→P) and the
//! exact mesh judge (`mesh::exact`, winding number and distance on the ε-offset body). Also: the
//! packed and the plain map views give bit-identical passes, on 1 and 2 threads.

use glam::Vec3;
use std::sync::OnceLock;
use tryon::bake::bake_cpu;
use tryon::bench::perf::with_threads;
use tryon::bench::queries::{drape, BenchScene, DrapeCollider, Snapshot};
use tryon::bench::Collider;
use tryon::body::shapes::uv_sphere;
use tryon::collide::{
    collide_particles_with, detect, detect::BACKOFF_M, is_inside, reference, BodyMaps,
    CollisionStats, ContactKind, ContactParams, Detection, MapView, ParticleView,
};
use tryon::mesh::exact::ExactBody;
use tryon::mesh::import::{load_mesh, Units};
use tryon::mesh::TriMesh;
use tryon::params::{CollisionMode, SimParams};
use tryon::scene::{build_cloth, GarmentSpec};

/// Below this distance (metres) from a map surface two correct Eq. (4) implementations may
/// disagree by rounding (the reference blends with other arithmetic).
const ROUNDING_M: f32 = 1e-6;

/// A draped case: body, its maps, and recorded steps, plus the same steps pushed 4–6 mm into the
/// body (P' inside: the nearest-surface fallback).
struct Case {
    name: &'static str,
    body: TriMesh,
    maps: BodyMaps,
    snaps: Vec<Snapshot>,
    /// The recorded steps lengthened to a large step's size: P' 1–6 cm from P in a
    /// pseudo-random direction (steps into, through and past the body; the bounds by which the
    /// kernel skips walks and slide samples decide on them).
    long: Vec<Snapshot>,
}

fn record(
    name: &'static str,
    body: TriMesh,
    garment: Option<&std::path::Path>,
    map: u32,
    frames: u32,
) -> Case {
    let params = SimParams::default();
    let (cloth, weld) = match garment {
        Some(g) => build_cloth(&GarmentSpec::Pattern(g.to_path_buf()), &body, &params)
            .expect("bundled garment"),
        None => (
            tryon::cloth::sheet::sheet_cloth(&body.aabb(), 4900, &params),
            None,
        ),
    };
    let maps = bake_cpu(&body, params.epsilon_m, map).expect("bake");
    let scene = BenchScene {
        name: name.into(),
        label: name.into(),
        body: body.clone(),
        cloth,
        weld,
        params,
        paper: None,
    };
    let col = DrapeCollider::Plain(Collider::Image(&maps, CollisionMode::Continuous));
    let run = drape(&scene, &col, frames, 3, &mut || {});
    let mut snaps = run.queries.snapshots.clone();
    assert!(!snaps.is_empty(), "{name}: no snapshot recorded");
    let centre = maps.frame.center;
    for s in &run.queries.snapshots {
        let push = |q: Vec3, d: f32| q + (centre - q).normalize_or_zero() * d;
        snaps.push(Snapshot {
            prev: s.pos.iter().map(|&q| push(q, 0.004)).collect(),
            pos: s.pos.iter().map(|&q| push(q, 0.006)).collect(),
            vel: s.vel.clone(),
            pinned: s.pinned.clone(),
        });
    }
    let mut long = Vec::new();
    let mut seed = 0x9e37_79b9u32;
    let mut unit = || {
        seed ^= seed << 13;
        seed ^= seed >> 17;
        seed ^= seed << 5;
        seed as f32 / u32::MAX as f32
    };
    for s in &run.queries.snapshots {
        let prev = s
            .pos
            .iter()
            .map(|&q| {
                let dir = Vec3::new(unit() - 0.5, unit() - 0.5, unit() - 0.5).normalize_or(Vec3::Y);
                q + dir * (0.01 + 0.05 * unit())
            })
            .collect();
        long.push(Snapshot {
            prev,
            pos: s.pos.clone(),
            vel: s.vel.clone(),
            pinned: s.pinned.clone(),
        });
    }
    Case {
        name,
        body,
        maps,
        snaps,
        long,
    }
}

fn sphere() -> &'static Case {
    static C: OnceLock<Case> = OnceLock::new();
    C.get_or_init(|| {
        record(
            "sphere",
            uv_sphere(Vec3::new(0.0, 0.5, 0.0), 0.2, 24, 48),
            None,
            512,
            25,
        )
    })
}

fn mannequin() -> &'static Case {
    static C: OnceLock<Case> = OnceLock::new();
    C.get_or_init(|| {
        let body = load_mesh(&tryon::scene::default_avatar_path(), Units::M)
            .expect("bundled mannequin")
            .mesh;
        let garment = tryon::scene::default_garment_path();
        record("mannequin", body, Some(&garment), 1024, 3)
    })
}

fn params(mode: CollisionMode, slide: bool) -> ContactParams {
    ContactParams {
        mode,
        slide,
        ..ContactParams::from(&SimParams::default())
    }
}

/// Positions, velocities, contact flags and stats after one pass of the kernel through `view`
/// on a fresh copy of `s` (a seventh of the contact flags already set, which it must keep).
fn run_pass<V: MapView>(
    view: &V,
    p: &ContactParams,
    s: &Snapshot,
) -> (Vec<Vec3>, Vec<Vec3>, Vec<bool>, CollisionStats) {
    let (mut pos, mut vel) = (s.pos.clone(), s.vel.clone());
    let mut c: Vec<bool> = (0..s.pos.len()).map(|i| i % 7 == 0).collect();
    let stats = collide_particles_with(
        view,
        p,
        ParticleView {
            prev: &s.prev,
            pos: &mut pos,
            vel: &mut vel,
            pinned: &s.pinned,
            in_contact: &mut c,
        },
    );
    (pos, vel, c, stats)
}

/// [`run_pass`] with floats as bits.
type Answer = (Vec<[u32; 3]>, Vec<[u32; 3]>, Vec<bool>, CollisionStats);

fn answer<V: MapView>(view: &V, p: &ContactParams, s: &Snapshot) -> Answer {
    let (pos, vel, c, stats) = run_pass(view, p, s);
    let bits = |v: &[Vec3]| -> Vec<[u32; 3]> {
        v.iter()
            .map(|q| [q.x.to_bits(), q.y.to_bits(), q.z.to_bits()])
            .collect()
    };
    (bits(&pos), bits(&vel), c, stats)
}

/// The packed view and the plain maps run the same kernel: bit-identical on every recorded
/// step and its lengthened copy, both modes, slide on and off, 1 and 2 threads (the packed
/// view's floor bounds skip walks and slide samples, the plain maps have none: the skips must
/// not change an answer); and the data reach every branch.
fn check_views(case: &Case) {
    let packed = case.maps.packed().expect("map small enough to pack");
    let (mut contacts, mut degenerate) = (0, 0);
    for s in case.snaps.iter().chain(&case.long) {
        assert!(
            s.pos.len() > 2048,
            "too few particles to split over 2 threads"
        );
        for mode in [CollisionMode::Continuous, CollisionMode::Discrete] {
            for slide in [true, false] {
                let p = params(mode, slide);
                let want = with_threads(1, || answer(&case.maps, &p, s)).expect("pool");
                for threads in [1, 2] {
                    let got = with_threads(threads, || answer(packed, &p, s)).expect("pool");
                    assert!(
                        got == want,
                        "{}: {mode:?} slide {slide} {threads} threads: packed differs from plain",
                        case.name
                    );
                }
                contacts += want.3.contacts;
                degenerate += want.3.degenerate;
            }
        }
    }
    assert!(
        contacts > 1000,
        "only {contacts} contacts: not a draped state"
    );
    assert!(degenerate > 100, "only {degenerate} degenerate contacts");
}

#[test]
fn packed_and_plain_views_agree_bit_for_bit_on_a_draped_sphere() {
    check_views(sphere());
}

#[test]
fn packed_and_plain_views_agree_bit_for_bit_on_the_mannequin_tshirt() {
    check_views(mannequin());
}

/// Every point of the recorded steps (P' and P, and the pushed-in copies): the kernel's Eq. (4)
/// and the reference's agree wherever the point is farther than a rounding error from both
/// surfaces; many points are inside.
#[test]
fn inside_test_agrees_with_the_reference_on_recorded_steps() {
    for case in [sphere(), mannequin()] {
        let (mut inside, mut checked, mut near) = (0usize, 0usize, 0usize);
        for s in &case.snaps {
            for &p in s.prev.iter().chain(&s.pos) {
                let want = reference::inside(&case.maps, p);
                if reference::margin_m(&case.maps, p) < ROUNDING_M {
                    near += 1;
                    continue;
                }
                checked += 1;
                inside += want as usize;
                assert_eq!(
                    is_inside(&case.maps, p),
                    want,
                    "{}: {p} (kernel vs reference)",
                    case.name
                );
                assert_eq!(is_inside(case.maps.packed().expect("packed"), p), want);
            }
        }
        eprintln!(
            "{}: {checked} points checked, {inside} inside, {near} within rounding",
            case.name
        );
        assert!(inside > 1000, "{}: only {inside} inside", case.name);
        // resting particles sit within microns of the surface; most points are still clear
        assert!(near * 20 < checked, "{}: {near} near a surface", case.name);
    }
}

/// Particles that start outside and end inside (by the reference): the kernel's swept contact
/// is where dense sampling of P'→P (512 samples, Eq. 4 at each) first finds the particle
/// inside: between the last outside sample and the first inside one, backed off by
/// `BACKOFF_M`, within the walk's probe (1e-3 of the segment); and its contact point is
/// outside.
#[test]
fn swept_contacts_are_where_dense_sampling_first_enters() {
    const SAMPLES: usize = 512;
    for case in [sphere(), mannequin()] {
        let m = &case.maps;
        let (mut swept, mut off, mut other) = (0usize, 0usize, 0usize);
        for s in &case.snaps {
            for i in 0..s.pos.len() {
                let (prev, p) = (s.prev[i], s.pos[i]);
                let clear = |q| reference::margin_m(m, q) >= ROUNDING_M;
                if s.pinned[i]
                    || !clear(prev)
                    || !clear(p)
                    || reference::inside(m, prev)
                    || !reference::inside(m, p)
                {
                    continue;
                }
                let Some(t_ref) = reference::first_inside(m, prev, p, SAMPLES) else {
                    unreachable!("P is inside");
                };
                let Detection::Inside(c) = detect(m, CollisionMode::Continuous, prev, p) else {
                    panic!(
                        "{}: {prev} -> {p} ends inside, kernel says outside",
                        case.name
                    );
                };
                if c.kind != ContactKind::Swept {
                    other += 1;
                    continue;
                }
                swept += 1;
                // in metres along the segment: the kernel's point is backed off from the
                // crossing by BACKOFF_M, which lies between the last outside sample and the
                // first inside one (give or take the walk's probe, 1e-3 of the segment)
                let len = (p - prev).length();
                let slack = 1e-3 * len + 1e-6;
                let at = c.t * len;
                let (lo, hi) = ((t_ref - 1.0 / SAMPLES as f32) * len, t_ref * len);
                if at > hi + slack || at < lo - 2.0 * BACKOFF_M - slack {
                    off += 1;
                }
                assert!(
                    !reference::inside(m, c.point) || reference::margin_m(m, c.point) < ROUNDING_M,
                    "{}: contact {} of {prev} -> {p} is inside",
                    case.name,
                    c.point
                );
            }
        }
        eprintln!(
            "{}: {swept} swept contacts, {off} off the dense first entry, {other} by fallback",
            case.name
        );
        assert!(swept > 200, "{}: only {swept} swept contacts", case.name);
        assert!(
            off * 200 <= swept,
            "{}: {off} of {swept} swept contacts are off the dense first entry",
            case.name
        );
    }
}

/// After one pass of the kernel (through the packed view, as `collide_particles` runs it) on
/// every recorded step (both modes, slide on and off)
/// no particle is inside by the reference's Eq. (4), and by the exact judge on the ε-offset
/// mesh none is deeper than one map pixel (the maps see the surface to a pixel).
#[test]
fn no_particle_ends_inside_by_the_reference_or_the_exact_judge() {
    for case in [sphere(), mannequin()] {
        let m = &case.maps;
        let eps = SimParams::default().epsilon_m;
        let exact = ExactBody::new(&case.body.offset(eps));
        let px = m.frame.pixel_m(m.size);
        let packed = m.packed().expect("map small enough to pack");
        let (mut free, mut deep, mut worst) = (0usize, 0usize, 0.0f32);
        for s in &case.snaps {
            for mode in [CollisionMode::Continuous, CollisionMode::Discrete] {
                for slide in [true, false] {
                    let (pos, ..) = run_pass(packed, &params(mode, slide), s);
                    for (i, &q) in pos.iter().enumerate() {
                        if s.pinned[i] {
                            continue;
                        }
                        free += 1;
                        assert!(
                            !reference::inside(m, q) || reference::margin_m(m, q) < ROUNDING_M,
                            "{}: {mode:?} slide {slide}: particle {i} ends inside at {q}",
                            case.name
                        );
                        if exact.is_inside(q) {
                            let d = exact.distance(q);
                            worst = worst.max(d);
                            deep += (d > px) as usize;
                        }
                    }
                }
            }
        }
        eprintln!(
            "{}: {free} particles, {deep} inside the exact body deeper than a pixel ({px} m), deepest {worst} m",
            case.name
        );
        assert!(
            deep == 0 && worst <= px,
            "{}: {deep} of {free} particles deeper than a pixel in the exact body (deepest {worst} m)",
            case.name
        );
    }
}
