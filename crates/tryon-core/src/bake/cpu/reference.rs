//! The original CPU baker, kept verbatim as the baseline for `tryon perf` (area `bake`) and for
//! the equivalence tests of the optimised [`super::bake_cpu`]: one triangle at a time over its
//! bounding box, every covered pixel evaluated from scratch, a full-size `Vec3` normal buffer.
//! Same fill rule as the optimised baker (top-left at pixel centres, nearest surface wins, the
//! first triangle in mesh order on exact depth ties).

use super::{body_frame, BakeError};
use crate::collide::frame::Side;
use crate::collide::maps::{encode_normal, BodyMaps};
use crate::mesh::TriMesh;
use crate::params::MAP_SIZE_RANGE;
use glam::Vec3;

/// Bakes front and back depth and normal maps of `body` offset by `epsilon_m` metres, the
/// straightforward way (the original baker, kept verbatim as the baseline).
pub fn bake_cpu_reference(
    body: &TriMesh,
    epsilon_m: f32,
    map_size: u32,
) -> Result<BodyMaps, BakeError> {
    if map_size < MAP_SIZE_RANGE.0 || map_size > MAP_SIZE_RANGE.1 {
        return Err(BakeError::MapSize(map_size));
    }
    if !epsilon_m.is_finite() || epsilon_m < 0.0 {
        return Err(BakeError::Epsilon(epsilon_m));
    }
    if body.triangles.is_empty() || body.positions.iter().any(|p| !p.is_finite()) {
        return Err(BakeError::BadMesh);
    }
    let offset = body.offset(epsilon_m);
    let frame = body_frame(body, epsilon_m);
    let mut maps = BodyMaps::empty(frame, map_size, epsilon_m);
    for side in [Side::Front, Side::Back] {
        let img: Vec<Vec3> = offset
            .positions
            .iter()
            .map(|&p| frame.to_side_image(p, side, map_size))
            .collect();
        let out = maps.side_mut(side);
        let mut normal_f = vec![Vec3::ZERO; out.depth.len()];
        for t in &offset.triangles {
            raster_triangle(
                map_size,
                t.map(|i| img[i as usize]),
                t.map(|i| offset.normals[i as usize]),
                &mut out.depth,
                &mut normal_f,
            );
        }
        for (e, n) in out.normal.iter_mut().zip(&normal_f) {
            if *n != Vec3::ZERO {
                *e = encode_normal(*n);
            }
        }
    }
    Ok(maps)
}

/// Edge function: twice the signed area of (a, b, p); > 0 when p is left of a→b (y up).
#[inline]
fn edge(a: Vec3, b: Vec3, px: f32, py: f32) -> f32 {
    (b.x - a.x) * (py - a.y) - (b.y - a.y) * (px - a.x)
}

/// Top-left rule for a counter-clockwise triangle in a y-up frame: left edges run downward,
/// top edges are horizontal and run right-to-left.
#[inline]
fn is_top_left(a: Vec3, b: Vec3) -> bool {
    let d = b - a;
    d.y < 0.0 || (d.y == 0.0 && d.x < 0.0)
}

/// Rasterises one image-space triangle, keeping the nearest depth and its interpolated normal.
fn raster_triangle(size: u32, v: [Vec3; 3], n: [Vec3; 3], depth: &mut [f32], normal: &mut [Vec3]) {
    let [a, mut b, mut c] = v;
    let [na, mut nb, mut nc] = n;
    let mut area = edge(a, b, c.x, c.y);
    if area == 0.0 || !area.is_finite() {
        return; // degenerate in this view (seen edge-on): covers no pixel centre
    }
    if area < 0.0 {
        std::mem::swap(&mut b, &mut c);
        std::mem::swap(&mut nb, &mut nc);
        area = -area;
    }
    let s = size as f32;
    let x0 = (a.x.min(b.x).min(c.x) - 0.5).ceil().max(0.0) as i32;
    let x1 = (a.x.max(b.x).max(c.x) - 0.5).floor().min(s - 1.0) as i32;
    let y0 = (a.y.min(b.y).min(c.y) - 0.5).ceil().max(0.0) as i32;
    let y1 = (a.y.max(b.y).max(c.y) - 0.5).floor().min(s - 1.0) as i32;
    if x0 > x1 || y0 > y1 {
        return;
    }
    let tl = [is_top_left(b, c), is_top_left(c, a), is_top_left(a, b)];
    let inv = 1.0 / area;
    for py in y0..=y1 {
        let cy = py as f32 + 0.5;
        let row = py as usize * size as usize;
        for px in x0..=x1 {
            let cx = px as f32 + 0.5;
            let w = [edge(b, c, cx, cy), edge(c, a, cx, cy), edge(a, b, cx, cy)];
            let inside = (0..3).all(|k| w[k] > 0.0 || (w[k] == 0.0 && tl[k]));
            if !inside {
                continue;
            }
            let (wa, wb, wc) = (w[0] * inv, w[1] * inv, w[2] * inv);
            let z = wa * a.z + wb * b.z + wc * c.z;
            let i = row + px as usize;
            if z < depth[i] {
                depth[i] = z;
                normal[i] = (wa * na + wb * nb + wc * nc).normalize_or_zero();
            }
        }
    }
}
