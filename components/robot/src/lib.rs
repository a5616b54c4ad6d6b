//! The robot contract: what the shim needs of a robot ([`RobotBackend`]) and the values that
//! cross it (the measured end-effector state, the impedance setpoint, the Franka Hand's commands
//! and state). The simulator and the real-robot backend implement it; neither depends on the
//! other, so a real-robot build does not compile the simulator.

use fluentpick_node::Ports;
use glam::{DQuat, DVec3};
use thiserror::Error;

/// What the controller asks of the arm for one step: the equilibrium pose and the stiffness
/// per base-frame axis. Damping follows from the stiffness (D = 2ζ√(K·m)).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Actuation {
    pub attractor_position: DVec3,
    pub attractor_orientation: DQuat,
    pub stiffness_translational: DVec3,
    pub stiffness_rotational: DVec3,
}

impl Actuation {
    /// Zero stiffness: the arm only damps nothing and follows external forces (kinesthetic teaching).
    pub fn compliant(position: DVec3, orientation: DQuat) -> Self {
        Actuation {
            attractor_position: position,
            attractor_orientation: orientation,
            stiffness_translational: DVec3::ZERO,
            stiffness_rotational: DVec3::ZERO,
        }
    }
}

/// Shortest rotation vector taking `from` to `to` (base frame): the orientation error the
/// impedance law and the safety envelope work on.
pub fn rotation_error(to: DQuat, from: DQuat) -> DVec3 {
    let mut d = to * from.inverse();
    if d.w < 0.0 {
        d = -d;
    }
    d.to_scaled_axis()
}

/// The end effector's measured state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EeState {
    pub position: DVec3,
    pub orientation: DQuat,
    pub linear_velocity: DVec3,
    pub angular_velocity: DVec3,
    /// Force acting on the end effector from outside the controller (hand, contacts, payload).
    pub external_force: DVec3,
    pub external_torque: DVec3,
}

/// What a gripper command asks for (the Franka Hand's four actions).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GripperAction {
    /// Move to `width` at `speed`; stops (without holding) on an obstacle.
    Move,
    /// Close to `width` and hold with `force`.
    Grasp,
    /// Stop wherever the fingers are.
    Stop,
    /// Open fully.
    Homing,
}

/// A gripper command as the hand receives it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GripperCommand {
    pub action: GripperAction,
    pub width: f64,
    pub speed: f64,
    pub force: f64,
}

impl GripperCommand {
    pub fn grasp(width: f64, speed: f64, force: f64) -> Self {
        GripperCommand {
            action: GripperAction::Grasp,
            width,
            speed,
            force,
        }
    }
    pub fn move_to(width: f64, speed: f64) -> Self {
        GripperCommand {
            action: GripperAction::Move,
            width,
            speed,
            force: 0.0,
        }
    }
}

/// The hand's observable state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GripperStatus {
    pub width: f64,
    pub max_width: f64,
    /// An object is held between the fingers.
    pub is_grasped: bool,
    /// A command is pending (in its start-up delay) or executing.
    pub busy: bool,
    pub moving: bool,
    /// -1: none received.
    pub last_sequence: i32,
    pub last_command_utime: i64,
    /// When the fingers started moving for the last started command (0: not yet).
    pub motion_start_utime: i64,
}

#[derive(Debug, Error)]
pub enum BackendError {
    #[error("robot: {0}")]
    Robot(String),
    #[error("gripper: {0}")]
    Gripper(String),
    #[error(transparent)]
    Bus(#[from] fluentpick_lcm::LcmError),
}

/// What the shim needs of a robot. One call of each per 1 kHz cycle, in this order:
/// `read_state`, `apply`, `advance`; gripper commands and state in between.
pub trait RobotBackend {
    /// Starts the cycle at `now_us`: the measured end-effector state.
    fn read_state(&mut self, now_us: i64) -> Result<EeState, BackendError>;
    /// The impedance setpoint for this cycle (already inside the safety envelope).
    fn apply(&mut self, setpoint: &Actuation) -> Result<(), BackendError>;
    /// Ends the cycle at `now_us` by letting `dt_s` pass: the simulator exchanges its own
    /// messages and steps its physics; a real robot runs on its own.
    fn advance(&mut self, now_us: i64, dt_s: f64) -> Result<(), BackendError>;
    /// Sends a gripper command (returns at once; the hand carries it out on its own time).
    fn gripper_command(&mut self, sequence: i32, cmd: &GripperCommand) -> Result<(), BackendError>;
    fn gripper_state(&mut self) -> Result<GripperStatus, BackendError>;
    /// Why the robot is not following the setpoints now (a reflex, a lost link); `None` while
    /// it is. The simulator never faults.
    fn fault(&self) -> Option<String> {
        None
    }
    /// Asks the robot to recover from its fault. Returns at once; [`fault`](Self::fault)
    /// clears when the robot follows again.
    fn recover(&mut self) -> Result<(), BackendError> {
        Ok(())
    }
    /// Ends the robot's control cleanly: the node is shutting down.
    fn shutdown(&mut self) -> Result<(), BackendError> {
        Ok(())
    }
    /// Channels the backend itself reads and writes besides the shim's (the simulator's
    /// world and its person's hand; none on a robot).
    fn ports(&self) -> Ports {
        Ports::default()
    }
}
