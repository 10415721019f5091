//! Scene assembly shared by the CLI and the viewer: which avatar, which garment, and the cloth
//! that results (the built-in `sheet:N` or a sewing pattern).

use crate::cloth::Cloth;
use crate::mesh::TriMesh;
use crate::params::SimParams;
use std::path::{Path, PathBuf};

/// Particles of the default `sheet` (the paper's bunny scene).
pub const DEFAULT_SHEET_PARTICLES: usize = 2400;

/// What to drape.
#[derive(Debug, Clone, PartialEq)]
pub enum GarmentSpec {
    /// A square cloth of about this many particles, above the body, covering it.
    Sheet {
        /// Requested particle count (the grid is the nearest square).
        particles: usize,
    },
    /// A GarmentCode-format sewing pattern (.json).
    Pattern(PathBuf),
}

impl std::str::FromStr for GarmentSpec {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        if s == "sheet" {
            return Ok(GarmentSpec::Sheet {
                particles: DEFAULT_SHEET_PARTICLES,
            });
        }
        if let Some(n) = s.strip_prefix("sheet:") {
            let particles: usize = n.parse().map_err(|_| {
                format!("'{s}': expected sheet:N with N a whole number of particles")
            })?;
            if !(4..=4_000_000).contains(&particles) {
                return Err(format!("'{s}': a sheet needs 4 to 4,000,000 particles"));
            }
            return Ok(GarmentSpec::Sheet { particles });
        }
        Ok(GarmentSpec::Pattern(PathBuf::from(s)))
    }
}

impl std::fmt::Display for GarmentSpec {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            GarmentSpec::Sheet { particles } => write!(f, "sheet:{particles}"),
            GarmentSpec::Pattern(p) => write!(f, "{}", p.display()),
        }
    }
}

/// The project root as built (where `assets/` and `garments/` live), falling back to the
/// current directory when the binary runs elsewhere.
pub fn data_root() -> PathBuf {
    // this crate lives at `crates/tryon-core` in the workspace
    let built = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..");
    if built.join("assets").is_dir() {
        built
    } else {
        PathBuf::from(".")
    }
}

/// The bundled default avatar, `assets/mannequin.glb`.
pub fn default_avatar_path() -> PathBuf {
    data_root().join("assets").join("mannequin.glb")
}

/// The bundled default garment, `garments/tshirt.json`.
pub fn default_garment_path() -> PathBuf {
    data_root().join("garments").join("tshirt.json")
}

/// Loads an avatar (glTF/GLB/OBJ) as a body mesh; `units` applies to OBJ.
pub fn load_avatar(
    path: &Path,
    units: crate::mesh::import::Units,
) -> anyhow::Result<crate::mesh::import::LoadedMesh> {
    Ok(crate::mesh::import::load_mesh(path, units)?)
}

/// An avatar and the cloth to drape on it, ready to simulate.
pub struct Scene {
    /// The body mesh, metres.
    pub body: TriMesh,
    /// Where the body came from (for reports).
    pub avatar_label: String,
    /// The cloth at its starting pose.
    pub cloth: Cloth,
    /// `sheet:N` or the pattern path (for reports).
    pub garment_label: String,
    /// Seam welding to run each frame (patterns only).
    pub weld: Option<crate::sim::WeldFn>,
}

impl Scene {
    /// Loads the avatar at `avatar` (`units` for OBJ) and builds the garment on it.
    pub fn load(
        avatar: &Path,
        units: &str,
        garment: &GarmentSpec,
        params: &SimParams,
    ) -> anyhow::Result<Scene> {
        let units: crate::mesh::import::Units =
            units.parse().map_err(|e| anyhow::anyhow!("--units: {e}"))?;
        let loaded = load_avatar(avatar, units)?;
        for w in &loaded.warnings {
            eprintln!("tryon: warning: {w}");
        }
        let body = loaded.mesh;
        let (cloth, weld) = build_cloth(garment, &body, params)?;
        Ok(Scene {
            body,
            avatar_label: avatar.display().to_string(),
            cloth,
            garment_label: garment.to_string(),
            weld,
        })
    }
}

/// Builds the cloth for `garment` around `body`, its particles in spatial (Morton) order.
pub fn build_cloth(
    garment: &GarmentSpec,
    body: &TriMesh,
    params: &SimParams,
) -> anyhow::Result<(Cloth, Option<crate::sim::WeldFn>)> {
    let (mut cloth, weld) = match garment {
        GarmentSpec::Sheet { particles } => (
            crate::cloth::sheet::sheet_cloth(&body.aabb(), *particles, params),
            None,
        ),
        GarmentSpec::Pattern(path) => {
            let g = crate::garment::load_garment_on(path, body, params)?;
            let mut cloth = crate::garment::sew::garment_to_cloth(&g, params);
            let weld: crate::sim::WeldFn = crate::garment::sew::weld_close_seams;
            // seams pre-closed on the body are sewn before the first step
            weld(&mut cloth, params);
            (cloth, Some(weld))
        }
    };
    // particles near in space near in memory (the solver's and the collision's caches); the
    // garment itself is dropped here, so nothing else holds the old particle numbers
    cloth.reorder_spatially();
    Ok((cloth, weld))
}
