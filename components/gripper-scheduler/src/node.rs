//! The bus node: GRIPPER_TARGET, FRANKA_GRIPPER_STATE and (for the anticipation's speed only)
//! FRANKA_STATE in, FRANKA_GRIPPER_COMMAND out. Single-threaded: a lockstep runner calls
//! `step(now_us)`.

use crate::config::Config;
use crate::core::{Action, Command, DelayEstimate, GripperScheduler, HandState, Inputs, Target};
use fluentpick_lcm::{Lcm, LcmError, TypedSubscription, literal_channel};
use fluentpick_msgs::fluentpick::{FrankaState, GripperCommand, GripperState, GripperTarget};
use fluentpick_node::{Node, NodeError, Ports};

/// The gripper scheduler on the bus.
#[derive(Debug)]
pub struct GripperSchedulerNode {
    core: GripperScheduler,
    lcm: Lcm,
    target: TypedSubscription<GripperTarget>,
    hand: TypedSubscription<GripperState>,
    /// Only the anticipation uses the robot's speed: without it the 1 kHz state is not read.
    state: Option<TypedSubscription<FrankaState>>,
    commands_sent: u64,
}

impl GripperSchedulerNode {
    pub fn new(cfg: Config, lcm: &Lcm) -> Result<Self, LcmError> {
        let ch = &cfg.channels;
        Ok(Self {
            target: lcm.subscribe_typed(&literal_channel(&ch.target))?,
            hand: lcm.subscribe_typed(&literal_channel(&ch.gripper_state))?,
            state: if cfg.anticipation.enabled {
                Some(lcm.subscribe_typed(&literal_channel(&ch.franka_state))?)
            } else {
                None
            },
            lcm: lcm.clone(),
            core: GripperScheduler::new(cfg),
            commands_sent: 0,
        })
    }

    pub fn core(&self) -> &GripperScheduler {
        &self.core
    }

    pub fn delay_estimate(&self) -> DelayEstimate {
        self.core.delay_estimate()
    }

    pub fn commands_sent(&self) -> u64 {
        self.commands_sent
    }

    /// Drains the subscriptions (the latest of each counts) and publishes a command if due.
    pub fn step(&mut self, now_us: i64) -> Result<Option<Command>, LcmError> {
        let inputs = Inputs {
            target: latest(&self.target).map(|t| Target {
                utime: t.utime,
                active: t.active,
                width: t.width,
                confidence: t.confidence,
                closing_distance: t.closing_distance,
                speed: t.speed,
            }),
            hand: latest(&self.hand).map(|h| HandState {
                utime: h.utime,
                width: h.width,
                is_grasped: h.is_grasped,
                busy: h.busy,
                moving: h.moving,
                last_sequence: h.last_sequence,
                last_command_utime: h.last_command_utime,
                motion_start_utime: h.motion_start_utime,
            }),
            ee_speed: self.state.as_ref().and_then(latest).map(|s| {
                let v = s.linear_velocity;
                (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
            }),
        };
        let Some(cmd) = self.core.step(now_us, &inputs) else {
            return Ok(None);
        };
        let msg = to_msg(&cmd);
        self.lcm
            .publish(&self.core.config().channels.command, &msg)?;
        self.commands_sent += 1;
        let est = self.core.delay_estimate();
        tracing::info!(
            sequence = cmd.sequence,
            action = ?cmd.action,
            reason = ?cmd.reason,
            measured_close_delays = est.close.count(),
            close_delay_mean_s = est.close.mean(),
            "gripper command"
        );
        Ok(Some(cmd))
    }
}

pub fn to_msg(cmd: &Command) -> GripperCommand {
    GripperCommand {
        utime: cmd.utime,
        sequence: cmd.sequence,
        action: match cmd.action {
            Action::Move => GripperCommand::ACTION_MOVE,
            Action::Grasp => GripperCommand::ACTION_GRASP,
        },
        width: cmd.width,
        speed: cmd.speed,
        force: cmd.force,
        epsilon_inner: cmd.epsilon_inner,
        epsilon_outer: cmd.epsilon_outer,
    }
}

/// The newest decodable message queued on `sub`, if any.
fn latest<M: fluentpick_lcm::Message>(sub: &TypedSubscription<M>) -> Option<M> {
    sub.latest().map(|(_, m)| m)
}

impl Node for GripperSchedulerNode {
    fn name(&self) -> &str {
        "gripper-scheduler"
    }

    fn ports(&self) -> Ports {
        let ch = &self.core.config().channels;
        let mut inputs = vec![&ch.target, &ch.gripper_state];
        if self.state.is_some() {
            inputs.push(&ch.franka_state);
        }
        Ports::new(inputs, [&ch.command])
    }

    /// Every millisecond, so a close is sent within 1 ms of its moment.
    fn period_us(&self) -> i64 {
        1000
    }

    fn step(&mut self, now_us: i64) -> Result<(), NodeError> {
        GripperSchedulerNode::step(self, now_us)?;
        Ok(())
    }
}
