//! Mesh topology facts (closed? manifold? how big?) computed after welding vertices by position.
//!
//! Avatars duplicate vertices at UV seams; welding by exact position first means a seam does not
//! count as an open boundary. Used by `tryon inspect` and by the mannequin tests.

use std::collections::HashMap;

use serde::Serialize;

use super::TriMesh;

/// What `tryon inspect` reports about a mesh. Lengths in metres.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MeshFacts {
    /// Number of vertex records (including seam duplicates).
    pub vertices: usize,
    /// Number of triangles.
    pub triangles: usize,
    /// Number of distinct vertex positions (exact bitwise comparison).
    pub unique_positions: usize,
    /// Bounding-box minimum corner of the used vertices, metres.
    pub bbox_min_m: [f32; 3],
    /// Bounding-box maximum corner of the used vertices, metres.
    pub bbox_max_m: [f32; 3],
    /// Y extent, metres.
    pub height_m: f32,
    /// True when there are triangles and no boundary edge (every welded edge has a partner).
    pub closed: bool,
    /// Welded edges used by exactly one triangle.
    pub boundary_edges: usize,
    /// Welded edges used by three or more triangles.
    pub non_manifold_edges: usize,
    /// Triangles with two corners at the same welded position (ignored for the edge counts) or
    /// with an out-of-range index.
    pub degenerate_triangles: usize,
}

impl MeshFacts {
    /// Closed and free of non-manifold edges: a watertight 2-manifold surface.
    pub fn is_closed_manifold(&self) -> bool {
        self.closed && self.non_manifold_edges == 0
    }
}

/// Undirected welded edge -> number of triangles using it.
pub fn welded_edge_counts(mesh: &TriMesh) -> HashMap<(u32, u32), u32> {
    let weld = mesh.weld_map();
    let mut edges: HashMap<(u32, u32), u32> = HashMap::with_capacity(mesh.triangles.len() * 2);
    for t in &mesh.triangles {
        let Some(w) = welded_triangle(&weld, t) else {
            continue;
        };
        for k in 0..3 {
            let (a, b) = (w[k], w[(k + 1) % 3]);
            *edges.entry((a.min(b), a.max(b))).or_insert(0) += 1;
        }
    }
    edges
}

/// The triangle with welded indices, or None when degenerate / out of range.
fn welded_triangle(weld: &[u32], t: &[u32; 3]) -> Option<[u32; 3]> {
    let a = *weld.get(t[0] as usize)?;
    let b = *weld.get(t[1] as usize)?;
    let c = *weld.get(t[2] as usize)?;
    (a != b && b != c && a != c).then_some([a, b, c])
}

/// Computes the facts of a mesh (welded by exact position). Never panics, even on bad indices.
pub fn facts(mesh: &TriMesh) -> MeshFacts {
    let weld = mesh.weld_map();
    let unique_positions = weld
        .iter()
        .enumerate()
        .filter(|(i, w)| **w as usize == *i)
        .count();
    let mut min = [f32::INFINITY; 3];
    let mut max = [f32::NEG_INFINITY; 3];
    let mut degenerate = 0usize;
    for t in &mesh.triangles {
        if welded_triangle(&weld, t).is_none() {
            degenerate += 1;
        }
        for &i in t {
            if let Some(p) = mesh.positions.get(i as usize) {
                for (k, v) in p.to_array().into_iter().enumerate() {
                    min[k] = min[k].min(v);
                    max[k] = max[k].max(v);
                }
            }
        }
    }
    if mesh.triangles.is_empty() {
        min = [0.0; 3];
        max = [0.0; 3];
    }
    let edges = welded_edge_counts(mesh);
    let boundary_edges = edges.values().filter(|&&c| c == 1).count();
    let non_manifold_edges = edges.values().filter(|&&c| c > 2).count();
    MeshFacts {
        vertices: mesh.positions.len(),
        triangles: mesh.triangles.len(),
        unique_positions,
        bbox_min_m: min,
        bbox_max_m: max,
        height_m: max[1] - min[1],
        closed: !mesh.triangles.is_empty() && boundary_edges == 0,
        boundary_edges,
        non_manifold_edges,
        degenerate_triangles: degenerate,
    }
}
