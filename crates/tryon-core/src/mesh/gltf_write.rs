//! Minimal binary glTF (GLB) writer: one `TriMesh` (+ optional UVs) as POSITION, NORMAL,
//! TEXCOORD_0 and indices. Used for the default mannequin asset and for garment export.
//!
//! The output is checked by parsing it back with the `gltf` crate before it is written.

use std::path::{Path, PathBuf};

use serde_json::json;

use super::TriMesh;

/// Why a GLB could not be written.
#[derive(Debug, thiserror::Error)]
pub enum GlbWriteError {
    /// The mesh cannot be represented (mismatched arrays, bad indices, non-finite values).
    #[error("cannot write GLB: {0}")]
    InvalidMesh(String),
    /// The file could not be written.
    #[error("{}: cannot write file: {source}", .path.display())]
    Io {
        /// Destination.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
}

/// Writes `mesh` (metres, Y up) to `path` as GLB 2.0; `uvs`, when given, needs one per vertex.
pub fn write_glb(
    path: &Path,
    mesh: &TriMesh,
    uvs: Option<&[[f32; 2]]>,
) -> Result<(), GlbWriteError> {
    let bytes = glb_bytes(mesh, uvs)?;
    std::fs::write(path, bytes).map_err(|source| GlbWriteError::Io {
        path: path.into(),
        source,
    })
}

fn pad4(v: &mut Vec<u8>, fill: u8) {
    while v.len() % 4 != 0 {
        v.push(fill);
    }
}

/// Encodes `mesh` as GLB bytes (indices as u16 when they fit, else u32) and validates them.
pub fn glb_bytes(mesh: &TriMesh, uvs: Option<&[[f32; 2]]>) -> Result<Vec<u8>, GlbWriteError> {
    let n = mesh.positions.len();
    if n == 0 || mesh.triangles.is_empty() {
        return Err(GlbWriteError::InvalidMesh("mesh has no triangles".into()));
    }
    if mesh.normals.len() != n {
        return Err(GlbWriteError::InvalidMesh(format!(
            "{} normals for {n} positions",
            mesh.normals.len()
        )));
    }
    if let Some(uv) = uvs {
        if uv.len() != n {
            return Err(GlbWriteError::InvalidMesh(format!(
                "{} UVs for {n} positions",
                uv.len()
            )));
        }
    }
    if mesh.positions.iter().any(|p| !p.is_finite()) || mesh.normals.iter().any(|p| !p.is_finite())
    {
        return Err(GlbWriteError::InvalidMesh(
            "non-finite position or normal".into(),
        ));
    }
    if let Some(bad) = mesh.triangles.iter().flatten().find(|&&i| i as usize >= n) {
        return Err(GlbWriteError::InvalidMesh(format!(
            "triangle index {bad} out of range ({n} vertices)"
        )));
    }
    let mut bin: Vec<u8> = Vec::new();
    let mut views = Vec::new();
    let mut accessors = Vec::new();
    let (mut lo, mut hi) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
    for p in &mesh.positions {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    // POSITION
    let off = bin.len();
    for p in &mesh.positions {
        for v in p.to_array() {
            bin.extend_from_slice(&v.to_le_bytes());
        }
    }
    views.push(
        json!({"buffer": 0, "byteOffset": off, "byteLength": bin.len() - off, "target": 34962}),
    );
    accessors.push(
        json!({"bufferView": 0, "componentType": 5126, "count": n, "type": "VEC3",
        "min": lo, "max": hi}),
    );
    // NORMAL
    let off = bin.len();
    for p in &mesh.normals {
        for v in p.to_array() {
            bin.extend_from_slice(&v.to_le_bytes());
        }
    }
    views.push(
        json!({"buffer": 0, "byteOffset": off, "byteLength": bin.len() - off, "target": 34962}),
    );
    accessors.push(json!({"bufferView": 1, "componentType": 5126, "count": n, "type": "VEC3"}));
    let mut attributes = json!({"POSITION": 0, "NORMAL": 1});
    // TEXCOORD_0
    if let Some(uv) = uvs {
        let off = bin.len();
        for t in uv {
            if !t[0].is_finite() || !t[1].is_finite() {
                return Err(GlbWriteError::InvalidMesh("non-finite UV".into()));
            }
            bin.extend_from_slice(&t[0].to_le_bytes());
            bin.extend_from_slice(&t[1].to_le_bytes());
        }
        let vi = views.len();
        views.push(
            json!({"buffer": 0, "byteOffset": off, "byteLength": bin.len() - off, "target": 34962}),
        );
        attributes["TEXCOORD_0"] = json!(accessors.len());
        accessors
            .push(json!({"bufferView": vi, "componentType": 5126, "count": n, "type": "VEC2"}));
    }
    // indices
    let off = bin.len();
    let small = n <= u16::MAX as usize;
    for i in mesh.triangles.iter().flatten() {
        if small {
            bin.extend_from_slice(&(*i as u16).to_le_bytes());
        } else {
            bin.extend_from_slice(&i.to_le_bytes());
        }
    }
    let vi = views.len();
    views.push(
        json!({"buffer": 0, "byteOffset": off, "byteLength": bin.len() - off, "target": 34963}),
    );
    let ia = accessors.len();
    accessors.push(
        json!({"bufferView": vi, "componentType": if small {5123} else {5125},
        "count": mesh.triangles.len() * 3, "type": "SCALAR"}),
    );
    pad4(&mut bin, 0);
    let doc = json!({
        "asset": {"version": "2.0", "generator": "tryon"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": attributes, "indices": ia, "mode": 4}]}],
        "accessors": accessors,
        "bufferViews": views,
        "buffers": [{"byteLength": bin.len()}],
    });
    let mut js = serde_json::to_vec(&doc)
        .map_err(|e| GlbWriteError::InvalidMesh(format!("JSON encoding failed: {e}")))?;
    pad4(&mut js, b' ');
    let total = 12 + 8 + js.len() + 8 + bin.len();
    let total32 = u32::try_from(total)
        .map_err(|_| GlbWriteError::InvalidMesh(format!("{total} bytes is too large for GLB")))?;
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&total32.to_le_bytes());
    out.extend_from_slice(&(js.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&js);
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(&bin);
    // validate by parsing back
    gltf::Gltf::from_slice(&out)
        .map_err(|e| GlbWriteError::InvalidMesh(format!("written GLB does not re-parse: {e}")))?;
    Ok(out)
}
