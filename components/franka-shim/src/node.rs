//! The shim as an LCM node: FRANKA_COMMAND and FRANKA_GRIPPER_COMMAND in; FRANKA_STATE at
//! 1 kHz and FRANKA_GRIPPER_STATE at 50 Hz out. The backend may have channels of its own (the
//! simulator's world and person), which it serves itself.
//!
//! [`ShimNode::step`] does one 1 kHz cycle at a given time, so a single-threaded scheduler can
//! step it with other nodes over memq in simulated time, and the live runner on wall time.

use fluentpick_lcm::{Lcm, LcmError, Schedule, TypedSubscription, literal_channel};
use fluentpick_msgs::fluentpick as msg;
use fluentpick_node::{Node, Ports};
use fluentpick_robot::{BackendError, RobotBackend};
use glam::DQuat;
use thiserror::Error;

use crate::config::ShimConfig;
use crate::core::{Inputs, ShimCore};
use crate::motion::DT;
use fluentpick_node::commander::{Admission, Commander};

/// The most time one step lets pass on the robot side, s: after a longer stall the simulated
/// arm is not thrown forward in one integration step (the simulator caps it there too).
const MAX_STEP_S: f64 = 0.01;

#[derive(Debug, Error)]
pub enum NodeError {
    #[error(transparent)]
    Lcm(#[from] LcmError),
    #[error(transparent)]
    Backend(#[from] BackendError),
}

/// Takes what arrived on `sub` into `buf` (cleared first), the commands `commander` admits;
/// the others are refused through the core (counted, named in last_rejection).
/// `any_commander` marks messages heard from a second commander too (a RECOVER moves nothing,
/// and the person recovering is rarely the commander); the allowed sources still apply.
fn admitted<M: fluentpick_lcm::Message>(
    now_us: i64,
    sub: &TypedSubscription<M>,
    commander: &mut Commander,
    buf: &mut Vec<M>,
    core: &mut ShimCore,
    channel: &str,
    any_commander: impl Fn(&M) -> bool,
) {
    buf.clear();
    while let Some((m, sender)) = sub.try_recv_from() {
        match commander.admit(now_us, sender) {
            Admission::Admitted => buf.push(m),
            Admission::SecondCommander { .. } if any_commander(&m) => buf.push(m),
            refused => core.refuse_command(now_us, &refusal(&refused, channel)),
        }
    }
}

/// Why a command was not taken, for last_rejection and the log.
fn refusal(a: &Admission, channel: &str) -> String {
    match a {
        Admission::SecondCommander { sender, commander } => format!(
            "a second commander on {channel}: {sender} (following {commander} until it falls silent)"
        ),
        Admission::NotAllowed(sender) => {
            format!("{channel} from {sender}, not among access.command_sources")
        }
        Admission::Admitted => String::new(),
    }
}

fn wxyz(q: DQuat) -> [f64; 4] {
    [q.w, q.x, q.y, q.z]
}

/// The node. Owns the backend and the core; one [`step`](Self::step) per millisecond.
pub struct ShimNode {
    cfg: ShimConfig,
    lcm: Lcm,
    backend: Box<dyn RobotBackend>,
    core: ShimCore,
    commands: TypedSubscription<msg::FrankaCommand>,
    gripper_commands: TypedSubscription<msg::GripperCommand>,
    command_buf: Vec<msg::FrankaCommand>,
    gripper_buf: Vec<msg::GripperCommand>,
    /// One sender at a time per command channel (docs/SECURITY.md).
    commander: Commander,
    gripper_commander: Commander,
    gripper_schedule: Schedule,
    steps: u64,
    /// Gripper states that could not be read (a lost hand).
    gripper_errors: u64,
    /// When the previous step ran: the backend advances by the time that really passed.
    last_step_us: Option<i64>,
    state: msg::FrankaState,
}

impl std::fmt::Debug for ShimNode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ShimNode")
            .field("mode", &self.core.mode())
            .field("steps", &self.steps)
            .finish()
    }
}

impl ShimNode {
    /// A node over any backend.
    pub fn new(
        cfg: &ShimConfig,
        mut backend: Box<dyn RobotBackend>,
        lcm: &Lcm,
    ) -> Result<Self, NodeError> {
        let start = backend.read_state(0)?;
        let ch = &cfg.channels;
        Ok(ShimNode {
            core: ShimCore::new(cfg, &start),
            commands: lcm.subscribe_typed(&literal_channel(&ch.command))?,
            gripper_commands: lcm.subscribe_typed(&literal_channel(&ch.gripper_command))?,
            command_buf: Vec::new(),
            gripper_buf: Vec::new(),
            commander: Commander::new(cfg.access.sources(), cfg.access.handover_ms),
            gripper_commander: Commander::new(cfg.access.sources(), cfg.access.handover_ms),
            cfg: cfg.clone(),
            lcm: lcm.clone(),
            backend,
            gripper_schedule: Schedule::new(cfg.rates.gripper_state_hz),
            steps: 0,
            gripper_errors: 0,
            last_step_us: None,
            state: msg::FrankaState::default(),
        })
    }

    pub fn core(&self) -> &ShimCore {
        &self.core
    }
    pub fn backend(&self) -> &dyn RobotBackend {
        self.backend.as_ref()
    }
    pub fn backend_mut(&mut self) -> &mut dyn RobotBackend {
        self.backend.as_mut()
    }

    /// One 1 kHz cycle at `now_us`: read the robot, take what arrived, compute the setpoint,
    /// publish, let one millisecond pass on the backend.
    pub fn step(&mut self, now_us: i64) -> Result<(), NodeError> {
        let measured = self.backend.read_state(now_us)?;
        let fault = self.backend.fault();
        admitted(
            now_us,
            &self.commands,
            &mut self.commander,
            &mut self.command_buf,
            &mut self.core,
            "FRANKA_COMMAND",
            |c| c.kind == crate::core::KIND_RECOVER,
        );
        admitted(
            now_us,
            &self.gripper_commands,
            &mut self.gripper_commander,
            &mut self.gripper_buf,
            &mut self.core,
            "FRANKA_GRIPPER_COMMAND",
            |_| false,
        );
        let out = self.core.step(
            now_us,
            Inputs {
                measured: &measured,
                commands: &self.command_buf,
                gripper_commands: &self.gripper_buf,
                fault: fault.as_deref(),
            },
        );
        if out.recover {
            self.backend.recover()?;
        }
        for (sequence, c) in &out.gripper {
            self.backend.gripper_command(*sequence, c)?;
        }
        let setpoint = out.setpoint;
        self.backend.apply(&setpoint)?;

        let k = self.core.counters();
        let s = &mut self.state;
        s.utime = now_us;
        s.mode = self.core.mode() as i8;
        s.position = measured.position.to_array();
        s.orientation = wxyz(measured.orientation);
        s.linear_velocity = measured.linear_velocity.to_array();
        s.angular_velocity = measured.angular_velocity.to_array();
        s.external_force = measured.external_force.to_array();
        s.external_torque = measured.external_torque.to_array();
        s.attractor_position = setpoint.attractor_position.to_array();
        s.attractor_orientation = wxyz(setpoint.attractor_orientation);
        s.stiffness_translational = setpoint.stiffness_translational.to_array();
        s.stiffness_rotational = setpoint.stiffness_rotational.to_array();
        s.command_utime = k.command_utime;
        s.commands_accepted = k.commands_accepted;
        s.commands_rejected = k.commands_rejected;
        s.commands_clamped = k.commands_clamped;
        s.stale_holds = k.stale_holds;
        if s.last_rejection != k.last_rejection {
            // No NUL may reach the encoder; the core's texts never contain one.
            s.last_rejection = k.last_rejection.replace('\0', "");
        }
        self.lcm.publish(&self.cfg.channels.state, &self.state)?;

        if self.gripper_schedule.due(now_us) {
            // A hand that cannot be read is reported and skipped: it does not stop the arm.
            match self.backend.gripper_state() {
                Ok(g) => self.publish_gripper(now_us, &g)?,
                Err(e) => {
                    self.gripper_errors += 1;
                    if self.gripper_errors % 100 == 1 {
                        tracing::warn!(errors = self.gripper_errors, "franka shim: {e}");
                    }
                }
            }
        }
        // A live step that came late (a loaded machine) lets that much more time pass on the
        // robot side, as it does for a real robot; lockstep steps are exactly DT apart.
        let dt = self
            .last_step_us
            .map_or(DT, |t| ((now_us - t) as f64 * 1e-6).clamp(0.0, MAX_STEP_S));
        self.last_step_us = Some(now_us);
        self.backend.advance(now_us, dt)?;
        self.steps += 1;
        Ok(())
    }

    fn publish_gripper(
        &self,
        now_us: i64,
        g: &fluentpick_robot::GripperStatus,
    ) -> Result<(), NodeError> {
        let m = msg::GripperState {
            utime: now_us,
            width: g.width,
            max_width: g.max_width,
            is_grasped: g.is_grasped,
            busy: g.busy,
            moving: g.moving,
            last_sequence: g.last_sequence,
            last_command_utime: g.last_command_utime,
            motion_start_utime: g.motion_start_utime,
        };
        self.lcm.publish(&self.cfg.channels.gripper_state, &m)?;
        Ok(())
    }
}

impl Node for ShimNode {
    fn name(&self) -> &str {
        "franka-shim"
    }

    fn ports(&self) -> Ports {
        let ch = &self.cfg.channels;
        let mut ports = Ports::new(
            [&ch.command, &ch.gripper_command],
            [&ch.state, &ch.gripper_state],
        );
        let own = self.backend.ports();
        ports.inputs.extend(own.inputs);
        ports.outputs.extend(own.outputs);
        ports
    }

    /// The 1 kHz control cycle.
    fn period_us(&self) -> i64 {
        (DT * 1e6).round() as i64
    }

    fn needs_precise_timing(&self) -> bool {
        true
    }

    fn step(&mut self, now_us: i64) -> Result<(), fluentpick_node::NodeError> {
        Ok(ShimNode::step(self, now_us)?)
    }

    /// Ends the robot's control so it stops cleanly (on a Franka: the torque loop finishes
    /// instead of the robot seeing its commands stop).
    fn finish(&mut self, _now_us: i64) -> Result<(), fluentpick_node::NodeError> {
        self.backend
            .shutdown()
            .map_err(|e| Box::new(NodeError::from(e)) as fluentpick_node::NodeError)
    }
}
