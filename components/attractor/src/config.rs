//! The attractor generator's configuration (`config/attractor.toml`).

use fluentpick_policy::muds::MudsConfig;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// How the teacher's speed corrections act (the paper's V1 and V2; users split evenly).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CorrectionStyle {
    /// γ scales a bounded attractor: speed and shape corrected separately (V1).
    GammaBounded,
    /// The attractor alone, unbounded: one input for speed and shape (V2).
    AttractorOnly,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AttractorConfig {
    /// FRANKA_COMMAND / GRIPPER_TARGET rate.
    pub command_rate_hz: f64,
    /// MUDS_STATUS rate.
    pub status_rate_hz: f64,
    pub correction_style: CorrectionStyle,
    /// Seed of the hyper-parameter restarts: the same demonstration trains the same policy.
    pub seed: u64,
    /// Where policies are saved (one file per frame), atomically after every round.
    pub policy_dir: PathBuf,
    pub autosave: bool,
    /// Execution ends at the goal: this close to the last taught point of the last frame...
    pub goal_tolerance_m: f64,
    /// ...and slower than this.
    pub goal_speed_m_s: f64,
    /// An execution that has not reached the goal by then is stopped.
    pub execution_timeout_s: f64,
    /// TELEOP older than this counts as a released dead-man.
    pub teleop_timeout_s: f64,
    /// Stiffness while holding and going to the start.
    pub hold_stiffness: f64,
    pub rotational_stiffness: f64,
    /// Go-to-start is done when this close and this slow.
    pub start_tolerance_m: f64,
    /// Finger opening taught as "open" and as "closed" by the gripper buttons while recording.
    pub open_width: f64,
    pub closed_width: f64,
    /// A taught width below this is a closing point (GRIPPER_TARGET.closing_distance).
    pub close_threshold: f64,
    /// Training and control of every frame's policy (the authors' figures by default).
    pub muds: MudsConfig,
}

impl Default for AttractorConfig {
    fn default() -> Self {
        Self {
            command_rate_hz: 100.0,
            status_rate_hz: 10.0,
            correction_style: CorrectionStyle::GammaBounded,
            seed: 1,
            policy_dir: PathBuf::from("out/policies"),
            autosave: true,
            goal_tolerance_m: 0.02,
            goal_speed_m_s: 0.03,
            execution_timeout_s: 30.0,
            teleop_timeout_s: 0.25,
            hold_stiffness: 600.0,
            rotational_stiffness: 30.0,
            start_tolerance_m: 0.005,
            open_width: 0.08,
            closed_width: 0.0,
            close_threshold: 0.07,
            muds: MudsConfig::default(),
        }
    }
}
