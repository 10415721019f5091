//! Scene options shared by `drape`, `compare`, `view` and `bake`: they fill one `SimParams`.

use std::path::PathBuf;
use tryon::params::{CollisionMode, Integrator, SimParams};
use tryon::scene::GarmentSpec;

/// Avatar, garment and the collision parameters users tune most.
#[derive(Debug, Clone, clap::Args)]
pub struct SceneArgs {
    /// Avatar mesh (.glb, .gltf or .obj); default: the bundled mannequin.
    #[arg(long)]
    pub avatar: Option<PathBuf>,
    /// Units of an OBJ avatar: m, dm, cm or mm.
    #[arg(long, default_value = "m")]
    pub units: String,
    /// Garment: a GarmentCode pattern .json, or sheet[:N]; default: the bundled t-shirt.
    #[arg(long)]
    pub garment: Option<String>,
    /// Collision method: continuous (the paper) or discrete (Vassilev).
    #[arg(long)]
    pub collision: Option<CollisionMode>,
    /// Depth/normal map side in pixels (16..8192).
    #[arg(long)]
    pub map_size: Option<u32>,
    /// Body offset ε in metres.
    #[arg(long, allow_negative_numbers = true)]
    pub epsilon: Option<f32>,
    /// Friction coefficient C_fric, 0..1.
    #[arg(long, allow_negative_numbers = true)]
    pub friction: Option<f32>,
    /// Restitution coefficient C_res, 0..1.
    #[arg(long, allow_negative_numbers = true)]
    pub restitution: Option<f32>,
    /// Garment particle spacing in metres.
    #[arg(long, allow_negative_numbers = true)]
    pub spacing: Option<f32>,
    /// Time integrator: explicit (symplectic Euler at the stability bound, the paper) or xpbd
    /// (XPBD with small steps).
    #[arg(long)]
    pub integrator: Option<Integrator>,
    /// XPBD substeps per frame (1..1000, default 20), one constraint iteration each.
    #[arg(long)]
    pub xpbd_substeps: Option<u32>,
    /// All parameters as a JSON file (the `params.all` object of a report); flags override it.
    #[arg(long)]
    pub params: Option<PathBuf>,
}

impl SceneArgs {
    /// The parameters: defaults, then `--params`, then the flags; validated.
    pub fn sim_params(&self) -> anyhow::Result<SimParams> {
        self.sim_params_over(SimParams::default())
    }

    /// The parameters: `base` (a scene file's), then `--params`, then the flags; validated.
    pub fn sim_params_over(&self, base: SimParams) -> anyhow::Result<SimParams> {
        let mut p = match &self.params {
            Some(path) => {
                let text = std::fs::read_to_string(path).map_err(|e| {
                    anyhow::anyhow!("cannot read parameters file {}: {e}", path.display())
                })?;
                serde_json::from_str(&text)
                    .map_err(|e| anyhow::anyhow!("parameters file {}: {e}", path.display()))?
            }
            None => base,
        };
        if let Some(c) = self.collision {
            p.collision = c;
        }
        if let Some(v) = self.map_size {
            p.map_size = v;
        }
        if let Some(v) = self.epsilon {
            p.epsilon_m = v;
        }
        if let Some(v) = self.friction {
            p.friction = v;
        }
        if let Some(v) = self.restitution {
            p.restitution = v;
        }
        if let Some(v) = self.spacing {
            p.particle_spacing_m = v;
        }
        if let Some(v) = self.integrator {
            p.integrator = v;
        }
        if let Some(v) = self.xpbd_substeps {
            p.xpbd_substeps = v;
        }
        p.validate()?;
        Ok(p)
    }

    /// The garment to drape.
    pub fn garment_spec(&self) -> anyhow::Result<GarmentSpec> {
        match &self.garment {
            Some(s) => s.parse().map_err(|e: String| anyhow::anyhow!(e)),
            None => Ok(GarmentSpec::Pattern(tryon::scene::default_garment_path())),
        }
    }

    /// The avatar file.
    pub fn avatar_path(&self) -> PathBuf {
        self.avatar
            .clone()
            .unwrap_or_else(tryon::scene::default_avatar_path)
    }
}
