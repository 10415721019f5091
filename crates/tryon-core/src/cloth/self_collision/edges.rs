//! Edge–edge proximity for cloth self-collision: two mesh edges that pass closer than the
//! thickness with no particle near the other's triangles (two triangles crossing in an X, a
//! fold's edge lying across another's) are invisible to the particle–triangle test, so the
//! frame's full pass also pushes such edges apart at their closest points.

use super::{Contact, Near, TriangleGrid};
use crate::cloth::Cloth;
use glam::Vec3;
use rayon::prelude::*;

/// The cloth's mesh edges (its stretch springs' particle pairs) as degenerate triangles
/// `[i, j, j]`, so that a [`TriangleGrid`] holds their boxes.
pub(super) fn edge_triangles(cloth: &Cloth) -> Vec<[u32; 3]> {
    let n = cloth.pos.len() as u32;
    cloth
        .stretch
        .iter()
        .filter(|s| s.i != s.j && s.i < n && s.j < n)
        .map(|s| [s.i, s.j, s.j])
        .collect()
}

/// Parameters `(s, t)` in `0..=1` of the closest points of segments `p1 q1` and `p2 q2`
/// (Ericson, Real-Time Collision Detection §5.1.9); a degenerate segment is its first point.
fn closest_params(p1: Vec3, q1: Vec3, p2: Vec3, q2: Vec3) -> (f32, f32) {
    const EPS: f32 = 1e-12;
    let (d1, d2, r) = (q1 - p1, q2 - p2, p1 - p2);
    let (a, e, f) = (d1.dot(d1), d2.dot(d2), d2.dot(r));
    if a <= EPS && e <= EPS {
        return (0.0, 0.0);
    }
    if a <= EPS {
        return (0.0, (f / e).clamp(0.0, 1.0));
    }
    let c = d1.dot(r);
    if e <= EPS {
        return ((-c / a).clamp(0.0, 1.0), 0.0);
    }
    let b = d1.dot(d2);
    let denom = a * e - b * b;
    let mut s = if denom > EPS * a * e {
        ((b * f - c * e) / denom).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let mut t = (b * s + f) / e;
    if t < 0.0 {
        t = 0.0;
        s = (-c / a).clamp(0.0, 1.0);
    } else if t > 1.0 {
        t = 1.0;
        s = ((b - c) / a).clamp(0.0, 1.0);
    }
    (s, t)
}

impl Near<'_> {
    /// The contact of edges `e` and `f` when they share no particle (nor a seam partner), their
    /// closest points lie inside both (a closest point at an end is a particle near the other
    /// edge, which the particle–triangle test sees on the triangles beside that edge), and they
    /// are closer than the thickness, or on opposite sides of where they were at the anchors
    /// by less than their motions since then (they may have passed through each other): the
    /// normal points from `f` to `e` as they were at the anchors.
    fn edge_contact(&self, e: [u32; 2], f: [u32; 2]) -> Option<Contact> {
        // cheapest tests first (most candidates are a mesh neighbourhood's edges, apart)
        if e.iter().any(|i| f.contains(i)) {
            return None;
        }
        let at = |v: &[Vec3], k: [u32; 2]| (v[k[0] as usize], v[k[1] as usize]);
        let ((a, b), (c, d)) = (at(self.pos, e), at(self.pos, f));
        let (s, t) = closest_params(a, b, c, d);
        if s <= 0.0 || s >= 1.0 || t <= 0.0 || t >= 1.0 {
            return None;
        }
        let gap_v = a.lerp(b, s) - c.lerp(d, t);
        let dist = gap_v.length();
        let ((a0, b0), (c0, d0)) = (at(self.anchor, e), at(self.anchor, f));
        let was = a0.lerp(b0, s) - c0.lerp(d0, t);
        if dist >= self.th && gap_v.dot(was) >= 0.0 {
            // apart, and on the side they were on
            return None;
        }
        let class = |k: u32| self.classes[k as usize];
        if e.iter().any(|&i| f.iter().any(|&j| class(i) == class(j))) {
            return None;
        }
        let normal = if was.length_squared() > 0.0 && (dist == 0.0 || gap_v.dot(was) < 0.0) {
            was.normalize()
        } else if dist > 0.0 {
            gap_v / dist
        } else {
            return None;
        };
        let gap = gap_v.dot(normal);
        let reach = self.th
            + [e[0], e[1], f[0], f[1]]
                .iter()
                .map(|&k| self.motion[k as usize])
                .fold(0.0, f32::max);
        (gap < self.th && (dist < self.th || -gap < reach)).then_some(Contact {
            points: [e[0], e[1], f[0], f[1]],
            weights: [1.0 - s, s, t - 1.0, -t],
            normal,
        })
    }
}

/// The edge–edge contacts of a frame's last pass: `grid` is rebuilt over the `edges` (from
/// [`edge_triangles`]) at their anchors and now, in cells of `cell_m`;
/// every edge with an awake end (not in `skip`) is tested against the edges whose box meets its
/// own, each pair once, in parallel and in edge order (the result does not depend on the thread
/// count).
pub(super) fn edge_contacts(
    near: &Near<'_>,
    edges: &[[u32; 3]],
    grid: &mut TriangleGrid,
    skip: &[bool],
    cell_m: f32,
) -> Vec<Contact> {
    // each box grown by half the thickness: two boxes meet when their edges (swept since the
    // anchors) come within one thickness
    grid.build(near.cur, near.anchor, edges, 0.5 * near.th, cell_m);
    let grid = &*grid;
    let awake = |k: usize| edges[k][..2].iter().any(|&i| !skip[i as usize]);
    (0..edges.len())
        .into_par_iter()
        .filter(|&k| awake(k))
        .flat_map_iter(|k| {
            let mut found = Vec::new();
            let e = [edges[k][0], edges[k][1]];
            let (lo, hi) = grid.bounds(k as u32);
            grid.for_each_overlap(lo, hi, |g| {
                let g = g as usize;
                // each pair once: at the lower edge, or at the awake one of the two
                if g == k || (g < k && awake(g)) {
                    return;
                }
                found.extend(near.edge_contact(e, [edges[g][0], edges[g][1]]));
            });
            found
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closest_points_of_crossing_parallel_and_skew_segments() {
        // an X, 1 mm apart in z: both midpoints
        let (s, t) = closest_params(
            Vec3::new(-1.0, 0.0, 0.0),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(0.0, -1.0, 0.001),
            Vec3::new(0.0, 1.0, 0.001),
        );
        assert!((s - 0.5).abs() < 1e-6 && (t - 0.5).abs() < 1e-6, "{s} {t}");
        // skew, the second's closest point past its end: clamped, then the first re-solved
        let (s, t) = closest_params(
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(0.25, 1.0, 1.0),
            Vec3::new(0.25, 2.0, 1.0),
        );
        assert!((s - 0.25).abs() < 1e-6 && t == 0.0, "{s} {t}");
        // parallel: a valid pair of closest points at the overlap
        let (s, t) = closest_params(
            Vec3::ZERO,
            Vec3::X,
            Vec3::new(0.5, 0.1, 0.0),
            Vec3::new(1.5, 0.1, 0.0),
        );
        let gap = Vec3::ZERO.lerp(Vec3::X, s)
            - Vec3::new(0.5, 0.1, 0.0).lerp(Vec3::new(1.5, 0.1, 0.0), t);
        assert!((gap.length() - 0.1).abs() < 1e-6, "{s} {t}");
    }
}
