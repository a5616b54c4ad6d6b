//! Pictures of the attractor vector field, as in the paper's Fig. 3: panels side by side, each a
//! top view (x, y in metres) of the attractor direction at sample points (arrows of one length so the
//! direction reads) coloured by the attractor magnitude on one scale shared by all panels, with the
//! demonstrated or executed trajectories and labelled markers (object, goal) on top.
//!
//! Pure rendering: the caller computes the samples, this module only draws them. Both pictures are
//! drawn in memory (SVG text and an RGB bitmap encoded with `png`) and then written, so a drawing
//! failure never leaves a half-written file. Text in the PNG uses an embedded font, so nothing here
//! needs a system font library.

use std::io;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use plotters::prelude::*;

use draw::{DrawErr, draw_figure};
use figure::Figure;
use text::GlyphText;

mod draw;
mod figure;
mod text;

/// One sample of the field: where (top view, metres) and the attractor offset `x_des − x`
/// projected on the plane (metres).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FieldSample {
    pub position: [f64; 2],
    pub vector: [f64; 2],
}

/// How a trajectory is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TrajectoryStyle {
    /// The kinesthetic demonstration: black.
    Demonstrated,
    /// An autonomous or corrected execution: red.
    Executed,
    /// Any other path, in the given RGB colour.
    Custom([u8; 3]),
}

impl TrajectoryStyle {
    fn colour(self) -> RGBColor {
        match self {
            TrajectoryStyle::Demonstrated => RGBColor(20, 20, 20),
            TrajectoryStyle::Executed => RGBColor(214, 39, 40),
            TrajectoryStyle::Custom([r, g, b]) => RGBColor(r, g, b),
        }
    }
}

/// A path in the top view (metres), drawn as a polyline with a dot at its start.
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    pub label: String,
    pub points: Vec<[f64; 2]>,
    pub style: TrajectoryStyle,
}

/// One picture of the figure.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Panel {
    pub title: String,
    pub field: Vec<FieldSample>,
    pub trajectories: Vec<Trajectory>,
    /// Labelled points such as the object and the goal.
    pub markers: Vec<([f64; 2], String)>,
}

/// Sizes and labels of the figure; [`render`] uses the default.
#[derive(Debug, Clone, PartialEq)]
pub struct PlotOptions {
    /// Pixel size of one panel (width, height).
    pub panel_size: (u32, u32),
    /// Pixel width of the colour bar at the right.
    pub colour_bar_width: u32,
    pub x_label: String,
    pub y_label: String,
    pub colour_bar_label: String,
}

impl Default for PlotOptions {
    fn default() -> Self {
        Self {
            panel_size: (620, 600),
            colour_bar_width: 130,
            x_label: "x [m]".into(),
            y_label: "y [m]".into(),
            colour_bar_label: "attractor magnitude |x_des - x| [m]".into(),
        }
    }
}

/// What [`render_with`] wrote and what it left out.
#[derive(Debug, Clone, PartialEq)]
pub struct Rendered {
    /// `stem.png` and `stem.svg`, in that order.
    pub files: Vec<PathBuf>,
    /// Field samples with a non-finite position or vector, not drawn.
    pub skipped_samples: usize,
    /// Trajectory points that are not finite; the polyline is broken there.
    pub skipped_points: usize,
    /// Markers at a non-finite position, not drawn.
    pub skipped_markers: usize,
}

#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    #[error("nothing to draw: no panels")]
    NoPanels,
    #[error("invalid file stem {0:?}: must be a non-empty file name without path separators")]
    BadStem(String),
    #[error("invalid figure size {width}x{height} px (panel or colour bar too small)")]
    BadSize { width: u32, height: u32 },
    #[error("the embedded font could not be loaded")]
    Font,
    #[error("drawing {path}: {message}")]
    Draw { path: PathBuf, message: String },
    #[error("writing {path}: {source}")]
    Io { path: PathBuf, source: io::Error },
    #[error("encoding {path}: {source}")]
    Png {
        path: PathBuf,
        source: png::EncodingError,
    },
}

/// `n × n` points evenly spaced over `[xmin, xmax] × [ymin, ymax]` (corners included), row by row
/// from `ymin`; `n == 1` gives the centre, `n == 0` or a non-finite bound gives none.
pub fn grid(xmin: f64, xmax: f64, ymin: f64, ymax: f64, n: usize) -> Vec<[f64; 2]> {
    if n == 0 || ![xmin, xmax, ymin, ymax].iter().all(|v| v.is_finite()) {
        return Vec::new();
    }
    let at = |lo: f64, hi: f64, i: usize| {
        if n == 1 {
            0.5 * (lo + hi)
        } else {
            lo + (hi - lo) * i as f64 / (n - 1) as f64
        }
    };
    (0..n)
        .flat_map(|j| (0..n).map(move |i| [at(xmin, xmax, i), at(ymin, ymax, j)]))
        .collect()
}

/// Draws the panels side by side with a shared colour bar and writes `out_dir/stem.png` and
/// `out_dir/stem.svg` (creating `out_dir`). Non-finite samples and points are skipped (logged).
pub fn render(panels: &[Panel], out_dir: &Path, stem: &str) -> Result<Vec<PathBuf>, PlotError> {
    let rendered = render_with(panels, out_dir, stem, &PlotOptions::default())?;
    let skipped = rendered.skipped_samples + rendered.skipped_points + rendered.skipped_markers;
    if skipped > 0 {
        tracing::warn!(
            samples = rendered.skipped_samples,
            points = rendered.skipped_points,
            markers = rendered.skipped_markers,
            "vector-field picture: skipped non-finite values"
        );
    }
    Ok(rendered.files)
}

/// [`render`] with explicit sizes and labels, reporting what was skipped.
pub fn render_with(
    panels: &[Panel],
    out_dir: &Path,
    stem: &str,
    opts: &PlotOptions,
) -> Result<Rendered, PlotError> {
    if panels.is_empty() {
        return Err(PlotError::NoPanels);
    }
    if stem.is_empty() || stem.contains(['/', '\\']) || stem == "." || stem == ".." {
        return Err(PlotError::BadStem(stem.to_string()));
    }
    let (pw, ph) = opts.panel_size;
    let width = (panels.len() as u32)
        .checked_mul(pw)
        .and_then(|w| w.checked_add(opts.colour_bar_width));
    let size = match width {
        Some(w) if pw >= MIN_PANEL && ph >= MIN_PANEL && opts.colour_bar_width >= MIN_BAR => {
            (w, ph)
        }
        _ => {
            return Err(PlotError::BadSize {
                width: width.unwrap_or(u32::MAX),
                height: ph,
            });
        }
    };
    let font = embedded_font()?;
    let figure = Figure::prepare(panels);

    std::fs::create_dir_all(out_dir).map_err(|source| PlotError::Io {
        path: out_dir.to_path_buf(),
        source,
    })?;
    let png_path = out_dir.join(format!("{stem}.png"));
    let svg_path = out_dir.join(format!("{stem}.svg"));

    let mut rgb = vec![255u8; size.0 as usize * size.1 as usize * 3];
    {
        let bitmap = BitMapBackend::with_buffer(&mut rgb, size);
        let root = GlyphText::raster(bitmap, font).into_drawing_area();
        draw_figure(&root, &figure, opts)
            .and_then(|()| root.present().map_err(DrawErr::from))
            .map_err(|e| e.at(&png_path))?;
    }
    let png_bytes = encode_png(&rgb, size).map_err(|source| PlotError::Png {
        path: png_path.clone(),
        source,
    })?;

    let mut svg = String::new();
    {
        let root = GlyphText::measure_only(SVGBackend::with_string(&mut svg, size), font)
            .into_drawing_area();
        draw_figure(&root, &figure, opts)
            .and_then(|()| root.present().map_err(DrawErr::from))
            .map_err(|e| e.at(&svg_path))?;
    }

    write_atomically(&png_path, &png_bytes)?;
    write_atomically(&svg_path, svg.as_bytes())?;
    Ok(Rendered {
        files: vec![png_path, svg_path],
        skipped_samples: figure.skipped_samples,
        skipped_points: figure.skipped_points,
        skipped_markers: figure.skipped_markers,
    })
}

const MIN_PANEL: u32 = 200;
const MIN_BAR: u32 = 80;

/// The embedded font, parsed once per process. The SVG names the family `sans-serif` for viewers.
fn embedded_font() -> Result<&'static ab_glyph::FontRef<'static>, PlotError> {
    static FONT_DATA: OnceLock<Option<ab_glyph::FontRef<'static>>> = OnceLock::new();
    FONT_DATA
        .get_or_init(|| ab_glyph::FontRef::try_from_slice(ttf_noto_sans::REGULAR).ok())
        .as_ref()
        .ok_or(PlotError::Font)
}

fn encode_png(rgb: &[u8], (w, h): (u32, u32)) -> Result<Vec<u8>, png::EncodingError> {
    let mut out = Vec::new();
    let mut encoder = png::Encoder::new(&mut out, w, h);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header()?;
    writer.write_image_data(rgb)?;
    writer.finish()?;
    Ok(out)
}

/// Writes next to the target and renames, so a reader never sees a half-written picture.
fn write_atomically(path: &Path, bytes: &[u8]) -> Result<(), PlotError> {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = PathBuf::from(tmp);
    let io_err = |source| PlotError::Io {
        path: path.to_path_buf(),
        source,
    };
    std::fs::write(&tmp, bytes).map_err(io_err)?;
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        io_err(e)
    })
}
