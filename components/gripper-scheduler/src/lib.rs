//! The gripper scheduler: turns the desired gripper width (GRIPPER_TARGET) into Franka Hand
//! commands (FRANKA_GRIPPER_COMMAND).
//!
//! - Hysteresis: grasp below `close_below_m`, open above `open_above_m`, keep the last decision
//!   in between; a command is sent only when the decision changes, with a new sequence number.
//! - Delay: the real command-to-motion delay is measured online from FRANKA_GRIPPER_STATE
//!   (`motion_start_utime` against the command's utime) as a running mean and variance.
//! - Anticipation (off by default, to reproduce the paper): the close command goes out early,
//!   as soon as the end effector will reach the closing point within the estimated delay.
//!
//! [`GripperScheduler`] is the pure core; [`node::GripperSchedulerNode`] wires it to the bus.

pub mod config;
mod core;
pub mod node;
pub mod stats;

pub use config::{Config, ConfigError, DEFAULT_CONFIG_TOML};
pub use core::{
    Action, Command, DelayEstimate, GripperScheduler, HandState, Inputs, Reason, Target,
};
pub use node::GripperSchedulerNode;
pub use stats::RunningStats;
