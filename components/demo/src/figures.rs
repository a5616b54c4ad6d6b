//! The demo's pictures (the paper's Fig. 3): each frame's attractor field, top view, before the
//! corrections with the demonstrated path and after them with the executed path.

use crate::person::RoundRecord;
use crate::plot::{
    FieldSample, Panel, PlotOptions, Trajectory, TrajectoryStyle, grid, render, render_with,
};
use fluentpick_attractor::CorrectionStyle;
use fluentpick_attractor::glue::FramePolicy;
use glam::{DQuat, DVec3};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Arrows per side of the grid.
const GRID: usize = 21;

/// The attractor x_des − x over a grid in the base frame's x–y plane around `paths`, at the
/// height of the nearest point of the first path (the field is a function of 3-D position).
fn field(policy: &FramePolicy, paths: &[&[DVec3]], style: CorrectionStyle) -> Vec<FieldSample> {
    let all: Vec<DVec3> = paths.iter().flat_map(|p| p.iter().copied()).collect();
    let Some(first) = all.first() else {
        return Vec::new();
    };
    let (lo, hi) = all
        .iter()
        .fold((*first, *first), |(lo, hi), p| (lo.min(*p), hi.max(*p)));
    let margin = 0.05;
    let reference = paths.first().copied().unwrap_or(&[]);
    let pose = policy.frame_pose();
    let mut policy = policy.clone();
    grid(
        lo.x - margin,
        hi.x + margin,
        lo.y - margin,
        hi.y + margin,
        GRID,
    )
    .into_iter()
    .map(|[x, y]| {
        let z = reference
            .iter()
            .min_by(|a, b| {
                let da = (a.x - x).powi(2) + (a.y - y).powi(2);
                let db = (b.x - x).powi(2) + (b.y - y).powi(2);
                da.total_cmp(&db)
            })
            .map_or(first.z, |p| p.z);
        let at = DVec3::new(x, y, z);
        let local = pose.point_to_local(at);
        let q = policy.query(local, DQuat::from_xyzw(1.0, 0.0, 0.0, 0.0), style);
        let v = pose.point_to_base(q.position) - at;
        FieldSample {
            position: [x, y],
            vector: [v.x, v.y],
        }
    })
    .collect()
}

fn path2d(p: &[DVec3]) -> Vec<[f64; 2]> {
    p.iter().map(|p| [p.x, p.y]).collect()
}

/// Writes `field_<frame>.png` and `.svg` per frame; returns the files.
pub fn render_fields(
    out_dir: &Path,
    before: &BTreeMap<String, FramePolicy>,
    after: &BTreeMap<String, FramePolicy>,
    demonstrated: &[DVec3],
    executed: &[DVec3],
    markers: &[(DVec3, &str)],
    style: CorrectionStyle,
) -> anyhow::Result<Vec<PathBuf>> {
    let mut files = Vec::new();
    let marks: Vec<([f64; 2], String)> = markers
        .iter()
        .map(|(p, n)| ([p.x, p.y], n.to_string()))
        .collect();
    for (frame, b) in before {
        let Some(a) = after.get(frame) else { continue };
        let paths = [demonstrated, executed];
        let panels = [
            Panel {
                title: format!("{frame} frame: after the demonstration"),
                field: field(b, &paths, style),
                trajectories: vec![Trajectory {
                    label: "demonstrated".into(),
                    points: path2d(demonstrated),
                    style: TrajectoryStyle::Demonstrated,
                }],
                markers: marks.clone(),
            },
            Panel {
                title: format!("{frame} frame: after the corrections"),
                field: field(a, &paths, style),
                trajectories: vec![Trajectory {
                    label: "executed".into(),
                    points: path2d(executed),
                    style: TrajectoryStyle::Executed,
                }],
                markers: marks.clone(),
            },
        ];
        files.extend(render(&panels, out_dir, &format!("field_{frame}"))?);
    }
    Ok(files)
}

/// The colour of teaching round `i` of `n`: from light to dark blue, so the path's change over
/// the rounds reads at a glance.
fn round_colour(i: usize, n: usize) -> [u8; 3] {
    let s = if n > 1 {
        i as f64 / (n - 1) as f64
    } else {
        1.0
    };
    let mix = |light: f64, dark: f64| (light + (dark - light) * s).round() as u8;
    [mix(170.0, 8.0), mix(205.0, 48.0), mix(240.0, 107.0)]
}

/// Writes `rounds.png` and `.svg`: the end effector's path in every teaching round (top view,
/// light to dark blue), over the demonstration (black), with the last hands-off execution (red).
/// `paths[i]` is the path of the round `records[i]` judged.
pub fn render_rounds(
    out_dir: &Path,
    demonstrated: &[DVec3],
    paths: &[Vec<DVec3>],
    records: &[RoundRecord],
    markers: &[(DVec3, &str)],
) -> anyhow::Result<Vec<PathBuf>> {
    let rounds: Vec<(&RoundRecord, &Vec<DVec3>)> = records.iter().zip(paths).collect();
    let teaching: Vec<_> = rounds.iter().filter(|(r, _)| !r.autonomous).collect();
    let mut trajectories = vec![Trajectory {
        label: "demonstrated".into(),
        points: path2d(demonstrated),
        style: TrajectoryStyle::Demonstrated,
    }];
    for (i, (r, path)) in teaching.iter().enumerate() {
        // The first and the last round in the legend; the shades between speak for themselves.
        let named = i == 0 || i + 1 == teaching.len();
        trajectories.push(Trajectory {
            label: if named {
                format!("round {}", r.round)
            } else {
                String::new()
            },
            points: path2d(path),
            style: TrajectoryStyle::Custom(round_colour(i, teaching.len())),
        });
    }
    if let Some((_, path)) = rounds.iter().rev().find(|(r, _)| r.autonomous) {
        trajectories.push(Trajectory {
            label: "last hands-off execution".into(),
            points: path2d(path),
            style: TrajectoryStyle::Executed,
        });
    }
    let panel = Panel {
        title: "the end effector's path, round by round".into(),
        field: Vec::new(),
        trajectories,
        markers: markers
            .iter()
            .map(|(p, n)| ([p.x, p.y], n.to_string()))
            .collect(),
    };
    let opts = PlotOptions {
        // The narrowest allowed: there is no field to give a colour scale for.
        colour_bar_width: 80,
        ..PlotOptions::default()
    };
    Ok(render_with(&[panel], out_dir, "rounds", &opts)?.files)
}
