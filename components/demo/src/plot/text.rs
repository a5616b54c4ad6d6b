//! Text with an embedded font for the pictures, as a wrapper around a plotters backend.
//!
//! plotters' own pure-Rust text path (its `ab_glyph` feature) drops each glyph's side bearing, which
//! visibly misplaces letters such as `j`, and its text sizes differ from the SVG's. This wrapper lays
//! text out with ab_glyph itself (kerning, bearings) at the size the SVG backend writes
//! (`font-size = size / 1.24`) and anchors it as SVG does, so the PNG and the SVG agree. For the
//! SVG it only measures (the viewer draws the `<text>`); for the bitmap it also rasterises.

use ab_glyph::{Font, FontRef, Glyph, PxScale, ScaleFont, point};
use plotters_backend::text_anchor::{HPos, VPos};
use plotters_backend::{
    BackendColor, BackendCoord, BackendStyle, BackendTextStyle, DrawingBackend, DrawingErrorKind,
};

/// A backend whose text is measured (and, when `raster`, drawn) with `font`.
pub(super) struct GlyphText<'f, B> {
    inner: B,
    font: &'f FontRef<'static>,
    raster: bool,
}

impl<'f, B> GlyphText<'f, B> {
    /// Measures and draws text itself: for pixel backends.
    pub(super) fn raster(inner: B, font: &'f FontRef<'static>) -> Self {
        Self {
            inner,
            font,
            raster: true,
        }
    }

    /// Measures text, leaves drawing it to `inner`: for vector backends.
    pub(super) fn measure_only(inner: B, font: &'f FontRef<'static>) -> Self {
        Self {
            inner,
            font,
            raster: false,
        }
    }
}

/// A laid-out line of text: glyphs on a baseline at y = 0 starting at x = 0.
struct Line {
    glyphs: Vec<Glyph>,
    width: f32,
    /// Line height (ascent − descent) and the x-height, in pixels.
    height: f32,
    ex: f32,
    em: f32,
}

fn layout(font: &FontRef<'static>, size: f64, text: &str) -> Line {
    // plotters' "size" is the SVG font-size times 1.24; ab_glyph scales by ascent − descent
    let em = (size / 1.24).max(0.0) as f32;
    let units_per_em = font.units_per_em().unwrap_or(1000.0);
    let scale = PxScale::from(em * font.height_unscaled() / units_per_em);
    let scaled = font.as_scaled(scale);
    let mut glyphs = Vec::with_capacity(text.len());
    let mut pen = 0.0f32;
    let mut prev = None;
    for c in text.chars() {
        let id = scaled.glyph_id(c);
        if let Some(p) = prev {
            pen += scaled.kern(p, id);
        }
        glyphs.push(id.with_scale_and_position(scale, point(pen, 0.0)));
        pen += scaled.h_advance(id);
        prev = Some(id);
    }
    let ex = font
        .outline_glyph(scaled.scaled_glyph('x'))
        .map(|g| g.px_bounds().height())
        .unwrap_or(0.5 * em);
    Line {
        glyphs,
        width: pen,
        height: scaled.ascent() - scaled.descent(),
        ex,
        em,
    }
}

impl<B: DrawingBackend> DrawingBackend for GlyphText<'_, B> {
    type ErrorType = B::ErrorType;

    fn get_size(&self) -> (u32, u32) {
        self.inner.get_size()
    }

    fn ensure_prepared(&mut self) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.ensure_prepared()
    }

    fn present(&mut self) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.present()
    }

    fn draw_pixel(
        &mut self,
        point: BackendCoord,
        color: BackendColor,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.draw_pixel(point, color)
    }

    fn draw_line<S: BackendStyle>(
        &mut self,
        from: BackendCoord,
        to: BackendCoord,
        style: &S,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.draw_line(from, to, style)
    }

    fn draw_rect<S: BackendStyle>(
        &mut self,
        upper_left: BackendCoord,
        bottom_right: BackendCoord,
        style: &S,
        fill: bool,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.draw_rect(upper_left, bottom_right, style, fill)
    }

    fn draw_path<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        path: I,
        style: &S,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.draw_path(path, style)
    }

    fn draw_circle<S: BackendStyle>(
        &mut self,
        center: BackendCoord,
        radius: u32,
        style: &S,
        fill: bool,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.draw_circle(center, radius, style, fill)
    }

    fn fill_polygon<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        vert: I,
        style: &S,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.fill_polygon(vert, style)
    }

    fn blit_bitmap(
        &mut self,
        pos: BackendCoord,
        size: (u32, u32),
        src: &[u8],
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.blit_bitmap(pos, size, src)
    }

    fn estimate_text_size<TStyle: BackendTextStyle>(
        &self,
        text: &str,
        style: &TStyle,
    ) -> Result<(u32, u32), DrawingErrorKind<Self::ErrorType>> {
        let line = layout(self.font, style.size(), text);
        Ok((line.width.ceil() as u32, line.height.ceil() as u32))
    }

    fn draw_text<TStyle: BackendTextStyle>(
        &mut self,
        text: &str,
        style: &TStyle,
        pos: BackendCoord,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        if !self.raster {
            return self.inner.draw_text(text, style, pos);
        }
        let colour = style.color();
        if colour.alpha == 0.0 {
            return Ok(());
        }
        let line = layout(self.font, style.size(), text);
        // the same anchoring as the SVG backend's text-anchor and dy
        let dx = match style.anchor().h_pos {
            HPos::Left => 0.0,
            HPos::Center => -0.5 * line.width,
            HPos::Right => -line.width,
        };
        let baseline = match style.anchor().v_pos {
            VPos::Top => 0.76 * line.em,
            VPos::Center => 0.5 * line.ex,
            VPos::Bottom => -0.5 * line.ex,
        };
        // whole-pixel offsets: glyph bounds are whole pixels, and rounding each pixel on its own
        // (half away from zero) would skip the row or column at the anchor
        let (dx, baseline) = (dx.round() as i32, baseline.round() as i32);
        let transform = style.transform();
        let (w, h) = self.get_size();
        let mut pixels = Vec::new();
        for glyph in line.glyphs {
            let Some(outline) = self.font.outline_glyph(glyph) else {
                continue;
            };
            let bounds = outline.px_bounds();
            outline.draw(|x, y, coverage| {
                if coverage <= 0.0 {
                    return;
                }
                let fx = bounds.min.x as i32 + x as i32 + dx;
                let fy = bounds.min.y as i32 + y as i32 + baseline;
                let (tx, ty) = transform.transform(fx, fy);
                let (px, py) = (pos.0 + tx, pos.1 + ty);
                if px >= 0 && py >= 0 && (px as u32) < w && (py as u32) < h {
                    pixels.push(((px, py), coverage.min(1.0)));
                }
            });
        }
        for (at, coverage) in pixels {
            let c = BackendColor {
                alpha: colour.alpha * coverage as f64,
                rgb: colour.rgb,
            };
            self.inner.draw_pixel(at, c)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn font() -> FontRef<'static> {
        FontRef::try_from_slice(ttf_noto_sans::REGULAR).unwrap()
    }

    /// Rows of an 'I' (a plain vertical bar) drawn at the anchor row, for each vertical anchor.
    #[test]
    fn glyph_rows_are_contiguous_at_every_anchor() {
        use plotters::prelude::*;
        use plotters::style::text_anchor::Pos;
        let font = font();
        for v_pos in [VPos::Top, VPos::Center, VPos::Bottom] {
            for size in [15.0, 18.0, 24.0, 29.76] {
                let (w, h) = (40usize, 60usize);
                let mut buf = vec![255u8; w * h * 3];
                {
                    let backend = BitMapBackend::with_buffer(&mut buf, (w as u32, h as u32));
                    let root = GlyphText::raster(backend, &font).into_drawing_area();
                    let style = ("sans-serif", size)
                        .into_font()
                        .color(&BLACK)
                        .pos(Pos::new(HPos::Left, v_pos));
                    root.draw(&Text::new("I", (10, 30), style)).unwrap();
                }
                let inked: Vec<usize> = (0..h)
                    .filter(|&y| (0..w).any(|x| buf[(y * w + x) * 3] < 128))
                    .collect();
                assert!(inked.len() > 5, "{size} {inked:?}");
                assert!(
                    inked.windows(2).all(|r| r[1] == r[0] + 1),
                    "gap in rows at size {size}: {inked:?}"
                );
            }
        }
    }

    #[test]
    fn layout_keeps_bearings_and_advances() {
        let font = font();
        let line = layout(&font, 24.0 * 1.24, "object");
        assert!((line.em - 24.0).abs() < 1e-4);
        // Noto Sans advances are roughly half an em; six letters about three ems
        assert!(
            line.width > 2.0 * 24.0 && line.width < 4.0 * 24.0,
            "{}",
            line.width
        );
        // every glyph's ink starts at or after the previous glyph's pen position minus its own
        // (small, possibly negative) bearing: no two glyphs collapse onto one place
        let starts: Vec<f32> = line
            .glyphs
            .iter()
            .filter_map(|g| font.outline_glyph(g.clone()).map(|o| o.px_bounds().min.x))
            .collect();
        assert_eq!(starts.len(), 6);
        assert!(starts.windows(2).all(|s| s[1] > s[0] + 2.0), "{starts:?}");
        // 'j' hangs left of its pen position in Noto Sans: its bearing is kept
        let j = &line.glyphs[2];
        let ink = font.outline_glyph(j.clone()).unwrap().px_bounds().min.x;
        assert!(ink < j.position.x, "j ink {ink} pen {}", j.position.x);
        assert!(
            line.ex > 0.4 * line.em && line.ex < 0.65 * line.em,
            "{}",
            line.ex
        );
    }
}
