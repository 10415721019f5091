//! The optimised collision pass against the straightforward reference, bit for bit, on recorded
//! drapes (uses the bench harness, so it lives with the tools, not in the core).
use glam::Vec3;
use std::path::Path;
use tryon::bake::bake_cpu;
use tryon::bench::perf::with_threads;
use tryon::bench::queries::{drape, BenchScene, DrapeCollider, Snapshot};
use tryon::bench::Collider;
use tryon::body::shapes::uv_sphere;
use tryon::collide::reference::{collide_particles_reference, CollideFn};
use tryon::collide::{BodyMaps, CollisionStats};
use tryon::mesh::import::{load_mesh, Units};
use tryon::mesh::TriMesh;
use tryon::params::CollisionMode;
use tryon::params::SimParams;
use tryon::scene::{build_cloth, GarmentSpec};

/// Positions, velocities, contact flags and stats of one pass, floats as bits.
type Answer = (Vec<[u32; 3]>, Vec<[u32; 3]>, Vec<bool>, CollisionStats);

fn answer(
    f: CollideFn,
    maps: &BodyMaps,
    mode: CollisionMode,
    slide: bool,
    p: &SimParams,
    s: &Snapshot,
) -> Answer {
    let (mut pos, mut vel) = (s.pos.clone(), s.vel.clone());
    let mut c: Vec<bool> = (0..s.pos.len()).map(|i| i % 7 == 0).collect();
    let stats = f(
        maps,
        mode,
        p.friction,
        p.restitution,
        slide,
        &s.prev,
        &mut pos,
        &mut vel,
        &s.pinned,
        &mut c,
    );
    let bits = |v: &[Vec3]| -> Vec<[u32; 3]> {
        v.iter()
            .map(|q| [q.x.to_bits(), q.y.to_bits(), q.z.to_bits()])
            .collect()
    };
    (bits(&pos), bits(&vel), c, stats)
}

/// Drapes a sheet (or `garment`) on `body` and checks the optimised pass against the reference, with 1
/// and 2 threads, in both modes, with and without sliding, on the recorded steps and on
/// the same steps pushed into the body (P' inside: the nearest-surface fallback).
fn check_equivalence(body: TriMesh, garment: Option<&Path>, map_size: u32, frames: u32) {
    let params = SimParams::default();
    let (cloth, weld) = match garment {
        Some(g) => build_cloth(&GarmentSpec::Pattern(g.to_path_buf()), &body, &params)
            .expect("bundled garment"),
        None => (
            tryon::cloth::sheet::sheet_cloth(&body.aabb(), 4900, &params),
            None,
        ),
    };
    let maps = bake_cpu(&body, params.epsilon_m, map_size).expect("bake");
    let scene = BenchScene {
        name: "equivalence".into(),
        label: "equivalence".into(),
        body,
        cloth,
        weld,
        params: params.clone(),
        paper: None,
    };
    let col = DrapeCollider::Plain(Collider::Image(&maps, CollisionMode::Continuous));
    let run = drape(&scene, &col, frames, 3, &mut || {});
    let mut snaps = run.queries.snapshots.clone();
    assert!(!snaps.is_empty());
    let centre = maps.frame.center;
    for s in run.queries.snapshots.iter() {
        let push = |q: Vec3, d: f32| q + (centre - q).normalize_or_zero() * d;
        snaps.push(Snapshot {
            prev: s.pos.iter().map(|&q| push(q, 0.004)).collect(),
            pos: s.pos.iter().map(|&q| push(q, 0.006)).collect(),
            vel: s.vel.clone(),
            pinned: s.pinned.clone(),
        });
    }
    let (mut contacts, mut degenerate) = (0, 0);
    for s in &snaps {
        assert!(
            s.pos.len() > 2048,
            "too few particles to split over 2 threads"
        );
        for mode in [CollisionMode::Continuous, CollisionMode::Discrete] {
            for slide in [true, false] {
                let want = answer(collide_particles_reference, &maps, mode, slide, &params, s);
                for threads in [1, 2] {
                    let got = with_threads(threads, || {
                        answer(
                            tryon::collide::collide_particles,
                            &maps,
                            mode,
                            slide,
                            &params,
                            s,
                        )
                    })
                    .expect("pool");
                    assert!(
                        got == want,
                        "{mode:?} slide {slide} {threads} threads: differs from the reference"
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
fn optimised_pass_is_bit_identical_to_the_reference_on_a_draped_sphere() {
    check_equivalence(
        uv_sphere(Vec3::new(0.0, 0.5, 0.0), 0.2, 24, 48),
        None,
        512,
        25,
    );
}

#[test]
fn optimised_pass_is_bit_identical_to_the_reference_on_the_mannequin_tshirt() {
    let path = tryon::scene::default_avatar_path();
    let body = load_mesh(&path, Units::M).expect("bundled mannequin").mesh;
    let garment = tryon::scene::default_garment_path();
    check_equivalence(body, Some(&garment), 1024, 3);
}
