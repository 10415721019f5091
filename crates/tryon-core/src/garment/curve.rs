//! Edge curves of a panel outline (segment, quadratic/cubic Bezier, circular arc) in absolute
//! 2D panel coordinates: evaluation, exact length and area integrals, and sampling at a target
//! spacing with a bounded chord error.
//!
//! Coordinates are whatever unit the caller passes (pattern units or metres); every function is
//! unit-agnostic except where a name says otherwise.

use super::pattern::Curvature;
use glam::DVec2;
use std::f64::consts::PI;

/// One edge as a parametric curve `t in [0, 1] -> point`, absolute coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum EdgeCurve {
    /// Straight segment `a -> b`.
    Line {
        /// Start point.
        a: DVec2,
        /// End point.
        b: DVec2,
    },
    /// Quadratic Bezier.
    Quadratic {
        /// Control points: start, control, end.
        p: [DVec2; 3],
    },
    /// Cubic Bezier.
    Cubic {
        /// Control points: start, two controls, end.
        p: [DVec2; 4],
    },
    /// Circular arc `center + radius (cos θ, sin θ)`, θ from `start_angle` over `sweep`
    /// radians (positive = counter-clockwise).
    Arc {
        /// Circle centre.
        center: DVec2,
        /// Radius (same unit as the points).
        radius: f64,
        /// Angle of the start point, radians.
        start_angle: f64,
        /// Signed angle swept, radians.
        sweep: f64,
    },
}

/// 5-point Gauss-Legendre nodes on [0, 1] and weights (exact for polynomials of degree <= 9).
const GL5: [(f64, f64); 5] = [
    (0.046_910_077_030_668_0, 0.118_463_442_528_094_5),
    (0.230_765_344_947_158_5, 0.239_314_335_249_683_2),
    (0.5, 0.284_444_444_444_444_4),
    (0.769_234_655_052_841_5, 0.239_314_335_249_683_2),
    (0.953_089_922_969_332, 0.118_463_442_528_094_5),
];

impl EdgeCurve {
    /// Builds the curve of an edge from its endpoints and its relative-frame curvature.
    /// Arcs whose radius is below half the chord (already rejected by the reader) are
    /// treated as half circles.
    pub fn new(start: DVec2, end: DVec2, curvature: &Curvature) -> EdgeCurve {
        let d = end - start;
        let n = DVec2::new(-d.y, d.x);
        let rel = |uv: [f64; 2]| start + uv[0] * d + uv[1] * n;
        match *curvature {
            Curvature::Straight => EdgeCurve::Line { a: start, b: end },
            Curvature::Quadratic(c) => EdgeCurve::Quadratic {
                p: [start, rel(c), end],
            },
            Curvature::Cubic(c1, c2) => EdgeCurve::Cubic {
                p: [start, rel(c1), rel(c2), end],
            },
            Curvature::Circle {
                radius,
                large_arc,
                right,
            } => {
                let chord = d.length();
                let half = 0.5 * chord;
                let r = radius.abs().max(half);
                let h = (r * r - half * half).max(0.0).sqrt();
                let n_hat = if chord > 0.0 { n / chord } else { DVec2::Y };
                let m = 0.5 * (start + end);
                // Small arc: centre on +n when the arc bulges right; large arc: other side.
                let side = if right != large_arc { 1.0 } else { -1.0 };
                let center = m + side * h * n_hat;
                let a0 = (start - center).to_angle();
                let small = 2.0 * (half / r).clamp(-1.0, 1.0).asin();
                let mag = if large_arc { 2.0 * PI - small } else { small };
                // Bulging right of start->end means travelling counter-clockwise.
                let sweep = if right { mag } else { -mag };
                EdgeCurve::Arc {
                    center,
                    radius: r,
                    start_angle: a0,
                    sweep,
                }
            }
        }
    }

    /// Point at parameter `t` in [0, 1].
    pub fn point(&self, t: f64) -> DVec2 {
        match *self {
            EdgeCurve::Line { a, b } => a.lerp(b, t),
            EdgeCurve::Quadratic { p } => {
                let s = 1.0 - t;
                s * s * p[0] + 2.0 * s * t * p[1] + t * t * p[2]
            }
            EdgeCurve::Cubic { p } => {
                let s = 1.0 - t;
                s * s * s * p[0]
                    + 3.0 * s * s * t * p[1]
                    + 3.0 * s * t * t * p[2]
                    + t * t * t * p[3]
            }
            EdgeCurve::Arc {
                center,
                radius,
                start_angle,
                sweep,
            } => center + radius * DVec2::from_angle(start_angle + sweep * t),
        }
    }

    /// Derivative dP/dt at `t`.
    pub fn derivative(&self, t: f64) -> DVec2 {
        match *self {
            EdgeCurve::Line { a, b } => b - a,
            EdgeCurve::Quadratic { p } => 2.0 * (1.0 - t) * (p[1] - p[0]) + 2.0 * t * (p[2] - p[1]),
            EdgeCurve::Cubic { p } => {
                let s = 1.0 - t;
                3.0 * s * s * (p[1] - p[0])
                    + 6.0 * s * t * (p[2] - p[1])
                    + 3.0 * t * t * (p[3] - p[2])
            }
            EdgeCurve::Arc {
                radius,
                start_angle,
                sweep,
                ..
            } => {
                let a = start_angle + sweep * t;
                radius * sweep * DVec2::new(-a.sin(), a.cos())
            }
        }
    }

    /// Start point.
    pub fn start(&self) -> DVec2 {
        self.point(0.0)
    }

    /// End point.
    pub fn end(&self) -> DVec2 {
        self.point(1.0)
    }

    /// True for straight segments.
    pub fn is_straight(&self) -> bool {
        matches!(self, EdgeCurve::Line { .. })
    }

    /// Exact contribution of this edge to a closed loop's signed area, `½∫(x dy − y dx)`
    /// (analytic for segments and arcs, exact Gauss-Legendre quadrature for Beziers, whose
    /// integrand is a polynomial of degree ≤ 5). Summed over a CCW loop it gives +area.
    pub fn signed_area_term(&self) -> f64 {
        match *self {
            EdgeCurve::Line { a, b } => 0.5 * a.perp_dot(b),
            EdgeCurve::Quadratic { .. } | EdgeCurve::Cubic { .. } => {
                let mut s = 0.0;
                for (t, w) in GL5 {
                    s += w * self.point(t).perp_dot(self.derivative(t));
                }
                0.5 * s
            }
            EdgeCurve::Arc {
                center,
                radius,
                start_angle,
                sweep,
            } => {
                let (a0, a1) = (start_angle, start_angle + sweep);
                0.5 * (radius * radius * sweep
                    + radius
                        * (center.x * (a1.sin() - a0.sin()) - center.y * (a1.cos() - a0.cos())))
            }
        }
    }

    /// Arc length (analytic for segments and arcs; adaptive Gauss-Legendre for Beziers,
    /// relative error far below 1e-9).
    pub fn length(&self) -> f64 {
        match *self {
            EdgeCurve::Line { a, b } => (b - a).length(),
            EdgeCurve::Arc { radius, sweep, .. } => radius * sweep.abs(),
            _ => self.length_between(0.0, 1.0),
        }
    }

    /// Arc length between parameters `t0 < t1` (64 sub-intervals of 5-point Gauss-Legendre).
    pub fn length_between(&self, t0: f64, t1: f64) -> f64 {
        const K: usize = 64;
        let h = (t1 - t0) / K as f64;
        let mut s = 0.0;
        for k in 0..K {
            let a = t0 + h * k as f64;
            for (t, w) in GL5 {
                s += w * h * self.derivative(a + t * h).length();
            }
        }
        s
    }

    /// `n + 1` points `t` (0 and 1 included) spaced uniformly in arc length.
    pub fn uniform_params(&self, n: usize) -> Vec<f64> {
        let n = n.max(1);
        match self {
            EdgeCurve::Line { .. } | EdgeCurve::Arc { .. } => {
                (0..=n).map(|i| i as f64 / n as f64).collect()
            }
            _ => {
                // Cumulative arc-length table, then invert by linear interpolation.
                let m = (16 * n).clamp(256, 65_536);
                let mut cum = Vec::with_capacity(m + 1);
                cum.push(0.0);
                let mut prev = self.point(0.0);
                let mut acc = 0.0;
                for i in 1..=m {
                    let t = i as f64 / m as f64;
                    // 2-point midpoint refinement per table step: chord of half-steps.
                    let mid = self.point(t - 0.5 / m as f64);
                    let p = self.point(t);
                    acc += (mid - prev).length() + (p - mid).length();
                    cum.push(acc);
                    prev = p;
                }
                let total = acc;
                let mut out = Vec::with_capacity(n + 1);
                out.push(0.0);
                let mut j = 0;
                for i in 1..n {
                    let target = total * i as f64 / n as f64;
                    while j + 1 < m && cum[j + 1] < target {
                        j += 1;
                    }
                    let (c0, c1) = (cum[j], cum[j + 1]);
                    let f = if c1 > c0 {
                        (target - c0) / (c1 - c0)
                    } else {
                        0.0
                    };
                    out.push((j as f64 + f) / m as f64);
                }
                out.push(1.0);
                out
            }
        }
    }

    /// Largest distance between the curve and the polyline through `params`, measured at the
    /// parameter midpoints and quarter points of every piece.
    pub fn chord_error(&self, params: &[f64]) -> f64 {
        if self.is_straight() {
            return 0.0;
        }
        let mut worst: f64 = 0.0;
        for w in params.windows(2) {
            let (a, b) = (self.point(w[0]), self.point(w[1]));
            for f in [0.25, 0.5, 0.75] {
                let q = self.point(w[0] + f * (w[1] - w[0]));
                worst = worst.max(point_segment_distance(q, a, b));
            }
        }
        worst
    }

    /// Number of segments for sampling at most `spacing` long with a chord error at most
    /// `tolerance` (both in the curve's unit). Always ≥ 1.
    pub fn segment_count(&self, spacing: f64, tolerance: f64) -> usize {
        let len = self.length();
        let mut n = ((len / spacing.max(1e-12)).ceil() as usize).clamp(1, 1_000_000);
        if self.is_straight() {
            return n;
        }
        for _ in 0..12 {
            let err = self.chord_error(&self.uniform_params(n));
            if err <= tolerance || n >= 100_000 {
                break;
            }
            // Chord error scales with 1/n^2.
            let grow = (err / tolerance).sqrt();
            n = ((n as f64 * grow).ceil() as usize + 1).min(100_000);
        }
        n
    }

    /// `n + 1` points spaced uniformly in arc length, both endpoints included.
    pub fn sample(&self, n: usize) -> Vec<DVec2> {
        self.uniform_params(n)
            .into_iter()
            .map(|t| self.point(t))
            .collect()
    }
}

/// Distance from `p` to segment `a b`.
pub fn point_segment_distance(p: DVec2, a: DVec2, b: DVec2) -> f64 {
    let ab = b - a;
    let l2 = ab.length_squared();
    let t = if l2 > 0.0 {
        ((p - a).dot(ab) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p - (a + t * ab)).length()
}

/// Exact signed area of a closed loop of curves (positive when counter-clockwise).
pub fn loop_signed_area(curves: &[EdgeCurve]) -> f64 {
    curves.iter().map(EdgeCurve::signed_area_term).sum()
}

/// Total length of a loop of curves.
pub fn loop_length(curves: &[EdgeCurve]) -> f64 {
    curves.iter().map(EdgeCurve::length).sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arc_area_and_length_match_a_half_disc() {
        // Half circle of radius 1 from (1,0) to (-1,0) bulging up (left of start->end).
        let c = EdgeCurve::new(
            DVec2::new(1.0, 0.0),
            DVec2::new(-1.0, 0.0),
            &Curvature::Circle {
                radius: 1.0,
                large_arc: false,
                right: true,
            },
        );
        // start->end points -x, right side is +y.
        assert!((c.point(0.5) - DVec2::new(0.0, 1.0)).length() < 1e-12);
        let line = EdgeCurve::new(
            DVec2::new(-1.0, 0.0),
            DVec2::new(1.0, 0.0),
            &Curvature::Straight,
        );
        let a = loop_signed_area(&[c, line]);
        assert!((a - PI / 2.0).abs() < 1e-12, "{a}");
        assert!((c.length() - PI).abs() < 1e-12);
    }

    #[test]
    fn bezier_area_matches_dense_polyline() {
        let c = EdgeCurve::new(
            DVec2::ZERO,
            DVec2::new(2.0, 0.0),
            &Curvature::Cubic([0.2, 0.5], [0.7, -0.3]),
        );
        let back = EdgeCurve::new(DVec2::new(2.0, 0.0), DVec2::ZERO, &Curvature::Straight);
        let exact = loop_signed_area(&[c, back]);
        let pts = c.sample(20_000);
        let mut dense = 0.0;
        for w in pts.windows(2) {
            dense += 0.5 * w[0].perp_dot(w[1]);
        }
        assert!((exact - dense).abs() < 1e-7, "{exact} {dense}");
        let n = c.segment_count(0.05, 1e-4);
        assert!(c.chord_error(&c.uniform_params(n)) <= 1e-4);
        let s = c.sample(n);
        for w in s.windows(2) {
            assert!((w[1] - w[0]).length() <= 0.05 + 1e-9);
        }
    }
}
