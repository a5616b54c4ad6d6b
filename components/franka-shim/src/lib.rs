//! The Franka driver shim: safety envelope, Ruckig setpoints and its LCM node, over any robot
//! backend (the simulator's, in `fluentpick-sim`, or [`franka::FrankaBackend`]).
//!
//! - [`ShimCore`]: the pure core, one [`ShimCore::step`] per 1 kHz cycle with injected time.
//! - [`RobotBackend`]: the robot contract (`fluentpick-robot`); the shim knows no simulator.
//! - [`node::ShimNode`]: the LCM node, run by the node runners of `fluentpick-node`.

pub mod config;
pub mod core;
pub mod franka;
pub mod motion;
pub mod node;

pub use config::{ConfigError, Limits, ShimConfig};
pub use core::{Command, Counters, Inputs, Mode, Outputs, ShimCore, Verdict};
pub use fluentpick_robot::{BackendError, RobotBackend};

/// The text of `config/franka-shim.toml` (equal to [`ShimConfig::default`]).
pub const DEFAULT_CONFIG_TOML: &str = include_str!("../../../config/franka-shim.toml");
