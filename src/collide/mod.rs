//! Image-space collision between cloth particles and the body (paper §2).

pub mod detect;
pub mod frame;
pub mod maps;
pub mod preview;
pub mod response;

pub use detect::{detect, is_inside, Contact, ContactKind, Detection};
pub use frame::{BodyFrame, ImagePoint, Side};
pub use maps::BodyMaps;

use crate::params::CollisionMode;
use glam::Vec3;

/// Counters of one collision pass.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct CollisionStats {
    /// Particles found inside the body and moved to a contact.
    pub contacts: usize,
    /// Of those, contacts resolved by the ±z fallback (P' already inside).
    pub degenerate: usize,
}

/// True when the segment `a → b` meets the box (slab test).
#[inline]
fn segment_meets_box(a: Vec3, b: Vec3, bx: &crate::mesh::Aabb) -> bool {
    let d = b - a;
    let (mut t0, mut t1) = (0.0f32, 1.0f32);
    for k in 0..3 {
        if d[k].abs() < 1e-12 {
            if a[k] < bx.min[k] || a[k] > bx.max[k] {
                return false;
            }
            continue;
        }
        let (mut u, mut v) = ((bx.min[k] - a[k]) / d[k], (bx.max[k] - a[k]) / d[k]);
        if u > v {
            std::mem::swap(&mut u, &mut v);
        }
        t0 = t0.max(u);
        t1 = t1.min(v);
        if t0 > t1 {
            return false;
        }
    }
    true
}

/// Runs detection and response (Eq. 4, §2.4, Eq. 5) on every free particle. With `slide`
/// (continuous mode only) the particle keeps the tangential part of its remaining motion, see
/// [`response::slide`].
/// `prev` holds P' (positions before the step), `pos`/`vel` the predicted state, updated in
/// place. `in_contact[i]` is set when particle `i` collided in this pass.
#[allow(clippy::too_many_arguments)]
pub fn collide_particles(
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
            || (mode == CollisionMode::Continuous && segment_meets_box(prev[i], pos[i], &bbox));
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
