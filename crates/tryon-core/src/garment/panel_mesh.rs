//! Triangulation of one panel outline: constrained Delaunay triangulation of the sampled
//! boundary polygon followed by Delaunay refinement (spade) for well-shaped triangles of about
//! the target particle spacing.
//!
//! The boundary is kept exactly as sampled: refinement runs with `keep_constraint_edges`, so no
//! Steiner point is ever put on an outline edge, and the first `boundary.len()` output vertices
//! are the boundary samples in order. Seam vertex correspondence therefore stays exact. (This is
//! checked after refinement; a violation is reported as an error, never silently accepted.)

use glam::DVec2;
use spade::{
    AngleLimit, ConstrainedDelaunayTriangulation, Point2, RefinementParameters, Triangulation,
};
use std::collections::HashSet;

/// A triangulated panel in 2D panel coordinates (metres).
#[derive(Debug, Clone, PartialEq)]
pub struct PanelMesh {
    /// Vertices, metres: first the boundary samples in loop order, then interior points.
    pub points: Vec<DVec2>,
    /// Triangles, oriented so that their 2D signed area has the sign of the outline's
    /// (so the 3D normal is the fabric's right side after placement).
    pub triangles: Vec<[u32; 3]>,
    /// Number of boundary vertices (the prefix of `points`).
    pub boundary_count: usize,
}

/// Smallest angle the refinement aims for, degrees.
pub const MIN_ANGLE_DEG: f64 = 25.0;

/// Triangulates the closed polygon `boundary` (metres, no repeated closing point) so that
/// triangles have at most the area of an equilateral triangle with side `spacing_m`.
/// `orientation_sign` is +1 for a CCW outline, -1 for CW: triangles get that 2D winding.
pub fn triangulate_polygon(
    boundary: &[DVec2],
    spacing_m: f64,
    orientation_sign: f64,
) -> Result<PanelMesh, String> {
    if boundary.len() < 3 {
        return Err(format!("outline has only {} points", boundary.len()));
    }
    if !(spacing_m.is_finite() && spacing_m > 0.0) {
        return Err(format!("invalid particle spacing {spacing_m} m"));
    }
    if boundary.iter().any(|p| !p.is_finite()) {
        return Err("outline has a non-finite point".to_string());
    }
    let owned = boundary.to_vec();
    // spade asserts on a few impossible-by-construction states; keep "never panic" even then.
    match std::panic::catch_unwind(move || triangulate_inner(&owned, spacing_m, orientation_sign)) {
        Ok(r) => r,
        Err(_) => Err("triangulation failed internally (degenerate outline)".to_string()),
    }
}

fn triangulate_inner(
    boundary: &[DVec2],
    spacing_m: f64,
    orientation_sign: f64,
) -> Result<PanelMesh, String> {
    let nb = boundary.len();
    let mut cdt: ConstrainedDelaunayTriangulation<Point2<f64>> =
        ConstrainedDelaunayTriangulation::new();
    let mut handles = Vec::with_capacity(nb);
    for (i, p) in boundary.iter().enumerate() {
        let h = cdt
            .insert(Point2::new(p.x, p.y))
            .map_err(|e| format!("boundary point {i} rejected: {e:?}"))?;
        if h.index() != i {
            return Err(format!(
                "outline touches itself: boundary point {i} coincides with point {}",
                h.index()
            ));
        }
        handles.push(h);
    }
    for i in 0..nb {
        let (a, b) = (handles[i], handles[(i + 1) % nb]);
        if !cdt.can_add_constraint(a, b) {
            return Err(format!(
                "outline intersects itself near boundary point {i} ({:.4}, {:.4}) m",
                boundary[i].x, boundary[i].y
            ));
        }
        cdt.add_constraint(a, b);
        if cdt.get_edge_from_neighbors(a, b).is_none() {
            return Err(format!(
                "outline passes through another outline point near boundary point {i}"
            ));
        }
    }
    let max_area = spacing_m * spacing_m * 3f64.sqrt() / 4.0;
    let poly_area = polygon_area(boundary).abs();
    let budget = (8.0 * poly_area / max_area) as usize + 10 * nb + 1000;
    let params = RefinementParameters::<f64>::new()
        .keep_constraint_edges()
        .exclude_outer_faces(true)
        .with_angle_limit(AngleLimit::from_deg(MIN_ANGLE_DEG))
        .with_max_allowed_area(max_area)
        .with_max_additional_vertices(budget);
    let result = cdt.refine(params);
    let excluded: HashSet<_> = result.excluded_faces.iter().copied().collect();

    // The outline must be intact: every boundary segment still an edge.
    for i in 0..nb {
        let (a, b) = (handles[i], handles[(i + 1) % nb]);
        if cdt.get_edge_from_neighbors(a, b).is_none() {
            return Err(format!("refinement split boundary segment {i}"));
        }
    }
    let points: Vec<DVec2> = cdt
        .vertices()
        .map(|v| {
            let p = v.position();
            DVec2::new(p.x, p.y)
        })
        .collect();
    let mut triangles = Vec::with_capacity(cdt.num_inner_faces());
    for f in cdt.inner_faces() {
        if excluded.contains(&f.fix()) {
            continue;
        }
        let [a, b, c] = f.vertices().map(|v| v.fix().index() as u32);
        // spade's inner faces are counter-clockwise.
        if orientation_sign >= 0.0 {
            triangles.push([a, b, c]);
        } else {
            triangles.push([a, c, b]);
        }
    }
    if triangles.is_empty() {
        return Err("outline encloses no area".to_string());
    }
    Ok(PanelMesh {
        points,
        triangles,
        boundary_count: nb,
    })
}

/// Shoelace signed area of a closed polygon (positive when counter-clockwise).
pub fn polygon_area(p: &[DVec2]) -> f64 {
    let n = p.len();
    (0..n).map(|i| p[i].perp_dot(p[(i + 1) % n])).sum::<f64>() * 0.5
}

/// Sum of the absolute areas of a triangle set.
pub fn triangles_area(points: &[DVec2], triangles: &[[u32; 3]]) -> f64 {
    triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| points[i as usize]);
            0.5 * (b - a).perp_dot(c - a).abs()
        })
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn square_keeps_its_boundary_and_area() {
        let mut b = Vec::new();
        for i in 0..10 {
            b.push(DVec2::new(i as f64 * 0.01, 0.0));
        }
        for i in 0..10 {
            b.push(DVec2::new(0.1, i as f64 * 0.01));
        }
        for i in 0..10 {
            b.push(DVec2::new(0.1 - i as f64 * 0.01, 0.1));
        }
        for i in 0..10 {
            b.push(DVec2::new(0.0, 0.1 - i as f64 * 0.01));
        }
        let m = triangulate_polygon(&b, 0.01, 1.0).expect("meshes");
        assert_eq!(&m.points[..40], &b[..]);
        assert!((triangles_area(&m.points, &m.triangles) - 0.01).abs() < 1e-12);
        for t in &m.triangles {
            let [p, q, r] = t.map(|i| m.points[i as usize]);
            assert!((q - p).perp_dot(r - p) > 0.0);
        }
        let bowtie = [
            DVec2::new(0.0, 0.0),
            DVec2::new(1.0, 1.0),
            DVec2::new(1.0, 0.0),
            DVec2::new(0.0, 1.0),
        ];
        assert!(triangulate_polygon(&bowtie, 0.1, 1.0).is_err());
    }
}
