//! Collision response, Eq. (5): the particle goes to the contact point; the tangential velocity
//! is scaled by (1 - C_fric) and the normal velocity reflected by C_res.

use glam::Vec3;

/// Eq. (5): `V' = (1 - C_fric)(V - V_n) - C_res V_n`, `V_n = (V·N) N`.
/// The normal part is reflected only when the particle moves into the body (`V·N < 0`);
/// a particle already moving away keeps its normal velocity (the paper's formula would turn it
/// back into the body).
#[inline]
pub fn respond(v: Vec3, normal: Vec3, friction: f32, restitution: f32) -> Vec3 {
    let vn_mag = v.dot(normal);
    let vn = vn_mag * normal;
    let vt = v - vn;
    if vn_mag < 0.0 {
        (1.0 - friction) * vt - restitution * vn
    } else {
        (1.0 - friction) * vt + vn
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eq5_hand_computed() {
        // V = (1, -2, 0), N = +y: V_n = (0,-2,0), V_t = (1,0,0)
        let v = respond(Vec3::new(1.0, -2.0, 0.0), Vec3::Y, 0.25, 0.5);
        assert!((v - Vec3::new(0.75, 1.0, 0.0)).length() < 1e-6, "{v}");
        // no friction, no restitution: slides
        let v = respond(Vec3::new(1.0, -2.0, 0.0), Vec3::Y, 0.0, 0.0);
        assert!((v - Vec3::new(1.0, 0.0, 0.0)).length() < 1e-6);
        // full friction stops tangential motion
        let v = respond(Vec3::new(1.0, -2.0, 3.0), Vec3::Y, 1.0, 0.0);
        assert!(v.length() < 1e-6);
        // moving away: normal part kept
        let v = respond(Vec3::new(0.0, 2.0, 0.0), Vec3::Y, 0.5, 0.5);
        assert!((v - Vec3::new(0.0, 2.0, 0.0)).length() < 1e-6);
    }
}
