//! The bus node: FRANKA_GRIPPER_STATE, FRANKA_STATE, OBJECT_FRAME, GOAL_FRAME, MUDS_STATUS and
//! TELEOP in, ACTIVE_FRAME out. Single-threaded: a lockstep runner calls `step(now_us)`.

use crate::config::Config;
use crate::core::{ActiveFrame, Confidence, Fingers, FrameSwitcher, Inputs, Pose, PoseUpdate};
use fluentpick_lcm::{Lcm, LcmError, Message, ReceivedMessage, TypedSubscription, literal_channel};
use fluentpick_msgs::fluentpick::{
    ActiveFrame as ActiveFrameMsg, FrankaState, GripperState, MudsStatus, NamedPose, Teleop,
};
use fluentpick_node::{Node, NodeError, Ports};
use glam::DVec3;

/// Live, the switcher looks at its inputs every 2 ms: a grasp or a new object pose is passed on
/// within that.
const LIVE_PERIOD_US: i64 = 2000;

/// Confidence over the bus: the normalised variance of the first MUDS_STATUS that reports the
/// asked frame while executing and arrived after the switch.
#[derive(Debug, Clone, Default)]
pub struct StatusConfidence {
    latest: Option<(MudsStatus, i64)>,
    switch_utime: i64,
}

impl StatusConfidence {
    pub fn observe(&mut self, status: MudsStatus, received_us: i64) {
        self.latest = Some((status, received_us));
    }

    /// Answers only from statuses received after this time.
    pub fn set_switch_utime(&mut self, utime: i64) {
        self.switch_utime = utime;
    }
}

impl Confidence for StatusConfidence {
    fn normalised_variance(&self, frame: &str, _position_in_frame: DVec3) -> Option<f64> {
        let (s, received) = self.latest.as_ref()?;
        (*received > self.switch_utime
            && s.frame == frame
            && s.phase == MudsStatus::PHASE_EXECUTING)
            .then_some(s.normalised_variance)
    }
}

/// The frame switcher on the bus.
pub struct FrameSwitcherNode {
    core: FrameSwitcher,
    lcm: Lcm,
    channel_out: String,
    ports: Ports,
    gripper: TypedSubscription<GripperState>,
    state: TypedSubscription<FrankaState>,
    object: TypedSubscription<NamedPose>,
    goal: TypedSubscription<NamedPose>,
    status: TypedSubscription<MudsStatus>,
    teleop: TypedSubscription<Teleop>,
    bus_confidence: StatusConfidence,
    /// The newest FRANKA_STATE not yet decoded.
    newest_state: Option<ReceivedMessage>,
    /// In-process confidence (the attractor's policies); the bus answer is used when it has none.
    confidence: Option<Box<dyn Confidence + Send>>,
    last_command_sequence: Option<i32>,
}

impl std::fmt::Debug for FrameSwitcherNode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FrameSwitcherNode")
            .field("core", &self.core)
            .field("in_process_confidence", &self.confidence.is_some())
            .finish_non_exhaustive()
    }
}

fn sub<M: Message>(lcm: &Lcm, channel: &str) -> Result<TypedSubscription<M>, LcmError> {
    lcm.subscribe_typed(&literal_channel(channel))
}

impl FrameSwitcherNode {
    /// Confidence from MUDS_STATUS after the switch.
    pub fn new(cfg: Config, lcm: &Lcm) -> Result<Self, LcmError> {
        let ch = cfg.channels.clone();
        let ports = Ports::new(
            [
                &ch.gripper_state,
                &ch.franka_state,
                &ch.object_frame,
                &ch.goal_frame,
                &ch.muds_status,
                &ch.teleop,
            ],
            [&ch.active_frame],
        );
        Ok(Self {
            ports,
            gripper: sub(lcm, &ch.gripper_state)?,
            state: sub(lcm, &ch.franka_state)?,
            object: sub(lcm, &ch.object_frame)?,
            goal: sub(lcm, &ch.goal_frame)?,
            status: sub(lcm, &ch.muds_status)?,
            teleop: sub(lcm, &ch.teleop)?,
            channel_out: ch.active_frame,
            lcm: lcm.clone(),
            core: FrameSwitcher::new(cfg),
            bus_confidence: StatusConfidence::default(),
            newest_state: None,
            confidence: None,
            last_command_sequence: None,
        })
    }

    /// With an in-process confidence source, asked at the moment of the switch.
    pub fn with_confidence(
        cfg: Config,
        lcm: &Lcm,
        confidence: Box<dyn Confidence + Send>,
    ) -> Result<Self, LcmError> {
        let mut node = Self::new(cfg, lcm)?;
        node.confidence = Some(confidence);
        Ok(node)
    }

    pub fn core(&self) -> &FrameSwitcher {
        &self.core
    }

    /// Drains the subscriptions and publishes ACTIVE_FRAME when it changed or is due.
    pub fn step(&mut self, now_us: i64) -> Result<Option<ActiveFrame>, LcmError> {
        let mut inputs = Inputs::default();
        while let Some((_, g)) = self.gripper.try_recv() {
            inputs.grasped = Some(g.is_grasped);
            inputs.fingers = Some(Fingers {
                width: g.width,
                busy: g.busy,
            });
        }
        // The robot state is needed only for a confidence check (the newest is kept, and
        // decoded then): at 1 kHz it is most of what the node would decode.
        if let Some(m) = self.state.newest_undecoded() {
            self.newest_state = Some(m);
        }
        if self.core.reads_ee_position(inputs.grasped)
            && let Some((_, s)) = self
                .newest_state
                .take()
                .and_then(|m| self.state.decode_received(m))
        {
            inputs.ee_position = Some(DVec3::from_array(s.position));
        }
        while let Some((_, p)) = self.object.try_recv() {
            inputs.object_pose = Some(pose_update(&p));
        }
        while let Some((_, p)) = self.goal.try_recv() {
            inputs.goal_pose = Some(pose_update(&p));
        }
        while let Some((_, s)) = self.status.try_recv() {
            inputs.executing = Some(s.phase == MudsStatus::PHASE_EXECUTING);
            self.bus_confidence.observe(s, now_us);
        }
        while let Some((_, t)) = self.teleop.try_recv() {
            let new_press = t.command != Teleop::CMD_NONE
                && self.last_command_sequence != Some(t.command_sequence);
            if new_press {
                self.last_command_sequence = Some(t.command_sequence);
                inputs.reset |= matches!(
                    t.command,
                    Teleop::CMD_RECORD_START | Teleop::CMD_GO_TO_START | Teleop::CMD_RESET
                );
            }
        }
        // Only a status received after the switch speaks for the new frame; a switch in this
        // step happens at `now_us`, so nothing queued so far can answer for it.
        let answers_after = if self.core.awaiting_confidence() {
            self.core.switch_utime()
        } else {
            now_us
        };
        self.bus_confidence.set_switch_utime(answers_after);
        let out = {
            let bus = &self.bus_confidence;
            let local = self.confidence.as_deref();
            let combined = |frame: &str, p: DVec3| {
                local
                    .and_then(|c| c.normalised_variance(frame, p))
                    .or_else(|| bus.normalised_variance(frame, p))
            };
            self.core.step(now_us, &inputs, &combined)
        };
        let Some(frame) = out else { return Ok(None) };
        self.lcm.publish(&self.channel_out, &to_msg(&frame))?;
        Ok(Some(frame))
    }
}

fn pose_update(p: &NamedPose) -> PoseUpdate {
    PoseUpdate {
        valid: p.valid,
        pose: Pose::from_wxyz(p.position, p.orientation),
    }
}

pub fn to_msg(f: &ActiveFrame) -> ActiveFrameMsg {
    ActiveFrameMsg {
        utime: f.utime,
        frame: f.frame.name().to_string(),
        position: f.pose.position.to_array(),
        orientation: f.pose.orientation_wxyz(),
        arrest: f.arrest,
        reason: f.reason.clone(),
        switches: f.switches,
    }
}

impl Node for FrameSwitcherNode {
    fn name(&self) -> &str {
        "frame-switcher"
    }

    fn ports(&self) -> Ports {
        self.ports.clone()
    }

    fn period_us(&self) -> i64 {
        LIVE_PERIOD_US
    }

    fn step(&mut self, now_us: i64) -> Result<(), NodeError> {
        FrameSwitcherNode::step(self, now_us)?;
        Ok(())
    }
}
