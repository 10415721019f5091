//! Our own parametric default mannequin: a smooth, closed, manifold tailor's dummy built from
//! measurements, so the app never needs a third-party avatar.
//!
//! The body is an implicit surface: a lofted elliptic torso plus tapered capsules and ellipsoids
//! along a skeleton, joined with polynomial smooth-min. It is polygonised with marching
//! tetrahedra (a consistent 6-tetrahedron split of every grid cube, which gives a watertight
//! 2-manifold), relaxed tangentially and projected back onto the surface, then calibrated: the
//! torso cross-sections at the chest, waist and hip heights are rescaled until the measured
//! girths match the request (within a few millimetres); the height is made exact by a final
//! vertical scale. A-pose, Y up, facing +Z, soles on y = 0, metres.

use std::collections::HashMap;
use std::path::Path;

use glam::{Mat3, Vec3};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::measure::{girth_at, CHEST_HEIGHT_FRAC, HIPS_HEIGHT_FRAC, WAIST_HEIGHT_FRAC};
use crate::mesh::TriMesh;

/// Body measurements of the mannequin. All lengths and girths in metres.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Measurements {
    /// Standing height, sole to crown, metres.
    pub height_m: f32,
    /// Chest girth at `CHEST_HEIGHT_FRAC` of the height, metres.
    pub chest_m: f32,
    /// Waist girth at `WAIST_HEIGHT_FRAC` of the height, metres.
    pub waist_m: f32,
    /// Hip girth at `HIPS_HEIGHT_FRAC` of the height, metres.
    pub hips_m: f32,
    /// Distance between the two shoulder points (where the arm joins the torso), metres.
    pub shoulder_width_m: f32,
    /// Crotch height above the floor, metres.
    pub inseam_m: f32,
    /// Shoulder joint to wrist, along the arm, metres.
    pub arm_length_m: f32,
    /// Pose of the arms: the upper arm's angle below the horizontal, degrees. 45 is the
    /// A-pose of the bundled mannequin, 0 a T-pose ([`ARM_ANGLE_RANGE_DEG`]).
    pub arm_angle_deg: f32,
}

/// Supported arm angles below the horizontal, degrees: from a T-pose to a little below the
/// A-pose (lower, the arms' surfaces would meet the torso's).
pub const ARM_ANGLE_RANGE_DEG: (f32, f32) = (0.0, 60.0);

impl Default for Measurements {
    /// A neutral, slightly male average adult: 1.72 m, chest 0.96, waist 0.82, hips 0.98.
    fn default() -> Self {
        Measurements {
            height_m: 1.72,
            chest_m: 0.96,
            waist_m: 0.82,
            hips_m: 0.98,
            shoulder_width_m: 0.40,
            inseam_m: 0.80,
            arm_length_m: 0.56,
            arm_angle_deg: 45.0,
        }
    }
}

impl Measurements {
    /// Checks that the measurements describe a plausible adult body (the builder's range).
    pub fn validate(&self) -> Result<(), String> {
        let h = self.height_m;
        let chk = |name: &str, v: f32, lo: f32, hi: f32| -> Result<(), String> {
            if v.is_finite() && (lo..=hi).contains(&v) {
                Ok(())
            } else {
                Err(format!(
                    "{name} = {v} m is outside the supported range {lo:.2}..{hi:.2} m"
                ))
            }
        };
        chk("height_m", h, 1.2, 2.3)?;
        let r = h / 1.72;
        chk("chest_m", self.chest_m, 0.70 * r, 1.40 * r)?;
        chk("waist_m", self.waist_m, 0.55 * r, 1.40 * r)?;
        chk("hips_m", self.hips_m, 0.72 * r, 1.45 * r)?;
        chk(
            "shoulder_width_m",
            self.shoulder_width_m,
            0.30 * r,
            0.52 * r,
        )?;
        chk("inseam_m", self.inseam_m, 0.42 * h, 0.50 * h)?;
        chk("arm_length_m", self.arm_length_m, 0.28 * h, 0.38 * h)?;
        let (lo, hi) = ARM_ANGLE_RANGE_DEG;
        if !(self.arm_angle_deg.is_finite() && (lo..=hi).contains(&self.arm_angle_deg)) {
            return Err(format!(
                "arm_angle_deg = {} degrees is outside the supported range {lo}..{hi} degrees",
                self.arm_angle_deg
            ));
        }
        Ok(())
    }
}

/// Polygonisation grid cell size, metres (sets the vertex count: about 20-30 k).
const CELL_M: f32 = 0.016;

/// Builds the mannequin mesh for `m` (validated first). Errors when the measurements are out of
/// range or calibration cannot meet them within 1 cm.
pub fn make_mannequin(m: &Measurements) -> Result<TriMesh, String> {
    m.validate()?;
    let targets = [m.chest_m, m.waist_m, m.hips_m];
    let fracs = [CHEST_HEIGHT_FRAC, WAIST_HEIGHT_FRAC, HIPS_HEIGHT_FRAC];
    let mut scale = [1.0f32; 3];
    // coarse iterations on a grid twice as coarse, then fine ones
    let mut best: Option<(f32, TriMesh)> = None;
    for iter in 0..7 {
        let cell = if iter < 3 { 2.0 * CELL_M } else { CELL_M };
        let body = Body::new(m, scale);
        let mesh = body.polygonise(cell, m.height_m)?;
        let g: Vec<f32> = fracs
            .iter()
            .map(|f| girth_at(&mesh, f * m.height_m))
            .collect();
        let err = g
            .iter()
            .zip(&targets)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0f32, f32::max);
        for k in 0..3 {
            if g[k] > 1e-3 {
                scale[k] *= targets[k] / g[k];
            }
        }
        if cell == CELL_M {
            if best.as_ref().is_none_or(|(e, _)| err < *e) {
                best = Some((err, mesh));
            }
            if err < 0.002 {
                break;
            }
        }
    }
    match best {
        Some((err, mesh)) if err <= 0.01 => Ok(mesh),
        Some((err, _)) => Err(format!(
            "mannequin calibration missed the girths by {:.1} cm; the measurements may be inconsistent",
            err * 100.0
        )),
        None => Err("mannequin calibration did not run".into()),
    }
}

/// Builds the mannequin for `m` and writes it to `out` as GLB (POSITION, NORMAL, indices).
pub fn make_mannequin_glb(m: &Measurements, out: &Path) -> Result<TriMesh, String> {
    let mesh = make_mannequin(m)?;
    crate::mesh::gltf_write::write_glb(out, &mesh, None).map_err(|e| e.to_string())?;
    Ok(mesh)
}

// ---------------------------------------------------------------------------------------------
// implicit body

/// Polynomial smooth minimum with blend radius `k` (metres).
fn smin(a: f32, b: f32, k: f32) -> f32 {
    let h = (k - (a - b).abs()).max(0.0) / k;
    a.min(b) - h * h * k * 0.25
}

/// Polynomial smooth maximum.
fn smax(a: f32, b: f32, k: f32) -> f32 {
    -smin(-a, -b, k)
}

#[derive(Debug, Clone, Copy)]
enum Shape {
    /// Segment a-b with radius ra at a, rb at b.
    Cone { a: Vec3, b: Vec3, ra: f32, rb: f32 },
    /// Ellipsoid: centre, rotation (columns are the local axes), radii.
    Ellipsoid { c: Vec3, rot: Mat3, r: Vec3 },
}

impl Shape {
    fn eval(&self, p: Vec3) -> f32 {
        match *self {
            Shape::Cone { a, b, ra, rb } => {
                let ba = b - a;
                let t = ((p - a).dot(ba) / ba.length_squared().max(1e-12)).clamp(0.0, 1.0);
                (p - (a + t * ba)).length() - (ra + t * (rb - ra))
            }
            Shape::Ellipsoid { c, rot, r } => {
                let q = rot.transpose() * (p - c);
                let k0 = (q / r).length();
                let k1 = (q / (r * r)).length();
                if k1 < 1e-12 {
                    -r.min_element()
                } else {
                    k0 * (k0 - 1.0) / k1
                }
            }
        }
    }

    /// Conservative bounding box.
    fn bounds(&self) -> (Vec3, Vec3) {
        match *self {
            Shape::Cone { a, b, ra, rb } => {
                let r = Vec3::splat(ra.max(rb));
                (a.min(b) - r, a.max(b) + r)
            }
            Shape::Ellipsoid { c, r, .. } => {
                let m = Vec3::splat(r.max_element());
                (c - m, c + m)
            }
        }
    }
}

/// A part joined to the body with its own blend radius.
#[derive(Debug, Clone, Copy)]
struct Part {
    shape: Shape,
    k: f32,
}

/// Torso cross-section control: height, half-width, half-depth, centre z (metres).
#[derive(Debug, Clone, Copy)]
struct Section {
    y: f32,
    a: f32,
    b: f32,
    c: f32,
}

/// Elliptic loft through sections with rounded caps at both ends.
#[derive(Debug, Clone)]
struct Loft {
    ys: Vec<f32>,
    a: Vec<f32>,
    b: Vec<f32>,
    c: Vec<f32>,
    cap_bottom: f32,
    cap_top: f32,
}

/// Monotone cubic (Fritsch-Carlson) interpolation of (xs, ys) at x, clamped at the ends.
fn pchip(xs: &[f32], ys: &[f32], x: f32) -> f32 {
    let n = xs.len().min(ys.len());
    if n == 0 {
        return 0.0;
    }
    if n == 1 || x <= xs[0] {
        return ys[0];
    }
    if x >= xs[n - 1] {
        return ys[n - 1];
    }
    let mut i = 0;
    while i + 2 < n && x > xs[i + 1] {
        i += 1;
    }
    let slope = |j: usize| (ys[j + 1] - ys[j]) / (xs[j + 1] - xs[j]);
    let tangent = |j: usize| -> f32 {
        if j == 0 {
            return slope(0);
        }
        if j == n - 1 {
            return slope(n - 2);
        }
        let (s0, s1) = (slope(j - 1), slope(j));
        if s0 * s1 <= 0.0 {
            0.0
        } else {
            let (h0, h1) = (xs[j] - xs[j - 1], xs[j + 1] - xs[j]);
            let w1 = 2.0 * h1 + h0;
            let w2 = h1 + 2.0 * h0;
            (w1 + w2) / (w1 / s0 + w2 / s1)
        }
    };
    let h = xs[i + 1] - xs[i];
    let t = (x - xs[i]) / h;
    let (m0, m1) = (tangent(i) * h, tangent(i + 1) * h);
    let (t2, t3) = (t * t, t * t * t);
    (2.0 * t3 - 3.0 * t2 + 1.0) * ys[i]
        + (t3 - 2.0 * t2 + t) * m0
        + (-2.0 * t3 + 3.0 * t2) * ys[i + 1]
        + (t3 - t2) * m1
}

impl Loft {
    fn new(sections: &[Section], cap_bottom: f32, cap_top: f32) -> Loft {
        Loft {
            ys: sections.iter().map(|s| s.y).collect(),
            a: sections.iter().map(|s| s.a).collect(),
            b: sections.iter().map(|s| s.b).collect(),
            c: sections.iter().map(|s| s.c).collect(),
            cap_bottom,
            cap_top,
        }
    }

    fn eval(&self, p: Vec3) -> f32 {
        let (Some(&y0), Some(&y1)) = (self.ys.first(), self.ys.last()) else {
            return 1.0;
        };
        let yc = p.y.clamp(y0, y1);
        let mut a = pchip(&self.ys, &self.a, yc);
        let mut b = pchip(&self.ys, &self.b, yc);
        let c = pchip(&self.ys, &self.c, yc);
        // elliptic caps beyond the end sections
        let shrink = if p.y < y0 {
            let u = (y0 - p.y) / self.cap_bottom;
            (1.0 - u * u).max(0.0).sqrt()
        } else if p.y > y1 {
            let u = (p.y - y1) / self.cap_top;
            (1.0 - u * u).max(0.0).sqrt()
        } else {
            1.0
        };
        let q = glam::Vec2::new(p.x, p.z - c);
        if shrink <= 1e-3 {
            // beyond the tip: distance to the tip point
            let tip_y = if p.y < y0 {
                y0 - self.cap_bottom
            } else {
                y1 + self.cap_top
            };
            return (q.length_squared() + (p.y - tip_y).powi(2))
                .sqrt()
                .max(1e-4);
        }
        a *= shrink;
        b *= shrink;
        let r = glam::Vec2::new(q.x / a, q.y / b).length();
        if r < 1e-6 {
            return -a.min(b);
        }
        q.length() * (1.0 - 1.0 / r)
    }

    fn bounds(&self) -> (Vec3, Vec3) {
        let am = self.a.iter().copied().fold(0.0f32, f32::max);
        let bm = self.b.iter().copied().fold(0.0f32, f32::max);
        let cmin = self.c.iter().copied().fold(f32::INFINITY, f32::min);
        let cmax = self.c.iter().copied().fold(f32::NEG_INFINITY, f32::max);
        let y0 = self.ys.first().copied().unwrap_or(0.0) - self.cap_bottom;
        let y1 = self.ys.last().copied().unwrap_or(0.0) + self.cap_top;
        (Vec3::new(-am, y0, cmin - bm), Vec3::new(am, y1, cmax + bm))
    }
}

/// The implicit body: negative inside, positive outside, roughly a distance in metres.
#[derive(Debug, Clone)]
struct Body {
    torso: Loft,
    parts: Vec<Part>,
}

/// Ramanujan's ellipse perimeter.
fn ellipse_perimeter(a: f32, b: f32) -> f32 {
    std::f32::consts::PI * (3.0 * (a + b) - ((3.0 * a + b) * (a + 3.0 * b)).sqrt())
}

/// Half-width of an ellipse with depth/width ratio `q` and perimeter `g`.
fn half_width_for(g: f32, q: f32) -> f32 {
    g / ellipse_perimeter(1.0, q)
}

fn ellipsoid(c: Vec3, axes: [Vec3; 3], r: Vec3, k: f32) -> Part {
    Part {
        shape: Shape::Ellipsoid {
            c,
            rot: Mat3::from_cols(axes[0], axes[1], axes[2]),
            r,
        },
        k,
    }
}

fn cone(a: Vec3, b: Vec3, ra: f32, rb: f32, k: f32) -> Part {
    Part {
        shape: Shape::Cone { a, b, ra, rb },
        k,
    }
}

impl Body {
    /// Lays out the skeleton and shapes for `m`; `scale` multiplies the chest, waist and hip
    /// cross-sections (the calibration unknowns).
    fn new(m: &Measurements, scale: [f32; 3]) -> Body {
        let h = m.height_m;
        let s = h / 1.72; // proportional length scale
        let hip_f = (m.hips_m / 0.98).powf(0.8);
        let chest_f = (m.chest_m / 0.96).powf(0.6);
        let (yc, yw, yh) = (
            CHEST_HEIGHT_FRAC * h,
            WAIST_HEIGHT_FRAC * h,
            HIPS_HEIGHT_FRAC * h,
        );
        let crotch = m.inseam_m;
        // torso sections: depth/width ratio and centre z are proportions of the default body
        let ac = half_width_for(m.chest_m, 0.68) * scale[0];
        let aw = half_width_for(m.waist_m, 0.75) * scale[1];
        let ah = half_width_for(m.hips_m, 0.70) * 0.93 * scale[2];
        let x_sh = 0.5 * m.shoulder_width_m - 0.02 * s;
        let y_sh = 0.805 * h;
        let sections = [
            Section {
                y: crotch + 0.055 * s,
                a: ah * 0.86,
                b: ah * 0.64,
                c: -0.005 * s,
            },
            Section {
                y: yh,
                a: ah,
                b: ah * 0.70,
                c: -0.012 * s,
            },
            Section {
                y: 0.5 * (yh + yw),
                a: 0.5 * (ah + aw) * 0.97,
                b: 0.5 * (ah * 0.70 + aw * 0.75) * 0.97,
                c: -0.004 * s,
            },
            Section {
                y: yw,
                a: aw,
                b: aw * 0.75,
                c: 0.0,
            },
            Section {
                y: 0.5 * (yw + yc),
                a: 0.5 * (aw + ac),
                b: 0.5 * (aw * 0.75 + ac * 0.68),
                c: 0.006 * s,
            },
            Section {
                y: yc,
                a: ac,
                b: ac * 0.68,
                c: 0.012 * s,
            },
            Section {
                y: 0.765 * h,
                a: ac * 0.97,
                b: ac * 0.64,
                c: 0.008 * s,
            },
            Section {
                y: 0.790 * h,
                a: ac * 0.84,
                b: ac * 0.60,
                c: -0.004 * s,
            },
            Section {
                y: 0.815 * h,
                a: ac * 0.55,
                b: ac * 0.45,
                c: -0.012 * s,
            },
        ];
        let torso = Loft::new(&sections, 0.06 * s, 0.035 * s);
        let mut parts = Vec::new();
        // neck and head
        let neck_base = Vec3::new(0.0, 0.815 * h, -0.022 * s);
        let neck_top = Vec3::new(0.0, 0.905 * h, -0.008 * s);
        parts.push(cone(neck_base, neck_top, 0.062 * s, 0.056 * s, 0.07 * s));
        let head_r = Vec3::new(0.077, 0.113, 0.097) * s;
        let head_c = Vec3::new(0.0, h - head_r.y, 0.010 * s);
        parts.push(ellipsoid(
            head_c,
            [Vec3::X, Vec3::Y, Vec3::Z],
            head_r,
            0.03 * s,
        ));
        // jaw / chin
        parts.push(ellipsoid(
            head_c + Vec3::new(0.0, -0.075, 0.030) * s,
            [Vec3::X, Vec3::Y, Vec3::Z],
            Vec3::new(0.058, 0.050, 0.066) * s,
            0.035 * s,
        ));
        // shoulder girdle and deltoids
        for side in [-1.0f32, 1.0] {
            let sh = Vec3::new(side * x_sh, y_sh, -0.012 * s);
            parts.push(cone(
                Vec3::new(0.0, y_sh + 0.04 * s, -0.02 * s),
                sh,
                0.050 * s * chest_f,
                0.048 * s * chest_f,
                0.08 * s,
            ));
            parts.push(Part {
                shape: Shape::Cone {
                    a: sh,
                    b: sh,
                    ra: 0.052 * s * chest_f,
                    rb: 0.052 * s * chest_f,
                },
                k: 0.03 * s,
            });
            // arm in A-pose: 45 degrees down, slightly forward, elbow slightly bent forward;
            // another pose raises (or lowers) the whole arm about the shoulder's forward axis
            let raise = glam::Quat::from_rotation_z(side * (45.0 - m.arm_angle_deg).to_radians());
            let dir_up = raise * Vec3::new(side * 0.70, -0.70, 0.10).normalize();
            let elbow = sh + dir_up * (0.54 * m.arm_length_m);
            let dir_lo = raise * Vec3::new(side * 0.68, -0.70, 0.20).normalize();
            let wrist = elbow + dir_lo * (0.46 * m.arm_length_m);
            let r_arm = 0.047 * s * chest_f;
            parts.push(cone(sh, elbow, r_arm, 0.037 * s, 0.03 * s));
            let fore_mid = elbow + dir_lo * (0.12 * m.arm_length_m);
            parts.push(cone(elbow, fore_mid, 0.037 * s, 0.040 * s, 0.05 * s));
            parts.push(cone(fore_mid, wrist, 0.040 * s, 0.027 * s, 0.05 * s));
            // mitten hand: flat ellipsoid, palm facing the thigh
            let v = (Vec3::Z - dir_lo * dir_lo.z).normalize();
            let w = dir_lo.cross(v).normalize();
            let hand_c = wrist + dir_lo * (0.085 * s);
            parts.push(ellipsoid(
                hand_c,
                [dir_lo, v, w],
                Vec3::new(0.095, 0.046, 0.021) * s,
                0.025 * s,
            ));
            // thumb
            parts.push(cone(
                wrist + dir_lo * (0.03 * s) + v * (0.03 * s),
                wrist + dir_lo * (0.09 * s) + v * (0.05 * s) - w * (0.005 * s),
                0.014 * s,
                0.011 * s,
                0.015 * s,
            ));
            // legs: hip joint inside the pelvis, feet a little apart
            let x_hip = 0.100 * s * hip_f;
            let hip = Vec3::new(side * x_hip, crotch + 0.07 * s, 0.0);
            let ankle = Vec3::new(side * (x_hip + 0.025 * s), 0.085 * s, -0.025 * s);
            let knee = hip.lerp(ankle, 0.50) + Vec3::new(0.0, 0.0, 0.012 * s);
            parts.push(cone(hip, knee, 0.084 * s * hip_f, 0.054 * s, 0.05 * s));
            let calf = knee.lerp(ankle, 0.32) + Vec3::new(0.0, 0.0, -0.012 * s);
            parts.push(cone(knee, calf, 0.051 * s, 0.055 * s, 0.07 * s));
            parts.push(cone(calf, ankle, 0.055 * s, 0.034 * s, 0.06 * s));
            // buttock
            parts.push(ellipsoid(
                Vec3::new(side * 0.062 * s * hip_f, crotch + 0.085 * s, -0.055 * s),
                [Vec3::X, Vec3::Y, Vec3::Z],
                Vec3::new(0.080, 0.095, 0.070) * s * hip_f,
                0.04 * s,
            ));
            // foot: forward along +Z, flat sole (cut by the floor below)
            let fx = ankle.x + side * 0.005 * s;
            parts.push(ellipsoid(
                Vec3::new(fx, 0.036 * s, ankle.z + 0.065 * s),
                [Vec3::X, Vec3::Y, Vec3::Z],
                Vec3::new(0.047, 0.046, 0.128) * s,
                0.035 * s,
            ));
        }
        Body { torso, parts }
    }

    fn eval(&self, p: Vec3) -> f32 {
        let mut f = self.torso.eval(p);
        for part in &self.parts {
            f = smin(f, part.shape.eval(p), part.k);
        }
        // flat soles on the floor
        smax(f, -p.y, 0.006)
    }

    fn gradient(&self, p: Vec3) -> Vec3 {
        let e = 4e-4;
        Vec3::new(
            self.eval(p + Vec3::X * e) - self.eval(p - Vec3::X * e),
            self.eval(p + Vec3::Y * e) - self.eval(p - Vec3::Y * e),
            self.eval(p + Vec3::Z * e) - self.eval(p - Vec3::Z * e),
        ) / (2.0 * e)
    }

    fn bounds(&self) -> (Vec3, Vec3) {
        let (mut lo, mut hi) = self.torso.bounds();
        for p in &self.parts {
            let (a, b) = p.shape.bounds();
            lo = lo.min(a);
            hi = hi.max(b);
        }
        (lo.max(Vec3::new(f32::MIN, -0.01, f32::MIN)), hi)
    }

    /// Moves `p` onto the zero set along the gradient (Newton steps).
    fn project(&self, mut p: Vec3) -> Vec3 {
        for _ in 0..3 {
            let f = self.eval(p);
            let g = self.gradient(p);
            let g2 = g.length_squared();
            if g2 < 1e-8 || f.abs() < 1e-6 {
                break;
            }
            let step = f / g2 * g;
            // never jump far: a bad gradient must not throw a vertex across the body
            let len = step.length();
            let step = if len > 0.005 {
                step * (0.005 / len)
            } else {
                step
            };
            p -= step;
        }
        p
    }

    /// Marching tetrahedra on a `cell` metre grid, cleanup, relaxation, and exact height.
    fn polygonise(&self, cell: f32, height: f32) -> Result<TriMesh, String> {
        let (lo, hi) = self.bounds();
        let lo = lo - Vec3::splat(2.0 * cell);
        let hi = hi + Vec3::splat(2.0 * cell);
        let dims = ((hi - lo) / cell).ceil().as_uvec3() + glam::UVec3::ONE;
        let (nx, ny, nz) = (dims.x as usize, dims.y as usize, dims.z as usize);
        if nx * ny * nz > 40_000_000 {
            return Err("mannequin grid too large".into());
        }
        let idx = |i: usize, j: usize, k: usize| (k * ny + j) * nx + i;
        let grid_p =
            |i: usize, j: usize, k: usize| lo + Vec3::new(i as f32, j as f32, k as f32) * cell;
        let values: Vec<f32> = (0..nz)
            .into_par_iter()
            .flat_map_iter(|k| {
                let mut slab = Vec::with_capacity(nx * ny);
                for j in 0..ny {
                    for i in 0..nx {
                        let v = self.eval(grid_p(i, j, k));
                        // no value exactly on the surface: keeps the output manifold
                        slab.push(if v == 0.0 { 1e-7 } else { v });
                    }
                }
                slab
            })
            .collect();
        // corners of a cube as (di, dj, dk); Freudenthal split into 6 tetrahedra along 0-7
        const CORNER: [[usize; 3]; 8] = [
            [0, 0, 0],
            [1, 0, 0],
            [0, 1, 0],
            [1, 1, 0],
            [0, 0, 1],
            [1, 0, 1],
            [0, 1, 1],
            [1, 1, 1],
        ];
        const TETS: [[usize; 4]; 6] = [
            [0, 1, 3, 7],
            [0, 1, 5, 7],
            [0, 2, 3, 7],
            [0, 2, 6, 7],
            [0, 4, 5, 7],
            [0, 4, 6, 7],
        ];
        let mut edge_vert: HashMap<(u32, u32), u32> = HashMap::new();
        let mut positions: Vec<Vec3> = Vec::new();
        let mut triangles: Vec<[u32; 3]> = Vec::new();
        for k in 0..nz - 1 {
            for j in 0..ny - 1 {
                for i in 0..nx - 1 {
                    let gi: [usize; 8] = CORNER.map(|c| idx(i + c[0], j + c[1], k + c[2]));
                    let v: [f32; 8] = gi.map(|g| values[g]);
                    if v.iter().all(|&x| x > 0.0) || v.iter().all(|&x| x < 0.0) {
                        continue;
                    }
                    let gp: [Vec3; 8] = CORNER.map(|c| grid_p(i + c[0], j + c[1], k + c[2]));
                    for t in TETS {
                        let inside: Vec<usize> =
                            t.iter().copied().filter(|&c| v[c] < 0.0).collect();
                        let outside: Vec<usize> =
                            t.iter().copied().filter(|&c| v[c] >= 0.0).collect();
                        if inside.is_empty() || outside.is_empty() {
                            continue;
                        }
                        let mut vert = |a: usize, b: usize| -> u32 {
                            let (ga, gb) = (gi[a] as u32, gi[b] as u32);
                            let key = (ga.min(gb), ga.max(gb));
                            *edge_vert.entry(key).or_insert_with(|| {
                                let t = (v[a] / (v[a] - v[b])).clamp(0.02, 0.98);
                                positions.push(gp[a] + t * (gp[b] - gp[a]));
                                (positions.len() - 1) as u32
                            })
                        };
                        let cin = inside.iter().map(|&c| gp[c]).sum::<Vec3>() / inside.len() as f32;
                        let cout =
                            outside.iter().map(|&c| gp[c]).sum::<Vec3>() / outside.len() as f32;
                        let outward = cout - cin;
                        let mut emit = |tri: [u32; 3], positions: &Vec<Vec3>| {
                            let [a, b, c] = tri.map(|x| positions[x as usize]);
                            if (b - a).cross(c - a).dot(outward) < 0.0 {
                                triangles.push([tri[0], tri[2], tri[1]]);
                            } else {
                                triangles.push(tri);
                            }
                        };
                        match (inside.len(), outside.len()) {
                            (1, 3) => {
                                let a = inside[0];
                                let tri = [
                                    vert(a, outside[0]),
                                    vert(a, outside[1]),
                                    vert(a, outside[2]),
                                ];
                                emit(tri, &positions);
                            }
                            (3, 1) => {
                                let a = outside[0];
                                let tri =
                                    [vert(inside[0], a), vert(inside[1], a), vert(inside[2], a)];
                                emit(tri, &positions);
                            }
                            _ => {
                                let (a, b) = (inside[0], inside[1]);
                                let (c, d) = (outside[0], outside[1]);
                                let q = [vert(a, c), vert(a, d), vert(b, d), vert(b, c)];
                                emit([q[0], q[1], q[2]], &positions);
                                emit([q[0], q[2], q[3]], &positions);
                            }
                        }
                    }
                }
            }
        }
        let (positions, triangles) = largest_component(positions, triangles);
        if triangles.is_empty() {
            return Err("mannequin polygonisation produced no surface".into());
        }
        let positions = self.relax(positions, &triangles, 10);
        // exact height, soles on y = 0
        let (ymin, ymax) = positions
            .iter()
            .fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), p| {
                (a.min(p.y), b.max(p.y))
            });
        let sy = height / (ymax - ymin).max(1e-6);
        let positions = positions
            .into_iter()
            .map(|p| Vec3::new(p.x, (p.y - ymin) * sy, p.z))
            .collect();
        Ok(TriMesh::new(positions, triangles))
    }

    /// Tangential Laplacian relaxation with projection back onto the surface.
    fn relax(&self, mut pos: Vec<Vec3>, tris: &[[u32; 3]], iters: usize) -> Vec<Vec3> {
        let n = pos.len();
        let mut nbr: Vec<Vec<u32>> = vec![Vec::new(); n];
        for t in tris {
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                nbr[a as usize].push(b);
                nbr[b as usize].push(a);
            }
        }
        for l in nbr.iter_mut() {
            l.sort_unstable();
            l.dedup();
        }
        pos = pos.par_iter().map(|&p| self.project(p)).collect();
        for _ in 0..iters {
            let next: Vec<Vec3> = (0..n)
                .into_par_iter()
                .map(|i| {
                    let p = pos[i];
                    let l = &nbr[i];
                    if l.is_empty() {
                        return p;
                    }
                    let avg = l.iter().map(|&j| pos[j as usize]).sum::<Vec3>() / l.len() as f32;
                    let nrm = self.gradient(p).normalize_or_zero();
                    let d = avg - p;
                    let d = d - d.dot(nrm) * nrm;
                    self.project(p + 0.6 * d)
                })
                .collect();
            pos = next;
        }
        pos
    }
}

/// Keeps the largest connected piece (by shared vertices) and drops unused vertices.
fn largest_component(pos: Vec<Vec3>, tris: Vec<[u32; 3]>) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    let n = pos.len();
    let mut parent: Vec<u32> = (0..n as u32).collect();
    fn find(p: &mut [u32], mut x: u32) -> u32 {
        while p[x as usize] != x {
            let gp = p[p[x as usize] as usize];
            p[x as usize] = gp;
            x = gp;
        }
        x
    }
    for t in &tris {
        let a = find(&mut parent, t[0]);
        for &v in &t[1..] {
            let b = find(&mut parent, v);
            if a != b {
                parent[b as usize] = a;
            }
        }
    }
    let mut count: HashMap<u32, usize> = HashMap::new();
    for t in &tris {
        *count.entry(find(&mut parent, t[0])).or_insert(0) += 1;
    }
    let Some((&root, _)) = count.iter().max_by_key(|(_, c)| **c) else {
        return (Vec::new(), Vec::new());
    };
    let mut remap = vec![u32::MAX; n];
    let mut out_pos = Vec::new();
    let mut out_tris = Vec::new();
    for t in &tris {
        if find(&mut parent, t[0]) != root {
            continue;
        }
        let nt = t.map(|v| {
            if remap[v as usize] == u32::MAX {
                remap[v as usize] = out_pos.len() as u32;
                out_pos.push(pos[v as usize]);
            }
            remap[v as usize]
        });
        out_tris.push(nt);
    }
    (out_pos, out_tris)
}
