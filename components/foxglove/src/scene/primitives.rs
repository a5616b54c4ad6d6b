//! Foxglove's scene schemas as JSON, piece by piece: stamps, vectors, poses, colours,
//! transforms, entities and arrows.

use super::{SceneMessage, SceneSchema};
use glam::{DQuat, DVec3};
use serde_json::{Value, json};

pub(super) fn due(last: &mut Option<i64>, t: i64, period: i64) -> bool {
    if last.is_some_and(|l| t >= l && t - l < period) {
        return false;
    }
    *last = Some(t);
    true
}

pub(super) fn msg(
    topic: &'static str,
    schema: SceneSchema,
    time_us: i64,
    value: Value,
) -> SceneMessage {
    SceneMessage {
        topic,
        schema,
        time_us,
        value,
    }
}

/// LCM's (w, x, y, z), normalised; `None` if not a rotation.
pub(super) fn quat(wxyz: [f64; 4]) -> Option<DQuat> {
    let q = DQuat::from_xyzw(wxyz[1], wxyz[2], wxyz[3], wxyz[0]);
    let n = q.length();
    (n.is_finite() && n > 1e-9).then(|| q / n)
}

/// Log time (µs) as Foxglove's `time`; negative times (never in a log) clamp to 0.
pub fn stamp(t_us: i64) -> Value {
    let t = t_us.max(0);
    json!({"sec": t / 1_000_000, "nsec": (t % 1_000_000) * 1000})
}

pub(super) fn vec3(v: DVec3) -> Value {
    json!({"x": v.x, "y": v.y, "z": v.z})
}

pub(super) fn pose(p: DVec3, q: DQuat) -> Value {
    json!({"position": vec3(p), "orientation": {"x": q.x, "y": q.y, "z": q.z, "w": q.w}})
}

pub(super) fn color(r: f64, g: f64, b: f64, a: f64) -> Value {
    json!({"r": r, "g": g, "b": b, "a": a})
}

pub(super) fn transform(child: &str, p: DVec3, q: DQuat, t: i64) -> Value {
    json!({"timestamp": stamp(t), "parent_frame_id": "world", "child_frame_id": child,
           "translation": vec3(p), "rotation": {"x": q.x, "y": q.y, "z": q.z, "w": q.w}})
}

/// An entity with every primitive list empty, as the schema requires.
pub(super) fn entity(id: &str, frame: &str, t: i64) -> Value {
    json!({"timestamp": stamp(t), "frame_id": frame, "id": id,
           "lifetime": {"sec": 0, "nsec": 0}, "frame_locked": true, "metadata": [],
           "arrows": [], "cubes": [], "spheres": [], "cylinders": [], "lines": [],
           "triangles": [], "texts": [], "models": []})
}

/// An arrow from `from` along `v` (Foxglove's arrows point along their pose's +x); none for a
/// vector too short to draw.
pub(super) fn arrow(from: DVec3, v: DVec3, color: Value, diameter: f64) -> Option<Value> {
    let length = v.length();
    if !(length.is_finite() && length > 1e-4) {
        return None;
    }
    let q = DQuat::from_rotation_arc(DVec3::X, v / length);
    let head = (length * 0.3).min(0.02);
    Some(
        json!({"pose": pose(from, q), "shaft_length": length - head, "shaft_diameter": diameter,
                "head_length": head, "head_diameter": diameter * 2.5, "color": color}),
    )
}
