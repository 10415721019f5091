//! Pictures made on the CPU with the `image` crate: text labels (`tryon_text`, the one text
//! rasteriser), side-by-side composites, the
//! time-stamped screenshot names, and a small z-buffered rasteriser that colours the cloth by
//! its distance to the body (the bumpy-vs-smooth close-ups of `tryon compare`).

use crate::params::{CollisionMode, SimParams};
use glam::{Mat4, Vec3, Vec4Swizzles};
use image::{Rgba, RgbaImage};

fn blend(img: &mut RgbaImage, x: i32, y: i32, c: [u8; 4], a: f32) {
    if x < 0 || y < 0 || x >= img.width() as i32 || y >= img.height() as i32 {
        return;
    }
    let a = (a * c[3] as f32 / 255.0).clamp(0.0, 1.0);
    let p = img.get_pixel_mut(x as u32, y as u32);
    for (dst, src) in p.0.iter_mut().zip(c).take(3) {
        *dst = (*dst as f32 * (1.0 - a) + src as f32 * a).round() as u8;
    }
    p.0[3] = p.0[3].max((a * 255.0) as u8);
}

/// Width in pixels of `text` at `size` pixels.
pub fn text_width(size: f32, text: &str) -> f32 {
    tryon_text::text_width(size, text)
}

/// Draws `text` with its left end at `x` and its baseline at `y`.
pub fn draw_text(img: &mut RgbaImage, x: f32, y: f32, size: f32, text: &str, color: [u8; 4]) {
    tryon_text::draw_text(x, y, size, text, |px, py, c| blend(img, px, py, color, c));
}

/// Fills a rectangle with `color` blended over the image.
pub fn fill_rect(img: &mut RgbaImage, x: i32, y: i32, w: i32, h: i32, color: [u8; 4]) {
    for yy in y.max(0)..(y + h).min(img.height() as i32) {
        for xx in x.max(0)..(x + w).min(img.width() as i32) {
            blend(img, xx, yy, color, 1.0);
        }
    }
}

/// A label: lines of text on a dark translucent box whose top-left corner is at (`x`, `y`);
/// the first line is larger. Returns the box height.
pub fn label_box(img: &mut RgbaImage, x: i32, y: i32, size: f32, lines: &[String]) -> i32 {
    if lines.is_empty() {
        return 0;
    }
    let sizes: Vec<f32> = (0..lines.len())
        .map(|i| if i == 0 { size * 1.3 } else { size })
        .collect();
    let w = lines
        .iter()
        .zip(&sizes)
        .map(|(l, s)| text_width(*s, l))
        .fold(0.0f32, f32::max);
    let pad = (size * 0.5) as i32;
    let h: f32 = sizes.iter().map(|s| s * 1.25).sum();
    fill_rect(
        img,
        x,
        y,
        w as i32 + 2 * pad,
        h as i32 + 2 * pad,
        [15, 18, 24, 200],
    );
    let mut base = y as f32 + pad as f32;
    for (l, s) in lines.iter().zip(&sizes) {
        base += s * 1.05;
        draw_text(img, (x + pad) as f32, base, *s, l, [245, 245, 245, 255]);
        base += s * 0.2;
    }
    h as i32 + 2 * pad
}

/// `left` and `right` next to each other (heights may differ), with a thin divider.
pub fn side_by_side(left: &RgbaImage, right: &RgbaImage) -> RgbaImage {
    let gap = 4;
    let w = left.width() + gap + right.width();
    let h = left.height().max(right.height());
    let mut out = RgbaImage::from_pixel(w, h, Rgba([30, 30, 34, 255]));
    image::imageops::replace(&mut out, left, 0, 0);
    image::imageops::replace(&mut out, right, (left.width() + gap) as i64, 0);
    out
}

/// `top` above `bottom` (widths may differ), with a thin divider.
pub fn stacked(top: &RgbaImage, bottom: &RgbaImage) -> RgbaImage {
    let gap = 4;
    let w = top.width().max(bottom.width());
    let h = top.height() + gap + bottom.height();
    let mut out = RgbaImage::from_pixel(w, h, Rgba([30, 30, 34, 255]));
    image::imageops::replace(&mut out, top, 0, 0);
    image::imageops::replace(&mut out, bottom, 0, (top.height() + gap) as i64);
    out
}

/// The label lines of one simulation: method and its measured figures.
pub fn lane_lines(
    mode: CollisionMode,
    contact_std_mm: Option<f64>,
    penetrating: Option<usize>,
    ms_per_step: Option<f64>,
) -> Vec<String> {
    let title = match mode {
        CollisionMode::Discrete => "Discrete (Vassilev 2001)",
        CollisionMode::Continuous => "Continuous (Lin et al. 2015)",
    };
    let mut v = vec![title.to_string()];
    if let Some(s) = contact_std_mm {
        v.push(format!("contact-distance std {s:.3} mm"));
    }
    if let Some(p) = penetrating {
        v.push(format!("penetrating particles {p}"));
    }
    if let Some(ms) = ms_per_step {
        v.push(format!("{ms:.2} ms per step"));
    }
    v
}

/// `YYYYMMDD-HHMMSS` of the current time, UTC.
pub fn timestamp() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs() as i64)
        .unwrap_or(0);
    let (days, rem) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    // civil from days (H. Hinnant)
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!(
        "{y:04}{m:02}{d:02}-{:02}{:02}{:02}",
        rem / 3600,
        (rem / 60) % 60,
        rem % 60
    )
}

/// A screenshot file name carrying the time and the key parameters, e.g.
/// `tryon-20261212-231500-continuous-eps5mm-map1024-fric0.6.png`.
pub fn screenshot_name(params: &SimParams, compare: bool) -> String {
    let mode = if compare {
        "compare"
    } else {
        params.collision.name()
    };
    let eps = format!("{:.1}", params.epsilon_m * 1000.0);
    let eps = eps.trim_end_matches(".0");
    format!(
        "tryon-{}-{mode}-eps{eps}mm-map{}-fric{}.png",
        timestamp(),
        params.map_size,
        (params.friction * 100.0).round() / 100.0
    )
}

/// Colour for `t` in [0, 1]: blue (on the surface) → green → yellow → red (far).
pub fn heat_color(t: f32) -> [u8; 3] {
    let stops: [(f32, [f32; 3]); 5] = [
        (0.0, [30.0, 40.0, 160.0]),
        (0.25, [30.0, 140.0, 220.0]),
        (0.5, [60.0, 190.0, 90.0]),
        (0.75, [240.0, 210.0, 40.0]),
        (1.0, [220.0, 40.0, 30.0]),
    ];
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        1.0
    };
    for w in stops.windows(2) {
        let ((t0, c0), (t1, c1)) = (w[0], w[1]);
        if t <= t1 {
            let f = (t - t0) / (t1 - t0);
            return [0, 1, 2].map(|k| (c0[k] + f * (c1[k] - c0[k])) as u8);
        }
    }
    [220, 40, 30]
}

/// Rasterises the cloth seen through `clip_from_world` into a `width × height` image, each
/// vertex coloured by `value[i] / max_value` on [`heat_color`], Gouraud-shaded by a simple
/// head light so folds stay readable. Pixels without cloth are dark grey.
#[allow(clippy::too_many_arguments)]
pub fn heat_render(
    positions: &[Vec3],
    triangles: &[[u32; 3]],
    value: &[f32],
    max_value: f32,
    clip_from_world: Mat4,
    eye: Vec3,
    width: u32,
    height: u32,
) -> RgbaImage {
    let mut img = RgbaImage::from_pixel(width, height, Rgba([40, 42, 48, 255]));
    let mut zbuf = vec![f32::INFINITY; (width * height) as usize];
    let n = positions.len();
    let screen: Vec<Option<Vec3>> = positions
        .iter()
        .map(|p| {
            let c = clip_from_world * p.extend(1.0);
            if c.w <= 1e-6 {
                return None;
            }
            let ndc = c.xyz() / c.w;
            Some(Vec3::new(
                (ndc.x * 0.5 + 0.5) * width as f32,
                (0.5 - ndc.y * 0.5) * height as f32,
                ndc.z,
            ))
        })
        .collect();
    let normals = {
        let mut acc = vec![Vec3::ZERO; n];
        for t in triangles
            .iter()
            .filter(|t| t.iter().all(|&i| (i as usize) < n))
        {
            let [a, b, c] = t.map(|i| positions[i as usize]);
            let nn = (b - a).cross(c - a);
            if nn.is_finite() {
                for &i in t {
                    acc[i as usize] += nn;
                }
            }
        }
        acc
    };
    let shade: Vec<[f32; 3]> = (0..n)
        .map(|i| {
            let nn = normals[i].normalize_or(Vec3::Y);
            let v = (eye - positions[i]).normalize_or(Vec3::Z);
            let lambert = 0.45 + 0.55 * nn.dot(v).abs();
            let t = value.get(i).copied().unwrap_or(f32::NAN) / max_value.max(1e-9);
            let c = heat_color(t);
            [0, 1, 2].map(|k| c[k] as f32 * lambert)
        })
        .collect();
    for t in triangles
        .iter()
        .filter(|t| t.iter().all(|&i| (i as usize) < n))
    {
        let (Some(a), Some(b), Some(c)) = (
            screen[t[0] as usize],
            screen[t[1] as usize],
            screen[t[2] as usize],
        ) else {
            continue;
        };
        let area = (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x);
        if area.abs() < 1e-12 {
            continue;
        }
        let x0 = a.x.min(b.x).min(c.x).floor().max(0.0) as i32;
        let x1 = a.x.max(b.x).max(c.x).ceil().min(width as f32 - 1.0) as i32;
        let y0 = a.y.min(b.y).min(c.y).floor().max(0.0) as i32;
        let y1 = a.y.max(b.y).max(c.y).ceil().min(height as f32 - 1.0) as i32;
        if x1 < x0 || y1 < y0 || (x1 - x0) as i64 * (y1 - y0) as i64 > 4_000_000 {
            continue;
        }
        let [ca, cb, cc] = t.map(|i| shade[i as usize]);
        for y in y0..=y1 {
            for x in x0..=x1 {
                let (px, py) = (x as f32 + 0.5, y as f32 + 0.5);
                let w0 = ((b.x - px) * (c.y - py) - (b.y - py) * (c.x - px)) / area;
                let w1 = ((c.x - px) * (a.y - py) - (c.y - py) * (a.x - px)) / area;
                let w2 = 1.0 - w0 - w1;
                if w0 < 0.0 || w1 < 0.0 || w2 < 0.0 {
                    continue;
                }
                let z = w0 * a.z + w1 * b.z + w2 * c.z;
                let k = (y as u32 * width + x as u32) as usize;
                if z < zbuf[k] {
                    zbuf[k] = z;
                    let col = [0, 1, 2]
                        .map(|j| (w0 * ca[j] + w1 * cb[j] + w2 * cc[j]).clamp(0.0, 255.0) as u8);
                    img.put_pixel(x as u32, y as u32, Rgba([col[0], col[1], col[2], 255]));
                }
            }
        }
    }
    img
}

/// A horizontal colour bar for [`heat_color`] from 0 to `max_value` with its caption, drawn at
/// the bottom-left of `img`.
pub fn heat_legend(img: &mut RgbaImage, max_value: f32, unit: &str, caption: &str) {
    let (w, h) = (img.width() as i32, img.height() as i32);
    let bar_w = (w / 3).clamp(120, 360);
    let (x, y) = (16, h - 56);
    let box_w = bar_w.max(text_width(15.0, caption) as i32);
    fill_rect(img, x - 8, y - 30, box_w + 16, 74, [15, 18, 24, 200]);
    draw_text(
        img,
        x as f32,
        (y - 10) as f32,
        15.0,
        caption,
        [245, 245, 245, 255],
    );
    for i in 0..bar_w {
        let c = heat_color(i as f32 / (bar_w - 1).max(1) as f32);
        fill_rect(img, x + i, y, 1, 14, [c[0], c[1], c[2], 255]);
    }
    draw_text(
        img,
        x as f32,
        (y + 32) as f32,
        14.0,
        "0",
        [230, 230, 230, 255],
    );
    let hi = format!("{max_value:.1} {unit}");
    let tw = text_width(14.0, &hi);
    draw_text(
        img,
        x as f32 + bar_w as f32 - tw,
        (y + 32) as f32,
        14.0,
        &hi,
        [230, 230, 230, 255],
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_and_timestamps_have_the_documented_shape() {
        let ts = timestamp();
        assert_eq!(ts.len(), 15);
        assert_eq!(&ts[8..9], "-");
        let name = screenshot_name(&SimParams::default(), false);
        assert!(name.starts_with("tryon-"));
        assert!(
            name.ends_with("-continuous-eps5mm-map1024-fric0.6.png"),
            "{name}"
        );
        let name = screenshot_name(&SimParams::default(), true);
        assert!(name.contains("-compare-"), "{name}");
    }

    #[test]
    fn labels_draw_pixels() {
        let mut img = RgbaImage::from_pixel(300, 100, Rgba([0, 0, 0, 255]));
        let h = label_box(&mut img, 5, 5, 14.0, &["Hello".into(), "world".into()]);
        assert!(h > 20);
        assert!(img.pixels().any(|p| p.0[0] > 200));
    }
}
