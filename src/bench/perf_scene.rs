//! The default scene (the bundled t-shirt on the bundled mannequin, in metres), loaded the one
//! way every `tryon perf` area that drapes it uses.

use crate::params::SimParams;
use crate::scene::{default_avatar_path, default_garment_path, GarmentSpec, Scene};

/// Loads the bundled mannequin and meshes the bundled t-shirt on it under `params`.
pub fn default_scene(params: &SimParams) -> anyhow::Result<Scene> {
    Scene::load(
        &default_avatar_path(),
        "m",
        &GarmentSpec::Pattern(default_garment_path()),
        params,
    )
}
