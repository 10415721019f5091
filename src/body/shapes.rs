//! Analytic test bodies (a finely meshed sphere), used by tests, the stress suite and demos.

use crate::mesh::TriMesh;
use glam::Vec3;

/// A closed UV sphere of `radius_m` around `center` with `rings` latitude bands and `segments`
/// longitude segments; outward counter-clockwise triangles; exact analytic normals.
pub fn uv_sphere(center: Vec3, radius_m: f32, rings: u32, segments: u32) -> TriMesh {
    let rings = rings.max(3);
    let segments = segments.max(3);
    let mut pos = vec![center + Vec3::Y * radius_m];
    for r in 1..rings {
        let th = std::f32::consts::PI * r as f32 / rings as f32;
        for s in 0..segments {
            let ph = std::f32::consts::TAU * s as f32 / segments as f32;
            let n = Vec3::new(th.sin() * ph.cos(), th.cos(), -th.sin() * ph.sin());
            pos.push(center + radius_m * n);
        }
    }
    pos.push(center - Vec3::Y * radius_m);
    let ring = |r: u32, s: u32| 1 + (r - 1) * segments + (s % segments);
    let south = pos.len() as u32 - 1;
    let mut tris = Vec::new();
    for s in 0..segments {
        tris.push([0, ring(1, s), ring(1, s + 1)]);
        tris.push([south, ring(rings - 1, s + 1), ring(rings - 1, s)]);
    }
    for r in 1..rings - 1 {
        for s in 0..segments {
            let (a, b, c, d) = (
                ring(r, s),
                ring(r, s + 1),
                ring(r + 1, s),
                ring(r + 1, s + 1),
            );
            tris.push([a, c, b]);
            tris.push([b, c, d]);
        }
    }
    let normals = pos.iter().map(|p| (*p - center).normalize()).collect();
    TriMesh {
        positions: pos,
        normals,
        triangles: tris,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sphere_is_outward_and_closed() {
        let s = uv_sphere(Vec3::ZERO, 1.0, 16, 32);
        // outward: every face normal points away from the centre
        for t in &s.triangles {
            let [a, b, c] = t.map(|i| s.positions[i as usize]);
            assert!((b - a).cross(c - a).dot(a + b + c) > 0.0);
        }
        let area = s.area();
        assert!((area - 4.0 * std::f32::consts::PI).abs() < 0.15, "{area}");
    }
}
