//! A side camera pair for the layered maps (issue 17): where the front and back cameras see a
//! surface edge-on (the soles beside a trouser hem, the sides of fingers), their maps cannot
//! tell a point just under that surface from one outside it, however many layers they keep.
//! A second pair of layered maps, baked with the body turned a quarter turn about the vertical
//! (so its side faces the front camera), sees those surfaces face-on.
//!
//! The bake finds where it is needed: points sampled on the body surface and pushed 1-10 mm
//! inward ([`surface_probes`]) are tested with the front/back layered maps, and each one they
//! call outside that the exact mesh judge calls inside marks its tile of the front image
//! ([`TILE`] pixels, dilated by one tile). A body with no such miss gets no side view and pays
//! nothing (the bundled mannequin). The collision runs the same kernel on the side maps, in the
//! turned frame, for the particles whose step touches a marked tile, after the front/back
//! pass ([`SideView::collide`]); a point is inside when either view says so.
//!
//! Measured (`tryon perf --only side`, BENCHMARKS.md): on the MakeHuman bodies the front/back
//! maps miss 1.1-1.4 % of such points, the two views together 0.015-0.022 %.

use super::layers::{bake_layered, LayeredMaps, TILE};
use super::BakeError;
use crate::collide::frame::{BodyFrame, Side};
use crate::collide::{CollisionStats, ContactParams, Detection, ParticleView};
use crate::mesh::exact::ExactBody;
use crate::mesh::{Aabb, TriMesh};
use glam::{Quat, Vec3};
use rayon::prelude::*;

/// Depths of the probe points under (or beyond the ε offset over) the body surface, metres.
pub const PROBE_DEPTH_M: (f32, f32) = (0.001, 0.010);

/// Probe points the bake samples to find where the front/back maps miss the inside.
pub const BAKE_PROBES: usize = 100_000;

/// The rotation from world space into the side view's frame: a quarter turn about +y, so the
/// body's side faces the front camera.
pub fn turn() -> Quat {
    Quat::from_rotation_y(std::f32::consts::FRAC_PI_2)
}

/// `body` turned by [`turn`].
pub fn turned(body: &TriMesh) -> TriMesh {
    let q = turn();
    TriMesh::new(
        body.positions.iter().map(|&p| q * p).collect(),
        body.triangles.clone(),
    )
}

/// `n` area-weighted samples of `body`'s surface pushed along their face normal by a depth in
/// [`PROBE_DEPTH_M`]: inward for `sign` −1, outward (`eps_m` more, beyond the ε offset) for
/// `sign` +1. Not judged: the caller keeps the ones the exact judge places where it wants.
/// Deterministic (a fixed xorshift seed per `n` and `sign`).
pub fn surface_probes(body: &TriMesh, n: usize, sign: f32, eps_m: f32) -> Vec<Vec3> {
    let mut seed = 0x9e37_79b9_u64 ^ (n as u64) ^ (((sign > 0.0) as u64) << 33);
    let mut rnd = move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 40) as f32 / (1u64 << 24) as f32
    };
    // cumulative triangle areas, for picking a triangle in proportion to its area
    let cum: Vec<f32> = body
        .triangles
        .iter()
        .scan(0.0f32, |s, t| {
            let [a, b, c] = t.map(|i| body.positions[i as usize]);
            *s += 0.5 * (b - a).cross(c - a).length();
            Some(*s)
        })
        .collect();
    let total = cum.last().copied().unwrap_or(0.0);
    let mut out = Vec::with_capacity(n);
    if total.is_nan() || total <= 0.0 {
        return out;
    }
    let mut tries = 0;
    while out.len() < n && tries < 4 * n {
        tries += 1;
        let r = rnd() * total;
        let t = cum.partition_point(|&c| c < r).min(cum.len() - 1);
        let [a, b, c] = body.triangles[t].map(|i| body.positions[i as usize]);
        let nrm = (b - a).cross(c - a).normalize_or_zero();
        if nrm == Vec3::ZERO {
            continue;
        }
        let (mut u, mut v) = (rnd(), rnd());
        if u + v > 1.0 {
            (u, v) = (1.0 - u, 1.0 - v);
        }
        let mut depth = PROBE_DEPTH_M.0 + rnd() * (PROBE_DEPTH_M.1 - PROBE_DEPTH_M.0);
        if sign > 0.0 {
            depth += eps_m;
        }
        out.push(a + u * (b - a) + v * (c - a) + sign * depth * nrm);
    }
    out
}

/// What the side bake found.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SideStats {
    /// Probe points sampled under the surface.
    pub probes: usize,
    /// Of them, inside by the exact judge and outside by the front/back layered maps.
    pub missed_front: usize,
    /// Of those, outside by the side maps too.
    pub missed_both: usize,
    /// Front-image tiles where the side view runs.
    pub tiles: usize,
}

/// Layered maps of the turned body and the front-image tiles where they are read.
#[derive(Debug, Clone)]
pub struct SideView {
    /// World → side-view frame ([`turn`]).
    turn: Quat,
    /// Layered maps of the body turned by `turn`.
    pub maps: LayeredMaps,
    /// Per [`TILE`]-pixel tile of the front image (the front/back maps' frame), row-major
    /// `tiles × tiles`: the side view runs for steps that touch it.
    need: Vec<bool>,
    tiles: usize,
    /// The front/back maps' frame and size, for the tile of a world point.
    frame: BodyFrame,
    size: u32,
    /// World box of the marked tiles' probe points, padded by a tile.
    need_box: Aabb,
    /// What the bake found.
    pub stats: SideStats,
}

/// Bakes the side view of `body` (offset `eps_m` metres, `map_size` pixels) for the front/back
/// layered maps `front` of the same body and offset, or None when `front` misses none of
/// [`BAKE_PROBES`] points under the surface (the side view would add nothing). Errors as
/// [`bake_layered`].
pub fn bake_side(
    body: &TriMesh,
    eps_m: f32,
    map_size: u32,
    front: &LayeredMaps,
) -> Result<Option<SideView>, BakeError> {
    bake_side_with(body, eps_m, map_size, front, |t| {
        bake_layered(t, eps_m, map_size)
    })
}

/// [`bake_side`] with the turned body's layered maps baked by `bake_turned` (the GPU baker's
/// depth peeling, or [`bake_layered`]), at the same offset and size.
pub fn bake_side_with<E: From<BakeError>>(
    body: &TriMesh,
    eps_m: f32,
    map_size: u32,
    front: &LayeredMaps,
    bake_turned: impl FnOnce(&TriMesh) -> Result<LayeredMaps, E>,
) -> Result<Option<SideView>, E> {
    let probes = surface_probes(body, BAKE_PROBES, -1.0, eps_m);
    // the exact judge only for the points the maps call outside (about 1 % on a human body)
    let outside: Vec<Vec3> = probes
        .par_iter()
        .copied()
        .filter(|&p| !front.is_inside(p))
        .collect();
    if outside.is_empty() {
        return Ok(None);
    }
    let exact = ExactBody::new(body);
    let missed: Vec<Vec3> = outside
        .par_iter()
        .copied()
        .filter(|&p| exact.is_inside(p))
        .collect();
    if missed.is_empty() {
        return Ok(None);
    }
    let maps = bake_turned(&turned(body))?;
    let frame = front.slabs[0].frame;
    let size = map_size as usize;
    let tiles = size.div_ceil(TILE);
    let mut need = vec![false; tiles * tiles];
    let mut need_box = Aabb::EMPTY;
    let q = turn();
    let mut stats = SideStats {
        probes: probes.len(),
        missed_front: missed.len(),
        ..SideStats::default()
    };
    for &p in &missed {
        stats.missed_both += !maps.is_inside(q * p) as usize;
        let Some((tx, ty)) = tile_of(&frame, map_size, tiles, p) else {
            continue;
        };
        need_box.grow(p);
        for y in ty.saturating_sub(1)..(ty + 2).min(tiles) {
            for x in tx.saturating_sub(1)..(tx + 2).min(tiles) {
                need[y * tiles + x] = true;
            }
        }
    }
    stats.tiles = need.iter().filter(|&&t| t).count();
    let need_box = need_box.padded(2.0 * TILE as f32 * frame.pixel_m(map_size));
    Ok(Some(SideView {
        turn: q,
        maps,
        need,
        tiles,
        frame,
        size: map_size,
        need_box,
        stats,
    }))
}

/// The front-image tile of world point `p`, or None outside the map.
fn tile_of(frame: &BodyFrame, size: u32, tiles: usize, p: Vec3) -> Option<(usize, usize)> {
    let i = frame.to_side_image(p, Side::Front, size);
    let (x, y) = (i.x / TILE as f32, i.y / TILE as f32);
    let t = tiles as f32;
    (x >= 0.0 && y >= 0.0 && x < t && y < t).then_some((x as usize, y as usize))
}

impl SideView {
    /// Is world point `p` inside the body as the side view sees it, where the collision reads
    /// the side view (a marked tile; elsewhere false).
    pub fn is_inside(&self, p: Vec3) -> bool {
        self.needed(p, p) && self.maps.is_inside(self.turn * p)
    }

    /// True when the step `a → b` (world metres) touches a marked tile: an end lies in one, or
    /// a step longer than a tile meets the marked tiles' box.
    fn needed(&self, a: Vec3, b: Vec3) -> bool {
        if !crate::collide::segment_meets_box(a, b, &self.need_box) {
            return false;
        }
        let marked = |p: Vec3| {
            tile_of(&self.frame, self.size, self.tiles, p)
                .is_some_and(|(x, y)| self.need[y * self.tiles + x])
        };
        let long = self.frame.to_side_image(b, Side::Front, self.size)
            - self.frame.to_side_image(a, Side::Front, self.size);
        long.truncate().abs().max_element() >= TILE as f32 || marked(a) || marked(b)
    }

    /// Detection and response through the side maps for the free particles whose step
    /// `prev → pos` touches a marked tile: gathered, turned into the side frame, run through
    /// the layered maps' collision (the same kernel), turned back and scattered (only the
    /// particles that collided change, so the others keep their bits).
    pub fn collide(&self, params: &ContactParams, particles: ParticleView<'_>) -> CollisionStats {
        let ParticleView {
            prev,
            pos,
            vel,
            pinned,
            in_contact,
        } = particles;
        let idx: Vec<usize> = (0..pos.len())
            .into_par_iter()
            .filter(|&i| !pinned[i] && self.needed(prev[i], pos[i]))
            .collect();
        if idx.is_empty() {
            return CollisionStats::default();
        }
        super::layers::collide_gathered(&idx, Some(self.turn), prev, pos, vel, in_contact, |v| {
            self.maps.collide(params, v)
        })
        .0
    }

    /// The side view's detection of one step `prev → p` (world metres) where the collision
    /// reads it (a step touching a marked tile; elsewhere Outside), with the contact turned back
    /// into world space.
    pub fn detect(&self, mode: crate::params::CollisionMode, prev: Vec3, p: Vec3) -> Detection {
        if !self.needed(prev, p) {
            return Detection::Outside;
        }
        match self.maps.detect(mode, self.turn * prev, self.turn * p) {
            Detection::Inside(mut c) => {
                let back = self.turn.inverse();
                c.point = back * c.point;
                c.normal = back * c.normal;
                Detection::Inside(c)
            }
            Detection::Outside => Detection::Outside,
        }
    }
}
