//! The one text rasteriser of tryon's CPU pictures (the benchmark's plots, the comparison
//! labels): glyph coverage of the Hack font that `epaint_default_fonts` bundles, drawn with
//! `ab_glyph`, handed to the caller's blend function so each picture keeps its own pixel format.

use ab_glyph::{Font, FontRef, PxScale, ScaleFont};

fn font() -> Option<FontRef<'static>> {
    FontRef::try_from_slice(epaint_default_fonts::HACK_REGULAR).ok()
}

/// Width in pixels of `text` at `size_px`.
pub fn text_width(size_px: f32, text: &str) -> f32 {
    let Some(f) = font() else { return 0.0 };
    let sf = f.as_scaled(PxScale::from(size_px));
    text.chars().map(|ch| sf.h_advance(f.glyph_id(ch))).sum()
}

/// Rasterises `text` with its left end at `x` and its baseline at `y` (pixels, y down), calling
/// `plot(px, py, coverage)` for every covered pixel (coverage 0..1). Returns the text's width.
pub fn draw_text(
    x: f32,
    y: f32,
    size_px: f32,
    text: &str,
    mut plot: impl FnMut(i32, i32, f32),
) -> f32 {
    let Some(f) = font() else { return 0.0 };
    let scale = PxScale::from(size_px);
    let sf = f.as_scaled(scale);
    let mut pen = x;
    for ch in text.chars() {
        let id = f.glyph_id(ch);
        let g = id.with_scale_and_position(scale, ab_glyph::point(pen, y));
        if let Some(og) = f.outline_glyph(g) {
            let bb = og.px_bounds();
            og.draw(|gx, gy, c| plot(bb.min.x as i32 + gx as i32, bb.min.y as i32 + gy as i32, c));
        }
        pen += sf.h_advance(id);
    }
    pen - x
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_covers_pixels_and_widths_agree() {
        let mut covered = 0;
        let w = draw_text(2.0, 20.0, 16.0, "Hi", |_, _, c| {
            if c > 0.5 {
                covered += 1;
            }
        });
        assert!(covered > 10, "{covered}");
        assert!((w - text_width(16.0, "Hi")).abs() < 1e-3);
        assert!(text_width(16.0, "Hii") > w);
    }
}
