//! Sleeves turned onto the avatar's arms: a pattern places its sleeves for the pose it was made
//! for (GarmentCode's: arms about 45 degrees down), so on a body in another pose (a T-pose) the
//! wrapped sleeve tube starts under the arm instead of around it, and the simulation folds it
//! into the armpit. Before the body-aware fit ([`super::fit`]), each side's sleeve tube is turned
//! about its inner end onto the axis of the arm it is placed beside, and moved across so that
//! its inner end lies on that axis.
//!
//! The sleeve's axis is its pre-wrap axis (the panel's placed length direction, which the wrap
//! keeps: a short sleeve's points alone do not tell its length from its girth). The arm is read
//! off the body mesh: the vertices above the legs and farther out than the sleeve's inner end,
//! then those within the sleeve's length (at least [`MIN_ARM_SPAN_M`]) of it; its axis is their
//! principal direction. A sleeve within [`ALIGNED_DEG`] of its arm is left where the pattern
//! put it.

use glam::{Mat3, Quat, Vec3};

/// A sleeve whose axis is within this angle of its arm's is left alone, degrees. Measured with
/// the default drape (600 frames) of the GarmentCode t-shirt on the MakeHuman female, whose
/// sleeves are 15 degrees off: turned, the p99 strain went from 0.241 to 0.297 and the
/// overstretched edges from 27 to 98, so a small misalignment is better left to the drape.
/// The GarmentCode shirt's sleeves on the MakeHuman bodies are 42-44 degrees off (turned: the
/// largest strain fell from 10.2 to 3.2 on the male and from 8.0 to 1.3 on the female), a
/// T-pose's 45-52 (the bundled T-posed mannequin with our t-shirt and the GarmentCode shirt
/// and t-shirt).
pub const ALIGNED_DEG: f32 = 20.0;
/// Arm vertices start this far (laterally) beyond the sleeve's inner end, metres: the shoulder
/// and the side of the torso are not the arm.
const ARM_START_M: f32 = 0.03;
/// The stretch of arm whose axis a sleeve is turned onto is at least this long, metres (a
/// short sleeve's own length would take in the shoulder's bulge).
pub const MIN_ARM_SPAN_M: f32 = 0.25;
/// Least body vertices that make an arm (fewer: the avatar has no arm there, nothing is done).
const MIN_ARM_VERTICES: usize = 30;
/// Vertices above this fraction of the body's height may be arm vertices (the legs are below).
const ARM_MIN_HEIGHT_FRAC: f32 = 0.45;

/// What [`align_sleeves`] did to one side's sleeve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SleeveTurn {
    /// −1 for the sleeve at negative x, +1 for the one at positive x.
    pub side: f32,
    /// Angle between the sleeve's axis and its arm's before the turn, degrees.
    pub angle_deg: f32,
    /// True when the sleeve was turned (the angle was over [`ALIGNED_DEG`]).
    pub turned: bool,
}

/// `v` or `-v`, whichever points away from the body on `side` (the sign of x).
fn outward(side: f32, v: Vec3) -> Vec3 {
    if side * v.x < 0.0 {
        -v
    } else {
        v
    }
}

/// Centroid and unit principal direction (largest spread) of `pts`; `None` when fewer than two.
fn principal_axis(pts: &[Vec3]) -> Option<(Vec3, Vec3)> {
    if pts.len() < 2 {
        return None;
    }
    let c = pts.iter().copied().sum::<Vec3>() / pts.len() as f32;
    let mut cov = Mat3::ZERO;
    for p in pts {
        let d = *p - c;
        cov += Mat3::from_cols(d * d.x, d * d.y, d * d.z);
    }
    // power iteration from the largest diagonal direction
    let diag = [cov.x_axis.x, cov.y_axis.y, cov.z_axis.z];
    let k = (0..3)
        .max_by(|&a, &b| diag[a].total_cmp(&diag[b]))
        .unwrap_or(0);
    let mut v = Vec3::AXES[k];
    for _ in 0..64 {
        let next = (cov * v).try_normalize()?;
        v = next;
    }
    Some((c, v))
}

/// Turns each side's sleeve panels (`sleeve_axes[panel]` is `Some(axis)`; panels per vertex in
/// `panel_of_vertex`) onto the arm of `body_positions` beside it, and their axes with them; see
/// the module docs. Returns what was found per side that has a sleeve and an arm.
pub fn align_sleeves(
    positions: &mut [Vec3],
    panel_of_vertex: &[u16],
    sleeve_axes: &mut [Option<Vec3>],
    body_positions: &[Vec3],
) -> Vec<SleeveTurn> {
    let mut out = Vec::new();
    if sleeve_axes.iter().all(Option::is_none) || body_positions.is_empty() {
        return out;
    }
    let body = crate::mesh::Aabb::from_points(body_positions);
    let centre_x = body.center().x;
    let min_y = body.min.y + ARM_MIN_HEIGHT_FRAC * (body.max.y - body.min.y);
    for side in [-1.0f32, 1.0] {
        let axis_of = |i: usize| {
            panel_of_vertex
                .get(i)
                .and_then(|&k| sleeve_axes.get(k as usize))
                .copied()
                .flatten()
        };
        let idx: Vec<usize> = (0..positions.len())
            .filter(|&i| axis_of(i).is_some() && side * (positions[i].x - centre_x) > 0.0)
            .collect();
        // the side's sleeve axis: its panels' axes, pointing away from the body, averaged over
        // the vertices
        let axis = idx
            .iter()
            .filter_map(|&i| axis_of(i))
            .map(|a| outward(side, a))
            .sum::<Vec3>();
        let Some(axis) = axis.try_normalize() else {
            continue;
        };
        let pts: Vec<Vec3> = idx.iter().map(|&i| positions[i]).collect();
        // the inner end: centroid of the innermost tenth of the sleeve along its axis
        let along: Vec<f32> = pts.iter().map(|p| p.dot(axis)).collect();
        let (a0, a1) = along
            .iter()
            .fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), &s| {
                (a.min(s), b.max(s))
            });
        let length = a1 - a0;
        let inner: Vec<Vec3> = pts
            .iter()
            .zip(&along)
            .filter(|(_, &s)| s <= a0 + 0.1 * length)
            .map(|(p, _)| *p)
            .collect();
        let pivot = inner.iter().copied().sum::<Vec3>() / inner.len().max(1) as f32;
        // the arm beside it
        let reach = side * (pivot.x - centre_x) + ARM_START_M;
        let arm: Vec<Vec3> = body_positions
            .iter()
            .copied()
            .filter(|p| p.y > min_y && side * (p.x - centre_x) > reach)
            .collect();
        let Some((_, arm_axis)) = principal_axis(&arm) else {
            continue;
        };
        let arm_axis = outward(side, arm_axis);
        // the part of the arm the sleeve covers, then its axis again
        let near: Vec<Vec3> = arm
            .iter()
            .copied()
            .filter(|p| (*p - pivot).dot(arm_axis) <= length.max(MIN_ARM_SPAN_M) + ARM_START_M)
            .collect();
        if near.len() < MIN_ARM_VERTICES {
            continue;
        }
        let Some((arm_c, arm_axis)) = principal_axis(&near) else {
            continue;
        };
        let arm_axis = outward(side, arm_axis);
        let angle_deg = axis.dot(arm_axis).clamp(-1.0, 1.0).acos().to_degrees();
        let turned = angle_deg > ALIGNED_DEG;
        if turned {
            let q = Quat::from_rotation_arc(axis, arm_axis);
            // the inner end onto the arm's axis line (moved across it only)
            let off = pivot - arm_c;
            let onto = arm_c + arm_axis * off.dot(arm_axis);
            for &i in &idx {
                positions[i] = onto + q * (positions[i] - pivot);
            }
            let panels: std::collections::BTreeSet<usize> =
                idx.iter().map(|&i| panel_of_vertex[i] as usize).collect();
            for k in panels {
                if let Some(Some(a)) = sleeve_axes.get_mut(k) {
                    *a = q * *a;
                }
            }
        }
        out.push(SleeveTurn {
            side,
            angle_deg,
            turned,
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Points on a cylinder of radius `r` from `a` along unit `d` for `len` metres.
    fn tube(a: Vec3, d: Vec3, r: f32, len: f32, n: usize) -> Vec<Vec3> {
        let u = d.any_orthonormal_vector();
        let w = d.cross(u);
        let mut v = Vec::new();
        for k in 0..n {
            let s = len * k as f32 / (n - 1) as f32;
            for j in 0..12 {
                let t = j as f32 / 12.0 * std::f32::consts::TAU;
                v.push(a + d * s + r * (u * t.cos() + w * t.sin()));
            }
        }
        v
    }

    #[test]
    fn a_sleeve_placed_down_is_turned_onto_a_horizontal_arm_and_one_along_it_is_left() {
        // a body: a torso column and two horizontal arms at 1.4 m (a T-pose)
        let mut body = tube(Vec3::new(0.0, 0.0, 0.0), Vec3::Y, 0.15, 1.7, 60);
        for side in [-1.0f32, 1.0] {
            body.extend(tube(
                Vec3::new(side * 0.18, 1.4, 0.0),
                Vec3::X * side,
                0.045,
                0.6,
                40,
            ));
        }
        // sleeves 45 degrees down from the shoulders (an A-pose pattern)
        let mut pos = Vec::new();
        let mut panel = Vec::new();
        for (k, side) in [-1.0f32, 1.0].into_iter().enumerate() {
            let d = Vec3::new(side, -1.0, 0.0).normalize();
            let t = tube(Vec3::new(side * 0.2, 1.38, 0.0), d, 0.07, 0.25, 10);
            panel.extend(std::iter::repeat_n(k as u16, t.len()));
            pos.extend(t);
        }
        let mut sleeves = [
            Some(Vec3::new(-1.0, -1.0, 0.0).normalize()),
            Some(Vec3::new(1.0, -1.0, 0.0).normalize()),
        ];
        let turns = align_sleeves(&mut pos, &panel, &mut sleeves, &body);
        assert_eq!(turns.len(), 2);
        for t in &turns {
            assert!(t.turned && (t.angle_deg - 45.0).abs() < 5.0, "{t:?}");
        }
        // every sleeve point is now around the arm: within the sleeve radius of its axis line
        for p in &pos {
            let off = Vec3::new(0.0, p.y - 1.4, p.z).length();
            assert!(off < 0.08, "{p} is {off} m from the arm's axis");
        }
        // a second pass finds them aligned and moves nothing
        let before = pos.clone();
        let again = align_sleeves(&mut pos, &panel, &mut sleeves, &body);
        assert!(again.iter().all(|t| !t.turned && t.angle_deg < ALIGNED_DEG));
        assert_eq!(pos, before);
        // no sleeve panel: nothing happens
        let mut other = before.clone();
        assert!(align_sleeves(&mut other, &panel, &mut [None, None], &body).is_empty());
        assert_eq!(other, before);
    }
}
