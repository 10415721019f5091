//! The two orthographic cameras of §2.1 and the world <-> image-space transforms of Eq. (3).
//!
//! Conventions, shared by the CPU baker, the GPU baker and the lookup:
//! - image x runs left to right, image y runs **bottom to top** (row 0 of a map is the bottom);
//! - pixel `i` covers the continuous interval `[i, i + 1)`; its centre is `i + 0.5`; a point at
//!   image coordinate `x` reads pixel `floor(x)`;
//! - depth is linear and normalised over the near..far range: 0 at the camera, 1 at the far plane.

use crate::mesh::Aabb;
use glam::{Vec2, Vec3};
use serde::{Deserialize, Serialize};

/// Which of the two cameras (and maps) a quantity belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Side {
    /// Camera at `C + (0, 0, W/2)` looking along -Z (sees the body's front, +Z face).
    Front,
    /// Camera at `C - (0, 0, W/2)` looking along +Z, mirrored in x.
    Back,
}

impl Side {
    /// Both sides, front first.
    pub const BOTH: [Side; 2] = [Side::Front, Side::Back];

    /// The opposite camera.
    #[inline(always)]
    pub fn other(self) -> Side {
        match self {
            Side::Front => Side::Back,
            Side::Back => Side::Front,
        }
    }

    /// The side whose camera is nearer world point `p` (front for `p.z` at or in front of the
    /// box centre): the one more likely to find `p` outside, so Eq. (4) tests it first.
    #[inline(always)]
    pub fn nearer(frame: &BodyFrame, p: Vec3) -> Side {
        if p.z >= frame.center.z {
            Side::Front
        } else {
            Side::Back
        }
    }
}

/// Camera placement derived from the (ε-offset) body's bounding box, §2.1.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BodyFrame {
    /// Box centre `C`, metres.
    pub center: Vec3,
    /// Box extent `(L, H, W)`: x (left-right), y (height), z (front-back), metres.
    pub size: Vec3,
    /// Side of the square projection window, `φ = max(L, H)`, metres.
    pub phi: f32,
}

/// A point expressed in both image spaces (Eq. 3): x, y in pixels, z in normalised depth.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImagePoint {
    /// `(X_front, Y_front, Z_front)`.
    pub front: Vec3,
    /// `(X_back, Y_back, Z_back)`.
    pub back: Vec3,
}

impl ImagePoint {
    /// The coordinates for one side.
    pub fn side(&self, side: Side) -> Vec3 {
        match side {
            Side::Front => self.front,
            Side::Back => self.back,
        }
    }
}

impl BodyFrame {
    /// Frame for a body whose ε-offset surface has bounding box `offset_box`.
    /// A zero extent (a flat body) is widened to 1 mm so every transform stays finite.
    pub fn from_box(offset_box: &Aabb) -> BodyFrame {
        let size = offset_box.size().max(Vec3::splat(1e-3));
        BodyFrame {
            center: offset_box.center(),
            size,
            phi: size.x.max(size.y),
        }
    }

    /// The body box `[C - size/2, C + size/2]`.
    pub fn aabb(&self) -> Aabb {
        Aabb {
            min: self.center - 0.5 * self.size,
            max: self.center + 0.5 * self.size,
        }
    }

    /// Width `W` of the box (the camera's near..far range), metres.
    pub fn depth_range_m(&self) -> f32 {
        self.size.z
    }

    /// Size in metres of one map pixel at `map_size`.
    pub fn pixel_m(&self, map_size: u32) -> f32 {
        self.phi / map_size as f32
    }

    /// Eq. (3): world point to both image spaces at `map_size` pixels.
    /// Box space `Q = P - Θ`, `Θ = (C_x, C_y - H/2, C_z - W/2)`; the y line uses the window
    /// centred on `C` (`(Y_b - H/2 + φ/2) / φ`), which equals the paper's `Y_b / φ` when `φ = H`.
    #[inline]
    pub fn to_image(&self, p: Vec3, map_size: u32) -> ImagePoint {
        ImagePoint {
            front: self.to_side_image(p, Side::Front, map_size),
            back: self.to_side_image(p, Side::Back, map_size),
        }
    }

    /// One side of [`Self::to_image`].
    #[inline]
    pub fn to_side_image(&self, p: Vec3, side: Side, map_size: u32) -> Vec3 {
        let n = map_size as f32;
        let q = p - self.center; // = box-space Q minus (0, H/2, W/2)
        let y = (q.y + 0.5 * self.phi) / self.phi * n; // (Y_b - H/2 + φ/2) / φ · mapsize
        let w = self.size.z;
        let z_b = q.z + 0.5 * w;
        match side {
            Side::Front => Vec3::new((q.x + 0.5 * self.phi) / self.phi * n, y, (w - z_b) / w),
            Side::Back => Vec3::new((0.5 * self.phi - q.x) / self.phi * n, y, z_b / w),
        }
    }

    /// Inverse of [`Self::to_side_image`]: image point (pixels, normalised depth) to world.
    #[inline]
    pub fn from_side_image(&self, i: Vec3, side: Side, map_size: u32) -> Vec3 {
        let n = map_size as f32;
        let w = self.size.z;
        let y = i.y / n * self.phi - 0.5 * self.phi;
        let (x, z_b) = match side {
            Side::Front => (i.x / n * self.phi - 0.5 * self.phi, w - i.z * w),
            Side::Back => (0.5 * self.phi - i.x / n * self.phi, i.z * w),
        };
        self.center + Vec3::new(x, y, z_b - 0.5 * w)
    }

    /// World x,y of the centre of pixel `(px, py)` on `side` (for bakers).
    pub fn pixel_center_world_xy(&self, px: u32, py: u32, side: Side, map_size: u32) -> Vec2 {
        let w = self.from_side_image(
            Vec3::new(px as f32 + 0.5, py as f32 + 0.5, 0.0),
            side,
            map_size,
        );
        Vec2::new(w.x, w.y)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame() -> BodyFrame {
        BodyFrame::from_box(&Aabb {
            min: Vec3::new(-0.3, 0.0, -0.15),
            max: Vec3::new(0.3, 1.8, 0.15),
        })
    }

    #[test]
    fn eq3_matches_the_paper_for_a_standing_body() {
        let f = frame();
        assert!((f.phi - 1.8).abs() < 1e-6);
        let n = 1000;
        // P at the front-top-left corner of the box
        let p = Vec3::new(-0.3, 1.8, 0.15);
        let i = f.to_image(p, n);
        // X_b = -0.3, Y_b = 1.8, Z_b = 0.3 = W
        assert!((i.front.x - (-0.3 + 0.9) / 1.8 * 1000.0).abs() < 1e-3);
        assert!((i.front.y - 1.8 / 1.8 * 1000.0).abs() < 1e-3);
        assert!(
            i.front.z.abs() < 1e-6,
            "front surface of the box is depth 0"
        );
        assert!((i.back.z - 1.0).abs() < 1e-6);
        assert!((i.back.x - (0.9 + 0.3) / 1.8 * 1000.0).abs() < 1e-3);
    }

    #[test]
    fn image_transform_round_trips() {
        let f = frame();
        let p = Vec3::new(0.1234, 0.777, -0.05);
        for side in [Side::Front, Side::Back] {
            let i = f.to_side_image(p, side, 512);
            assert_eq!(i, f.to_image(p, 512).side(side));
            let q = f.from_side_image(i, side, 512);
            assert!((p - q).length() < 1e-5, "{side:?}: {p} -> {i} -> {q}");
        }
    }
}
