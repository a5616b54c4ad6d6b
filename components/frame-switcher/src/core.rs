//! The pure frame switcher: grasp state, frame poses and the end-effector position in;
//! the active frame (with its pose, reason and arrest flag) out. Time is injected (µs).

use crate::config::{Config, Mode};
use fluentpick_lcm::Schedule;
use glam::{DQuat, DVec3};

const US_PER_S: f64 = 1e6;

/// How confident a frame's policy is at a position expressed in that frame.
pub trait Confidence {
    /// σ²/(σf²+σn²) of `frame`'s policy at `position_in_frame`; `None`: no answer (yet).
    fn normalised_variance(&self, frame: &str, position_in_frame: DVec3) -> Option<f64>;
}

impl<F: Fn(&str, DVec3) -> Option<f64>> Confidence for F {
    fn normalised_variance(&self, frame: &str, position_in_frame: DVec3) -> Option<f64> {
        self(frame, position_in_frame)
    }
}

/// A confidence source that never answers.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoConfidence;

impl Confidence for NoConfidence {
    fn normalised_variance(&self, _: &str, _: DVec3) -> Option<f64> {
        None
    }
}

/// A rigid pose in the robot base frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    pub position: DVec3,
    pub orientation: DQuat,
}

impl Pose {
    /// From LCM order: orientation (w, x, y, z).
    pub fn from_wxyz(position: [f64; 3], q: [f64; 4]) -> Self {
        Self {
            position: DVec3::from_array(position),
            orientation: DQuat::from_xyzw(q[1], q[2], q[3], q[0]).normalize(),
        }
    }

    pub fn orientation_wxyz(&self) -> [f64; 4] {
        let q = self.orientation;
        [q.w, q.x, q.y, q.z]
    }

    /// A base-frame point expressed in this frame.
    pub fn to_local(&self, p: DVec3) -> DVec3 {
        self.orientation.inverse() * (p - self.position)
    }

    pub const IDENTITY: Pose = Pose {
        position: DVec3::ZERO,
        orientation: DQuat::IDENTITY,
    };
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Frame {
    Object,
    Goal,
    World,
}

impl Frame {
    pub fn name(self) -> &'static str {
        match self {
            Frame::Object => "object",
            Frame::Goal => "goal",
            Frame::World => "world",
        }
    }
}

/// A pose from perception (OBJECT_FRAME / GOAL_FRAME).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoseUpdate {
    pub valid: bool,
    pub pose: Pose,
}

/// What arrived since the last step; `None`/`false`: nothing new.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Inputs {
    /// FRANKA_GRIPPER_STATE.is_grasped.
    pub grasped: Option<bool>,
    /// ... and its width and busy flag, from the same message.
    pub fingers: Option<Fingers>,
    pub object_pose: Option<PoseUpdate>,
    pub goal_pose: Option<PoseUpdate>,
    /// End-effector position in the base frame (FRANKA_STATE).
    pub ee_position: Option<DVec3>,
    /// A teaching command that starts over (record start, go to start, reset).
    pub reset: bool,
    /// Whether the attractor is executing (MUDS_STATUS.phase): a tracked object's travel is
    /// measured within one execution.
    pub executing: Option<bool>,
}

/// The fingers as FRANKA_GRIPPER_STATE reports them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fingers {
    pub width: f64,
    /// A command is under way (moving, or still waiting out its delay): an "open" already sent
    /// after a closing on nothing is a recovery, not a miss.
    pub busy: bool,
}

/// One ACTIVE_FRAME message.
#[derive(Debug, Clone, PartialEq)]
pub struct ActiveFrame {
    pub utime: i64,
    pub frame: Frame,
    pub pose: Pose,
    pub arrest: bool,
    pub reason: String,
    pub switches: i32,
}

#[derive(Debug, Clone, Copy)]
struct PendingCheck {
    since_us: i64,
}

/// The frame switcher core.
#[derive(Debug, Clone)]
pub struct FrameSwitcher {
    cfg: Config,
    frame: Frame,
    object: Pose,
    goal: Pose,
    ee: Option<DVec3>,
    /// Debounce: the raw grasp signal, since when it has held, and the accepted value.
    raw_grasped: bool,
    raw_since_us: i64,
    grasped: bool,
    /// The fingers were last seen closed on nothing (a miss arrests on the change to it).
    closed_empty: bool,
    /// The attractor is executing (the last MUDS_STATUS said so).
    executing: bool,
    /// Within an execution, where the object stood when it was first seen in it (`None`
    /// until then): how far the hand may push a tracked object is measured from there.
    travel_from: Option<DVec3>,
    arrest: bool,
    reason: String,
    switches: i32,
    switch_utime: i64,
    pending: Option<PendingCheck>,
    changed: bool,
    publish_schedule: Schedule,
}

impl FrameSwitcher {
    pub fn new(cfg: Config) -> Self {
        let frame = match cfg.mode {
            Mode::ObjectGoal => Frame::Object,
            Mode::World => Frame::World,
        };
        let reason = match cfg.mode {
            Mode::ObjectGoal => "start: object frame until the object is grasped",
            Mode::World => "world frame (mode = \"world\")",
        };
        let publish_schedule = Schedule::new(cfg.publish_rate_hz);
        Self {
            object: Pose::from_wxyz(cfg.object.position, cfg.object.orientation),
            goal: Pose::from_wxyz(cfg.goal.position, cfg.goal.orientation),
            cfg,
            frame,
            ee: None,
            raw_grasped: false,
            raw_since_us: 0,
            grasped: false,
            // Fingers found closed at start-up are not a miss: only a closing is.
            closed_empty: true,
            executing: false,
            travel_from: None,
            arrest: false,
            reason: reason.to_string(),
            switches: 0,
            switch_utime: 0,
            pending: None,
            changed: true,
            publish_schedule,
        }
    }

    pub fn frame(&self) -> Frame {
        self.frame
    }

    pub fn arrested(&self) -> bool {
        self.arrest
    }

    pub fn switches(&self) -> i32 {
        self.switches
    }

    /// When the last switch happened (µs); answers about the new frame must be newer.
    pub fn switch_utime(&self) -> i64 {
        self.switch_utime
    }

    /// Whether a step with this grasp report (`None`: none arrived) may read the end-effector
    /// position: only the confidence check of a switch on grasp does, while it is awaited or
    /// while a grasp may complete one. A node can leave the robot state undecoded otherwise.
    pub fn reads_ee_position(&self, grasped: Option<bool>) -> bool {
        self.pending.is_some()
            || (self.cfg.mode == Mode::ObjectGoal
                && self.frame == Frame::Object
                && (self.raw_grasped || grasped == Some(true)))
    }

    /// Whether a confidence answer for the current frame is still awaited.
    pub fn awaiting_confidence(&self) -> bool {
        self.pending.is_some()
    }

    pub fn pose_of(&self, frame: Frame) -> Pose {
        match frame {
            Frame::Object => self.object,
            Frame::Goal => self.goal,
            Frame::World => Pose::IDENTITY,
        }
    }

    /// Feed what arrived; returns ACTIVE_FRAME when it changed or the periodic message is due.
    pub fn step(
        &mut self,
        now_us: i64,
        inputs: &Inputs,
        confidence: &dyn Confidence,
    ) -> Option<ActiveFrame> {
        let object_seen = self.take_poses(inputs);
        if let Some(p) = inputs.ee_position.filter(|p| p.is_finite()) {
            self.ee = Some(p);
        }
        if self.cfg.mode == Mode::ObjectGoal {
            // Fingers closed to (almost) nothing hold nothing, whatever the gripper says: the
            // Franka Hand reports a grasp that closed on air as successful within its 8 cm
            // tolerance.
            let on_nothing = inputs.fingers.is_some_and(|f| self.closed_to_nothing(f));
            if let Some(g) = inputs.grasped.map(|g| g && !on_nothing) {
                if g != self.raw_grasped {
                    self.raw_grasped = g;
                    self.raw_since_us = now_us;
                }
            }
            if inputs.reset {
                self.reset(now_us);
            }
            if let Some(e) = inputs.executing.filter(|e| *e != self.executing) {
                // A new execution measures from the object's first pose seen in it; none
                // measures outside one.
                self.executing = e;
                self.travel_from = None;
            }
            if self.executing && self.travel_from.is_none() && object_seen {
                self.travel_from = Some(self.object.position);
            }
            self.watch_the_object_travel();
            self.debounce(now_us);
            if let Some(f) = inputs.fingers {
                self.watch_for_a_miss(f);
            }
            self.check_confidence(now_us, confidence);
        }
        self.output(now_us)
    }

    /// Takes the poses that arrived; returns whether a new object pose was taken.
    fn take_poses(&mut self, inputs: &Inputs) -> bool {
        if !self.cfg.poses_from_bus {
            return false;
        }
        let ok = |u: &PoseUpdate| {
            u.valid && u.pose.position.is_finite() && u.pose.orientation.is_finite()
        };
        // The active frame's new pose goes out at once: the policy follows a tracked object.
        let object = inputs.object_pose.filter(ok);
        if let Some(u) = object {
            self.changed |= self.frame == Frame::Object && u.pose != self.object;
            self.object = u.pose;
        }
        if let Some(u) = inputs.goal_pose.filter(ok) {
            self.changed |= self.frame == Frame::Goal && u.pose != self.goal;
            self.goal = u.pose;
        }
        object.is_some()
    }

    /// Fingers this narrow hold none of the objects: closed on nothing.
    fn closed_to_nothing(&self, f: Fingers) -> bool {
        f.width < self.cfg.missed_grasp_width
    }

    /// Fingers that close on nothing while the object frame leads: the pick missed. Only the
    /// change to closed-and-empty arrests, so fingers already closed at start-up or still
    /// closed after a reset do not.
    fn watch_for_a_miss(&mut self, f: Fingers) {
        let empty = !f.busy && self.closed_to_nothing(f);
        if empty
            && !self.closed_empty
            && self.cfg.arrest_on_missed_grasp
            && self.frame == Frame::Object
            && !self.arrest
        {
            self.arrest(format!(
                "arrest: the fingers closed on nothing ({:.3} m) in the object frame; the pick missed",
                f.width
            ));
        }
        self.closed_empty = empty;
    }

    fn debounce(&mut self, now_us: i64) {
        if self.raw_grasped == self.grasped {
            return;
        }
        let hold_s = if self.raw_grasped {
            self.cfg.grasp_debounce_s
        } else {
            self.cfg.release_debounce_s
        };
        if ((now_us - self.raw_since_us) as f64) < hold_s * US_PER_S {
            return;
        }
        self.grasped = self.raw_grasped;
        if self.grasped && self.frame == Frame::Object {
            self.switch_to(now_us, Frame::Goal, "grasped: goal frame".into());
            self.pending = Some(PendingCheck { since_us: now_us });
        } else if !self.grasped
            && self.frame == Frame::Goal
            && (self.cfg.return_on_release || self.arrest)
        {
            self.switch_to(now_us, Frame::Object, "released: object frame".into());
        }
    }

    /// A tracked object pushed further than `max_object_travel` from where it stood at the
    /// start of the execution, and not yet held: the pick is not happening, and the hand would
    /// follow it on.
    fn watch_the_object_travel(&mut self) {
        let limit = self.cfg.max_object_travel;
        let Some(from) = self.travel_from else { return };
        let d = self.object.position.distance(from);
        if limit > 0.0 && d > limit && self.frame == Frame::Object && !self.arrest {
            self.arrest(format!(
                "arrest: the object was pushed {d:.2} m from where it stood as the execution began \
                 (max_object_travel {limit:.2} m) and is still not held"
            ));
        }
    }

    fn reset(&mut self, now_us: i64) {
        if self.frame != Frame::Object || self.arrest {
            self.switch_to(now_us, Frame::Object, "reset: object frame".into());
        }
        // A grasp still held is not a new grasp: only a fresh one switches again.
        self.grasped = self.raw_grasped;
    }

    fn switch_to(&mut self, now_us: i64, frame: Frame, reason: String) {
        tracing::info!(from = self.frame.name(), to = frame.name(), %reason, "frame switch");
        if frame != self.frame {
            self.switches += 1;
        }
        self.frame = frame;
        self.reason = reason;
        self.arrest = false;
        self.pending = None;
        self.switch_utime = now_us;
        self.changed = true;
    }

    fn check_confidence(&mut self, now_us: i64, confidence: &dyn Confidence) {
        let Some(pending) = self.pending else { return };
        let frame = self.frame;
        let answer = self
            .ee
            .map(|p| self.pose_of(frame).to_local(p))
            .and_then(|local| confidence.normalised_variance(frame.name(), local))
            .filter(|v| v.is_finite());
        let limit = self.cfg.confidence.max_normalised_variance;
        match answer {
            Some(v) if v <= limit => {
                self.reason = format!(
                    "grasped: goal frame; its policy is confident here (normalised variance {v:.2} <= {limit:.2})"
                );
                self.pending = None;
                self.changed = true;
            }
            Some(v) => {
                self.arrest(format!(
                    "arrest: the {} policy is not confident at the end-effector position after the switch \
                     (normalised variance {v:.2} > {limit:.2}); the frames are too far from where they were taught",
                    frame.name()
                ));
            }
            None => {
                let waited_s = (now_us - pending.since_us) as f64 / US_PER_S;
                if waited_s < self.cfg.confidence.answer_timeout_s {
                    return;
                }
                let why = if self.ee.is_none() {
                    "no end-effector position"
                } else {
                    "no confidence answer"
                };
                if self.cfg.confidence.arrest_when_unknown {
                    self.arrest(format!(
                        "arrest: {why} for the {} policy within {:.2} s of the switch",
                        frame.name(),
                        self.cfg.confidence.answer_timeout_s
                    ));
                } else {
                    self.reason = format!("grasped: goal frame; confidence unchecked ({why})");
                    self.pending = None;
                    self.changed = true;
                }
            }
        }
    }

    fn arrest(&mut self, reason: String) {
        tracing::warn!(%reason, "frame switch arrest");
        self.arrest = true;
        self.reason = reason;
        self.pending = None;
        self.changed = true;
    }

    fn output(&mut self, now_us: i64) -> Option<ActiveFrame> {
        // A change goes out at once, off the grid, without moving the grid.
        let due = self.publish_schedule.due(now_us);
        if !(self.changed || due) {
            return None;
        }
        self.changed = false;
        Some(ActiveFrame {
            utime: now_us,
            frame: self.frame,
            pose: self.pose_of(self.frame),
            arrest: self.arrest,
            reason: self.reason.clone(),
            switches: self.switches,
        })
    }
}

#[cfg(test)]
#[path = "core_tests.rs"]
mod tests;
