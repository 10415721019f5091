//! Triangle meshes: the one mesh type shared by avatars, garments, bakers and renderers.

pub mod exact;

use glam::Vec3;

/// Axis-aligned bounding box in metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Aabb {
    /// Minimum corner (metres).
    pub min: Vec3,
    /// Maximum corner (metres).
    pub max: Vec3,
}

impl Aabb {
    /// The empty box (min = +inf, max = -inf); `grow` makes it real.
    pub const EMPTY: Aabb = Aabb {
        min: Vec3::splat(f32::INFINITY),
        max: Vec3::splat(f32::NEG_INFINITY),
    };

    /// Box around a set of points (EMPTY for none).
    pub fn from_points<'a>(points: impl IntoIterator<Item = &'a Vec3>) -> Aabb {
        let mut b = Aabb::EMPTY;
        for p in points {
            b.grow(*p);
        }
        b
    }

    /// Extends the box to contain `p`.
    pub fn grow(&mut self, p: Vec3) {
        self.min = self.min.min(p);
        self.max = self.max.max(p);
    }

    /// The smallest box holding both boxes.
    pub fn union(&self, o: &Aabb) -> Aabb {
        Aabb {
            min: self.min.min(o.min),
            max: self.max.max(o.max),
        }
    }

    /// True when the two boxes share a point (touching counts); false when either is empty.
    pub fn overlaps(&self, o: &Aabb) -> bool {
        self.min.cmple(o.max).all() && o.min.cmple(self.max).all()
    }

    /// Box enlarged by `pad` metres on every side.
    pub fn padded(&self, pad: f32) -> Aabb {
        Aabb {
            min: self.min - Vec3::splat(pad),
            max: self.max + Vec3::splat(pad),
        }
    }

    /// Extent (max - min), metres.
    pub fn size(&self) -> Vec3 {
        self.max - self.min
    }

    /// Centre point, metres.
    pub fn center(&self) -> Vec3 {
        0.5 * (self.min + self.max)
    }

    /// True when `p` lies inside or on the box.
    pub fn contains(&self, p: Vec3) -> bool {
        p.cmpge(self.min).all() && p.cmple(self.max).all()
    }

    /// True when min <= max on every axis and all values are finite.
    pub fn is_valid(&self) -> bool {
        self.min.is_finite() && self.max.is_finite() && self.min.cmple(self.max).all()
    }
}

/// An indexed triangle mesh in metres, Y up. Normals are per vertex and unit length.
#[derive(Debug, Clone, Default)]
pub struct TriMesh {
    /// Vertex positions, metres.
    pub positions: Vec<Vec3>,
    /// Unit vertex normals, one per position.
    pub normals: Vec<Vec3>,
    /// Triangles as vertex indices, counter-clockwise seen from outside.
    pub triangles: Vec<[u32; 3]>,
}

impl TriMesh {
    /// Builds a mesh and computes smooth normals (welded by position, area weighted).
    pub fn new(positions: Vec<Vec3>, triangles: Vec<[u32; 3]>) -> TriMesh {
        let mut m = TriMesh {
            normals: Vec::new(),
            positions,
            triangles,
        };
        m.compute_normals();
        m
    }

    /// Bounding box of the vertices that triangles use.
    pub fn aabb(&self) -> Aabb {
        let mut b = Aabb::EMPTY;
        for t in &self.triangles {
            for &i in t {
                b.grow(self.positions[i as usize]);
            }
        }
        b
    }

    /// Height (y extent) in metres.
    pub fn height(&self) -> f32 {
        self.aabb().size().y
    }

    /// For each vertex, the index of the first vertex at exactly the same position.
    /// Used so that UV seams (duplicated positions) do not crease normals or open the topology.
    pub fn weld_map(&self) -> Vec<u32> {
        use std::collections::HashMap;
        let mut first: HashMap<[u32; 3], u32> = HashMap::with_capacity(self.positions.len());
        self.positions
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let key = [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()];
                *first.entry(key).or_insert(i as u32)
            })
            .collect()
    }

    /// Recomputes area-weighted vertex normals, welding vertices by position first.
    pub fn compute_normals(&mut self) {
        let weld = self.weld_map();
        let welded: Vec<[u32; 3]> = self
            .triangles
            .iter()
            .map(|t| t.map(|i| weld[i as usize]))
            .collect();
        let acc = vertex_normals(&self.positions, &welded);
        self.normals = (0..self.positions.len())
            .map(|i| acc[weld[i] as usize])
            .collect();
    }

    /// Total surface area, square metres.
    pub fn area(&self) -> f32 {
        self.triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| self.positions[i as usize]);
                0.5 * (b - a).cross(c - a).length()
            })
            .sum()
    }

    /// Copy with every vertex moved `epsilon_m` metres along its normal (the paper's §3 offset).
    pub fn offset(&self, epsilon_m: f32) -> TriMesh {
        TriMesh {
            positions: self
                .positions
                .iter()
                .zip(&self.normals)
                .map(|(p, n)| *p + epsilon_m * *n)
                .collect(),
            normals: self.normals.clone(),
            triangles: self.triangles.clone(),
        }
    }
}

pub mod gltf_write;
pub mod import;
pub mod read;
pub mod topology;

/// Area-weighted vertex normals of `triangles` over `positions` (the cross product's length is
/// twice the area, so summing it weights by area), without welding: cloth seams stay separate
/// particles until they weld. Triangles with an index out of range or a non-finite normal are
/// skipped; a vertex without a usable triangle gets +Y. The one normal rule of the renderer,
/// the export, the cloth and the body meshes.
pub fn vertex_normals(positions: &[Vec3], triangles: &[[u32; 3]]) -> Vec<Vec3> {
    let mut acc = vec![Vec3::ZERO; positions.len()];
    for t in triangles {
        if t.iter().any(|&i| i as usize >= positions.len()) {
            continue;
        }
        let [a, b, c] = t.map(|i| positions[i as usize]);
        let n = (b - a).cross(c - a);
        if n.is_finite() {
            for &i in t {
                acc[i as usize] += n;
            }
        }
    }
    acc.into_iter().map(|n| n.normalize_or(Vec3::Y)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn union_holds_both_and_overlap_needs_a_shared_point() {
        let a = Aabb::from_points(&[Vec3::ZERO, Vec3::ONE]);
        let b = Aabb::from_points(&[Vec3::splat(2.0), Vec3::splat(3.0)]);
        let u = a.union(&b);
        assert_eq!((u.min, u.max), (Vec3::ZERO, Vec3::splat(3.0)));
        assert!(!a.overlaps(&b) && !b.overlaps(&a));
        assert!(a.overlaps(&u) && u.overlaps(&b));
        // touching faces share a point
        let c = Aabb::from_points(&[Vec3::new(1.0, 0.0, 0.0), Vec3::new(2.0, 1.0, 1.0)]);
        assert!(a.overlaps(&c));
        // the empty box meets nothing, and is the union's identity
        assert!(!Aabb::EMPTY.overlaps(&u) && !u.overlaps(&Aabb::EMPTY));
        let e = Aabb::EMPTY.union(&a);
        assert_eq!((e.min, e.max), (a.min, a.max));
    }
}
