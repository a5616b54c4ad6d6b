//! A simulated Franka robot and Franka Hand on loopback, for testing an FCI client without a
//! robot.
//!
//! [`SimRobot`] is an FER speaking FCI v5 and [`SimGripper`] a Franka Hand speaking the gripper
//! protocol, both built on franka-rs's public wire structs, so franka-rs's own client (and
//! anything built on it) connects to them as to a real arm. The robot runs the arm's rigid-body
//! dynamics under the client's torques at 1 kHz, with the robot's checks (torque rate, command
//! lag, joint velocity) raising the reflexes a real arm would. Tests read back what went over
//! the wire and inject reflexes, forces, lost states and a pulled cable.
//!
//! Only std threads and sockets are used: each server is a TCP thread and a tick thread.

mod arm;
mod clock;
mod config;
mod gripper;
mod net;
mod robot;

pub use gripper::{GripperEvent, GripperEventKind, SimGripper, SimGripperConfig};
pub use robot::{SimRobot, SimRobotConfig, StateFaults, WireEvent, WireEventKind};

use std::sync::{Mutex, MutexGuard};

/// Locks a mutex; a thread that panicked holding it left consistent data behind, so carry on.
pub(crate) fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}
