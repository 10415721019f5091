//! An independent judge of the collision kernel that shares none of its code: Eq. (4) evaluated
//! straight from the map arrays (library `floor`, bilinear weights as products, no map view),
//! and the P'→P segment sampled densely instead of walked. It is slow (every sample is a full
//! inside test) and exact only to its sampling step, which is what makes it a check: a wrong
//! walk, slide or inside rule in the kernel disagrees with it, and a shared bug cannot hide.
//! Tests compare the kernel with it (and with the exact mesh judge, `mesh::exact`).

use super::frame::Side;
use super::maps::{BodyMaps, FAR};
use glam::Vec3;

/// Normalised depth of the surface one map sees at image point `(x, y)` (pixels), or None
/// where the pixel holding the point is empty: the bilinear blend of the four pixel centres
/// around the point when all four are covered, else the pixel's own depth.
pub fn surface(maps: &BodyMaps, side: Side, x: f32, y: f32) -> Option<f32> {
    let s = maps.size as i64;
    let depth = &maps.side(side).depth;
    let read = |px: i64, py: i64| -> Option<f32> {
        let covered = (0..s).contains(&px) && (0..s).contains(&py);
        covered
            .then(|| depth[(py * s + px) as usize])
            .filter(|&d| d < FAR)
    };
    let own = read(x.floor() as i64, y.floor() as i64)?;
    let (cx, cy) = ((x - 0.5).floor(), (y - 0.5).floor());
    let (wx, wy) = (x - 0.5 - cx, y - 0.5 - cy);
    let (cx, cy) = (cx as i64, cy as i64);
    let corners = [
        (read(cx, cy), (1.0 - wx) * (1.0 - wy)),
        (read(cx + 1, cy), wx * (1.0 - wy)),
        (read(cx, cy + 1), (1.0 - wx) * wy),
        (read(cx + 1, cy + 1), wx * wy),
    ];
    let blend = corners
        .iter()
        .try_fold(0.0f32, |sum, &(d, w)| Some(sum + d? * w));
    Some(blend.unwrap_or(own))
}

/// Signed depth of world point `p` behind one map's surface, normalised (positive: behind it,
/// i.e. inside on that side), or None where that map is empty at `p` or `p` is off the map.
pub fn depth_behind(maps: &BodyMaps, side: Side, p: Vec3) -> Option<f32> {
    let i = maps.frame.to_side_image(p, side, maps.size);
    Some(i.z - surface(maps, side, i.x, i.y)?)
}

/// Eq. (4): `p` is inside when it lies in the body box and at or behind the surface on both
/// maps.
pub fn inside(maps: &BodyMaps, p: Vec3) -> bool {
    maps.frame.aabb().contains(p)
        && [Side::Front, Side::Back]
            .iter()
            .all(|&side| depth_behind(maps, side, p).is_some_and(|d| d >= 0.0))
}

/// How clearly `p` is inside or outside: the smaller of the two sides' |depth behind the
/// surface| in metres (0 off a map); a point closer than a rounding error to a surface may be
/// called either way by two correct implementations.
pub fn margin_m(maps: &BodyMaps, p: Vec3) -> f32 {
    let w = maps.frame.depth_range_m();
    [Side::Front, Side::Back]
        .iter()
        .map(|&side| depth_behind(maps, side, p).map_or(f32::INFINITY, |d| d.abs() * w))
        .fold(f32::INFINITY, f32::min)
}

/// The first of `samples + 1` evenly spaced points `prev + k/samples · (p − prev)` that is
/// inside by [`inside`], as its segment parameter `k / samples`; None when no sample is.
pub fn first_inside(maps: &BodyMaps, prev: Vec3, p: Vec3, samples: usize) -> Option<f32> {
    let n = samples.max(1);
    (0..=n)
        .map(|k| k as f32 / n as f32)
        .find(|&t| inside(maps, prev.lerp(p, t)))
}

/// Samples (of `samples + 1`) of the segment `prev → p` that are inside by [`inside`].
pub fn inside_samples(maps: &BodyMaps, prev: Vec3, p: Vec3, samples: usize) -> usize {
    let n = samples.max(1);
    (0..=n)
        .filter(|&k| inside(maps, prev.lerp(p, k as f32 / n as f32)))
        .count()
}
