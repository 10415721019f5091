//! `tryon bake`: the four body maps as PNG images (depth colour-mapped, normals as 0.5 n + 0.5,
//! the same pictures as the viewer's debug panel).

use super::SceneArgs;
use std::path::PathBuf;
use std::time::Instant;
use tryon::collide::preview::{map_rgb, MapPicture};
use tryon::collide::{BodyMaps, Side};

/// Options of `tryon bake`.
#[derive(Debug, clap::Args)]
pub struct BakeArgs {
    #[command(flatten)]
    scene: SceneArgs,
    /// Folder for front_depth.png, back_depth.png, front_normal.png, back_normal.png.
    #[arg(long)]
    out: PathBuf,
}

/// Runs `tryon bake`.
pub fn run(a: BakeArgs) -> anyhow::Result<()> {
    let params = a.scene.sim_params()?;
    // the four outputs checked before the work
    let mut outs = a.scene.outputs();
    let mut files = Vec::new();
    for side in [Side::Front, Side::Back] {
        let name = if side == Side::Front { "front" } else { "back" };
        for (what, kind) in [("depth", MapPicture::Depth), ("normal", MapPicture::Normal)] {
            let path = a.out.join(format!("{name}_{what}.png"));
            files.push((side, kind, outs.plan("--out", &path, &["png"])?));
        }
    }
    let body = a.scene.load_avatar()?.mesh;
    let t = Instant::now();
    let spinner = super::progress::bake_spinner(params.map_size);
    let maps = tryon::bake::bake_cpu(&body, params.epsilon_m, params.map_size);
    spinner.finish_and_clear();
    let maps = maps?;
    let ms = t.elapsed().as_secs_f64() * 1e3;
    for (side, kind, out) in files {
        let img = picture(&maps, side, kind);
        out.write_with(|tmp| Ok(img.save(tmp)?))?;
    }
    eprintln!(
        "tryon: baked {}x{} maps in {ms:.1} ms (CPU reference baker), front coverage {:.1}%, into {}",
        maps.size, maps.size, 100.0 * maps.coverage(Side::Front), a.out.display()
    );
    Ok(())
}

/// One map as an image (the shared preview used by the viewer's debug panel too).
fn picture(maps: &BodyMaps, side: Side, what: MapPicture) -> image::RgbImage {
    let (m, px) = map_rgb(maps, side, what, maps.size);
    image::RgbImage::from_fn(m, m, |x, y| image::Rgb(px[(y * m + x) as usize]))
}
