//! Drawing a [`Figure`] on both backends: PNG (RGB bitmap encoded with `png`) and SVG, with the
//! DejaVu Sans font the CLI ships (registered once as `sans-serif`), and the shared colours.

use std::path::{Path, PathBuf};
use std::sync::Once;

use anyhow::{anyhow, Context, Result};
use plotters::coord::Shift;
use plotters::prelude::*;

/// The ab_glyph text backend needs its fonts registered: DejaVu Sans (assets/fonts, with its
/// licence), so no system font is looked up.
static FONT: &[u8] = include_bytes!(concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/assets/fonts/DejaVuSans.ttf"
));

/// The family every figure's text uses.
pub const FONT_FAMILY: &str = "sans-serif";

fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        if plotters::style::register_font(FONT_FAMILY, FontStyle::Normal, FONT).is_err() {
            // The font is compiled in; a failure is a build defect, surfaced by every figure
            // test (text would not render).
            eprintln!("warning: the bundled figure font could not be loaded");
        }
    });
}

/// The error plotters returns for a drawing area of backend `DB`.
pub type DrawError<DB> = DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>;

/// A figure: its size and how to draw it on any backend.
pub trait Figure {
    /// Size [px] of the PNG (and of the SVG's view box).
    fn size(&self) -> (u32, u32);
    /// Draws the figure on `root` (already filled white).
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), DrawError<DB>>;
}

/// Writes `fig` as `{base}.png` and `{base}.svg` (each atomically) and returns both paths.
pub fn save(fig: &impl Figure, base: &Path) -> Result<[PathBuf; 2]> {
    register_font();
    let (w, h) = fig.size();
    let png_path = base.with_extension("png");
    let svg_path = base.with_extension("svg");
    let mut rgb = vec![0u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
        root.fill(&WHITE)
            .and_then(|_| fig.draw(&root))
            .and_then(|_| root.present())
            .map_err(|e| anyhow!("drawing {}: {e}", png_path.display()))?;
    }
    crate::write_atomic(&png_path, &encode_png(&rgb, w, h)?)?;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (w, h)).into_drawing_area();
        root.fill(&WHITE)
            .and_then(|_| fig.draw(&root))
            .and_then(|_| root.present())
            .map_err(|e| anyhow!("drawing {}: {e}", svg_path.display()))?;
    }
    crate::write_atomic(&svg_path, svg.as_bytes())?;
    Ok([png_path, svg_path])
}

/// PNG bytes of an RGB8 image `w × h`.
fn encode_png(rgb: &[u8], w: u32, h: u32) -> Result<Vec<u8>> {
    let mut out = Vec::new();
    let mut enc = png::Encoder::new(&mut out, w, h);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    let mut writer = enc.write_header().context("encoding PNG")?;
    writer.write_image_data(rgb).context("encoding PNG")?;
    writer.finish().context("encoding PNG")?;
    Ok(out)
}

/// Colour of quad/link `i` (a qualitative palette; cycles past 6).
pub fn series_colour(i: usize) -> RGBColor {
    const P: [RGBColor; 6] = [
        RGBColor(31, 119, 180),
        RGBColor(255, 127, 14),
        RGBColor(44, 160, 44),
        RGBColor(148, 103, 189),
        RGBColor(140, 86, 75),
        RGBColor(227, 119, 194),
    ];
    P[i % P.len()]
}

/// Limit lines (thrust limit, body-rate limit).
pub const LIMIT: RGBColor = RGBColor(214, 39, 40);

/// Caption style.
pub fn caption() -> TextStyle<'static> {
    (FONT_FAMILY, 20).into_font().into()
}

/// Axis label style.
pub fn label() -> TextStyle<'static> {
    (FONT_FAMILY, 14).into_font().into()
}

/// `[lo, hi]` of finite `values`, widened by 5 % (and to at least `min_span`) so lines do not
/// sit on the frame; `(0, 1)` when there is none.
pub fn padded_range(values: impl Iterator<Item = f64>, min_span: f64) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if lo > hi {
        return (0.0, 1.0);
    }
    let span = (hi - lo).max(min_span);
    let mid = 0.5 * (lo + hi);
    (mid - 0.525 * span, mid + 0.525 * span)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn padded_range_covers_the_values_and_a_minimum_span() {
        let (lo, hi) = padded_range([1.0, 3.0, f64::NAN].into_iter(), 0.0);
        assert!(lo < 1.0 && hi > 3.0 && (hi - lo - 2.1).abs() < 1e-12);
        let (lo, hi) = padded_range([2.0].into_iter(), 1.0);
        assert!((lo - 1.475).abs() < 1e-12 && (hi - 2.525).abs() < 1e-12);
        assert_eq!(padded_range(std::iter::empty(), 1.0), (0.0, 1.0));
    }
}
