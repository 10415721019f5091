//! Garment export: the draped cloth as binary glTF (`.glb`, through [`crate::mesh::gltf_write`])
//! or Wavefront OBJ (`.obj` with `vt` and `vn`), with per-vertex normals and the panel UVs
//! (`Cloth::uvs`, the flat pattern coordinates in metres).
//!
//! Both formats write the same vertex list ([`ExportMesh`]): the particles the triangles use,
//! numbered in the order the triangles first reference them (the order OBJ readers such as
//! `tobj` rebuild), so [`crate::mesh::import::load_mesh`] reads back exactly the exported
//! vertices, triangles and positions from either file. OBJ faces use one index for `v`, `vt`
//! and `vn`, so no importer needs to split or merge vertices.

use crate::mesh::TriMesh;
use glam::Vec3;
use std::io::Write as _;
use std::path::Path;

/// File formats [`export_garment`] writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ExportFormat {
    /// Binary glTF 2.0.
    Glb,
    /// Wavefront OBJ.
    Obj,
}

impl ExportFormat {
    /// The format for `path`'s extension (case-insensitive `.glb` or `.obj`).
    pub fn from_path(path: &Path) -> anyhow::Result<ExportFormat> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase)
            .unwrap_or_default();
        match ext.as_str() {
            "glb" => Ok(ExportFormat::Glb),
            "obj" => Ok(ExportFormat::Obj),
            _ => anyhow::bail!(
                "{}: cannot export to .{ext}: use a .glb or .obj file name",
                path.display()
            ),
        }
    }
}

/// The mesh an export writes.
#[derive(Debug, Clone)]
pub struct ExportMesh {
    /// Positions, area-weighted unwelded normals (as the viewer shades) and triangles.
    pub mesh: TriMesh,
    /// Pattern coordinates per exported vertex, metres (None when the cloth has none).
    pub uvs: Option<Vec<[f32; 2]>>,
    /// The particle each exported vertex comes from.
    pub source: Vec<u32>,
}

/// The cloth as an [`ExportMesh`]: unreferenced particles (welded away) are dropped and the
/// rest renumbered by first use in `triangles`. `uvs` are kept when there is one per particle.
pub fn export_mesh(
    positions: &[Vec3],
    triangles: &[[u32; 3]],
    uvs: &[[f32; 2]],
) -> anyhow::Result<ExportMesh> {
    let full = garment_mesh(positions, triangles)?;
    let mut new_of = vec![u32::MAX; positions.len()];
    let mut source = Vec::new();
    let tris: Vec<[u32; 3]> = full
        .triangles
        .iter()
        .map(|t| {
            t.map(|i| {
                let slot = &mut new_of[i as usize];
                if *slot == u32::MAX {
                    *slot = source.len() as u32;
                    source.push(i);
                }
                *slot
            })
        })
        .collect();
    let pick = |v: &[Vec3]| source.iter().map(|&i| v[i as usize]).collect::<Vec<_>>();
    let uvs_ok =
        uvs.len() == positions.len() && uvs.iter().all(|t| t[0].is_finite() && t[1].is_finite());
    Ok(ExportMesh {
        mesh: TriMesh {
            positions: pick(&full.positions),
            normals: pick(&full.normals),
            triangles: tris,
        },
        uvs: uvs_ok.then(|| source.iter().map(|&i| uvs[i as usize]).collect()),
        source,
    })
}

/// The cloth as a [`TriMesh`] (every particle, in order) with area-weighted, unwelded
/// per-particle normals (the same normals the viewer shades with).
pub fn garment_mesh(positions: &[Vec3], triangles: &[[u32; 3]]) -> anyhow::Result<TriMesh> {
    let n = positions.len();
    if n == 0 || triangles.is_empty() {
        anyhow::bail!("the garment has no triangles to export");
    }
    if let Some(i) = positions.iter().position(|p| !p.is_finite()) {
        anyhow::bail!("particle {i} has a non-finite position: reset the simulation first");
    }
    if let Some(bad) = triangles.iter().flatten().find(|&&i| i as usize >= n) {
        anyhow::bail!("triangle index {bad} out of range ({n} particles)");
    }
    let normals = crate::mesh::vertex_normals(positions, triangles);
    Ok(TriMesh {
        positions: positions.to_vec(),
        normals,
        triangles: triangles.to_vec(),
    })
}

/// Writes the garment to `path` (`.glb` or `.obj` by extension). `uvs` are used when there is
/// one per particle (else the file has no texture coordinates).
pub fn export_garment(
    path: &Path,
    positions: &[Vec3],
    triangles: &[[u32; 3]],
    uvs: &[[f32; 2]],
) -> anyhow::Result<()> {
    let format = ExportFormat::from_path(path)?;
    let ex = export_mesh(positions, triangles, uvs)?;
    let (mesh, uvs) = (&ex.mesh, ex.uvs.as_deref());
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)
            .map_err(|e| anyhow::anyhow!("cannot create folder {}: {e}", dir.display()))?;
    }
    match format {
        ExportFormat::Glb => crate::mesh::gltf_write::write_glb(path, mesh, uvs)?,
        ExportFormat::Obj => {
            let text = obj_text(mesh, uvs);
            std::fs::write(path, text)
                .map_err(|e| anyhow::anyhow!("{}: cannot write file: {e}", path.display()))?;
        }
    }
    Ok(())
}

/// The OBJ text of `mesh` (with `vt` lines when `uvs` are given).
pub fn obj_text(mesh: &TriMesh, uvs: Option<&[[f32; 2]]>) -> String {
    let mut out: Vec<u8> = Vec::with_capacity(mesh.positions.len() * 80);
    // writes into a Vec cannot fail
    let _ = writeln!(out, "# tryon garment export: metres, Y up");
    let _ = writeln!(
        out,
        "# {} vertices, {} triangles",
        mesh.positions.len(),
        mesh.triangles.len()
    );
    let _ = writeln!(out, "o garment");
    for p in &mesh.positions {
        let _ = writeln!(out, "v {:.7} {:.7} {:.7}", p.x, p.y, p.z);
    }
    if let Some(uv) = uvs {
        for t in uv {
            let _ = writeln!(out, "vt {:.7} {:.7}", t[0], t[1]);
        }
    }
    for n in &mesh.normals {
        let _ = writeln!(out, "vn {:.6} {:.6} {:.6}", n.x, n.y, n.z);
    }
    for t in &mesh.triangles {
        let [a, b, c] = t.map(|i| i + 1);
        let _ = if uvs.is_some() {
            writeln!(out, "f {a}/{a}/{a} {b}/{b}/{b} {c}/{c}/{c}")
        } else {
            writeln!(out, "f {a}//{a} {b}//{b} {c}//{c}")
        };
    }
    String::from_utf8_lossy(&out).into_owned()
}
