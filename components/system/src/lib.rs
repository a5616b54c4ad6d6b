//! The one wiring of fluentpick: the nodes there are ([`NodeKind`]), their configurations
//! ([`Configs`]), and [`System::wire`], which builds a set of them over one bus. `fluentpick
//! run`, `fluentpick up`, the demo and replay all build their nodes here, so a node is wired the
//! same way wherever it runs.

use fluentpick_attractor::{AttractorConfig, AttractorNode, FitRunner};
use fluentpick_config::ConfigError;
use fluentpick_frame_switcher::FrameSwitcherNode;
use fluentpick_gripper_scheduler::GripperSchedulerNode;
use fluentpick_lcm::{Lcm, LcmError};
use fluentpick_node::Node;
use fluentpick_robot::RobotBackend;
use fluentpick_shim::ShimConfig;
use fluentpick_shim::config::BackendKind;
use fluentpick_shim::node::ShimNode;
use fluentpick_sim::{Scenario, SimBackend, SimChannels};
use fluentpick_teacher::TeacherNode;
use std::path::Path;
use thiserror::Error;

pub use fluentpick_frame_switcher::Config as FrameSwitcherConfig;
pub use fluentpick_gripper_scheduler::Config as GripperSchedulerConfig;
pub use fluentpick_teacher::Config as TeacherConfig;
pub use fluentpick_teacher::SourceKind as TeacherSource;

/// The nodes of fluentpick, in the order a lockstep run steps them: the robot first, so every
/// other node sees the state of this millisecond; the teacher last, so the robot sees its
/// corrections in the next.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum NodeKind {
    FrankaShim,
    FrameSwitcher,
    Attractor,
    GripperScheduler,
    JoystickTeacher,
}

impl NodeKind {
    pub const ALL: [NodeKind; 5] = [
        NodeKind::FrankaShim,
        NodeKind::FrameSwitcher,
        NodeKind::Attractor,
        NodeKind::GripperScheduler,
        NodeKind::JoystickTeacher,
    ];

    /// The node's name: its config file is `config/<name>.toml`.
    pub fn name(self) -> &'static str {
        match self {
            NodeKind::FrankaShim => "franka-shim",
            NodeKind::FrameSwitcher => "frame-switcher",
            NodeKind::Attractor => "attractor",
            NodeKind::GripperScheduler => "gripper-scheduler",
            NodeKind::JoystickTeacher => "joystick-teacher",
        }
    }

    pub fn from_name(name: &str) -> Option<NodeKind> {
        NodeKind::ALL.into_iter().find(|k| k.name() == name)
    }

    /// The shipped configuration's text (`config/<name>.toml`).
    pub fn default_config(self) -> &'static str {
        match self {
            NodeKind::FrankaShim => fluentpick_shim::DEFAULT_CONFIG_TOML,
            NodeKind::Attractor => fluentpick_attractor::DEFAULT_CONFIG_TOML,
            NodeKind::FrameSwitcher => fluentpick_frame_switcher::DEFAULT_CONFIG_TOML,
            NodeKind::GripperScheduler => fluentpick_gripper_scheduler::DEFAULT_CONFIG_TOML,
            NodeKind::JoystickTeacher => fluentpick_teacher::DEFAULT_CONFIG_TOML,
        }
    }
}

/// Every node's configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct Configs {
    pub shim: ShimConfig,
    pub frame_switcher: FrameSwitcherConfig,
    pub attractor: AttractorConfig,
    pub gripper_scheduler: GripperSchedulerConfig,
    pub teacher: TeacherConfig,
    /// The simulator's scenario when the shim's backend is the simulator; `None`: the file the
    /// shim's config names, or the built-in grocery scenario.
    pub scenario: Option<Scenario>,
}

impl Default for Configs {
    /// The shipped configurations (each equals its `config/<node>.toml`, tested).
    fn default() -> Self {
        Self {
            shim: ShimConfig::default(),
            frame_switcher: FrameSwitcherConfig::default(),
            attractor: AttractorConfig::default(),
            gripper_scheduler: GripperSchedulerConfig::default(),
            teacher: TeacherConfig::default(),
            scenario: None,
        }
    }
}

impl Configs {
    /// Replaces `kind`'s configuration with the TOML `text` (`origin` names it in errors).
    pub fn set_from_toml(
        &mut self,
        kind: NodeKind,
        text: &str,
        origin: &str,
    ) -> Result<(), WireError> {
        match kind {
            NodeKind::FrankaShim => self.shim = ShimConfig::from_toml_str(text, origin)?,
            NodeKind::FrameSwitcher => {
                self.frame_switcher = FrameSwitcherConfig::from_toml_str(text, origin)?
            }
            NodeKind::Attractor => self.attractor = AttractorConfig::from_toml_str(text, origin)?,
            NodeKind::GripperScheduler => {
                self.gripper_scheduler = GripperSchedulerConfig::from_toml_str(text, origin)?
            }
            NodeKind::JoystickTeacher => self.teacher = TeacherConfig::from_toml_str(text, origin)?,
        }
        Ok(())
    }

    /// Replaces `kind`'s configuration with the file at `path`.
    pub fn set_from_file(&mut self, kind: NodeKind, path: &Path) -> Result<(), WireError> {
        let text = fluentpick_config::read_text_limited(path, fluentpick_config::MAX_CONFIG_BYTES)
            .map_err(|e| WireError::ConfigFile {
                path: path.display().to_string(),
                source: e,
            })?;
        self.set_from_toml(kind, &text, &path.display().to_string())
    }

    /// One `<node>.toml` per node of `kinds` from `dir`; a missing file is an error, not a
    /// silent fallback to the shipped one.
    pub fn from_dir(dir: &Path, kinds: &[NodeKind]) -> Result<Self, WireError> {
        let mut configs = Configs::default();
        for &kind in kinds {
            configs.set_from_file(kind, &dir.join(format!("{}.toml", kind.name())))?;
        }
        Ok(configs)
    }
}

/// How the nodes will be run: decides what happens on the runner's time, not beside it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Timing {
    /// On wall time: policy fits run on a thread while the loop keeps holding the robot.
    Live,
    /// On an injected clock (lockstep, replay): fits run in the step, taking no time on it.
    Stepped,
}

#[derive(Debug, Error)]
pub enum WireError {
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error(transparent)]
    TeacherConfig(#[from] fluentpick_teacher::ConfigError),
    #[error("reading {path}")]
    ConfigFile {
        path: String,
        source: std::io::Error,
    },
    #[error(transparent)]
    Lcm(#[from] LcmError),
    #[error(transparent)]
    Shim(#[from] fluentpick_shim::node::NodeError),
    #[error(transparent)]
    Teacher(#[from] fluentpick_teacher::NodeError),
    #[error("the franka backend is not built in: rebuild with `--features franka`")]
    NoFranka,
    #[error("franka backend: {0}")]
    Franka(String),
}

/// The nodes of one system, each present when it was asked for.
#[derive(Debug, Default)]
pub struct System {
    pub shim: Option<ShimNode>,
    pub frame_switcher: Option<FrameSwitcherNode>,
    pub attractor: Option<AttractorNode>,
    pub gripper_scheduler: Option<GripperSchedulerNode>,
    pub teacher: Option<TeacherNode>,
}

impl System {
    /// Builds the nodes of `kinds` from `configs` over `lcm`.
    pub fn wire(
        kinds: &[NodeKind],
        configs: &Configs,
        lcm: &Lcm,
        timing: Timing,
    ) -> Result<System, WireError> {
        let mut sys = System::default();
        for &kind in kinds {
            match kind {
                NodeKind::FrankaShim => {
                    let backend = robot_backend(configs, lcm)?;
                    sys.shim = Some(ShimNode::new(&configs.shim, backend, lcm)?);
                }
                NodeKind::FrameSwitcher => {
                    sys.frame_switcher =
                        Some(FrameSwitcherNode::new(configs.frame_switcher.clone(), lcm)?)
                }
                NodeKind::Attractor => {
                    let fits = match timing {
                        Timing::Live => FitRunner::Thread,
                        Timing::Stepped => FitRunner::Inline,
                    };
                    sys.attractor = Some(AttractorNode::new(configs.attractor.clone(), lcm, fits)?)
                }
                NodeKind::GripperScheduler => {
                    sys.gripper_scheduler = Some(GripperSchedulerNode::new(
                        configs.gripper_scheduler.clone(),
                        lcm,
                    )?)
                }
                NodeKind::JoystickTeacher => {
                    sys.teacher = Some(TeacherNode::new(configs.teacher.clone(), lcm)?)
                }
            }
        }
        Ok(sys)
    }

    /// Every node present, in [`NodeKind`] order.
    pub fn nodes(&mut self) -> Vec<&mut dyn Node> {
        // Room for a run's own nodes too (the demo adds its teacher and recorder each tick):
        // the list is built every lockstep tick, and growing it would cost a reallocation.
        let mut nodes: Vec<&mut dyn Node> = Vec::with_capacity(8);
        if let Some(n) = self.shim.as_mut() {
            nodes.push(n);
        }
        if let Some(n) = self.frame_switcher.as_mut() {
            nodes.push(n);
        }
        if let Some(n) = self.attractor.as_mut() {
            nodes.push(n);
        }
        if let Some(n) = self.gripper_scheduler.as_mut() {
            nodes.push(n);
        }
        if let Some(n) = self.teacher.as_mut() {
            nodes.push(n);
        }
        nodes
    }
}

/// The simulator's own channels and rates, as the shim's configuration names them.
pub fn sim_channels(cfg: &fluentpick_shim::ShimConfig) -> SimChannels {
    let ch = &cfg.channels;
    SimChannels {
        world: ch.sim_world.clone(),
        hand: ch.sim_hand.clone(),
        reset: ch.sim_reset.clone(),
        object_frame: ch.object_frame.clone(),
        goal_frame: ch.goal_frame.clone(),
        world_hz: cfg.rates.sim_world_hz,
        object_frame_hz: cfg.rates.object_frame_hz,
        goal_frame_hz: cfg.rates.goal_frame_hz,
    }
}

/// The robot the shim's configuration names: the simulator (with the scenario of `configs`)
/// or, in a build with the `franka` feature, the arm at the configured address.
pub fn robot_backend(configs: &Configs, lcm: &Lcm) -> Result<Box<dyn RobotBackend>, WireError> {
    let cfg = &configs.shim;
    match cfg.backend {
        BackendKind::Sim => {
            let scenario = match (&configs.scenario, cfg.scenario.is_empty()) {
                (Some(s), _) => s.clone(),
                (None, true) => Scenario::grocery(),
                (None, false) => Scenario::from_file(Path::new(&cfg.scenario))?,
            };
            Ok(Box::new(SimBackend::on_bus(
                &scenario,
                lcm,
                sim_channels(cfg),
            )?))
        }
        #[cfg(feature = "franka")]
        BackendKind::Franka => {
            if cfg.limits.max_acceleration > fluentpick_shim::Limits::FRANKA.max_acceleration {
                // Needed for high-gain streams (docs/SIMULATOR.md), but it raises the rate
                // of change of the spring force, not yet checked on a robot.
                tracing::warn!(
                    max_acceleration = cfg.limits.max_acceleration,
                    franka = fluentpick_shim::Limits::FRANKA.max_acceleration,
                    "the tracking equilibrium may accelerate faster than libfranka's \
                     Cartesian limit; check the joint torque rate on the robot"
                );
            }
            let hold = (
                cfg.envelope.hold_stiffness_translational,
                cfg.envelope.hold_stiffness_rotational,
            );
            let io = fluentpick_shim::franka::FrankaRsIo::connect(&cfg.franka, hold)
                .map_err(WireError::Franka)?;
            Ok(Box::new(fluentpick_shim::franka::FrankaBackend::new(
                io,
                cfg.franka.link_timeout_ms,
            )))
        }
        #[cfg(not(feature = "franka"))]
        BackendKind::Franka => Err(WireError::NoFranka),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_node_is_wired_in_lockstep_order_with_its_configured_channels() {
        let lcm = Lcm::new("memq://").unwrap();
        let mut configs = Configs::default();
        configs.teacher.source = fluentpick_teacher::SourceKind::None;
        configs.attractor.channels.franka_command = "ROBOT_A_COMMAND".into();
        let mut sys = System::wire(&NodeKind::ALL, &configs, &lcm, Timing::Stepped).unwrap();
        let nodes = sys.nodes();
        let names: Vec<&str> = nodes.iter().map(|n| n.name()).collect();
        let want: Vec<&str> = NodeKind::ALL.iter().map(|k| k.name()).collect();
        assert_eq!(names, want);
        let attractor = nodes[2].ports();
        assert!(attractor.outputs.contains(&"ROBOT_A_COMMAND".to_string()));
        assert!(attractor.inputs.contains(&"FRANKA_STATE".to_string()));
        // The simulator's own channels are the shim's too.
        let shim = nodes[0].ports();
        for ch in ["SIM_HAND", "SIM_RESET"] {
            assert!(shim.inputs.contains(&ch.to_string()), "{ch}");
        }
        for ch in ["FRANKA_STATE", "SIM_WORLD", "OBJECT_FRAME"] {
            assert!(shim.outputs.contains(&ch.to_string()), "{ch}");
        }
    }

    #[test]
    fn a_config_dir_must_hold_every_file_asked_for() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(
            dir.path().join("attractor.toml"),
            NodeKind::Attractor.default_config(),
        )
        .unwrap();
        Configs::from_dir(dir.path(), &[NodeKind::Attractor]).unwrap();
        let err = Configs::from_dir(dir.path(), &[NodeKind::Attractor, NodeKind::FrameSwitcher])
            .unwrap_err();
        assert!(err.to_string().contains("frame-switcher.toml"), "{err}");
    }

    #[test]
    fn node_names_round_trip() {
        for k in NodeKind::ALL {
            assert_eq!(NodeKind::from_name(k.name()), Some(k));
        }
        assert_eq!(NodeKind::from_name("recorder"), None);
    }
}
