//! Detection (Eq. 4) and the paper's continuous detection: a modified DDA walk of the
//! image-space segments P'→P on the front and back maps (§2.4).
//!
//! Decisions where the paper is silent (documented in ARCHITECTURE.md as well):
//! - **Inside on one side** means the pixel is covered and the particle's depth is at or
//!   behind the surface (`z >= dm`); an empty pixel is always outside. The particle is inside
//!   the body when it is inside on both sides (Eq. 4).
//! - **The surface** a map describes is bilinear between pixel centres where the four pixels
//!   around a point are covered, and the pixel's own depth at silhouettes
//!   ([`super::MapView::surface_depth_in`], written once for every map view): a continuous surface rather than a staircase of pixels, so
//!   resting cloth is not lifted by a stair at every pixel border.
//! - **The walk** visits every pixel the 2D segment crosses (Amanatides–Woo traversal, the
//!   "modified" DDA: no pixel skipped, unlike a one-pixel-per-major-step line rasteriser). In
//!   each pixel the sign of (segment depth − surface depth) is checked at entry and exit and a
//!   sign change is located by regula falsi; a jump at a silhouette border is a crossing at the
//!   border.
//!   The segment is first clipped to the map window, so work is bounded by `2 · mapsize` pixels.
//! - **Candidate choice**: the paper takes the candidate closest to P'. A candidate on one side
//!   where the particle is still outside on the other side (it is beside the body, not in it)
//!   cannot be where it entered; we take the smallest-t candidate at which the particle is
//!   inside on both sides, and fall back to the paper's rule when none qualifies.
//! - **Sub-pixel segment**: handled by the same walk (a single pixel, exact depth crossing).
//! - **P' already inside** (or no crossing found, e.g. both ends inside): the side with the
//!   smaller depth penetration gives the surface and its normal; the particle goes out along
//!   that normal by the least distance that tests outside (bisection up to the z penetration),
//!   and straight out along ±z when that fails. Such contacts are counted as `degenerate`.
//! - **Grazing silhouettes**: a crossing at a silhouette border takes the normal of the covered
//!   pixel it enters; a pixel without a normal falls back to the direction opposite the motion.
//! - The contact point is backed off towards P' by [`BACKOFF_M`] so that it tests outside next
//!   step instead of exactly on the surface.

use super::frame::Side;
use super::maps::FAR;
use super::view::{floor_i32, MapView, FLOOR_MARGIN};
use crate::params::CollisionMode;
use glam::{Vec2, Vec3};

/// Distance (metres) a contact point is moved back along the segment towards P'.
pub const BACKOFF_M: f32 = 1e-5;

/// How a contact was found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ContactKind {
    /// A crossing on the P'→P segment (the paper's continuous detection).
    Swept,
    /// Vassilev's non-continuous response: back to P'.
    Previous,
    /// No usable crossing (P' already inside): pushed to the nearest surface along ±z.
    NearestZ,
}

/// Where and how a particle touches the body.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Contact {
    /// Contact point `C_p`, world metres (where the particle is put).
    pub point: Vec3,
    /// Unit contact normal from the normal map (world space, pointing out of the body).
    pub normal: Vec3,
    /// Which map gave the contact.
    pub side: Side,
    /// Segment parameter of the contact, 0 at P', 1 at P.
    pub t: f32,
    /// How it was found.
    pub kind: ContactKind,
}

/// The outcome of testing one particle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Detection {
    /// Not inside the body: nothing to do.
    Outside,
    /// Inside: resolve with this contact.
    Inside(Contact),
}

/// True when world point `p` lies in the body box `[C - size/2, C + size/2]` (outside it every
/// point is outside the body).
#[inline(always)]
pub fn in_box<V: MapView + ?Sized>(maps: &V, p: Vec3) -> bool {
    let f = maps.frame();
    let (a, b) = (f.center - 0.5 * f.size, f.center + 0.5 * f.size);
    p.x >= a.x && p.y >= a.y && p.z >= a.z && p.x <= b.x && p.y <= b.y && p.z <= b.z
}

/// Eq. (4) on one side for world point `p`.
#[inline(always)]
pub fn inside_on<V: MapView + ?Sized>(maps: &V, side: Side, p: Vec3) -> bool {
    maps.inside_side(side, maps.frame().to_side_image(p, side, maps.size()))
}

/// Eq. (4): is world point `p` inside the ε-offset body as the two maps see it? Tests the
/// nearer camera's side first (it rejects a particle resting on that side) and stops at the
/// first side that says outside.
#[inline(always)]
pub fn is_inside<V: MapView + ?Sized>(maps: &V, p: Vec3) -> bool {
    if !in_box(maps, p) {
        return false;
    }
    let near = Side::nearer(maps.frame(), p);
    inside_on(maps, near, p) && inside_on(maps, near.other(), p)
}

/// Depth penetration (normalised) of image point `i` on `side` and the surface depth there,
/// or None when outside on that side.
#[inline]
fn penetration<V: MapView + ?Sized>(maps: &V, side: Side, i: Vec3) -> Option<(f32, f32)> {
    let d = maps.surface_depth(side, i.x, i.y);
    (d < FAR && i.z >= d).then_some((i.z - d, d))
}

/// Bisection steps of the fallback push-out search (1/1024 of its range).
const BISECTIONS: usize = 10;
/// Regula-falsi steps that locate a crossing inside a pixel (exact on a planar patch).
const REFINE_STEPS: usize = 3;

/// Upper bound on recorded crossings per side (more are ignored; the first ones matter).
const MAX_CANDIDATES: usize = 8;

/// A crossing found by the walk: segment parameter and the pixel entered.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Candidate {
    t: f32,
    px: i32,
    py: i32,
}

/// Clips the 2D segment `a + t (b - a)`, t ∈ [0, 1], to the square [0, n]²; returns [t0, t1].
fn clip_to_window(a: Vec2, b: Vec2, n: f32) -> Option<(f32, f32)> {
    let d = b - a;
    let (mut t0, mut t1) = (0.0f32, 1.0f32);
    for (p, q) in [(-d.x, a.x), (d.x, n - a.x), (-d.y, a.y), (d.y, n - a.y)] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else {
            let r = q / p;
            if p < 0.0 {
                t0 = t0.max(r);
            } else {
                t1 = t1.min(r);
            }
        }
    }
    (t0 <= t1).then_some((t0, t1))
}

/// Walks the image-space segment `a → b` on one side's depth map and records every
/// outside→inside crossing (the modified DDA of §2.4). `inside_a` is the side's inside test of
/// `a`, computed on demand and kept for the caller. Returns the number recorded.
fn walk_side<V: MapView + ?Sized>(
    maps: &V,
    side: Side,
    a: Vec3,
    b: Vec3,
    inside_a: &mut Option<bool>,
    out: &mut [Candidate; MAX_CANDIDATES],
) -> usize {
    let size = maps.size() as i32;
    let (a2, b2) = (a.truncate(), b.truncate());
    let Some((t0, t1)) = clip_to_window(a2, b2, size as f32) else {
        return 0;
    };
    let d = b2 - a2;
    let z_at = |t: f32| a.z + (b.z - a.z) * t;
    // state at the start of the walk
    let mut prev_inside = t0 == 0.0 && *inside_a.get_or_insert_with(|| maps.inside_side(side, a));
    let start = a2 + d * t0;
    let mut ix = floor_i32(start.x).min(size - 1);
    let mut iy = floor_i32(start.y).min(size - 1);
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
    // every cell of a clipped segment: at most |dx| + |dy| + 2 of them
    let max_cells = (d.x.abs() + d.y.abs()) as usize + 4;
    // A pixel whose floor (`MapView::pixel_bounds`) lies behind the segment's depth there
    // cannot hold a crossing (f < 0 at both ends and between); one whose ceiling lies in front
    // of it has f >= 0 at both ends, a crossing at its entry exactly when the walk was not
    // inside before it. Either is passed without reading the surface. The bounds hold within
    // half a pixel of the pixel; the walk's points drift from its pixels by at most
    // ~max_cells² · 2⁻²³ px (the border sums), under 0.13 px up to 1024 cells, so longer walks
    // read every surface (and so does a walk with a non-finite end).
    let use_bounds = max_cells <= 1024 && a.z.is_finite() && b.z.is_finite();
    for _ in 0..max_cells {
        let t_exit = tmx.min(tmy).min(t1);
        let (floor, ceiling) = maps.pixel_bounds(side, ix, iy);
        let (z0, z1) = (z_at(t_enter), z_at(t_exit));
        if floor >= FAR {
            prev_inside = false;
        } else if use_bounds && z0.max(z1) + FLOOR_MARGIN < floor {
            // in front of the surface all through this pixel
            prev_inside = false;
        } else if use_bounds && z0.min(z1) - FLOOR_MARGIN > ceiling {
            // behind it all through this pixel
            if !prev_inside && count < MAX_CANDIDATES {
                out[count] = Candidate {
                    t: t_enter,
                    px: ix,
                    py: iy,
                };
                count += 1;
            }
            prev_inside = true;
        } else {
            // f(t) = segment depth - surface depth, read in this pixel (bilinear inside it)
            let f = |t: f32| {
                let q = a2 + d * t;
                z_at(t) - maps.surface_depth_in(side, ix, iy, q.x, q.y)
            };
            let f0 = f(t_enter);
            let f1 = f(t_exit);
            let crossing = if !prev_inside && f0 >= 0.0 {
                Some(t_enter)
            } else if f0 < 0.0 && f1 >= 0.0 {
                // regula falsi: exact for a planar surface, a few steps for a bilinear patch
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

/// Contact normal at pixel `(px, py)` of `side`, falling back to `fallback`.
#[inline]
fn normal_or<V: MapView + ?Sized>(maps: &V, side: Side, px: i32, py: i32, fallback: Vec3) -> Vec3 {
    maps.normal_at(side, px, py).unwrap_or(fallback)
}

/// The direction opposite the motion, or `otherwise` for a particle that did not move.
#[inline]
fn against(motion: Vec3, otherwise: Vec3) -> Vec3 {
    if motion.length_squared() > 0.0 {
        -motion.normalize()
    } else {
        otherwise
    }
}

/// Searches `p → far` (world metres, `p` inside) by bisection for the least move that tests
/// outside by Eq. (4): `rounds` halvings from `p` (0) to `far` (1). Returns the outside end,
/// as a fraction of the way, or None when `far` is inside too.
#[inline]
pub(super) fn bisect_out<V: MapView + ?Sized>(
    maps: &V,
    p: Vec3,
    far: Vec3,
    rounds: usize,
) -> Option<f32> {
    if is_inside(maps, far) {
        return None;
    }
    let (mut lo, mut hi) = (0.0f32, 1.0f32);
    for _ in 0..rounds {
        let mid = 0.5 * (lo + hi);
        if is_inside(maps, p.lerp(far, mid)) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Some(hi)
}

/// Pushes `p` (inside) to the nearest surface: the side with the smaller depth penetration
/// gives the surface and its normal (see the module docs).
fn nearest_z<V: MapView + ?Sized>(maps: &V, p: Vec3, motion: Vec3) -> Contact {
    let f = maps.frame();
    let n = maps.size();
    let fi = f.to_side_image(p, Side::Front, n);
    let bi = f.to_side_image(p, Side::Back, n);
    let pf = penetration(maps, Side::Front, fi);
    let pb = penetration(maps, Side::Back, bi);
    let (side, i, surface) = match (pf, pb) {
        (Some((a, da)), Some((b, db))) => {
            if a <= b {
                (Side::Front, fi, da)
            } else {
                (Side::Back, bi, db)
            }
        }
        (Some((_, da)), None) => (Side::Front, fi, da),
        (None, Some((_, db))) => (Side::Back, bi, db),
        (None, None) => (Side::Front, fi, fi.z),
    };
    let toward_camera = match side {
        Side::Front => Vec3::Z,
        Side::Back => -Vec3::Z,
    };
    let normal = normal_or(
        maps,
        side,
        floor_i32(i.x),
        floor_i32(i.y),
        against(motion, toward_camera),
    );
    let contact = |point| Contact {
        point,
        normal,
        side,
        t: 1.0,
        kind: ContactKind::NearestZ,
    };
    // Prefer the shortest way out along the surface normal: the z penetration `dz` projected
    // on the normal reaches the tangent plane (`dz |n_z|`), which on a steep flank is far
    // shorter than the z move itself. Search up to `dz` along n by bisection.
    let dz = (i.z - surface).max(0.0) * f.depth_range_m();
    let far = p + normal * (dz + BACKOFF_M);
    if dz > 0.0 {
        if let Some(hi) = bisect_out(maps, p, far, BISECTIONS) {
            let point = p.lerp(far, hi) + normal * BACKOFF_M;
            if !is_inside(maps, point) {
                return contact(point);
            }
        }
    }
    // otherwise straight out along that camera's z: a hair in front of the surface
    let back_off = BACKOFF_M / f.depth_range_m();
    contact(f.from_side_image(Vec3::new(i.x, i.y, (surface - back_off).max(0.0)), side, n))
}

/// The largest segment parameter at or below `t` where `inside` is false, for a segment of
/// `len` metres whose start (parameter 0) is outside and whose `t` is inside: steps back from
/// `t` by [`BACKOFF_M`], doubling, until outside, then bisects ([`BISECTIONS`] times).
fn back_off_to_outside(inside: impl Fn(f32) -> bool, t: f32, len: f32) -> f32 {
    let mut step = if len > 0.0 { BACKOFF_M / len } else { t };
    let mut hi = t; // inside
    let lo = loop {
        let s = (t - step).max(0.0);
        if s <= 0.0 || !inside(s) {
            break s;
        }
        hi = s;
        step *= 2.0;
    };
    let (mut lo, mut hi) = (lo, hi);
    for _ in 0..BISECTIONS {
        let mid = 0.5 * (lo + hi);
        if inside(mid) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    lo
}

/// The paper's continuous detection for a particle that moved from `prev` (P') to `p` (P),
/// `p` inside. Returns the contact on the segment closest to P' (see the module docs).
pub fn continuous_contact<V: MapView + ?Sized>(maps: &V, prev: Vec3, p: Vec3) -> Contact {
    swept_contact(maps, prev, p, true).unwrap_or_else(|| nearest_z(maps, p, p - prev))
}

/// The swept search of [`continuous_contact`]: the first crossing of `prev → p` into the body
/// (inside on both maps just after it); with `allow_fallback`, a crossing seen on one map only
/// is taken when there is none. None when nothing is found.
fn swept_contact<V: MapView + ?Sized>(
    maps: &V,
    prev: Vec3,
    p: Vec3,
    allow_fallback: bool,
) -> Option<Contact> {
    let f = maps.frame();
    let n = maps.size();
    let motion = p - prev;
    let mut best: Option<(Candidate, Side)> = None;
    let mut fallback: Option<(Candidate, Side)> = None;
    let mut cands = [[Candidate {
        t: 0.0,
        px: 0,
        py: 0,
    }; MAX_CANDIDATES]; 2];
    let mut counts = [0usize; 2];
    for side in Side::BOTH {
        let k = side as usize;
        let a = f.to_side_image(prev, side, n);
        let b = f.to_side_image(p, side, n);
        // Both ends inside on this side and in the same pixel: the segment cannot leave the
        // surface and come back in, so there is no crossing to find (the common case of a
        // particle resting on the other side's surface); skip the walk.
        let same_pixel = floor_i32(a.x) == floor_i32(b.x) && floor_i32(a.y) == floor_i32(b.y);
        let mut inside_a = None;
        if same_pixel
            && *inside_a.get_or_insert_with(|| maps.inside_side(side, a))
            && maps.inside_side(side, b)
        {
            continue;
        }
        counts[k] = walk_side(maps, side, a, b, &mut inside_a, &mut cands[k]);
    }
    for side in Side::BOTH {
        let k = side as usize;
        for c in &cands[k][..counts[k]] {
            if fallback.is_none_or(|(fc, _)| c.t < fc.t) {
                fallback = Some((*c, side));
            }
            if best.is_some_and(|(bc, _)| bc.t <= c.t) {
                continue;
            }
            // inside on the other side just after the crossing?
            let probe = prev + motion * (c.t + 1e-3).min(1.0);
            if inside_on(maps, side.other(), probe) {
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
    // The walk compares pixel depths, Eq. (4) the bilinear surface: on a grazing segment the
    // backed-off point can still test inside. With P' outside, back off further towards it to
    // the last point Eq. (4) calls outside (on the side the particle came from). With P' inside
    // too, a particle inside at P leaves like one already in (the caller's nearest_z), and one
    // passing through a thin part is pushed from the crossing to the nearest surface.
    if is_inside(maps, point) {
        if is_inside(maps, prev) {
            if allow_fallback {
                return None;
            }
            return Some(nearest_z(maps, point, motion));
        }
        t = back_off_to_outside(|s| is_inside(maps, prev + motion * s), t, len);
        point = prev + motion * t;
    }
    Some(Contact {
        point,
        normal: normal_or(maps, side, c.px, c.py, fallback_n),
        side,
        t,
        kind: ContactKind::Swept,
    })
}

/// Vassilev et al.'s non-continuous response for a particle inside at `p`: back to P', normal
/// from the map chosen by the sign of the particle's box-space z (front half → front map).
pub fn discrete_contact<V: MapView + ?Sized>(maps: &V, prev: Vec3, p: Vec3) -> Contact {
    if is_inside(maps, prev) {
        return nearest_z(maps, p, p - prev);
    }
    let f = maps.frame();
    let side = Side::nearer(f, p);
    let i = f.to_side_image(p, side, maps.size());
    let normal = normal_or(
        maps,
        side,
        floor_i32(i.x),
        floor_i32(i.y),
        against(p - prev, Vec3::Y),
    );
    Contact {
        point: prev,
        normal,
        side,
        t: 0.0,
        kind: ContactKind::Previous,
    }
}

/// True when a step `prev → p` that ends outside is long enough to have passed through a part
/// of the offset body: every part is at least `2 ε` thick after the offset (and a pixel is
/// the maps' resolution), so shorter steps are not walked. Without this, the paper's test
/// (walk only when P is inside) lets a fast particle jump over a thin part within one step
/// (a 20 m/s drop is 3 cm per step; a plate with ε = 1 mm is 4 mm thick).
#[inline(always)]
fn may_pass_through<V: MapView + ?Sized>(maps: &V, prev: Vec3, p: Vec3) -> bool {
    let min_len = (2.0 * maps.epsilon_m()).max(maps.frame().pixel_m(maps.size()));
    prev.distance_squared(p) > min_len * min_len
}

/// True when the image-space segment `a → b` of `side` is in front of that map's surface
/// everywhere (so no point of it is inside on that side), by the view's
/// [`MapView::rect_floor`] over its pixel box: conservative, false when the view has no bound.
/// Points between the ends are within rounding of the segment, well inside the box's one
/// pixel of slack.
#[inline]
fn clear_on<V: MapView + ?Sized>(maps: &V, side: Side, a: Vec3, b: Vec3) -> bool {
    if !(a.is_finite() && b.is_finite()) {
        return false;
    }
    let (lo, hi) = (a.min(b), a.max(b));
    let floor = maps.rect_floor(
        side,
        floor_i32(lo.x).saturating_sub(1),
        floor_i32(lo.y).saturating_sub(1),
        floor_i32(hi.x).saturating_add(1),
        floor_i32(hi.y).saturating_add(1),
    );
    hi.z + FLOOR_MARGIN < floor
}

/// True when no point of the world segment `a → b` can be inside the body: it is clear of the
/// surface on one of the maps (`clear_on`), so Eq. (4) fails on that side all along it. A
/// cheap conservative test (a few tile bounds per side): false means "not known".
#[inline]
pub fn segment_outside<V: MapView + ?Sized>(maps: &V, a: Vec3, b: Vec3) -> bool {
    let (f, n) = (maps.frame(), maps.size());
    Side::BOTH.into_iter().any(|side| {
        clear_on(
            maps,
            side,
            f.to_side_image(a, side, n),
            f.to_side_image(b, side, n),
        )
    })
}

/// The contact of a particle at `p` that is not inside, continuous mode: a step long enough to
/// pass through a thin part that crosses into the body on both maps gets that contact (see
/// `may_pass_through`); the segment must meet the body box. A segment clear of the surface on
/// one map ([`segment_outside`]) has no point inside, so no crossing qualifies and it is not
/// walked: the walk's answer (None) without its cost, which would otherwise grow with the step.
#[inline(always)]
pub fn passing_contact<V: MapView + ?Sized>(maps: &V, prev: Vec3, p: Vec3) -> Option<Contact> {
    if !may_pass_through(maps, prev, p) {
        return None;
    }
    let f = maps.frame();
    if !(in_box(maps, p) || super::segment_meets_box(prev, p, &f.aabb())) {
        return None;
    }
    if segment_outside(maps, prev, p) {
        return None;
    }
    swept_contact(maps, prev, p, false)
}

/// The contact of a particle known to be inside at `p`, in `mode`.
#[inline(always)]
pub fn inside_contact<V: MapView + ?Sized>(
    maps: &V,
    mode: CollisionMode,
    prev: Vec3,
    p: Vec3,
) -> Contact {
    match mode {
        CollisionMode::Continuous => continuous_contact(maps, prev, p),
        CollisionMode::Discrete => discrete_contact(maps, prev, p),
    }
}

/// Full detection for one particle in the given mode (continuous mode also catches a step
/// that passes through a thin part and ends outside, see `may_pass_through`).
#[inline]
pub fn detect<V: MapView + ?Sized>(
    maps: &V,
    mode: CollisionMode,
    prev: Vec3,
    p: Vec3,
) -> Detection {
    if is_inside(maps, p) {
        return Detection::Inside(inside_contact(maps, mode, prev, p));
    }
    if mode == CollisionMode::Continuous {
        if let Some(c) = passing_contact(maps, prev, p) {
            return Detection::Inside(c);
        }
    }
    Detection::Outside
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::collide::maps::encode_normal;
    use crate::collide::{BodyFrame, BodyMaps};
    use crate::mesh::Aabb;

    /// Box [-0.5, 0.5] × [0, 1] × [-0.5, 0.5] (φ = W = 1 m) at 100 px: one pixel is 1 cm.
    /// Slabs given as (x0, x1): y ∈ [0.3, 0.7], z ∈ [-0.1, 0.1]; front normal +Z, back -Z.
    fn slabs(xs: &[(f32, f32)]) -> BodyMaps {
        let frame = BodyFrame::from_box(&Aabb {
            min: Vec3::new(-0.5, 0.0, -0.5),
            max: Vec3::new(0.5, 1.0, 0.5),
        });
        let mut m = BodyMaps::empty(frame, 100, 0.0);
        for py in 30..70 {
            for px in 0..100 {
                for side in [Side::Front, Side::Back] {
                    let c = frame.pixel_center_world_xy(px, py, side, 100);
                    if xs.iter().any(|&(a, b)| c.x > a && c.x < b) {
                        let i = (py * 100 + px) as usize;
                        let s = m.side_mut(side);
                        s.depth[i] = 0.4;
                        s.normal[i] = encode_normal(if side == Side::Front {
                            Vec3::Z
                        } else {
                            -Vec3::Z
                        });
                    }
                }
            }
        }
        m
    }

    fn contact(m: &BodyMaps, a: Vec3, b: Vec3) -> Contact {
        match detect(m, CollisionMode::Continuous, a, b) {
            Detection::Inside(c) => c,
            Detection::Outside => panic!("expected a collision for {a} -> {b}"),
        }
    }

    #[test]
    fn straight_hit_on_the_front_segment() {
        let m = slabs(&[(-0.2, 0.2)]);
        let c = contact(&m, Vec3::new(0.0, 0.5, 0.3), Vec3::new(0.0, 0.5, 0.05));
        assert_eq!(c.side, Side::Front);
        assert_eq!(c.kind, ContactKind::Swept);
        assert!((c.point.z - 0.1).abs() < 1e-4, "{}", c.point);
        assert!((c.t - 0.8).abs() < 1e-3, "t = {}", c.t);
        assert!((c.normal - Vec3::Z).length() < 1e-3);
        assert!(!is_inside(&m, c.point), "the contact point tests outside");
    }

    #[test]
    fn hit_on_the_back_segment() {
        let m = slabs(&[(-0.2, 0.2)]);
        let c = contact(
            &m,
            Vec3::new(0.01, 0.45, -0.3),
            Vec3::new(0.01, 0.45, -0.05),
        );
        assert_eq!(c.side, Side::Back);
        assert!((c.point.z + 0.1).abs() < 1e-4, "{}", c.point);
        assert!((c.normal + Vec3::Z).length() < 1e-3);
    }

    #[test]
    fn two_candidates_take_the_one_closest_to_p_prime() {
        // passes through slab A (x 0.1..0.2) and ends inside slab B (x -0.2..-0.1)
        let m = slabs(&[(0.1, 0.2), (-0.2, -0.1)]);
        let (a, b) = (Vec3::new(0.3, 0.5, 0.0), Vec3::new(-0.15, 0.5, 0.0));
        let c = contact(&m, a, b);
        // entry into A at its silhouette x = 0.2 (pixel border), t = 0.1 / 0.45
        assert!((c.point.x - 0.2).abs() < 1e-3, "{}", c.point);
        assert!((c.t - 0.1 / 0.45).abs() < 1e-3, "t = {}", c.t);
    }

    #[test]
    fn sloped_surface_is_found_between_pixel_centres() {
        // front depth a plane in x: 0.4 + 0.002 per pixel (a 11° slope seen by the camera);
        // the bilinear surface is exact on it, a nearest-pixel staircase would be off by a step
        let mut m = slabs(&[(-0.3, 0.3)]);
        for py in 30..70 {
            for px in 20..80 {
                m.front.depth[py * 100 + px] = 0.4 + 0.002 * (px as f32 + 0.5 - 50.0);
            }
        }
        for x in [0.0137f32, -0.0911, 0.1049] {
            let c = contact(&m, Vec3::new(x, 0.5, 0.3), Vec3::new(x, 0.5, 0.0));
            // depth at image x = (x + 0.5) * 100 → surface z = 0.5 - depth (W = 1, box from -0.5)
            let depth = 0.4 + 0.002 * ((x + 0.5) * 100.0 - 50.0);
            let want = 0.5 - depth;
            assert!(
                (c.point.z - want).abs() < 2e-5,
                "x {x}: {} vs {want}",
                c.point.z
            );
        }
    }

    #[test]
    fn miss_is_outside() {
        let m = slabs(&[(-0.2, 0.2)]);
        for p in [
            Vec3::new(0.0, 0.5, 0.15),
            Vec3::new(0.3, 0.5, 0.0),
            Vec3::new(0.0, 0.8, 0.0),
            Vec3::new(0.0, 2.0, 0.0),
        ] {
            assert_eq!(
                detect(&m, CollisionMode::Continuous, p + Vec3::Y * 0.01, p),
                Detection::Outside,
                "{p}"
            );
        }
    }

    #[test]
    fn sub_pixel_segment_finds_the_exact_depth_crossing() {
        let m = slabs(&[(-0.2, 0.2)]);
        let c = contact(
            &m,
            Vec3::new(0.003, 0.5, 0.1004),
            Vec3::new(0.003, 0.5, 0.0996),
        );
        assert_eq!(c.kind, ContactKind::Swept);
        assert!((c.point.z - 0.1).abs() < 2e-5, "{}", c.point);
        assert!((c.t - 0.5).abs() < 0.05, "t = {}", c.t);
    }

    #[test]
    fn prev_already_inside_goes_to_the_nearest_surface_along_z() {
        let m = slabs(&[(-0.2, 0.2)]);
        let c = contact(&m, Vec3::new(0.0, 0.5, 0.07), Vec3::new(0.0, 0.5, 0.08));
        assert_eq!(c.kind, ContactKind::NearestZ);
        assert_eq!(c.side, Side::Front);
        assert!((c.point.z - 0.1).abs() < 1e-4, "{}", c.point);
        let c = contact(&m, Vec3::new(0.0, 0.5, -0.07), Vec3::new(0.0, 0.5, -0.08));
        assert_eq!(c.side, Side::Back);
        assert!((c.point.z + 0.1).abs() < 1e-4, "{}", c.point);
    }

    #[test]
    fn discrete_mode_goes_back_to_p_prime() {
        let m = slabs(&[(-0.2, 0.2)]);
        let a = Vec3::new(0.0, 0.5, 0.3);
        match detect(&m, CollisionMode::Discrete, a, Vec3::new(0.0, 0.5, 0.05)) {
            Detection::Inside(c) => {
                assert_eq!(c.point, a);
                assert_eq!(c.kind, ContactKind::Previous);
                assert!((c.normal - Vec3::Z).length() < 1e-3);
            }
            Detection::Outside => panic!("expected a collision"),
        }
    }

    #[test]
    fn long_segment_far_outside_the_map_is_clipped_not_walked() {
        let m = slabs(&[(-0.2, 0.2)]);
        let c = contact(&m, Vec3::new(0.0, 0.5, 1e3), Vec3::new(0.0, 0.5, 0.0));
        assert!((c.point.z - 0.1).abs() < 1e-2, "{}", c.point);
    }
}
