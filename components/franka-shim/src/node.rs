//! The shim as an LCM node: FRANKA_COMMAND, FRANKA_GRIPPER_COMMAND (and, on the simulator,
//! SIM_HAND and SIM_RESET) in; FRANKA_STATE at 1 kHz, FRANKA_GRIPPER_STATE at 50 Hz and
//! SIM_WORLD at 100 Hz out.
//!
//! [`ShimNode::step`] does one 1 kHz cycle at a given time, so a single-threaded scheduler can
//! step it with other nodes over memq in simulated time. [`run`] paces it to wall time.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use fluentpick_lcm::{Lcm, LcmError, Schedule, TypedSubscription, literal_channel};
use fluentpick_msgs::fluentpick as msg;
use fluentpick_sim::{
    GripperAction, GripperCommand, HandSpring, ObjectState, Scenario, ScenarioError, WorldSnapshot,
};
use glam::{DQuat, DVec3};
use thiserror::Error;

use crate::backend::{BackendError, RobotBackend, SimBackend};
use crate::config::{BackendKind, ShimConfig};
use crate::core::{Command, ShimCore};
use crate::motion::DT;

#[derive(Debug, Error)]
pub enum NodeError {
    #[error(transparent)]
    Lcm(#[from] LcmError),
    #[error(transparent)]
    Backend(#[from] BackendError),
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    #[error("the franka backend is not built in: rebuild with `--features franka`")]
    NoFranka,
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
    hands: TypedSubscription<msg::SimHand>,
    resets: TypedSubscription<msg::SimReset>,
    last_reset: Option<i32>,
    /// For the simulated hand's damping.
    ee_mass: f64,
    gripper_schedule: Schedule,
    world_schedule: Schedule,
    /// The simulator's object tracking; `None` when switched off.
    object_frame_schedule: Option<Schedule>,
    steps: u64,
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
        let start = backend.read_state()?;
        let ch = &cfg.channels;
        Ok(ShimNode {
            core: ShimCore::new(cfg, &start),
            commands: lcm.subscribe_typed(&literal_channel(&ch.command))?,
            gripper_commands: lcm.subscribe_typed(&literal_channel(&ch.gripper_command))?,
            hands: lcm.subscribe_typed(&literal_channel(&ch.sim_hand))?,
            resets: lcm.subscribe_typed(&literal_channel(&ch.sim_reset))?,
            cfg: cfg.clone(),
            lcm: lcm.clone(),
            backend,
            last_reset: None,
            ee_mass: 1.0,
            gripper_schedule: Schedule::new(cfg.rates.gripper_state_hz),
            world_schedule: Schedule::new(cfg.rates.sim_world_hz),
            object_frame_schedule: (cfg.rates.object_frame_hz > 0.0)
                .then(|| Schedule::new(cfg.rates.object_frame_hz)),
            steps: 0,
            state: msg::FrankaState::default(),
        })
    }

    /// A node on the simulator with `scenario`.
    pub fn new_sim(cfg: &ShimConfig, scenario: &Scenario, lcm: &Lcm) -> Result<Self, NodeError> {
        let mut node = ShimNode::new(cfg, Box::new(SimBackend::new(scenario)), lcm)?;
        node.ee_mass = scenario.robot.mass;
        Ok(node)
    }

    /// The backend the configuration names (the scenario file, or the built-in grocery one).
    pub fn from_config(cfg: &ShimConfig, lcm: &Lcm) -> Result<Self, NodeError> {
        match cfg.backend {
            BackendKind::Sim => {
                let scenario = if cfg.scenario.is_empty() {
                    Scenario::grocery()
                } else {
                    Scenario::from_file(std::path::Path::new(&cfg.scenario))?
                };
                ShimNode::new_sim(cfg, &scenario, lcm)
            }
            #[cfg(feature = "franka")]
            BackendKind::Franka => {
                if cfg.limits.max_acceleration > crate::Limits::FRANKA.max_acceleration {
                    // Needed for high-gain streams (docs/SIMULATOR.md), but it raises the rate
                    // of change of the spring force, not yet checked on a robot.
                    tracing::warn!(
                        max_acceleration = cfg.limits.max_acceleration,
                        franka = crate::Limits::FRANKA.max_acceleration,
                        "the tracking equilibrium may accelerate faster than libfranka's \
                         Cartesian limit; check the joint torque rate on the robot"
                    );
                }
                let io = crate::franka::FrankaRsIo::connect(&cfg.franka.address)
                    .map_err(BackendError::Robot)?;
                ShimNode::new(cfg, Box::new(crate::franka::FrankaBackend::new(io)), lcm)
            }
            #[cfg(not(feature = "franka"))]
            BackendKind::Franka => Err(NodeError::NoFranka),
        }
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
        let measured = self.backend.read_state()?;
        while let Some((_, c)) = self.commands.try_recv() {
            self.core.on_command(now_us, &Command::from(&c));
        }
        while let Some((_, g)) = self.gripper_commands.try_recv() {
            let action = match g.action {
                msg::GripperCommand::ACTION_MOVE => Some(GripperAction::Move),
                msg::GripperCommand::ACTION_GRASP => Some(GripperAction::Grasp),
                msg::GripperCommand::ACTION_STOP => Some(GripperAction::Stop),
                msg::GripperCommand::ACTION_HOMING => Some(GripperAction::Homing),
                _ => None,
            };
            let checked = action.and_then(|action| {
                let c = GripperCommand {
                    action,
                    width: g.width,
                    speed: g.speed,
                    force: g.force,
                };
                self.core.check_gripper(now_us, &c)
            });
            match checked {
                Some(c) => self.backend.gripper_command(g.sequence, &c)?,
                None if action.is_none() => {
                    tracing::warn!(
                        action = g.action,
                        "franka shim: gripper command with an unknown action dropped"
                    )
                }
                None => {}
            }
        }
        while let Some((_, h)) = self.hands.try_recv() {
            let target = DVec3::from_array(h.target_position);
            let spring = (h.active && target.is_finite())
                .then(|| HandSpring::new(target, h.stiffness, h.max_force, self.ee_mass));
            self.backend.set_hand(spring);
        }
        while let Some((_, r)) = self.resets.try_recv() {
            if self.last_reset != Some(r.sequence) {
                self.last_reset = Some(r.sequence);
                self.backend.reset_objects();
            }
        }

        let setpoint = self.core.tick(now_us, &measured);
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
            let g = self.backend.gripper_state()?;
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
        }
        // One snapshot of the simulated world serves both of its outputs in this step.
        let world_due = self.world_schedule.due(now_us);
        let tracking_due = self
            .object_frame_schedule
            .as_mut()
            .is_some_and(|s| s.due(now_us));
        if let Some(w) = (world_due || tracking_due)
            .then(|| self.backend.world())
            .flatten()
        {
            let tracked = tracking_due.then(|| tracked_object(now_us, &w));
            if world_due {
                let m = msg::SimWorld {
                    utime: now_us,
                    num_objects: w.names.len() as i32,
                    names: w.names,
                    positions: w.positions,
                    orientations: w.orientations,
                    states: w.states.iter().map(|s| s.code()).collect(),
                    goal_position: w.goal_position,
                    goal_half_extent: w.goal_half_extent,
                    gripper_width: w.gripper_width,
                };
                self.lcm.publish(&self.cfg.channels.sim_world, &m)?;
            }
            if let Some(m) = tracked {
                self.lcm.publish(&self.cfg.channels.object_frame, &m)?;
            }
        }
        self.backend.advance(DT)?;
        self.steps += 1;
        Ok(())
    }
}

/// What a camera tracking the object to pick (the scenario's first) reports: the centre of its
/// base, valid while it stands free on the table (upright, or pushed along). Held, fallen or
/// placed, it is no longer the thing to pick. Round objects: no yaw is reported.
fn tracked_object(now_us: i64, w: &WorldSnapshot) -> msg::NamedPose {
    let free = w
        .states
        .first()
        .is_some_and(|s| matches!(s, ObjectState::Upright | ObjectState::Pushed));
    msg::NamedPose {
        utime: now_us,
        name: w.names.first().cloned().unwrap_or_default(),
        valid: free,
        position: w.positions.first().copied().unwrap_or_default(),
        orientation: [1.0, 0.0, 0.0, 0.0],
    }
}

impl From<&msg::FrankaCommand> for Command {
    fn from(c: &msg::FrankaCommand) -> Self {
        Command {
            utime: c.utime,
            state_utime: c.state_utime,
            kind: c.kind,
            deadman: c.deadman,
            attractor_position: c.attractor_position,
            attractor_orientation: c.attractor_orientation,
            stiffness_translational: c.stiffness_translational,
            stiffness_rotational: c.stiffness_rotational,
        }
    }
}

/// Live-mode loop timing: how late each 1 kHz cycle started.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LiveStats {
    pub cycles: u64,
    /// µs past the cycle's due time, p50 / p99 / max.
    pub lateness_p50_us: f64,
    pub lateness_p99_us: f64,
    pub lateness_max_us: f64,
    /// Cycles that started a whole period late or more.
    pub overruns: u64,
    /// Milliseconds given up after falling more than [`CATCH_UP`] behind.
    pub skipped_ms: u64,
}

/// How far behind wall time the live loop catches up by running cycles back to back; beyond
/// it, it skips ahead (the simulator's clock then falls behind by the skipped time).
pub const CATCH_UP: Duration = Duration::from_millis(20);

/// Runs `node` at 1 kHz on wall time until `stop` is set or `max` has passed. Sleeps to just
/// before each deadline and spins the rest (sleep alone is too coarse for 1 ms).
pub fn run_node(
    node: &mut ShimNode,
    stop: &AtomicBool,
    max: Option<Duration>,
) -> Result<LiveStats, NodeError> {
    let period = Duration::from_micros(1000);
    let begin = Instant::now();
    let mut due = begin;
    let mut late = Vec::with_capacity(1 << 16);
    let mut stats = LiveStats::default();
    while !stop.load(Ordering::Relaxed) && max.is_none_or(|m| begin.elapsed() < m) {
        let now = Instant::now();
        let l = now.saturating_duration_since(due).as_secs_f64() * 1e6;
        if late.len() < (1 << 22) {
            late.push(l);
        }
        if l >= 1000.0 {
            stats.overruns += 1;
        }
        node.step(fluentpick_lcm::now_utime())?;
        stats.cycles += 1;
        due += period;
        let now = Instant::now();
        if due + CATCH_UP < now {
            // Far behind (suspended, overloaded): skip ahead rather than burst for long.
            stats.skipped_ms += (now - due).as_millis() as u64;
            due = now;
        }
        if let Some(wait) = due.checked_duration_since(now) {
            if wait > Duration::from_micros(200) {
                std::thread::sleep(wait - Duration::from_micros(150));
            }
            while Instant::now() < due {
                std::hint::spin_loop();
            }
        }
    }
    late.sort_by(f64::total_cmp);
    if let Some(&max) = late.last() {
        let q = |p: f64| late[((late.len() - 1) as f64 * p).round() as usize];
        stats.lateness_p50_us = q(0.5);
        stats.lateness_p99_us = q(0.99);
        stats.lateness_max_us = max;
    }
    Ok(stats)
}

/// Live mode: builds the configured node on `lcm` and runs it on wall time until `stop`.
pub fn run(cfg: &ShimConfig, lcm: &Lcm, stop: &AtomicBool) -> Result<LiveStats, NodeError> {
    let mut node = ShimNode::from_config(cfg, lcm)?;
    tracing::info!(backend = ?cfg.backend, "franka shim: running at 1 kHz");
    let stats = run_node(&mut node, stop, None)?;
    tracing::info!(
        cycles = stats.cycles,
        p99_us = stats.lateness_p99_us,
        max_us = stats.lateness_max_us,
        overruns = stats.overruns,
        "franka shim: stopped"
    );
    Ok(stats)
}

/// [`run`] with the bus by value (the CLI's calling convention).
pub fn run_live_until(
    cfg: &ShimConfig,
    lcm: Lcm,
    stop: &AtomicBool,
) -> Result<LiveStats, NodeError> {
    run(cfg, &lcm, stop)
}
