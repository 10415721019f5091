//! Avatar import: glTF / GLB / OBJ files into one `TriMesh` in metres, with clear errors.
//!
//! glTF files are metres by specification; the `units` argument is applied to every format anyway
//! (it defaults to metres), so a glTF exported in the wrong unit can be fixed with `--units cm`.
//! OBJ files carry no unit: pass the one they were authored in. When the loaded height is
//! implausible for a person (< 0.3 m or > 3 m) a warning names the unit that would fit.
//!
//! Nothing here panics on file data: every accessor, index and node reference is bounds-checked,
//! and third-party parsers run behind `catch_unwind` as a last line of defence.

use std::fmt;
use std::path::{Path, PathBuf};
use std::str::FromStr;

use glam::{Mat3, Mat4, Vec3};

use super::read;
use super::topology;
use super::TriMesh;

/// Length unit of a mesh file; each converts to metres by a fixed factor.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Units {
    /// Metres (factor 1; glTF's unit by specification).
    #[default]
    M,
    /// Decimetres (factor 0.1).
    Dm,
    /// Centimetres (factor 0.01).
    Cm,
    /// Millimetres (factor 0.001).
    Mm,
}

impl Units {
    /// All units, largest first.
    pub const ALL: [Units; 4] = [Units::M, Units::Dm, Units::Cm, Units::Mm];

    /// Multiply a length in this unit by this factor to get metres.
    pub fn to_metres(self) -> f32 {
        match self {
            Units::M => 1.0,
            Units::Dm => 0.1,
            Units::Cm => 0.01,
            Units::Mm => 0.001,
        }
    }

    /// Short name as accepted by `FromStr` and `--units` ("m", "dm", "cm", "mm").
    pub fn short_name(self) -> &'static str {
        match self {
            Units::M => "m",
            Units::Dm => "dm",
            Units::Cm => "cm",
            Units::Mm => "mm",
        }
    }

    /// Plural English name ("metres", "decimetres", ...), for messages.
    pub fn long_name(self) -> &'static str {
        match self {
            Units::M => "metres",
            Units::Dm => "decimetres",
            Units::Cm => "centimetres",
            Units::Mm => "millimetres",
        }
    }
}

impl fmt::Display for Units {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.short_name())
    }
}

impl FromStr for Units {
    type Err = String;
    /// Parses "m", "dm", "cm" or "mm" (case-insensitive, surrounding spaces ignored).
    fn from_str(s: &str) -> Result<Units, String> {
        match s.trim().to_ascii_lowercase().as_str() {
            "m" | "metre" | "metres" | "meter" | "meters" => Ok(Units::M),
            "dm" => Ok(Units::Dm),
            "cm" => Ok(Units::Cm),
            "mm" => Ok(Units::Mm),
            other => Err(format!("unknown unit {other:?}: use one of m, dm, cm, mm")),
        }
    }
}

impl serde::Serialize for Units {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.short_name())
    }
}

/// A mesh file loaded into metres, with what was learned on the way.
#[derive(Debug, Clone)]
pub struct LoadedMesh {
    /// All triangles of the file (glTF: every instance in the scene), metres, Y up.
    pub mesh: TriMesh,
    /// True when at least one primitive was skinned and posed in its bind pose.
    pub skinned: bool,
    /// The unit the file was read in (the scale applied to get metres).
    pub units: Units,
    /// Things that did not stop the load but that a user should know (skipped primitives,
    /// implausible height, recomputed normals, ...).
    pub warnings: Vec<String>,
    /// Set when the height is implausible for a person (outside [`PLAUSIBLE_HEIGHT_M`]): the
    /// warning's text, naming the unit that would fit. Callers that drape a body treat it as an
    /// error unless the user stated the unit.
    pub implausible_height: Option<String>,
}

/// Heights of a person, metres: outside this range the unit is probably wrong.
pub const PLAUSIBLE_HEIGHT_M: std::ops::RangeInclusive<f32> = 0.3..=3.0;

/// Below this extent (metres, largest side of the bounding box) a mesh has no size at all.
const ZERO_SIZE_M: f32 = 1e-6;

/// Why a mesh file could not be loaded. Every message names the file, the problem and a remedy.
#[derive(Debug, thiserror::Error)]
pub enum ImportError {
    /// The path does not exist.
    #[error("{}: file not found; check the path", .path.display())]
    NotFound {
        /// The file asked for.
        path: PathBuf,
    },
    /// The file exists but may not or could not be read (not a regular file, over the size
    /// cap, permissions, I/O error); the message names the file.
    #[error(transparent)]
    Unreadable(super::read::ReadError),
    /// A glTF buffer or image URI that points outside the model's folder (absolute path,
    /// `file:` or another scheme, `..` escaping the folder).
    #[error("{}: {kind} URI {uri:?} {reason}", .path.display())]
    ForbiddenUri {
        /// The model file.
        path: PathBuf,
        /// "buffer 0", "image 2".
        kind: String,
        /// The URI as written in the file.
        uri: String,
        /// Why it is refused.
        reason: String,
    },
    /// All vertices coincide: the mesh has no size (e.g. a zero node scale).
    #[error("{}: the mesh has zero size (every vertex at {at} after node transforms and units); the file is damaged or its scale is zero", .path.display())]
    ZeroSize {
        /// The file.
        path: PathBuf,
        /// The common position, metres.
        at: String,
    },
    /// Unknown extension or content that is not glTF/GLB/OBJ.
    #[error("{}: not a mesh format tryon reads ({reason}); use .glb, .gltf or .obj", .path.display())]
    NotAMeshFormat {
        /// The file.
        path: PathBuf,
        /// What was found instead.
        reason: String,
    },
    /// The glTF requires an extension that changes how geometry is stored and that we cannot decode.
    #[error("{}: requires glTF extension {extension}, which tryon cannot decode; re-export the avatar with mesh compression (Draco / meshopt) turned off in the exporter", .path.display())]
    UnsupportedExtension {
        /// The file.
        path: PathBuf,
        /// The extension name, e.g. `KHR_draco_mesh_compression`.
        extension: String,
    },
    /// The file is damaged: truncated GLB, malformed JSON, bad accessor, cyclic node graph, ...
    #[error("{}: malformed {format}: {detail}; the file is damaged or was not written completely, re-export it", .path.display())]
    Malformed {
        /// The file.
        path: PathBuf,
        /// "GLB", "glTF JSON", "glTF", "OBJ".
        format: &'static str,
        /// What exactly is wrong.
        detail: String,
    },
    /// The scene (or the whole glTF) has no nodes / no meshes.
    #[error("{}: the glTF scene is empty ({detail}); export the avatar mesh into the scene", .path.display())]
    EmptyScene {
        /// The file.
        path: PathBuf,
        /// What is missing.
        detail: String,
    },
    /// The file parsed but holds no triangles (only points/lines, or nothing).
    #[error("{}: no triangles found{detail}; an avatar must be a triangle (or polygon) mesh", .path.display())]
    NoTriangles {
        /// The file.
        path: PathBuf,
        /// Extra detail (what was skipped), may be empty.
        detail: String,
    },
    /// A vertex position is NaN or infinite.
    #[error("{}: vertex {index} has a non-finite position ({value}); the file is corrupt, re-export it", .path.display())]
    NonFinite {
        /// The file.
        path: PathBuf,
        /// Index of the vertex in its mesh/primitive (0-based).
        index: usize,
        /// The offending value as text.
        value: String,
    },
    /// A triangle refers to a vertex that does not exist.
    #[error("{}: index {index} out of range ({count} vertices) in {context}; the file is corrupt, re-export it", .path.display())]
    IndexOutOfRange {
        /// The file.
        path: PathBuf,
        /// The bad index.
        index: u64,
        /// Number of vertices available.
        count: usize,
        /// Where (mesh / primitive / line).
        context: String,
    },
}

/// Loads a `.glb`, `.gltf` or `.obj` file into a single mesh in metres.
///
/// `units` is the unit the file is written in; its factor is applied to every format (glTF is
/// metres by specification, so pass `Units::M` for conforming files). glTF: all triangle
/// primitives of the default scene (else the first scene) with node transforms applied; skinned
/// primitives are posed in bind pose. Normals come from the file when every vertex has a usable
/// one (transformed by the normal matrix), else they are computed (area weighted, welded).
pub fn load_mesh(path: &Path, units: Units) -> Result<LoadedMesh, ImportError> {
    let bytes = read_file(path, read::AVATAR)?;
    load_mesh_bytes(path, &bytes, units)
}

/// [`load_mesh`] on the bytes of a file already in memory: `path` names it in messages, picks
/// the format by its extension and anchors relative glTF buffer URIs (the fuzz tests' entry).
pub fn load_mesh_bytes(path: &Path, bytes: &[u8], units: Units) -> Result<LoadedMesh, ImportError> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase())
        .unwrap_or_default();
    let is_glb_magic = bytes.starts_with(b"glTF");
    let raw = match ext.as_str() {
        "glb" | "vrm" => {
            if !is_glb_magic {
                return Err(ImportError::NotAMeshFormat {
                    path: path.into(),
                    reason: format!(
                        "extension .{ext} but the file does not start with the GLB magic \"glTF\" ({})",
                        describe_magic(bytes)
                    ),
                });
            }
            gltf_load(path, bytes)?
        }
        "gltf" => gltf_load(path, bytes)?,
        "obj" => {
            let found = sniff(bytes).map(str::to_string).or_else(|| {
                looks_binary(bytes)
                    .then(|| format!("binary data, not OBJ text ({})", describe_magic(bytes)))
            });
            if let Some(found) = found {
                return Err(ImportError::NotAMeshFormat {
                    path: path.into(),
                    reason: format!("named .obj but the content is {found}"),
                });
            }
            obj_load(path, bytes)?
        }
        _ if is_glb_magic => gltf_load(path, bytes)?,
        "fbx" | "dae" | "blend" | "stl" | "ply" | "usd" | "usdz" | "3ds" | "abc" => {
            return Err(ImportError::NotAMeshFormat {
                path: path.into(),
                reason: format!(
                    ".{ext} files are not supported; convert to glTF/GLB (e.g. with Blender)"
                ),
            })
        }
        _ => {
            return Err(ImportError::NotAMeshFormat {
                path: path.into(),
                reason: if let Some(found) = sniff(bytes) {
                    format!("the content is {found}")
                } else if ext.is_empty() {
                    format!("no file extension, content {}", describe_magic(bytes))
                } else {
                    format!("unknown extension .{ext}")
                },
            })
        }
    };
    finish(path, raw, units)
}

/// Loads a mesh and returns the `tryon inspect` facts as JSON.
///
/// Keys: vertices, triangles, unique_positions, height_m, bbox_min_m, bbox_max_m, closed,
/// boundary_edges, non_manifold_edges, degenerate_triangles, skinned, units, warnings, file.
pub fn inspect_avatar_json(path: &Path, units: Units) -> Result<serde_json::Value, ImportError> {
    let loaded = load_mesh(path, units)?;
    let facts = topology::facts(&loaded.mesh);
    let mut v = serde_json::to_value(&facts).unwrap_or(serde_json::Value::Null);
    if let serde_json::Value::Object(map) = &mut v {
        map.insert("file".into(), path.display().to_string().into());
        map.insert("skinned".into(), loaded.skinned.into());
        map.insert("units".into(), loaded.units.short_name().into());
        map.insert("warnings".into(), loaded.warnings.clone().into());
    }
    Ok(v)
}

// ---------------------------------------------------------------------------------------------
// common

/// Geometry as read, in file units, before scaling.
struct RawMesh {
    positions: Vec<Vec3>,
    /// Same length as positions when the file gave normals for every vertex.
    normals: Option<Vec<Vec3>>,
    triangles: Vec<[u32; 3]>,
    skinned: bool,
    warnings: Vec<String>,
}

fn read_file(path: &Path, kind: read::InputKind) -> Result<Vec<u8>, ImportError> {
    read::read_input(path, kind).map_err(|e| match e {
        read::ReadError::NotFound { path } => ImportError::NotFound { path },
        other => ImportError::Unreadable(other),
    })
}

/// Names a format recognised by its first bytes (for files whose name says otherwise), with
/// what to do about it.
fn sniff(bytes: &[u8]) -> Option<&'static str> {
    const MAGIC: &[(&[u8], &str)] = &[
        (b"glTF", "a GLB (binary glTF) file; rename it to .glb"),
        (b"\x89PNG", "a PNG image"),
        (b"\xFF\xD8\xFF", "a JPEG image"),
        (b"PK\x03\x04", "a ZIP archive; unpack it first"),
        (b"\x1F\x8B", "gzip-compressed data; unpack it first"),
        (
            b"Kaydara FBX Binary",
            "an FBX file; convert it to glTF/GLB (e.g. with Blender)",
        ),
        (b"ply\n", "a PLY file; convert it to glTF/GLB or OBJ"),
        (b"ply\r\n", "a PLY file; convert it to glTF/GLB or OBJ"),
        (b"\x7FELF", "an executable program"),
    ];
    MAGIC
        .iter()
        .find(|(m, _)| bytes.starts_with(m))
        .map(|(_, what)| *what)
}

/// True when the start of `bytes` is not text: invalid UTF-8, a NUL byte, or more than 1 in 10
/// control bytes other than whitespace, in the first 8 KiB.
fn looks_binary(bytes: &[u8]) -> bool {
    let head = &bytes[..bytes.len().min(8192)];
    let control = head
        .iter()
        .filter(|&&b| b < 0x20 && !matches!(b, b'\t' | b'\n' | b'\r' | 0x0C))
        .count();
    let bad_utf8 = std::str::from_utf8(head).is_err_and(|e| e.error_len().is_some());
    bad_utf8 || head.contains(&0) || control * 10 > head.len()
}

fn describe_magic(bytes: &[u8]) -> String {
    if bytes.is_empty() {
        return "the file is empty".into();
    }
    let head: Vec<u8> = bytes.iter().take(8).copied().collect();
    if head.iter().all(|b| b.is_ascii_graphic() || *b == b' ') {
        format!("starts with {:?}", String::from_utf8_lossy(&head))
    } else {
        format!("starts with bytes {head:02x?}")
    }
}

fn finish(path: &Path, raw: RawMesh, units: Units) -> Result<LoadedMesh, ImportError> {
    let RawMesh {
        mut positions,
        normals,
        triangles,
        skinned,
        mut warnings,
    } = raw;
    if triangles.is_empty() {
        return Err(ImportError::NoTriangles {
            path: path.into(),
            detail: String::new(),
        });
    }
    let s = units.to_metres();
    for (i, p) in positions.iter_mut().enumerate() {
        *p *= s;
        if !p.is_finite() {
            return Err(ImportError::NonFinite {
                path: path.into(),
                index: i,
                value: format!("{p} after transforms"),
            });
        }
    }
    let n = positions.len();
    for t in &triangles {
        for &i in t {
            if i as usize >= n {
                return Err(ImportError::IndexOutOfRange {
                    path: path.into(),
                    index: i as u64,
                    count: n,
                    context: "assembled mesh".into(),
                });
            }
        }
    }
    let bbox = super::Aabb::from_points(&positions);
    // positions are finite here, so the extent is a number
    if bbox.size().max_element() <= ZERO_SIZE_M {
        return Err(ImportError::ZeroSize {
            path: path.into(),
            at: format!("{:?} m", bbox.min.to_array()),
        });
    }
    let mut mesh = TriMesh::new(positions, triangles);
    if let Some(fnorm) = normals {
        if fnorm.len() == mesh.normals.len() {
            for (dst, src) in mesh.normals.iter_mut().zip(fnorm) {
                if let Some(u) = src.try_normalize() {
                    *dst = u;
                }
            }
        }
    }
    let h = mesh.height();
    let mut implausible_height = None;
    if !PLAUSIBLE_HEIGHT_M.contains(&h) {
        let raw_h = h / s;
        let fit = Units::ALL
            .iter()
            .copied()
            .find(|u| (1.0..=2.3).contains(&(raw_h * u.to_metres())));
        let msg = match fit {
            Some(u) if u != units => format!(
                "height {h:.3} m is implausible for a person: is this file in {}? try --units {}",
                u.long_name(),
                u.short_name()
            ),
            _ => format!("height {h:.3} m is implausible for a person (expected 0.3..3 m)"),
        };
        warnings.push(msg.clone());
        implausible_height = Some(msg);
    }
    Ok(LoadedMesh {
        mesh,
        skinned,
        units,
        warnings,
        implausible_height,
    })
}

fn panic_text(e: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = e.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = e.downcast_ref::<String>() {
        s.clone()
    } else {
        "internal parser panic".into()
    }
}

// ---------------------------------------------------------------------------------------------
// OBJ

fn obj_load(path: &Path, bytes: &[u8]) -> Result<RawMesh, ImportError> {
    #[allow(clippy::needless_update)] // other tobj features add fields
    let opts = tobj::LoadOptions {
        triangulate: true,
        single_index: false,
        ignore_points: true,
        ignore_lines: true,
        ..Default::default()
    };
    let parsed = std::panic::catch_unwind(|| {
        let mut cursor = std::io::Cursor::new(bytes);
        tobj::load_obj_buf(&mut cursor, &opts, |_| {
            // materials are irrelevant to the body geometry; never touch .mtl files
            Err(tobj::LoadError::GenericFailure)
        })
    });
    let models = match parsed {
        Ok(Ok((models, _materials))) => models,
        Ok(Err(e)) => {
            return Err(match e {
                tobj::LoadError::FaceVertexOutOfBounds => {
                    let (index, count, line) = obj_find_bad_index(bytes);
                    ImportError::IndexOutOfRange {
                        path: path.into(),
                        index,
                        count,
                        context: format!(
                            "OBJ face on line {line} (indices are 1-based, negative ones relative)"
                        ),
                    }
                }
                other => ImportError::Malformed {
                    path: path.into(),
                    format: "OBJ",
                    detail: other.to_string(),
                },
            })
        }
        Err(p) => {
            return Err(ImportError::Malformed {
                path: path.into(),
                format: "OBJ",
                detail: panic_text(p.as_ref()),
            })
        }
    };
    let mut positions = Vec::new();
    let mut triangles = Vec::new();
    for m in &models {
        let mesh = &m.mesh;
        let base = positions.len();
        let nv = mesh.positions.len() / 3;
        for (i, c) in mesh.positions.chunks_exact(3).enumerate() {
            let p = Vec3::new(c[0], c[1], c[2]);
            if !p.is_finite() {
                return Err(ImportError::NonFinite {
                    path: path.into(),
                    index: base + i,
                    value: format!("{p}"),
                });
            }
            positions.push(p);
        }
        for t in mesh.indices.chunks_exact(3) {
            for &i in t {
                if i as usize >= nv {
                    return Err(ImportError::IndexOutOfRange {
                        path: path.into(),
                        index: i as u64 + 1,
                        count: nv,
                        context: format!("OBJ object {:?} (1-based face index)", m.name),
                    });
                }
            }
            let tri = [t[0], t[1], t[2]].map(|i| (base + i as usize) as u32);
            triangles.push(tri);
        }
    }
    if triangles.is_empty() {
        return Err(ImportError::NoTriangles {
            path: path.into(),
            detail: format!(" ({} vertices, no faces)", positions.len()),
        });
    }
    if positions.len() > u32::MAX as usize {
        return Err(ImportError::Malformed {
            path: path.into(),
            format: "OBJ",
            detail: "more than 2^32 vertices".into(),
        });
    }
    Ok(RawMesh {
        positions,
        normals: None,
        triangles,
        skinned: false,
        warnings: Vec::new(),
    })
}

/// Finds the first face vertex index that does not exist: (index as written, vertices so far,
/// 1-based line number). Only used to word the error tobj reports without details.
fn obj_find_bad_index(bytes: &[u8]) -> (u64, usize, usize) {
    let text = String::from_utf8_lossy(bytes);
    let mut nv = 0usize;
    for (ln, line) in text.lines().enumerate() {
        let mut it = line.split_whitespace();
        match it.next() {
            Some("v") => nv += 1,
            Some("f") => {
                for tok in it {
                    let first = tok.split('/').next().unwrap_or("");
                    if let Ok(i) = first.parse::<i64>() {
                        let ok = if i > 0 {
                            i as usize <= nv
                        } else {
                            i < 0 && i.unsigned_abs() as usize <= nv
                        };
                        if !ok {
                            return (i.unsigned_abs(), nv, ln + 1);
                        }
                    }
                }
            }
            _ => {}
        }
    }
    (0, nv, 0)
}

// ---------------------------------------------------------------------------------------------
// glTF

/// Extensions that only affect materials, textures or lights: safe to ignore for geometry.
fn extension_ignorable(name: &str) -> bool {
    name.starts_with("KHR_materials_")
        || name.starts_with("KHR_texture_")
        || name == "KHR_lights_punctual"
        || name == "EXT_texture_webp"
        || name == "EXT_texture_avif"
        || name == "MSFT_texture_dds"
        || name == "KHR_mesh_quantization" // our accessor reader handles integer attributes
}

/// Checks the GLB container framing so that the parser below never sees inconsistent lengths.
fn check_glb_frame(path: &Path, b: &[u8]) -> Result<(), ImportError> {
    let bad = |detail: String| ImportError::Malformed {
        path: path.into(),
        format: "GLB",
        detail,
    };
    let u32_at = |o: usize| -> Option<u32> {
        b.get(o..o + 4)
            .map(|s| u32::from_le_bytes([s[0], s[1], s[2], s[3]]))
    };
    if b.len() < 20 {
        return Err(bad(format!(
            "only {} bytes, a GLB header needs 20",
            b.len()
        )));
    }
    let version = u32_at(4).unwrap_or(0);
    if version != 2 {
        return Err(bad(format!(
            "GLB version {version}, only version 2 is supported"
        )));
    }
    let total = u32_at(8).unwrap_or(0) as usize;
    if total > b.len() {
        return Err(bad(format!(
            "header says {total} bytes but the file has {} (truncated)",
            b.len()
        )));
    }
    if total < 20 {
        return Err(bad(format!("header length {total} is too small")));
    }
    let mut off = 12usize;
    let mut first = true;
    while off + 8 <= total {
        let len = u32_at(off).unwrap_or(0) as usize;
        let kind = u32_at(off + 4).unwrap_or(0);
        if first && kind != 0x4E4F_534A {
            return Err(bad("first chunk is not JSON".into()));
        }
        first = false;
        let end = off
            .checked_add(8)
            .and_then(|x| x.checked_add(len))
            .ok_or_else(|| bad("chunk length overflows".into()))?;
        if end > total {
            return Err(bad(format!(
                "chunk at byte {off} claims {len} bytes but only {} remain (truncated)",
                total.saturating_sub(off + 8)
            )));
        }
        off = end;
    }
    if first {
        return Err(bad("no JSON chunk".into()));
    }
    Ok(())
}

fn gltf_load(path: &Path, bytes: &[u8]) -> Result<RawMesh, ImportError> {
    let is_glb = bytes.starts_with(b"glTF");
    if is_glb {
        check_glb_frame(path, bytes)?;
    } else {
        let first = bytes.iter().find(|b| !b.is_ascii_whitespace());
        if first != Some(&b'{') && !bytes.starts_with(&[0xEF, 0xBB, 0xBF]) {
            return Err(ImportError::Malformed {
                path: path.into(),
                format: "glTF JSON",
                detail: format!("expected a JSON object, file {}", describe_magic(bytes)),
            });
        }
    }
    let format: &'static str = if is_glb { "GLB" } else { "glTF JSON" };
    let parsed = std::panic::catch_unwind(|| gltf::Gltf::from_slice_without_validation(bytes));
    let gltf::Gltf { document, blob } = match parsed {
        Ok(Ok(g)) => g,
        Ok(Err(e)) => {
            return Err(ImportError::Malformed {
                path: path.into(),
                format,
                detail: e.to_string(),
            })
        }
        Err(p) => {
            return Err(ImportError::Malformed {
                path: path.into(),
                format,
                detail: panic_text(p.as_ref()),
            })
        }
    };
    let mut warnings = Vec::new();
    for ext in document.extensions_required() {
        if !extension_ignorable(ext) {
            return Err(ImportError::UnsupportedExtension {
                path: path.into(),
                extension: ext.to_string(),
            });
        }
    }
    for ext in document.extensions_used() {
        if ext == "KHR_draco_mesh_compression" || ext == "EXT_meshopt_compression" {
            warnings.push(format!(
                "uses optional {ext}; reading the uncompressed fallback data"
            ));
        }
    }
    // Validate references (indices into accessors, nodes, ...) so the typed API cannot panic.
    let mut json = document.into_json();
    json.extensions_required.clear();
    // gltf-json's own validation indexes `accessors[POSITION]` unchecked: check it first
    let n_acc = json.accessors.len();
    for (mi, m) in json.meshes.iter().enumerate() {
        for (pi, prim) in m.primitives.iter().enumerate() {
            let refs = prim
                .attributes
                .values()
                .map(|a| a.value())
                .chain(prim.indices.iter().map(|a| a.value()));
            for a in refs {
                if a >= n_acc {
                    return Err(ImportError::Malformed {
                        path: path.into(),
                        format: "glTF",
                        detail: format!(
                            "mesh {mi} primitive {pi} refers to accessor {a} but the file has {n_acc}"
                        ),
                    });
                }
            }
        }
    }
    let validated = std::panic::catch_unwind(|| gltf::Document::from_json(json));
    let validated = match validated {
        Ok(v) => v,
        Err(p) => {
            return Err(ImportError::Malformed {
                path: path.into(),
                format: "glTF",
                detail: panic_text(p.as_ref()),
            })
        }
    };
    let document = match validated {
        Ok(d) => d,
        Err(gltf::Error::Validation(errs)) => {
            let list: Vec<String> = errs
                .iter()
                .take(4)
                .map(|(p, e)| format!("{p}: {e}"))
                .collect();
            return Err(ImportError::Malformed {
                path: path.into(),
                format: "glTF",
                detail: format!(
                    "invalid document ({} problems): {}",
                    errs.len(),
                    list.join("; ")
                ),
            });
        }
        Err(e) => {
            return Err(ImportError::Malformed {
                path: path.into(),
                format: "glTF",
                detail: e.to_string(),
            })
        }
    };
    let buffers = gltf_buffers(path, &document, blob)?;
    let buffers: Vec<&[u8]> = buffers.iter().map(|d| d.as_slice()).collect();
    let mut ctx = GltfCtx {
        path,
        buffers,
        out: RawMesh {
            positions: Vec::new(),
            normals: Some(Vec::new()),
            triangles: Vec::new(),
            skinned: false,
            warnings,
        },
        skipped_modes: 0,
        degenerate: 0,
    };
    ctx.load_scene(&document)?;
    let GltfCtx {
        mut out,
        skipped_modes,
        degenerate,
        ..
    } = ctx;
    if skipped_modes > 0 {
        out.warnings
            .push(format!("skipped {skipped_modes} point/line primitive(s)"));
    }
    if degenerate > 0 {
        out.warnings.push(format!(
            "dropped {degenerate} degenerate triangle(s) with a repeated index"
        ));
    }
    if out.triangles.is_empty() {
        return Err(ImportError::NoTriangles {
            path: path.into(),
            detail: if skipped_modes > 0 {
                format!(" (only {skipped_modes} point/line primitives)")
            } else {
                " in the scene's meshes".into()
            },
        });
    }
    if out.normals.is_none() {
        out.warnings
            .push("some primitives have no usable normals: normals computed".into());
    }
    Ok(out)
}

/// The data of every buffer of `doc`: the GLB binary chunk, a `data:` URI, or a file beside the
/// model (read with the [`read::GLTF_BUFFER`] cap). Buffer and image URIs that lead outside the
/// model's folder are refused (images are never read, but such a model is not trusted whole).
fn gltf_buffers(
    path: &Path,
    doc: &gltf::Document,
    mut blob: Option<Vec<u8>>,
) -> Result<Vec<Vec<u8>>, ImportError> {
    let folder = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let forbidden = |kind: String, uri: &str, reason: String| ImportError::ForbiddenUri {
        path: path.into(),
        kind,
        uri: uri.into(),
        reason,
    };
    let malformed = |detail: String| ImportError::Malformed {
        path: path.into(),
        format: "glTF",
        detail,
    };
    for img in doc.images() {
        if let gltf::image::Source::Uri { uri, .. } = img.source() {
            if !uri.starts_with("data:") {
                read::model_relative_file(folder, uri)
                    .map_err(|r| forbidden(format!("image {}", img.index()), uri, r))?;
            }
        }
    }
    let mut out = Vec::with_capacity(doc.buffers().len());
    for b in doc.buffers() {
        let i = b.index();
        let mut data = match b.source() {
            gltf::buffer::Source::Bin => blob.take().ok_or_else(|| {
                malformed(format!(
                    "buffer {i} refers to the GLB binary chunk, which is missing (or taken by another buffer)"
                ))
            })?,
            src @ gltf::buffer::Source::Uri(uri) if uri.starts_with("data:") => {
                match std::panic::catch_unwind(|| gltf::buffer::Data::from_source(src, None)) {
                    Ok(Ok(d)) => d.0,
                    Ok(Err(e)) => return Err(malformed(format!("buffer {i}: bad data URI: {e}"))),
                    Err(p) => return Err(malformed(panic_text(p.as_ref()))),
                }
            }
            gltf::buffer::Source::Uri(uri) => {
                let file = read::model_relative_file(folder, uri)
                    .map_err(|r| forbidden(format!("buffer {i}"), uri, r))?;
                read_file(&file, read::GLTF_BUFFER)?
            }
        };
        if data.len() < b.length() {
            return Err(malformed(format!(
                "buffer {i} declares {} bytes but its data has {}",
                b.length(),
                data.len()
            )));
        }
        while data.len() % 4 != 0 {
            data.push(0);
        }
        out.push(data);
    }
    Ok(out)
}

struct GltfCtx<'a> {
    path: &'a Path,
    buffers: Vec<&'a [u8]>,
    out: RawMesh,
    skipped_modes: usize,
    degenerate: usize,
}

impl GltfCtx<'_> {
    fn malformed(&self, detail: String) -> ImportError {
        ImportError::Malformed {
            path: self.path.into(),
            format: "glTF",
            detail,
        }
    }

    /// World matrices of every node (nodes outside any hierarchy get their local transform).
    fn world_matrices(&self, doc: &gltf::Document) -> Result<Vec<Mat4>, ImportError> {
        let n = doc.nodes().len();
        let mut parent: Vec<Option<usize>> = vec![None; n];
        for node in doc.nodes() {
            for c in node.children() {
                let ci = c.index();
                if ci >= n {
                    return Err(self.malformed(format!("node {} has bad child {ci}", node.index())));
                }
                if parent[ci].is_some() || ci == node.index() {
                    return Err(self.malformed(format!(
                        "node {ci} has more than one parent (the node graph must be a tree)"
                    )));
                }
                parent[ci] = Some(node.index());
            }
        }
        let locals: Vec<Mat4> = doc
            .nodes()
            .map(|nd| Mat4::from_cols_array_2d(&nd.transform().matrix()))
            .collect();
        let mut world: Vec<Option<Mat4>> = vec![None; n];
        for start in 0..n {
            // walk up to a computed ancestor or the root, then down again
            let mut chain = vec![start];
            let mut cur = start;
            while world[cur].is_none() {
                match parent[cur] {
                    Some(p) => {
                        if chain.len() > n {
                            return Err(self.malformed("the node hierarchy has a cycle".into()));
                        }
                        chain.push(p);
                        cur = p;
                    }
                    None => break,
                }
            }
            while let Some(i) = chain.pop() {
                if world[i].is_some() {
                    continue;
                }
                let m = match parent[i].and_then(|p| world[p]) {
                    Some(pw) => pw * locals[i],
                    None => locals[i],
                };
                world[i] = Some(m);
            }
        }
        Ok(world
            .into_iter()
            .map(|m| m.unwrap_or(Mat4::IDENTITY))
            .collect())
    }

    fn load_scene(&mut self, doc: &gltf::Document) -> Result<(), ImportError> {
        let scene = doc.default_scene().or_else(|| doc.scenes().next());
        let world = self.world_matrices(doc)?;
        let roots: Vec<gltf::Node> = match &scene {
            Some(s) => s.nodes().collect(),
            None => {
                if doc.meshes().len() == 0 {
                    return Err(ImportError::EmptyScene {
                        path: self.path.into(),
                        detail: "no scenes and no meshes".into(),
                    });
                }
                self.out
                    .warnings
                    .push("no scene in the file: using every root node".into());
                let mut has_parent = vec![false; doc.nodes().len()];
                for nd in doc.nodes() {
                    for c in nd.children() {
                        if let Some(h) = has_parent.get_mut(c.index()) {
                            *h = true;
                        }
                    }
                }
                doc.nodes().filter(|nd| !has_parent[nd.index()]).collect()
            }
        };
        if roots.is_empty() {
            return Err(ImportError::EmptyScene {
                path: self.path.into(),
                detail: "the scene has no nodes".into(),
            });
        }
        let mut stack: Vec<gltf::Node> = roots;
        let mut visited = 0usize;
        let mut mesh_instances = 0usize;
        while let Some(node) = stack.pop() {
            visited += 1;
            if visited > doc.nodes().len() * 4 + 16 {
                return Err(self.malformed("the node hierarchy has a cycle".into()));
            }
            if let Some(mesh) = node.mesh() {
                mesh_instances += 1;
                let m = world.get(node.index()).copied().unwrap_or(Mat4::IDENTITY);
                let skin = node.skin();
                for prim in mesh.primitives() {
                    self.add_primitive(&mesh, &prim, m, skin.as_ref(), &world)?;
                }
            }
            stack.extend(node.children());
        }
        if mesh_instances == 0 {
            return Err(ImportError::EmptyScene {
                path: self.path.into(),
                detail: format!("{visited} node(s) but none has a mesh"),
            });
        }
        Ok(())
    }

    fn add_primitive(
        &mut self,
        mesh: &gltf::Mesh,
        prim: &gltf::Primitive,
        node_world: Mat4,
        skin: Option<&gltf::Skin>,
        world: &[Mat4],
    ) -> Result<(), ImportError> {
        use gltf::mesh::Mode;
        let mode = prim.mode();
        if !matches!(
            mode,
            Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan
        ) {
            self.skipped_modes += 1;
            return Ok(());
        }
        let what = format!(
            "mesh {} ({:?}) primitive {}",
            mesh.index(),
            mesh.name().unwrap_or(""),
            prim.index()
        );
        let pos_acc = prim
            .get(&gltf::Semantic::Positions)
            .ok_or_else(|| self.malformed(format!("{what} has no POSITION attribute")))?;
        let raw_pos = read_accessor(&pos_acc, &self.buffers)
            .map_err(|e| self.malformed(format!("{what} POSITION: {e}")))?;
        if raw_pos.dims != 3 {
            return Err(self.malformed(format!("{what} POSITION must be VEC3")));
        }
        let positions: Vec<Vec3> = rows(&raw_pos, 3)
            .map(|r| Vec3::new(r[0] as f32, r[1] as f32, r[2] as f32))
            .collect();
        for (i, p) in positions.iter().enumerate() {
            if !p.is_finite() {
                return Err(ImportError::NonFinite {
                    path: self.path.into(),
                    index: i,
                    value: format!("{p} in {what}"),
                });
            }
        }
        let nv = positions.len();
        let normals: Option<Vec<Vec3>> = match prim.get(&gltf::Semantic::Normals) {
            Some(acc) => {
                let raw = read_accessor(&acc, &self.buffers)
                    .map_err(|e| self.malformed(format!("{what} NORMAL: {e}")))?;
                if raw.dims != 3 {
                    return Err(self.malformed(format!("{what} NORMAL must be VEC3")));
                }
                let v: Vec<Vec3> = rows(&raw, 3)
                    .map(|r| Vec3::new(r[0] as f32, r[1] as f32, r[2] as f32))
                    .collect();
                if v.len() == nv
                    && v.iter()
                        .all(|n| n.is_finite() && n.length_squared() > 1e-12)
                {
                    Some(v)
                } else {
                    None
                }
            }
            None => None,
        };
        // indices
        let idx: Vec<u64> = match prim.indices() {
            Some(acc) => {
                let raw = read_accessor(&acc, &self.buffers)
                    .map_err(|e| self.malformed(format!("{what} indices: {e}")))?;
                if raw.dims != 1 {
                    return Err(self.malformed(format!("{what} indices must be SCALAR")));
                }
                let mut v = Vec::with_capacity(raw.values.len());
                for &x in &raw.values {
                    let i = x as u64;
                    if i as usize >= nv || x < 0.0 {
                        return Err(ImportError::IndexOutOfRange {
                            path: self.path.into(),
                            index: i,
                            count: nv,
                            context: what.clone(),
                        });
                    }
                    v.push(i);
                }
                v
            }
            None => (0..nv as u64).collect(),
        };
        let mut tris: Vec<[u64; 3]> = Vec::with_capacity(idx.len() / 3 + 1);
        match mode {
            Mode::Triangles => {
                for c in idx.chunks_exact(3) {
                    tris.push([c[0], c[1], c[2]]);
                }
            }
            Mode::TriangleStrip => {
                for i in 0..idx.len().saturating_sub(2) {
                    if i % 2 == 0 {
                        tris.push([idx[i], idx[i + 1], idx[i + 2]]);
                    } else {
                        tris.push([idx[i + 1], idx[i], idx[i + 2]]);
                    }
                }
            }
            _ => {
                if let Some(&first) = idx.first() {
                    for i in 1..idx.len().saturating_sub(1) {
                        tris.push([first, idx[i], idx[i + 1]]);
                    }
                }
            }
        }
        // pose: skinned (bind pose) or rigid
        let mut skinned_here = false;
        let mut out_pos: Vec<Vec3> = Vec::with_capacity(nv);
        let mut out_nrm: Vec<Vec3> = Vec::with_capacity(nv);
        let mut flip = false;
        let joint_mats = match skin {
            Some(s) if prim.get(&gltf::Semantic::Joints(0)).is_some() => {
                Some(self.joint_matrices(s, world, &what)?)
            }
            _ => None,
        };
        if let Some(jm) = joint_mats {
            let weights = self.skin_weights(prim, nv, jm.len(), &what)?;
            let mut unweighted = 0usize;
            for (i, p) in positions.iter().enumerate() {
                let mut m = Mat4::ZERO;
                let mut wsum = 0.0f32;
                for &(j, w) in &weights[i] {
                    m += jm[j] * w;
                    wsum += w;
                }
                let m = if wsum > 1e-6 {
                    m * (1.0 / wsum)
                } else {
                    unweighted += 1;
                    node_world
                };
                out_pos.push(m.transform_point3(*p));
                if let Some(ns) = &normals {
                    let nm = Mat3::from_mat4(m).inverse().transpose();
                    out_nrm.push((nm * ns[i]).normalize_or(Vec3::Y));
                }
            }
            if unweighted > 0 {
                self.out.warnings.push(format!(
                    "{what}: {unweighted} skinned vertices have zero weights; placed by the node transform"
                ));
            }
            skinned_here = true;
        } else {
            let m3 = Mat3::from_mat4(node_world);
            flip = m3.determinant() < 0.0;
            let nm = if m3.determinant().abs() > 1e-20 {
                m3.inverse().transpose()
            } else {
                m3
            };
            for (i, p) in positions.iter().enumerate() {
                out_pos.push(node_world.transform_point3(*p));
                if let Some(ns) = &normals {
                    out_nrm.push((nm * ns[i]).normalize_or(Vec3::Y));
                }
            }
        }
        if skinned_here {
            self.out.skinned = true;
        }
        let base = self.out.positions.len() as u64;
        if base + nv as u64 > u32::MAX as u64 {
            return Err(self.malformed("more than 2^32 vertices in total".into()));
        }
        self.out.positions.extend(out_pos);
        match (&mut self.out.normals, normals.is_some()) {
            (Some(dst), true) => dst.extend(out_nrm),
            _ => self.out.normals = None,
        }
        for t in tris {
            if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] {
                self.degenerate += 1;
                continue;
            }
            let t = if flip { [t[0], t[2], t[1]] } else { t };
            self.out.triangles.push(t.map(|i| (base + i) as u32));
        }
        Ok(())
    }

    /// joint world × inverse bind matrix, per joint of the skin.
    fn joint_matrices(
        &self,
        skin: &gltf::Skin,
        world: &[Mat4],
        what: &str,
    ) -> Result<Vec<Mat4>, ImportError> {
        let joints: Vec<usize> = skin.joints().map(|j| j.index()).collect();
        let ibms: Vec<Mat4> = match skin.inverse_bind_matrices() {
            Some(acc) => {
                let raw = read_accessor(&acc, &self.buffers)
                    .map_err(|e| self.malformed(format!("{what} inverseBindMatrices: {e}")))?;
                if raw.dims != 16 {
                    return Err(self.malformed(format!("{what}: inverseBindMatrices must be MAT4")));
                }
                rows(&raw, 16)
                    .map(|r| {
                        let mut a = [0f32; 16];
                        for (d, s) in a.iter_mut().zip(r) {
                            *d = *s as f32;
                        }
                        Mat4::from_cols_array(&a)
                    })
                    .collect()
            }
            None => vec![Mat4::IDENTITY; joints.len()],
        };
        if ibms.len() < joints.len() {
            return Err(self.malformed(format!(
                "{what}: skin has {} joints but {} inverse bind matrices",
                joints.len(),
                ibms.len()
            )));
        }
        joints
            .iter()
            .zip(&ibms)
            .map(|(&j, ibm)| {
                world
                    .get(j)
                    .map(|w| *w * *ibm)
                    .ok_or_else(|| self.malformed(format!("{what}: skin joint {j} is not a node")))
            })
            .collect()
    }

    /// Per vertex, (joint slot, weight) pairs from every JOINTS_n / WEIGHTS_n set.
    fn skin_weights(
        &self,
        prim: &gltf::Primitive,
        nv: usize,
        njoints: usize,
        what: &str,
    ) -> Result<Vec<Vec<(usize, f32)>>, ImportError> {
        let mut out: Vec<Vec<(usize, f32)>> = vec![Vec::new(); nv];
        for set in 0..8u32 {
            let (Some(ja), Some(wa)) = (
                prim.get(&gltf::Semantic::Joints(set)),
                prim.get(&gltf::Semantic::Weights(set)),
            ) else {
                break;
            };
            let jr = read_accessor(&ja, &self.buffers)
                .map_err(|e| self.malformed(format!("{what} JOINTS_{set}: {e}")))?;
            let wr = read_accessor(&wa, &self.buffers)
                .map_err(|e| self.malformed(format!("{what} WEIGHTS_{set}: {e}")))?;
            if jr.count != nv || wr.count != nv || jr.dims != 4 || wr.dims != 4 {
                return Err(self.malformed(format!(
                    "{what}: JOINTS_{set}/WEIGHTS_{set} must be VEC4 with one entry per vertex"
                )));
            }
            for (i, (jrow, wrow)) in rows(&jr, 4).zip(rows(&wr, 4)).enumerate() {
                for k in 0..4 {
                    let w = wrow[k] as f32;
                    if w == 0.0 || !w.is_finite() {
                        continue;
                    }
                    let j = jrow[k] as usize;
                    if j >= njoints || jrow[k] < 0.0 {
                        return Err(ImportError::IndexOutOfRange {
                            path: self.path.into(),
                            index: jrow[k] as u64,
                            count: njoints,
                            context: format!("{what} JOINTS_{set} (skin joint slot)"),
                        });
                    }
                    out[i].push((j, w));
                }
            }
        }
        Ok(out)
    }
}

/// Most components an accessor without a bufferView may declare (32 Mi values, 256 MiB as
/// f64): its count is not backed by file data, so a damaged file could otherwise ask for
/// gigabytes.
const MAX_IMPLICIT_VALUES: usize = 1 << 25;

/// An accessor's elements as f64 components (normalised integers already mapped to [-1, 1]).
struct AccessorData {
    values: Vec<f64>,
    dims: usize,
    count: usize,
}

/// Elements of `a` as slices of `a.dims` components, only those with at least `n` of them
/// (callers check `dims` first, so indexing `r[..n]` is safe).
fn rows(a: &AccessorData, n: usize) -> impl Iterator<Item = &[f64]> {
    a.values
        .chunks_exact(a.dims.max(1))
        .filter(move |r| r.len() >= n)
}

/// Reads any accessor with full bounds checking (strides, offsets, sparse substitution).
fn read_accessor(acc: &gltf::Accessor, buffers: &[&[u8]]) -> Result<AccessorData, String> {
    use gltf::accessor::{DataType, Dimensions};
    let dims = match acc.dimensions() {
        Dimensions::Scalar => 1,
        Dimensions::Vec2 => 2,
        Dimensions::Vec3 => 3,
        Dimensions::Vec4 => 4,
        Dimensions::Mat2 => 4,
        Dimensions::Mat3 => 9,
        Dimensions::Mat4 => 16,
    };
    let dt = acc.data_type();
    let csize = match dt {
        DataType::I8 | DataType::U8 => 1,
        DataType::I16 | DataType::U16 => 2,
        DataType::U32 | DataType::F32 => 4,
    };
    let normalized = acc.normalized();
    let count = acc.count();
    let elem = csize * dims;
    let comp = |b: &[u8]| -> f64 {
        match dt {
            DataType::F32 => f32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
            DataType::U32 => u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
            DataType::U16 => {
                let v = u16::from_le_bytes([b[0], b[1]]) as f64;
                if normalized {
                    v / 65535.0
                } else {
                    v
                }
            }
            DataType::I16 => {
                let v = i16::from_le_bytes([b[0], b[1]]) as f64;
                if normalized {
                    (v / 32767.0).max(-1.0)
                } else {
                    v
                }
            }
            DataType::U8 => {
                let v = b[0] as f64;
                if normalized {
                    v / 255.0
                } else {
                    v
                }
            }
            DataType::I8 => {
                let v = b[0] as i8 as f64;
                if normalized {
                    (v / 127.0).max(-1.0)
                } else {
                    v
                }
            }
        }
    };
    // slice of a buffer view, checked
    let view_slice = |view: &gltf::buffer::View| -> Result<&[u8], String> {
        let buf = buffers
            .get(view.buffer().index())
            .ok_or_else(|| format!("buffer {} missing", view.buffer().index()))?;
        let start = view.offset();
        let end = start
            .checked_add(view.length())
            .ok_or("bufferView range overflows")?;
        buf.get(start..end).ok_or_else(|| {
            format!(
                "bufferView {} (bytes {start}..{end}) runs past the end of buffer {} ({} bytes)",
                view.index(),
                view.buffer().index(),
                buf.len()
            )
        })
    };
    // reads `n` elements of `elem_size` at `offset` with `stride` from `data`
    let read_elems = |data: &[u8],
                      offset: usize,
                      stride: usize,
                      n: usize,
                      ncomp: usize,
                      cs: usize,
                      f: &dyn Fn(&[u8]) -> f64|
     -> Result<Vec<f64>, String> {
        let es = cs * ncomp;
        if n == 0 {
            return Ok(Vec::new());
        }
        if stride < es {
            return Err(format!(
                "byteStride {stride} smaller than the element size {es}"
            ));
        }
        let last = (n - 1)
            .checked_mul(stride)
            .and_then(|x| x.checked_add(offset))
            .and_then(|x| x.checked_add(es))
            .ok_or("accessor range overflows")?;
        if last > data.len() {
            return Err(format!(
                "{n} elements need {last} bytes but the bufferView has {}",
                data.len()
            ));
        }
        let mut out = Vec::with_capacity(n * ncomp);
        for i in 0..n {
            let at = offset + i * stride;
            for c in 0..ncomp {
                let o = at + c * cs;
                let b = data.get(o..o + cs).ok_or("read past bufferView")?;
                out.push(f(b));
            }
        }
        Ok(out)
    };
    let mut values = match acc.view() {
        Some(view) => {
            let data = view_slice(&view)?;
            let stride = view.stride().unwrap_or(elem);
            read_elems(data, acc.offset(), stride, count, dims, csize, &comp)?
        }
        None => {
            // no bufferView: all zeros (then sparse values); the count alone sets the size, so
            // refuse absurd ones before allocating
            let n = count.saturating_mul(dims);
            if n > MAX_IMPLICIT_VALUES {
                return Err(format!(
                    "{count} elements without a bufferView exceed the limit of {} values",
                    MAX_IMPLICIT_VALUES
                ));
            }
            vec![0.0; n]
        }
    };
    if let Some(sp) = acc.sparse() {
        let n = sp.count();
        let iv = sp.indices();
        let ics = iv.index_type().size();
        let idata = view_slice(&iv.view())?;
        let idx_comp = |b: &[u8]| -> f64 {
            match b.len() {
                1 => b[0] as f64,
                2 => u16::from_le_bytes([b[0], b[1]]) as f64,
                _ => u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
            }
        };
        let idx = read_elems(idata, iv.offset(), ics, n, 1, ics, &idx_comp)?;
        let vv = sp.values();
        let vdata = view_slice(&vv.view())?;
        let vals = read_elems(vdata, vv.offset(), elem, n, dims, csize, &comp)?;
        for (k, &i) in idx.iter().enumerate() {
            let i = i as usize;
            if i >= count {
                return Err(format!("sparse index {i} out of range ({count} elements)"));
            }
            for c in 0..dims {
                if let (Some(d), Some(s)) = (values.get_mut(i * dims + c), vals.get(k * dims + c)) {
                    *d = *s;
                }
            }
        }
    }
    Ok(AccessorData {
        values,
        dims,
        count,
    })
}
