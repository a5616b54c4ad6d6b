//! `fluentpick run NODE` (one node, live, on the bus of `--lcm-url`) and `fluentpick up` (every
//! node in one process, each on its own thread).

use anyhow::{Context, Result};
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum NodeKind {
    FrankaShim,
    Attractor,
    FrameSwitcher,
    GripperScheduler,
    JoystickTeacher,
}

#[derive(Debug, clap::Args)]
pub struct RunArgs {
    /// Which node.
    #[arg(value_enum)]
    pub node: NodeKind,
    /// The node's TOML configuration (default: the shipped config/<node>.toml).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// LCM URL (default: $LCM_DEFAULT_URL or udpm://239.255.76.67:7667?ttl=0).
    #[arg(long, default_value = "")]
    pub lcm_url: String,
    /// Print the default configuration and exit.
    #[arg(long)]
    pub print_default_config: bool,
}

#[derive(Debug, clap::Args)]
pub struct UpArgs {
    /// LCM URL; memq:// keeps everything in the process, a udpm:// URL lets lcm-spy watch.
    #[arg(long, default_value = "memq://")]
    pub lcm_url: String,
    /// Directory with one <node>.toml per node to override the shipped configs.
    #[arg(long)]
    pub config_dir: Option<PathBuf>,
}

impl NodeKind {
    pub const ALL: [NodeKind; 5] = [
        NodeKind::FrankaShim,
        NodeKind::Attractor,
        NodeKind::FrameSwitcher,
        NodeKind::GripperScheduler,
        NodeKind::JoystickTeacher,
    ];

    pub fn name(self) -> &'static str {
        match self {
            NodeKind::FrankaShim => "franka-shim",
            NodeKind::Attractor => "attractor",
            NodeKind::FrameSwitcher => "frame-switcher",
            NodeKind::GripperScheduler => "gripper-scheduler",
            NodeKind::JoystickTeacher => "joystick-teacher",
        }
    }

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

/// SIGINT/SIGTERM set the flag; every node loop checks it.
fn stop_flag() -> Result<Arc<AtomicBool>> {
    let stop = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(sig, stop.clone()).context("installing the signal handler")?;
    }
    Ok(stop)
}

fn config_text(node: NodeKind, path: Option<&PathBuf>) -> Result<(String, String)> {
    match path {
        Some(p) => {
            let text =
                std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?;
            Ok((text, p.display().to_string()))
        }
        None => Ok((
            node.default_config().to_string(),
            format!("<default {}>", node.name()),
        )),
    }
}

/// Runs one node until `stop`; its configuration is parsed first so errors come before any I/O.
/// `all_in_one`: part of `fluentpick up`, where a teacher without a gamepad build listens to no pad
/// rather than failing the whole system.
fn run_node(
    node: NodeKind,
    config: Option<&PathBuf>,
    lcm: fluentpick_lcm::Lcm,
    stop: &AtomicBool,
    all_in_one: bool,
) -> Result<()> {
    let (text, origin) = config_text(node, config)?;
    match node {
        NodeKind::FrankaShim => {
            let cfg = fluentpick_shim::ShimConfig::from_toml_str(&text, &origin)?;
            fluentpick_shim::node::run_live_until(&cfg, lcm, stop)?;
        }
        NodeKind::Attractor => {
            let cfg = fluentpick_attractor::AttractorConfig::from_toml_str(&text, &origin)?;
            fluentpick_attractor::run_live_until(cfg, lcm, stop)?;
        }
        NodeKind::FrameSwitcher => {
            let cfg = fluentpick_frame_switcher::Config::from_toml_str(&text, &origin)?;
            fluentpick_frame_switcher::run_live_until(cfg, lcm, stop)?;
        }
        NodeKind::GripperScheduler => {
            let cfg = fluentpick_gripper_scheduler::Config::from_toml_str(&text, &origin)?;
            fluentpick_gripper_scheduler::run_live_until(cfg, lcm, stop)?;
        }
        NodeKind::JoystickTeacher => {
            let mut cfg = fluentpick_teacher::Config::from_toml_str(&text, &origin)?;
            if all_in_one
                && config.is_none()
                && cfg.source == fluentpick_teacher::SourceKind::Gamepad
                && !cfg!(feature = "gamepad")
            {
                tracing::warn!(
                    "joystick-teacher: built without the `gamepad` feature; no pad (dead-man released)"
                );
                cfg.source = fluentpick_teacher::SourceKind::None;
            }
            fluentpick_teacher::run_live_until(cfg, lcm, stop)?;
        }
    }
    Ok(())
}

pub fn run(args: RunArgs) -> Result<()> {
    if args.print_default_config {
        print!("{}", args.node.default_config());
        return Ok(());
    }
    let lcm = fluentpick_lcm::Lcm::new(&args.lcm_url)
        .with_context(|| format!("opening LCM {:?}", args.lcm_url))?;
    tracing::info!(node = args.node.name(), url = lcm.url(), "running");
    let stop = stop_flag()?;
    run_node(args.node, args.config.as_ref(), lcm, &stop, false)
}

pub fn up(args: UpArgs) -> Result<()> {
    let lcm = fluentpick_lcm::Lcm::new(&args.lcm_url)
        .with_context(|| format!("opening LCM {:?}", args.lcm_url))?;
    let stop = stop_flag()?;
    // Parse every configuration before starting anything.
    let configs: Vec<(NodeKind, Option<PathBuf>)> = NodeKind::ALL
        .iter()
        .map(|&n| {
            let p = args
                .config_dir
                .as_ref()
                .map(|d| d.join(format!("{}.toml", n.name())))
                .filter(|p| p.exists());
            (n, p)
        })
        .collect();
    for (n, p) in &configs {
        config_text(*n, p.as_ref())?;
    }
    tracing::info!(url = lcm.url(), "all nodes up; Ctrl-C stops them");
    let handles: Vec<std::thread::JoinHandle<Result<()>>> = configs
        .into_iter()
        .map(|(n, p)| {
            let (lcm, stop) = (lcm.clone(), stop.clone());
            std::thread::Builder::new()
                .name(n.name().into())
                .spawn(move || {
                    let r = run_node(n, p.as_ref(), lcm, &stop, true);
                    if let Err(e) = &r {
                        tracing::error!(node = n.name(), error = %format!("{e:#}"), "node stopped");
                        stop.store(true, Ordering::Relaxed); // one node down: bring the rest down too
                    }
                    r
                })
                .with_context(|| format!("starting {}", n.name()))
        })
        .collect::<Result<_>>()?;
    let mut first_error = None;
    for h in handles {
        if let Ok(Err(e)) = h.join() {
            first_error.get_or_insert(e);
        }
    }
    first_error.map_or(Ok(()), Err)
}
