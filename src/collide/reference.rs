//! The straightforward serial collision pass, kept (with the same rules as the optimised pass) as the unoptimised baseline: the
//! `tryon perf` area `collide` times it beside the optimised [`super::collide_particles`], and
//! the equivalence tests check that the optimised pass gives bit-identical results.

use super::detect::{detect, ContactKind, Detection};
use super::{response, BodyMaps, CollisionStats};
use crate::params::CollisionMode;
use glam::Vec3;

/// The signature shared by [`super::collide_particles`] and [`collide_particles_reference`]
/// (for benchmarks and tests that run both).
pub type CollideFn = fn(
    &BodyMaps,
    CollisionMode,
    f32,
    f32,
    bool,
    &[Vec3],
    &mut [Vec3],
    &mut [Vec3],
    &[bool],
    &mut [bool],
) -> CollisionStats;

/// The unoptimised baseline of [`super::collide_particles`] (same signature, same results):
/// one particle after the other through [`detect`] and the response of [`response`].
/// Kept for benchmarks and equivalence tests; the simulation uses the optimised pass.
#[allow(clippy::too_many_arguments)]
pub fn collide_particles_reference(
    maps: &BodyMaps,
    mode: CollisionMode,
    friction: f32,
    restitution: f32,
    slide: bool,
    prev: &[Vec3],
    pos: &mut [Vec3],
    vel: &mut [Vec3],
    pinned: &[bool],
    in_contact: &mut [bool],
) -> CollisionStats {
    let mut stats = CollisionStats::default();
    let bbox = maps.frame.aabb();
    for i in 0..pos.len() {
        // continuous mode: a particle that ends outside the body box may still have crossed
        // it during the step (a 20 m/s drop through a plate only millimetres thick)
        let relevant = bbox.contains(pos[i])
            || (mode == CollisionMode::Continuous
                && super::segment_meets_box(prev[i], pos[i], &bbox));
        if pinned[i] || !relevant {
            continue;
        }
        if let Detection::Inside(mut c) = detect(maps, mode, prev[i], pos[i]) {
            // A swept contact means the particle moved into the body; a normal that says it
            // moved out (Vassilev's front/back choice on a body whose box centre is not its
            // middle, or a silhouette pixel) would let Eq. (5) keep the inward velocity step
            // after step while the position is held: use the reverse motion instead.
            let motion = pos[i] - prev[i];
            if c.kind != ContactKind::NearestZ
                && motion.dot(c.normal) >= 0.0
                && motion.length_squared() > 0.0
            {
                c.normal = -motion.normalize();
            }
            if slide && mode == CollisionMode::Continuous {
                let (q, stuck) = response::slide(maps, c.point, pos[i], c.normal, friction);
                pos[i] = q;
                vel[i] = if stuck {
                    response::stick(vel[i], c.normal, restitution)
                } else {
                    response::respond(vel[i], c.normal, friction, restitution)
                };
            } else {
                pos[i] = c.point;
                vel[i] = response::respond(vel[i], c.normal, friction, restitution);
            }
            in_contact[i] = true;
            stats.contacts += 1;
            if c.kind == ContactKind::NearestZ {
                stats.degenerate += 1;
            }
        }
    }
    stats
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bake::bake_cpu;
    use crate::bench::perf::with_threads;
    use crate::bench::queries::{drape, BenchScene, DrapeCollider, Snapshot};
    use crate::bench::Collider;
    use crate::body::shapes::uv_sphere;
    use crate::mesh::import::{load_mesh, Units};
    use crate::mesh::TriMesh;
    use crate::params::SimParams;
    use crate::scene::{build_cloth, GarmentSpec};
    use std::path::Path;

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
                crate::cloth::sheet::sheet_cloth(&body.aabb(), 4900, &params),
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
                                super::super::collide_particles,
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
        let path = crate::scene::default_avatar_path();
        let body = load_mesh(&path, Units::M).expect("bundled mannequin").mesh;
        let garment = crate::scene::default_garment_path();
        check_equivalence(body, Some(&garment), 1024, 3);
    }
}
