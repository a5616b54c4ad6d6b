//! A policy's field for the scene: x_des − x on a grid around its training points, coloured by
//! the GP's uncertainty, and the points themselves.

use super::primitives::{arrow, color, entity, pose, vec3};
use super::{FIELD_MARGIN, FIELD_MAX_PER_AXIS, FIELD_SPACING};
use fluentpick_attractor::CorrectionStyle;
use fluentpick_attractor::glue::FramePolicy;
use glam::{DQuat, DVec3};
use serde_json::{Value, json};

pub(super) fn field_entity(
    name: &str,
    policy: &mut FramePolicy,
    style: CorrectionStyle,
    t: i64,
) -> Value {
    let points: Vec<DVec3> = (0..policy.points())
        .map(|i| {
            let x = policy.policy().gp().input(i);
            DVec3::new(x[0], x[1], x[2])
        })
        .filter(|p| p.is_finite())
        .collect();
    let mut e = entity(&format!("field/{name}"), policy.frame(), t);
    e["metadata"] = json!([{"key": "points", "value": points.len().to_string()}]);
    let Some(first) = points.first() else {
        return e;
    };
    let (lo, hi) = points
        .iter()
        .fold((*first, *first), |(lo, hi), p| (lo.min(*p), hi.max(*p)));
    let (lo, hi) = (
        lo - DVec3::splat(FIELD_MARGIN),
        hi + DVec3::splat(FIELD_MARGIN),
    );
    let n = |a: f64, b: f64| {
        (((b - a) / FIELD_SPACING).ceil() as usize + 1).clamp(2, FIELD_MAX_PER_AXIS)
    };
    let (nx, ny, nz) = (n(lo.x, hi.x), n(lo.y, hi.y), n(lo.z, hi.z));
    let at = |i: usize, k: usize, a: f64, b: f64| a + (b - a) * i as f64 / (k - 1) as f64;
    let mut arrows = Vec::new();
    for i in 0..nx {
        for j in 0..ny {
            for k in 0..nz {
                let x = DVec3::new(
                    at(i, nx, lo.x, hi.x),
                    at(j, ny, lo.y, hi.y),
                    at(k, nz, lo.z, hi.z),
                );
                let q = policy.query(x, DQuat::IDENTITY, style);
                let v = q.normalised_variance.clamp(0.0, 1.0);
                let c = color(v, 1.0 - v, 0.1, 0.9);
                arrows.extend(arrow(x, q.position - x, c, 0.002));
            }
        }
    }
    e["arrows"] = json!(arrows);
    e["lines"] = json!([{"type": 0, "pose": pose(DVec3::ZERO, DQuat::IDENTITY), "thickness": 3.0,
        "scale_invariant": true, "points": points.iter().map(|p| vec3(*p)).collect::<Vec<_>>(),
        "color": color(0.2, 0.6, 1.0, 1.0), "colors": [], "indices": []}]);
    e
}
