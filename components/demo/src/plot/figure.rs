//! What the pictures show, computed once for both backends: finite samples as arrows, trajectories
//! broken at non-finite points, shared bounds, magnitude scale and arrow length.

use super::{Panel, Trajectory};

/// One arrow, already filtered to finite values.
#[derive(Debug, Clone, Copy)]
pub(super) struct Arrow {
    pub(super) at: (f64, f64),
    /// Unit direction, or `None` for a zero vector (drawn as a dot).
    pub(super) dir: Option<(f64, f64)>,
    pub(super) magnitude: f64,
}

/// A run of finite points of a trajectory.
pub(super) type Piece = Vec<(f64, f64)>;

#[derive(Debug)]
pub(super) struct PreparedPanel<'a> {
    pub(super) title: &'a str,
    pub(super) arrows: Vec<Arrow>,
    /// Per trajectory: its pieces between non-finite points.
    pub(super) trajectories: Vec<(&'a Trajectory, Vec<Piece>)>,
    pub(super) markers: Vec<((f64, f64), &'a str)>,
}

/// Everything the drawing needs, computed once for both backends.
#[derive(Debug)]
pub(super) struct Figure<'a> {
    pub(super) panels: Vec<PreparedPanel<'a>>,
    /// Data bounds over all panels, padded (before the equal-aspect widening).
    pub(super) bounds: [f64; 4],
    /// Top of the shared magnitude scale (its bottom is 0).
    pub(super) vmax: f64,
    /// Arrow length in metres.
    pub(super) arrow_len: f64,
    pub(super) skipped_samples: usize,
    pub(super) skipped_points: usize,
    pub(super) skipped_markers: usize,
}

fn finite2(p: [f64; 2]) -> bool {
    p[0].is_finite() && p[1].is_finite()
}

impl<'a> Figure<'a> {
    pub(super) fn prepare(panels: &'a [Panel]) -> Self {
        let (mut skipped_samples, mut skipped_points, mut skipped_markers) = (0, 0, 0);
        let mut bounds = Bounds::default();
        let mut vmax = 0.0f64;
        let mut prepared = Vec::with_capacity(panels.len());
        for panel in panels {
            let mut arrows = Vec::with_capacity(panel.field.len());
            for s in &panel.field {
                let magnitude = s.vector[0].hypot(s.vector[1]);
                if !finite2(s.position) || !finite2(s.vector) || !magnitude.is_finite() {
                    skipped_samples += 1;
                    continue;
                }
                bounds.add(s.position);
                vmax = vmax.max(magnitude);
                let dir =
                    (magnitude > 0.0).then(|| (s.vector[0] / magnitude, s.vector[1] / magnitude));
                arrows.push(Arrow {
                    at: (s.position[0], s.position[1]),
                    dir,
                    magnitude,
                });
            }
            let mut trajectories = Vec::with_capacity(panel.trajectories.len());
            for t in &panel.trajectories {
                let mut pieces: Vec<Piece> = vec![Vec::new()];
                for &p in &t.points {
                    if finite2(p) {
                        bounds.add(p);
                        if let Some(piece) = pieces.last_mut() {
                            piece.push((p[0], p[1]));
                        }
                    } else {
                        skipped_points += 1;
                        if pieces.last().is_some_and(|piece| !piece.is_empty()) {
                            pieces.push(Vec::new());
                        }
                    }
                }
                pieces.retain(|piece| !piece.is_empty());
                trajectories.push((t, pieces));
            }
            let mut markers = Vec::with_capacity(panel.markers.len());
            for (p, label) in &panel.markers {
                if finite2(*p) {
                    bounds.add(*p);
                    markers.push(((p[0], p[1]), label.as_str()));
                } else {
                    skipped_markers += 1;
                }
            }
            prepared.push(PreparedPanel {
                title: &panel.title,
                arrows,
                trajectories,
                markers,
            });
        }
        let bounds = bounds.padded();
        let span = (bounds[1] - bounds[0]).max(bounds[3] - bounds[2]);
        let spacing = prepared
            .iter()
            .filter_map(|p| sample_spacing(&p.arrows))
            .fold(f64::INFINITY, f64::min);
        let arrow_len = if spacing.is_finite() {
            (0.8 * spacing).min(0.1 * span)
        } else {
            0.05 * span
        };
        Figure {
            panels: prepared,
            bounds,
            vmax: if vmax > 0.0 { vmax } else { 1.0 },
            arrow_len,
            skipped_samples,
            skipped_points,
            skipped_markers,
        }
    }
}

/// Running bounding box of finite points.
#[derive(Debug, Default)]
struct Bounds(Option<[f64; 4]>);

impl Bounds {
    fn add(&mut self, p: [f64; 2]) {
        let b = self.0.get_or_insert([p[0], p[0], p[1], p[1]]);
        b[0] = b[0].min(p[0]);
        b[1] = b[1].max(p[0]);
        b[2] = b[2].min(p[1]);
        b[3] = b[3].max(p[1]);
    }

    /// `[xmin, xmax, ymin, ymax]` with 6 % room on each side (the unit square when empty, 0.1 m
    /// around a single point).
    fn padded(&self) -> [f64; 4] {
        let Some([x0, x1, y0, y1]) = self.0 else {
            return [0.0, 1.0, 0.0, 1.0];
        };
        let span = (x1 - x0).max(y1 - y0);
        let pad = if span > 0.0 { 0.06 * span } else { 0.1 };
        [x0 - pad, x1 + pad, y0 - pad, y1 + pad]
    }
}

/// Median nearest-neighbour distance of the arrows (a grid's spacing), from at most 1500 of them.
fn sample_spacing(arrows: &[Arrow]) -> Option<f64> {
    let step = arrows.len().div_ceil(1500).max(1);
    let pts: Vec<(f64, f64)> = arrows.iter().step_by(step).map(|a| a.at).collect();
    let mut nearest: Vec<f64> = pts
        .iter()
        .enumerate()
        .filter_map(|(i, &(x, y))| {
            pts.iter()
                .enumerate()
                .filter(|&(j, _)| j != i)
                .map(|(_, &(u, v))| (u - x).hypot(v - y))
                .filter(|&d| d > 1e-12)
                .min_by(f64::total_cmp)
        })
        .collect();
    if nearest.is_empty() {
        return None;
    }
    nearest.sort_by(f64::total_cmp);
    Some(nearest[nearest.len() / 2])
}

/// Widens `[xmin, xmax, ymin, ymax]` about its centre so one metre spans as many pixels along x as
/// along y in a plotting area of `px` pixels.
pub(super) fn equal_aspect(b: [f64; 4], px: (u32, u32)) -> [f64; 4] {
    let (w, h) = (px.0.max(1) as f64, px.1.max(1) as f64);
    let per_px = ((b[1] - b[0]) / w).max((b[3] - b[2]) / h);
    let (cx, cy) = (0.5 * (b[0] + b[1]), 0.5 * (b[2] + b[3]));
    let (hx, hy) = (0.5 * per_px * w, 0.5 * per_px * h);
    [cx - hx, cx + hx, cy - hy, cy + hy]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plot::{FieldSample, TrajectoryStyle, grid};

    #[test]
    fn equal_aspect_gives_same_metres_per_pixel() {
        let b = equal_aspect([0.0, 1.0, 0.0, 0.2], (500, 400));
        let (sx, sy) = ((b[1] - b[0]) / 500.0, (b[3] - b[2]) / 400.0);
        assert!((sx - sy).abs() < 1e-12);
        // only widened, about the same centre
        assert!(b[0] <= 0.0 && b[1] >= 1.0 && b[2] <= 0.0 && b[3] >= 0.2);
        assert!((b[0] + b[1] - 1.0).abs() < 1e-12 && (b[2] + b[3] - 0.2).abs() < 1e-12);
    }

    #[test]
    fn arrow_length_follows_grid_spacing() {
        let panel = Panel {
            field: grid(0.0, 1.0, 0.0, 1.0, 11)
                .into_iter()
                .map(|p| FieldSample {
                    position: p,
                    vector: [1.0, 0.0],
                })
                .collect(),
            ..Panel::default()
        };
        let fig = Figure::prepare(std::slice::from_ref(&panel));
        assert!((fig.arrow_len - 0.08).abs() < 1e-9, "{}", fig.arrow_len);
        assert_eq!(fig.vmax, 1.0);
    }

    #[test]
    fn trajectories_break_at_non_finite_points() {
        let panel = Panel {
            trajectories: vec![Trajectory {
                label: "t".into(),
                points: vec![
                    [0.0, 0.0],
                    [f64::NAN, 1.0],
                    [1.0, 1.0],
                    [2.0, 1.0],
                    [0.0, f64::INFINITY],
                ],
                style: TrajectoryStyle::Executed,
            }],
            ..Panel::default()
        };
        let fig = Figure::prepare(std::slice::from_ref(&panel));
        assert_eq!(fig.skipped_points, 2);
        let pieces = &fig.panels[0].trajectories[0].1;
        assert_eq!(
            pieces,
            &vec![vec![(0.0, 0.0)], vec![(1.0, 1.0), (2.0, 1.0)]]
        );
    }
}
