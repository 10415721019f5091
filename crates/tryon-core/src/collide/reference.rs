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
