//! The report's pictures: Fig. 2 (correction time per round, by aspect), E4's object
//! positions coloured by outcome, and the first E1 teaching's paths round by round (drawn by its
//! run). Plain SVG written here: bars, dots and a few labels need no
//! chart library's font handling (the field figures of each run come from the demo's plotter).

use std::fmt::Write;
use std::path::{Path, PathBuf};

use crate::tables::{E1, E4, Report};

const WIDTH: f64 = 640.0;
const HEIGHT: f64 = 400.0;
/// Plot area inside the picture: left, top, right, bottom margins.
const MARGIN: (f64, f64, f64, f64) = (60.0, 40.0, 150.0, 50.0);

/// Fig. 2's aspects, with their colours.
const ASPECTS: [(&str, &str); 3] = [
    ("attractor", "#1f77b4"),
    ("γ", "#ff7f0e"),
    ("gripper", "#2ca02c"),
];

/// Escapes text for an SVG element.
fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// A tick label: as few decimals as the value needs.
fn tick(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let s = format!("{v:.2}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

/// A round number above `v` for an axis: 1, 2 or 5 times a power of ten.
fn nice_ceiling(v: f64) -> f64 {
    if !(v.is_finite() && v > 0.0) {
        return 1.0;
    }
    let p = 10f64.powf(v.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * p)
        .find(|c| *c >= v)
        .unwrap_or(10.0 * p)
}

struct Canvas {
    svg: String,
}

impl Canvas {
    fn new(title: &str) -> Self {
        let mut svg = String::new();
        let _ = write!(
            svg,
            r##"<svg xmlns="http://www.w3.org/2000/svg" width="{WIDTH}" height="{HEIGHT}" viewBox="0 0 {WIDTH} {HEIGHT}" font-family="sans-serif" font-size="12"><rect width="100%" height="100%" fill="white"/><text x="{}" y="22" text-anchor="middle" font-size="14">{}</text>"##,
            WIDTH / 2.0,
            esc(title)
        );
        Canvas { svg }
    }
    fn rect(&mut self, x: f64, y: f64, w: f64, h: f64, fill: &str) {
        let _ = write!(
            self.svg,
            r#"<rect x="{x:.1}" y="{y:.1}" width="{w:.1}" height="{h:.1}" fill="{fill}"/>"#
        );
    }
    fn line(&mut self, (x1, y1): (f64, f64), (x2, y2): (f64, f64), stroke: &str) {
        let _ = write!(
            self.svg,
            r#"<line x1="{x1:.1}" y1="{y1:.1}" x2="{x2:.1}" y2="{y2:.1}" stroke="{stroke}"/>"#
        );
    }
    fn text(&mut self, x: f64, y: f64, anchor: &str, s: &str) {
        let _ = write!(
            self.svg,
            r#"<text x="{x:.1}" y="{y:.1}" text-anchor="{anchor}">{}</text>"#,
            esc(s)
        );
    }
    fn dot(&mut self, x: f64, y: f64, fill: &str) {
        let _ = write!(
            self.svg,
            r#"<circle cx="{x:.1}" cy="{y:.1}" r="5" fill="{fill}" stroke="black" stroke-width="0.5"/>"#
        );
    }
    fn legend(&mut self, items: &[(&str, &str)]) {
        let x = WIDTH - MARGIN.2 + 20.0;
        for (i, (label, colour)) in items.iter().enumerate() {
            let y = MARGIN.1 + 10.0 + 20.0 * i as f64;
            self.rect(x, y - 10.0, 12.0, 12.0, colour);
            self.text(x + 18.0, y, "start", label);
        }
    }
    /// Axes with `ticks` labelled values on y (0 to `y_max`) and a label on each axis.
    fn axes(&mut self, y_max: f64, x_label: &str, y_label: &str) {
        let (l, t, r, b) = MARGIN;
        let (x0, y0, x1) = (l, HEIGHT - b, WIDTH - r);
        self.line((x0, t), (x0, y0), "black");
        self.line((x0, y0), (x1, y0), "black");
        for k in 0..=4 {
            let v = y_max * k as f64 / 4.0;
            let y = y0 - (y0 - t) * k as f64 / 4.0;
            self.line((x0 - 4.0, y), (x0, y), "black");
            self.text(x0 - 6.0, y + 4.0, "end", &tick(v));
        }
        self.text((x0 + x1) / 2.0, HEIGHT - 12.0, "middle", x_label);
        self.y_label(y_label);
    }
    /// The y axis's label, turned along the axis at the left edge.
    fn y_label(&mut self, s: &str) {
        let mid = (MARGIN.1 + HEIGHT - MARGIN.3) / 2.0;
        let _ = write!(
            self.svg,
            r#"<text x="16" y="{mid:.1}" text-anchor="middle" transform="rotate(-90 16 {mid:.1})">{}</text>"#,
            esc(s)
        );
    }
    fn finish(mut self) -> String {
        self.svg.push_str("</svg>\n");
        self.svg
    }
}

/// Fig. 2: for each teaching round, the mean correction time of each aspect, stacked.
pub fn fig2_svg(e1: &E1) -> String {
    let rounds = &e1.feedback_per_round_by_aspect_s;
    let mut c = Canvas::new("Fig. 2: correction time per teaching round");
    let tallest = rounds
        .iter()
        .map(|r| r.iter().filter(|v| v.is_finite()).sum::<f64>())
        .fold(0.0, f64::max);
    let y_max = nice_ceiling(tallest);
    c.axes(y_max, "teaching round", "correction time [s]");
    let (l, t, r, b) = MARGIN;
    let (x0, y0) = (l, HEIGHT - b);
    let slot = (WIDTH - r - l) / rounds.len().max(1) as f64;
    let scale = (y0 - t) / y_max;
    for (k, by) in rounds.iter().enumerate() {
        let x = x0 + slot * k as f64 + slot * 0.15;
        let mut top = y0;
        for (v, (_, colour)) in by.iter().zip(ASPECTS) {
            let h = if v.is_finite() { v * scale } else { 0.0 };
            top -= h;
            c.rect(x, top, slot * 0.7, h, colour);
        }
        c.text(x + slot * 0.35, y0 + 16.0, "middle", &(k + 1).to_string());
    }
    c.legend(&ASPECTS);
    c.finish()
}

/// Where each outcome is drawn, and in which colour.
fn outcome_colour(outcome: &str) -> &'static str {
    match outcome {
        "success" => "#2ca02c",
        "success after guidance" => "#98df8a",
        "missed" => "#ff7f0e",
        "toppled" | "dropped" => "#d62728",
        _ => "#7f7f7f",
    }
}

/// E4: the object's offsets from where it was taught (x, y, cm), coloured by outcome.
pub fn e4_svg(e4: &E4) -> String {
    let mut c = Canvas::new("E4: new object positions, one execution each");
    let reach = e4
        .positions
        .iter()
        .flat_map(|(p, _)| [p[0].abs(), p[1].abs()])
        .fold(0.0, f64::max);
    let half = nice_ceiling(reach * 100.0).max(1.0);
    let (l, t, r, b) = MARGIN;
    let (x0, y0, x1) = (l, HEIGHT - b, WIDTH - r);
    // Equal scales: the plot's width spans x, its height y, each over [−half, half] cm.
    let sx = (x1 - x0) / (2.0 * half);
    let sy = (y0 - t) / (2.0 * half);
    c.line((x0, t), (x0, y0), "black");
    c.line((x0, y0), (x1, y0), "black");
    c.line(((x0 + x1) / 2.0, t), ((x0 + x1) / 2.0, y0), "#cccccc");
    c.line((x0, (t + y0) / 2.0), (x1, (t + y0) / 2.0), "#cccccc");
    for (v, x) in [(-half, x0), (0.0, (x0 + x1) / 2.0), (half, x1)] {
        c.text(x, y0 + 16.0, "middle", &format!("{v}"));
    }
    for (v, y) in [(half, t + 4.0), (0.0, (t + y0) / 2.0 + 4.0), (-half, y0)] {
        c.text(x0 - 6.0, y, "end", &format!("{v}"));
    }
    c.text(
        (x0 + x1) / 2.0,
        HEIGHT - 12.0,
        "middle",
        "x offset from the taught object [cm]",
    );
    c.y_label("y offset [cm]");
    let mut seen: Vec<&str> = Vec::new();
    for (p, outcome) in &e4.positions {
        let x = (x0 + x1) / 2.0 + p[0] * 100.0 * sx;
        let y = (t + y0) / 2.0 - p[1] * 100.0 * sy;
        c.dot(x, y, outcome_colour(outcome));
        if !seen.contains(&outcome.as_str()) {
            seen.push(outcome.as_str());
        }
    }
    c.dot((x0 + x1) / 2.0, (t + y0) / 2.0, "white");
    let legend: Vec<(&str, &str)> = seen.iter().map(|o| (*o, outcome_colour(o))).collect();
    c.legend(&legend);
    c.finish()
}

/// Writes the report's pictures into `dir`; returns their paths.
pub fn write(report: &Report, dir: &Path) -> std::io::Result<Vec<PathBuf>> {
    let mut written = Vec::new();
    let mut put = |name: &str, svg: String| -> std::io::Result<()> {
        let path = dir.join(name);
        std::fs::write(&path, svg)?;
        written.push(path);
        Ok(())
    };
    if let Some(e1) = &report.e1 {
        put("fig2_corrections.svg", fig2_svg(e1))?;
        // The first teaching's paths, round by round, and its fields before and after the
        // corrections (Fig. 3), as its run drew them.
        if let Some(first) = e1.runs.first() {
            let run = dir.join("runs").join(&first.label);
            for (drawn, name) in [
                ("rounds.svg", "e1_rounds.svg"),
                ("field_object.svg", "fig3_object.svg"),
                ("field_goal.svg", "fig3_goal.svg"),
            ] {
                let drawn = run.join(drawn);
                if drawn.exists() {
                    put(name, std::fs::read_to_string(drawn)?)?;
                }
            }
        }
    }
    if let Some(e4) = &report.e4 {
        put("e4_positions.svg", e4_svg(e4))?;
    }
    Ok(written)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axis_ceilings_are_round() {
        assert_eq!(nice_ceiling(3.2), 5.0);
        assert_eq!(nice_ceiling(0.7), 1.0);
        assert_eq!(nice_ceiling(12.0), 20.0);
        assert_eq!(nice_ceiling(0.0), 1.0);
    }

    #[test]
    fn ticks_have_no_trailing_zeros() {
        assert_eq!(tick(0.0), "0");
        assert_eq!(tick(2.5), "2.5");
        assert_eq!(tick(10.0), "10");
    }

    #[test]
    fn text_is_escaped() {
        assert_eq!(esc("a<b & c>"), "a&lt;b &amp; c&gt;");
    }
}
