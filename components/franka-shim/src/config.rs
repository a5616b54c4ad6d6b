//! The shim's configuration (`config/franka-shim.toml`).

use std::path::Path;

use serde::Deserialize;

pub use crate::franka::config::{FrankaConfig, RealtimeMode};

/// Read, parse and validation errors name the file, and for a bad value the dotted key.
pub use fluentpick_config::ConfigError;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BackendKind {
    Sim,
    Franka,
}

#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ShimConfig {
    pub backend: BackendKind,
    /// Simulator scenario file; empty: the built-in grocery scenario.
    pub scenario: String,
    pub franka: FrankaConfig,
    pub channels: Channels,
    pub rates: Rates,
    pub envelope: Envelope,
    pub limits: Limits,
    pub go_to_limits: Limits,
    pub access: Access,
}

/// Who may command the robot (docs/SECURITY.md).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Access {
    /// Addresses (`a.b.c.d` or `a.b.c.d/len`) commands are heard from; empty: any.
    pub command_sources: Vec<String>,
    /// A commander silent this long may be replaced by another sender, ms.
    pub handover_ms: f64,
}

impl Default for Access {
    fn default() -> Self {
        Access {
            command_sources: Vec::new(),
            handover_ms: 500.0,
        }
    }
}

impl Access {
    /// The configured sources as networks (validated, so each parses).
    pub fn sources(&self) -> Vec<fluentpick_node::commander::Ipv4Net> {
        self.command_sources
            .iter()
            .filter_map(|s| fluentpick_node::commander::Ipv4Net::parse(s))
            .collect()
    }
}

#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Channels {
    pub state: String,
    pub command: String,
    pub gripper_command: String,
    pub gripper_state: String,
    pub sim_world: String,
    pub sim_hand: String,
    pub sim_reset: String,
    /// The simulator's perception: the pose of the object to pick.
    pub object_frame: String,
    /// ... and of the goal region (where the scenario puts it).
    pub goal_frame: String,
}

#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Rates {
    pub gripper_state_hz: f64,
    pub sim_world_hz: f64,
    /// The simulator's object tracking (OBJECT_FRAME), a camera's rate; 0 switches it off.
    pub object_frame_hz: f64,
    /// The simulator's goal marker (GOAL_FRAME); 0 switches it off.
    pub goal_frame_hz: f64,
}

/// The safety envelope: what no bus input can get past.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Envelope {
    pub workspace_min: [f64; 3],
    pub workspace_max: [f64; 3],
    pub max_attractor_distance: f64,
    pub max_rotation_distance: f64,
    pub max_stiffness_translational: f64,
    pub max_stiffness_rotational: f64,
    pub max_force: f64,
    pub max_torque: f64,
    pub max_stiffness_rate: f64,
    pub max_stiffness_rate_rotational: f64,
    pub hold_stiffness_translational: f64,
    pub hold_stiffness_rotational: f64,
    pub command_timeout_ms: f64,
    pub log_interval_ms: f64,
}

/// Limits of the equilibrium's motion (Ruckig).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Limits {
    pub max_velocity: f64,
    pub max_acceleration: f64,
    pub max_jerk: f64,
    pub max_rotational_velocity: f64,
    pub max_rotational_acceleration: f64,
    pub max_rotational_jerk: f64,
}

impl Limits {
    /// libfranka's Cartesian limits.
    pub const FRANKA: Limits = Limits {
        max_velocity: 1.7,
        max_acceleration: 13.0,
        max_jerk: 6500.0,
        max_rotational_velocity: 2.5,
        max_rotational_acceleration: 25.0,
        max_rotational_jerk: 12500.0,
    };
    /// The equilibrium while tracking a stream of attractors: Franka's limits, but ten times
    /// its acceleration. The stream is a position-feedback law (the attractor is recomputed from
    /// the measured pose every 10 ms), not a trajectory; limited to 13 m/s² the equilibrium lags
    /// a high-gain stream (a large γ near the end of a motion) by a quarter period and pumps it
    /// into a sustained swing. The envelope still bounds the spring's distance, force and
    /// stiffness rate; the faster-changing force is not yet checked on a robot.
    pub const TRACKING: Limits = Limits {
        max_acceleration: 130.0,
        ..Limits::FRANKA
    };
    pub const GO_TO: Limits = Limits {
        max_velocity: 0.25,
        max_acceleration: 1.0,
        max_jerk: 10.0,
        max_rotational_velocity: 0.5,
        max_rotational_acceleration: 2.0,
        max_rotational_jerk: 20.0,
    };
}

impl Default for ShimConfig {
    fn default() -> Self {
        ShimConfig {
            backend: BackendKind::Sim,
            scenario: String::new(),
            franka: FrankaConfig::default(),
            channels: Channels::default(),
            rates: Rates::default(),
            envelope: Envelope::default(),
            limits: Limits::TRACKING,
            go_to_limits: Limits::GO_TO,
            access: Access::default(),
        }
    }
}

impl Default for Channels {
    fn default() -> Self {
        use fluentpick_msgs::channels as ch;
        Channels {
            state: ch::FRANKA_STATE.default_name(),
            command: ch::FRANKA_COMMAND.default_name(),
            gripper_command: ch::FRANKA_GRIPPER_COMMAND.default_name(),
            gripper_state: ch::FRANKA_GRIPPER_STATE.default_name(),
            sim_world: ch::SIM_WORLD.default_name(),
            sim_hand: ch::SIM_HAND.default_name(),
            sim_reset: ch::SIM_RESET.default_name(),
            object_frame: ch::OBJECT_FRAME.default_name(),
            goal_frame: ch::GOAL_FRAME.default_name(),
        }
    }
}

impl Default for Rates {
    fn default() -> Self {
        Rates {
            gripper_state_hz: 50.0,
            sim_world_hz: 100.0,
            object_frame_hz: 30.0,
            goal_frame_hz: 1.0,
        }
    }
}

impl Default for Envelope {
    fn default() -> Self {
        Envelope {
            workspace_min: [0.15, -0.60, 0.0],
            workspace_max: [0.85, 0.60, 0.70],
            max_attractor_distance: 0.10,
            max_rotation_distance: 0.5,
            max_stiffness_translational: 4000.0,
            max_stiffness_rotational: 50.0,
            max_force: 150.0,
            max_torque: 20.0,
            max_stiffness_rate: 20000.0,
            max_stiffness_rate_rotational: 250.0,
            hold_stiffness_translational: 1000.0,
            hold_stiffness_rotational: 30.0,
            command_timeout_ms: 50.0,
            log_interval_ms: 1000.0,
        }
    }
}

/// Where a workspace may lie, per axis, m in the robot base frame: around a Panda's 0.855 m reach.
const REACH: [(f64, f64); 3] = [(-1.0, 1.0), (-1.0, 1.0), (-0.5, 1.5)];

impl ShimConfig {
    /// Parses and validates; `file` names the source in errors.
    pub fn from_toml_str(text: &str, file: &str) -> Result<ShimConfig, ConfigError> {
        fluentpick_config::from_toml_str(text, file)
    }

    pub fn from_file(path: &Path) -> Result<ShimConfig, ConfigError> {
        fluentpick_config::load(path)
    }

    /// Every number positive and finite where it must be, the box non-empty.
    /// Values out of their ranges are refused, naming the key: every bound has a ceiling as well as
    /// a floor (an envelope that allows 10³⁰⁸ N bounds nothing).
    pub fn validate(&self, file: &str) -> Result<(), ConfigError> {
        let bad = |key: &'static str, why: &str| Err(ConfigError::invalid(file, key, why));
        let e = &self.envelope;
        for i in 0..3 {
            if !(e.workspace_min[i].is_finite() && e.workspace_max[i].is_finite()) {
                return bad(
                    "envelope.workspace_min",
                    "must be finite, as must envelope.workspace_max",
                );
            }
            if e.workspace_min[i] >= e.workspace_max[i] {
                return bad(
                    "envelope.workspace_max",
                    "must exceed envelope.workspace_min on every axis",
                );
            }
        }
        for (i, (lo, hi)) in REACH.into_iter().enumerate() {
            if e.workspace_min[i] < lo || e.workspace_max[i] > hi {
                return bad(
                    "envelope.workspace_max",
                    "the workspace must lie within x, y in [-1, 1] m and z in [-0.5, 1.5] m \
                     of the robot base (a Panda reaches 0.855 m)",
                );
            }
        }
        // Each bound positive, and at most what the robot or the method can mean by it.
        let bounded = [
            (
                "envelope.max_attractor_distance",
                e.max_attractor_distance,
                0.2,
                "m",
            ),
            (
                "envelope.max_rotation_distance",
                e.max_rotation_distance,
                std::f64::consts::PI,
                "rad",
            ),
            (
                "envelope.max_stiffness_translational",
                e.max_stiffness_translational,
                4000.0,
                "N/m (the authors' controller clip)",
            ),
            (
                "envelope.max_stiffness_rotational",
                e.max_stiffness_rotational,
                50.0,
                "N m/rad (the authors' controller clip)",
            ),
            ("envelope.max_force", e.max_force, 200.0, "N"),
            ("envelope.max_torque", e.max_torque, 40.0, "N m"),
            (
                "envelope.max_stiffness_rate",
                e.max_stiffness_rate,
                1e6,
                "N/m per s",
            ),
            (
                "envelope.max_stiffness_rate_rotational",
                e.max_stiffness_rate_rotational,
                1e4,
                "N m/rad per s",
            ),
            (
                "envelope.command_timeout_ms",
                e.command_timeout_ms,
                1000.0,
                "ms",
            ),
            ("envelope.log_interval_ms", e.log_interval_ms, 3.6e6, "ms"),
            (
                "rates.gripper_state_hz",
                self.rates.gripper_state_hz,
                1000.0,
                "Hz",
            ),
            ("rates.sim_world_hz", self.rates.sim_world_hz, 1000.0, "Hz"),
        ];
        for (key, v, hi, unit) in bounded {
            if !(v.is_finite() && v > 0.0 && v <= hi) {
                return Err(ConfigError::invalid(
                    file,
                    key,
                    format!("= {v}: must be in (0, {hi}] {unit}"),
                ));
            }
        }
        for s in &self.access.command_sources {
            if fluentpick_node::commander::Ipv4Net::parse(s).is_none() {
                return Err(ConfigError::invalid(
                    file,
                    "access.command_sources",
                    format!("{s:?} is not an IPv4 address or network (a.b.c.d or a.b.c.d/len)"),
                ));
            }
        }
        self.franka.validate(file)?;
        let h = self.access.handover_ms;
        if !(h.is_finite() && (10.0..=60_000.0).contains(&h)) {
            return bad("access.handover_ms", "must be in [10, 60000] ms");
        }
        for (key, hz) in [
            ("rates.object_frame_hz", self.rates.object_frame_hz),
            ("rates.goal_frame_hz", self.rates.goal_frame_hz),
        ] {
            if !(hz.is_finite() && (0.0..=1000.0).contains(&hz)) {
                return bad(key, "must be 0 (off) or a rate up to 1000 Hz");
            }
        }
        if !(e.hold_stiffness_translational >= 0.0
            && e.hold_stiffness_translational <= e.max_stiffness_translational)
        {
            return bad(
                "envelope.hold_stiffness_translational",
                "must be within [0, max_stiffness_translational]",
            );
        }
        if !(e.hold_stiffness_rotational >= 0.0
            && e.hold_stiffness_rotational <= e.max_stiffness_rotational)
        {
            return bad(
                "envelope.hold_stiffness_rotational",
                "must be within [0, max_stiffness_rotational]",
            );
        }
        for (table, l, cap, whose) in [
            (
                "limits",
                &self.limits,
                &Limits::TRACKING,
                "Franka's limit, acceleration ×10",
            ),
            (
                "go_to_limits",
                &self.go_to_limits,
                &Limits::FRANKA,
                "Franka's limit",
            ),
        ] {
            for (key, v, max) in [
                ("max_velocity", l.max_velocity, cap.max_velocity),
                ("max_acceleration", l.max_acceleration, cap.max_acceleration),
                ("max_jerk", l.max_jerk, cap.max_jerk),
                (
                    "max_rotational_velocity",
                    l.max_rotational_velocity,
                    cap.max_rotational_velocity,
                ),
                (
                    "max_rotational_acceleration",
                    l.max_rotational_acceleration,
                    cap.max_rotational_acceleration,
                ),
                (
                    "max_rotational_jerk",
                    l.max_rotational_jerk,
                    cap.max_rotational_jerk,
                ),
            ] {
                if !(v.is_finite() && v > 0.0 && v <= max) {
                    return Err(ConfigError::invalid(
                        file,
                        format!("{table}.{key}"),
                        format!("must be within (0, {max}] ({whose})"),
                    ));
                }
            }
        }
        Ok(())
    }
}

impl fluentpick_config::NodeConfig for ShimConfig {
    type Error = ConfigError;
    fn validate(&self, origin: &str) -> Result<(), ConfigError> {
        ShimConfig::validate(self, origin)
    }
}
