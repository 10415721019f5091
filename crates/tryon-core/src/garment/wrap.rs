//! Pre-wrapping of placed panels onto elliptic cylinders around the body parts they dress, so
//! seams start closed (or nearly) and on the right side of the body before the simulation sews.
//!
//! This is the "arrangement on bounding cylinders" of commercial draping tools, derived from the
//! pattern's own 3D layout (panels flat in front of and behind the body, GarmentCode style):
//!
//! 1. **Families.** Panels are grouped by their orientation: panels labelled `arm` wrap around the
//!    axis along their rotated local x (the sleeve's length); all other panels whose plane faces
//!    ±Z wrap around the vertical. A family's frame has `s` along the axis, `u` across (lateral)
//!    and `w` along the panel normals (front/back). Panels whose plane does not face the family's
//!    `w` (tilted GPG panels) stay flat.
//! 2. **Tubes per height.** At every height `s` (1 cm bins), each panel's outline is cut by the
//!    line `s = const` into a lateral interval. Front intervals (panels in front of the family's
//!    centre plane) that touch are merged, back ones likewise, and merged front and back intervals
//!    that overlap form one tube. For a tube with front `[f0, f1]` and back `[b0, b1]` the axis is
//!    at `u = (f0 + f1 + b0 + b1) / 4` and the girth is the sum of the widths: wrapping both sides
//!    with their arc lengths from the axis makes the two side seams meet exactly (front and back
//!    torso, each leg of a pair of trousers below the crotch, the hips above it, a sleeve).
//! 3. **Smoothing.** Axis and girth are smoothed along `s` (the crotch, where one tube splits in
//!    two, would otherwise tear) , and where a tube is open at a height (an armhole:
//!    the panel's side there is not sewn to the other side) it keeps the girth of the nearest
//!    height where it is closed, so the fabric covers only part of the body's girth there.
//! 4. **Wrap.** Each point keeps `s`; its lateral offset from the axis becomes the arc length on
//!    an ellipse of that girth (wider than deep for the torso and hips, round for limbs), measured
//!    from the front-most (or back-most) point. Lengths along the fabric are preserved across,
//!    so rest lengths stay the flat pattern's.
//!
//! Everything here works in pattern units (cm) in the reference frame, before fitting.

use glam::{DMat3, DVec2, DVec3};

/// Height bin along a family's axis, pattern units (cm).
pub const BIN_CM: f64 = 1.0;

/// Most bins one wrapped family may span (1 km at [`BIN_CM`]).
const MAX_WRAP_BINS: f64 = 100_000.0;
/// Front (or back) intervals closer than this at one height merge into one side (unless their
/// facing ends are sewn to the other side, like the inseams of two trouser legs), cm. Intervals
/// whose facing ends are sewn to each other always merge.
pub const MERGE_GAP_CM: f64 = 3.0;
/// Half-width of the smoothing window along the axis, cm.
pub const SMOOTH_HALF_CM: f64 = 5.0;
/// Width-to-depth ratio of the ellipse for torso-sized tubes (girth ≥ 80 cm); limbs (≤ 50 cm)
/// are round, in between it is interpolated.
pub const TORSO_ASPECT: f64 = 1.35;
/// Girth inflation: the ellipse's perimeter is this times the tube's girth, leaving a little
/// room for the body (the seams then start a few millimetres apart and are pulled shut).
pub const GIRTH_SLACK: f64 = 1.03;

/// One placed panel as the wrapper sees it.
#[derive(Debug, Clone)]
pub struct PanelPlacement {
    /// Panel outline in the panel frame (pattern units), closed implicitly.
    pub outline: Vec<DVec2>,
    /// Rotation of the panel (panel frame to world).
    pub rotation: DMat3,
    /// Translation of the panel, pattern units.
    pub translation: DVec3,
    /// True for sleeve panels (label `arm`): the axis runs along the panel's local x.
    pub arm: bool,
    /// Range of this panel's points in the garment's point list.
    pub points: std::ops::Range<usize>,
    /// For each outline segment (from point k to k + 1), the panel its edge is stitched to.
    pub stitched_to: Vec<Option<usize>>,
}

/// A family: panels wrapped around one axis direction.
struct Family {
    /// Frame columns: s (axis), u (lateral), w (depth), world directions.
    frame: DMat3,
    panels: Vec<usize>,
}

fn family_key(p: &PanelPlacement) -> Option<(DMat3, bool)> {
    let n = p.rotation * DVec3::Z;
    if p.arm {
        let s = p.rotation * DVec3::X;
        let u = p.rotation * DVec3::Y;
        Some((DMat3::from_cols(s, u, n), true))
    } else if n.z.abs() > 0.95 {
        Some((DMat3::from_cols(DVec3::Y, DVec3::X, DVec3::Z), false))
    } else {
        None
    }
}

/// Wraps the placed points (pattern units, reference frame) of every wrappable panel in place.
pub fn wrap_panels(points: &mut [DVec3], panels: &[PanelPlacement]) {
    // 1. families by frame (arm panels: same rotation and side).
    let mut families: Vec<Family> = Vec::new();
    for (pi, p) in panels.iter().enumerate() {
        let Some((frame, arm)) = family_key(p) else {
            continue;
        };
        let found = families.iter_mut().find(|f| {
            let same_axis = f.frame.x_axis.dot(frame.x_axis) > 0.995
                && f.frame.z_axis.dot(frame.z_axis).abs() > 0.95;
            let same_side = !arm || {
                let a = panels[f.panels[0]].translation.x;
                a.signum() == p.translation.x.signum()
            };
            same_axis && same_side
        });
        match found {
            Some(f) => f.panels.push(pi),
            None => families.push(Family {
                frame,
                panels: vec![pi],
            }),
        }
    }
    for f in &families {
        wrap_family(points, panels, f);
    }
}

/// Outline of a panel in the family frame: (u, s) per vertex, and its depth w.
fn outline_in_frame(p: &PanelPlacement, frame: &DMat3) -> (Vec<DVec2>, f64) {
    let inv = frame.transpose();
    let mut w = 0.0;
    let pts: Vec<DVec2> = p
        .outline
        .iter()
        .map(|q| {
            let world = p.rotation * DVec3::new(q.x, q.y, 0.0) + p.translation;
            let l = inv * world;
            w += l.z;
            DVec2::new(l.y, l.x)
        })
        .collect();
    let n = pts.len().max(1) as f64;
    (pts, w / n)
}

/// Lateral extent of a closed polygon (u, s) on the line `s = s0`, if it crosses it, with the
/// outline segments that bound it on the low and high side.
fn interval_at(poly: &[DVec2], s0: f64) -> Option<Span> {
    let n = poly.len();
    let mut sp = Span {
        lo: f64::INFINITY,
        hi: f64::NEG_INFINITY,
        lo_seg: 0,
        hi_seg: 0,
    };
    for i in 0..n {
        let a = poly[i];
        let b = poly[(i + 1) % n];
        if (a.y <= s0 && b.y > s0) || (b.y <= s0 && a.y > s0) {
            let t = (s0 - a.y) / (b.y - a.y);
            let u = a.x + t * (b.x - a.x);
            if u < sp.lo {
                sp.lo = u;
                sp.lo_seg = i;
            }
            if u > sp.hi {
                sp.hi = u;
                sp.hi_seg = i;
            }
        }
    }
    (sp.lo < sp.hi).then_some(sp)
}

/// A panel's lateral extent at one height and the outline segments at its two ends.
#[derive(Debug, Clone, Copy)]
struct Span {
    lo: f64,
    hi: f64,
    lo_seg: usize,
    hi_seg: usize,
}

/// Per-bin tube parameters of one panel: axis position u, girth.
#[derive(Debug, Clone, Copy)]
struct Tube {
    axis_u: f64,
    girth: f64,
    /// Both sides of the tube are seams between front and back at this height.
    closed: bool,
    /// Arc length from the front (back) centre of a point is `u + arc_offset`.
    arc_offset: f64,
}

/// Merged intervals of one side at one height.
struct Merged {
    lo: f64,
    hi: f64,
    /// Sum of the members' widths (without the gaps between them).
    width: f64,
    /// Member panels and `start - lo` (their start along the side, laid end to end).
    members: Vec<(usize, f64)>,
    lo_closed: bool,
    hi_closed: bool,
    /// Panel and outline segment at the high end.
    hi_end: (usize, usize),
}

fn wrap_family(points: &mut [DVec3], panels: &[PanelPlacement], fam: &Family) {
    let outlines: Vec<(Vec<DVec2>, f64)> = fam
        .panels
        .iter()
        .map(|&pi| outline_in_frame(&panels[pi], &fam.frame))
        .collect();
    let w_min = outlines.iter().map(|o| o.1).fold(f64::INFINITY, f64::min);
    let w_max = outlines
        .iter()
        .map(|o| o.1)
        .fold(f64::NEG_INFINITY, f64::max);
    let w_c = 0.5 * (w_min + w_max);
    let front: Vec<bool> = outlines.iter().map(|o| o.1 >= w_c).collect();
    let s_min = outlines
        .iter()
        .flat_map(|o| o.0.iter().map(|p| p.y))
        .fold(f64::INFINITY, f64::min);
    let s_max = outlines
        .iter()
        .flat_map(|o| o.0.iter().map(|p| p.y))
        .fold(f64::NEG_INFINITY, f64::max);
    if s_max.partial_cmp(&s_min) != Some(std::cmp::Ordering::Greater) {
        return;
    }
    // a family kilometres long (a damaged translation or unit) is left unwrapped rather than
    // binned: the bin count would otherwise be unbounded
    let span_bins = (s_max - s_min) / BIN_CM;
    if span_bins.is_nan() || span_bins > MAX_WRAP_BINS {
        return;
    }
    let nbins = span_bins.ceil() as usize + 1;
    let s_of = |b: usize| s_min + (b as f64 + 0.5) * BIN_CM;
    let np = fam.panels.len();
    // family-local index of each global panel index
    let local = |g: usize| fam.panels.iter().position(|&x| x == g);
    // does outline segment `seg` of local panel `i` join the other side (front <-> back)?
    let side_seam = |i: usize, seg: usize| -> bool {
        panels[fam.panels[i]]
            .stitched_to
            .get(seg)
            .copied()
            .flatten()
            .and_then(local)
            .is_some_and(|j| front[j] != front[i])
    };
    let mut tubes: Vec<Vec<Option<Tube>>> = vec![vec![None; nbins]; np];
    #[allow(clippy::needless_range_loop)]
    for b in 0..nbins {
        let s0 = s_of(b).min(s_max - 1e-6);
        let iv: Vec<Option<Span>> = outlines.iter().map(|o| interval_at(&o.0, s0)).collect();
        // merged intervals per side: (lo, hi, member panels, lo closed, hi closed)
        let mut sides: [Vec<Merged>; 2] = [Vec::new(), Vec::new()];
        for (k, side) in sides.iter_mut().enumerate() {
            let mut list: Vec<(Span, usize)> = (0..np)
                .filter(|&i| front[i] == (k == 0))
                .filter_map(|i| iv[i].map(|sp| (sp, i)))
                .collect();
            list.sort_by(|a, b| a.0.lo.total_cmp(&b.0.lo));
            for (sp, i) in list {
                let lo_closed = side_seam(i, sp.lo_seg);
                let hi_closed = side_seam(i, sp.hi_seg);
                let joins = |m: &Merged| {
                    let (hp, hs) = m.hi_end;
                    (sp.lo <= m.hi + MERGE_GAP_CM && !m.hi_closed && !lo_closed)
                        || panels[fam.panels[hp]]
                            .stitched_to
                            .get(hs)
                            .copied()
                            .flatten()
                            == Some(fam.panels[i])
                        || panels[fam.panels[i]]
                            .stitched_to
                            .get(sp.lo_seg)
                            .copied()
                            .flatten()
                            == Some(fam.panels[hp])
                };
                match side.last_mut() {
                    Some(last) if joins(last) => {
                        let start = if sp.lo < last.hi {
                            last.width - (last.hi - sp.lo)
                        } else {
                            last.width
                        };
                        last.width = last.width.max(start + sp.hi - sp.lo);
                        if sp.hi > last.hi {
                            last.hi = sp.hi;
                            last.hi_closed = hi_closed;
                            last.hi_end = (i, sp.hi_seg);
                        }
                        last.members.push((i, start - sp.lo));
                    }
                    _ => side.push(Merged {
                        lo: sp.lo,
                        hi: sp.hi,
                        width: sp.hi - sp.lo,
                        members: vec![(i, -sp.lo)],
                        lo_closed,
                        hi_closed,
                        hi_end: (i, sp.hi_seg),
                    }),
                }
            }
        }
        // groups: connected components of overlapping front/back intervals.
        let [fr, bk] = &sides;
        let nf = fr.len();
        let total = nf + bk.len();
        let mut group: Vec<usize> = (0..total).collect();
        fn root(g: &mut [usize], mut x: usize) -> usize {
            while g[x] != x {
                g[x] = g[g[x]];
                x = g[x];
            }
            x
        }
        for (i, f) in fr.iter().enumerate() {
            for (j, k) in bk.iter().enumerate() {
                let overlap = f.hi.min(k.hi) - f.lo.max(k.lo);
                if overlap > -MERGE_GAP_CM {
                    let (ra, rb) = (root(&mut group, i), root(&mut group, nf + j));
                    group[ra.max(rb)] = ra.min(rb);
                }
            }
        }
        for g in 0..total {
            if root(&mut group, g) != g {
                continue;
            }
            let members: Vec<usize> = (0..total).filter(|&x| root(&mut group, x) == g).collect();
            let mut width = [0.0f64; 2];
            let mut count = [0usize; 2];
            // per side: (lo, lo closed, hi, hi closed)
            let mut ext = [(f64::INFINITY, false, f64::NEG_INFINITY, false); 2];
            for &m in &members {
                let (side, iv) = if m < nf {
                    (0, &fr[m])
                } else {
                    (1, &bk[m - nf])
                };
                width[side] += iv.width;
                count[side] += 1;
                if iv.lo < ext[side].0 {
                    ext[side].0 = iv.lo;
                    ext[side].1 = iv.lo_closed;
                }
                if iv.hi > ext[side].2 {
                    ext[side].2 = iv.hi;
                    ext[side].3 = iv.hi_closed;
                }
            }
            let one_sided = width[0] == 0.0 || width[1] == 0.0;
            let (axis_u, girth, closed) = if one_sided {
                let e = if width[1] == 0.0 { ext[0] } else { ext[1] };
                (0.5 * (e.0 + e.2), 2.0 * (width[0] + width[1]), false)
            } else {
                (
                    0.25 * (ext[0].0 + ext[0].2 + ext[1].0 + ext[1].2),
                    width[0] + width[1],
                    (ext[0].1 || ext[1].1) && (ext[0].3 || ext[1].3),
                )
            };
            for &m in &members {
                let (side, iv) = if m < nf {
                    (0, &fr[m])
                } else {
                    (1, &bk[m - nf])
                };
                for &(i, off) in &iv.members {
                    // arc = u + arc_offset: the side's panels laid end to end (gaps between
                    // panels sewn together removed), centred on the axis; a side made of
                    // several separate pieces keeps the geometric offsets.
                    let arc_offset = if count[side] == 1 {
                        off - 0.5 * iv.width
                    } else {
                        -axis_u
                    };
                    tubes[i][b] = Some(Tube {
                        axis_u,
                        girth,
                        closed,
                        arc_offset,
                    });
                }
            }
        }
    }
    // 3. fill, floor and smooth per panel.
    let half = (SMOOTH_HALF_CM / BIN_CM).round() as isize;
    let inv = fam.frame.transpose();
    for (k, &pi) in fam.panels.iter().enumerate() {
        let row = &tubes[k];
        let Some(first) = row.iter().position(|t| t.is_some()) else {
            continue;
        };
        let mut filled: Vec<Tube> = Vec::with_capacity(nbins);
        let mut last = row[first].unwrap_or(Tube {
            axis_u: 0.0,
            girth: 1.0,
            closed: false,
            arc_offset: 0.0,
        });
        for t in row {
            if let Some(t) = t {
                last = *t;
            }
            filled.push(last);
        }
        // Where the tube is open (armholes, a panel alone), hold the girth of the nearest
        // height where it is closed: the fabric there covers only part of the body's girth.
        let closed: Vec<usize> = (0..nbins)
            .filter(|&b| row[b].is_some_and(|t| t.closed))
            .collect();
        if !closed.is_empty() {
            for (b, t) in filled.iter_mut().enumerate() {
                if row[b].is_some_and(|t| t.closed) {
                    continue;
                }
                let k = closed.partition_point(|&c| c < b);
                let near = match (k.checked_sub(1).map(|i| closed[i]), closed.get(k)) {
                    (Some(l), Some(&r)) => {
                        if b - l <= r - b {
                            l
                        } else {
                            r
                        }
                    }
                    (Some(l), None) => l,
                    (None, Some(&r)) => r,
                    (None, None) => b,
                };
                if let Some(src) = row[near] {
                    t.girth = t.girth.max(src.girth);
                }
            }
        }
        let smooth: Vec<Tube> = (0..nbins as isize)
            .map(|b| {
                let (mut a, mut g, mut o, mut n) = (0.0, 0.0, 0.0, 0.0);
                for j in (b - half).max(0)..=(b + half).min(nbins as isize - 1) {
                    let t = filled[j as usize];
                    a += t.axis_u;
                    g += t.girth;
                    o += t.arc_offset;
                    n += 1.0;
                }
                Tube {
                    axis_u: a / n,
                    girth: g / n,
                    closed: true,
                    arc_offset: o / n,
                }
            })
            .collect();
        let at = |s: f64| -> Tube {
            let x = ((s - s_min) / BIN_CM - 0.5).clamp(0.0, (nbins - 1) as f64);
            let i = (x.floor() as usize).min(nbins - 1);
            let j = (i + 1).min(nbins - 1);
            let f = x - i as f64;
            Tube {
                axis_u: smooth[i].axis_u * (1.0 - f) + smooth[j].axis_u * f,
                girth: smooth[i].girth * (1.0 - f) + smooth[j].girth * f,
                closed: true,
                arc_offset: smooth[i].arc_offset * (1.0 - f) + smooth[j].arc_offset * f,
            }
        };
        let p = &panels[pi];
        let is_front = front[k];
        for q in &mut points[p.points.clone()] {
            let l = inv * *q;
            let (s, u) = (l.x, l.y);
            let t = at(s);
            let girth = t.girth * GIRTH_SLACK;
            let aspect = if !is_arm_frame(&fam.frame) {
                1.0 + (TORSO_ASPECT - 1.0) * ((girth - 50.0) / 30.0).clamp(0.0, 1.0)
            } else {
                1.0
            };
            let e = Ellipse::with_perimeter(girth, aspect);
            let arc = u + t.arc_offset;
            let (du, dw) = e.point_at_arc(arc);
            let nw = if is_front { w_c + dw } else { w_c - dw };
            *q = fam.frame * DVec3::new(s, t.axis_u + du, nw);
        }
    }
}

fn is_arm_frame(frame: &DMat3) -> bool {
    frame.x_axis.y.abs() < 0.9
}

/// An ellipse centred at the origin with semi-axes `a` (lateral) and `b` (depth) and an arc
/// length table from the point `(0, b)`.
struct Ellipse {
    a: f64,
    b: f64,
    /// Cumulative arc length at angles `δ = k * π / N`, k = 0..=N, from (0, b) toward (+a, 0).
    table: Vec<f64>,
}

const TABLE_N: usize = 256;

impl Ellipse {
    fn new(a: f64, b: f64) -> Ellipse {
        let mut table = Vec::with_capacity(TABLE_N + 1);
        let mut acc = 0.0;
        table.push(0.0);
        let h = std::f64::consts::PI / TABLE_N as f64;
        let speed = |d: f64| (a * a * d.cos().powi(2) + b * b * d.sin().powi(2)).sqrt();
        for k in 0..TABLE_N {
            let d0 = k as f64 * h;
            // Simpson on each interval
            acc += h / 6.0 * (speed(d0) + 4.0 * speed(d0 + 0.5 * h) + speed(d0 + h));
            table.push(acc);
        }
        Ellipse { a, b, table }
    }

    /// The ellipse of perimeter `p` with `a = aspect * b`.
    fn with_perimeter(p: f64, aspect: f64) -> Ellipse {
        let unit = Ellipse::new(aspect, 1.0);
        let half = unit.table[TABLE_N];
        let b = 0.5 * p / half;
        Ellipse::new(aspect * b, b)
    }

    /// Point `(u, w)` reached after walking `arc` along the ellipse from `(0, b)`, toward +u
    /// for positive `arc`; beyond half the perimeter the walk continues on the far side.
    fn point_at_arc(&self, arc: f64) -> (f64, f64) {
        let half = self.table[TABLE_N];
        let sign = if arc < 0.0 { -1.0 } else { 1.0 };
        let mut l = arc.abs();
        let full = 2.0 * half;
        l %= full;
        let (l, mirror) = if l > half {
            (full - l, true)
        } else {
            (l, false)
        };
        let k = self.table.partition_point(|&x| x < l).clamp(1, TABLE_N);
        let (l0, l1) = (self.table[k - 1], self.table[k]);
        let f = if l1 > l0 { (l - l0) / (l1 - l0) } else { 0.0 };
        let d = (k as f64 - 1.0 + f) * std::f64::consts::PI / TABLE_N as f64;
        let u = self.a * d.sin();
        let w = self.b * d.cos();
        let u = if mirror { -u } else { u };
        (sign * u, w)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ellipse_arc_walk() {
        let c = Ellipse::with_perimeter(100.0, 1.0);
        let r = 100.0 / (2.0 * std::f64::consts::PI);
        assert!((c.b - r).abs() < 1e-6);
        let (u, w) = c.point_at_arc(25.0);
        assert!((u - r).abs() < 1e-3 && w.abs() < 1e-3, "{u} {w}");
        let (u, w) = c.point_at_arc(-50.0);
        assert!(u.abs() < 1e-3 && (w + r).abs() < 1e-3, "{u} {w}");
        let e = Ellipse::with_perimeter(100.0, 1.35);
        let (u, _) = e.point_at_arc(25.0);
        assert!((u - e.a).abs() < 1e-3);
    }

    #[test]
    fn front_and_back_rectangles_close_into_a_tube() {
        // front panel u in [-10, 20] at w = +20, back u in [-15, 15] at w = -20 (60 + 30)
        let rect = |x0: f64, x1: f64| {
            vec![
                DVec2::new(x0, 0.0),
                DVec2::new(x1, 0.0),
                DVec2::new(x1, 30.0),
                DVec2::new(x0, 30.0),
            ]
        };
        let panels = vec![
            PanelPlacement {
                outline: rect(-10.0, 20.0),
                rotation: DMat3::IDENTITY,
                translation: DVec3::new(0.0, 100.0, 20.0),
                arm: false,
                points: 0..2,
                stitched_to: vec![None, Some(1), None, Some(1)],
            },
            PanelPlacement {
                outline: rect(-15.0, 15.0),
                rotation: DMat3::IDENTITY,
                translation: DVec3::new(0.0, 100.0, -20.0),
                arm: false,
                points: 2..4,
                stitched_to: vec![None, Some(0), None, Some(0)],
            },
        ];
        // right side seam: front (20, 115), back (15, 115); left: front (-10), back (-15)
        let mut pts = vec![
            DVec3::new(20.0, 115.0, 20.0),
            DVec3::new(-10.0, 115.0, 20.0),
            DVec3::new(15.0, 115.0, -20.0),
            DVec3::new(-15.0, 115.0, -20.0),
        ];
        wrap_panels(&mut pts, &panels);
        let slack = (GIRTH_SLACK - 1.0) * 60.0;
        assert!(pts[0].distance(pts[2]) < slack, "{} {}", pts[0], pts[2]);
        assert!(pts[1].distance(pts[3]) < slack, "{} {}", pts[1], pts[3]);
        assert!((pts[0].y - 115.0).abs() < 1e-9);
    }
}
