//! Body measurements on a mesh: horizontal slices and torso girths (chest, waist, hips), metres.
//!
//! A girth is the perimeter of the torso's slice polygon at a height, the way a tape measure
//! would go round it if pulled tight along the skin (no convex hull): arms and legs cut by the
//! same plane are separate loops and are excluded by taking the loop of largest area.

use serde::Serialize;

use crate::mesh::TriMesh;

/// Chest girth is measured at this fraction of the body height above the soles.
pub const CHEST_HEIGHT_FRAC: f32 = 0.72;
/// Waist girth is measured at this fraction of the body height above the soles.
pub const WAIST_HEIGHT_FRAC: f32 = 0.615;
/// Hip girth is measured at this fraction of the body height above the soles.
pub const HIPS_HEIGHT_FRAC: f32 = 0.52;

/// One connected polygon where a horizontal plane cuts the mesh.
#[derive(Debug, Clone)]
pub struct SliceLoop {
    /// Points in order, as (x, z) metres.
    pub points: Vec<[f32; 2]>,
    /// True when the polygon closes on itself (always, on a closed mesh).
    pub closed: bool,
    /// Length of the polygon (closing segment included when closed), metres.
    pub perimeter_m: f32,
    /// Absolute enclosed area (shoelace, x-z plane), square metres; 0 for open chains.
    pub area_m2: f32,
}

/// Torso girths of a body mesh, metres.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Girths {
    /// Chest girth at `CHEST_HEIGHT_FRAC` of the height, metres.
    pub chest_m: f32,
    /// Waist girth at `WAIST_HEIGHT_FRAC` of the height, metres.
    pub waist_m: f32,
    /// Hip girth at `HIPS_HEIGHT_FRAC` of the height, metres.
    pub hips_m: f32,
}

/// Cuts the mesh with the plane at height `y_m` (metres) and returns the polygons.
///
/// Vertices are welded by position first, so UV seams do not break the loops. A vertex lying
/// exactly on the plane counts as above it, so every cut edge is cut once.
pub fn slice_loops(mesh: &TriMesh, y_m: f32) -> Vec<SliceLoop> {
    use std::collections::HashMap;
    let weld = mesh.weld_map();
    let pos = |i: u32| mesh.positions.get(i as usize).copied();
    // segment endpoints are keyed by the welded edge they lie on
    let mut seg: Vec<[(u32, u32); 2]> = Vec::new();
    let mut point: HashMap<(u32, u32), [f32; 2]> = HashMap::new();
    for t in &mesh.triangles {
        let Some(w) = t
            .iter()
            .map(|&i| weld.get(i as usize).copied())
            .collect::<Option<Vec<u32>>>()
        else {
            continue;
        };
        let Some(p) = w.iter().map(|&i| pos(i)).collect::<Option<Vec<_>>>() else {
            continue;
        };
        let above: Vec<bool> = p.iter().map(|v| v.y >= y_m).collect();
        if above.iter().all(|&a| a) || above.iter().all(|&a| !a) {
            continue;
        }
        let mut ends: Vec<(u32, u32)> = Vec::with_capacity(2);
        for k in 0..3 {
            let (a, b) = (k, (k + 1) % 3);
            if above[a] != above[b] {
                let key = (w[a].min(w[b]), w[a].max(w[b]));
                let (pa, pb) = if w[a] < w[b] {
                    (p[a], p[b])
                } else {
                    (p[b], p[a])
                };
                point.entry(key).or_insert_with(|| {
                    let d = pb.y - pa.y;
                    let s = if d.abs() > 0.0 { (y_m - pa.y) / d } else { 0.5 };
                    let q = pa + s.clamp(0.0, 1.0) * (pb - pa);
                    [q.x, q.z]
                });
                ends.push(key);
            }
        }
        if ends.len() == 2 && ends[0] != ends[1] {
            seg.push([ends[0], ends[1]]);
        }
    }
    // adjacency: key -> segments touching it
    let mut at: HashMap<(u32, u32), Vec<usize>> = HashMap::new();
    for (i, s) in seg.iter().enumerate() {
        at.entry(s[0]).or_default().push(i);
        at.entry(s[1]).or_default().push(i);
    }
    let mut used = vec![false; seg.len()];
    let mut loops = Vec::new();
    for start in 0..seg.len() {
        if used[start] {
            continue;
        }
        used[start] = true;
        let first = seg[start][0];
        let mut keys = vec![first, seg[start][1]];
        let mut closed = false;
        loop {
            let cur = keys[keys.len() - 1];
            if cur == first {
                keys.pop();
                closed = true;
                break;
            }
            let next = at
                .get(&cur)
                .and_then(|v| v.iter().copied().find(|&s| !used[s]));
            let Some(s) = next else { break };
            used[s] = true;
            let other = if seg[s][0] == cur {
                seg[s][1]
            } else {
                seg[s][0]
            };
            keys.push(other);
        }
        let points: Vec<[f32; 2]> = keys.iter().filter_map(|k| point.get(k).copied()).collect();
        loops.push(make_loop(points, closed));
    }
    loops
}

fn make_loop(points: Vec<[f32; 2]>, closed: bool) -> SliceLoop {
    let n = points.len();
    let mut perimeter = 0.0f32;
    let mut area2 = 0.0f32;
    let segs = if closed { n } else { n.saturating_sub(1) };
    for i in 0..segs {
        let a = points[i];
        let b = points[(i + 1) % n];
        perimeter += ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
        area2 += a[0] * b[1] - b[0] * a[1];
    }
    SliceLoop {
        points,
        closed,
        perimeter_m: perimeter,
        area_m2: if closed { 0.5 * area2.abs() } else { 0.0 },
    }
}

/// Torso girth at height `y_m` (metres): perimeter of the largest-area closed slice loop, so
/// arms (and legs, below the crotch) are excluded. 0 when the plane misses the mesh.
pub fn girth_at(mesh: &TriMesh, y_m: f32) -> f32 {
    slice_loops(mesh, y_m)
        .into_iter()
        .filter(|l| l.closed)
        .max_by(|a, b| a.area_m2.total_cmp(&b.area_m2))
        .map(|l| l.perimeter_m)
        .unwrap_or(0.0)
}

/// Chest, waist and hip girths at the standard fractions of the height above the lowest vertex.
pub fn body_girths(mesh: &TriMesh) -> Girths {
    let b = mesh_y_range(mesh);
    let h = b.1 - b.0;
    Girths {
        chest_m: girth_at(mesh, b.0 + CHEST_HEIGHT_FRAC * h),
        waist_m: girth_at(mesh, b.0 + WAIST_HEIGHT_FRAC * h),
        hips_m: girth_at(mesh, b.0 + HIPS_HEIGHT_FRAC * h),
    }
}

fn mesh_y_range(mesh: &TriMesh) -> (f32, f32) {
    let mut lo = f32::INFINITY;
    let mut hi = f32::NEG_INFINITY;
    for t in &mesh.triangles {
        for &i in t {
            if let Some(p) = mesh.positions.get(i as usize) {
                lo = lo.min(p.y);
                hi = hi.max(p.y);
            }
        }
    }
    if lo > hi {
        (0.0, 0.0)
    } else {
        (lo, hi)
    }
}
