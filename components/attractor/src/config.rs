//! The attractor generator's configuration (`config/attractor.toml`).

use fluentpick_policy::dmp::DmpConfig;
use fluentpick_policy::muds::MudsConfig;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// How the teacher's speed corrections act (the paper's V1 and V2; users split evenly), or the
/// paper's baseline instead of MUDS.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CorrectionStyle {
    /// γ scales a bounded attractor: speed and shape corrected separately (V1).
    GammaBounded,
    /// The attractor alone, unbounded: one input for speed and shape (V2).
    AttractorOnly,
    /// The DMP baseline of Sec. V-B (Kastritsi et al. 2018): each frame's position follows a
    /// DMP learned from the demonstration, the stick adds ε = bound·u to its attractor and the
    /// robot's lead or lag along the DMP's velocity adapts τ; a round corrected with the stick
    /// teaches the DMP its corrected path. Orientation and gripper stay the MUDS policies'.
    Dmp,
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
    /// At start, the last whole save in `policy_dir` is loaded: a restarted attractor goes on
    /// with the policies the session had (none there: it starts empty).
    pub load_on_start: bool,
    /// Execution ends at the goal: this close to the last taught point of the last frame...
    pub goal_tolerance_m: f64,
    /// ...and slower than this.
    pub goal_speed_m_s: f64,
    /// Once the object is let go in the last frame, a target past the taught end is taken to
    /// it (`Query::hold_at_end`): a hurried motion then comes to rest there instead of
    /// swinging about it. Off by default: see docs/RESULTS.md for what it changes.
    pub hold_at_taught_end: bool,
    /// An execution that has not reached the goal by then is stopped.
    pub execution_timeout_s: f64,
    /// TELEOP older than this counts as a released dead-man.
    pub teleop_timeout_s: f64,
    /// FRANKA_STATE older than this: the robot is not seen, so nothing is commanded (an
    /// execution or a go-to ends) until it is seen again.
    pub state_timeout_s: f64,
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
    /// The DMP of the `dmp` correction style (unused by the others).
    pub dmp: DmpConfig,
    pub channels: Channels,
}

/// The channels the generator reads and writes (defaults: the table of
/// `fluentpick_msgs::channels`).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Channels {
    pub franka_state: String,
    pub active_frame: String,
    pub teleop: String,
    pub franka_command: String,
    pub gripper_target: String,
    pub muds_status: String,
    pub episode: String,
}

impl Default for Channels {
    fn default() -> Self {
        use fluentpick_msgs::channels as ch;
        Self {
            franka_state: ch::FRANKA_STATE.default_name(),
            active_frame: ch::ACTIVE_FRAME.default_name(),
            teleop: ch::TELEOP.default_name(),
            franka_command: ch::FRANKA_COMMAND.default_name(),
            gripper_target: ch::GRIPPER_TARGET.default_name(),
            muds_status: ch::MUDS_STATUS.default_name(),
            episode: ch::EPISODE.default_name(),
        }
    }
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
            load_on_start: true,
            goal_tolerance_m: 0.02,
            goal_speed_m_s: 0.03,
            hold_at_taught_end: false,
            execution_timeout_s: 30.0,
            teleop_timeout_s: 0.25,
            state_timeout_s: 0.1,
            hold_stiffness: 600.0,
            rotational_stiffness: 30.0,
            start_tolerance_m: 0.005,
            open_width: 0.08,
            closed_width: 0.0,
            close_threshold: 0.07,
            muds: MudsConfig::default(),
            dmp: DmpConfig::default(),
            channels: Channels::default(),
        }
    }
}

/// The shipped `config/attractor.toml`; `AttractorConfig::default()` equals it (tested).
pub const DEFAULT_CONFIG_TOML: &str = include_str!("../../../config/attractor.toml");

pub use fluentpick_config::ConfigError;

impl AttractorConfig {
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Self, ConfigError> {
        fluentpick_config::from_toml_str(text, origin)
    }

    pub fn load(path: &std::path::Path) -> Result<Self, ConfigError> {
        fluentpick_config::load(path)
    }

    pub fn validate(&self, origin: &str) -> Result<(), ConfigError> {
        let bad = |key: &'static str, message: &str| ConfigError::invalid(origin, key, message);
        let positive = |v: f64| v.is_finite() && v > 0.0;
        if !positive(self.command_rate_hz) || self.command_rate_hz > 1000.0 {
            return Err(bad("command_rate_hz", "must be in (0, 1000]"));
        }
        // Positive, and at most what can be meant.
        for (key, v, hi) in [
            ("status_rate_hz", self.status_rate_hz, 1000.0),
            ("goal_tolerance_m", self.goal_tolerance_m, 0.5),
            ("goal_speed_m_s", self.goal_speed_m_s, 2.0),
            ("execution_timeout_s", self.execution_timeout_s, 3600.0),
            ("teleop_timeout_s", self.teleop_timeout_s, 60.0),
            ("state_timeout_s", self.state_timeout_s, 10.0),
            ("start_tolerance_m", self.start_tolerance_m, 0.5),
        ] {
            if !(positive(v) && v <= hi) {
                return Err(bad(key, &format!("= {v}: must be in (0, {hi}]")));
            }
        }
        if !(self.hold_stiffness.is_finite() && (0.0..=4000.0).contains(&self.hold_stiffness)) {
            return Err(bad("hold_stiffness", "must be in [0, 4000] N/m"));
        }
        if !(self.closed_width >= 0.0
            && self.closed_width < self.close_threshold
            && self.close_threshold < self.open_width
            && self.open_width <= 0.08)
        {
            return Err(bad(
                "close_threshold",
                "need 0 ≤ closed_width < close_threshold < open_width ≤ 0.08",
            ));
        }
        self.muds
            .check()
            .map_err(|e| ConfigError::invalid(origin, format!("muds.{}", e.key), e.message))?;
        self.dmp
            .check()
            .map_err(|e| ConfigError::invalid(origin, format!("dmp.{}", e.key), e.message))
    }
}

impl fluentpick_config::NodeConfig for AttractorConfig {
    type Error = ConfigError;
    fn validate(&self, origin: &str) -> Result<(), ConfigError> {
        AttractorConfig::validate(self, origin)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shipped_file_is_the_default() {
        let shipped =
            AttractorConfig::from_toml_str(DEFAULT_CONFIG_TOML, "config/attractor.toml").unwrap();
        assert_eq!(shipped, AttractorConfig::default());
    }

    #[test]
    fn the_shipped_file_selects_attractor_only_by_its_key() {
        let line = "correction_style = \"gamma_bounded\"";
        assert_eq!(DEFAULT_CONFIG_TOML.matches(line).count(), 1);
        let text = DEFAULT_CONFIG_TOML.replace(line, "correction_style = \"attractor_only\"");
        let cfg = AttractorConfig::from_toml_str(&text, "attractor.toml").unwrap();
        assert_eq!(cfg.correction_style, CorrectionStyle::AttractorOnly);
        let default = AttractorConfig {
            correction_style: CorrectionStyle::AttractorOnly,
            ..AttractorConfig::default()
        };
        assert_eq!(cfg, default, "only the style changed");
        let err = AttractorConfig::from_toml_str("correction_style = \"attractor\"", "a.toml")
            .unwrap_err()
            .to_string();
        assert!(err.contains("correction_style"), "{err}");
    }

    #[test]
    fn the_dmp_style_is_chosen_by_its_key_and_nothing_else_changes() {
        let line = "correction_style = \"gamma_bounded\"";
        let text = DEFAULT_CONFIG_TOML.replace(line, "correction_style = \"dmp\"");
        let cfg = AttractorConfig::from_toml_str(&text, "attractor.toml").unwrap();
        let want = AttractorConfig {
            correction_style: CorrectionStyle::Dmp,
            ..AttractorConfig::default()
        };
        assert_eq!(cfg, want);
        // The DMP's own settings have their section, every key defaulted, no unknown one.
        let cfg = AttractorConfig::from_toml_str("[dmp]\ngamma_tau = 100.0", "a.toml").unwrap();
        assert_eq!(cfg.dmp.gamma_tau, 100.0);
        assert_eq!(cfg.dmp.basis, DmpConfig::default().basis);
        let err = AttractorConfig::from_toml_str("[dmp]\ngama_tau = 1.0", "a.toml")
            .unwrap_err()
            .to_string();
        assert!(err.contains("gama_tau"), "{err}");
    }

    #[test]
    fn errors_name_the_key() {
        let err = AttractorConfig::from_toml_str("command_rate_hz = -1.0", "a.toml")
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("a.toml") && err.contains("command_rate_hz"),
            "{err}"
        );
        let err = AttractorConfig::from_toml_str("comand_rate_hz = 100.0", "a.toml")
            .unwrap_err()
            .to_string();
        assert!(err.contains("comand_rate_hz"), "{err}");
        let err = AttractorConfig::from_toml_str("[muds]\nf_max = \"ten\"", "a.toml")
            .unwrap_err()
            .to_string();
        assert!(err.contains("f_max") && err.contains("line 2"), "{err}");
    }

    /// "MUDS configuration out of range" named no key; every value now has its key and range,
    /// and the ranges have ceilings.
    #[test]
    fn muds_values_out_of_range_name_their_key() {
        for (text, key) in [
            (
                "[muds]\nrotational_stiffness = inf",
                "muds.rotational_stiffness",
            ),
            ("[muds]\nrestarts = 100000000", "muds.restarts"),
            ("[muds]\nstiffness = 1e9", "muds.stiffness"),
            ("[muds]\nf_max = 1e9", "muds.f_max"),
            ("[muds]\nattractor_bound = 100.0", "muds.attractor_bound"),
            ("[muds]\ngamma_range = [0.1, 1e9]", "muds.gamma_range"),
            ("status_rate_hz = 1e12", "status_rate_hz"),
            ("[dmp]\ngamma_tau = -1.0", "dmp.gamma_tau"),
            ("[dmp]\ntau_range = [2.0, 3.0]", "dmp.tau_range"),
            ("[dmp]\nbasis = 1", "dmp.basis"),
            ("execution_timeout_s = 1e12", "execution_timeout_s"),
        ] {
            let err = AttractorConfig::from_toml_str(text, "a.toml").unwrap_err();
            assert!(
                matches!(&err, ConfigError::Invalid { key: k, .. } if k == key),
                "{text}: {err}"
            );
        }
    }
}
