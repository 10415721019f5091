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
    // this crate lives at `crates/tryon-core` in the workspace: two folders up, without `..`
    // in the path (it shows in labels and saved scene files)
    let here = Path::new(env!("CARGO_MANIFEST_DIR"));
    let built = here
        .parent()
        .and_then(Path::parent)
        .unwrap_or(here)
        .to_path_buf();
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
        Scene::from_loaded(loaded, avatar, garment, params)
    }

    /// [`Scene::load`] with the avatar at `avatar` already loaded (its warnings are printed).
    pub fn from_loaded(
        loaded: crate::mesh::import::LoadedMesh,
        avatar: &Path,
        garment: &GarmentSpec,
        params: &SimParams,
    ) -> anyhow::Result<Scene> {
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

/// Version written into [`SceneFile::version`]; files of a newer version are refused.
pub const SCENE_FILE_VERSION: u32 = 1;

/// A camera as a scene file stores it (the viewer's orbit camera, without its GPU types).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SceneCamera {
    /// Angle around +Y, radians; 0 looks at the body's front.
    pub yaw_rad: f32,
    /// Elevation, radians.
    pub pitch_rad: f32,
    /// Distance from the target, metres.
    pub distance_m: f32,
    /// Point looked at, metres.
    pub target_m: [f32; 3],
}

/// A saved scene: which avatar and garment, every parameter, the camera and the pinned
/// particles. The viewer saves and opens it; `tryon drape --scene FILE` reads it.
///
/// Relative paths are resolved against the folder of the scene file.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneFile {
    /// File format version ([`SCENE_FILE_VERSION`]).
    pub version: u32,
    /// Avatar file; None: the bundled mannequin.
    #[serde(default)]
    pub avatar: Option<PathBuf>,
    /// Garment: a pattern path or `sheet:N`.
    pub garment: String,
    /// Every simulation parameter (missing ones take their defaults).
    #[serde(default)]
    pub params: SimParams,
    /// The viewer's camera (the headless commands ignore it).
    #[serde(default)]
    pub camera: Option<SceneCamera>,
    /// Pinned particles: indices into the garment's particles as built with `params`.
    #[serde(default)]
    pub pins: Vec<usize>,
}

impl SceneFile {
    /// Reads and checks a scene file; errors name the file and the problem.
    pub fn load(path: &Path) -> anyhow::Result<SceneFile> {
        let text = crate::mesh::read::read_input_text(path, crate::mesh::read::SCENE)?;
        let mut s: SceneFile = serde_json::from_str(&text)
            .map_err(|e| anyhow::anyhow!("scene file {}: {e}", path.display()))?;
        if s.version == 0 || s.version > SCENE_FILE_VERSION {
            anyhow::bail!(
                "scene file {}: version {} is not supported (this build reads 1..={SCENE_FILE_VERSION})",
                path.display(),
                s.version
            );
        }
        s.params
            .validate()
            .map_err(|e| anyhow::anyhow!("scene file {}: {e}", path.display()))?;
        s.garment_spec()
            .map_err(|e| anyhow::anyhow!("scene file {}: garment {e}", path.display()))?;
        let base = path.parent().unwrap_or(Path::new("."));
        let resolve = |p: &Path| {
            if p.is_relative() {
                base.join(p)
            } else {
                p.to_path_buf()
            }
        };
        s.avatar = s.avatar.as_deref().map(resolve);
        if let Ok(GarmentSpec::Pattern(p)) = s.garment_spec() {
            s.garment = resolve(&p).display().to_string();
        }
        Ok(s)
    }

    /// Writes the scene as pretty JSON.
    pub fn save(&self, path: &Path) -> anyhow::Result<()> {
        let text = serde_json::to_string_pretty(self)?;
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir)
                .map_err(|e| anyhow::anyhow!("cannot create the folder {}: {e}", dir.display()))?;
        }
        std::fs::write(path, text + "\n")
            .map_err(|e| anyhow::anyhow!("cannot write scene file {}: {e}", path.display()))
    }

    /// The garment as a [`GarmentSpec`].
    pub fn garment_spec(&self) -> Result<GarmentSpec, String> {
        self.garment.parse()
    }

    /// The avatar file to load (the bundled mannequin when none is named).
    pub fn avatar_path(&self) -> PathBuf {
        self.avatar.clone().unwrap_or_else(default_avatar_path)
    }

    /// Pins the scene's particles in `cloth`; an index past the garment's particles is an
    /// error (the garment or its spacing changed since the scene was saved).
    pub fn apply_pins(&self, cloth: &mut Cloth) -> anyhow::Result<()> {
        if let Some(&bad) = self.pins.iter().find(|&&i| i >= cloth.len()) {
            anyhow::bail!(
                "pinned particle {bad} does not exist: the garment has {} particles",
                cloth.len()
            );
        }
        for &i in &self.pins {
            cloth.pinned[i] = true;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scene_file_round_trips_and_resolves_relative_paths() {
        let dir = std::env::temp_dir().join(format!("tryon-scene-{}", std::process::id()));
        let s = SceneFile {
            version: SCENE_FILE_VERSION,
            avatar: Some(PathBuf::from("body.glb")),
            garment: "sheet:400".into(),
            params: SimParams {
                map_size: 256,
                ..SimParams::default()
            },
            camera: Some(SceneCamera {
                yaw_rad: 0.5,
                pitch_rad: 0.1,
                distance_m: 3.0,
                target_m: [0.0, 1.0, 0.0],
            }),
            pins: vec![3, 7],
        };
        let path = dir.join("a.tryon.json");
        s.save(&path).expect("save");
        let back = SceneFile::load(&path).expect("load");
        assert_eq!(back.avatar, Some(dir.join("body.glb")));
        assert_eq!(back.params, s.params);
        assert_eq!(back.pins, s.pins);
        assert_eq!(back.camera, s.camera);
        std::fs::write(&path, r#"{"version": 9, "garment": "sheet"}"#).expect("write");
        let e = SceneFile::load(&path).expect_err("newer version");
        assert!(format!("{e}").contains("version 9"), "{e}");
        std::fs::write(&path, r#"{"version": 1, "garment": "sheet:x"}"#).expect("write");
        let e = SceneFile::load(&path).expect_err("bad garment");
        assert!(format!("{e}").contains("a.tryon.json"), "{e}");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn pins_past_the_garment_are_refused() {
        let body = crate::body::shapes::uv_sphere(glam::Vec3::ZERO, 0.3, 8, 16);
        let mut cloth = crate::cloth::sheet::sheet_cloth(&body.aabb(), 16, &SimParams::default());
        let s = SceneFile {
            version: 1,
            avatar: None,
            garment: "sheet:16".into(),
            params: SimParams::default(),
            camera: None,
            pins: vec![2, 16],
        };
        assert!(s.apply_pins(&mut cloth).is_err());
        let ok = SceneFile { pins: vec![2], ..s };
        ok.apply_pins(&mut cloth).expect("pin");
        assert!(cloth.pinned[2] && !cloth.pinned[3]);
    }
}
