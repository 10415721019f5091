//! Body-aware finishing of a placed, pre-wrapped garment (the real avatar mesh, not its box):
//!
//! 1. **Pre-closing** ([`preclose_seams`]): seam pairs that the wrap left far apart (the
//!    shoulders of a t-shirt start a torso depth apart, and pulling them straight together
//!    crosses the shoulder) are moved to their common midpoint, lifted clear of the body; the
//!    rest of the fabric follows with a smooth fall-off, so the garment starts sewn where it
//!    matters. The springs keep the flat pattern's rest lengths ([`super::sew::garment_to_cloth`]),
//!    so the distortion relaxes in the first frames.
//! 2. **Push-out** ([`push_out`]): every particle inside the body or closer than a clearance is
//!    moved to the closest surface point plus the clearance along the outward direction.
//! 3. **Orientation** ([`orient_outward`]): triangles are flipped where needed so their normal
//!    points away from the body (the fabric's right side outward).

use crate::mesh::exact::ExactBody;
use glam::Vec3;

/// Seam pairs farther apart than this after the wrap are pre-closed, metres (0: all pairs, so
/// the garment starts sewn and welds on the first frame).
pub const PRECLOSE_MIN_GAP_M: f32 = 0.0;
/// Fall-off radius of the pre-closing displacement around the moved seam vertices, metres.
pub const PRECLOSE_RADIUS_M: f32 = 0.07;
/// Clearance kept between the pushed-out fabric and the body surface, metres.
pub const CLEARANCE_M: f32 = 0.008;

/// Outward point at `clearance` from the body for `p` when `p` is inside the body or closer
/// than `clearance`; `None` when `p` is already clear.
fn clear_of(body: &ExactBody, p: Vec3, clearance: f32) -> Option<Vec3> {
    let inside = body.is_inside(p);
    let cp = body.closest_point(p)?;
    let d = p - cp;
    let dist = d.length();
    if !inside && dist >= clearance {
        return None;
    }
    let dir = if inside { -d } else { d };
    let n = dir.try_normalize()?;
    Some(cp + n * clearance)
}

/// Moves the two vertices of every seam pair farther apart than [`PRECLOSE_MIN_GAP_M`] to their
/// midpoint (lifted clear of the body); the other vertices follow the nearest moved vertices
/// with a Gaussian fall-off of radius [`PRECLOSE_RADIUS_M`] (3D distance, so panels already sewn
/// to each other move together). Returns how many pairs were moved.
pub fn preclose_seams(positions: &mut [Vec3], seams: &[[u32; 2]], body: &ExactBody) -> usize {
    let n = positions.len();
    // clusters of vertices joined by seams (corners where several seams meet move as one)
    let mut parent: Vec<usize> = (0..n).collect();
    fn root(p: &mut [usize], mut x: usize) -> usize {
        while p[x] != x {
            p[x] = p[p[x]];
            x = p[x];
        }
        x
    }
    let mut pairs = 0;
    for &[a, b] in seams {
        let (a, b) = (a as usize, b as usize);
        if a >= n || b >= n {
            continue;
        }
        let far = positions[a].distance(positions[b]) > PRECLOSE_MIN_GAP_M;
        if far || PRECLOSE_MIN_GAP_M <= 0.0 {
            let (ra, rb) = (root(&mut parent, a), root(&mut parent, b));
            if ra != rb {
                parent[ra.max(rb)] = ra.min(rb);
            }
            pairs += 1;
        }
    }
    let mut centre: std::collections::HashMap<usize, (Vec3, f32)> = Default::default();
    let mut members = vec![0usize; n];
    for v in 0..n {
        let r = root(&mut parent, v);
        members[v] = r;
        let e = centre.entry(r).or_insert((Vec3::ZERO, 0.0));
        e.0 += positions[v];
        e.1 += 1.0;
    }
    let mut moved: Vec<(usize, Vec3, Vec3)> = Vec::new(); // (vertex, original, displacement)
    let mut is_moved = vec![false; n];
    let mut target: std::collections::HashMap<usize, Vec3> = Default::default();
    for (&r, &(sum, k)) in &centre {
        if k < 2.0 {
            continue;
        }
        let mid = sum / k;
        target.insert(r, clear_of(body, mid, 2.0 * CLEARANCE_M).unwrap_or(mid));
    }
    for v in 0..n {
        if let Some(t) = target.get(&members[v]) {
            moved.push((v, positions[v], *t - positions[v]));
            is_moved[v] = true;
        }
    }
    if moved.is_empty() {
        return 0;
    }
    let r2 = PRECLOSE_RADIUS_M * PRECLOSE_RADIUS_M;
    let reach2 = 9.0 * r2;
    let orig: Vec<Vec3> = positions.to_vec();
    for (v, p) in positions.iter_mut().enumerate() {
        if is_moved[v] {
            continue;
        }
        let q = orig[v];
        let (mut sum, mut wsum, mut dmin2) = (Vec3::ZERO, 0.0f32, f32::INFINITY);
        for &(_, o, d) in &moved {
            let d2 = q.distance_squared(o);
            if d2 > reach2 {
                continue;
            }
            dmin2 = dmin2.min(d2);
            // sharper weights than the fall-off so the nearest seam dominates
            let w = (-4.0 * d2 / r2).exp().max(1e-30);
            sum += w * d;
            wsum += w;
        }
        if wsum > 0.0 {
            *p = q + sum / wsum * (-dmin2 / r2).exp();
        }
    }
    for &(v, o, d) in &moved {
        positions[v] = o + d;
    }
    pairs
}

/// Moves every position inside the body, or closer to it than `clearance` metres, to the
/// closest surface point plus `clearance` outward. Returns how many moved.
pub fn push_out(positions: &mut [Vec3], body: &ExactBody, clearance: f32) -> usize {
    let mut count = 0;
    for p in positions.iter_mut() {
        if let Some(q) = clear_of(body, *p, clearance) {
            *p = q;
            count += 1;
        }
    }
    count
}

/// Flips triangles whose normal `(b-a)×(c-a)` points toward the body (decided per panel by
/// area-weighted vote, so a panel stays consistently oriented). `panel_of_vertex` gives each
/// vertex's panel. Returns the number of panels flipped.
pub fn orient_outward(
    positions: &[Vec3],
    triangles: &mut [[u32; 3]],
    panel_of_vertex: &[u16],
    body: &ExactBody,
) -> usize {
    let panels = panel_of_vertex
        .iter()
        .map(|&p| p as usize + 1)
        .max()
        .unwrap_or(0);
    let mut vote = vec![0.0f64; panels];
    for t in triangles.iter() {
        let [a, b, c] = t.map(|i| positions[i as usize]);
        let n = (b - a).cross(c - a);
        let centre = (a + b + c) / 3.0;
        let Some(cp) = body.closest_point(centre) else {
            continue;
        };
        let mut out = centre - cp;
        if body.is_inside(centre) {
            out = -out;
        }
        let Some(out) = out.try_normalize() else {
            continue;
        };
        let p = panel_of_vertex[t[0] as usize] as usize;
        vote[p] += n.dot(out) as f64;
    }
    let mut flipped = 0;
    for (p, v) in vote.iter().enumerate() {
        if *v < 0.0 {
            flipped += 1;
            for t in triangles.iter_mut() {
                if panel_of_vertex[t[0] as usize] as usize == p {
                    t.swap(1, 2);
                }
            }
        }
    }
    flipped
}

/// Fraction (0..1, by area) of triangles whose normal points away from the body.
pub fn outward_fraction(positions: &[Vec3], triangles: &[[u32; 3]], body: &ExactBody) -> f64 {
    let (mut good, mut all) = (0.0f64, 0.0f64);
    for t in triangles {
        let [a, b, c] = t.map(|i| positions[i as usize]);
        let n = (b - a).cross(c - a);
        let area = 0.5 * n.length() as f64;
        let centre = (a + b + c) / 3.0;
        let Some(cp) = body.closest_point(centre) else {
            continue;
        };
        let mut out = centre - cp;
        if body.is_inside(centre) {
            out = -out;
        }
        all += area;
        if n.dot(out) > 0.0 {
            good += area;
        }
    }
    if all > 0.0 {
        good / all
    } else {
        1.0
    }
}
