//! 3D placement of panels and fitting of the placed garment to an avatar.
//!
//! A panel point `(x, y)` goes to `R * (x, y, 0) + translation` in pattern units, with
//! `R = Rz(rz) * Ry(ry) * Rx(rx)` from the panel's Euler angles in degrees (SCHEMA.md), then to
//! metres by `1 / units_in_meter`. The result is in the frame of the reference body the patterns
//! were made for: 1.72 m tall, feet at y = 0, facing +Z. Older GPG patterns are placed around the
//! SMPL template with the pelvis near the origin instead; they are recognised by their geometry
//! (the garment reaches well below y = 0) and lifted by [`GPG_PELVIS_HEIGHT_M`].
//! [`fit_to_body`] then scales about the floor by the avatar's height and moves the garment onto
//! the avatar's floor, left-right centre and back.

use crate::mesh::Aabb;
use glam::{DMat3, DVec3, Vec3};

/// Height of the reference body the GarmentCode patterns were made for, metres.
pub const REFERENCE_HEIGHT_M: f64 = 1.72;

/// Left-right (x) centre of the reference body, metres.
pub const REFERENCE_CENTER_X_M: f64 = 0.0;

/// Backmost z of the reference body (the buttocks/shoulder blades), metres. Measured on the
/// MakeHuman male (-0.0999 m at 1.730 m tall), scaled to 1.72 m. The z centre of an avatar's
/// box is not used: hands held forward in an A-pose move it by 10+ cm.
pub const REFERENCE_BACK_Z_M: f64 = -0.0994;

/// How far the GPG / SMPL-template frame (pelvis near the origin) sits below the reference
/// frame (feet at y = 0), metres. Found by matching the neck and waist heights of the GPG tee
/// and 4-panel skirt with the GarmentCode t-shirt and skirt (1.12 m and 1.11 m).
pub const GPG_PELVIS_HEIGHT_M: f64 = 1.11;

/// A placed garment reaching lower than this (metres) is taken to be in the pelvis-origin frame.
pub const PELVIS_FRAME_MIN_Y_M: f64 = -0.15;

/// Rotation matrix `Rz * Ry * Rx` from Euler angles in degrees `[rx, ry, rz]`.
pub fn rotation_matrix(rotation_deg: DVec3) -> DMat3 {
    let r = rotation_deg * (std::f64::consts::PI / 180.0);
    DMat3::from_rotation_z(r.z) * DMat3::from_rotation_y(r.y) * DMat3::from_rotation_x(r.x)
}

/// Places a 2D panel point (pattern units) in 3D, pattern units.
pub fn place_point(p: glam::DVec2, rotation: &DMat3, translation: DVec3) -> DVec3 {
    *rotation * DVec3::new(p.x, p.y, 0.0) + translation
}

/// Moves garment points from pattern units in the pattern's own frame to metres on the avatar
/// whose bounding box (metres) is `body_aabb`.
///
/// 1. Units: divides by `units_in_meter`.
/// 2. Frame: if the garment reaches below [`PELVIS_FRAME_MIN_Y_M`] it is a GPG pattern around
///    a pelvis-origin body and is lifted by [`GPG_PELVIS_HEIGHT_M`].
/// 3. Fit: scales by `body height / 1.72 m` about the reference floor point
///    (`x = 0, y = 0, z = REFERENCE_BACK_Z_M`), then moves that point to the avatar's
///    `(centre x, min y, min z)`.
///
/// An invalid box (empty, NaN, zero height) skips step 3.
pub fn fit_to_body(
    points_pattern_units: &[DVec3],
    units_in_meter: f64,
    body_aabb: &Aabb,
) -> Vec<Vec3> {
    let to_m = if units_in_meter.is_finite() && units_in_meter > 0.0 {
        1.0 / units_in_meter
    } else {
        0.01
    };
    let mut pts: Vec<DVec3> = points_pattern_units.iter().map(|p| *p * to_m).collect();
    let min_y = pts.iter().map(|p| p.y).fold(f64::INFINITY, f64::min);
    if min_y < PELVIS_FRAME_MIN_Y_M {
        for p in &mut pts {
            p.y += GPG_PELVIS_HEIGHT_M;
        }
    }
    let height = (body_aabb.max.y - body_aabb.min.y) as f64;
    if body_aabb.is_valid() && height > 1e-6 {
        let s = height / REFERENCE_HEIGHT_M;
        let from = DVec3::new(REFERENCE_CENTER_X_M, 0.0, REFERENCE_BACK_Z_M);
        let c = body_aabb.center();
        let to = DVec3::new(c.x as f64, body_aabb.min.y as f64, body_aabb.min.z as f64);
        for p in &mut pts {
            *p = to + (*p - from) * s;
        }
    }
    pts.into_iter().map(|p| p.as_vec3()).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rotation_order_is_z_y_x() {
        let r = rotation_matrix(DVec3::new(90.0, 0.0, 90.0));
        // Rx(90) takes +y to +z; Rz(90) leaves +z alone.
        let v = r * DVec3::Y;
        assert!((v - DVec3::Z).length() < 1e-12, "{v}");
        // Rx(90) leaves +x; Rz(90) takes +x to +y.
        let w = r * DVec3::X;
        assert!((w - DVec3::Y).length() < 1e-12, "{w}");
    }

    #[test]
    fn fit_scales_about_the_floor() {
        let body = Aabb {
            min: Vec3::new(-0.5, 0.0, REFERENCE_BACK_Z_M as f32),
            max: Vec3::new(0.5, 1.72, 0.3),
        };
        let p = fit_to_body(&[DVec3::new(10.0, 100.0, 20.0)], 100.0, &body);
        assert!((p[0] - Vec3::new(0.1, 1.0, 0.2)).length() < 1e-6);
        let tall = Aabb {
            min: Vec3::new(0.9, 0.5, REFERENCE_BACK_Z_M as f32),
            max: Vec3::new(1.1, 0.5 + 1.72 * 2.0, 0.3),
        };
        let q = fit_to_body(&[DVec3::new(0.0, 100.0, 0.0)], 100.0, &tall);
        assert!((q[0].y - 2.5).abs() < 1e-5 && (q[0].x - 1.0).abs() < 1e-6);
    }
}
