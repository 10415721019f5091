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

/// A closed box of half extents `half_m` around `center` (8 shared corners, 12 outward
/// counter-clockwise triangles, normals computed from the faces); a thin plate when one half
/// extent is a millimetre or two. Used by the stress suite's tunnelling cases.
pub fn thin_box(center: Vec3, half_m: Vec3) -> TriMesh {
    let c = |x: f32, y: f32, z: f32| center + half_m * Vec3::new(x, y, z);
    let pos = vec![
        c(-1.0, -1.0, -1.0),
        c(1.0, -1.0, -1.0),
        c(1.0, 1.0, -1.0),
        c(-1.0, 1.0, -1.0),
        c(-1.0, -1.0, 1.0),
        c(1.0, -1.0, 1.0),
        c(1.0, 1.0, 1.0),
        c(-1.0, 1.0, 1.0),
    ];
    let tris = vec![
        [0, 3, 2],
        [0, 2, 1], // -z
        [4, 5, 6],
        [4, 6, 7], // +z
        [0, 1, 5],
        [0, 5, 4], // -y
        [3, 7, 6],
        [3, 6, 2], // +y
        [0, 4, 7],
        [0, 7, 3], // -x
        [1, 2, 6],
        [1, 6, 5], // +x
    ];
    TriMesh::new(pos, tris)
}

/// A closed cylinder (with flat caps) of `radius_m` and `length_m` along the x axis, centred
/// at `center`, `segments` around; outward counter-clockwise triangles. A row of these is the
/// stress suite's "fingers".
pub fn x_cylinder(center: Vec3, radius_m: f32, length_m: f32, segments: u32) -> TriMesh {
    let segments = segments.max(3);
    let h = 0.5 * length_m;
    let mut pos = vec![center - Vec3::X * h, center + Vec3::X * h];
    for end in [-h, h] {
        for s in 0..segments {
            let a = std::f32::consts::TAU * s as f32 / segments as f32;
            pos.push(center + Vec3::new(end, radius_m * a.cos(), radius_m * a.sin()));
        }
    }
    let ring = |e: u32, s: u32| 2 + e * segments + (s % segments);
    let mut tris = Vec::new();
    for s in 0..segments {
        let (a, b, c, d) = (ring(0, s), ring(0, s + 1), ring(1, s), ring(1, s + 1));
        // side: the ring angle runs y -> z, counter-clockwise seen from +x
        tris.push([a, d, c]);
        tris.push([a, b, d]);
        tris.push([0, b, a]); // -x cap
        tris.push([1, c, d]); // +x cap
    }
    TriMesh::new(pos, tris)
}

/// Several meshes as one (indices offset); for bodies made of parts.
pub fn merged(parts: &[TriMesh]) -> TriMesh {
    let mut pos = Vec::new();
    let mut tris = Vec::new();
    for m in parts {
        let o = pos.len() as u32;
        pos.extend_from_slice(&m.positions);
        tris.extend(m.triangles.iter().map(|t| t.map(|i| i + o)));
    }
    TriMesh::new(pos, tris)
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

    fn outward_volume(m: &TriMesh) -> f32 {
        // divergence theorem: positive for outward-oriented closed meshes
        m.triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| m.positions[i as usize]);
                a.dot(b.cross(c)) / 6.0
            })
            .sum()
    }

    #[test]
    fn box_and_cylinder_are_closed_and_outward() {
        let b = thin_box(Vec3::new(0.0, 1.0, 0.0), Vec3::new(0.2, 0.002, 0.2));
        let v = outward_volume(&b);
        assert!((v - 0.4 * 0.004 * 0.4).abs() < 1e-6, "{v}");
        let c = x_cylinder(Vec3::new(0.0, 1.0, 0.0), 0.01, 0.1, 24);
        let v = outward_volume(&c);
        let expect = std::f32::consts::PI * 1e-4 * 0.1;
        assert!((v - expect).abs() < 0.03 * expect, "{v} vs {expect}");
        for m in [&b, &c] {
            let counts = crate::mesh::topology::welded_edge_counts(m);
            assert!(counts.values().all(|&n| n == 2), "not closed");
        }
    }
}
