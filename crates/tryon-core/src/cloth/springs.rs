//! Spring topology: stretch springs on the unique mesh edges and bend springs between the two
//! vertices opposite each interior edge (Provot; Choi & Ko's buckling simplification).

use glam::Vec3;
use std::collections::HashMap;

/// A spring between particles `i` and `j` with rest length `rest_m` (metres).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Spring {
    /// First particle.
    pub i: u32,
    /// Second particle.
    pub j: u32,
    /// Rest length, metres.
    pub rest_m: f32,
}

/// Builds (stretch, bend) springs for a triangle mesh at rest. Deterministic order: edges
/// sorted by vertex pair. Non-manifold edges (more than two triangles) get bend springs between
/// the first two triangles' opposite vertices only.
pub fn build_springs(pos: &[Vec3], triangles: &[[u32; 3]]) -> (Vec<Spring>, Vec<Spring>) {
    // edge (lo, hi) -> opposite vertices of the triangles using it
    let mut edges: HashMap<(u32, u32), [u32; 2]> = HashMap::with_capacity(triangles.len() * 2);
    let mut count: HashMap<(u32, u32), u8> = HashMap::with_capacity(triangles.len() * 2);
    for t in triangles {
        for k in 0..3 {
            let (a, b, o) = (t[k], t[(k + 1) % 3], t[(k + 2) % 3]);
            if a == b {
                continue;
            }
            let key = (a.min(b), a.max(b));
            let c = count.entry(key).or_insert(0);
            let e = edges.entry(key).or_insert([u32::MAX; 2]);
            if (*c as usize) < 2 {
                e[*c as usize] = o;
            }
            *c = c.saturating_add(1);
        }
    }
    let mut keys: Vec<(u32, u32)> = edges.keys().copied().collect();
    keys.sort_unstable();
    let len = |i: u32, j: u32| pos[i as usize].distance(pos[j as usize]);
    let mut stretch = Vec::with_capacity(keys.len());
    let mut bend = Vec::with_capacity(keys.len());
    for (a, b) in keys {
        stretch.push(Spring {
            i: a,
            j: b,
            rest_m: len(a, b),
        });
        let [o1, o2] = edges[&(a, b)];
        if o1 != u32::MAX && o2 != u32::MAX && o1 != o2 {
            bend.push(Spring {
                i: o1.min(o2),
                j: o1.max(o2),
                rest_m: len(o1, o2),
            });
        }
    }
    (stretch, bend)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quad_has_five_stretch_and_one_bend_spring() {
        let p = vec![Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0), Vec3::Y];
        let (s, b) = build_springs(&p, &[[0, 1, 2], [0, 2, 3]]);
        assert_eq!(s.len(), 5);
        assert_eq!(b.len(), 1);
        assert_eq!((b[0].i, b[0].j), (1, 3));
        assert!((b[0].rest_m - 2f32.sqrt()).abs() < 1e-6);
    }
}
