//! CPU reference baker: rasterises the ε-offset body orthographically into the four maps.
//!
//! Rasterisation rule (the GPU's, so both bakers agree): a pixel is covered by a triangle when
//! its centre `(i + 0.5, j + 0.5)` is strictly inside, or on a top or left edge (top-left fill
//! rule, evaluated in the y-up image frame after orienting every triangle counter-clockwise).
//! Depth and normal are interpolated linearly (exact for an orthographic camera); the nearest
//! surface wins. No culling: the back camera is mirrored, and open scans show their inside.

use crate::collide::frame::{BodyFrame, Side};
use crate::collide::maps::{encode_normal, BodyMaps};
use crate::mesh::TriMesh;
use crate::params::MAP_SIZE_RANGE;
use glam::Vec3;

/// Why a bake was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BakeError {
    /// Map size outside 16..=8192.
    #[error("map size {0} is outside {min}..={max} pixels", min = MAP_SIZE_RANGE.0, max = MAP_SIZE_RANGE.1)]
    MapSize(u32),
    /// ε not finite or negative.
    #[error("epsilon {0} m must be a finite number >= 0")]
    Epsilon(f32),
    /// The body has no triangles or a non-finite vertex.
    #[error("the body mesh is empty or has non-finite vertices")]
    BadMesh,
}

/// The camera frame of §2.1 for `body` offset by `epsilon_m`: the box of the offset surface.
pub fn body_frame(body: &TriMesh, epsilon_m: f32) -> BodyFrame {
    let offset = body.offset(epsilon_m);
    // pad by a tiny margin so that the extreme vertices sit strictly inside near/far/window
    let b = offset.aabb().padded(1e-5);
    BodyFrame::from_box(&b)
}

/// Bakes front and back depth and normal maps of `body` offset by `epsilon_m` metres.
pub fn bake_cpu(body: &TriMesh, epsilon_m: f32, map_size: u32) -> Result<BodyMaps, BakeError> {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::collide::maps::FAR;

    /// Axis-aligned unit cube centred at the origin, outward CCW faces.
    pub(crate) fn cube() -> TriMesh {
        let p: Vec<Vec3> = (0..8)
            .map(|i| Vec3::new((i & 1) as f32, ((i >> 1) & 1) as f32, ((i >> 2) & 1) as f32) - 0.5)
            .collect();
        let t = vec![
            [0, 2, 1],
            [1, 2, 3], // -z
            [4, 5, 6],
            [5, 7, 6], // +z
            [0, 1, 4],
            [1, 5, 4], // -y
            [2, 6, 3],
            [3, 6, 7], // +y
            [0, 4, 2],
            [2, 4, 6], // -x
            [1, 3, 5],
            [3, 7, 5], // +x
        ];
        // flat faces: keep per-face normals by not welding (corners shared, so use the
        // geometric normal of the face the pixel hits via a fresh mesh per face is overkill;
        // the tests below only look at depth and the centre normal).
        TriMesh::new(p, t)
    }

    #[test]
    fn cube_front_and_back_depth_are_zero_and_coverage_is_exact() {
        let m = cube();
        let maps = bake_cpu(&m, 0.0, 64).expect("bake");
        // window side = 1 (+ 2e-5 pad), cube covers nearly the whole window
        let centre = maps.depth_at(Side::Front, 32, 32);
        assert!(
            centre < 1e-3,
            "front face is at the near plane, got {centre}"
        );
        assert!(maps.depth_at(Side::Back, 32, 32) < 1e-3);
        assert!(maps.coverage(Side::Front) > 0.99);
        // every pixel centre is inside the window-filling square exactly once; tiles meet
        // without gaps thanks to the fill rule
        assert!(maps.front.depth.iter().all(|&z| z < FAR));
    }

    #[test]
    fn rejects_bad_sizes_and_epsilon() {
        let m = cube();
        assert_eq!(bake_cpu(&m, 0.0, 8), Err(BakeError::MapSize(8)));
        assert!(matches!(
            bake_cpu(&m, f32::NAN, 64),
            Err(BakeError::Epsilon(_))
        ));
    }
}
