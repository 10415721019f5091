//! The optimised per-particle collision kernel behind [`super::collide_particles`]: the same
//! arithmetic as `detect` + `response` (bit-identical results, checked against
//! [`super::reference`]), restructured for speed.
//!
//! What differs from the straightforward code, none of it changing a single result bit:
//! - `floor` is done with integer conversion (the default x86-64 target has no SSE4.1 `roundss`,
//!   so `f32::floor` is a libm call) giving exactly `f32::floor`'s value;
//! - map reads go through [`Lookup`], which keeps plain slices and reads the bilinear 2×2 cell
//!   with two row slices instead of four bounds-checked `depth_at` calls;
//! - the inside test (Eq. 4) tests first the side whose camera is nearer the particle (the side
//!   that rejects particles resting on the front or the back), and stops at the first side that
//!   says outside (`&&` of two pure tests, so the order does not change the answer);
//! - both image points of a particle share one transform, and the per-side inside tests of `P`
//!   and `P'` are computed once and reused by the walk instead of being re-read;
//! - the AABB test is done once (the reference repeats it inside `is_inside`).

use super::detect::{
    clip_to_window, Candidate, Contact, ContactKind, BACKOFF_M, BISECTIONS, MAX_CANDIDATES,
    REFINE_STEPS,
};
use super::frame::{BodyFrame, Side};
use super::maps::{decode_normal, BodyMaps, FAR};
use super::response;
use crate::mesh::Aabb;
use crate::params::CollisionMode;
use glam::Vec3;

/// `x.floor() as i32`, exactly (saturating, NaN → 0), without a libm call.
#[inline(always)]
pub(crate) fn floor_i32(x: f32) -> i32 {
    let t = x as i32;
    if (t as f32) > x {
        t.saturating_sub(1)
    } else {
        t
    }
}

/// `x.floor()` for the equality tests of the walk: equal to `f32::floor` except that it may
/// return `+0.0` where floor returns `-0.0` (equal under `==`).
#[inline(always)]
fn floor_f(x: f32) -> f32 {
    if x.abs() < 8_388_608.0 {
        let t = (x as i32) as f32;
        if t > x {
            t - 1.0
        } else {
            t
        }
    } else {
        x
    }
}

/// Read-only view of the maps for the kernel, with the frame's constants.
pub(crate) struct Lookup<'a> {
    depth: [&'a [f32]; 2],
    normal: [&'a [[i16; 2]]; 2],
    size: i32,
    n: f32,
    frame: BodyFrame,
    bbox: Aabb,
    /// Shortest step that may pass through a thin part (`detect::may_pass_through`), metres.
    pass_len_m: f32,
}

const SIDES: [Side; 2] = [Side::Front, Side::Back];

impl<'a> Lookup<'a> {
    /// The kernel's view of `maps`.
    pub(crate) fn new(maps: &'a BodyMaps) -> Lookup<'a> {
        Lookup {
            depth: [&maps.front.depth, &maps.back.depth],
            normal: [&maps.front.normal, &maps.back.normal],
            size: maps.size as i32,
            n: maps.size as f32,
            frame: maps.frame,
            bbox: maps.frame.aabb(),
            pass_len_m: (2.0 * maps.epsilon_m).max(maps.frame.pixel_m(maps.size)),
        }
    }

    /// The body box (particles outside it are outside the body).
    #[inline(always)]
    pub(crate) fn in_box(&self, p: Vec3) -> bool {
        let (a, b) = (self.bbox.min, self.bbox.max);
        p.x >= a.x && p.y >= a.y && p.z >= a.z && p.x <= b.x && p.y <= b.y && p.z <= b.z
    }

    /// `BodyFrame::to_side_image` for both sides at once (the same operations).
    #[inline(always)]
    fn images(&self, p: Vec3) -> [Vec3; 2] {
        let f = &self.frame;
        let n = self.n;
        let q = p - f.center;
        let y = (q.y + 0.5 * f.phi) / f.phi * n;
        let w = f.size.z;
        let z_b = q.z + 0.5 * w;
        [
            Vec3::new((q.x + 0.5 * f.phi) / f.phi * n, y, (w - z_b) / w),
            Vec3::new((0.5 * f.phi - q.x) / f.phi * n, y, z_b / w),
        ]
    }

    /// `BodyFrame::to_side_image` for one side.
    #[inline(always)]
    fn image(&self, p: Vec3, side: usize) -> Vec3 {
        let f = &self.frame;
        let n = self.n;
        let q = p - f.center;
        let y = (q.y + 0.5 * f.phi) / f.phi * n;
        let w = f.size.z;
        let z_b = q.z + 0.5 * w;
        if side == 0 {
            Vec3::new((q.x + 0.5 * f.phi) / f.phi * n, y, (w - z_b) / w)
        } else {
            Vec3::new((0.5 * f.phi - q.x) / f.phi * n, y, z_b / w)
        }
    }

    /// `BodyMaps::depth_at`.
    #[inline(always)]
    fn depth_at(&self, side: usize, x: i32, y: i32) -> f32 {
        let s = self.size;
        if x < 0 || y < 0 || x >= s || y >= s {
            return FAR;
        }
        self.depth[side][(y * s + x) as usize]
    }

    /// `BodyMaps::surface_depth_in`, the general case (any pixel, any point).
    #[inline(never)]
    fn surface_in_slow(&self, side: usize, ix: i32, iy: i32, x: f32, y: f32) -> f32 {
        let own = self.depth_at(side, ix, iy);
        if own >= FAR {
            return FAR;
        }
        let (u, v) = (x - 0.5, y - 0.5);
        let (x0, y0) = (floor_i32(u), floor_i32(v));
        let (fx, fy) = (u - x0 as f32, v - y0 as f32);
        let d00 = self.depth_at(side, x0, y0);
        let d10 = self.depth_at(side, x0 + 1, y0);
        let d01 = self.depth_at(side, x0, y0 + 1);
        let d11 = self.depth_at(side, x0 + 1, y0 + 1);
        if d00 >= FAR || d10 >= FAR || d01 >= FAR || d11 >= FAR {
            return own;
        }
        let a = d00 + (d10 - d00) * fx;
        let b = d01 + (d11 - d01) * fx;
        a + (b - a) * fy
    }

    /// `BodyMaps::surface_depth_in`. In the common case (the bilinear cell inside the map and
    /// pixel `(ix, iy)` one of its four corners) the pixel's own depth is one of the four cell
    /// depths: two row reads, then selects instead of branches, so that the CPU can run ahead
    /// to the next particle's reads.
    #[inline(always)]
    fn surface_in(&self, side: usize, ix: i32, iy: i32, x: f32, y: f32) -> f32 {
        let (u, v) = (x - 0.5, y - 0.5);
        let (x0, y0) = (floor_i32(u), floor_i32(v));
        let s = self.size;
        let (ox, oy) = (ix.wrapping_sub(x0) as u32, iy.wrapping_sub(y0) as u32);
        if !(x0 >= 0 && y0 >= 0 && x0 < s - 1 && y0 < s - 1 && ox <= 1 && oy <= 1) {
            return self.surface_in_slow(side, ix, iy, x, y);
        }
        let (fx, fy) = (u - x0 as f32, v - y0 as f32);
        let i = (y0 * s + x0) as usize;
        let d = self.depth[side];
        let r0 = &d[i..i + 2];
        let r1 = &d[i + s as usize..i + s as usize + 2];
        let (d00, d10, d01, d11) = (r0[0], r0[1], r1[0], r1[1]);
        let row = if oy == 0 { (d00, d10) } else { (d01, d11) };
        let own = if ox == 0 { row.0 } else { row.1 };
        let a = d00 + (d10 - d00) * fx;
        let b = d01 + (d11 - d01) * fx;
        let bilinear = a + (b - a) * fy;
        let hole = (d00 >= FAR) | (d10 >= FAR) | (d01 >= FAR) | (d11 >= FAR);
        let lit = if hole { own } else { bilinear };
        if own >= FAR {
            FAR
        } else {
            lit
        }
    }

    /// `BodyMaps::surface_depth`.
    #[inline(always)]
    fn surface(&self, side: usize, x: f32, y: f32) -> f32 {
        self.surface_in(side, floor_i32(x), floor_i32(y), x, y)
    }

    /// `detect::inside_side`.
    #[inline(always)]
    fn inside_side(&self, side: usize, i: Vec3) -> bool {
        let d = self.surface(side, i.x, i.y);
        d < FAR && i.z >= d
    }

    /// `detect::penetration`.
    #[inline(always)]
    fn penetration(&self, side: usize, i: Vec3) -> Option<(f32, f32)> {
        let d = self.surface(side, i.x, i.y);
        (d < FAR && i.z >= d).then_some((i.z - d, d))
    }

    /// The side to test first for world point `p`: the one whose camera is nearer.
    #[inline(always)]
    fn first_side(&self, p: Vec3) -> usize {
        if p.z >= self.frame.center.z {
            0
        } else {
            1
        }
    }

    /// `detect::is_inside` (Eq. 4).
    #[inline(always)]
    pub(crate) fn is_inside(&self, p: Vec3) -> bool {
        if !self.in_box(p) {
            return false;
        }
        let a = self.first_side(p);
        self.inside_side(a, self.image(p, a)) && self.inside_side(1 - a, self.image(p, 1 - a))
    }

    /// `BodyMaps::normal_at` with the fallback of `detect::normal_or`.
    #[inline(always)]
    fn normal_or(&self, side: usize, x: i32, y: i32, fallback: Vec3) -> Vec3 {
        let s = self.size;
        if x < 0 || y < 0 || x >= s || y >= s {
            return fallback;
        }
        let i = (y * s + x) as usize;
        let e = self.normal[side][i];
        if e == [0, 0] && self.depth[side][i] >= FAR {
            fallback
        } else {
            decode_normal(e)
        }
    }

    /// `detect::walk_side`, with `inside_a` the (lazily computed) inside test of `a`.
    fn walk_side(
        &self,
        side: usize,
        a: Vec3,
        b: Vec3,
        inside_a: &mut Option<bool>,
        out: &mut [Candidate; MAX_CANDIDATES],
    ) -> usize {
        let n = self.n;
        let (a2, b2) = (a.truncate(), b.truncate());
        let Some((t0, t1)) = clip_to_window(a2, b2, n) else {
            return 0;
        };
        let d = b2 - a2;
        let z_at = |t: f32| a.z + (b.z - a.z) * t;
        let mut prev_inside =
            t0 == 0.0 && *inside_a.get_or_insert_with(|| self.inside_side(side, a));
        let start = a2 + d * t0;
        let mut ix = floor_i32(start.x).min(self.size - 1);
        let mut iy = floor_i32(start.y).min(self.size - 1);
        let step_x = if d.x > 0.0 { 1 } else { -1 };
        let step_y = if d.y > 0.0 { 1 } else { -1 };
        let inv = |v: f32| {
            if v != 0.0 {
                1.0 / v.abs()
            } else {
                f32::INFINITY
            }
        };
        let (tdx, tdy) = (inv(d.x), inv(d.y));
        let next_border = |i: i32, step: i32, a: f32, dv: f32| {
            if dv == 0.0 {
                f32::INFINITY
            } else {
                let border = if step > 0 { (i + 1) as f32 } else { i as f32 };
                (border - a) / dv
            }
        };
        let mut tmx = next_border(ix, step_x, a2.x, d.x);
        let mut tmy = next_border(iy, step_y, a2.y, d.y);
        let mut t_enter = t0;
        let mut count = 0;
        let max_cells = (d.x.abs() + d.y.abs()) as usize + 4;
        for _ in 0..max_cells {
            let t_exit = tmx.min(tmy).min(t1);
            if self.depth_at(side, ix, iy) < FAR {
                let f = |t: f32| {
                    let q = a2 + d * t;
                    z_at(t) - self.surface_in(side, ix, iy, q.x, q.y)
                };
                let f0 = f(t_enter);
                let f1 = f(t_exit);
                let crossing = if !prev_inside && f0 >= 0.0 {
                    Some(t_enter)
                } else if f0 < 0.0 && f1 >= 0.0 {
                    let (mut lo, mut hi, mut flo, mut fhi) = (t_enter, t_exit, f0, f1);
                    for _ in 0..REFINE_STEPS {
                        let t = lo + (-flo / (fhi - flo)) * (hi - lo);
                        if !(t > lo && t < hi) {
                            break;
                        }
                        let ft = f(t);
                        if ft >= 0.0 {
                            hi = t;
                            fhi = ft;
                        } else {
                            lo = t;
                            flo = ft;
                        }
                    }
                    Some(hi)
                } else {
                    None
                };
                if let Some(t) = crossing {
                    if count < MAX_CANDIDATES {
                        out[count] = Candidate { t, px: ix, py: iy };
                        count += 1;
                    }
                }
                prev_inside = f1 >= 0.0;
            } else {
                prev_inside = false;
            }
            if t_exit >= t1 {
                break;
            }
            if tmx < tmy {
                ix += step_x;
                tmx += tdx;
            } else {
                iy += step_y;
                tmy += tdy;
            }
            t_enter = t_exit;
        }
        count
    }

    /// `detect::nearest_z`, given the image points of `p`.
    fn nearest_z(&self, p: Vec3, img: [Vec3; 2], motion: Vec3) -> Contact {
        let f = &self.frame;
        let [fi, bi] = img;
        let pf = self.penetration(0, fi);
        let pb = self.penetration(1, bi);
        let (side, i, surface) = match (pf, pb) {
            (Some((a, da)), Some((b, db))) => {
                if a <= b {
                    (0, fi, da)
                } else {
                    (1, bi, db)
                }
            }
            (Some((_, da)), None) => (0, fi, da),
            (None, Some((_, db))) => (1, bi, db),
            (None, None) => (0, fi, fi.z),
        };
        let fallback = if side == 0 { Vec3::Z } else { -Vec3::Z };
        let fallback = if motion.length_squared() > 0.0 {
            -motion.normalize()
        } else {
            fallback
        };
        let normal = self.normal_or(side, floor_i32(i.x), floor_i32(i.y), fallback);
        let dz = (i.z - surface).max(0.0) * f.depth_range_m();
        let far = p + normal * (dz + BACKOFF_M);
        if dz > 0.0 && !self.is_inside(far) {
            let (mut lo, mut hi) = (0.0f32, 1.0f32);
            for _ in 0..BISECTIONS {
                let mid = 0.5 * (lo + hi);
                if self.is_inside(p.lerp(far, mid)) {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            let point = p.lerp(far, hi) + normal * BACKOFF_M;
            if !self.is_inside(point) {
                return Contact {
                    point,
                    normal,
                    side: SIDES[side],
                    t: 1.0,
                    kind: ContactKind::NearestZ,
                };
            }
        }
        let back_off = BACKOFF_M / f.depth_range_m();
        let point = f.from_side_image(
            Vec3::new(i.x, i.y, (surface - back_off).max(0.0)),
            SIDES[side],
            self.size as u32,
        );
        Contact {
            point,
            normal,
            side: SIDES[side],
            t: 1.0,
            kind: ContactKind::NearestZ,
        }
    }

    /// `detect::continuous_contact` for a particle known to be inside at `p` (image points
    /// `img`).
    fn continuous_contact(&self, prev: Vec3, p: Vec3, img: [Vec3; 2]) -> Contact {
        self.swept_contact(prev, p, img, true)
            .unwrap_or_else(|| self.nearest_z(p, img, p - prev))
    }

    /// `detect::swept_contact`: the first crossing of `prev → p` into the body; with
    /// `allow_fallback` a crossing seen on one map only is taken when there is none.
    pub(crate) fn swept_contact(
        &self,
        prev: Vec3,
        p: Vec3,
        img: [Vec3; 2],
        allow_fallback: bool,
    ) -> Option<Contact> {
        let motion = p - prev;
        let mut best: Option<(Candidate, usize)> = None;
        let mut fallback: Option<(Candidate, usize)> = None;
        let mut cands = [[Candidate {
            t: 0.0,
            px: 0,
            py: 0,
        }; MAX_CANDIDATES]; 2];
        let mut counts = [0usize; 2];
        let img_prev = self.images(prev);
        for side in 0..2 {
            let a = img_prev[side];
            let b = img[side];
            let mut inside_a = None;
            let same_pixel = floor_f(a.x) == floor_f(b.x) && floor_f(a.y) == floor_f(b.y);
            // `p` is inside on both sides (tested by the caller)
            if same_pixel && *inside_a.get_or_insert_with(|| self.inside_side(side, a)) {
                continue;
            }
            counts[side] = self.walk_side(side, a, b, &mut inside_a, &mut cands[side]);
        }
        for side in 0..2 {
            let other = 1 - side;
            for c in &cands[side][..counts[side]] {
                if fallback.is_none_or(|(fc, _)| c.t < fc.t) {
                    fallback = Some((*c, side));
                }
                if best.is_some_and(|(bc, _)| bc.t <= c.t) {
                    continue;
                }
                let probe = prev + motion * (c.t + 1e-3).min(1.0);
                if self.inside_side(other, self.image(probe, other)) {
                    best = Some((*c, side));
                }
            }
        }
        let (c, side) = if allow_fallback {
            best.or(fallback)?
        } else {
            best?
        };
        let len = motion.length();
        let mut t = if len > 0.0 {
            (c.t - BACKOFF_M / len).max(0.0)
        } else {
            0.0
        };
        let fallback_n = if len > 0.0 { -motion / len } else { Vec3::Y };
        let mut point = prev + motion * t;
        // `detect::swept_contact`: a backed-off point that Eq. (4) still finds inside
        if self.is_inside(point) {
            if self.is_inside(prev) {
                if allow_fallback {
                    return None;
                }
                return Some(self.nearest_z(point, self.images(point), motion));
            }
            t = super::detect::back_off_to_outside(|s| self.is_inside(prev + motion * s), t, len);
            point = prev + motion * t;
        }
        Some(Contact {
            point,
            normal: self.normal_or(side, c.px, c.py, fallback_n),
            side: SIDES[side],
            t,
            kind: ContactKind::Swept,
        })
    }

    /// `detect::discrete_contact` for a particle known to be inside at `p` (image points `img`).
    fn discrete_contact(&self, prev: Vec3, p: Vec3, img: [Vec3; 2]) -> Contact {
        if self.is_inside(prev) {
            return self.nearest_z(p, img, p - prev);
        }
        let side = if p.z >= self.frame.center.z { 0 } else { 1 };
        let i = img[side];
        let motion = p - prev;
        let fallback = if motion.length_squared() > 0.0 {
            -motion.normalize()
        } else {
            Vec3::Y
        };
        Contact {
            point: prev,
            normal: self.normal_or(side, floor_i32(i.x), floor_i32(i.y), fallback),
            side: SIDES[side],
            t: 0.0,
            kind: ContactKind::Previous,
        }
    }

    /// First half of Eq. (4) for a particle already known to be in the body box: inside on the
    /// side whose camera is nearer (it rejects a particle in front of that side's surface, or
    /// over an empty pixel, with one cell read). The result is only stored by the caller, so the
    /// reads of consecutive particles overlap instead of waiting on a branch.
    #[inline(always)]
    pub(crate) fn inside_near_side(&self, p: Vec3) -> bool {
        let a = self.first_side(p);
        self.inside_side(a, self.image(p, a))
    }

    /// Second half of Eq. (4): inside on the farther side (only asked when the near side says
    /// inside; `near && far` is [`Self::is_inside`] for a particle in the box).
    #[inline(always)]
    pub(crate) fn inside_far_side(&self, p: Vec3) -> bool {
        let b = 1 - self.first_side(p);
        self.inside_side(b, self.image(p, b))
    }

    /// The contact of a particle known to be inside at `p` (`detect::detect`'s `Inside`).
    #[inline(always)]
    fn contact_inside(&self, mode: CollisionMode, prev: Vec3, p: Vec3) -> Contact {
        let img = self.images(p);
        match mode {
            CollisionMode::Continuous => self.continuous_contact(prev, p, img),
            CollisionMode::Discrete => self.discrete_contact(prev, p, img),
        }
    }

    /// `response::slide`.
    pub(crate) fn slide(&self, c: Vec3, p: Vec3, n: Vec3, friction: f32) -> (Vec3, bool) {
        let rem = p - c;
        let rn = rem.dot(n);
        let tangential = rem - rn * n;
        let t_len = tangential.length();
        let cone = friction * (-rn).max(0.0);
        if t_len <= cone || t_len <= 0.0 {
            return (c, true);
        }
        let q = c + tangential * (1.0 - cone / t_len);
        let px = self.frame.pixel_m(self.size as u32);
        if self.crosses_body(c, q, n, px) {
            return (c, true);
        }
        if !self.is_inside(q) {
            return (q, false);
        }
        let far = q + 3.0 * px * n;
        if self.is_inside(far) {
            return (c, true);
        }
        let (mut lo, mut hi) = (0.0f32, 1.0f32);
        for _ in 0..6 {
            let mid = 0.5 * (lo + hi);
            if self.is_inside(q.lerp(far, mid)) {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        (q.lerp(far, hi), false)
    }

    /// `response::crosses_body`: the slide `c → q` passes through the body.
    #[inline]
    fn crosses_body(&self, c: Vec3, q: Vec3, n: Vec3, px: f32) -> bool {
        let len = c.distance(q);
        if len <= 2.0 * px || px <= 0.0 {
            return false;
        }
        let samples = ((len / px).ceil() as usize).min(4096);
        (1..samples).any(|k| {
            let t = k as f32 / samples as f32;
            if t * len <= 2.0 * px {
                return false;
            }
            let m = c.lerp(q, t);
            self.is_inside(m) && self.is_inside(m + 2.0 * px * n)
        })
    }

    /// Continuous mode, a particle outside at `pos` (free, not found inside): a step long enough
    /// to pass through a thin part that crosses into the body on both maps gets that contact
    /// (`detect::detect`'s pass-through rule). Returns whether it collided and was degenerate.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn collide_passing(
        &self,
        friction: f32,
        restitution: f32,
        slide: bool,
        prev: Vec3,
        pos: &mut Vec3,
        vel: &mut Vec3,
    ) -> Option<bool> {
        // `detect::may_pass_through`, then the body-box test of the reference pass
        if prev.distance_squared(*pos) <= self.pass_len_m * self.pass_len_m
            || !(self.in_box(*pos) || super::segment_meets_box(prev, *pos, &self.bbox))
        {
            return None;
        }
        let c = self.swept_contact(prev, *pos, self.images(*pos), false)?;
        Some(self.respond_contact(
            c,
            CollisionMode::Continuous,
            friction,
            restitution,
            slide,
            prev,
            pos,
            vel,
        ))
    }

    /// Response of one particle of `collide_particles` known to be inside at `pos`: the new
    /// position and velocity; returns whether the contact was degenerate (`NearestZ`).
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn collide_inside(
        &self,
        mode: CollisionMode,
        friction: f32,
        restitution: f32,
        slide: bool,
        prev: Vec3,
        pos: &mut Vec3,
        vel: &mut Vec3,
    ) -> bool {
        let c = self.contact_inside(mode, prev, *pos);
        self.respond_contact(c, mode, friction, restitution, slide, prev, pos, vel)
    }

    /// Eq. (5) (with the Coulomb slide in continuous mode) for contact `c` of the particle that
    /// moved `prev → pos`; returns whether the contact was degenerate (`NearestZ`).
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn respond_contact(
        &self,
        mut c: Contact,
        mode: CollisionMode,
        friction: f32,
        restitution: f32,
        slide: bool,
        prev: Vec3,
        pos: &mut Vec3,
        vel: &mut Vec3,
    ) -> bool {
        let motion = *pos - prev;
        if c.kind != ContactKind::NearestZ
            && motion.dot(c.normal) >= 0.0
            && motion.length_squared() > 0.0
        {
            c.normal = -motion.normalize();
        }
        if slide && mode == CollisionMode::Continuous {
            let (q, stuck) = self.slide(c.point, *pos, c.normal, friction);
            *pos = q;
            *vel = if stuck {
                response::stick(*vel, c.normal, restitution)
            } else {
                response::respond(*vel, c.normal, friction, restitution)
            };
        } else {
            *pos = c.point;
            *vel = response::respond(*vel, c.normal, friction, restitution);
        }
        c.kind == ContactKind::NearestZ
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn integer_floor_matches_libm_floor() {
        let mut xs = vec![
            0.0f32,
            -0.0,
            0.5,
            -0.5,
            1.0,
            -1.0,
            1.5,
            -1.5,
            8_388_607.5,
            -8_388_607.5,
            8_388_608.0,
            -8_388_609.0,
            2.1e9,
            -2.1e9,
            3e9,
            -3e9,
            f32::MAX,
            f32::MIN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::NAN,
            1e-30,
            -1e-30,
        ];
        let mut s = 0x1234_5678u32;
        for _ in 0..100_000 {
            s ^= s << 13;
            s ^= s >> 17;
            s ^= s << 5;
            xs.push(f32::from_bits(s));
            xs.push((s as f32 / u32::MAX as f32 - 0.5) * 4096.0);
        }
        for x in xs {
            assert_eq!(floor_i32(x), x.floor() as i32, "{x}");
            let (a, b) = (floor_f(x), x.floor());
            assert!(a == b || (a.is_nan() && b.is_nan()), "{x}: {a} vs {b}");
        }
    }
}
