//! PNG plots of the benchmark, drawn directly with `image` (axes, log scales, lines, markers,
//! legend) and text through `tryon_text`, the one text rasteriser (the bundled Hack font, no
//! system fonts).

use super::run::{BenchResults, Row};
use image::{Rgb, RgbImage};
use std::path::Path;

/// One line of a plot.
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend text.
    pub name: String,
    /// Colour.
    pub color: [u8; 3],
    /// Data points (x, y); non-finite or non-positive values on a log axis are skipped.
    pub points: Vec<(f64, f64)>,
    /// Dashed line.
    pub dashed: bool,
}

/// A 2D plot with optional log axes.
#[derive(Debug, Clone)]
pub struct Plot {
    /// Title at the top.
    pub title: String,
    /// X axis label.
    pub xlabel: String,
    /// Y axis label.
    pub ylabel: String,
    /// Logarithmic x axis.
    pub xlog: bool,
    /// Logarithmic y axis.
    pub ylog: bool,
    /// The lines.
    pub series: Vec<Series>,
    /// Horizontal reference lines (y, label).
    pub hlines: Vec<(f64, String)>,
}

const W: u32 = 900;
const H: u32 = 600;
const L: i32 = 90;
const R: i32 = 230;
const T: i32 = 50;
const B: i32 = 70;

/// Colours of the three methods.
pub const COLORS: [[u8; 3]; 6] = [
    [31, 119, 180],
    [214, 39, 40],
    [44, 160, 44],
    [148, 103, 189],
    [255, 127, 14],
    [140, 86, 75],
];

struct Canvas {
    img: RgbImage,
}

impl Canvas {
    fn blend(&mut self, x: i32, y: i32, c: [u8; 3], a: f32) {
        if x < 0 || y < 0 || x >= W as i32 || y >= H as i32 {
            return;
        }
        let p = self.img.get_pixel_mut(x as u32, y as u32);
        for (ch, &ck) in p.0.iter_mut().zip(&c) {
            *ch = (*ch as f32 * (1.0 - a) + ck as f32 * a).round() as u8;
        }
    }

    fn line(&mut self, a: (f64, f64), b: (f64, f64), c: [u8; 3], width: f64, dashed: bool) {
        let len = ((b.0 - a.0).powi(2) + (b.1 - a.1).powi(2)).sqrt();
        let n = (len * 2.0).ceil().max(1.0) as usize;
        let r = width / 2.0;
        for i in 0..=n {
            let t = i as f64 / n as f64;
            if dashed && ((t * len / 6.0) as usize) % 2 == 1 {
                continue;
            }
            let (x, y) = (a.0 + (b.0 - a.0) * t, a.1 + (b.1 - a.1) * t);
            self.disc(x, y, r, c);
        }
    }

    fn disc(&mut self, x: f64, y: f64, r: f64, c: [u8; 3]) {
        let ri = r.ceil() as i32 + 1;
        for dy in -ri..=ri {
            for dx in -ri..=ri {
                let px = x.floor() as i32 + dx;
                let py = y.floor() as i32 + dy;
                let d = ((px as f64 + 0.5 - x).powi(2) + (py as f64 + 0.5 - y).powi(2)).sqrt();
                let a = (r + 0.5 - d).clamp(0.0, 1.0) as f32;
                if a > 0.0 {
                    self.blend(px, py, c, a);
                }
            }
        }
    }

    /// Draws `text` with its left end at `x` and baseline at `y`; returns its width.
    fn text(&mut self, x: f32, y: f32, size: f32, text: &str, c: [u8; 3]) -> f32 {
        tryon_text::draw_text(x, y, size, text, |px, py, cov| self.blend(px, py, c, cov))
    }

    fn text_width(&self, size: f32, text: &str) -> f32 {
        tryon_text::text_width(size, text)
    }
}

fn fmt_tick(v: f64) -> String {
    let a = v.abs();
    if a == 0.0 {
        "0".into()
    } else if !(1e-3..1e5).contains(&a) {
        format!("{v:.0e}")
    } else if a >= 10.0 || (v - v.round()).abs() < 1e-9 {
        format!("{v:.0}")
    } else if a >= 1.0 {
        format!("{v:.1}")
    } else {
        let s = format!("{v:.3}");
        s.trim_end_matches('0').to_string()
    }
}

/// Axis range and ticks.
fn axis(vals: &[f64], log: bool) -> (f64, f64, Vec<f64>) {
    let vals: Vec<f64> = vals
        .iter()
        .cloned()
        .filter(|v| v.is_finite() && (!log || *v > 0.0))
        .collect();
    let (mut lo, mut hi) = vals
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    if !lo.is_finite() {
        lo = if log { 1.0 } else { 0.0 };
        hi = if log { 10.0 } else { 1.0 };
    }
    if log {
        let (l, h) = (
            lo.log10().floor(),
            hi.log10().ceil().max(lo.log10().floor() + 1.0),
        );
        let ticks = (l as i32..=h as i32).map(|e| 10f64.powi(e)).collect();
        (10f64.powf(l), 10f64.powf(h), ticks)
    } else {
        if hi - lo < 1e-12 {
            hi = lo + 1.0;
        }
        let lo = lo.min(0.0);
        let span = hi - lo;
        let raw = span / 5.0;
        let mag = 10f64.powf(raw.log10().floor());
        let step = [1.0, 2.0, 5.0, 10.0]
            .into_iter()
            .map(|m| m * mag)
            .find(|s| span / s <= 6.0)
            .unwrap_or(mag * 10.0);
        let hi = (hi / step).ceil() * step;
        let n = ((hi - lo) / step).round() as i32;
        let ticks = (0..=n).map(|i| lo + i as f64 * step).collect();
        (lo, hi, ticks)
    }
}

/// Renders `plot` to a PNG at `path`.
pub fn render(plot: &Plot, path: &Path) -> anyhow::Result<()> {
    let mut cv = Canvas {
        img: RgbImage::from_pixel(W, H, Rgb([255, 255, 255])),
    };
    let xs: Vec<f64> = plot
        .series
        .iter()
        .flat_map(|s| s.points.iter().map(|p| p.0))
        .collect();
    let mut ys: Vec<f64> = plot
        .series
        .iter()
        .flat_map(|s| s.points.iter().map(|p| p.1))
        .collect();
    ys.extend(plot.hlines.iter().map(|h| h.0));
    let (x0, x1, xt) = axis(&xs, plot.xlog);
    let (y0, y1, yt) = axis(&ys, plot.ylog);
    let (pw, ph) = ((W as i32 - L - R) as f64, (H as i32 - T - B) as f64);
    let tx = |v: f64| {
        let u = if plot.xlog {
            (v.log10() - x0.log10()) / (x1.log10() - x0.log10())
        } else {
            (v - x0) / (x1 - x0)
        };
        L as f64 + u * pw
    };
    let ty = |v: f64| {
        let u = if plot.ylog {
            (v.log10() - y0.log10()) / (y1.log10() - y0.log10())
        } else {
            (v - y0) / (y1 - y0)
        };
        T as f64 + (1.0 - u) * ph
    };
    let ok = |p: &(f64, f64)| {
        p.0.is_finite() && p.1.is_finite() && (!plot.xlog || p.0 > 0.0) && (!plot.ylog || p.1 > 0.0)
    };
    let grid = [225, 225, 225];
    let ink = [40, 40, 40];
    for &v in &xt {
        let x = tx(v);
        cv.line((x, T as f64), (x, (T as f64) + ph), grid, 1.0, false);
        let label = fmt_tick(v);
        let w = cv.text_width(13.0, &label);
        cv.text(
            x as f32 - w / 2.0,
            (T as f64 + ph + 20.0) as f32,
            13.0,
            &label,
            ink,
        );
    }
    for &v in &yt {
        let y = ty(v);
        cv.line((L as f64, y), (L as f64 + pw, y), grid, 1.0, false);
        let label = fmt_tick(v);
        let w = cv.text_width(13.0, &label);
        cv.text(L as f32 - 8.0 - w, y as f32 + 4.0, 13.0, &label, ink);
    }
    let (l, t, r, b) = (L as f64, T as f64, L as f64 + pw, T as f64 + ph);
    for (a, c) in [
        ((l, t), (r, t)),
        ((r, t), (r, b)),
        ((r, b), (l, b)),
        ((l, b), (l, t)),
    ] {
        cv.line(a, c, ink, 1.2, false);
    }
    cv.text(L as f32, 30.0, 18.0, &plot.title, ink);
    let w = cv.text_width(14.0, &plot.xlabel);
    cv.text(
        L as f32 + (pw as f32 - w) / 2.0,
        H as f32 - 22.0,
        14.0,
        &plot.xlabel,
        ink,
    );
    cv.text(8.0, T as f32 - 8.0, 13.0, &plot.ylabel, ink);
    for (v, label) in &plot.hlines {
        if !v.is_finite() || (plot.ylog && *v <= 0.0) {
            continue;
        }
        let y = ty(*v);
        cv.line((l, y), (r, y), [120, 120, 120], 1.5, true);
        cv.text(l as f32 + 6.0, y as f32 - 5.0, 12.0, label, [90, 90, 90]);
    }
    for s in &plot.series {
        let pts: Vec<(f64, f64)> = s
            .points
            .iter()
            .filter(|p| ok(p))
            .map(|p| (tx(p.0), ty(p.1)))
            .collect();
        for w in pts.windows(2) {
            cv.line(w[0], w[1], s.color, 2.2, s.dashed);
        }
        for p in &pts {
            cv.disc(p.0, p.1, 4.0, s.color);
        }
    }
    // legend
    let mut ly = T as f32 + 14.0;
    for s in &plot.series {
        let lx = (L as f64 + pw + 14.0) as f32;
        cv.line(
            (lx as f64, ly as f64 - 4.0),
            (lx as f64 + 24.0, ly as f64 - 4.0),
            s.color,
            2.2,
            s.dashed,
        );
        cv.disc(lx as f64 + 12.0, ly as f64 - 4.0, 4.0, s.color);
        cv.text(lx + 30.0, ly, 12.0, &s.name, ink);
        ly += 20.0;
    }
    crate::write::write_via_temp(path, |t| Ok(cv.img.save(t)?))
}

fn scene_rows<'a>(
    res: &'a BenchResults,
    scene: &'a str,
    method: &'a str,
) -> impl Iterator<Item = &'a Row> {
    res.rows
        .iter()
        .filter(move |r| r.suite == "scene" && r.scene == scene && r.method == method)
}

/// Writes the three plots (Pareto, error vs map size, time vs particles) and returns their
/// file names.
pub fn write_plots(out: &Path, res: &BenchResults) -> anyhow::Result<Vec<String>> {
    let mut names = Vec::new();
    let scenes: Vec<&str> = res.scenes.iter().map(|s| s.name.as_str()).collect();
    // (1) Pareto: time against contact error, one line per scene and image method
    let mut series = Vec::new();
    let mut hl = Vec::new();
    for (k, sc) in scenes.iter().enumerate() {
        for (j, m) in ["continuous", "discrete"].into_iter().enumerate() {
            series.push(Series {
                name: format!("{m} ({sc})"),
                color: COLORS[j],
                points: scene_rows(res, sc, m)
                    .map(|r| (r.ns_per_particle, r.contact_err_p95_mm.unwrap_or(f64::NAN)))
                    .collect(),
                dashed: k % 2 == 1,
            });
        }
        if let Some(e) = scene_rows(res, sc, "exact").next() {
            series.push(Series {
                name: format!("exact ({sc}) err 0"),
                color: COLORS[2],
                points: vec![(e.ns_per_particle, 1e-3)],
                dashed: false,
            });
        }
    }
    hl.push((1e-3, "exact: zero error (drawn at 0.001)".to_string()));
    let p = Plot {
        title: "Time vs error (each point a map size 64..4096)".into(),
        xlabel: "collision + response, ns per particle (log)".into(),
        ylabel: "contact error p95, mm (log)".into(),
        xlog: true,
        ylog: true,
        series,
        hlines: hl,
    };
    render(&p, &out.join("pareto.png"))?;
    names.push("pareto.png".to_string());
    // (2) error vs map size
    let mut series = Vec::new();
    for (k, sc) in scenes.iter().enumerate() {
        for (j, m) in ["continuous", "discrete"].into_iter().enumerate() {
            series.push(Series {
                name: format!("{m} ({sc})"),
                color: COLORS[(j + 2 * k) % COLORS.len()],
                points: scene_rows(res, sc, m)
                    .map(|r| (r.map_size as f64, r.contact_err_p95_mm.unwrap_or(f64::NAN)))
                    .collect(),
                dashed: j == 1,
            });
        }
    }
    let p = Plot {
        title: "Contact error p95 vs map size".into(),
        xlabel: "map size, pixels (log)".into(),
        ylabel: "contact error p95, mm (log)".into(),
        xlog: true,
        ylog: true,
        series,
        hlines: Vec::new(),
    };
    render(&p, &out.join("error_vs_map_size.png"))?;
    names.push("error_vs_map_size.png".to_string());
    let mut series = Vec::new();
    for (k, sc) in scenes.iter().enumerate() {
        for (j, m) in ["continuous", "discrete"].into_iter().enumerate() {
            series.push(Series {
                name: format!("{m} ({sc})"),
                color: COLORS[(j + 2 * k) % COLORS.len()],
                points: scene_rows(res, sc, m)
                    .map(|r| (r.map_size as f64, r.normal_err_mean_deg.unwrap_or(f64::NAN)))
                    .collect(),
                dashed: j == 1,
            });
        }
    }
    let p = Plot {
        title: "Normal error (mean) vs map size".into(),
        xlabel: "map size, pixels (log)".into(),
        ylabel: "normal error mean, degrees (log)".into(),
        xlog: true,
        ylog: true,
        series,
        hlines: vec![(5.0, "target 5°".into())],
    };
    render(&p, &out.join("normal_vs_map_size.png"))?;
    names.push("normal_vs_map_size.png".to_string());
    // (3) time vs particle count
    let series = ["continuous", "discrete", "exact"]
        .into_iter()
        .enumerate()
        .map(|(j, m)| Series {
            name: m.to_string(),
            color: COLORS[j],
            points: res
                .rows
                .iter()
                .filter(|r| r.suite == "scaling" && r.method == m)
                .map(|r| (r.particles as f64, r.ms_per_step))
                .collect(),
            dashed: false,
        })
        .collect();
    let p = Plot {
        title: "Collision + response time vs particle count".into(),
        xlabel: "particles (log)".into(),
        ylabel: "ms per step (log)".into(),
        xlog: true,
        ylog: true,
        series,
        hlines: vec![(5.45, "paper: 5.45 ms @ 2400".into())],
    };
    render(&p, &out.join("time_vs_particles.png"))?;
    names.push("time_vs_particles.png".to_string());
    Ok(names)
}
