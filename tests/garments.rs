//! Garment pipeline tests: every shared GarmentCode/GPG pattern loads and meshes with the exact
//! panel area, stitched edges have equal vertex counts, malformed files give clear errors, our
//! own garments fit the default body, and welding all seams gives one connected, consistently
//! oriented mesh.
//!
//! Tests that read `../shared/data` print a skip notice and return when it is absent.

use glam::{DVec2, Vec3};
use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};
use tryon::garment::curve::EdgeCurve;
use tryon::garment::pattern::{parse_pattern, PatternError};
use tryon::garment::{
    build_garment, build_garment_with, load_garment, panel_curves, read_pattern,
    reference_body_aabb, sew, Garment,
};
use tryon::{Aabb, SimParams};

fn shared_data() -> Option<PathBuf> {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data");
    if p.is_dir() {
        Some(p)
    } else {
        eprintln!(
            "skipping: {} not found (shared test data absent)",
            p.display()
        );
        None
    }
}

/// All shared patterns (the GPG annotated template is JSON with `//` comments: the reader
/// blanks comments, so it is included too).
fn shared_patterns(data: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for dir in ["patterns/garmentcode", "patterns/gpg"] {
        if let Ok(rd) = std::fs::read_dir(data.join(dir)) {
            for e in rd.flatten() {
                let p = e.path();
                if p.extension().is_some_and(|x| x == "json") {
                    out.push(p);
                }
            }
        }
    }
    out.sort();
    out
}

fn own_garments() -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("garments");
    let mut out: Vec<PathBuf> = std::fs::read_dir(&dir)
        .map(|rd| {
            rd.flatten()
                .map(|e| e.path())
                .filter(|p| p.extension().is_some_and(|x| x == "json"))
                .collect()
        })
        .unwrap_or_default();
    out.sort();
    out
}

/// Independent area check: dense polyline (10,000 points per edge) shoelace.
fn dense_area(curves: &[EdgeCurve]) -> f64 {
    let mut pts: Vec<DVec2> = Vec::new();
    for c in curves {
        for k in 0..10_000 {
            pts.push(c.point(k as f64 / 10_000.0));
        }
    }
    let n = pts.len();
    ((0..n)
        .map(|i| pts[i].perp_dot(pts[(i + 1) % n]))
        .sum::<f64>()
        * 0.5)
        .abs()
}

fn min_angle_deg(g: &Garment) -> f32 {
    let mut worst = 180.0f32;
    for t in &g.triangles {
        let p = t.map(|i| g.positions[i as usize]);
        for k in 0..3 {
            let (a, b, c) = (p[k], p[(k + 1) % 3], p[(k + 2) % 3]);
            let ang = (b - a).angle_between(c - a).to_degrees();
            worst = worst.min(ang);
        }
    }
    worst
}

#[test]
fn every_shared_pattern_meshes_with_the_exact_area() {
    let Some(data) = shared_data() else { return };
    let files = shared_patterns(&data);
    assert!(
        files.len() >= 9,
        "expected the 9 shared patterns, found {}",
        files.len()
    );
    let body = reference_body_aabb();
    for f in &files {
        let pattern = read_pattern(f).unwrap_or_else(|e| panic!("{e}"));
        let (g, infos) =
            build_garment_with(&pattern, &body, 0.01, false).unwrap_or_else(|e| panic!("{e}"));
        let u = pattern.units_in_meter;
        let mut worst_rel = 0.0f64;
        let (mut exact_total, mut mesh_total) = (0.0, 0.0);
        for (panel, info) in pattern.panels.iter().zip(&infos) {
            let curves = panel_curves(panel);
            let dense = dense_area(&curves) / (u * u);
            assert!(
                (dense - info.exact_area_m2).abs() <= 1e-6 * info.exact_area_m2,
                "{}: {}: analytic area {} vs dense {}",
                f.display(),
                panel.name,
                info.exact_area_m2,
                dense
            );
            let rel = (info.mesh_area_m2 - info.exact_area_m2).abs() / info.exact_area_m2;
            worst_rel = worst_rel.max(rel);
            assert!(
                rel < 0.005,
                "{}: {}: mesh area error {:.3}%",
                f.display(),
                panel.name,
                rel * 100.0
            );
            exact_total += info.exact_area_m2;
            mesh_total += info.mesh_area_m2;
            // triangles face the right side: 2D winding equals the outline's
            let first = info.first_vertex as usize;
            for t in g.triangles.iter().filter(|t| {
                (t[0] as usize) >= first && (t[0] as usize) < first + info.vertex_count as usize
            }) {
                let [a, b, c] =
                    t.map(|i| DVec2::new(g.uvs[i as usize][0] as f64, g.uvs[i as usize][1] as f64));
                assert!((b - a).perp_dot(c - a) * info.winding > 0.0);
            }
        }
        // placed 3D area equals flat area (rigid placement at the reference body)
        assert!(((g.area_m2() - mesh_total) / mesh_total).abs() < 1e-4);
        // the pre-wrap bends panels but keeps their area within a few per cent
        let (w, _) = build_garment(&pattern, &body, 0.01).unwrap_or_else(|e| panic!("{e}"));
        let wrapped_rel = (w.area_m2() - mesh_total) / mesh_total;
        assert!(
            wrapped_rel.abs() < 0.15,
            "{}: wrapped area off by {:.1}%",
            f.display(),
            wrapped_rel * 100.0
        );
        println!(
            "  wrapped area {:+.2}%, initial seam gap {:.0} mm (flat {:.0} mm)",
            wrapped_rel * 100.0,
            w.max_seam_gap_mm(),
            g.max_seam_gap_mm()
        );
        println!(
            "{:<40} panels {:2} stitches {:2} particles {:6} triangles {:6} seams {:5} area {:.4} m2 worst panel area err {:.4}% total err {:.4}% min angle {:.1} deg initial seam gap {:.0} mm",
            f.file_name().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default(),
            pattern.panels.len(),
            pattern.stitches.len(),
            g.positions.len(),
            g.triangles.len(),
            g.seams.len(),
            exact_total,
            worst_rel * 100.0,
            (mesh_total - exact_total).abs() / exact_total * 100.0,
            min_angle_deg(&g),
            g.max_seam_gap_mm()
        );
    }
}

#[test]
fn stitched_edges_have_equal_vertex_counts_and_spacing() {
    let Some(data) = shared_data() else { return };
    let mut files = shared_patterns(&data);
    files.extend(own_garments());
    for f in &files {
        let pattern = read_pattern(f).unwrap_or_else(|e| panic!("{e}"));
        for spacing in [0.01, 0.025] {
            let (g, infos) = build_garment(&pattern, &reference_body_aabb(), spacing)
                .unwrap_or_else(|e| panic!("{e}"));
            for (si, s) in pattern.stitches.iter().enumerate() {
                let va = &infos[s.a.panel].edge_vertices[s.a.edge];
                let vb = &infos[s.b.panel].edge_vertices[s.b.edge];
                assert_eq!(va.len(), vb.len(), "{}: stitch {si}", f.display());
                assert!(va.len() >= 2);
            }
            // boundary segments are at most the spacing long (flat pattern coordinates)
            for info in &infos {
                for e in &info.edge_vertices {
                    for w in e.windows(2) {
                        let (a, b) = (g.uvs[w[0] as usize], g.uvs[w[1] as usize]);
                        let d = ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt();
                        assert!(
                            d <= spacing as f32 * 1.001 + 1e-6,
                            "{}: segment {d} m",
                            f.display()
                        );
                    }
                }
            }
            let n_pairs: usize = pattern
                .stitches
                .iter()
                .map(|s| infos[s.a.panel].edge_vertices[s.a.edge].len())
                .sum();
            assert!(
                g.seams.len() <= n_pairs
                    && g.seams.len() + 2 * pattern.stitches.len() >= n_pairs / 2
            );
        }
    }
}

/// Edge use count per directed edge after welding all seams: (connected components,
/// boundary edges, edges used twice in the same direction).
fn topology(c: &tryon::cloth::Cloth) -> (usize, usize, usize) {
    let n = c.pos.len();
    let mut parent: Vec<usize> = (0..n).collect();
    fn find(p: &mut [usize], mut x: usize) -> usize {
        while p[x] != x {
            p[x] = p[p[x]];
            x = p[x];
        }
        x
    }
    let mut directed: HashMap<(u32, u32), u32> = HashMap::new();
    let mut used = HashSet::new();
    for t in &c.triangles {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            *directed.entry((a, b)).or_default() += 1;
            let (ra, rb) = (find(&mut parent, a as usize), find(&mut parent, b as usize));
            parent[ra] = rb;
            used.insert(a);
        }
    }
    let mut roots = HashSet::new();
    for &v in &used {
        roots.insert(find(&mut parent, v as usize));
    }
    let mut boundary = 0;
    let mut same_dir = 0;
    for (&(a, b), &k) in &directed {
        if k > 1 {
            same_dir += 1;
        }
        if !directed.contains_key(&(b, a)) {
            boundary += 1;
        }
    }
    (roots.len(), boundary, same_dir)
}

#[test]
fn welding_every_seam_gives_one_connected_oriented_garment() {
    let Some(data) = shared_data() else { return };
    let params = SimParams::default();
    let mut files = vec![
        data.join("patterns/garmentcode/tshirt.json"),
        data.join("patterns/garmentcode/pants-long.json"),
        data.join("patterns/garmentcode/skirt-2panel.json"),
    ];
    files.extend(own_garments());
    for f in &files {
        let g = load_garment(f, &reference_body_aabb(), &params).unwrap_or_else(|e| panic!("{e}"));
        let mut cloth = sew::garment_to_cloth(&g, &params);
        let n0 = cloth.pos.len();
        let m0: f32 = cloth.mass.iter().sum();
        let welded = sew::weld_all_seams(&mut cloth);
        assert!(welded > 0);
        assert!(cloth.seams.is_empty());
        assert_eq!(sew::max_seam_gap_mm(&cloth.pos, &cloth.seams), 0.0);
        let m1: f32 = cloth.mass.iter().sum();
        assert!((m0 - m1).abs() < 1e-4 * m0);
        let (components, boundary, same_dir) = topology(&cloth);
        println!(
            "{:<28} {} -> {} particles, {} welded pairs, components {components}, boundary edges {boundary}, same-direction edges {same_dir}, stretch {} bend {}",
            f.file_name().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default(),
            n0,
            cloth.pos.len(),
            welded,
            cloth.stretch.len(),
            cloth.bend.len()
        );
        assert_eq!(
            components,
            1,
            "{}: sewn garment is not one piece",
            f.display()
        );
        assert_eq!(
            same_dir,
            0,
            "{}: seams join panels with opposite right sides",
            f.display()
        );
    }
}

#[test]
fn circle_skirt_arcs_are_concentric() {
    let Some(data) = shared_data() else { return };
    let p = read_pattern(&data.join("patterns/garmentcode/skirt-circle.json"))
        .unwrap_or_else(|e| panic!("{e}"));
    let mut centers = Vec::new();
    for panel in &p.panels {
        for c in panel_curves(panel) {
            if let EdgeCurve::Arc { center, .. } = c {
                centers.push((panel.name.clone(), center));
            }
        }
    }
    assert!(centers.len() >= 2);
    let front: Vec<_> = centers.iter().filter(|(n, _)| n == "skirt_front").collect();
    assert_eq!(front.len(), 2);
    assert!((front[0].1 - front[1].1).length() < 1e-3, "{:?}", front);
}

#[test]
fn own_garments_fit_the_body_and_gpg_frame_is_lifted() {
    let params = SimParams::default();
    // MakeHuman male box (metres), the stand-in for the default mannequin.
    let male = Aabb {
        min: Vec3::new(-0.566, 0.0, -0.100),
        max: Vec3::new(0.566, 1.730, 0.377),
    };
    let files = own_garments();
    for name in ["tshirt", "skirt", "trousers", "dress"] {
        assert!(
            files
                .iter()
                .any(|f| f.file_stem().is_some_and(|s| s == name)),
            "garments/{name}.json missing"
        );
    }
    for f in &files {
        let g = load_garment(f, &male, &params).unwrap_or_else(|e| panic!("{e}"));
        let b = g.aabb();
        println!(
            "{:<16} particles {:5} triangles {:5} seams {:4} bbox {:?}..{:?} initial gap {:.0} mm",
            g.name,
            g.positions.len(),
            g.triangles.len(),
            g.seams.len(),
            b.min,
            b.max,
            g.max_seam_gap_mm()
        );
        assert!(b.min.y >= -0.01 && b.max.y <= male.max.y, "{}", f.display());
        assert!(
            b.min.z < 0.0 && b.max.z > 0.1,
            "{}: panels should surround the body",
            f.display()
        );
        assert!(!g.seams.is_empty());
    }
    if let Some(data) = shared_data() {
        let tee = load_garment(&data.join("patterns/gpg/tee.json"), &male, &params)
            .unwrap_or_else(|e| panic!("{e}"));
        let gc = load_garment(
            &data.join("patterns/garmentcode/tshirt.json"),
            &male,
            &params,
        )
        .unwrap_or_else(|e| panic!("{e}"));
        let (a, b) = (tee.aabb(), gc.aabb());
        assert!(
            (a.max.y - b.max.y).abs() < 0.05,
            "GPG tee top {} vs GarmentCode {}",
            a.max.y,
            b.max.y
        );
    }
}

#[test]
fn spacing_controls_particle_count() {
    let Some(data) = shared_data() else { return };
    let f = data.join("patterns/garmentcode/tshirt.json");
    let coarse = SimParams {
        particle_spacing_m: 0.02,
        ..SimParams::default()
    };
    let a = load_garment(&f, &reference_body_aabb(), &SimParams::default())
        .unwrap_or_else(|e| panic!("{e}"));
    let b = load_garment(&f, &reference_body_aabb(), &coarse).unwrap_or_else(|e| panic!("{e}"));
    let ratio = a.positions.len() as f64 / b.positions.len() as f64;
    println!(
        "tshirt particles: 1 cm {} / 2 cm {} (ratio {ratio:.2})",
        a.positions.len(),
        b.positions.len()
    );
    assert!(ratio > 3.0 && ratio < 5.0);
    // mean edge length is near the spacing
    let mut sum = 0.0f64;
    let mut cnt = 0usize;
    for t in &a.triangles {
        for k in 0..3 {
            sum += a.positions[t[k] as usize].distance(a.positions[t[(k + 1) % 3] as usize]) as f64;
            cnt += 1;
        }
    }
    let mean = sum / cnt as f64;
    println!("tshirt mean edge length at 1 cm: {:.2} cm", mean * 100.0);
    assert!(mean > 0.006 && mean < 0.0125);
}

// ---------- malformed patterns ----------

const GOOD: &str = r#"{
  "pattern": {
    "panels": {
      "front": {
        "vertices": [[0, 0], [40, 0], [40, 60], [0, 60]],
        "edges": [{"endpoints": [0, 1]}, {"endpoints": [1, 2]},
                  {"endpoints": [2, 3], "curvature": {"type": "circle", "params": [30, 0, 1]}},
                  {"endpoints": [3, 0]}],
        "translation": [-20, 90, 25], "rotation": [0, 0, 0], "label": "body"
      },
      "back": {
        "vertices": [[0, 0], [40, 0], [40, 60], [0, 60]],
        "edges": [{"endpoints": [0, 1]}, {"endpoints": [1, 2], "curvature": [0.5, 0.1]},
                  {"endpoints": [2, 3]}, {"endpoints": [3, 0]}],
        "translation": [20, 90, -20], "rotation": [0, 180, 0]
      }
    },
    "stitches": [
      [{"panel": "front", "edge": 1}, {"panel": "back", "edge": 3}],
      [{"panel": "front", "edge": 3}, {"panel": "back", "edge": 1}, "right_wrong"]
    ]
  },
  "properties": {"curvature_coords": "relative", "units_in_meter": 100}
}"#;

fn write_temp(name: &str, text: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("tryon-garment-tests-{}", std::process::id()));
    let _ = std::fs::create_dir_all(&dir);
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap_or_else(|e| panic!("{e}"));
    p
}

fn load_err(name: &str, text: &str) -> PatternError {
    let p = write_temp(name, text);
    match load_garment(&p, &reference_body_aabb(), &SimParams::default()) {
        Ok(_) => panic!("{name}: expected an error"),
        Err(e) => {
            let msg = e.to_string();
            assert!(msg.contains(name), "error does not name the file: {msg}");
            println!("{msg}");
            e
        }
    }
}

#[test]
fn the_good_example_loads_with_both_curvature_forms_and_right_wrong() {
    let p = write_temp("good.json", GOOD);
    let pat = read_pattern(&p).unwrap_or_else(|e| panic!("{e}"));
    assert!(pat.stitches[1].right_wrong && !pat.stitches[0].right_wrong);
    let (g, infos) =
        build_garment(&pat, &reference_body_aabb(), 0.01).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(g.panel_names.len(), 2);
    assert_eq!(g.panel_of_vertex.len(), g.positions.len());
    assert_eq!(g.uvs.len(), g.positions.len());
    for info in &infos {
        assert!((info.mesh_area_m2 - info.exact_area_m2).abs() < 0.005 * info.exact_area_m2);
    }
    // right_wrong pairs start with start
    let s = pat.stitches[1];
    let va = &infos[s.a.panel].edge_vertices[s.a.edge];
    let vb = &infos[s.b.panel].edge_vertices[s.b.edge];
    assert!(g.seams.contains(&[va[0], vb[0]]));
    let s = pat.stitches[0];
    let va = &infos[s.a.panel].edge_vertices[s.a.edge];
    let vb = &infos[s.b.panel].edge_vertices[s.b.edge];
    assert!(g.seams.contains(&[va[0], vb[vb.len() - 1]]));
    // the back panel is rotated 180 deg about y: its right side faces -z
    let back = infos.iter().position(|i| i.name == "back").unwrap_or(0);
    let t = g
        .triangles
        .iter()
        .find(|t| g.panel_of_vertex[t[0] as usize] as usize == back)
        .copied()
        .unwrap_or([0, 0, 0]);
    let [a, b, c] = t.map(|i| g.positions[i as usize]);
    assert!((b - a).cross(c - a).z < 0.0);
    let v = tryon::garment::inspect_pattern_json(&p).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(v["panels"], 2);
    assert_eq!(v["stitches"], 2);
    assert_eq!(v["edges"], 8);
    let area = v["area_m2"].as_f64().unwrap_or(0.0);
    // two 0.4 x 0.6 rectangles plus a circular segment and a Bezier bulge
    assert!(area > 0.48 && area < 0.56, "{area}");
}

#[test]
fn malformed_json_reports_line_and_column() {
    let e = load_err(
        "broken.json",
        "{\n  \"pattern\": {\n    \"panels\": [1, 2,,]\n  }\n}",
    );
    match e {
        PatternError::Json { line, column, .. } => {
            assert_eq!(line, 3);
            assert!(column > 10);
        }
        other => panic!("wrong error: {other}"),
    }
    assert!(matches!(
        load_err("nan.json", &GOOD.replace("[40, 0]", "[NaN, 0]")),
        PatternError::Json { .. }
    ));
    assert!(matches!(
        load_err("empty.json", ""),
        PatternError::Json { .. }
    ));
    assert!(matches!(
        load_err("notpattern.json", "[1, 2, 3]"),
        PatternError::Format { .. }
    ));
    assert!(matches!(
        load_err(
            "wrongtype.json",
            &GOOD.replace("\"translation\": [-20, 90, 25]", "\"translation\": \"up\"")
        ),
        PatternError::Format { .. }
    ));
    assert!(matches!(
        load_err(
            "badcurve.json",
            &GOOD.replace("\"type\": \"circle\"", "\"type\": \"spline\"")
        ),
        PatternError::Format { .. }
    ));
}

#[test]
fn validation_errors_name_the_panel_edge_or_stitch() {
    // loop not closed
    let e = load_err(
        "open.json",
        &GOOD.replacen("{\"endpoints\": [3, 0]}", "{\"endpoints\": [2, 0]}", 1),
    );
    assert!(
        matches!(e, PatternError::LoopNotClosed { ref panel, edge: 2, .. } if panel == "front"),
        "{e}"
    );
    // vertex index out of range
    let e = load_err(
        "vertex.json",
        &GOOD.replacen("{\"endpoints\": [3, 0]}", "{\"endpoints\": [3, 7]}", 1),
    );
    assert!(
        matches!(
            e,
            PatternError::VertexOutOfRange {
                index: 7,
                edge: 3,
                ..
            }
        ),
        "{e}"
    );
    let e = load_err(
        "negvertex.json",
        &GOOD.replacen("{\"endpoints\": [0, 1]}", "{\"endpoints\": [-1, 1]}", 1),
    );
    assert!(
        matches!(e, PatternError::VertexOutOfRange { index: -1, .. }),
        "{e}"
    );
    // unknown panel in a stitch
    let e = load_err(
        "panel.json",
        &GOOD.replace(
            "{\"panel\": \"back\", \"edge\": 3}",
            "{\"panel\": \"sleeve\", \"edge\": 3}",
        ),
    );
    assert!(
        matches!(e, PatternError::UnknownPanel { stitch: 0, ref panel, .. } if panel == "sleeve"),
        "{e}"
    );
    // edge index out of range
    let e = load_err(
        "edge.json",
        &GOOD.replace(
            "{\"panel\": \"back\", \"edge\": 3}",
            "{\"panel\": \"back\", \"edge\": 4}",
        ),
    );
    assert!(
        matches!(
            e,
            PatternError::EdgeOutOfRange {
                stitch: 0,
                edge: 4,
                count: 4,
                ..
            }
        ),
        "{e}"
    );
    // an edge in two stitches
    let e = load_err(
        "twice.json",
        &GOOD.replace(
            "{\"panel\": \"back\", \"edge\": 1}",
            "{\"panel\": \"back\", \"edge\": 3}",
        ),
    );
    assert!(
        matches!(
            e,
            PatternError::EdgeInTwoStitches {
                edge: 3,
                first: 0,
                second: 1,
                ..
            }
        ),
        "{e}"
    );
    // degenerate arc: radius 10 < half chord 20
    let e = load_err("arc.json", &GOOD.replace("[30, 0, 1]", "[10, 0, 1]"));
    assert!(
        matches!(e, PatternError::DegenerateArc { edge: 2, .. }),
        "{e}"
    );
    // zero-length edge
    let e = load_err(
        "zero.json",
        &GOOD.replacen(
            "[[0, 0], [40, 0], [40, 60], [0, 60]]",
            "[[0, 0], [0, 0], [40, 60], [0, 60]]",
            1,
        ),
    );
    assert!(
        matches!(e, PatternError::ZeroLengthEdge { edge: 0, .. }),
        "{e}"
    );
    // non-finite after unit conversion
    let e = load_err(
        "units.json",
        &GOOD.replace("\"units_in_meter\": 100", "\"units_in_meter\": 1e-320"),
    );
    assert!(matches!(e, PatternError::NonFinite { .. }), "{e}");
    let e = load_err("huge.json", &GOOD.replace("[40, 60]", "[1e999, 60]"));
    assert!(
        matches!(
            e,
            PatternError::Json { .. } | PatternError::NonFinite { .. }
        ),
        "{e}"
    );
    // self-intersecting outline
    let bowtie = r#"{"pattern": {"panels": {"p": {"vertices": [[0, 0], [40, 60], [40, 0], [0, 60]],
        "edges": [{"endpoints": [0, 1]}, {"endpoints": [1, 2]}, {"endpoints": [2, 3]}, {"endpoints": [3, 0]}],
        "translation": [0, 0, 0], "rotation": [0, 0, 0]}}, "stitches": []}, "properties": {"units_in_meter": 100}}"#;
    let e = load_err("bowtie.json", bowtie);
    assert!(
        matches!(e, PatternError::Mesh { ref panel, .. } if panel == "p"),
        "{e}"
    );
    // missing file
    let e = load_garment(
        Path::new("/nonexistent/x.json"),
        &reference_body_aabb(),
        &SimParams::default(),
    );
    assert!(matches!(e, Err(PatternError::Io { .. })));
}

#[test]
fn no_input_panics() {
    // Every prefix of a valid file and a few mutations: an error or a garment, never a panic.
    let mut texts: Vec<String> = (0..GOOD.len())
        .step_by(7)
        .map(|k| GOOD[..k].to_string())
        .collect();
    texts.push(GOOD.replace("100", "0"));
    texts.push(GOOD.replace("100", "-5"));
    texts.push(GOOD.replace("[30, 0, 1]", "[20, 1, 1]"));
    texts.push(GOOD.replace("[30, 0, 1]", "[1e300, 0, 1]"));
    texts.push(GOOD.replace("[0.5, 0.1]", "[0.5, 1e300]"));
    texts.push(GOOD.replace("[0.5, 0.1]", "[0.5, 40]"));
    texts.push(GOOD.replace("\"rotation\": [0, 0, 0]", "\"rotation\": [1e300, 0, 0]"));
    texts.push(GOOD.replace("[0, 60]]", "[0, 1e-12]]"));
    for (i, t) in texts.iter().enumerate() {
        let r = parse_pattern(t, &format!("case{i}.json"), "case")
            .and_then(|p| build_garment(&p, &reference_body_aabb(), 0.02));
        if let Err(e) = r {
            assert!(e.to_string().contains(&format!("case{i}.json")));
        }
    }
}

/// Drape diagnostic (slow; run with `--ignored --nocapture`): the seam gap over time for the
/// t-shirt on the MakeHuman male at 2 cm spacing.
#[test]
#[ignore]
fn drape_closes_seams_diagnostic() {
    let Some(data) = shared_data() else { return };
    let params = SimParams {
        particle_spacing_m: 0.02,
        ..SimParams::default()
    };
    let body = tryon::scene::load_avatar(
        &data.join("avatars/makehuman-male.glb"),
        tryon::mesh::import::Units::M,
    )
    .unwrap_or_else(|e| panic!("{e}"))
    .mesh;
    let maps = tryon::bake::cpu::bake_cpu(&body, params.epsilon_m, params.map_size)
        .unwrap_or_else(|e| panic!("{e:?}"));
    let frames: usize = std::env::var("DRAPE_FRAMES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(180);
    let garment = std::env::var("DRAPE_GARMENT").unwrap_or_else(|_| "garments/tshirt.json".into());
    let g = load_garment(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join(&garment),
        &body.aabb(),
        &params,
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let cloth = sew::garment_to_cloth(&g, &params);
    let mut sim = tryon::sim::Simulation::new(cloth, maps, params.clone());
    sim.weld = Some(sew::weld_close_seams);
    for f in 0..frames {
        let s = sim.step_frame();
        if f % 20 == 0 || f + 1 == frames {
            let c = &sim.cloth;
            let mut gaps: Vec<(f32, [u32; 2])> = c
                .seams
                .iter()
                .map(|&[a, b]| (c.pos[a as usize].distance(c.pos[b as usize]), [a, b]))
                .collect();
            gaps.sort_by(|x, y| y.0.total_cmp(&x.0));
            let worst: Vec<String> = gaps
                .iter()
                .take(3)
                .map(|(d, [a, b])| {
                    format!(
                        "{:.0}mm@{:?}-{:?}",
                        d * 1e3,
                        c.pos[*a as usize],
                        c.pos[*b as usize]
                    )
                })
                .collect();
            println!(
                "frame {f:4} particles {:5} seams left {:4} welded {:3} KE {:.3e} max speed {:.2} worst {}",
                c.pos.len(),
                c.seams.len(),
                s.welded,
                c.kinetic_energy(),
                c.max_speed(),
                worst.join(" ")
            );
        }
    }
}
