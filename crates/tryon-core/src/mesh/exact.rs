//! Exact geometric queries against the body mesh: a generalised-winding-number inside test
//! (robust to slightly open scans such as the Stanford bunny) and the distance to the surface on
//! a parry3d BVH. Reports judge the image-space method with these, never with the maps.

use crate::mesh::TriMesh;
use glam::Vec3;
use parry3d::query::PointQuery;

/// A body mesh prepared for exact inside and distance queries.
pub struct ExactBody {
    tris: Vec<[Vec3; 3]>,
    nodes: Vec<Node>,
    /// Triangle order used by the leaves of `nodes`.
    order: Vec<u32>,
    shape: Option<parry3d::shape::TriMesh>,
}

/// One node of the winding-number tree: a cluster of triangles with its dipole.
struct Node {
    /// Area-weighted normal sum (the cluster's dipole moment), square metres.
    area_normal: Vec3,
    /// Area-weighted centroid, metres.
    centroid: Vec3,
    /// Radius of the cluster around `centroid`, metres.
    radius: f32,
    /// Leaf: range into `order`; inner: children at `first` and `first + 1`.
    first: u32,
    count: u32,
}

const LEAF: usize = 8;
/// Far-field acceptance: a cluster is approximated by its dipole when the query point is
/// farther than `BETA` times its radius (Barill et al. 2018 use 2).
const BETA: f32 = 3.0;

/// Signed solid angle of triangle (a, b, c) seen from the origin (Van Oosterom & Strackee).
#[inline]
fn solid_angle(a: Vec3, b: Vec3, c: Vec3) -> f32 {
    let (la, lb, lc) = (a.length(), b.length(), c.length());
    let num = a.dot(b.cross(c));
    let den = la * lb * lc + a.dot(b) * lc + a.dot(c) * lb + b.dot(c) * la;
    2.0 * num.atan2(den)
}

impl ExactBody {
    /// Prepares `mesh` (builds both trees). Degenerate triangles are kept (they add nothing).
    pub fn new(mesh: &TriMesh) -> ExactBody {
        let tris: Vec<[Vec3; 3]> = mesh
            .triangles
            .iter()
            .map(|t| t.map(|i| mesh.positions[i as usize]))
            .collect();
        let mut order: Vec<u32> = (0..tris.len() as u32).collect();
        let mut nodes = Vec::with_capacity(2 * tris.len() / LEAF + 2);
        nodes.push(Node {
            area_normal: Vec3::ZERO,
            centroid: Vec3::ZERO,
            radius: 0.0,
            first: 0,
            count: 0,
        });
        build(&tris, &mut order, &mut nodes, 0, 0, tris.len());
        let verts: Vec<parry3d::math::Vector> = mesh
            .positions
            .iter()
            .map(|p| parry3d::math::Vector::new(p.x, p.y, p.z))
            .collect();
        let shape = parry3d::shape::TriMesh::new(verts, mesh.triangles.clone()).ok();
        ExactBody {
            tris,
            nodes,
            order,
            shape,
        }
    }

    /// Generalised winding number of the surface around `p` (1 inside a closed outward mesh,
    /// 0 outside, fractional near holes).
    pub fn winding_number(&self, p: Vec3) -> f32 {
        if self.tris.is_empty() {
            return 0.0;
        }
        let mut sum = 0.0f32;
        let mut stack = [0u32; 64];
        let mut top = 1;
        while top > 0 {
            top -= 1;
            let node = &self.nodes[stack[top] as usize];
            let d = node.centroid - p;
            let dist = d.length();
            if dist > BETA * node.radius && dist > 0.0 {
                sum += node.area_normal.dot(d) / (dist * dist * dist);
                continue;
            }
            if node.count > 0 {
                let s = node.first as usize;
                for &t in &self.order[s..s + node.count as usize] {
                    let [a, b, c] = self.tris[t as usize];
                    sum += solid_angle(a - p, b - p, c - p);
                }
            } else if top + 2 <= stack.len() {
                stack[top] = node.first;
                stack[top + 1] = node.first + 1;
                top += 2;
            }
        }
        sum / (4.0 * std::f32::consts::PI)
    }

    /// Exact inside test: winding number above one half.
    pub fn is_inside(&self, p: Vec3) -> bool {
        self.winding_number(p) > 0.5
    }

    /// Unsigned distance from `p` to the surface, metres (infinite for an empty mesh).
    pub fn distance(&self, p: Vec3) -> f32 {
        match &self.shape {
            Some(s) => s.distance_to_local_point(parry3d::math::Vector::new(p.x, p.y, p.z), false),
            None => f32::INFINITY,
        }
    }

    /// Closest point on the surface to `p`, metres.
    pub fn closest_point(&self, p: Vec3) -> Option<Vec3> {
        let s = self.shape.as_ref()?;
        let q = s
            .project_local_point(parry3d::math::Vector::new(p.x, p.y, p.z), false)
            .point;
        Some(Vec3::new(q.x, q.y, q.z))
    }

    /// The parry3d mesh (for ray casts by the exact reference), if the mesh was valid for it.
    pub fn shape(&self) -> Option<&parry3d::shape::TriMesh> {
        self.shape.as_ref()
    }
}

fn build(
    tris: &[[Vec3; 3]],
    order: &mut [u32],
    nodes: &mut Vec<Node>,
    at: usize,
    lo: usize,
    hi: usize,
) {
    let mut min = Vec3::splat(f32::INFINITY);
    let mut max = Vec3::splat(f32::NEG_INFINITY);
    let mut area_normal = Vec3::ZERO;
    let mut weighted = Vec3::ZERO;
    let mut area_sum = 0.0f32;
    for &t in &order[lo..hi] {
        let [a, b, c] = tris[t as usize];
        min = min.min(a).min(b).min(c);
        max = max.max(a).max(b).max(c);
        let n = 0.5 * (b - a).cross(c - a);
        area_normal += n;
        let ar = n.length();
        weighted += ar * (a + b + c) / 3.0;
        area_sum += ar;
    }
    let centroid = if area_sum > 0.0 {
        weighted / area_sum
    } else {
        0.5 * (min + max)
    };
    let mut radius = 0.0f32;
    for &t in &order[lo..hi] {
        for v in tris[t as usize] {
            radius = radius.max(v.distance(centroid));
        }
    }
    nodes[at] = Node {
        area_normal,
        centroid,
        radius,
        first: lo as u32,
        count: (hi - lo) as u32,
    };
    if hi - lo <= LEAF {
        return;
    }
    let axis = (max - min).max_position();
    let key = |t: &u32| {
        let [a, b, c] = tris[*t as usize];
        (a + b + c)[axis]
    };
    let mid = (lo + hi) / 2;
    order[lo..hi].select_nth_unstable_by(mid - lo, |x, y| key(x).total_cmp(&key(y)));
    let first = nodes.len();
    for _ in 0..2 {
        nodes.push(Node {
            area_normal: Vec3::ZERO,
            centroid,
            radius: 0.0,
            first: 0,
            count: 0,
        });
    }
    nodes[at].first = first as u32;
    nodes[at].count = 0;
    build(tris, order, nodes, first, lo, mid);
    build(tris, order, nodes, first + 1, mid, hi);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::body::shapes::uv_sphere;

    #[test]
    fn winding_number_of_a_sphere_is_one_inside_zero_outside() {
        let s = uv_sphere(Vec3::new(0.0, 1.0, 0.0), 0.3, 48, 96);
        let e = ExactBody::new(&s);
        for p in [
            Vec3::new(0.0, 1.0, 0.0),
            Vec3::new(0.25, 1.05, 0.0),
            Vec3::new(0.0, 0.75, 0.1),
        ] {
            let w = e.winding_number(p);
            assert!((w - 1.0).abs() < 0.03, "inside {p}: {w}");
        }
        for p in [
            Vec3::new(0.0, 1.4, 0.0),
            Vec3::new(0.31, 1.0, 0.0),
            Vec3::new(2.0, 0.0, 3.0),
        ] {
            let w = e.winding_number(p);
            assert!(w.abs() < 0.03, "outside {p}: {w}");
        }
        let d = e.distance(Vec3::new(0.0, 1.5, 0.0));
        assert!((d - 0.2).abs() < 2e-3, "{d}");
    }
}
