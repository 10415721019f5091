//! `tryon bench`: run time against error of the image-space collision methods (continuous, the
//! paper; discrete, Vassilev; layered, the paper's detection through the layered maps with
//! their side view) and an exact mesh reference, on query sets recorded from real
//! drapes, beside the paper's Tables 1 and 2 (issue #7).
//!
//! - [`exact_ref`]: the exact continuous segment-against-mesh reference (the paper's RAPID row);
//! - [`queries`]: the benchmark scenes, a drape driver that mirrors `Simulation::step_frame`
//!   for any [`Method`], and the recorded `(P', P)` query sets;
//! - [`run`]: the measurements, `results.csv` and `results.md`;
//! - [`perf`]: `tryon perf`, throughput of the hot paths against their straightforward versions;
//! - [`plot`]: the PNG plots (drawn with `image`, text with the bundled Hack font).

pub mod exact_ref;
pub mod perf;
pub mod perf_bake;
pub mod perf_cloth;
pub mod perf_collide;
pub mod perf_drape;
pub mod perf_integrator;
pub mod perf_layers;
pub mod perf_scene;
pub mod perf_self;
pub mod perf_side;
pub mod plot;
pub mod queries;
pub mod run;

pub use exact_ref::ExactRef;
pub use run::{run_bench, BenchConfig, BenchResults, Row};

use crate::collide::{
    response, BodyMaps, CollisionStats, ContactKind, ContactParams, Detection, ParticleView,
};
use crate::params::{CollisionMode, SimParams};
use glam::Vec3;

/// A collision method the benchmark compares.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Method {
    /// The paper's continuous image-space detection (modified DDA).
    Continuous,
    /// Vassilev et al.'s non-continuous image-space detection (back to P').
    Discrete,
    /// The exact mesh reference of [`exact_ref`].
    Exact,
    /// The paper's continuous detection through the layered maps with their side view (issue
    /// 17, `bake::layers`, `bake::side`): what `tryon drape` and the viewer collide with. At the
    /// main map size only; not in [`Method::ALL`].
    Layered,
}

impl Method {
    /// All methods, in table order.
    pub const ALL: [Method; 3] = [Method::Continuous, Method::Discrete, Method::Exact];

    /// Name in the CSV (`continuous`, `discrete`, `exact`).
    pub fn name(self) -> &'static str {
        match self {
            Method::Continuous => "continuous",
            Method::Discrete => "discrete",
            Method::Exact => "exact",
            Method::Layered => "layered",
        }
    }

    /// The image-space mode, None for the exact reference.
    pub fn mode(self) -> Option<CollisionMode> {
        match self {
            Method::Continuous => Some(CollisionMode::Continuous),
            Method::Discrete => Some(CollisionMode::Discrete),
            Method::Exact => None,
            Method::Layered => Some(CollisionMode::Continuous),
        }
    }
}

/// A collider that answers the query `(P', P) → Detection` (all three methods share it).
pub enum Collider<'a> {
    /// Image-space detection on baked maps.
    Image(&'a BodyMaps, CollisionMode),
    /// The exact reference.
    Exact(&'a ExactRef),
    /// Continuous detection through layered maps.
    Layered(&'a crate::bake::LayeredMaps),
}

impl Collider<'_> {
    /// Detection for a particle that moved from `prev` to `p`.
    #[inline]
    pub fn detect(&self, prev: Vec3, p: Vec3) -> Detection {
        match self {
            Collider::Image(maps, mode) => crate::collide::detect(*maps, *mode, prev, p),
            Collider::Exact(e) => e.detect(prev, p),
            Collider::Layered(l) => l.detect(CollisionMode::Continuous, prev, p),
        }
    }

    /// Detection and Eq. (5) response on every free particle: `collide::collide_particles` for
    /// the image-space methods (the production code path, honouring `p.slide`), the same loop
    /// around [`ExactRef::detect`] for the exact reference (pure `P ← C_p`: its surface is
    /// smooth, so it needs no sliding).
    pub fn collide(
        &self,
        p: &SimParams,
        prev: &[Vec3],
        pos: &mut [Vec3],
        vel: &mut [Vec3],
        pinned: &[bool],
        in_contact: &mut [bool],
    ) -> CollisionStats {
        let view = ParticleView {
            prev,
            pos,
            vel,
            pinned,
            in_contact,
        };
        let with_mode = |mode| ContactParams {
            mode,
            ..ContactParams::from(p)
        };
        match self {
            Collider::Image(maps, mode) => {
                crate::collide::collide_particles(maps, &with_mode(*mode), view)
            }
            Collider::Exact(e) => collide_exact(e, false, &ContactParams::from(p), view),
            Collider::Layered(l) => l.collide(&with_mode(CollisionMode::Continuous), view),
        }
    }
}

/// The exact counterpart of `collide::collide_particles`. With `swept_only` the winding number
/// is skipped ([`ExactRef::detect_swept_only`], for the exact drape driver).
/// Uses the friction and restitution of `params` (never slides, see [`Collider::collide`]).
pub fn collide_exact(
    e: &ExactRef,
    swept_only: bool,
    params: &ContactParams,
    particles: ParticleView<'_>,
) -> CollisionStats {
    let ParticleView {
        prev,
        pos,
        vel,
        pinned,
        in_contact,
    } = particles;
    let (friction, restitution) = (params.friction, params.restitution);
    let mut stats = CollisionStats::default();
    for i in 0..pos.len() {
        if pinned[i] || !e.aabb.contains(pos[i]) {
            continue;
        }
        let d = if swept_only {
            e.detect_swept_only(prev[i], pos[i])
        } else {
            e.detect(prev[i], pos[i])
        };
        if let Detection::Inside(c) = d {
            pos[i] = c.point;
            vel[i] = response::respond(vel[i], c.normal, friction, restitution);
            in_contact[i] = true;
            stats.contacts += 1;
            if c.kind == ContactKind::NearestZ {
                stats.degenerate += 1;
            }
        }
    }
    stats
}
