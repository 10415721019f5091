//! Image-space collision between cloth particles and the body (paper §2).

pub mod detect;
mod fast;
pub mod frame;
pub mod ground;
pub mod maps;
pub mod preview;
pub mod reference;
pub mod response;

pub use detect::{detect, is_inside, Contact, ContactKind, Detection};
pub use frame::{BodyFrame, ImagePoint, Side};
pub use maps::BodyMaps;

use crate::params::CollisionMode;
use glam::Vec3;
use rayon::prelude::*;

/// Counters of one collision pass.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct CollisionStats {
    /// Particles found inside the body and moved to a contact.
    pub contacts: usize,
    /// Of those, contacts resolved by the ±z fallback (P' already inside).
    pub degenerate: usize,
}

/// Particles per parallel work item: large enough that the per-chunk overhead is small, small
/// enough that two threads balance on a 20k-particle garment.
const CHUNK: usize = 1024;

/// True when the segment `a → b` meets the box (slab test).
#[inline]
pub(crate) fn segment_meets_box(a: Vec3, b: Vec3, bx: &crate::mesh::Aabb) -> bool {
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
///
/// Runs in parallel on the current rayon pool, in chunks of particles; every particle's answer
/// depends only on its own state and the maps, so the result is bit-identical whatever the
/// thread count, and bit-identical to the straightforward
/// [`reference::collide_particles_reference`] (see [`fast`] for what differs in the code).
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
    let n = pos.len();
    assert!(
        prev.len() == n && vel.len() == n && pinned.len() == n && in_contact.len() == n,
        "collide_particles: prev/pos/vel/pinned/in_contact lengths differ"
    );
    let look = fast::Lookup::new(maps);
    let chunk = |start: usize, pos: &mut [Vec3], vel: &mut [Vec3], contact: &mut [bool]| {
        let mut stats = CollisionStats::default();
        let prev = &prev[start..start + pos.len()];
        let pinned = &pinned[start..start + pos.len()];
        // pass 1: Eq. (4), in two sweeps over the chunk: the near side for every free particle
        // in the box (independent reads that overlap), then the far side for those still in
        let mut inside = [false; CHUNK];
        for (i, flag) in inside.iter_mut().enumerate().take(pos.len()) {
            *flag = !pinned[i] && look.in_box(pos[i]) && look.inside_near_side(pos[i]);
        }
        for (i, flag) in inside.iter_mut().enumerate().take(pos.len()) {
            if *flag {
                *flag = look.inside_far_side(pos[i]);
            }
        }
        // pass 2: contact and response for the particles found inside; in continuous mode a
        // long step that ends outside may have passed through a thin part (a 20 m/s drop
        // through a plate only millimetres thick), see `detect::detect`
        for i in 0..pos.len() {
            if !inside[i] {
                if mode == CollisionMode::Continuous && !pinned[i] {
                    if let Some(degenerate) = look.collide_passing(
                        friction,
                        restitution,
                        slide,
                        prev[i],
                        &mut pos[i],
                        &mut vel[i],
                    ) {
                        contact[i] = true;
                        stats.contacts += 1;
                        stats.degenerate += degenerate as usize;
                    }
                }
                continue;
            }
            let degenerate = look.collide_inside(
                mode,
                friction,
                restitution,
                slide,
                prev[i],
                &mut pos[i],
                &mut vel[i],
            );
            contact[i] = true;
            stats.contacts += 1;
            stats.degenerate += degenerate as usize;
        }
        stats
    };
    let add = |a: CollisionStats, b: CollisionStats| CollisionStats {
        contacts: a.contacts + b.contacts,
        degenerate: a.degenerate + b.degenerate,
    };
    if n <= CHUNK || rayon::current_num_threads() == 1 {
        return pos
            .chunks_mut(CHUNK)
            .zip(vel.chunks_mut(CHUNK))
            .zip(in_contact.chunks_mut(CHUNK))
            .enumerate()
            .map(|(k, ((p, v), c))| chunk(k * CHUNK, p, v, c))
            .fold(CollisionStats::default(), add);
    }
    pos.par_chunks_mut(CHUNK)
        .zip(vel.par_chunks_mut(CHUNK))
        .zip(in_contact.par_chunks_mut(CHUNK))
        .enumerate()
        .map(|(k, ((p, v), c))| chunk(k * CHUNK, p, v, c))
        .reduce(CollisionStats::default, add)
}
