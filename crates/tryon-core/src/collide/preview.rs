//! Pictures of the body maps for people: depth colour-mapped over its covered range, normals with
//! the paper's encoding C = 0.5 N + 0.5 (Eq. 2). Shared by `tryon bake` and the viewer's debug
//! panel so both show the same thing.

use super::frame::Side;
use super::maps::{decode_normal, BodyMaps, FAR};

/// Which picture of a map.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MapPicture {
    /// Depth, near = warm, far = dark violet, empty = dark grey.
    Depth,
    /// Normals as 0.5 n + 0.5, empty = dark grey.
    Normal,
}

/// Colour of an empty pixel.
pub const EMPTY_RGB: [u8; 3] = [28, 28, 28];

/// Turbo-like ramp for depth `z` normalised over `[lo, hi]` (near = warm).
pub fn depth_rgb(z: f32, lo: f32, hi: f32) -> [u8; 3] {
    if z >= FAR {
        return EMPTY_RGB;
    }
    let t = ((z - lo) / (hi - lo).max(1e-6)).clamp(0.0, 1.0);
    let stops: [(f32, [u8; 3]); 4] = [
        (0.0, [250, 230, 80]),
        (0.35, [240, 120, 40]),
        (0.7, [170, 40, 90]),
        (1.0, [40, 20, 110]),
    ];
    for w in stops.windows(2) {
        let ((t0, c0), (t1, c1)) = (w[0], w[1]);
        if t <= t1 {
            let f = (t - t0) / (t1 - t0);
            let mix = |a: u8, b: u8| (a as f32 + f * (b as f32 - a as f32)) as u8;
            return [mix(c0[0], c1[0]), mix(c0[1], c1[1]), mix(c0[2], c1[2])];
        }
    }
    stops[3].1
}

/// One map as RGB pixels, row 0 at the **top** (as images are stored), downsampled (nearest) so
/// its side is at most `max_side`. Returns the side and the pixels.
pub fn map_rgb(
    maps: &BodyMaps,
    side: Side,
    what: MapPicture,
    max_side: u32,
) -> (u32, Vec<[u8; 3]>) {
    let n = maps.size as usize;
    let stride = n.div_ceil(max_side.max(1) as usize).max(1);
    let m = n / stride;
    let s = maps.side(side);
    let (mut lo, mut hi) = (1.0f32, 0.0f32);
    for &z in s.depth.iter().filter(|&&z| z < FAR) {
        lo = lo.min(z);
        hi = hi.max(z);
    }
    let mut px = Vec::with_capacity(m * m);
    for row in 0..m {
        let y = n - 1 - row * stride; // top of the image = top of the map
        for col in 0..m {
            let i = y * n + col * stride;
            let z = s.depth[i];
            px.push(match what {
                MapPicture::Depth => depth_rgb(z, lo, hi),
                MapPicture::Normal if z >= FAR => EMPTY_RGB,
                MapPicture::Normal => {
                    let v = decode_normal(s.normal[i]) * 0.5 + 0.5;
                    let c = |f: f32| (f.clamp(0.0, 1.0) * 255.0) as u8;
                    [c(v.x), c(v.y), c(v.z)]
                }
            });
        }
    }
    (m as u32, px)
}
