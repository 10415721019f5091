//! `tryon inspect PATH`: facts about an avatar mesh or a sewing pattern, as JSON on stdout.

use std::path::PathBuf;
use tryon::params::SimParams;

/// Options of `tryon inspect`.
#[derive(Debug, clap::Args)]
pub struct InspectArgs {
    /// Avatar (.glb, .gltf, .obj) or GarmentCode pattern (.json).
    path: PathBuf,
    /// Units of an OBJ file: m, dm, cm or mm.
    #[arg(long, default_value = "m")]
    units: String,
    /// Refuse patterns estimated to need more particles than this (default 500000).
    #[arg(long)]
    max_particles: Option<usize>,
}

/// Runs `tryon inspect`.
pub fn run(a: InspectArgs) -> anyhow::Result<()> {
    let is_json = a
        .path
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("json"));
    let facts = if is_json {
        // the facts mesh the pattern at the default spacing: estimate that work first
        let params = SimParams::default();
        let pattern = tryon::garment::read_pattern(&a.path)?;
        let n =
            tryon::garment::pattern::estimate_particles(&pattern, params.particle_spacing_m as f64);
        let n = n.min(usize::MAX as f64) as usize;
        super::scene_args::check_particles(
            &a.path.display().to_string(),
            n,
            &params,
            a.max_particles,
        )?;
        let spinner = super::progress::garment_spinner(n);
        let facts = tryon::garment::inspect_pattern_json(&a.path)?;
        spinner.finish_and_clear();
        facts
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
