//! Drawing a prepared figure on any plotters backend: panels with axes, arrows, trajectories,
//! markers and legend, and the shared colour bar.

use std::path::Path;

use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::figure::{Arrow, Figure, PreparedPanel, equal_aspect};
use super::{PlotError, PlotOptions};

const TITLE_HEIGHT: u32 = 44;
const MARGIN: u32 = 12;
const X_LABEL_AREA: u32 = 50;
const Y_LABEL_AREA: u32 = 70;
const FONT: &str = "sans-serif";

/// matplotlib's viridis at nine evenly spaced stops; linear in between.
const VIRIDIS: [[u8; 3]; 9] = [
    [68, 1, 84],
    [71, 44, 122],
    [59, 81, 139],
    [44, 113, 142],
    [33, 145, 140],
    [39, 173, 129],
    [92, 200, 99],
    [170, 220, 50],
    [253, 231, 37],
];

/// Viridis colour of `t` in [0, 1] (clamped; NaN gives the low end).
fn viridis(t: f64) -> RGBColor {
    let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) };
    let s = t * (VIRIDIS.len() - 1) as f64;
    let i = (s.floor() as usize).min(VIRIDIS.len() - 2);
    let f = s - i as f64;
    let mix = |k: usize| {
        let (a, b) = (VIRIDIS[i][k] as f64, VIRIDIS[i + 1][k] as f64);
        (a + (b - a) * f).round() as u8
    };
    RGBColor(mix(0), mix(1), mix(2))
}

/// A drawing failure, before it is tied to the file being drawn.
#[derive(Debug)]
pub(super) struct DrawErr(String);

impl<E: std::error::Error + Send + Sync> From<DrawingAreaErrorKind<E>> for DrawErr {
    fn from(e: DrawingAreaErrorKind<E>) -> Self {
        DrawErr(e.to_string())
    }
}

impl DrawErr {
    pub(super) fn at(self, path: &Path) -> PlotError {
        PlotError::Draw {
            path: path.to_path_buf(),
            message: self.0,
        }
    }
}

type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

pub(super) fn draw_figure<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    fig: &Figure,
    opts: &PlotOptions,
) -> Result<(), DrawErr>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let (pw, _) = opts.panel_size;
    let (panels_area, bar_area) = root.split_horizontally(pw * fig.panels.len() as u32);
    let areas = panels_area.split_evenly((1, fig.panels.len()));
    for (area, panel) in areas.iter().zip(&fig.panels) {
        draw_panel(area, panel, fig, opts)?;
    }
    // Paths alone (no field anywhere): a colour bar would stand for nothing.
    if fig.panels.iter().all(|p| p.arrows.is_empty()) {
        return Ok(());
    }
    draw_colour_bar(&bar_area, fig, opts)
}

fn chart_builder<'a, 'b, DB: DrawingBackend>(
    body: &'a DrawingArea<DB, Shift>,
) -> ChartBuilder<'a, 'b, DB> {
    let mut builder = ChartBuilder::on(body);
    builder
        .margin(MARGIN)
        .margin_right(MARGIN + 8)
        .x_label_area_size(X_LABEL_AREA)
        .y_label_area_size(Y_LABEL_AREA);
    builder
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &PreparedPanel,
    fig: &Figure,
    opts: &PlotOptions,
) -> Result<(), DrawErr>
where
    DB::ErrorType: 'static,
{
    let (title_area, body) = area.split_vertically(TITLE_HEIGHT);
    let (tw, th) = title_area.dim_in_pixel();
    let title_style = TextStyle::from((FONT, 24).into_font())
        .color(&BLACK)
        .pos(Pos::new(HPos::Center, VPos::Center));
    title_area.draw(&Text::new(
        panel.title.to_string(),
        ((tw / 2) as i32, (th / 2 + MARGIN / 2) as i32),
        title_style,
    ))?;

    // Building a chart without a caption draws nothing, so a first build measures the plotting
    // area and the second sets the equal-aspect ranges for it.
    let px = chart_builder(&body)
        .build_cartesian_2d(0.0..1.0, 0.0..1.0)?
        .plotting_area()
        .dim_in_pixel();
    let [x0, x1, y0, y1] = equal_aspect(fig.bounds, px);
    let mut chart: Chart<DB> = chart_builder(&body).build_cartesian_2d(x0..x1, y0..y1)?;
    let fmt = |v: &f64| tick_label(*v, 2);
    chart
        .configure_mesh()
        .x_desc(opts.x_label.as_str())
        .y_desc(opts.y_label.as_str())
        .axis_desc_style((FONT, 18))
        .label_style((FONT, 15))
        .x_labels(7)
        .y_labels(7)
        .x_label_formatter(&fmt)
        .y_label_formatter(&fmt)
        .bold_line_style(BLACK.mix(0.08))
        .light_line_style(TRANSPARENT)
        .draw()?;

    draw_arrows(&mut chart, &panel.arrows, fig)?;

    let mut labelled = false;
    for (trajectory, pieces) in &panel.trajectories {
        let colour = trajectory.style.colour();
        let line = colour.stroke_width(3);
        for (k, piece) in pieces.iter().enumerate() {
            let series = chart.draw_series(LineSeries::new(piece.iter().copied(), line))?;
            if k == 0 && !trajectory.label.is_empty() {
                labelled = true;
                series
                    .label(trajectory.label.as_str())
                    .legend(move |(x, y)| PathElement::new([(x, y), (x + 24, y)], line));
            }
        }
        if let Some(&start) = pieces.first().and_then(|p| p.first()) {
            chart.draw_series(std::iter::once(Circle::new(start, 5, colour.filled())))?;
        }
    }

    let marker_label = TextStyle::from((FONT, 17).into_font()).color(&BLACK);
    chart.draw_series(panel.markers.iter().map(|&(at, label)| {
        EmptyElement::at(at)
            + Circle::new((0, 0), 8, WHITE.filled())
            + Circle::new((0, 0), 8, BLACK.stroke_width(2))
            + Circle::new((0, 0), 2, BLACK.filled())
            + Text::new(label.to_string(), (11, -20), marker_label.clone())
    }))?;

    if labelled {
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .label_font((FONT, 16))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK.mix(0.5))
            .draw()?;
    }
    Ok(())
}

/// Arrows centred on their samples, all `fig.arrow_len` long, coloured by magnitude; zero vectors
/// are dots.
fn draw_arrows<DB: DrawingBackend>(
    chart: &mut Chart<DB>,
    arrows: &[Arrow],
    fig: &Figure,
) -> Result<(), DrawErr>
where
    DB::ErrorType: 'static,
{
    let len = fig.arrow_len;
    let (head_len, head_half) = (0.38 * len, 0.2 * len);
    for arrow in arrows {
        let colour = viridis(arrow.magnitude / fig.vmax);
        let (x, y) = arrow.at;
        let Some((dx, dy)) = arrow.dir else {
            chart.draw_series(std::iter::once(Circle::new((x, y), 2, colour.filled())))?;
            continue;
        };
        let tip = (x + 0.5 * len * dx, y + 0.5 * len * dy);
        let tail = (x - 0.5 * len * dx, y - 0.5 * len * dy);
        let base = (tip.0 - head_len * dx, tip.1 - head_len * dy);
        let (nx, ny) = (-dy * head_half, dx * head_half);
        chart.draw_series(std::iter::once(PathElement::new(
            [tail, base],
            colour.stroke_width(2),
        )))?;
        chart.draw_series(std::iter::once(Polygon::new(
            [tip, (base.0 + nx, base.1 + ny), (base.0 - nx, base.1 - ny)],
            colour.filled(),
        )))?;
    }
    Ok(())
}

/// The shared magnitude scale, from 0 to the largest magnitude of all panels, aligned with the
/// panels' plotting areas.
fn draw_colour_bar<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    fig: &Figure,
    opts: &PlotOptions,
) -> Result<(), DrawErr>
where
    DB::ErrorType: 'static,
{
    let (_, body) = area.split_vertically(TITLE_HEIGHT);
    let (w, _) = body.dim_in_pixel();
    let mut chart = ChartBuilder::on(&body)
        .margin_top(MARGIN)
        .margin_bottom(MARGIN + X_LABEL_AREA)
        .margin_left(8)
        .margin_right(8)
        .set_label_area_size(
            LabelAreaPosition::Right,
            w.saturating_sub(8 + 8 + 26).max(40),
        )
        .build_cartesian_2d(0.0..1.0, 0.0..fig.vmax)?;
    let fmt = |v: &f64| tick_label(*v, 3);
    chart
        .configure_mesh()
        .disable_x_axis()
        .disable_mesh()
        .y_desc(opts.colour_bar_label.as_str())
        .axis_desc_style((FONT, 16))
        .label_style((FONT, 14))
        .y_labels(6)
        .set_tick_mark_size(LabelAreaPosition::Right, 6)
        .y_label_formatter(&fmt)
        .draw()?;
    const STEPS: usize = 96;
    let step = fig.vmax / STEPS as f64;
    chart.draw_series((0..STEPS).map(|i| {
        let lo = i as f64 * step;
        Rectangle::new(
            [(0.0, lo), (1.0, lo + step)],
            viridis((i as f64 + 0.5) / STEPS as f64).filled(),
        )
    }))?;
    chart.draw_series(std::iter::once(Rectangle::new(
        [(0.0, 0.0), (1.0, fig.vmax)],
        BLACK.stroke_width(1),
    )))?;
    Ok(())
}

/// `v` with `digits` decimals, without the "-0.00" that rounding a tiny negative gives.
fn tick_label(v: f64, digits: usize) -> String {
    let v = if v.abs() < 0.5 * 10f64.powi(-(digits as i32)) {
        0.0
    } else {
        v
    };
    format!("{v:.digits$}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn viridis_ends_and_clamps() {
        assert_eq!(viridis(0.0), RGBColor(68, 1, 84));
        assert_eq!(viridis(1.0), RGBColor(253, 231, 37));
        assert_eq!(viridis(0.5), RGBColor(33, 145, 140));
        assert_eq!(viridis(-3.0), viridis(0.0));
        assert_eq!(viridis(7.0), viridis(1.0));
        assert_eq!(viridis(f64::NAN), viridis(0.0));
        // perceptually ordered: lightness (here the green channel) rises monotonically
        let greens: Vec<u8> = (0..=20).map(|i| viridis(i as f64 / 20.0).1).collect();
        assert!(greens.windows(2).all(|w| w[0] <= w[1]), "{greens:?}");
    }

    #[test]
    fn tick_labels_have_no_negative_zero() {
        assert_eq!(tick_label(-1e-17, 2), "0.00");
        assert_eq!(tick_label(-0.004, 2), "0.00");
        assert_eq!(tick_label(-0.006, 2), "-0.01");
        assert_eq!(tick_label(0.25, 3), "0.250");
    }
}
