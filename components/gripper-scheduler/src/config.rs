//! The scheduler's TOML configuration. `Config::default()` equals `config/gripper-scheduler.toml`.

use serde::{Deserialize, Serialize};
use std::path::Path;

/// The shipped configuration file, byte for byte.
pub const DEFAULT_CONFIG_TOML: &str = include_str!("../../../config/gripper-scheduler.toml");

pub use fluentpick_config::ConfigError;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Config {
    /// Desired width below this: grasp.
    pub close_below_m: f64,
    /// Desired width above this: open. Between the two: keep the last decision.
    pub open_above_m: f64,
    pub target_timeout_s: f64,
    /// A command the hand has not reported taking (its FRANKA_GRIPPER_STATE.last_sequence) is
    /// sent again, same sequence, after this long, at most `max_resends` times: a lost
    /// datagram would otherwise leave the hand closed or open for good.
    pub resend_after_s: f64,
    pub max_resends: u32,
    pub grasp: GraspConfig,
    pub open: OpenConfig,
    pub delay: DelayConfig,
    pub anticipation: AnticipationConfig,
    pub channels: Channels,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GraspConfig {
    pub width_m: f64,
    pub speed_mps: f64,
    pub force_n: f64,
    pub epsilon_inner_m: f64,
    pub epsilon_outer_m: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct OpenConfig {
    pub width_m: f64,
    pub speed_mps: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DelayConfig {
    pub prior_s: f64,
    pub min_samples: u32,
    pub max_plausible_s: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AnticipationConfig {
    pub enabled: bool,
    pub sigma_margin: f64,
    pub min_speed_mps: f64,
    pub confirm_timeout_s: f64,
    pub ee_speed_timeout_s: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Channels {
    pub target: String,
    pub gripper_state: String,
    pub franka_state: String,
    pub command: String,
}

impl Default for Config {
    fn default() -> Self {
        Self {
            close_below_m: 0.07,
            open_above_m: 0.074,
            target_timeout_s: 0.2,
            resend_after_s: 0.2,
            max_resends: 10,
            grasp: GraspConfig::default(),
            open: OpenConfig::default(),
            delay: DelayConfig::default(),
            anticipation: AnticipationConfig::default(),
            channels: Channels::default(),
        }
    }
}

impl Default for GraspConfig {
    fn default() -> Self {
        Self {
            width_m: 0.0,
            speed_mps: 0.1,
            force_n: 5.0,
            epsilon_inner_m: 0.005,
            epsilon_outer_m: 0.08,
        }
    }
}

impl Default for OpenConfig {
    fn default() -> Self {
        Self {
            width_m: 0.08,
            speed_mps: 0.1,
        }
    }
}

impl Default for DelayConfig {
    fn default() -> Self {
        Self {
            prior_s: 0.93,
            min_samples: 1,
            max_plausible_s: 5.0,
        }
    }
}

impl Default for AnticipationConfig {
    fn default() -> Self {
        Self {
            enabled: false,
            sigma_margin: 0.0,
            min_speed_mps: 0.01,
            confirm_timeout_s: 1.0,
            ee_speed_timeout_s: 0.1,
        }
    }
}

impl Default for Channels {
    fn default() -> Self {
        use fluentpick_msgs::channels as ch;
        Self {
            target: ch::GRIPPER_TARGET.default_name(),
            gripper_state: ch::FRANKA_GRIPPER_STATE.default_name(),
            franka_state: ch::FRANKA_STATE.default_name(),
            command: ch::FRANKA_GRIPPER_COMMAND.default_name(),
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
        let width = 0.0..=0.08;
        if !(self.close_below_m.is_finite() && self.open_above_m.is_finite())
            || self.close_below_m > self.open_above_m
        {
            return Err(bad(
                "open_above_m",
                format!(
                    "must be finite and >= close_below_m ({} > {})",
                    self.close_below_m, self.open_above_m
                ),
            ));
        }
        for (key, v) in [
            ("grasp.width_m", self.grasp.width_m),
            ("open.width_m", self.open.width_m),
        ] {
            if !width.contains(&v) {
                return Err(bad(
                    key,
                    format!("{v} m is outside the Franka Hand's 0..0.08 m"),
                ));
            }
        }
        if !(self.resend_after_s.is_finite() && (0.02..=10.0).contains(&self.resend_after_s)) {
            return Err(bad(
                "resend_after_s",
                format!("{} s must be in [0.02, 10]", self.resend_after_s),
            ));
        }
        if self.max_resends > 1000 {
            return Err(bad(
                "max_resends",
                format!("{} must be at most 1000", self.max_resends),
            ));
        }
        for (key, v) in [
            ("grasp.speed_mps", self.grasp.speed_mps),
            ("open.speed_mps", self.open.speed_mps),
        ] {
            if !(v > 0.0 && v <= 0.1) {
                return Err(bad(key, format!("{v} m/s must be in (0, 0.1]")));
            }
        }
        for (key, v) in [
            ("target_timeout_s", self.target_timeout_s),
            ("grasp.force_n", self.grasp.force_n),
            ("grasp.epsilon_inner_m", self.grasp.epsilon_inner_m),
            ("grasp.epsilon_outer_m", self.grasp.epsilon_outer_m),
            ("delay.prior_s", self.delay.prior_s),
            ("delay.max_plausible_s", self.delay.max_plausible_s),
            ("anticipation.sigma_margin", self.anticipation.sigma_margin),
            (
                "anticipation.min_speed_mps",
                self.anticipation.min_speed_mps,
            ),
            (
                "anticipation.confirm_timeout_s",
                self.anticipation.confirm_timeout_s,
            ),
            (
                "anticipation.ee_speed_timeout_s",
                self.anticipation.ee_speed_timeout_s,
            ),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(bad(key, format!("{v} must be finite and >= 0")));
            }
        }
        for (key, v) in [
            ("channels.target", &self.channels.target),
            ("channels.gripper_state", &self.channels.gripper_state),
            ("channels.franka_state", &self.channels.franka_state),
            ("channels.command", &self.channels.command),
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
        let shipped = Config::from_toml_str(DEFAULT_CONFIG_TOML, "config/gripper-scheduler.toml")
            .expect("shipped config parses");
        assert_eq!(shipped, Config::default());
    }

    #[test]
    fn empty_file_gives_defaults() {
        assert_eq!(Config::from_toml_str("", "x").unwrap(), Config::default());
    }

    #[test]
    fn unknown_key_is_named() {
        let err = Config::from_toml_str("[anticipation]\nenable = true\n", "g.toml").unwrap_err();
        let msg = err.to_string();
        assert!(msg.starts_with("g.toml: "), "{msg}");
        assert!(msg.contains("enable"), "{msg}");
    }

    #[test]
    fn wrong_type_is_named() {
        let err = Config::from_toml_str("close_below_m = \"7cm\"\n", "g.toml").unwrap_err();
        assert!(err.to_string().contains("close_below_m"), "{err}");
    }

    #[test]
    fn inverted_band_is_rejected_by_key() {
        let err = Config::from_toml_str("close_below_m = 0.08\nopen_above_m = 0.07\n", "g.toml")
            .unwrap_err();
        assert!(err.to_string().contains("`open_above_m`"), "{err}");
        let err = Config::from_toml_str("[grasp]\nspeed_mps = 1.0\n", "g.toml").unwrap_err();
        assert!(err.to_string().contains("`grasp.speed_mps`"), "{err}");
    }
}
