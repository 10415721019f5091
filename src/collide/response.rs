//! Collision response, Eq. (5): the particle goes to the contact point; the tangential velocity
//! is scaled by (1 - C_fric) and the normal velocity reflected by C_res.

use super::{detect::is_inside, BodyMaps};
use glam::Vec3;

/// Position response with sliding: from the contact `c` (on the ε surface), keep the tangential
/// part of the remaining motion `p - c`, scaled by `1 - friction` like the velocity in Eq. (5).
/// The paper puts the particle at `C_p` itself; on a depth map, whose surface is a staircase of
/// pixels, a particle resting on a slope then re-enters the next stair at `t ≈ 0` every step and
/// can never slide (seams stay open, drapes stick). If the slid point tests inside, it is moved
/// out along `n` by up to three pixels; if that fails the particle stays at `c`.
#[inline]
pub fn slide(maps: &BodyMaps, c: Vec3, p: Vec3, n: Vec3, friction: f32) -> Vec3 {
    let rem = p - c;
    let tangential = rem - rem.dot(n) * n;
    if tangential.length_squared() <= 0.0 || friction >= 1.0 {
        return c;
    }
    let step = maps.frame.pixel_m(maps.size);
    let mut q = c + (1.0 - friction) * tangential;
    for _ in 0..4 {
        if !is_inside(maps, q) {
            return q;
        }
        q += step * n;
    }
    c
}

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
