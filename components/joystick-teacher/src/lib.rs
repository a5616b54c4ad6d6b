//! The joystick teacher: a gamepad (through gilrs, behind the `gamepad` cargo feature) or a
//! scripted source becomes TELEOP at 100 Hz: the dead-man, the attractor correction u ∈ [−1, 1]³,
//! discrete γ and gripper-width steps and the teaching commands (record, execute, go to start,
//! reset, save, load, …). A disconnected pad counts as a released dead-man.
//!
//! - [`events`]: the crate's own event enum that every source produces.
//! - [`mapping`]: the TOML mapping; the default is the paper's Logitech F710 layout.
//! - [`TeacherCore`]: the pure core (events in, TELEOP out), time injected.

pub mod config;
mod core;
pub mod events;
#[cfg(feature = "gamepad")]
pub mod gilrs_source;
pub mod hand;
pub mod keyboard;
pub mod mapping;
pub mod node;
pub mod script;
pub mod source;
pub mod status;

pub use config::{Config, ConfigError, DEFAULT_CONFIG_TOML, SourceKind};
pub use core::{TeachCommand, TeacherCore, Teleop, TeleopTiming, describe_axes};
pub use events::{Axis, Button, PadEvent};
#[cfg(feature = "gamepad")]
pub use gilrs_source::GilrsSource;
pub use mapping::{F710_MAPPING_TOML, Mapping, MappingError};
pub use node::{NodeError, TeacherNode, make_source};
pub use script::{ScriptError, ScriptSource, TimedEvent, load_script, parse_script};
pub use source::{GamepadSource, MemoryHandle, MemorySource, NoSource};
pub use status::{EpisodeView, StatusView, status_line, tty_frame};
