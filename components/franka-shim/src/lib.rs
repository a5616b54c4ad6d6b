//! The Franka driver shim: safety envelope, Ruckig setpoints, robot backends (simulator, franka-rs) and its LCM node.
//!
//! - [`ShimCore`]: the pure core, stepped at 1 kHz with injected time.
//! - [`RobotBackend`]: [`SimBackend`] (default) and [`franka::FrankaBackend`].
//! - [`node`]: the LCM node (`node::run` live, `ShimNode::step` in lockstep).

pub mod backend;
pub mod config;
pub mod core;
pub mod franka;
pub mod motion;

pub use backend::{BackendError, RobotBackend, SimBackend};
pub use config::{ConfigError, Limits, ShimConfig};
pub use core::{Command, Counters, Mode, ShimCore, Verdict};
pub mod node;

/// The text of `config/franka-shim.toml` (equal to [`ShimConfig::default`]).
pub const DEFAULT_CONFIG_TOML: &str = include_str!("../../../config/franka-shim.toml");
