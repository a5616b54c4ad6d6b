//! The frame switcher: the object frame until the object is grasped, then the goal frame
//! (the paper's heuristic for its two-frame extension), back to the object frame after release
//! or reset. At the switch the goal policy must be confident at the current end-effector
//! position; otherwise ACTIVE_FRAME carries `arrest = true` and a reason, as the paper requires.
//!
//! [`FrameSwitcher`] is the pure core; [`node::FrameSwitcherNode`] wires it to the bus.

pub mod config;
mod core;
pub mod node;

pub use config::{Config, ConfigError, DEFAULT_CONFIG_TOML, Mode};
pub use core::{
    ActiveFrame, Confidence, Fingers, Frame, FrameSwitcher, Inputs, NoConfidence, Pose, PoseUpdate,
};
pub use node::{FrameSwitcherNode, StatusConfidence};
