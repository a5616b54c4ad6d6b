//! The teacher's TOML configuration. `Config::default()` equals `config/joystick-teacher.toml`.

use crate::core::TeleopTiming;
use crate::hand::HandConfig;
use crate::mapping::{F710_MAPPING_TOML, Mapping, MappingError};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The shipped configuration file, byte for byte.
pub const DEFAULT_CONFIG_TOML: &str = include_str!("../../../config/joystick-teacher.toml");

/// The shared configuration error (file, key), or one from the gamepad mapping it names.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    #[error(transparent)]
    File(#[from] fluentpick_config::ConfigError),
    /// The mapping file's own error (the same type), behind the key that names the file.
    #[error("`mapping`: {0}")]
    Mapping(#[source] MappingError),
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SourceKind {
    Gamepad,
    /// The terminal's keyboard as a pad (`crate::keyboard`).
    Keyboard,
    Script,
    None,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Config {
    pub source: SourceKind,
    pub script: PathBuf,
    pub mapping: String,
    pub publish_rate_hz: f64,
    pub command_hold_s: f64,
    pub corrections_need_deadman: bool,
    pub status_line: bool,
    pub status_rate_hz: f64,
    pub channels: Channels,
    pub sim_hand: HandConfig,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Channels {
    pub teleop: String,
    pub muds_status: String,
    pub episode: String,
}

impl Default for Config {
    fn default() -> Self {
        Self {
            source: SourceKind::Gamepad,
            script: PathBuf::from("config/scripts/teach-example.toml"),
            mapping: "builtin:f710".into(),
            publish_rate_hz: 100.0,
            command_hold_s: 0.2,
            corrections_need_deadman: true,
            status_line: true,
            status_rate_hz: 5.0,
            channels: Channels::default(),
            sim_hand: HandConfig::default(),
        }
    }
}

impl Default for Channels {
    fn default() -> Self {
        use fluentpick_msgs::channels as ch;
        Self {
            teleop: ch::TELEOP.default_name(),
            muds_status: ch::MUDS_STATUS.default_name(),
            episode: ch::EPISODE.default_name(),
        }
    }
}

impl Config {
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Self, ConfigError> {
        fluentpick_config::from_toml_str(text, origin)
    }

    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        fluentpick_config::load(path)
    }

    pub fn validate(&self, origin: &str) -> Result<(), ConfigError> {
        let bad = |key: &'static str, message: String| {
            ConfigError::File(fluentpick_config::ConfigError::invalid(
                origin, key, message,
            ))
        };
        for (key, v) in [
            ("publish_rate_hz", self.publish_rate_hz),
            ("status_rate_hz", self.status_rate_hz),
        ] {
            if !(v.is_finite() && v > 0.0 && v <= 10_000.0) {
                return Err(bad(key, format!("{v} must be in (0, 10000]")));
            }
        }
        if !(self.command_hold_s.is_finite() && (0.0..=1.0).contains(&self.command_hold_s)) {
            return Err(bad(
                "command_hold_s",
                format!("{} must be in [0, 1]", self.command_hold_s),
            ));
        }
        if let Some((key, why)) = self.sim_hand.invalid() {
            return Err(bad(key, why));
        }
        if self.source == SourceKind::Script && self.script.as_os_str().is_empty() {
            return Err(bad(
                "script",
                "source = \"script\" needs a script file".into(),
            ));
        }
        for (key, v) in [
            ("channels.teleop", &self.channels.teleop),
            ("channels.muds_status", &self.channels.muds_status),
            ("channels.episode", &self.channels.episode),
        ] {
            if v.is_empty() || v.len() > 63 {
                return Err(bad(key, format!("channel name {v:?} must be 1..=63 bytes")));
            }
        }
        Ok(())
    }

    /// The mapping this config names: `builtin:f710` or a mapping file.
    pub fn load_mapping(&self) -> Result<Mapping, ConfigError> {
        match self.mapping.as_str() {
            "builtin:f710" => Mapping::from_toml_str(F710_MAPPING_TOML, "builtin:f710"),
            path => Mapping::load(Path::new(path)),
        }
        .map_err(ConfigError::Mapping)
    }

    pub fn timing(&self) -> TeleopTiming {
        TeleopTiming {
            publish_rate_hz: self.publish_rate_hz,
            command_hold_s: self.command_hold_s,
            corrections_need_deadman: self.corrections_need_deadman,
        }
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
        let shipped =
            Config::from_toml_str(DEFAULT_CONFIG_TOML, "config/joystick-teacher.toml").unwrap();
        assert_eq!(shipped, Config::default());
        assert_eq!(shipped.load_mapping().unwrap(), Mapping::default());
    }

    #[test]
    fn errors_name_the_key() {
        let e = Config::from_toml_str("source = \"keys\"\n", "j.toml").unwrap_err();
        assert!(
            e.to_string().contains("source") && e.to_string().starts_with("j.toml"),
            "{e}"
        );
        let e = Config::from_toml_str("publish_rate = 50.0\n", "j.toml").unwrap_err();
        assert!(e.to_string().contains("publish_rate"), "{e}");
        let e = Config::from_toml_str("command_hold_s = 5.0\n", "j.toml").unwrap_err();
        assert!(e.to_string().contains("`command_hold_s`"), "{e}");
        let cfg = Config {
            mapping: "/nonexistent/pad.toml".into(),
            ..Config::default()
        };
        let e = cfg.load_mapping().unwrap_err();
        assert!(
            e.to_string()
                .starts_with("`mapping`: /nonexistent/pad.toml: cannot read: "),
            "{e}"
        );
    }
}
