//! The gamepad mapping (TOML): which control does what. The default is the paper's Logitech
//! F710 layout and equals `config/gamepad/f710.toml`.

use crate::events::{Axis, Button};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The shipped F710 mapping, byte for byte.
pub const F710_MAPPING_TOML: &str = include_str!("../../../config/gamepad/f710.toml");

/// Why a mapping could not be loaded: the shared configuration error (file, line or dotted key).
pub type MappingError = fluentpick_config::ConfigError;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Mapping {
    pub name: String,
    pub dead_zone: f64,
    pub trigger_threshold: f64,
    pub deadman: Button,
    pub axes: Axes,
    pub steps: Steps,
    pub commands: Commands,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AxisMap {
    pub axis: Axis,
    #[serde(default = "one")]
    pub scale: f64,
}

fn one() -> f64 {
    1.0
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Axes {
    pub x: AxisMap,
    pub y: AxisMap,
    pub z: AxisMap,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Steps {
    pub gamma_up: Button,
    pub gamma_down: Button,
    pub gripper_open: Button,
    pub gripper_close: Button,
    pub repeat_delay_s: f64,
    pub repeat_interval_s: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Commands {
    pub record_start: Button,
    pub record_stop: Button,
    pub execute: Button,
    pub stop: Button,
    pub go_to_start: Button,
    pub reset: Button,
    pub save: Button,
    pub load: Button,
    pub toggle_style: Button,
}

impl Default for Mapping {
    fn default() -> Self {
        Self {
            name: "Logitech F710".into(),
            dead_zone: 0.05,
            trigger_threshold: 0.5,
            deadman: Button::RightTrigger,
            axes: Axes::default(),
            steps: Steps::default(),
            commands: Commands::default(),
        }
    }
}

impl Default for Axes {
    fn default() -> Self {
        Self {
            x: AxisMap {
                axis: Axis::LeftStickY,
                scale: 1.0,
            },
            y: AxisMap {
                axis: Axis::LeftStickX,
                scale: -1.0,
            },
            z: AxisMap {
                axis: Axis::RightStickY,
                scale: 1.0,
            },
        }
    }
}

impl Default for Steps {
    fn default() -> Self {
        Self {
            gamma_up: Button::DpadUp,
            gamma_down: Button::DpadDown,
            gripper_open: Button::RightBumper,
            gripper_close: Button::LeftBumper,
            repeat_delay_s: 0.5,
            repeat_interval_s: 0.2,
        }
    }
}

impl Default for Commands {
    fn default() -> Self {
        Self {
            record_start: Button::West,
            record_stop: Button::North,
            execute: Button::South,
            stop: Button::East,
            go_to_start: Button::Start,
            reset: Button::Select,
            save: Button::DpadRight,
            load: Button::DpadLeft,
            toggle_style: Button::RightThumb,
        }
    }
}

/// Dead-zone with rescaling: |v| < dz reads 0; beyond, (|v| − dz)/(1 − dz), so the output is
/// continuous at the edge and still reaches ±1. Input is clamped to [−1, 1]; NaN reads 0.
pub fn apply_dead_zone(v: f64, dead_zone: f64) -> f64 {
    if !v.is_finite() {
        return 0.0;
    }
    let v = v.clamp(-1.0, 1.0);
    if v.abs() < dead_zone {
        0.0
    } else {
        v.signum() * (v.abs() - dead_zone) / (1.0 - dead_zone)
    }
}

impl Mapping {
    /// Every button use with its key, for the uniqueness check and for tools.
    pub fn button_uses(&self) -> Vec<(String, Button)> {
        let s = &self.steps;
        let c = &self.commands;
        [
            ("deadman", self.deadman),
            ("steps.gamma_up", s.gamma_up),
            ("steps.gamma_down", s.gamma_down),
            ("steps.gripper_open", s.gripper_open),
            ("steps.gripper_close", s.gripper_close),
            ("commands.record_start", c.record_start),
            ("commands.record_stop", c.record_stop),
            ("commands.execute", c.execute),
            ("commands.stop", c.stop),
            ("commands.go_to_start", c.go_to_start),
            ("commands.reset", c.reset),
            ("commands.save", c.save),
            ("commands.load", c.load),
            ("commands.toggle_style", c.toggle_style),
        ]
        .into_iter()
        .map(|(k, b)| (k.to_string(), b))
        .collect()
    }

    pub fn from_toml_str(text: &str, origin: &str) -> Result<Self, MappingError> {
        fluentpick_config::from_toml_str(text, origin)
    }

    pub fn load(path: &Path) -> Result<Self, MappingError> {
        fluentpick_config::load(path)
    }

    pub fn validate(&self, origin: &str) -> Result<(), MappingError> {
        let bad =
            |key: &str, message: String| MappingError::invalid(origin, key.to_string(), message);
        if !(0.0..0.5).contains(&self.dead_zone) {
            return Err(bad(
                "dead_zone",
                format!("{} must be in [0, 0.5)", self.dead_zone),
            ));
        }
        if !(self.trigger_threshold > 0.0 && self.trigger_threshold <= 1.0) {
            return Err(bad(
                "trigger_threshold",
                format!("{} must be in (0, 1]", self.trigger_threshold),
            ));
        }
        for (key, a) in [
            ("axes.x", &self.axes.x),
            ("axes.y", &self.axes.y),
            ("axes.z", &self.axes.z),
        ] {
            if !a.scale.is_finite() || a.scale.abs() > 1.0 {
                return Err(bad(
                    &format!("{key}.scale"),
                    format!("{} must be in [-1, 1]", a.scale),
                ));
            }
            if a.axis.is_trigger() {
                return Err(bad(
                    &format!("{key}.axis"),
                    format!("{} is a trigger, not a stick", a.axis),
                ));
            }
        }
        for (key, v) in [
            ("steps.repeat_delay_s", self.steps.repeat_delay_s),
            ("steps.repeat_interval_s", self.steps.repeat_interval_s),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(bad(key, format!("{v} must be finite and >= 0")));
            }
        }
        let uses = self.button_uses();
        for (i, (key, b)) in uses.iter().enumerate() {
            if let Some((other, _)) = uses[..i].iter().find(|(_, o)| o == b) {
                return Err(bad(key, format!("button {b} is already used by `{other}`")));
            }
        }
        Ok(())
    }
}

impl fluentpick_config::NodeConfig for Mapping {
    type Error = MappingError;
    fn validate(&self, origin: &str) -> Result<(), MappingError> {
        Mapping::validate(self, origin)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_equals_the_shipped_f710_file() {
        let m = Mapping::from_toml_str(F710_MAPPING_TOML, "config/gamepad/f710.toml").unwrap();
        assert_eq!(m, Mapping::default());
    }

    #[test]
    fn dead_zone_is_continuous_and_reaches_one() {
        assert_eq!(apply_dead_zone(0.04, 0.05), 0.0);
        assert_eq!(apply_dead_zone(-0.049, 0.05), 0.0);
        assert!(apply_dead_zone(0.0501, 0.05) < 1e-3);
        assert_eq!(apply_dead_zone(1.0, 0.05), 1.0);
        assert_eq!(apply_dead_zone(-1.7, 0.05), -1.0);
        assert!((apply_dead_zone(0.525, 0.05) - 0.5).abs() < 1e-12);
        assert_eq!(apply_dead_zone(f64::NAN, 0.05), 0.0);
    }

    #[test]
    fn errors_name_the_key() {
        let e = Mapping::from_toml_str("[commands]\nexecute = \"turbo\"\n", "m.toml").unwrap_err();
        assert!(
            e.to_string().contains("turbo") && e.to_string().contains("execute"),
            "{e}"
        );
        let e = Mapping::from_toml_str("[commands]\nexecute = \"right_trigger\"\n", "m.toml")
            .unwrap_err();
        assert!(
            e.to_string().contains("`commands.execute`") && e.to_string().contains("`deadman`"),
            "{e}"
        );
        let e =
            Mapping::from_toml_str("[axes.x]\naxis = \"left_trigger\"\n", "m.toml").unwrap_err();
        assert_eq!(
            e.to_string(),
            "m.toml: `axes.x.axis`: left_trigger is a trigger, not a stick"
        );
        let e = Mapping::from_toml_str("name = \"pad\"\n\n[steps\n", "m.toml").unwrap_err();
        assert!(
            e.to_string().starts_with("m.toml: ") && e.to_string().contains("line 3"),
            "{e}"
        );
        let e = Mapping::from_toml_str("deadzone = 0.1\n", "m.toml").unwrap_err();
        assert!(e.to_string().contains("deadzone"), "{e}");
    }
}
