//! The baked body maps of §2.2–2.3: front/back depth and normal maps plus their camera frame.
//!
//! Both bakers (CPU reference in `bake`, GPU in `gpu::bake`) produce this type; the collision
//! kernel reads it through a map view (`view::MapView`), the packed one derived from it once
//! ([`BodyMaps::packed`]) or these maps themselves. Layout: row-major, row 0 at the **bottom** (image y up),
//! index `y * size + x`. Empty pixels hold depth 1 (the far plane) and a zero normal.
//! Normals are stored octahedron-encoded in two `i16` (4 bytes a pixel, error < 0.05°), which
//! keeps an 8192² map pair near 1 GiB and makes lookups cache-friendly.

use super::frame::{BodyFrame, Side};
use super::view::{PackedCache, PackedMaps};
use glam::{Vec2, Vec3};

/// Depth value of a pixel that the body does not cover (the far plane).
pub const FAR: f32 = 1.0;

/// One camera's depth and normal map.
#[derive(Debug, Clone, PartialEq)]
pub struct SideMaps {
    /// Normalised linear depth per pixel, 0 at the camera, [`FAR`] where empty.
    pub depth: Vec<f32>,
    /// Octahedron-encoded unit world-space normal per pixel ([`encode_normal`]); `[0, 0]` = none.
    pub normal: Vec<[i16; 2]>,
}

/// Front and back maps of one body at one size, with the frame that produced them.
#[derive(Debug, Clone, PartialEq)]
pub struct BodyMaps {
    /// Map side in pixels.
    pub size: u32,
    /// Camera placement and Eq. (3) transforms.
    pub frame: BodyFrame,
    /// Offset ε the body was baked with, metres.
    pub epsilon_m: f32,
    /// Front camera maps.
    pub front: SideMaps,
    /// Back camera maps (mirrored in x, see [`BodyFrame::to_side_image`]).
    pub back: SideMaps,
    /// The packed view, built on first use ([`Self::packed`]).
    packed: PackedCache,
}

impl SideMaps {
    /// Empty maps of `size × size` pixels (depth far, no normal).
    pub fn empty(size: u32) -> SideMaps {
        let n = (size as usize) * (size as usize);
        SideMaps {
            depth: vec![FAR; n],
            normal: vec![[0, 0]; n],
        }
    }
}

impl BodyMaps {
    /// Empty maps for `frame` at `size` pixels.
    pub fn empty(frame: BodyFrame, size: u32, epsilon_m: f32) -> BodyMaps {
        BodyMaps {
            size,
            frame,
            epsilon_m,
            front: SideMaps::empty(size),
            back: SideMaps::empty(size),
            packed: PackedCache::default(),
        }
    }

    /// The maps of one side.
    #[inline]
    pub fn side(&self, side: Side) -> &SideMaps {
        match side {
            Side::Front => &self.front,
            Side::Back => &self.back,
        }
    }

    /// Mutable maps of one side (drops the packed view, which no longer matches).
    pub fn side_mut(&mut self, side: Side) -> &mut SideMaps {
        self.packed.clear();
        match side {
            Side::Front => &mut self.front,
            Side::Back => &mut self.back,
        }
    }

    /// Pixel index of image point `(x, y)` (pixels), or None outside the map.
    #[inline]
    pub fn pixel_index(&self, x: f32, y: f32) -> Option<usize> {
        let n = self.size as f32;
        if x >= 0.0 && y >= 0.0 && x < n && y < n {
            Some(y as usize * self.size as usize + x as usize)
        } else {
            None
        }
    }

    /// Depth at integer pixel `(x, y)`; FAR outside the map.
    #[inline]
    pub fn depth_at(&self, side: Side, x: i32, y: i32) -> f32 {
        let s = self.size as i32;
        if x < 0 || y < 0 || x >= s || y >= s {
            return FAR;
        }
        self.side(side).depth[(y * s + x) as usize]
    }

    /// Decoded unit normal at integer pixel `(x, y)`, or None where the map is empty.
    #[inline]
    pub fn normal_at(&self, side: Side, x: i32, y: i32) -> Option<Vec3> {
        let s = self.size as i32;
        if x < 0 || y < 0 || x >= s || y >= s {
            return None;
        }
        let e = self.side(side).normal[(y * s + x) as usize];
        if e == [0, 0] && self.side(side).depth[(y * s + x) as usize] >= FAR {
            None
        } else {
            Some(decode_normal(e))
        }
    }

    /// Fraction of pixels covered by the body on the front map (for stats and tests).
    pub fn coverage(&self, side: Side) -> f32 {
        let d = &self.side(side).depth;
        d.iter().filter(|&&z| z < FAR).count() as f32 / d.len().max(1) as f32
    }

    /// The packed view the collision pass reads ([`PackedMaps`]), built on the first call for
    /// these maps (once per bake); None for maps larger than [`super::view::PACKED_MAX_SIZE`].
    /// The maps must not be written through their public fields after this (write through
    /// [`Self::side_mut`], which drops the view).
    pub fn packed(&self) -> Option<&PackedMaps> {
        self.packed.get(self)
    }

    /// Bytes used by the four maps.
    pub fn bytes(&self) -> usize {
        2 * (self.front.depth.len() * 4 + self.front.normal.len() * 4)
    }
}

/// Octahedral encoding of a unit vector into two snorm16 values.
pub fn encode_normal(n: Vec3) -> [i16; 2] {
    let n = n.normalize_or(Vec3::Z);
    let l1 = n.x.abs() + n.y.abs() + n.z.abs();
    let mut p = Vec2::new(n.x, n.y) / l1;
    if n.z < 0.0 {
        let sx = if p.x >= 0.0 { 1.0 } else { -1.0 };
        let sy = if p.y >= 0.0 { 1.0 } else { -1.0 };
        p = Vec2::new((1.0 - p.y.abs()) * sx, (1.0 - p.x.abs()) * sy);
    }
    let q = |v: f32| (v.clamp(-1.0, 1.0) * 32767.0).round() as i16;
    let e = [q(p.x), q(p.y)];
    // [0, 0] is reserved for "no normal": nudge the (only) vector that encodes to it, +Z.
    if e == [0, 0] {
        [0, 1]
    } else {
        e
    }
}

/// Inverse of [`encode_normal`].
#[inline]
pub fn decode_normal(e: [i16; 2]) -> Vec3 {
    let p = Vec2::new(e[0] as f32 / 32767.0, e[1] as f32 / 32767.0);
    let z = 1.0 - p.x.abs() - p.y.abs();
    let mut v = Vec3::new(p.x, p.y, z);
    if z < 0.0 {
        let sx = if p.x >= 0.0 { 1.0 } else { -1.0 };
        let sy = if p.y >= 0.0 { 1.0 } else { -1.0 };
        v.x = (1.0 - p.y.abs()) * sx;
        v.y = (1.0 - p.x.abs()) * sy;
    }
    v.normalize()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn octahedral_normals_round_trip_within_five_hundredths_of_a_degree() {
        let mut worst = 0.0f32;
        for i in 0..2000 {
            let a = i as f32 * 0.618_034 * std::f32::consts::TAU;
            let z = 1.0 - 2.0 * (i as f32 + 0.5) / 2000.0;
            let r = (1.0 - z * z).sqrt();
            let n = Vec3::new(r * a.cos(), r * a.sin(), z);
            let d = decode_normal(encode_normal(n));
            worst = worst.max(n.dot(d).clamp(-1.0, 1.0).acos().to_degrees());
        }
        assert!(worst < 0.05, "worst {worst} deg");
        for n in [Vec3::X, -Vec3::X, Vec3::Y, -Vec3::Y, Vec3::Z, -Vec3::Z] {
            assert!((decode_normal(encode_normal(n)) - n).length() < 1e-3);
        }
    }
}
