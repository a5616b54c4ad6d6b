//! `fluentpick run NODE` (one node, live, on the bus of `--lcm-url`) and `fluentpick up` (every
//! node in one process), both wired by `fluentpick_system` and run by the one live runner.

use anyhow::{Context, Result};
use fluentpick_lcm::Lcm;
use fluentpick_node::run_live as run_live_nodes;
use fluentpick_system::{Configs, NodeKind, System, Timing};
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

/// The node to run, as named on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum NodeArg {
    FrankaShim,
    Attractor,
    FrameSwitcher,
    GripperScheduler,
    JoystickTeacher,
}

impl From<NodeArg> for NodeKind {
    fn from(n: NodeArg) -> Self {
        match n {
            NodeArg::FrankaShim => NodeKind::FrankaShim,
            NodeArg::Attractor => NodeKind::Attractor,
            NodeArg::FrameSwitcher => NodeKind::FrameSwitcher,
            NodeArg::GripperScheduler => NodeKind::GripperScheduler,
            NodeArg::JoystickTeacher => NodeKind::JoystickTeacher,
        }
    }
}

#[derive(Debug, clap::Args)]
pub struct RunArgs {
    /// Which node.
    #[arg(value_enum)]
    pub node: NodeArg,
    /// The node's TOML configuration (default: the shipped config/<node>.toml).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// LCM URL (default: $LCM_DEFAULT_URL or udpm://239.255.76.67:7667?ttl=0).
    #[arg(long, default_value = "")]
    pub lcm_url: String,
    /// Override one key of the configuration, `KEY=VALUE` with a dotted key and a TOML value
    /// (a bare word is a string): `--set backend=franka --set franka.address="10.0.0.2"`.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub overrides: Vec<String>,
    /// Print the default configuration and exit.
    #[arg(long)]
    pub print_default_config: bool,
}

#[derive(Debug, clap::Args)]
pub struct UpArgs {
    /// LCM URL; memq:// keeps everything in the process, a udpm:// URL lets lcm-spy watch.
    #[arg(long, default_value = "memq://")]
    pub lcm_url: String,
    /// Directory with one <node>.toml for every node (all five must be there), instead of the
    /// shipped configs.
    #[arg(long)]
    pub config_dir: Option<PathBuf>,
    /// Run only these nodes (comma-separated).
    #[arg(long, value_enum, value_delimiter = ',', conflicts_with = "without")]
    pub only: Vec<NodeArg>,
    /// Leave these nodes out (comma-separated): e.g. the joystick teacher, to run it with the
    /// pad in a terminal of its own (`fluentpick run joystick-teacher`) on a udpm bus.
    #[arg(long, value_enum, value_delimiter = ',')]
    pub without: Vec<NodeArg>,
    /// The teacher's input, instead of its config's: `keyboard` takes this terminal's keys.
    #[arg(long, value_enum)]
    pub teacher: Option<TeacherArg>,
    /// A pad script for the teacher (config/scripts/README.md), e.g.
    /// config/scripts/demonstrate-grocery.toml; implies `--teacher script`.
    #[arg(long, value_name = "FILE", conflicts_with = "teacher")]
    pub script: Option<PathBuf>,
    /// Also serve the bus to Foxglove, on ws://127.0.0.1:PORT (8765 if no port is given).
    #[arg(long, value_name = "PORT", num_args = 0..=1, default_missing_value = "8765")]
    pub foxglove: Option<u16>,
}

/// The teacher's sources, as named on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum TeacherArg {
    Gamepad,
    Keyboard,
    Script,
    None,
}

impl From<TeacherArg> for fluentpick_teacher::SourceKind {
    fn from(t: TeacherArg) -> Self {
        use fluentpick_teacher::SourceKind as S;
        match t {
            TeacherArg::Gamepad => S::Gamepad,
            TeacherArg::Keyboard => S::Keyboard,
            TeacherArg::Script => S::Script,
            TeacherArg::None => S::None,
        }
    }
}

/// Runs the nodes of `kinds` live on `lcm` until `stop`, in one thread.
fn run_live(
    kinds: &[NodeKind],
    configs: &Configs,
    lcm: &Lcm,
    stop: &Arc<AtomicBool>,
) -> Result<()> {
    let mut sys = System::wire(kinds, configs, lcm, Timing::Live)?;
    tracing::info!(url = lcm.url(), nodes = ?kinds, "running; Ctrl-C stops");
    let stats = run_live_nodes(&mut sys.nodes(), stop, None)?;
    for s in stats {
        tracing::info!(
            node = s.node,
            steps = s.steps,
            p50_us = s.lateness_p50_us,
            p99_us = s.lateness_p99_us,
            max_us = s.lateness_max_us,
            overruns = s.overruns,
            "stopped"
        );
    }
    Ok(())
}

pub fn run(args: RunArgs) -> Result<()> {
    let kind = NodeKind::from(args.node);
    if args.print_default_config {
        print!("{}", kind.default_config());
        return Ok(());
    }
    // The configuration first, so its errors come before any I/O.
    let mut configs = Configs::default();
    match (&args.config, args.overrides.is_empty()) {
        (Some(path), true) => configs.set_from_file(kind, path)?,
        (None, true) => {}
        (path, false) => {
            let (text, origin) = match path {
                Some(p) => (
                    fluentpick_config::read_text_limited(p, fluentpick_config::MAX_CONFIG_BYTES)
                        .with_context(|| format!("reading {}", p.display()))?,
                    p.display().to_string(),
                ),
                None => (kind.default_config().to_string(), "<default>".to_string()),
            };
            let text = fluentpick_config::apply_overrides(&text, &origin, &args.overrides)?;
            configs.set_from_toml(kind, &text, &format!("{origin} with --set"))?;
        }
    }
    let lcm = Lcm::new(&args.lcm_url).with_context(|| format!("opening LCM {:?}", args.lcm_url))?;
    run_live(&[kind], &configs, &lcm, &crate::signals::stop_flag()?)
}

pub fn up(args: UpArgs) -> Result<()> {
    let mut configs = match &args.config_dir {
        Some(dir) => Configs::from_dir(dir, &NodeKind::ALL)?,
        None => Configs::default(),
    };
    let kinds: Vec<NodeKind> = NodeKind::ALL
        .into_iter()
        .filter(|k| args.only.is_empty() || args.only.iter().any(|o| NodeKind::from(*o) == *k))
        .filter(|k| !args.without.iter().any(|w| NodeKind::from(*w) == *k))
        .collect();
    anyhow::ensure!(!kinds.is_empty(), "--only/--without leave no node to run");
    if let Some(t) = args.teacher {
        configs.teacher.source = t.into();
    }
    if let Some(script) = &args.script {
        configs.teacher.source = fluentpick_teacher::SourceKind::Script;
        configs.teacher.script = script.clone();
    }
    if args.config_dir.is_none()
        && configs.teacher.source == fluentpick_teacher::SourceKind::Gamepad
        && !cfg!(feature = "gamepad")
    {
        // One process for the whole system: a teacher without a pad build listens to no pad
        // rather than failing the rest.
        tracing::warn!(
            "joystick-teacher: built without the `gamepad` feature; no pad (dead-man released)"
        );
        configs.teacher.source = fluentpick_teacher::SourceKind::None;
    }
    if args.config_dir.is_none()
        && configs.shim.backend == fluentpick_shim::config::BackendKind::Sim
    {
        // On the simulator the pad (or keyboard) also guides the demonstrating hand.
        configs.teacher.sim_hand.enabled = true;
    }
    let lcm = Lcm::new(&args.lcm_url).with_context(|| format!("opening LCM {:?}", args.lcm_url))?;
    let stop = crate::signals::stop_flag()?;
    let bridge = match args.foxglove {
        Some(port) => {
            let opts = crate::foxglove_cmd::bridge_options(
                "127.0.0.1",
                port,
                Vec::new(),
                true,
                Some(configs.attractor.policy_dir.clone()),
            );
            let (lcm, stop) = (lcm.clone(), stop.clone());
            Some(std::thread::spawn(move || {
                fluentpick_foxglove::bridge::serve(&lcm, opts, stop, crate::foxglove_cmd::announce)
            }))
        }
        None => None,
    };
    tracing::info!(url = lcm.url(), nodes = ?kinds, "nodes up; Ctrl-C stops them");
    let nodes = run_live(&kinds, &configs, &lcm, &stop);
    if let Some(b) = bridge {
        stop.store(true, std::sync::atomic::Ordering::Relaxed);
        match b.join() {
            Ok(r) => r.context("the Foxglove bridge")?,
            Err(_) => anyhow::bail!("the Foxglove bridge thread panicked"),
        }
    }
    nodes
}
