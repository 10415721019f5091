//! `tryon inspect PATH`: facts about an avatar mesh or a sewing pattern, as JSON on stdout.

use std::path::PathBuf;

/// Options of `tryon inspect`.
#[derive(Debug, clap::Args)]
pub struct InspectArgs {
    /// Avatar (.glb, .gltf, .obj) or GarmentCode pattern (.json).
    path: PathBuf,
    /// Units of an OBJ file: m, dm, cm or mm.
    #[arg(long, default_value = "m")]
    units: String,
}

/// Runs `tryon inspect`.
pub fn run(a: InspectArgs) -> anyhow::Result<()> {
    let is_json = a
        .path
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("json"));
    let facts = if is_json {
        tryon::garment::inspect_pattern_json(&a.path)?
    } else {
        let units = a
            .units
            .parse()
            .map_err(|e| anyhow::anyhow!("--units: {e}"))?;
        tryon::mesh::import::inspect_avatar_json(&a.path, units)?
    };
    super::print_stdout(&serde_json::to_string_pretty(&facts)?)?;
    Ok(())
}
