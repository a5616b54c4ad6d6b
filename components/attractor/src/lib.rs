//! The MUDS attractor generator: the pure core (`core`), the demonstration recorder, policy
//! frames, and the thin LCM node around them.

pub mod config;
pub mod core;
pub mod frame;
pub mod glue;
pub mod node;
pub mod recorder;
pub mod store;
pub mod training;

pub use config::{AttractorConfig, Channels, ConfigError, CorrectionStyle, DEFAULT_CONFIG_TOML};
pub use core::{AttractorCore, Inputs, Outputs, Phase, Request};
pub use node::{AttractorNode, FitRunner};
pub use training::{TrainingJob, TrainingOutcome};
