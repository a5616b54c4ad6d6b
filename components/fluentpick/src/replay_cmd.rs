//! `fluentpick replay LOG --node NODE`: a log-playback regression test of today's nodes against
//! a recorded run (`fluentpick_replay`).

use anyhow::{Context, Result, bail};
use fluentpick_demo::flow::{DemoOptions, demo_configs};
use fluentpick_replay::compare::{Mode, Report, Tolerance, compare};
use fluentpick_replay::playback::{
    REPLAYABLE, ReplayOptions, blessed, publishers, read_log, replay, write_log,
};
use fluentpick_system::{Configs, NodeKind};
use std::path::PathBuf;

/// Replays nodes against an LCM log. Open loop: each node gets the messages the log recorded
/// on its input channels (never what the other replayed nodes publish), so the robot's
/// recorded state drives every node but the shim; `--node all` replays each node on its own.
/// The joystick teacher reads a gamepad, which no log holds, so it is not replayed.
#[derive(Debug, clap::Args)]
pub struct ReplayArgs {
    /// The LCM log (`.gz`: gzip-compressed).
    pub log: PathBuf,
    /// Which node (`franka-shim`, `frame-switcher`, `attractor`, `gripper-scheduler`) or `all`.
    #[arg(long)]
    pub node: String,
    #[command(flatten)]
    pub configs: NodeConfigArgs,
    /// Policy files the attractor starts from (copied; never written).
    #[arg(long)]
    pub policies: Option<PathBuf>,
    /// Log time to start at, s (as in the log).
    #[arg(long)]
    pub from: Option<f64>,
    /// Log time to end at, s.
    #[arg(long)]
    pub to: Option<f64>,
    /// Compare what the nodes publish with what the log recorded; exit non-zero on a difference.
    #[arg(long)]
    pub compare: bool,
    /// Compare within tolerances (a live or lab log), e.g. `window=20ms,abs=1e-3,rel=1e-5,
    /// pass=0.95,FRANKA_STATE.position=1e-2,*.last_rejection=ignore` (`rel`: a fraction of the
    /// larger magnitude); without it the comparison is exact.
    #[arg(long, requires = "compare")]
    pub tolerance: Option<String>,
    /// One JSON object per replayed node instead of the text report.
    #[arg(long)]
    pub json: bool,
    /// Write the log back with the replayed nodes' outputs in place of the recorded ones: the
    /// new expectation after a change that alters outputs on purpose.
    #[arg(long, conflicts_with = "tolerance")]
    pub bless: bool,
}

/// How the replayed nodes are configured: as the recorded run configured them.
#[derive(Debug, clap::Args)]
pub struct NodeConfigArgs {
    /// The node's TOML configuration (one node only; default: the shipped one).
    #[arg(long, conflicts_with_all = ["config_dir", "scenario"])]
    pub config: Option<PathBuf>,
    /// A directory with the run's `<node>.toml` files (every replayed node's must be there).
    #[arg(long, conflicts_with = "scenario")]
    pub config_dir: Option<PathBuf>,
    /// A `fluentpick demo` log: the nodes configured as the demo configures them for this
    /// scenario (with `--seed` and `--anticipate` as the demo was given them).
    #[arg(long)]
    pub scenario: Option<PathBuf>,
    /// The demo's `--seed`.
    #[arg(long, requires = "scenario")]
    pub seed: Option<u64>,
    /// The demo ran with `--anticipate`.
    #[arg(long, requires = "scenario")]
    pub anticipate: bool,
}

impl NodeConfigArgs {
    /// The configurations of `kinds` (the others stay the shipped ones).
    pub fn configs(&self, kinds: &[NodeKind]) -> Result<Configs> {
        if let Some(path) = &self.scenario {
            let scenario = fluentpick_sim::Scenario::from_file(path)?;
            let mut opts = DemoOptions::new(scenario, "");
            opts.seed = self.seed;
            opts.anticipation = self.anticipate;
            return demo_configs(&opts);
        }
        if let Some(dir) = &self.config_dir {
            return Ok(Configs::from_dir(dir, kinds)?);
        }
        let mut configs = Configs::default();
        if let Some(path) = &self.config {
            if kinds.len() != 1 {
                bail!("--config is one node's file: name the node, or give --config-dir");
            }
            configs.set_from_file(kinds[0], path)?;
        }
        Ok(configs)
    }
}

fn seconds_to_us(s: Option<f64>, what: &str) -> Result<Option<i64>> {
    match s {
        None => Ok(None),
        Some(s) if s.is_finite() && s.abs() < 1e12 => Ok(Some((s * 1e6).round() as i64)),
        Some(s) => bail!("--{what} {s}: not a time in seconds"),
    }
}

pub fn run(args: ReplayArgs) -> Result<()> {
    let kinds: Vec<NodeKind> = if args.node == "all" {
        REPLAYABLE.to_vec()
    } else {
        let kind = NodeKind::from_name(&args.node).with_context(|| {
            format!("--node {}: not a node (franka-shim, frame-switcher, attractor, gripper-scheduler, all)", args.node)
        })?;
        if !REPLAYABLE.contains(&kind) {
            bail!(
                "--node {}: its input is a gamepad, which no log holds",
                args.node
            );
        }
        vec![kind]
    };
    let configs = args.configs.configs(&kinds)?;
    let opts = ReplayOptions {
        from_us: seconds_to_us(args.from, "from")?,
        to_us: seconds_to_us(args.to, "to")?,
        policies: args.policies.clone(),
    };
    let (events, damage) = read_log(&args.log)?;
    if damage > 0 {
        eprintln!(
            "{}: {damage} damaged stretch(es) skipped; the replay sees what could be read",
            args.log.display()
        );
    }
    let replays = replay(&events, &kinds, &configs, &opts)?;
    let mode = match &args.tolerance {
        None => Mode::Exact,
        Some(spec) => Mode::Tolerant(Tolerance::parse(spec)?),
    };
    let mut failed = Vec::new();
    for r in &replays {
        if !(args.compare || args.bless) {
            if args.json {
                println!(
                    "{}",
                    serde_json::json!({"node": r.node.name(), "recorded": r.recorded.len(), "replayed": r.replayed.len()})
                );
            } else {
                println!(
                    "{}: {} messages published ({} recorded on its channels)",
                    r.node.name(),
                    r.replayed.len(),
                    r.recorded.len()
                );
            }
            continue;
        }
        let report: Report = compare(&r.recorded, &r.replayed, &mode);
        if args.json {
            let mut v = serde_json::to_value(&report)?;
            v["node"] = r.node.name().into();
            println!("{v}");
        } else {
            println!("== {} ==\n{}", r.node.name(), report.to_text());
        }
        if !report.passed {
            failed.push(r.node.name());
        }
    }
    if args.bless {
        let updated = blessed(&events, &replays, &publishers(&configs)?);
        write_log(&args.log, &updated)
            .with_context(|| format!("writing {}", args.log.display()))?;
        eprintln!(
            "{}: blessed ({} events; the reports above are what changed)",
            args.log.display(),
            updated.len()
        );
        return Ok(());
    }
    if !failed.is_empty() {
        bail!("replay differs from the log for {}", failed.join(", "));
    }
    Ok(())
}
