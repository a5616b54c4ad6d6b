//! The demo's pictures (the paper's Fig. 3): each frame's attractor field, top view, before the
//! corrections with the demonstrated path and after them with the executed path.

use crate::plot::{FieldSample, Panel, Trajectory, TrajectoryStyle, grid, render};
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
