//! The 3D scene a person teaching the robot wants to see, derived from the LCM stream in
//! Foxglove's well-known schemas: the frames, the gripper, the objects and the goal region, where
//! the attractor pulls, the demonstrated and executed paths, and each policy's field on a grid
//! coloured by the GP's uncertainty. Pure: messages in, scene messages out, on the log's clock.
//!
//! Frames: `world` (the robot base) is the root; `ee` (the fingertip frame), `object` and
//! `goal` hang from it. Each policy's field is drawn in its own frame's coordinates, so it moves
//! with the object as the frame switcher's policies do.

use fluentpick_attractor::CorrectionStyle;
use fluentpick_attractor::glue::FramePolicy;
use fluentpick_lcm::Message;
use fluentpick_msgs::channels;
use fluentpick_msgs::fluentpick::{
    FrankaCommand, FrankaState, GripperState, MudsStatus, NamedPose, SimWorld,
};
use glam::{DQuat, DVec3};
use serde_json::{Value, json};
use std::collections::BTreeMap;

mod field;
mod primitives;

use field::field_entity;
pub use primitives::stamp;
use primitives::{arrow, color, due, entity, msg, pose, quat, transform, vec3};

/// The Foxglove schemas the scene uses, with their JSON Schemas (from foxglove-sdk, MIT).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum SceneSchema {
    FrameTransform,
    SceneUpdate,
    PosesInFrame,
}

impl SceneSchema {
    pub const ALL: [SceneSchema; 3] = [Self::FrameTransform, Self::SceneUpdate, Self::PosesInFrame];

    pub fn name(self) -> &'static str {
        match self {
            Self::FrameTransform => "foxglove.FrameTransform",
            Self::SceneUpdate => "foxglove.SceneUpdate",
            Self::PosesInFrame => "foxglove.PosesInFrame",
        }
    }

    pub fn json_schema(self) -> &'static str {
        match self {
            Self::FrameTransform => include_str!("../schemas/foxglove.FrameTransform.json"),
            Self::SceneUpdate => include_str!("../schemas/foxglove.SceneUpdate.json"),
            Self::PosesInFrame => include_str!("../schemas/foxglove.PosesInFrame.json"),
        }
    }
}

/// The scene's topics and their schemas.
pub const TOPICS: [(&str, SceneSchema); 8] = [
    (TF, SceneSchema::FrameTransform),
    (ROBOT, SceneSchema::SceneUpdate),
    (ATTRACTOR, SceneSchema::SceneUpdate),
    (WORLD, SceneSchema::SceneUpdate),
    (GOAL, SceneSchema::SceneUpdate),
    (FIELD, SceneSchema::SceneUpdate),
    (DEMONSTRATION, SceneSchema::PosesInFrame),
    (EXECUTION, SceneSchema::PosesInFrame),
];
pub const TF: &str = "/tf";
pub const ROBOT: &str = "/scene/robot";
pub const ATTRACTOR: &str = "/scene/attractor";
pub const WORLD: &str = "/scene/world";
pub const GOAL: &str = "/scene/goal";
pub const FIELD: &str = "/scene/field";
pub const DEMONSTRATION: &str = "/paths/demonstration";
pub const EXECUTION: &str = "/paths/execution";

/// One derived message.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneMessage {
    pub topic: &'static str,
    pub schema: SceneSchema,
    pub time_us: i64,
    pub value: Value,
}

/// Which LCM channels the scene reads (the channel table's names unless a lab renamed them).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SceneChannels {
    pub franka_state: String,
    pub franka_command: String,
    pub gripper_state: String,
    pub object_frame: String,
    pub goal_frame: String,
    pub muds_status: String,
    pub sim_world: String,
}

impl Default for SceneChannels {
    fn default() -> Self {
        Self {
            franka_state: channels::FRANKA_STATE.default_name(),
            franka_command: channels::FRANKA_COMMAND.default_name(),
            gripper_state: channels::FRANKA_GRIPPER_STATE.default_name(),
            object_frame: channels::OBJECT_FRAME.default_name(),
            goal_frame: channels::GOAL_FRAME.default_name(),
            muds_status: channels::MUDS_STATUS.default_name(),
            sim_world: channels::SIM_WORLD.default_name(),
        }
    }
}

/// Rate caps, µs between messages: the 1 kHz state stream would swamp a viewer.
const TF_PERIOD_US: i64 = 10_000;
const ROBOT_PERIOD_US: i64 = 50_000;
const WORLD_PERIOD_US: i64 = 100_000;
/// Path samples while a demonstration or an execution runs, and how often the path is sent.
const PATH_SAMPLE_US: i64 = 100_000;
const PATH_SEND_US: i64 = 500_000;
/// The objects' marker: SIM_WORLD carries poses, not sizes (m).
const OBJECT_MARKER: [f64; 3] = [0.06, 0.06, 0.12];
/// Grid spacing of the field (m) and the margin around the taught path.
const FIELD_SPACING: f64 = 0.03;
const FIELD_MARGIN: f64 = 0.05;
const FIELD_MAX_PER_AXIS: usize = 12;

#[derive(Debug, Default)]
struct Path {
    poses: Vec<(DVec3, DQuat)>,
    last_sample_us: Option<i64>,
    last_send_us: Option<i64>,
}

/// The scene's state between messages.
#[derive(Debug)]
pub struct Scene {
    channels: SceneChannels,
    style: CorrectionStyle,
    policies: BTreeMap<String, FramePolicy>,
    field_due: bool,
    /// Frames whose pose has come on the bus (the others are placed where their policy was
    /// taught, so a field shows even where no perception publishes the frame).
    seen_frames: Vec<&'static str>,
    ee: Option<(DVec3, DQuat)>,
    gripper_width: f64,
    phase: i8,
    demonstration: Path,
    execution: Path,
    last_tf_us: Option<i64>,
    last_robot_us: Option<i64>,
    last_attractor_us: Option<i64>,
    last_world_us: Option<i64>,
}

impl Scene {
    pub fn new(channels: SceneChannels) -> Self {
        Scene {
            channels,
            style: CorrectionStyle::GammaBounded,
            policies: BTreeMap::new(),
            field_due: false,
            seen_frames: Vec::new(),
            ee: None,
            gripper_width: 0.08,
            phase: MudsStatus::PHASE_IDLE,
            demonstration: Path::default(),
            execution: Path::default(),
            last_tf_us: None,
            last_robot_us: None,
            last_attractor_us: None,
            last_world_us: None,
        }
    }

    /// The policies whose fields to draw (replacing any before); sent with the next message.
    /// The field is the attractor's under the correction style MUDS_STATUS reports (γ bounded
    /// until one says otherwise), and is drawn again when the style changes.
    pub fn set_policies(&mut self, policies: BTreeMap<String, FramePolicy>) {
        self.policies = policies;
        self.field_due = true;
    }

    /// The scene messages one LCM message gives rise to (often none: rate caps).
    pub fn handle(&mut self, channel: &str, time_us: i64, bytes: &[u8]) -> Vec<SceneMessage> {
        let mut out = Vec::new();
        if self.field_due {
            self.field_due = false;
            self.taught_frames(time_us, &mut out);
            out.push(self.field(time_us));
        }
        let c = &self.channels;
        if channel == c.franka_state {
            if let Ok(s) = FrankaState::decode(bytes) {
                self.on_state(&s, time_us, &mut out);
            }
        } else if channel == c.franka_command {
            if let Ok(cmd) = FrankaCommand::decode(bytes) {
                self.on_command(&cmd, time_us, &mut out);
            }
        } else if channel == c.gripper_state {
            if let Ok(g) = GripperState::decode(bytes) {
                if g.width.is_finite() {
                    self.gripper_width = g.width;
                }
            }
        } else if channel == c.object_frame || channel == c.goal_frame {
            if let Ok(p) = NamedPose::decode(bytes) {
                let frame = if channel == c.object_frame {
                    "object"
                } else {
                    "goal"
                };
                self.on_frame(frame, &p, time_us, &mut out);
            }
        } else if channel == c.muds_status {
            if let Ok(m) = MudsStatus::decode(bytes) {
                self.on_status(&m, time_us, &mut out);
            }
        } else if channel == c.sim_world {
            if let Ok(w) = SimWorld::decode(bytes) {
                self.on_world(&w, time_us, &mut out);
            }
        }
        out
    }

    fn on_state(&mut self, s: &FrankaState, t: i64, out: &mut Vec<SceneMessage>) {
        let Some(q) = quat(s.orientation) else {
            return;
        };
        let p = DVec3::from_array(s.position);
        if !p.is_finite() {
            return;
        }
        self.ee = Some((p, q));
        if due(&mut self.last_tf_us, t, TF_PERIOD_US) {
            out.push(msg(
                TF,
                SceneSchema::FrameTransform,
                t,
                transform("ee", p, q, t),
            ));
        }
        if due(&mut self.last_robot_us, t, ROBOT_PERIOD_US) {
            out.push(msg(ROBOT, SceneSchema::SceneUpdate, t, self.robot(s, t)));
        }
        let phase = self.phase;
        for (path, topic, active) in [
            (
                &mut self.demonstration,
                DEMONSTRATION,
                MudsStatus::PHASE_RECORDING,
            ),
            (&mut self.execution, EXECUTION, MudsStatus::PHASE_EXECUTING),
        ] {
            if phase != active {
                continue;
            }
            if due(&mut path.last_sample_us, t, PATH_SAMPLE_US) {
                path.poses.push((p, q));
            }
            if due(&mut path.last_send_us, t, PATH_SEND_US) {
                out.push(msg(topic, SceneSchema::PosesInFrame, t, poses(path, t)));
            }
        }
    }

    fn robot(&self, s: &FrankaState, t: i64) -> Value {
        // The Franka Hand's fingers open along the fingertip frame's y axis.
        let half = (self.gripper_width / 2.0).clamp(0.0, 0.05);
        let finger = |y: f64| {
            json!({"pose": pose(DVec3::new(0.0, y, -0.01), DQuat::IDENTITY),
                   "size": vec3(DVec3::new(0.015, 0.01, 0.04)), "color": color(0.2, 0.2, 0.2, 1.0)})
        };
        let palm = json!({"pose": pose(DVec3::new(0.0, 0.0, -0.045), DQuat::IDENTITY),
                          "size": vec3(DVec3::new(0.04, 0.2, 0.03)), "color": color(0.85, 0.85, 0.85, 1.0)});
        let mut gripper = entity("gripper", "ee", t);
        gripper["cubes"] = json!([finger(half + 0.005), finger(-half - 0.005), palm]);
        let mut equilibrium = entity("equilibrium", "world", t);
        if let Some(q) = quat(s.attractor_orientation) {
            let e = DVec3::from_array(s.attractor_position);
            if e.is_finite() {
                equilibrium["spheres"] = json!([{"pose": pose(e, q),
                    "size": vec3(DVec3::splat(0.012)), "color": color(0.1, 0.4, 1.0, 0.8)}]);
            }
        }
        json!({"deletions": [], "entities": [gripper, equilibrium]})
    }

    fn on_command(&mut self, c: &FrankaCommand, t: i64, out: &mut Vec<SceneMessage>) {
        let (Some((x, _)), target) = (self.ee, DVec3::from_array(c.attractor_position)) else {
            return;
        };
        if !target.is_finite() || !due(&mut self.last_attractor_us, t, ROBOT_PERIOD_US) {
            return;
        }
        let mut e = entity("attractor", "world", t);
        e["arrows"] = json!(
            arrow(x, target - x, color(1.0, 0.55, 0.0, 1.0), 0.004)
                .into_iter()
                .collect::<Vec<_>>()
        );
        e["metadata"] = json!([{"key": "kind", "value": c.kind.to_string()},
                               {"key": "deadman", "value": c.deadman.to_string()}]);
        out.push(msg(
            ATTRACTOR,
            SceneSchema::SceneUpdate,
            t,
            json!({"deletions": [], "entities": [e]}),
        ));
    }

    /// Transforms for the policies' frames not seen on the bus, at their taught poses.
    fn taught_frames(&self, t: i64, out: &mut Vec<SceneMessage>) {
        for policy in self.policies.values() {
            let frame = policy.frame();
            if frame == "world" || self.seen_frames.contains(&frame) {
                continue;
            }
            let pose = policy.frame_pose();
            let (p, q) = (pose.position, pose.orientation);
            out.push(msg(
                TF,
                SceneSchema::FrameTransform,
                t,
                transform(frame, p, q, t),
            ));
        }
    }

    fn on_frame(
        &mut self,
        frame: &'static str,
        p: &NamedPose,
        t: i64,
        out: &mut Vec<SceneMessage>,
    ) {
        let Some(q) = quat(p.orientation) else {
            return;
        };
        let pos = DVec3::from_array(p.position);
        if !p.valid || !pos.is_finite() {
            return;
        }
        if !self.seen_frames.contains(&frame) {
            self.seen_frames.push(frame);
        }
        out.push(msg(
            TF,
            SceneSchema::FrameTransform,
            t,
            transform(frame, pos, q, t),
        ));
        if frame == "goal" {
            let mut e = entity("goal_marker", "goal", t);
            e["cubes"] = json!([{"pose": pose(DVec3::ZERO, DQuat::IDENTITY),
                "size": vec3(DVec3::new(0.1, 0.1, 0.005)), "color": color(0.1, 0.8, 0.3, 0.35)}]);
            out.push(msg(
                GOAL,
                SceneSchema::SceneUpdate,
                t,
                json!({"deletions": [], "entities": [e]}),
            ));
        }
    }

    fn on_status(&mut self, m: &MudsStatus, t: i64, out: &mut Vec<SceneMessage>) {
        let style = match m.correction_style {
            MudsStatus::STYLE_ATTRACTOR_ONLY => CorrectionStyle::AttractorOnly,
            MudsStatus::STYLE_DMP => CorrectionStyle::Dmp,
            _ => CorrectionStyle::GammaBounded,
        };
        if style != self.style {
            self.style = style;
            self.field_due = !self.policies.is_empty();
        }
        let previous = self.phase;
        self.phase = m.phase;
        if previous == m.phase {
            return;
        }
        // A path starts afresh when its phase begins and is sent whole when it ends.
        for (path, topic, active) in [
            (
                &mut self.demonstration,
                DEMONSTRATION,
                MudsStatus::PHASE_RECORDING,
            ),
            (&mut self.execution, EXECUTION, MudsStatus::PHASE_EXECUTING),
        ] {
            if m.phase == active {
                *path = Path::default();
            } else if previous == active {
                out.push(msg(topic, SceneSchema::PosesInFrame, t, poses(path, t)));
            }
        }
    }

    fn on_world(&mut self, w: &SimWorld, t: i64, out: &mut Vec<SceneMessage>) {
        if !due(&mut self.last_world_us, t, WORLD_PERIOD_US) {
            return;
        }
        let mut objects = entity("objects", "world", t);
        let cylinders: Vec<Value> = (0..w.positions.len().min(w.orientations.len()))
            .filter_map(|i| {
                let q = quat(w.orientations[i])?;
                let base = DVec3::from_array(w.positions[i]);
                // The marker's centre: SIM_WORLD gives the centre of the base.
                let centre = base + q * DVec3::new(0.0, 0.0, OBJECT_MARKER[2] / 2.0);
                centre.is_finite().then(|| {
                    let (r, g, b) = state_colour(w.states.get(i).copied().unwrap_or(0));
                    json!({"pose": pose(centre, q), "size": vec3(DVec3::from_array(OBJECT_MARKER)),
                           "bottom_scale": 1.0, "top_scale": 1.0, "color": color(r, g, b, 0.9)})
                })
            })
            .collect();
        objects["cylinders"] = json!(cylinders);
        let texts: Vec<Value> = w
            .names
            .iter()
            .zip(&w.positions)
            .filter(|(_, p)| p.iter().all(|x| x.is_finite()))
            .map(|(n, p)| {
                let at = DVec3::from_array(*p) + DVec3::new(0.0, 0.0, OBJECT_MARKER[2] + 0.03);
                json!({"pose": pose(at, DQuat::IDENTITY), "billboard": true, "font_size": 14.0,
                       "scale_invariant": true, "color": color(1.0, 1.0, 1.0, 1.0), "text": n})
            })
            .collect();
        objects["texts"] = json!(texts);
        let mut region = entity("goal_region", "world", t);
        let (g, h) = (
            DVec3::from_array(w.goal_position),
            DVec3::from_array(w.goal_half_extent),
        );
        if g.is_finite() && h.is_finite() {
            region["cubes"] = json!([{"pose": pose(g, DQuat::IDENTITY), "size": vec3(h * 2.0),
                                      "color": color(0.1, 0.8, 0.3, 0.25)}]);
        }
        out.push(msg(
            WORLD,
            SceneSchema::SceneUpdate,
            t,
            json!({"deletions": [], "entities": [objects, region]}),
        ));
    }

    /// Each policy's field: x_des − x on a grid around its training points, in the policy's
    /// frame, coloured from green (certain) to red (normalised variance 1), and its training
    /// points as a line.
    fn field(&mut self, t: i64) -> SceneMessage {
        let style = self.style;
        let entities: Vec<Value> = self
            .policies
            .iter_mut()
            .map(|(name, policy)| field_entity(name, policy, style, t))
            .collect();
        msg(
            FIELD,
            SceneSchema::SceneUpdate,
            t,
            json!({
                "deletions": [{"timestamp": stamp(t), "type": 1, "id": ""}],
                "entities": entities
            }),
        )
    }
}

fn poses(path: &Path, t: i64) -> Value {
    json!({"timestamp": stamp(t), "frame_id": "world",
           "poses": path.poses.iter().map(|(p, q)| pose(*p, *q)).collect::<Vec<_>>()})
}

fn state_colour(state: i8) -> (f64, f64, f64) {
    match state {
        SimWorld::STATE_GRASPED => (0.2, 0.5, 1.0),
        SimWorld::STATE_PLACED => (0.1, 0.8, 0.3),
        SimWorld::STATE_TOPPLED | SimWorld::STATE_DROPPED => (0.9, 0.2, 0.2),
        SimWorld::STATE_PUSHED => (1.0, 0.7, 0.1),
        _ => (0.9, 0.9, 0.9),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn state(t: i64, x: f64) -> Vec<u8> {
        FrankaState {
            utime: t,
            position: [x, 0.0, 0.3],
            orientation: [0.0, 1.0, 0.0, 0.0],
            attractor_position: [x, 0.0, 0.3],
            attractor_orientation: [0.0, 1.0, 0.0, 0.0],
            ..Default::default()
        }
        .encode()
        .unwrap()
    }

    fn status(phase: i8) -> Vec<u8> {
        MudsStatus {
            phase,
            ..Default::default()
        }
        .encode()
        .unwrap()
    }

    /// A policy taught by a 2 s straight demonstration along x in the object frame, at 0.3 m/s:
    /// its Δx labels reach the 4 cm bound, where the bounded and unbounded fields differ.
    fn straight_policy() -> FramePolicy {
        use fluentpick_attractor::recorder::FrameSegment;
        let samples = (0..=200)
            .map(|i| {
                let t = f64::from(i) * 0.01;
                (t, DVec3::new(0.3 * t, 0.0, 0.2), DQuat::IDENTITY, 0.08)
            })
            .collect();
        let seg = FrameSegment {
            frame: "object".into(),
            frame_pose: Default::default(),
            samples,
        };
        let cfg = fluentpick_attractor::AttractorConfig::default();
        FramePolicy::train(
            &seg,
            (DVec3::new(0.0, 0.0, 0.2), DQuat::IDENTITY),
            &cfg,
            CorrectionStyle::GammaBounded,
            1,
        )
        .unwrap()
    }

    fn styled(style: i8) -> Vec<u8> {
        MudsStatus {
            correction_style: style,
            ..Default::default()
        }
        .encode()
        .unwrap()
    }

    fn fields(out: &[SceneMessage]) -> Vec<&Value> {
        out.iter()
            .filter(|m| m.topic == FIELD)
            .map(|m| &m.value)
            .collect()
    }

    #[test]
    fn draws_the_field_when_given_policies_and_again_when_the_style_changes() {
        let c = SceneChannels::default();
        let mut s = Scene::new(c.clone());
        s.set_policies(BTreeMap::from([("object".to_string(), straight_policy())]));
        let first = s.handle(&c.franka_state, 0, &state(0, 0.0));
        let bounded = fields(&first);
        assert_eq!(bounded.len(), 1);
        // Once: not with every message.
        assert!(fields(&s.handle(&c.franka_state, 1000, &state(1000, 0.0))).is_empty());
        // The same style again: nothing; the other style: the field again, and another one.
        let same = s.handle(
            &c.muds_status,
            3000,
            &styled(MudsStatus::STYLE_GAMMA_BOUNDED),
        );
        assert!(fields(&same).is_empty());
        s.handle(
            &c.muds_status,
            4000,
            &styled(MudsStatus::STYLE_ATTRACTOR_ONLY),
        );
        let next = s.handle(&c.franka_state, 5000, &state(5000, 0.0));
        let unbounded = fields(&next);
        assert_eq!(unbounded.len(), 1);
        let arrows = |v: &Value| v["entities"][0]["arrows"].clone();
        assert_ne!(arrows(bounded[0]), arrows(unbounded[0]));
    }

    #[test]
    fn caps_the_state_stream_and_tracks_the_end_effector() {
        let mut s = Scene::new(SceneChannels::default());
        let mut tf = 0;
        for i in 0..1000 {
            let t = i * 1000;
            for m in s.handle("FRANKA_STATE", t, &state(t, 0.4)) {
                if m.topic == TF {
                    tf += 1;
                    assert_eq!(m.value["child_frame_id"], "ee");
                    assert_eq!(m.value["translation"]["x"], 0.4);
                    // LCM (w, x, y, z) = (0, 1, 0, 0) is Foxglove's x = 1, w = 0.
                    assert_eq!(m.value["rotation"]["x"], 1.0);
                }
            }
        }
        assert_eq!(tf, 100, "1 s of 1 kHz state at the 100 Hz cap");
    }

    #[test]
    fn records_the_demonstrated_path_while_recording_and_sends_it_whole_at_the_end() {
        let mut s = Scene::new(SceneChannels::default());
        s.handle("MUDS_STATUS", 0, &status(MudsStatus::PHASE_RECORDING));
        for i in 0..2000 {
            s.handle("FRANKA_STATE", i * 1000, &state(i * 1000, i as f64 * 1e-4));
        }
        let out = s.handle(
            "MUDS_STATUS",
            2_000_000,
            &status(MudsStatus::PHASE_TRAINING),
        );
        let path = out.iter().find(|m| m.topic == DEMONSTRATION).unwrap();
        assert_eq!(
            path.value["poses"].as_array().unwrap().len(),
            20,
            "10 Hz for 2 s"
        );
        assert_eq!(path.value["frame_id"], "world");
        // Nothing is added outside the phase.
        let later = s.handle("FRANKA_STATE", 2_500_000, &state(2_500_000, 0.0));
        assert!(later.iter().all(|m| m.topic != DEMONSTRATION));
    }

    #[test]
    fn draws_the_goal_region_and_objects_from_the_simulated_world() {
        let mut s = Scene::new(SceneChannels::default());
        let w = SimWorld {
            num_objects: 1,
            names: vec!["bottle".into()],
            positions: vec![[0.5, 0.1, 0.0]],
            orientations: vec![[1.0, 0.0, 0.0, 0.0]],
            states: vec![SimWorld::STATE_PLACED],
            goal_position: [0.4, -0.3, 0.16],
            goal_half_extent: [0.1, 0.05, 0.02],
            ..Default::default()
        };
        let out = s.handle("SIM_WORLD", 0, &w.encode().unwrap());
        let entities = out[0].value["entities"].as_array().unwrap();
        assert_eq!(entities[0]["cylinders"].as_array().unwrap().len(), 1);
        assert_eq!(entities[0]["texts"][0]["text"], "bottle");
        let cube = &entities[1]["cubes"][0];
        assert_eq!(cube["size"]["x"], 0.2);
        assert_eq!(cube["pose"]["position"]["z"], 0.16);
    }

    #[test]
    fn points_the_attractor_arrow_from_the_end_effector_to_the_target() {
        let mut s = Scene::new(SceneChannels::default());
        s.handle("FRANKA_STATE", 0, &state(0, 0.4));
        let c = FrankaCommand {
            attractor_position: [0.4, 0.03, 0.3],
            attractor_orientation: [1.0, 0.0, 0.0, 0.0],
            ..Default::default()
        };
        let out = s.handle("FRANKA_COMMAND", 1000, &c.encode().unwrap());
        let a = &out[0].value["entities"][0]["arrows"][0];
        let total = a["shaft_length"].as_f64().unwrap() + a["head_length"].as_f64().unwrap();
        assert!((total - 0.03).abs() < 1e-12);
        // +x turned onto +y: a quarter turn about z.
        assert!((a["pose"]["orientation"]["z"].as_f64().unwrap() - 0.5f64.sqrt()).abs() < 1e-9);
    }

    #[test]
    fn ignores_messages_it_cannot_use() {
        let mut s = Scene::new(SceneChannels::default());
        assert!(s.handle("FRANKA_STATE", 0, &[1, 2, 3]).is_empty());
        let nan = FrankaState {
            position: [f64::NAN, 0.0, 0.0],
            orientation: [1.0, 0.0, 0.0, 0.0],
            ..Default::default()
        };
        assert!(
            s.handle("FRANKA_STATE", 0, &nan.encode().unwrap())
                .is_empty()
        );
        assert!(s.handle("SOMETHING_ELSE", 0, &[]).is_empty());
    }
}
