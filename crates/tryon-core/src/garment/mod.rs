//! Garments from sewing patterns: GarmentCode / GPG pattern JSON ([`pattern`]) → edge curves
//! sampled at the particle spacing ([`curve`]) → triangulated panels ([`panel_mesh`]) → placed
//! around and fitted to the avatar ([`place`], [`wrap`]) → finished on the real body mesh
//! ([`fit`]: seams pre-closed clear of the body, particles pushed out, right side outward) → seam
//! pairs and welding ([`sew`]). The cloth keeps the flat pattern's rest lengths, so the start
//! shape's distortion relaxes in the first frames.
//!
//! Units: pattern files use 1/`units_in_meter` m (usually cm); everything leaving this module is
//! in metres. Vertex correspondence along every stitch is exact: both edges get the same number
//! of samples and the triangulation never inserts points on the outline.

pub mod curve;
pub mod fit;
pub mod panel_mesh;
pub mod pattern;
pub mod place;
pub mod sew;
pub mod sleeve;
pub mod wrap;

pub use pattern::{read_pattern, Pattern, PatternError};
pub use place::fit_to_body;
pub use sew::{max_seam_gap_mm, weld_close_seams};

use crate::mesh::{Aabb, TriMesh};
use crate::params::SimParams;
use curve::EdgeCurve;
use glam::{DVec2, Vec3};
use serde_json::json;
use std::collections::HashSet;
use std::path::Path;

/// Chord-error tolerance of the edge sampling, as a fraction of the particle spacing
/// (0.2 mm at the default 1 cm spacing).
pub const CHORD_TOLERANCE_FRACTION: f64 = 0.02;

/// A meshed garment ready for the cloth solver. Positions in metres on the avatar.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Garment {
    /// Particle positions, metres (panels flat, placed around the body, not yet sewn).
    pub positions: Vec<Vec3>,
    /// Triangles; each one's normal `(b-a)×(c-a)` points to the fabric's right side (outward).
    pub triangles: Vec<[u32; 3]>,
    /// Per-vertex 2D panel coordinates, metres (the flat pattern), for export.
    pub uvs: Vec<[f32; 2]>,
    /// Panel index (into `panel_names`) of every vertex.
    pub panel_of_vertex: Vec<u16>,
    /// Panel names, in mesh order.
    pub panel_names: Vec<String>,
    /// Vertex pairs to sew (zero rest length); one pair per sample along every stitch.
    pub seams: Vec<[u32; 2]>,
    /// Per panel (as `panel_names`): for a sleeve (labelled `arm`, or tilted like one), the
    /// unit direction of its length as placed (its pre-wrap axis), which
    /// [`sleeve::align_sleeves`] turns onto the avatar's arm; `None` for other panels.
    pub sleeve_axes: Vec<Option<Vec3>>,
    /// Garment name (the pattern's file stem).
    pub name: String,
}

impl Garment {
    /// The garment as a [`TriMesh`] (smooth normals), e.g. for rendering before simulation.
    pub fn to_trimesh(&self) -> TriMesh {
        TriMesh::new(self.positions.clone(), self.triangles.clone())
    }

    /// Bounding box of the particles, metres.
    pub fn aabb(&self) -> Aabb {
        Aabb::from_points(&self.positions)
    }

    /// Total area of the triangles, square metres.
    pub fn area_m2(&self) -> f64 {
        self.triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| self.positions[i as usize]);
                0.5 * (b - a).cross(c - a).length() as f64
            })
            .sum()
    }

    /// Largest distance between paired seam vertices, millimetres.
    pub fn max_seam_gap_mm(&self) -> f32 {
        max_seam_gap_mm(&self.positions, &self.seams)
    }
}

/// Per-panel mesh facts kept beside a [`Garment`] (for tests, `inspect` and diagnostics).
#[derive(Debug, Clone, PartialEq)]
pub struct PanelInfo {
    /// Panel name.
    pub name: String,
    /// First garment vertex of the panel.
    pub first_vertex: u32,
    /// Number of vertices.
    pub vertex_count: u32,
    /// Garment vertex indices along every edge, start to end inclusive (n + 1 for n segments).
    pub edge_vertices: Vec<Vec<u32>>,
    /// Exact panel area (curves integrated), square metres.
    pub exact_area_m2: f64,
    /// Area of the panel's triangles (flat), square metres.
    pub mesh_area_m2: f64,
    /// +1 when the outline is counter-clockwise (right side = +local z), -1 when clockwise.
    pub winding: f64,
}

/// The curves of a panel's edges in panel coordinates, pattern units.
pub fn panel_curves(panel: &pattern::Panel) -> Vec<EdgeCurve> {
    panel
        .edges
        .iter()
        .map(|e| EdgeCurve::new(panel.vertices[e.start], panel.vertices[e.end], &e.curvature))
        .collect()
}

/// Most particles a garment may have (a full-length dress at 2 mm spacing is about 400 000).
pub const MAX_GARMENT_PARTICLES: usize = 2_000_000;

/// Loads, meshes, places and fits a pattern file; `params.particle_spacing_m` sets the mesh size.
pub fn load_garment(path: &Path, body: &Aabb, params: &SimParams) -> Result<Garment, PatternError> {
    let pattern = read_pattern(path)?;
    build_garment(&pattern, body, params.particle_spacing_m as f64).map(|(g, _)| g)
}

/// Loads a pattern like [`load_garment`] and finishes it on the real body mesh ([`fit`]):
/// seams the wrap left open are pre-closed clear of the body, particles inside the body are
/// pushed out and the panels are oriented with their right side outward.
pub fn load_garment_on(
    path: &Path,
    body: &TriMesh,
    params: &SimParams,
) -> Result<Garment, PatternError> {
    let mut g = load_garment(path, &body.aabb(), params)?;
    finish_on_body(&mut g, body);
    Ok(g)
}

/// The body-aware steps of [`load_garment_on`] on an already built garment: sleeves turned onto
/// the arms ([`sleeve`]), then [`fit`].
pub fn finish_on_body(g: &mut Garment, body: &TriMesh) {
    sleeve::align_sleeves(
        &mut g.positions,
        &g.panel_of_vertex,
        &mut g.sleeve_axes,
        &body.positions,
    );
    let exact = crate::mesh::exact::ExactBody::new(body);
    for _ in 0..3 {
        if fit::preclose_seams(&mut g.positions, &g.seams, &exact) == 0 {
            break;
        }
    }
    fit::push_out(&mut g.positions, &exact, fit::CLEARANCE_M);
    fit::orient_outward(&g.positions, &mut g.triangles, &g.panel_of_vertex, &exact);
}

/// Meshes a parsed pattern at `spacing_m` metres, pre-wraps its panels around the body parts
/// ([`wrap`]) and fits it to `body`; also returns the per-panel facts.
pub fn build_garment(
    pattern: &Pattern,
    body: &Aabb,
    spacing_m: f64,
) -> Result<(Garment, Vec<PanelInfo>), PatternError> {
    build_garment_with(pattern, body, spacing_m, true)
}

/// [`build_garment`] with the pre-wrap optional: `wrap = false` leaves the panels flat where the
/// file places them.
pub fn build_garment_with(
    pattern: &Pattern,
    body: &Aabb,
    spacing_m: f64,
    wrap: bool,
) -> Result<(Garment, Vec<PanelInfo>), PatternError> {
    let file = pattern.file.clone();
    let u = pattern.units_in_meter;
    let mesh_err = |panel: &str, what: String| PatternError::Mesh {
        file: file.clone(),
        panel: panel.to_string(),
        what,
    };
    if !(spacing_m.is_finite() && spacing_m > 0.0) {
        return Err(mesh_err(
            "*",
            format!("invalid particle spacing {spacing_m} m"),
        ));
    }
    if pattern.panels.len() > u16::MAX as usize {
        return Err(mesh_err(
            "*",
            format!("too many panels ({})", pattern.panels.len()),
        ));
    }
    let spacing_u = spacing_m * u;
    let tol_u = CHORD_TOLERANCE_FRACTION * spacing_u;

    // Edge curves and their segment counts; stitched edges share the larger count.
    let curves: Vec<Vec<EdgeCurve>> = pattern.panels.iter().map(panel_curves).collect();
    let mut counts: Vec<Vec<usize>> = curves
        .iter()
        .map(|cs| {
            cs.iter()
                .map(|c| c.segment_count(spacing_u, tol_u))
                .collect()
        })
        .collect();
    for s in &pattern.stitches {
        let n = counts[s.a.panel][s.a.edge].max(counts[s.b.panel][s.b.edge]);
        counts[s.a.panel][s.a.edge] = n;
        counts[s.b.panel][s.b.edge] = n;
    }
    // Refuse patterns whose mesh would be absurdly large (a damaged file, wrong units) before
    // sampling or meshing anything: boundary samples plus the interior particles the area needs.
    let mut estimate = 0.0f64;
    let estimates = pattern::panel_particle_estimates(pattern, spacing_m);
    for (panel, (panel_particles, area_m2)) in pattern.panels.iter().zip(estimates) {
        estimate += panel_particles;
        if estimate > MAX_GARMENT_PARTICLES as f64 {
            return Err(mesh_err(
                &panel.name,
                format!(
                    "the pattern would need about {estimate:.3e} particles at {spacing_m} m spacing ({area_m2:.3e} m² in this panel), more than {MAX_GARMENT_PARTICLES}; check units_in_meter and the vertex coordinates"
                ),
            ));
        }
    }

    let mut g = Garment {
        name: pattern.name.clone(),
        ..Default::default()
    };
    let mut infos = Vec::with_capacity(pattern.panels.len());
    let mut placed_units = Vec::new();
    let mut placements = Vec::with_capacity(pattern.panels.len());
    let mut partner: std::collections::HashMap<(usize, usize), usize> = Default::default();
    for s in &pattern.stitches {
        partner.insert((s.a.panel, s.a.edge), s.b.panel);
        partner.insert((s.b.panel, s.b.edge), s.a.panel);
    }
    for (pi, panel) in pattern.panels.iter().enumerate() {
        let cs = &curves[pi];
        let signed = curve::loop_signed_area(cs);
        let perimeter = curve::loop_length(cs);
        if !signed.is_finite() || signed.abs() <= 1e-9 * perimeter * perimeter {
            return Err(mesh_err(
                &panel.name,
                "outline encloses no area".to_string(),
            ));
        }
        let winding = signed.signum();
        // Boundary samples (metres, panel frame) and per-edge local vertex ranges.
        let mut boundary: Vec<DVec2> = Vec::new();
        let mut stitched_to: Vec<Option<usize>> = Vec::new();
        let mut local_edges: Vec<Vec<u32>> = Vec::with_capacity(cs.len());
        for (ei, c) in cs.iter().enumerate() {
            let n = counts[pi][ei];
            let pts = c.sample(n);
            let first = boundary.len() as u32;
            local_edges.push((0..=n as u32).map(|k| first + k).collect());
            boundary.extend(pts[..n].iter().map(|p| *p / u));
            stitched_to.extend(std::iter::repeat_n(partner.get(&(pi, ei)).copied(), n));
        }
        let nb = boundary.len() as u32;
        for e in &mut local_edges {
            for v in e.iter_mut() {
                if *v == nb {
                    *v = 0;
                }
            }
        }
        let mesh = panel_mesh::triangulate_polygon(&boundary, spacing_m, winding)
            .map_err(|w| mesh_err(&panel.name, w))?;
        let base = placed_units.len() as u32;
        let r = place::rotation_matrix(panel.rotation_deg);
        for p in &mesh.points {
            placed_units.push(place::place_point(*p * u, &r, panel.translation));
            g.uvs.push([p.x as f32, p.y as f32]);
            g.panel_of_vertex.push(pi as u16);
        }
        g.triangles
            .extend(mesh.triangles.iter().map(|t| t.map(|i| i + base)));
        placements.push(wrap::PanelPlacement {
            outline: boundary.iter().map(|p| *p * u).collect(),
            rotation: r,
            translation: panel.translation,
            arm: match panel.label.as_deref() {
                Some(l) => l == "arm",
                // unlabelled: a panel tilted 20-80 degrees in its plane is a sleeve
                None => {
                    let x = r * glam::DVec3::X;
                    let tilt = x.y.abs().atan2(x.x.abs()).to_degrees();
                    (20.0..=80.0).contains(&tilt) && (r * glam::DVec3::Z).z.abs() > 0.95
                }
            },
            points: base as usize..placed_units.len(),
            stitched_to,
        });
        g.panel_names.push(panel.name.clone());
        infos.push(PanelInfo {
            name: panel.name.clone(),
            first_vertex: base,
            vertex_count: mesh.points.len() as u32,
            edge_vertices: local_edges
                .into_iter()
                .map(|e| e.into_iter().map(|v| v + base).collect())
                .collect(),
            exact_area_m2: signed.abs() / (u * u),
            mesh_area_m2: panel_mesh::triangles_area(&mesh.points, &mesh.triangles),
            winding,
        });
    }
    g.sleeve_axes = placements
        .iter()
        .map(|p| {
            p.arm
                .then(|| (p.rotation * glam::DVec3::X).as_vec3().normalize_or_zero())
        })
        .collect();
    if wrap {
        wrap::wrap_panels(&mut placed_units, &placements);
    }
    g.positions = fit_to_body(&placed_units, u, body);
    if g.positions.iter().any(|p| !p.is_finite()) {
        return Err(PatternError::NonFinite {
            file,
            at: "placed panel positions".to_string(),
        });
    }
    g.seams = sew::seam_pairs(pattern, &infos);
    Ok((g, infos))
}

/// Pattern facts as JSON for `tryon inspect PATTERN.json`: `panels`, `edges`, `stitches`
/// (counts), `darts`, `area_m2` (exact, curves integrated), `perimeter_m`, `units_in_meter`,
/// `panel_list` (per panel: name, label, edges, curved_edges, winding, area_m2, perimeter_m) and
/// `mesh` (particles, triangles, seams, max_seam_gap_mm at the default 1 cm spacing on the
/// reference body).
pub fn inspect_pattern_json(path: &Path) -> Result<serde_json::Value, PatternError> {
    let pattern = read_pattern(path)?;
    let u = pattern.units_in_meter;
    let mut area = 0.0;
    let mut perimeter = 0.0;
    let mut edges = 0;
    let mut list = Vec::new();
    for p in &pattern.panels {
        let cs = panel_curves(p);
        let a = curve::loop_signed_area(&cs);
        let l = curve::loop_length(&cs);
        area += a.abs() / (u * u);
        perimeter += l / u;
        edges += cs.len();
        list.push(json!({
            "name": p.name,
            "label": p.label,
            "edges": cs.len(),
            "curved_edges": cs.iter().filter(|c| !c.is_straight()).count(),
            "winding": if a >= 0.0 { "ccw" } else { "cw" },
            "area_m2": a.abs() / (u * u),
            "perimeter_m": l / u,
        }));
    }
    let spacing = SimParams::default().particle_spacing_m as f64;
    let (g, _) = build_garment(&pattern, &reference_body_aabb(), spacing)?;
    let sewn_edges: HashSet<(usize, usize)> = pattern
        .stitches
        .iter()
        .flat_map(|s| [(s.a.panel, s.a.edge), (s.b.panel, s.b.edge)])
        .collect();
    Ok(json!({
        "path": path.display().to_string(),
        "kind": "pattern",
        "name": pattern.name,
        "units_in_meter": u,
        "panels": pattern.panels.len(),
        "edges": edges,
        "stitches": pattern.stitches.len(),
        "darts": pattern.dart_count(),
        "sewn_edges": sewn_edges.len(),
        "area_m2": area,
        "perimeter_m": perimeter,
        "panel_list": list,
        "mesh": {
            "particle_spacing_m": spacing,
            "particles": g.positions.len(),
            "triangles": g.triangles.len(),
            "seams": g.seams.len(),
            "max_seam_gap_mm": g.max_seam_gap_mm(),
            "bbox_min_m": g.aabb().min.to_array(),
            "bbox_max_m": g.aabb().max.to_array(),
        },
    }))
}

/// Box of the reference body the patterns were made for (1.72 m, feet at y = 0, facing +Z):
/// fitting a garment to it leaves the garment where its file puts it.
pub fn reference_body_aabb() -> Aabb {
    let h = place::REFERENCE_HEIGHT_M as f32;
    Aabb {
        min: Vec3::new(-0.563, 0.0, place::REFERENCE_BACK_Z_M as f32),
        max: Vec3::new(0.563, h, 0.375),
    }
}
