//! The exact reference collider (the paper's RAPID row): continuous segment-against-mesh queries
//! on the ε-offset body, answered on parry3d's BVH, with the generalised-winding-number inside
//! test of [`ExactBody`].
//!
//! Semantics, chosen to mirror the image-space `collide::detect`:
//! - a particle collides when its end position `P` is inside the offset body (winding number
//!   above one half) **or** the segment `P' → P` enters the offset surface (a tunnelling step
//!   the image-space methods cannot see; counted separately by the benchmark);
//! - the contact is the first entering crossing of `P' → P` (ray cast with `max toi = 1` on the
//!   unnormalised direction `P − P'`), backed off towards `P'` by [`BACKOFF_M`] like the
//!   image-space contact; the normal is the barycentric interpolation of the offset mesh's vertex
//!   normals (what the normal maps store), and the face normal where that degenerates;
//! - when no entering crossing exists (`P'` already inside, or a zero-length step) the particle
//!   goes to the closest point of the offset surface, pushed out by `BACKOFF_M` along the face
//!   normal (the exact counterpart of the image-space ±z fallback, kind `NearestZ`).

use crate::collide::detect::BACKOFF_M;
use crate::collide::{Contact, ContactKind, Detection, Side};
use crate::mesh::exact::ExactBody;
use crate::mesh::{Aabb, TriMesh};
use glam::Vec3;
use parry3d::query::{PointQuery, Ray, RayCast};

/// A hit of the segment `P' → P` on the offset surface.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SegmentHit {
    /// Segment parameter of the crossing, 0 at `P'`, 1 at `P` (before any back-off).
    pub t: f32,
    /// Crossing point on the offset surface, metres.
    pub point: Vec3,
    /// Interpolated unit vertex normal of the offset surface at the crossing.
    pub normal: Vec3,
    /// Unit face normal of the triangle crossed (outward for a counter-clockwise mesh).
    pub face_normal: Vec3,
    /// True when the segment goes into the body there (`(P − P')·n_face < 0`).
    pub entering: bool,
}

/// Exact collision against the ε-offset body.
pub struct ExactRef {
    /// The offset body (vertices moved by ε along their normals).
    pub offset: TriMesh,
    /// Winding-number tree and parry3d BVH of [`Self::offset`].
    pub body: ExactBody,
    /// Box of the offset body, padded by 0.1 mm (nothing outside it can collide).
    pub aabb: Aabb,
    /// ε the body was offset by, metres.
    pub epsilon_m: f32,
}

#[inline]
fn pv(p: Vec3) -> parry3d::math::Vector {
    parry3d::math::Vector::new(p.x, p.y, p.z)
}

#[inline]
fn gv(p: parry3d::math::Vector) -> Vec3 {
    Vec3::new(p.x, p.y, p.z)
}

impl ExactRef {
    /// Prepares the exact reference for `body` offset by `epsilon_m` metres
    /// (the same [`TriMesh::offset`] the bakers rasterise).
    pub fn new(body: &TriMesh, epsilon_m: f32) -> ExactRef {
        let offset = body.offset(epsilon_m);
        let exact = ExactBody::new(&offset);
        let aabb = offset.aabb().padded(1e-4);
        ExactRef {
            offset,
            body: exact,
            aabb,
            epsilon_m,
        }
    }

    /// Exact inside test on the offset body (winding number > 1/2).
    #[inline]
    pub fn is_inside(&self, p: Vec3) -> bool {
        self.aabb.contains(p) && self.body.is_inside(p)
    }

    /// Interpolated vertex normal and face normal of triangle `tri` at point `p` on it.
    fn normals_at(&self, tri: usize, p: Vec3) -> (Vec3, Vec3) {
        let Some(t) = self.offset.triangles.get(tri) else {
            return (Vec3::Y, Vec3::Y);
        };
        let [a, b, c] = t.map(|i| self.offset.positions[i as usize]);
        let n = (b - a).cross(c - a);
        let area2 = n.length_squared();
        let face = n.normalize_or(Vec3::Y);
        if area2 <= 0.0 {
            return (face, face);
        }
        // barycentric coordinates of p in (a, b, c)
        let wa = (c - b).cross(p - b).dot(n) / area2;
        let wb = (a - c).cross(p - c).dot(n) / area2;
        let wc = 1.0 - wa - wb;
        let [na, nb, nc] = t.map(|i| self.offset.normals[i as usize]);
        let interp = (wa.clamp(0.0, 1.0) * na + wb.clamp(0.0, 1.0) * nb + wc.clamp(0.0, 1.0) * nc)
            .normalize_or(face);
        (interp, face)
    }

    /// First crossing of the segment `prev → p` with the offset surface (either direction).
    pub fn first_hit(&self, prev: Vec3, p: Vec3) -> Option<SegmentHit> {
        let shape = self.body.shape()?;
        let d = p - prev;
        if d.length_squared() <= 0.0 {
            return None;
        }
        let ray = Ray::new(pv(prev), pv(d));
        let hit = shape.cast_local_ray_and_get_normal(&ray, 1.0, false)?;
        let t = hit.time_of_impact;
        let point = prev + d * t;
        let (normal, face_normal) = self.normals_at(hit.subshape as usize, point);
        Some(SegmentHit {
            t,
            point,
            normal,
            face_normal,
            entering: d.dot(face_normal) < 0.0,
        })
    }

    /// Closest point of the offset surface to `p`, with its interpolated and face normals.
    pub fn closest(&self, p: Vec3) -> Option<(Vec3, Vec3, Vec3)> {
        let shape = self.body.shape()?;
        let (proj, _) = shape.project_local_point_and_get_feature(pv(p));
        let q = gv(proj.point);
        let (n, f) = self.normals_at(proj.subshape as usize, q);
        Some((q, n, f))
    }

    /// Exact answer for a particle that moved from `prev` (P') to `p` (P): the same
    /// [`Detection`] the image-space `collide::detect` returns (see the module docs).
    pub fn detect(&self, prev: Vec3, p: Vec3) -> Detection {
        if !self.aabb.contains(p) && !self.aabb.contains(prev) {
            return Detection::Outside;
        }
        let hit = self.first_hit(prev, p);
        if let Some(h) = hit.filter(|h| h.entering) {
            return Detection::Inside(self.swept_contact(prev, p, &h));
        }
        if !self.is_inside(p) {
            return Detection::Outside;
        }
        Detection::Inside(self.nearest_contact(prev, p))
    }

    /// Cheaper variant for the exact drape driver: trusts that a particle outside at `P'` is
    /// inside at `P` only if the segment enters the surface (true for a closed offset surface),
    /// so the winding number is evaluated only when `P'` itself tests inside, which the caller
    /// checks once a frame with [`Self::is_inside`].
    pub fn detect_swept_only(&self, prev: Vec3, p: Vec3) -> Detection {
        if !self.aabb.contains(p) {
            return Detection::Outside;
        }
        match self.first_hit(prev, p) {
            Some(h) if h.entering => Detection::Inside(self.swept_contact(prev, p, &h)),
            _ => Detection::Outside,
        }
    }

    fn swept_contact(&self, prev: Vec3, p: Vec3, h: &SegmentHit) -> Contact {
        let len = (p - prev).length();
        let t = if len > 0.0 {
            (h.t - BACKOFF_M / len).max(0.0)
        } else {
            0.0
        };
        Contact {
            point: prev + (p - prev) * t,
            normal: h.normal,
            side: side_of(h.normal),
            t,
            kind: ContactKind::Swept,
        }
    }

    /// Contact for a particle inside without an entering crossing: the closest surface point.
    pub fn nearest_contact(&self, prev: Vec3, p: Vec3) -> Contact {
        match self.closest(p) {
            Some((q, n, f)) => Contact {
                point: q + f * BACKOFF_M,
                normal: n,
                side: side_of(n),
                t: 1.0,
                kind: ContactKind::NearestZ,
            },
            None => Contact {
                point: prev,
                normal: (prev - p).normalize_or(Vec3::Y),
                side: Side::Front,
                t: 0.0,
                kind: ContactKind::NearestZ,
            },
        }
    }

    /// True when point `x` on the offset surface can be seen by the front (+z) or back (−z)
    /// camera: a ray from just off `x` towards that camera leaves the body box without hitting
    /// the offset surface. Points neither camera sees are the image-space method's blind spot.
    pub fn visible_from_a_camera(&self, x: Vec3) -> bool {
        let Some(shape) = self.body.shape() else {
            return true;
        };
        let reach = self.aabb.size().z + 1.0;
        [Vec3::Z, -Vec3::Z].into_iter().any(|dir| {
            let origin = x + dir * 2e-4;
            let ray = Ray::new(pv(origin), pv(dir));
            shape.cast_local_ray(&ray, reach, false).is_none()
        })
    }
}

/// The camera a normal faces (front for +z).
#[inline]
fn side_of(n: Vec3) -> Side {
    if n.z >= 0.0 {
        Side::Front
    } else {
        Side::Back
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::body::shapes::uv_sphere;

    #[test]
    fn sphere_hit_is_on_the_offset_surface_with_a_radial_normal() {
        let s = uv_sphere(Vec3::new(0.0, 1.0, 0.0), 0.3, 48, 96);
        let e = ExactRef::new(&s, 0.01);
        let a = Vec3::new(0.0, 1.0, 0.5);
        let b = Vec3::new(0.0, 1.0, 0.2);
        match e.detect(a, b) {
            Detection::Inside(c) => {
                assert_eq!(c.kind, ContactKind::Swept);
                assert!((c.point.z - 0.31).abs() < 2e-3, "{}", c.point);
                assert!((c.normal - Vec3::Z).length() < 2e-2, "{}", c.normal);
                assert_eq!(c.side, Side::Front);
            }
            Detection::Outside => panic!("expected a hit"),
        }
        assert_eq!(e.detect(a, Vec3::new(0.0, 1.0, 0.45)), Detection::Outside);
        // deep inside with P' inside too: closest point
        match e.detect(Vec3::new(0.0, 1.0, -0.25), Vec3::new(0.0, 1.0, -0.26)) {
            Detection::Inside(c) => {
                assert_eq!(c.kind, ContactKind::NearestZ);
                assert!((c.point.z + 0.31).abs() < 3e-3, "{}", c.point);
            }
            Detection::Outside => panic!("expected inside"),
        }
        assert!(e.visible_from_a_camera(Vec3::new(0.0, 1.0, 0.31)));
    }
}
