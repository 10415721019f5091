//! Collision response, Eq. (5): the particle goes to the contact point; the tangential velocity
//! is scaled by (1 - C_fric) and the normal velocity reflected by C_res.

use super::detect::{bisect_out, is_inside, segment_outside, Contact, ContactKind};
use super::view::MapView;
use glam::Vec3;

/// The normal Eq. (5) uses for contact `c` of a particle that moved by `motion` (P − P'): a
/// swept or previous-position contact means the particle moved into the body, so a map normal
/// that says it moved out (Vassilev's front/back choice on a body whose box centre is not its
/// middle, or a silhouette pixel) is replaced by the reverse motion; otherwise Eq. (5) would
/// keep the inward velocity step after step while the position is held.
#[inline]
pub fn contact_normal(c: &Contact, motion: Vec3) -> Vec3 {
    if c.kind != ContactKind::NearestZ
        && motion.dot(c.normal) >= 0.0
        && motion.length_squared() > 0.0
    {
        -motion.normalize()
    } else {
        c.normal
    }
}

/// Position response with sliding and Coulomb stick, for the continuous mode. From the contact
/// `c` (on the ε surface), the remaining motion `p - c` splits into a normal part `r_n` (into the
/// body) and a tangential part `r_t`. If `|r_t| <= friction · |r_n|` the particle sticks at `c`
/// (static friction: the tangential push is inside the friction cone); otherwise it keeps
/// `r_t` shortened by `friction · |r_n|` (kinetic friction). Returns the new position and
/// whether it stuck.
///
/// Why: the paper puts the particle at `C_p` itself. A depth map's surface is a staircase of
/// pixels, so a particle resting on a slope re-enters the next stair at `t ≈ 0` every step and
/// can never slide (seams stay open, drapes hang on every stair). If the slid point tests
/// inside, it is moved out along `n` by up to three pixels; if that fails it stays at `c`.
#[inline]
pub fn slide<V: MapView + ?Sized>(
    maps: &V,
    c: Vec3,
    p: Vec3,
    n: Vec3,
    friction: f32,
) -> (Vec3, bool) {
    let rem = p - c;
    let rn = rem.dot(n);
    let tangential = rem - rn * n;
    let t_len = tangential.length();
    let cone = friction * (-rn).max(0.0);
    if t_len <= cone || t_len <= 0.0 {
        return (c, true);
    }
    let q = c + tangential * (1.0 - cone / t_len);
    let px = maps.frame().pixel_m(maps.size());
    if crosses_body(maps, c, q, n, px) {
        return (c, true);
    }
    if !is_inside(maps, q) {
        return (q, false);
    }
    // inside a stair: the smallest push along n that gets out, by bisection over 3 pixels
    let far = q + 3.0 * px * n;
    match bisect_out(maps, q, far, 6) {
        Some(hi) => (q.lerp(far, hi), false),
        None => (c, true),
    }
}

/// True when the slide `c → q` passes through the body: a point more than two pixels along it
/// tests inside and stays inside when pushed two pixels out along `n` (deeper than the pixel
/// staircase a slide is meant to ride over). On a thin part seen edge-on by the map cameras
/// (a plate, a finger) the map normal is that of the edge, and the tangential remainder can
/// point straight through the part: without this check a 20 m/s drop slid through a 2 mm plate.
/// Samples every pixel; a resting contact's slide is sub-pixel and costs nothing.
#[inline]
fn crosses_body<V: MapView + ?Sized>(maps: &V, c: Vec3, q: Vec3, n: Vec3, px: f32) -> bool {
    let len = c.distance(q);
    if len <= 2.0 * px || px <= 0.0 {
        return false;
    }
    // no sample of a slide clear of the surface on one map tests inside (a conservative
    // bound, see `segment_outside`): the answer without the samples
    if segment_outside(maps, c, q) {
        return false;
    }
    let samples = ((len / px).ceil() as usize).min(4096);
    (1..samples).any(|k| {
        let t = k as f32 / samples as f32;
        if t * len <= 2.0 * px {
            return false;
        }
        let m = c.lerp(q, t);
        is_inside(maps, m) && is_inside(maps, m + 2.0 * px * n)
    })
}

/// The response of one particle to contact `c` after moving `prev → *pos`: Eq. (5) on the
/// velocity with [`contact_normal`], the position to the contact point, or (with `slide`, the
/// continuous mode's Coulomb slide) along the surface by [`slide`].
#[inline(always)]
pub fn respond_contact<V: MapView + ?Sized>(
    maps: &V,
    c: &Contact,
    params: &super::ContactParams,
    prev: Vec3,
    pos: &mut Vec3,
    vel: &mut Vec3,
) {
    let normal = contact_normal(c, *pos - prev);
    let (friction, restitution) = (params.friction, params.restitution);
    if params.slides() {
        let (q, stuck) = slide(maps, c.point, *pos, normal, friction);
        *pos = q;
        *vel = if stuck {
            stick(*vel, normal, restitution)
        } else {
            respond(*vel, normal, friction, restitution)
        };
    } else {
        *pos = c.point;
        *vel = respond(*vel, normal, friction, restitution);
    }
}

/// Velocity of a particle that sticks (static friction): no tangential motion, the normal part
/// reflected by `restitution` when it points into the body.
#[inline]
pub fn stick(v: Vec3, normal: Vec3, restitution: f32) -> Vec3 {
    let vn = v.dot(normal);
    if vn < 0.0 {
        -restitution * vn * normal
    } else {
        vn * normal
    }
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
