//! Coarser display copies of the avatar (levels of detail), so the renderer draws about as many
//! triangles as the view can show. A software rasteriser pays per triangle (vertex shading,
//! set-up, binning: about 0.15 µs each on lavapipe), and at the default zoom the bundled
//! mannequin's 62k triangles are 3 px² each on screen. Display only: collision, baking and
//! export always use the full mesh.
//!
//! Simplification is vertex clustering on a uniform grid with each cluster's point placed by
//! its quadric error (Lindstrom 2000, "Out-of-core simplification of large polygonal models"):
//! the point nearest, in the least-squares sense, to the planes of the triangles around the
//! cluster, so it stays on the surface rather than at the cluster's centroid. Normals are the
//! cluster's mean original normal, so smooth shading is kept.

use crate::mesh::TriMesh;
use glam::{DMat3, DVec3, Vec3};
use std::collections::HashMap;

/// Per-cluster sums: error quadric (A, b of `xᵀAx - 2bᵀx + c`), normals, positions.
#[derive(Debug, Clone, Copy)]
struct Cluster {
    a: DMat3,
    b: DVec3,
    weight: f64,
    normal: DVec3,
    position: DVec3,
    count: f64,
}

/// `mesh` simplified by clustering its vertices on a grid of `cell_m`-metre cubes. Triangles
/// keep their winding; triangles that collapse (two corners in one cell) are dropped, and each
/// remaining one appears once. Returns the mesh unchanged when `cell_m` is not positive.
pub fn simplify(mesh: &TriMesh, cell_m: f32) -> TriMesh {
    let bounds = mesh.aabb();
    if !(cell_m > 0.0 && cell_m.is_finite() && bounds.is_valid()) {
        return mesh.clone();
    }
    let cell = cell_m as f64;
    let origin = bounds.min.as_dvec3();
    let n = mesh.positions.len();
    let key = |p: Vec3| {
        let q = (p.as_dvec3() - origin) / cell;
        (q.x.floor() as i64, q.y.floor() as i64, q.z.floor() as i64)
    };
    let mut index: HashMap<(i64, i64, i64), u32> = HashMap::new();
    let mut clusters: Vec<Cluster> = Vec::new();
    let mut cluster_of = vec![u32::MAX; n];
    for (i, p) in mesh.positions.iter().enumerate() {
        if !p.is_finite() {
            continue;
        }
        let c = *index.entry(key(*p)).or_insert_with(|| {
            // (not `Default`: glam's default matrix is the identity)
            clusters.push(Cluster {
                a: DMat3::ZERO,
                b: DVec3::ZERO,
                weight: 0.0,
                normal: DVec3::ZERO,
                position: DVec3::ZERO,
                count: 0.0,
            });
            (clusters.len() - 1) as u32
        });
        cluster_of[i] = c;
        let cl = &mut clusters[c as usize];
        cl.position += p.as_dvec3();
        cl.count += 1.0;
        cl.normal += mesh
            .normals
            .get(i)
            .copied()
            .unwrap_or(Vec3::ZERO)
            .as_dvec3();
    }
    let valid = |t: &[u32; 3]| {
        t.iter()
            .all(|&i| (i as usize) < n && cluster_of[i as usize] != u32::MAX)
    };
    // quadrics: each triangle's plane, weighted by its area, added to its corners' clusters
    for t in mesh.triangles.iter().filter(|t| valid(t)) {
        let [a, b, c] = t.map(|i| mesh.positions[i as usize].as_dvec3());
        let cross = (b - a).cross(c - a);
        let area2 = cross.length();
        if area2 <= 0.0 || !area2.is_finite() {
            continue;
        }
        let nrm = cross / area2;
        let d = nrm.dot(a);
        let w = 0.5 * area2;
        let outer = DMat3::from_cols(nrm * nrm.x, nrm * nrm.y, nrm * nrm.z);
        let mut seen = [u32::MAX; 3];
        for (k, &i) in t.iter().enumerate() {
            let c = cluster_of[i as usize];
            if seen[..k].contains(&c) {
                continue;
            }
            seen[k] = c;
            let cl = &mut clusters[c as usize];
            cl.a += outer * w;
            cl.b += nrm * (d * w);
            cl.weight += w;
        }
    }
    // each cluster's point: the quadric's minimum, regularised towards the mean position (so
    // flat and ridge-only clusters, whose quadric is singular, stay at their centroid), kept
    // within the cluster's cell
    let positions: Vec<Vec3> = clusters
        .iter()
        .map(|cl| {
            let mean = cl.position / cl.count.max(1.0);
            let reg = 1e-3 * cl.weight.max(1e-12);
            let a = cl.a + DMat3::from_diagonal(DVec3::splat(reg));
            let b = cl.b + mean * reg;
            let x = if a.determinant().abs() > 1e-30 {
                a.inverse() * b
            } else {
                mean
            };
            let lo = origin + ((mean - origin) / cell).floor() * cell;
            let x = if x.is_finite() {
                x.clamp(lo - DVec3::splat(0.5 * cell), lo + DVec3::splat(1.5 * cell))
            } else {
                mean
            };
            x.as_vec3()
        })
        .collect();
    let normals: Vec<Vec3> = clusters
        .iter()
        .map(|cl| cl.normal.as_vec3().normalize_or(Vec3::Y))
        .collect();
    let mut seen = std::collections::HashSet::new();
    let mut triangles = Vec::new();
    for t in mesh.triangles.iter().filter(|t| valid(t)) {
        let c = t.map(|i| cluster_of[i as usize]);
        if c[0] == c[1] || c[1] == c[2] || c[0] == c[2] {
            continue;
        }
        let mut sorted = c;
        sorted.sort_unstable();
        if seen.insert(sorted) {
            triangles.push(c);
        }
    }
    TriMesh {
        positions,
        normals,
        triangles,
    }
}

/// Levels of detail of `mesh` for display: `(cell size in metres, mesh)` from finest to
/// coarsest, starting with the mesh itself (cell 0). A level is kept only when it has at most
/// two thirds of the triangles of the previous one, and levels stop below 500 triangles.
pub fn levels(mesh: &TriMesh) -> Vec<(f32, TriMesh)> {
    let mut out = vec![(0.0, mesh.clone())];
    let mut cell = 0.006f32;
    while cell <= 0.1 {
        let prev = out.last().map(|(_, m)| m.triangles.len()).unwrap_or(0);
        let m = simplify(mesh, cell);
        if m.triangles.len() < 500 {
            break;
        }
        if 3 * m.triangles.len() <= 2 * prev {
            out.push((cell, m));
        }
        cell *= 1.5;
    }
    out
}

/// Index into `levels` (cell sizes in metres, ascending, the first 0) of the coarsest level
/// whose cells are at most `max_cell_px` pixels on screen at `px_per_m` pixels per metre.
pub fn pick(cells_m: &[f32], px_per_m: f32, max_cell_px: f32) -> usize {
    if !(px_per_m > 0.0 && px_per_m.is_finite()) {
        return 0;
    }
    cells_m
        .iter()
        .rposition(|&c| c * px_per_m <= max_cell_px)
        .unwrap_or(0)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sphere(subdiv: u32) -> TriMesh {
        // a UV sphere of radius 0.1 m, closed, outward wound
        let (rings, segs) = (subdiv, 2 * subdiv);
        let mut p = vec![Vec3::new(0.0, 0.1, 0.0)];
        for r in 1..rings {
            let th = std::f32::consts::PI * r as f32 / rings as f32;
            for s in 0..segs {
                let ph = std::f32::consts::TAU * s as f32 / segs as f32;
                p.push(0.1 * Vec3::new(th.sin() * ph.cos(), th.cos(), -th.sin() * ph.sin()));
            }
        }
        p.push(Vec3::new(0.0, -0.1, 0.0));
        let bottom = (p.len() - 1) as u32;
        let at = |r: u32, s: u32| 1 + (r - 1) * segs + s % segs;
        let mut t = Vec::new();
        for s in 0..segs {
            t.push([0, at(1, s), at(1, s + 1)]);
            t.push([bottom, at(rings - 1, s + 1), at(rings - 1, s)]);
        }
        for r in 1..rings - 1 {
            for s in 0..segs {
                t.push([at(r, s), at(r + 1, s), at(r + 1, s + 1)]);
                t.push([at(r, s), at(r + 1, s + 1), at(r, s + 1)]);
            }
        }
        TriMesh::new(p, t)
    }

    #[test]
    fn clustering_keeps_the_surface_and_its_winding() {
        let m = sphere(64);
        let s = simplify(&m, 0.02);
        assert!(
            s.triangles.len() * 4 < m.triangles.len(),
            "{} -> {}",
            m.triangles.len(),
            s.triangles.len()
        );
        assert!(s.triangles.len() > 100);
        // points stay near the sphere (quadric placement), far closer than the cell size
        let worst = s
            .positions
            .iter()
            .map(|p| (p.length() - 0.1).abs())
            .fold(0.0f32, f32::max);
        assert!(worst < 0.004, "worst radial error {worst} m");
        // every triangle still faces outwards
        for t in &s.triangles {
            let [a, b, c] = t.map(|i| s.positions[i as usize]);
            assert!(
                (b - a).cross(c - a).dot(a + b + c) > 0.0,
                "inward triangle {t:?}"
            );
        }
        // enclosed volume within 3 % of the original's
        let vol = |m: &TriMesh| -> f32 {
            m.triangles
                .iter()
                .map(|t| {
                    let [a, b, c] = t.map(|i| m.positions[i as usize]);
                    a.dot(b.cross(c)) / 6.0
                })
                .sum()
        };
        let (v0, v1) = (vol(&m), vol(&s));
        assert!((v1 / v0 - 1.0).abs() < 0.03, "volume {v0} -> {v1}");
    }

    #[test]
    fn levels_shrink_and_pick_follows_the_screen_size() {
        let m = sphere(96);
        let lv = levels(&m);
        assert!(lv.len() >= 3, "{} levels", lv.len());
        assert_eq!(lv[0].0, 0.0);
        for w in lv.windows(2) {
            assert!(w[1].0 > w[0].0);
            assert!(3 * w[1].1.triangles.len() <= 2 * w[0].1.triangles.len());
        }
        let cells: Vec<f32> = lv.iter().map(|(c, _)| *c).collect();
        // close up (many pixels per metre): the full mesh; far away: the coarsest level
        assert_eq!(pick(&cells, 1e5, 5.0), 0);
        assert_eq!(pick(&cells, 1.0, 5.0), cells.len() - 1);
        assert_eq!(pick(&cells, f32::NAN, 5.0), 0);
        let mid = pick(&cells, 400.0, 5.0);
        assert!(cells[mid] * 400.0 <= 5.0);
        if mid + 1 < cells.len() {
            assert!(cells[mid + 1] * 400.0 > 5.0);
        }
    }
}
