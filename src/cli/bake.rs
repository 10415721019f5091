//! `tryon bake`: the four body maps as PNG images (depth colour-mapped, normals as 0.5 n + 0.5).

use super::SceneArgs;
use std::path::{Path, PathBuf};
use std::time::Instant;
use tryon::collide::maps::{decode_normal, FAR};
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
    let units = a
        .scene
        .units
        .parse()
        .map_err(|e| anyhow::anyhow!("--units: {e}"))?;
    let body = tryon::scene::load_avatar(&a.scene.avatar_path(), units)?.mesh;
    let t = Instant::now();
    let maps = tryon::bake::bake_cpu(&body, params.epsilon_m, params.map_size)?;
    let ms = t.elapsed().as_secs_f64() * 1e3;
    std::fs::create_dir_all(&a.out)
        .map_err(|e| anyhow::anyhow!("cannot create {}: {e}", a.out.display()))?;
    for side in [Side::Front, Side::Back] {
        let name = if side == Side::Front { "front" } else { "back" };
        save(
            &depth_image(&maps, side),
            &a.out.join(format!("{name}_depth.png")),
        )?;
        save(
            &normal_image(&maps, side),
            &a.out.join(format!("{name}_normal.png")),
        )?;
    }
    eprintln!(
        "tryon: baked {}x{} maps in {ms:.1} ms (CPU reference baker), front coverage {:.1}%, into {}",
        maps.size, maps.size, 100.0 * maps.coverage(Side::Front), a.out.display()
    );
    Ok(())
}

fn save(img: &image::RgbImage, path: &Path) -> anyhow::Result<()> {
    img.save(path)
        .map_err(|e| anyhow::anyhow!("cannot write {}: {e}", path.display()))
}

/// Depth map as an image (top row = top of the body): near = bright, far/empty = black.
pub fn depth_image(maps: &BodyMaps, side: Side) -> image::RgbImage {
    let n = maps.size;
    image::RgbImage::from_fn(n, n, |x, y| {
        let d = maps.side(side).depth[((n - 1 - y) * n + x) as usize];
        if d >= FAR {
            image::Rgb([0, 0, 0])
        } else {
            let v = 1.0 - d.clamp(0.0, 1.0);
            // a warm colour ramp keeps depth steps visible
            image::Rgb([
                (255.0 * v.sqrt()) as u8,
                (255.0 * v) as u8,
                (255.0 * v * v) as u8,
            ])
        }
    })
}

/// Normal map as an image with the paper's encoding C = 0.5 N + 0.5 (Eq. 2).
pub fn normal_image(maps: &BodyMaps, side: Side) -> image::RgbImage {
    let n = maps.size;
    image::RgbImage::from_fn(n, n, |x, y| {
        let i = ((n - 1 - y) * n + x) as usize;
        if maps.side(side).depth[i] >= FAR {
            return image::Rgb([0, 0, 0]);
        }
        let v = decode_normal(maps.side(side).normal[i]) * 0.5 + 0.5;
        image::Rgb([
            (255.0 * v.x) as u8,
            (255.0 * v.y) as u8,
            (255.0 * v.z) as u8,
        ])
    })
}
