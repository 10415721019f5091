//! `tryon make-mannequin`: our parametric default body from a few measurements, as GLB or OBJ
//! (the format the `--out` extension names).

use std::path::PathBuf;
use tryon::body::mannequin::{make_mannequin, Measurements};

/// Options of `tryon make-mannequin` (girths and lengths in metres; defaults: an average adult).
#[derive(Debug, clap::Args)]
pub struct MannequinArgs {
    /// Standing height, metres.
    #[arg(long)]
    height: Option<f32>,
    /// Chest (bust) girth, metres.
    #[arg(long)]
    chest: Option<f32>,
    /// Waist girth, metres.
    #[arg(long)]
    waist: Option<f32>,
    /// Hip girth, metres.
    #[arg(long)]
    hips: Option<f32>,
    /// Shoulder width, metres.
    #[arg(long)]
    shoulder_width: Option<f32>,
    /// Inseam (crotch height), metres.
    #[arg(long)]
    inseam: Option<f32>,
    /// Arm length, shoulder to wrist, metres.
    #[arg(long)]
    arm_length: Option<f32>,
    /// Arm pose: the upper arm's angle below the horizontal, degrees (45: the bundled A-pose;
    /// 0: a T-pose; 0 to 60).
    #[arg(long)]
    arm_angle: Option<f32>,
    /// Output file: .glb or .obj (metres). Required, so that the bundled
    /// assets/mannequin.glb is only replaced on purpose.
    #[arg(long)]
    out: PathBuf,
}

/// Runs `tryon make-mannequin`.
pub fn run(a: MannequinArgs) -> anyhow::Result<()> {
    let d = Measurements::default();
    let m = Measurements {
        height_m: a.height.unwrap_or(d.height_m),
        chest_m: a.chest.unwrap_or(d.chest_m),
        waist_m: a.waist.unwrap_or(d.waist_m),
        hips_m: a.hips.unwrap_or(d.hips_m),
        shoulder_width_m: a.shoulder_width.unwrap_or(d.shoulder_width_m),
        inseam_m: a.inseam.unwrap_or(d.inseam_m),
        arm_length_m: a.arm_length.unwrap_or(d.arm_length_m),
        arm_angle_deg: a.arm_angle.unwrap_or(d.arm_angle_deg),
    };
    let out = super::output::Outputs::default().plan("--out", &a.out, &["glb", "obj"])?;
    let spinner = super::progress::spinner(true, "building the mannequin (10-45 s)");
    let mesh = make_mannequin(&m).map_err(|e| anyhow::anyhow!("make-mannequin: {e}"));
    spinner.finish_and_clear();
    let mesh = mesh?;
    let is_obj = a
        .out
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("obj"));
    let bytes = if is_obj {
        tryon::export::obj_text(&mesh, None).into_bytes()
    } else {
        tryon::mesh::gltf_write::glb_bytes(&mesh, None)?
    };
    out.write(&bytes)?;
    let g = tryon::body::measure::body_girths(&mesh);
    eprintln!(
        "tryon: wrote {} ({} vertices, {} triangles); measured {:?}",
        a.out.display(),
        mesh.positions.len(),
        mesh.triangles.len(),
        g
    );
    Ok(())
}
