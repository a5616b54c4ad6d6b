//! The switcher's TOML configuration. `Config::default()` equals `config/frame-switcher.toml`.

use serde::{Deserialize, Serialize};
use std::path::Path;

/// The shipped configuration file, byte for byte.
pub const DEFAULT_CONFIG_TOML: &str = include_str!("../../../config/frame-switcher.toml");

pub use fluentpick_config::ConfigError;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Mode {
    /// Object frame until grasped, then the goal frame.
    ObjectGoal,
    /// Always the robot base frame.
    World,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Config {
    pub mode: Mode,
    pub grasp_debounce_s: f64,
    pub release_debounce_s: f64,
    /// Back to the object frame when the object is released. Off by default: after a place the
    /// motion goes on in the goal frame (the paper's heuristic); record, go-to-start and reset
    /// always return to the object frame. An arrested switch is undone by a release either way.
    pub return_on_release: bool,
    /// Arrest when the fingers close on nothing in the object frame: with the object frame
    /// tracked, a missed pick would otherwise push the object along the table until the
    /// execution times out.
    pub arrest_on_missed_grasp: bool,
    /// Fingers narrower than this (m), with no command under way, closed on nothing.
    pub missed_grasp_width: f64,
    /// Arrest when a tracked object has been pushed further than this (m) from where it stood
    /// as the execution began (its first pose seen in it) without being held; 0 = no limit.
    pub max_object_travel: f64,
    pub publish_rate_hz: f64,
    pub poses_from_bus: bool,
    pub confidence: ConfidenceConfig,
    pub object: PoseConfig,
    pub goal: PoseConfig,
    pub channels: Channels,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ConfidenceConfig {
    pub max_normalised_variance: f64,
    pub answer_timeout_s: f64,
    pub arrest_when_unknown: bool,
}

/// A pose in the robot base frame; orientation (w, x, y, z).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PoseConfig {
    pub position: [f64; 3],
    #[serde(default = "identity")]
    pub orientation: [f64; 4],
}

fn identity() -> [f64; 4] {
    [1.0, 0.0, 0.0, 0.0]
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Channels {
    pub gripper_state: String,
    pub franka_state: String,
    pub object_frame: String,
    pub goal_frame: String,
    pub muds_status: String,
    pub teleop: String,
    pub active_frame: String,
}

impl Default for Config {
    fn default() -> Self {
        Self {
            mode: Mode::ObjectGoal,
            grasp_debounce_s: 0.05,
            release_debounce_s: 0.1,
            return_on_release: false,
            arrest_on_missed_grasp: true,
            missed_grasp_width: 0.005,
            max_object_travel: 0.20,
            publish_rate_hz: 10.0,
            poses_from_bus: true,
            confidence: ConfidenceConfig::default(),
            object: PoseConfig {
                position: [0.5, 0.0, 0.05],
                orientation: identity(),
            },
            goal: PoseConfig {
                position: [0.5, 0.3, 0.05],
                orientation: identity(),
            },
            channels: Channels::default(),
        }
    }
}

impl Default for ConfidenceConfig {
    fn default() -> Self {
        Self {
            max_normalised_variance: 0.9,
            answer_timeout_s: 0.5,
            arrest_when_unknown: false,
        }
    }
}

impl Default for PoseConfig {
    fn default() -> Self {
        Self {
            position: [0.0; 3],
            orientation: identity(),
        }
    }
}

impl Default for Channels {
    fn default() -> Self {
        use fluentpick_msgs::channels as ch;
        Self {
            gripper_state: ch::FRANKA_GRIPPER_STATE.default_name(),
            franka_state: ch::FRANKA_STATE.default_name(),
            object_frame: ch::OBJECT_FRAME.default_name(),
            goal_frame: ch::GOAL_FRAME.default_name(),
            muds_status: ch::MUDS_STATUS.default_name(),
            teleop: ch::TELEOP.default_name(),
            active_frame: ch::ACTIVE_FRAME.default_name(),
        }
    }
}

impl Config {
    /// Parse and validate; `origin` names the source in errors (a path, or "<default>").
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Self, ConfigError> {
        fluentpick_config::from_toml_str(text, origin)
    }

    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        fluentpick_config::load(path)
    }

    pub fn validate(&self, origin: &str) -> Result<(), ConfigError> {
        let bad = |key: &'static str, message: String| ConfigError::invalid(origin, key, message);
        for (key, v) in [
            ("grasp_debounce_s", self.grasp_debounce_s),
            ("release_debounce_s", self.release_debounce_s),
            ("missed_grasp_width", self.missed_grasp_width),
            ("max_object_travel", self.max_object_travel),
            (
                "confidence.answer_timeout_s",
                self.confidence.answer_timeout_s,
            ),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(bad(key, format!("{v} must be finite and >= 0")));
            }
        }
        if !(self.publish_rate_hz.is_finite() && self.publish_rate_hz > 0.0) {
            return Err(bad(
                "publish_rate_hz",
                format!("{} must be > 0", self.publish_rate_hz),
            ));
        }
        let nv = self.confidence.max_normalised_variance;
        if !(nv > 0.0 && nv <= 1.0) {
            return Err(bad(
                "confidence.max_normalised_variance",
                format!("{nv} must be in (0, 1]"),
            ));
        }
        for (keys, pose) in [
            (("object.position", "object.orientation"), &self.object),
            (("goal.position", "goal.orientation"), &self.goal),
        ] {
            if !pose.position.iter().all(|v| v.is_finite()) {
                return Err(bad(
                    keys.0,
                    format!("{:?} must be finite (m)", pose.position),
                ));
            }
            let norm = pose.orientation.iter().map(|v| v * v).sum::<f64>().sqrt();
            if !(norm.is_finite() && (norm - 1.0).abs() <= 1e-3) {
                return Err(bad(
                    keys.1,
                    format!("must be a finite unit quaternion (w, x, y, z), norm {norm}"),
                ));
            }
        }
        let ch = &self.channels;
        for (key, v) in [
            ("channels.gripper_state", &ch.gripper_state),
            ("channels.franka_state", &ch.franka_state),
            ("channels.object_frame", &ch.object_frame),
            ("channels.goal_frame", &ch.goal_frame),
            ("channels.muds_status", &ch.muds_status),
            ("channels.teleop", &ch.teleop),
            ("channels.active_frame", &ch.active_frame),
        ] {
            if v.is_empty() || v.len() > 63 {
                return Err(bad(key, format!("channel name {v:?} must be 1..=63 bytes")));
            }
        }
        Ok(())
    }
}

impl fluentpick_config::NodeConfig for Config {
    type Error = ConfigError;
    fn validate(&self, origin: &str) -> Result<(), ConfigError> {
        Config::validate(self, origin)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_equals_shipped_file() {
        let shipped = Config::from_toml_str(DEFAULT_CONFIG_TOML, "config/frame-switcher.toml")
            .expect("shipped config parses");
        assert_eq!(shipped, Config::default());
    }

    #[test]
    fn empty_file_gives_defaults() {
        assert_eq!(Config::from_toml_str("", "x").unwrap(), Config::default());
    }

    #[test]
    fn errors_name_the_key() {
        let err =
            Config::from_toml_str("[confidence]\nmax_variance = 0.5\n", "f.toml").unwrap_err();
        assert!(err.to_string().contains("max_variance"), "{err}");
        let err = Config::from_toml_str("mode = \"global\"\n", "f.toml").unwrap_err();
        assert!(err.to_string().contains("mode"), "{err}");
        let err = Config::from_toml_str(
            "[goal]\nposition = [0, 0, 0]\norientation = [2, 0, 0, 0]\n",
            "f.toml",
        )
        .unwrap_err();
        assert!(err.to_string().contains("`goal.orientation`"), "{err}");
        // A bad position is blamed on the position, not the orientation next to it.
        let err = Config::from_toml_str(
            "[object]\nposition = [nan, 0, 0]\norientation = [1, 0, 0, 0]\n",
            "f.toml",
        )
        .unwrap_err();
        assert!(err.to_string().contains("`object.position`"), "{err}");
        let err = Config::from_toml_str("publish_rate_hz = 0\n", "f.toml").unwrap_err();
        assert!(err.to_string().starts_with("f.toml: "), "{err}");
    }

    #[test]
    fn integers_are_accepted_for_real_keys() {
        let cfg = Config::from_toml_str("publish_rate_hz = 20\n", "f.toml").unwrap();
        assert_eq!(cfg.publish_rate_hz, 20.0);
    }
}
