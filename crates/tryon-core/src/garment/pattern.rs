//! Reader and validator for GarmentCode / Garment-Pattern-Generator sewing-pattern JSON.
//!
//! Both curvature encodings are accepted: the current typed form
//! (`{"type": "quadratic"|"cubic"|"circle", "params": ...}`) and the legacy `[u, v]` quadratic
//! control point. Files may contain `//` line comments (the GPG annotated template does); they are
//! blanked out before parsing so that JSON line/column numbers stay exact.
//!
//! Lengths stay in pattern units (1/`units_in_meter` m) here; conversion to metres happens when
//! the panels are meshed and placed. Every problem is a [`PatternError`] naming the file and the
//! panel, edge or stitch concerned; no input makes the reader panic.

use glam::{DVec2, DVec3};
use serde_json::Value;
use std::collections::HashMap;
use std::path::Path;

/// Everything that can be wrong with a pattern file. Every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum PatternError {
    /// The file could not be read (missing, not a regular file, over the size cap, I/O); the
    /// message names the file.
    #[error("{source}")]
    Io {
        /// File path as given.
        file: String,
        /// Why (names the file).
        source: crate::mesh::read::ReadError,
    },
    /// Not valid JSON (serde_json's message with 1-based line and column).
    #[error("{file}: malformed JSON at line {line}, column {column}: {message}")]
    Json {
        /// File path as given.
        file: String,
        /// 1-based line of the error.
        line: usize,
        /// 1-based column of the error.
        column: usize,
        /// serde_json's description.
        message: String,
    },
    /// Valid JSON that does not have the pattern structure (missing key, wrong type, ...).
    #[error("{file}: {at}: {what}")]
    Format {
        /// File path as given.
        file: String,
        /// Where in the document, e.g. `pattern.panels.front.edges[2].curvature`.
        at: String,
        /// What is wrong.
        what: String,
    },
    /// Consecutive edges of a panel do not share their endpoint, or the loop does not return.
    #[error(
        "{file}: panel '{panel}': edge loop not closed: edge {edge} ends at vertex {end} but edge {next} starts at vertex {next_start}"
    )]
    LoopNotClosed {
        /// File path as given.
        file: String,
        /// Panel name.
        panel: String,
        /// Index of the edge whose end does not match.
        edge: usize,
        /// Its end vertex.
        end: usize,
        /// Index of the following edge (cyclic).
        next: usize,
        /// That edge's start vertex.
        next_start: usize,
    },
    /// An edge refers to a vertex that does not exist.
    #[error(
        "{file}: panel '{panel}': edge {edge}: vertex index {index} out of range (panel has {count} vertices)"
    )]
    VertexOutOfRange {
        /// File path as given.
        file: String,
        /// Panel name.
        panel: String,
        /// Edge index.
        edge: usize,
        /// The bad vertex index.
        index: i64,
        /// Number of vertices in the panel.
        count: usize,
    },
    /// A stitch names a panel that is not in the pattern.
    #[error("{file}: stitch {stitch}: unknown panel '{panel}'")]
    UnknownPanel {
        /// File path as given.
        file: String,
        /// Stitch index.
        stitch: usize,
        /// The unknown panel name.
        panel: String,
    },
    /// A stitch refers to an edge index the panel does not have.
    #[error(
        "{file}: stitch {stitch}: panel '{panel}' edge index {edge} out of range (panel has {count} edges)"
    )]
    EdgeOutOfRange {
        /// File path as given.
        file: String,
        /// Stitch index.
        stitch: usize,
        /// Panel name.
        panel: String,
        /// The bad edge index.
        edge: i64,
        /// Number of edges in the panel.
        count: usize,
    },
    /// An edge appears in two stitches (or twice in one); seams are 1-to-1.
    #[error(
        "{file}: panel '{panel}' edge {edge} is used by stitch {first} and again by stitch {second} (each edge may be sewn once)"
    )]
    EdgeInTwoStitches {
        /// File path as given.
        file: String,
        /// Panel name.
        panel: String,
        /// Edge index.
        edge: usize,
        /// First stitch using it.
        first: usize,
        /// Second stitch using it.
        second: usize,
    },
    /// A circular arc whose radius is smaller than half its chord.
    #[error(
        "{file}: panel '{panel}': edge {edge}: degenerate arc: radius {radius} is smaller than half the chord {half_chord} (pattern units)"
    )]
    DegenerateArc {
        /// File path as given.
        file: String,
        /// Panel name.
        panel: String,
        /// Edge index.
        edge: usize,
        /// Arc radius, pattern units.
        radius: f64,
        /// Half the chord length, pattern units.
        half_chord: f64,
    },
    /// An edge whose two endpoints coincide.
    #[error("{file}: panel '{panel}': edge {edge} has zero length")]
    ZeroLengthEdge {
        /// File path as given.
        file: String,
        /// Panel name.
        panel: String,
        /// Edge index.
        edge: usize,
    },
    /// A number that is NaN or infinite (after unit conversion).
    #[error("{file}: {at}: value is not a finite number")]
    NonFinite {
        /// File path as given.
        file: String,
        /// Where in the document.
        at: String,
    },
    /// A panel that cannot be triangulated (self-intersecting outline, zero area, ...).
    #[error("{file}: panel '{panel}': cannot mesh: {what}")]
    Mesh {
        /// File path as given.
        file: String,
        /// Panel name.
        panel: String,
        /// What went wrong.
        what: String,
    },
}

/// How an edge bends, in the edge's relative frame (see SCHEMA.md): for `d = end - start` and
/// `n = (-d.y, d.x)`, the point `(u, v)` is `start + u d + v n`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Curvature {
    /// A straight segment.
    Straight,
    /// Quadratic Bezier with one relative control point `[u, v]`.
    Quadratic([f64; 2]),
    /// Cubic Bezier with two relative control points.
    Cubic([f64; 2], [f64; 2]),
    /// Circular arc, SVG-like.
    Circle {
        /// Radius, pattern units (absolute, not relative).
        radius: f64,
        /// The arc spans more than 180 degrees.
        large_arc: bool,
        /// The arc bulges to the right of start->end (negative `n` side).
        right: bool,
    },
}

/// One directed edge of a panel outline.
#[derive(Debug, Clone, PartialEq)]
pub struct Edge {
    /// Start vertex index.
    pub start: usize,
    /// End vertex index.
    pub end: usize,
    /// Shape of the edge.
    pub curvature: Curvature,
    /// Optional GarmentCode label (`"left_collar"`, ...).
    pub label: Option<String>,
}

/// One flat pattern piece.
#[derive(Debug, Clone, PartialEq)]
pub struct Panel {
    /// Panel name (its key in the file).
    pub name: String,
    /// 2D vertices, panel frame, pattern units, y up.
    pub vertices: Vec<DVec2>,
    /// The closed, ordered edge loop.
    pub edges: Vec<Edge>,
    /// 3D translation, pattern units.
    pub translation: DVec3,
    /// Euler angles `[rx, ry, rz]` in degrees, applied as `Rz * Ry * Rx`.
    pub rotation_deg: DVec3,
    /// Optional GarmentCode panel label (`"body"`, `"arm"`, `"leg"`, ...).
    pub label: Option<String>,
}

/// One side of a stitch: an edge of a panel (indices into [`Pattern::panels`] and its edges).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct EdgeRef {
    /// Panel index into `Pattern::panels`.
    pub panel: usize,
    /// Edge index into that panel's `edges`.
    pub edge: usize,
}

/// A seam joining two edges.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stitch {
    /// First edge.
    pub a: EdgeRef,
    /// Second edge.
    pub b: EdgeRef,
    /// `true` for GarmentCode's `"right_wrong"`: A.start pairs with B.start (default A.start
    /// pairs with B.end).
    pub right_wrong: bool,
}

/// A whole parsed and validated pattern.
#[derive(Debug, Clone, PartialEq)]
pub struct Pattern {
    /// File path as given (used in error messages).
    pub file: String,
    /// Garment name: the file stem.
    pub name: String,
    /// Pattern units per metre (100 = cm).
    pub units_in_meter: f64,
    /// Panels, in `panel_order` when the file has a complete one, else in file order.
    pub panels: Vec<Panel>,
    /// Stitches in file order.
    pub stitches: Vec<Stitch>,
}

impl Pattern {
    /// Index of the panel called `name`.
    pub fn panel_index(&self, name: &str) -> Option<usize> {
        self.panels.iter().position(|p| p.name == name)
    }

    /// Number of stitches whose two edges are in the same panel (darts).
    pub fn dart_count(&self) -> usize {
        self.stitches
            .iter()
            .filter(|s| s.a.panel == s.b.panel)
            .count()
    }
}

/// Reads and validates a pattern file.
pub fn read_pattern(path: &Path) -> Result<Pattern, PatternError> {
    let file = path.display().to_string();
    let text =
        crate::mesh::read::read_input_text(path, crate::mesh::read::PATTERN).map_err(|source| {
            PatternError::Io {
                file: file.clone(),
                source,
            }
        })?;
    let name = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "garment".to_string());
    parse_pattern(&text, &file, &name)
}

/// Particles each panel of `pattern` will need at `spacing_m` metres, estimated before any
/// meshing (cheap: curve lengths and areas only): its boundary samples plus the interior
/// particles its area needs at the triangular density of the mesher. Also the panel's area, m².
pub fn panel_particle_estimates(pattern: &Pattern, spacing_m: f64) -> Vec<(f64, f64)> {
    let u = pattern.units_in_meter;
    let spacing_u = spacing_m * u;
    let tol_u = super::CHORD_TOLERANCE_FRACTION * spacing_u;
    pattern
        .panels
        .iter()
        .map(|panel| {
            let curves = super::panel_curves(panel);
            let boundary: f64 = curves
                .iter()
                .map(|c| c.segment_count(spacing_u, tol_u) as f64)
                .sum();
            let area_m2 = super::curve::loop_signed_area(&curves).abs() / (u * u);
            let interior = area_m2 / (spacing_m * spacing_m) * 2.0 / 3f64.sqrt();
            let particles = boundary
                + if interior.is_finite() {
                    interior
                } else {
                    f64::MAX
                };
            (particles, area_m2)
        })
        .collect()
}

/// Total of [`panel_particle_estimates`]: about how many particles the garment will have.
pub fn estimate_particles(pattern: &Pattern, spacing_m: f64) -> f64 {
    panel_particle_estimates(pattern, spacing_m)
        .iter()
        .map(|(n, _)| n)
        .sum()
}

/// Replaces `//` line comments and `/* */` block comments outside strings by spaces, keeping
/// newlines, so that JSON error positions still match the original text.
pub fn strip_json_comments(text: &str) -> String {
    let b = text.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    let mut in_string = false;
    while i < b.len() {
        let c = b[i];
        if in_string {
            out.push(c);
            if c == b'\\' && i + 1 < b.len() {
                out.push(b[i + 1]);
                i += 2;
                continue;
            }
            if c == b'"' {
                in_string = false;
            }
            i += 1;
        } else if c == b'"' {
            in_string = true;
            out.push(c);
            i += 1;
        } else if c == b'/' && i + 1 < b.len() && b[i + 1] == b'/' {
            while i < b.len() && b[i] != b'\n' {
                out.push(b' ');
                i += 1;
            }
        } else if c == b'/' && i + 1 < b.len() && b[i + 1] == b'*' {
            out.extend_from_slice(b"  ");
            i += 2;
            while i < b.len() && !(b[i] == b'*' && i + 1 < b.len() && b[i + 1] == b'/') {
                out.push(if b[i] == b'\n' { b'\n' } else { b' ' });
                i += 1;
            }
            if i < b.len() {
                out.extend_from_slice(b"  ");
                i += 2;
            }
        } else {
            out.push(c);
            i += 1;
        }
    }
    // Only ASCII bytes were replaced by ASCII spaces, so UTF-8 stays valid.
    String::from_utf8(out).unwrap_or_else(|e| String::from_utf8_lossy(e.as_bytes()).into_owned())
}

/// Parses pattern JSON text. `file` is used in error messages, `name` becomes [`Pattern::name`].
pub fn parse_pattern(text: &str, file: &str, name: &str) -> Result<Pattern, PatternError> {
    let cleaned = strip_json_comments(text);
    let root: Value = serde_json::from_str(&cleaned).map_err(|e| PatternError::Json {
        file: file.to_string(),
        line: e.line(),
        column: e.column(),
        message: e.to_string(),
    })?;
    Reader { file }.pattern(&root, name)
}

struct Reader<'a> {
    file: &'a str,
}

impl Reader<'_> {
    fn fmt(&self, at: impl Into<String>, what: impl Into<String>) -> PatternError {
        PatternError::Format {
            file: self.file.to_string(),
            at: at.into(),
            what: what.into(),
        }
    }

    fn num(&self, v: &Value, at: &str) -> Result<f64, PatternError> {
        let x = v
            .as_f64()
            .ok_or_else(|| self.fmt(at, format!("expected a number, found {}", kind(v))))?;
        if !x.is_finite() {
            return Err(PatternError::NonFinite {
                file: self.file.to_string(),
                at: at.to_string(),
            });
        }
        Ok(x)
    }

    fn index(&self, v: &Value, at: &str) -> Result<i64, PatternError> {
        if let Some(i) = v.as_i64() {
            return Ok(i);
        }
        // Accept integral floats (1.0), which some writers produce.
        match v.as_f64() {
            Some(x) if x.is_finite() && x.fract() == 0.0 && x.abs() < 1e15 => Ok(x as i64),
            _ => Err(self.fmt(at, format!("expected an integer index, found {}", kind(v)))),
        }
    }

    fn nums<const N: usize>(&self, v: &Value, at: &str) -> Result<[f64; N], PatternError> {
        let a = v
            .as_array()
            .ok_or_else(|| self.fmt(at, format!("expected {N} numbers, found {}", kind(v))))?;
        if a.len() != N {
            return Err(self.fmt(at, format!("expected {N} numbers, found {}", a.len())));
        }
        let mut out = [0.0; N];
        for (k, x) in a.iter().enumerate() {
            out[k] = self.num(x, &format!("{at}[{k}]"))?;
        }
        Ok(out)
    }

    fn label(&self, v: Option<&Value>, at: &str) -> Result<Option<String>, PatternError> {
        match v {
            None | Some(Value::Null) => Ok(None),
            Some(Value::String(s)) => Ok(Some(s.clone())),
            Some(other) => {
                Err(self.fmt(at, format!("label must be a string, found {}", kind(other))))
            }
        }
    }

    fn pattern(&self, root: &Value, name: &str) -> Result<Pattern, PatternError> {
        let root_obj = root.as_object().ok_or_else(|| {
            self.fmt(
                "top level",
                format!("expected an object, found {}", kind(root)),
            )
        })?;
        let props = root_obj.get("properties");
        let units_in_meter = match props.and_then(|p| p.get("units_in_meter")) {
            None | Some(Value::Null) => 100.0,
            Some(v) => self.num(v, "properties.units_in_meter")?,
        };
        if units_in_meter <= 0.0 || !(1.0 / units_in_meter).is_finite() {
            return Err(if units_in_meter > 0.0 {
                PatternError::NonFinite {
                    file: self.file.to_string(),
                    at: "properties.units_in_meter (1/units is infinite)".to_string(),
                }
            } else {
                self.fmt(
                    "properties.units_in_meter",
                    format!("must be positive, found {units_in_meter}"),
                )
            });
        }
        let absolute = match props.and_then(|p| p.get("curvature_coords")) {
            None | Some(Value::Null) => false,
            Some(Value::String(s)) if s == "relative" => false,
            Some(Value::String(s)) if s == "absolute" => true,
            Some(other) => {
                return Err(self.fmt(
                    "properties.curvature_coords",
                    format!("expected \"relative\" or \"absolute\", found {other}"),
                ))
            }
        };
        let pat = root_obj
            .get("pattern")
            .ok_or_else(|| self.fmt("top level", "missing key \"pattern\""))?;
        let panels_v = pat
            .get("panels")
            .and_then(Value::as_object)
            .ok_or_else(|| self.fmt("pattern", "missing object \"panels\""))?;
        if panels_v.is_empty() {
            return Err(self.fmt("pattern.panels", "no panels"));
        }
        // Order: panel_order when it lists every panel exactly once, else file/map order.
        let mut names: Vec<String> = panels_v.keys().cloned().collect();
        if let Some(order) = pat.get("panel_order").and_then(Value::as_array) {
            let listed: Vec<String> = order
                .iter()
                .filter_map(|v| v.as_str().map(str::to_string))
                .collect();
            let mut sorted = listed.clone();
            sorted.sort();
            sorted.dedup();
            let mut keys = names.clone();
            keys.sort();
            if sorted == keys && listed.len() == keys.len() {
                names = listed;
            }
        }
        let mut panels = Vec::with_capacity(names.len());
        for n in &names {
            if let Some(v) = panels_v.get(n) {
                panels.push(self.panel(n, v, absolute)?);
            }
        }
        let index: HashMap<&str, usize> = panels
            .iter()
            .enumerate()
            .map(|(i, p)| (p.name.as_str(), i))
            .collect();
        let stitches_v = match pat.get("stitches") {
            None | Some(Value::Null) => Vec::new(),
            Some(Value::Array(a)) => a.clone(),
            Some(other) => {
                return Err(self.fmt(
                    "pattern.stitches",
                    format!("expected an array, found {}", kind(other)),
                ))
            }
        };
        let mut stitches = Vec::with_capacity(stitches_v.len());
        let mut used: HashMap<EdgeRef, usize> = HashMap::new();
        for (si, s) in stitches_v.iter().enumerate() {
            let at = format!("pattern.stitches[{si}]");
            let arr = s.as_array().ok_or_else(|| {
                self.fmt(
                    &at,
                    format!("expected an array of two edges, found {}", kind(s)),
                )
            })?;
            if arr.len() < 2 || arr.len() > 3 {
                return Err(self.fmt(
                    &at,
                    format!("expected two edge references and an optional \"right_wrong\", found {} items", arr.len()),
                ));
            }
            let mut right_wrong = false;
            if let Some(third) = arr.get(2) {
                match third.as_str() {
                    Some("right_wrong") => right_wrong = true,
                    Some("normal") | Some("right_right") => {}
                    None if third.is_null() => {}
                    _ => {
                        return Err(self.fmt(
                            format!("{at}[2]"),
                            format!("expected \"right_wrong\", found {third}"),
                        ))
                    }
                }
            }
            let mut refs = [EdgeRef { panel: 0, edge: 0 }; 2];
            for side in 0..2 {
                let sat = format!("{at}[{side}]");
                let e = &arr[side];
                let pname = e
                    .get("panel")
                    .and_then(Value::as_str)
                    .ok_or_else(|| self.fmt(&sat, "expected {\"panel\": name, \"edge\": index}"))?;
                let pi = *index.get(pname).ok_or_else(|| PatternError::UnknownPanel {
                    file: self.file.to_string(),
                    stitch: si,
                    panel: pname.to_string(),
                })?;
                let ei = self.index(
                    e.get("edge").unwrap_or(&Value::Null),
                    &format!("{sat}.edge"),
                )?;
                let count = panels[pi].edges.len();
                if ei < 0 || ei as usize >= count {
                    return Err(PatternError::EdgeOutOfRange {
                        file: self.file.to_string(),
                        stitch: si,
                        panel: pname.to_string(),
                        edge: ei,
                        count,
                    });
                }
                let r = EdgeRef {
                    panel: pi,
                    edge: ei as usize,
                };
                if let Some(&first) = used.get(&r) {
                    return Err(PatternError::EdgeInTwoStitches {
                        file: self.file.to_string(),
                        panel: pname.to_string(),
                        edge: r.edge,
                        first,
                        second: si,
                    });
                }
                used.insert(r, si);
                refs[side] = r;
            }
            stitches.push(Stitch {
                a: refs[0],
                b: refs[1],
                right_wrong,
            });
        }
        Ok(Pattern {
            file: self.file.to_string(),
            name: name.to_string(),
            units_in_meter,
            panels,
            stitches,
        })
    }

    fn panel(&self, name: &str, v: &Value, absolute: bool) -> Result<Panel, PatternError> {
        let at = format!("pattern.panels.{name}");
        let obj = v
            .as_object()
            .ok_or_else(|| self.fmt(&at, format!("expected an object, found {}", kind(v))))?;
        let verts_v = obj
            .get("vertices")
            .and_then(Value::as_array)
            .ok_or_else(|| self.fmt(&at, "missing array \"vertices\""))?;
        let mut vertices = Vec::with_capacity(verts_v.len());
        for (i, p) in verts_v.iter().enumerate() {
            let [x, y] = self.nums::<2>(p, &format!("{at}.vertices[{i}]"))?;
            vertices.push(DVec2::new(x, y));
        }
        let translation = match obj.get("translation") {
            None | Some(Value::Null) => DVec3::ZERO,
            Some(t) => DVec3::from_array(self.nums::<3>(t, &format!("{at}.translation"))?),
        };
        let rotation_deg = match obj.get("rotation") {
            None | Some(Value::Null) => DVec3::ZERO,
            Some(t) => DVec3::from_array(self.nums::<3>(t, &format!("{at}.rotation"))?),
        };
        let label = self.label(obj.get("label"), &format!("{at}.label"))?;
        let edges_v = obj
            .get("edges")
            .and_then(Value::as_array)
            .ok_or_else(|| self.fmt(&at, "missing array \"edges\""))?;
        if edges_v.len() < 2 {
            return Err(self.fmt(
                format!("{at}.edges"),
                format!(
                    "a panel needs at least 2 edges to enclose an area, found {}",
                    edges_v.len()
                ),
            ));
        }
        let mut edges = Vec::with_capacity(edges_v.len());
        for (ei, e) in edges_v.iter().enumerate() {
            let eat = format!("{at}.edges[{ei}]");
            let ends = e
                .get("endpoints")
                .and_then(Value::as_array)
                .filter(|a| a.len() == 2)
                .ok_or_else(|| self.fmt(&eat, "missing \"endpoints\": [start, end]"))?;
            let mut idx = [0usize; 2];
            for k in 0..2 {
                let i = self.index(&ends[k], &format!("{eat}.endpoints[{k}]"))?;
                if i < 0 || i as usize >= vertices.len() {
                    return Err(PatternError::VertexOutOfRange {
                        file: self.file.to_string(),
                        panel: name.to_string(),
                        edge: ei,
                        index: i,
                        count: vertices.len(),
                    });
                }
                idx[k] = i as usize;
            }
            let (s, t) = (vertices[idx[0]], vertices[idx[1]]);
            let chord = (t - s).length();
            if idx[0] == idx[1] || chord <= 1e-9 * (1.0 + s.length()) {
                return Err(PatternError::ZeroLengthEdge {
                    file: self.file.to_string(),
                    panel: name.to_string(),
                    edge: ei,
                });
            }
            let mut curvature = self.curvature(e.get("curvature"), &format!("{eat}.curvature"))?;
            if absolute {
                curvature = to_relative(curvature, s, t);
            }
            if let Curvature::Circle { radius, .. } = curvature {
                // Allow round-off on half circles (radius == half chord as written).
                if radius < 0.5 * chord * (1.0 - 1e-6) {
                    return Err(PatternError::DegenerateArc {
                        file: self.file.to_string(),
                        panel: name.to_string(),
                        edge: ei,
                        radius,
                        half_chord: 0.5 * chord,
                    });
                }
            }
            let label = self.label(e.get("label"), &format!("{eat}.label"))?;
            edges.push(Edge {
                start: idx[0],
                end: idx[1],
                curvature,
                label,
            });
        }
        for k in 0..edges.len() {
            let next = (k + 1) % edges.len();
            if edges[k].end != edges[next].start {
                return Err(PatternError::LoopNotClosed {
                    file: self.file.to_string(),
                    panel: name.to_string(),
                    edge: k,
                    end: edges[k].end,
                    next,
                    next_start: edges[next].start,
                });
            }
        }
        Ok(Panel {
            name: name.to_string(),
            vertices,
            edges,
            translation,
            rotation_deg,
            label,
        })
    }

    fn curvature(&self, v: Option<&Value>, at: &str) -> Result<Curvature, PatternError> {
        let v = match v {
            None | Some(Value::Null) => return Ok(Curvature::Straight),
            Some(v) => v,
        };
        if v.is_array() {
            let uv = self.nums::<2>(v, at)?;
            return Ok(Curvature::Quadratic(uv));
        }
        let ty = v
            .get("type")
            .and_then(Value::as_str)
            .ok_or_else(|| self.fmt(at, "expected [u, v] or {\"type\": ..., \"params\": ...}"))?;
        let params = v
            .get("params")
            .and_then(Value::as_array)
            .ok_or_else(|| self.fmt(at, "missing array \"params\""))?;
        let pat = format!("{at}.params");
        match ty {
            "quadratic" => {
                if params.len() != 1 {
                    return Err(self.fmt(
                        &pat,
                        format!("quadratic needs 1 control point, found {}", params.len()),
                    ));
                }
                Ok(Curvature::Quadratic(
                    self.nums::<2>(&params[0], &format!("{pat}[0]"))?,
                ))
            }
            "cubic" => {
                if params.len() != 2 {
                    return Err(self.fmt(
                        &pat,
                        format!("cubic needs 2 control points, found {}", params.len()),
                    ));
                }
                Ok(Curvature::Cubic(
                    self.nums::<2>(&params[0], &format!("{pat}[0]"))?,
                    self.nums::<2>(&params[1], &format!("{pat}[1]"))?,
                ))
            }
            "circle" => {
                if params.len() != 3 {
                    return Err(self.fmt(
                        &pat,
                        format!(
                            "circle needs [radius, large_arc, right], found {} values",
                            params.len()
                        ),
                    ));
                }
                let radius = self.num(&params[0], &format!("{pat}[0]"))?;
                let flag = |k: usize| -> Result<bool, PatternError> {
                    match &params[k] {
                        Value::Bool(b) => Ok(*b),
                        other => Ok(self.num(other, &format!("{pat}[{k}]"))? != 0.0),
                    }
                };
                Ok(Curvature::Circle {
                    radius,
                    large_arc: flag(1)?,
                    right: flag(2)?,
                })
            }
            other => Err(self.fmt(
                at,
                format!("unknown curvature type \"{other}\" (expected quadratic, cubic or circle)"),
            )),
        }
    }
}

/// Converts control points given in panel coordinates to the relative edge frame.
fn to_relative(c: Curvature, s: DVec2, t: DVec2) -> Curvature {
    let d = t - s;
    let n = DVec2::new(-d.y, d.x);
    let dd = d.length_squared();
    let rel = |p: [f64; 2]| {
        let q = DVec2::from_array(p) - s;
        [q.dot(d) / dd, q.dot(n) / dd]
    };
    match c {
        Curvature::Quadratic(p) => Curvature::Quadratic(rel(p)),
        Curvature::Cubic(p, q) => Curvature::Cubic(rel(p), rel(q)),
        other => other,
    }
}

fn kind(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "a boolean",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "an array",
        Value::Object(_) => "an object",
    }
}
