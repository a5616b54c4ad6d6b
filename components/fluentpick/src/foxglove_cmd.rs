//! fluentpick in Foxglove (`fluentpick_foxglove`): `fluentpick log mcap` (a log as an MCAP
//! file) and `fluentpick bridge foxglove` (the live bus over Foxglove's WebSocket protocol).

use crate::replay_cmd::NodeConfigArgs;
use anyhow::Context;
use fluentpick_foxglove::bridge::{BridgeOptions, serve};
use fluentpick_foxglove::{ExportOptions, PolicyUpdate, Scene, SceneChannels, export};
use fluentpick_replay::playback::{ReplayOptions, policy_saves, read_log};
use fluentpick_system::NodeKind;
use std::path::PathBuf;

#[derive(Debug, clap::Args)]
pub struct McapArgs {
    /// The LCM log.
    pub input: PathBuf,
    /// The MCAP file to write (replaced if it exists).
    pub output: PathBuf,
    /// Only LCM channels matching this regex (whole names); the scene still sees every channel.
    #[arg(long)]
    pub channel: Option<String>,
    /// Policy files the attractor had at the start of the log (a session that loaded saved
    /// policies); the field shows them until the log's first save.
    #[arg(long, value_name = "DIR")]
    pub policies: Option<PathBuf>,
    /// How the recorded run's attractor was configured, for the refit (default: the shipped
    /// configuration).
    #[command(flatten)]
    pub configs: NodeConfigArgs,
    /// Leave out the derived scene (/tf, /scene/*, /paths/*).
    #[arg(long)]
    pub no_scene: bool,
    /// Print the summary as one JSON object.
    #[arg(long)]
    pub json: bool,
}

pub fn run_mcap(a: McapArgs) -> anyhow::Result<()> {
    let channel = a
        .channel
        .as_deref()
        .map(regex_lite::Regex::new)
        .transpose()
        .context("--channel")?;
    let (scene, policies) = if a.no_scene {
        (None, Vec::new())
    } else {
        let policies = policy_history(&a)?;
        (Some(Scene::new(SceneChannels::default())), policies)
    };
    let fields = policies.len();
    let summary = export(
        &a.input,
        &a.output,
        ExportOptions {
            channel,
            scene,
            policies,
        },
    )?;
    if a.json {
        println!(
            "{}",
            serde_json::json!({
                "events": summary.events, "messages": summary.messages, "fields": fields,
                "non_finite": summary.non_finite, "raw": summary.raw,
                "filtered": summary.filtered, "damaged": summary.damaged,
            })
        );
    } else {
        let total: u64 = summary.messages.values().sum();
        eprintln!(
            "{}: {} events -> {total} messages on {} topics, the field drawn {fields} times ({} \
             with a non-finite float, {} kept as raw LCM, {} filtered out, {} damaged stretches \
             skipped)",
            a.output.display(),
            summary.events,
            summary.messages.len(),
            summary.non_finite,
            summary.raw,
            summary.filtered,
            summary.damaged
        );
    }
    Ok(())
}

/// The policies of the run as the log shows them: `--policies` from the start, then every
/// save of the attractor replayed over the log (its demonstration's fit, each corrected round).
fn policy_history(a: &McapArgs) -> anyhow::Result<Vec<PolicyUpdate>> {
    let mut history = Vec::new();
    if let Some(dir) = &a.policies {
        let policies = fluentpick_attractor::store::load_policies(dir)
            .with_context(|| format!("loading policies from {}", dir.display()))?;
        history.push(PolicyUpdate {
            time_us: i64::MIN,
            policies,
        });
    }
    let configs = a.configs.configs(&[NodeKind::Attractor])?;
    let (events, _) = read_log(&a.input)?;
    let opts = ReplayOptions {
        policies: a.policies.clone(),
        ..ReplayOptions::default()
    };
    // The replayed attractor's progress is not this command's: only its warnings are shown.
    let quiet = tracing_subscriber::fmt()
        .with_writer(std::io::stderr)
        .with_max_level(tracing::Level::WARN)
        .finish();
    let saves =
        tracing::subscriber::with_default(quiet, || policy_saves(&events, &configs, &opts))?;
    for save in saves {
        history.push(PolicyUpdate {
            time_us: save.time_us,
            policies: save.policies,
        });
    }
    Ok(history)
}

#[derive(Debug, clap::Subcommand)]
pub enum BridgeCommand {
    /// Serve the bus to Foxglove (or Lichtblick): open a WebSocket connection to
    /// ws://HOST:PORT. Every LCM channel seen is advertised with its JSON Schema, beside the
    /// derived scene (/tf, /scene/*, /paths/*).
    Foxglove(BridgeArgs),
}

#[derive(Debug, clap::Args)]
pub struct BridgeArgs {
    /// LCM URL; default `LCM_DEFAULT_URL` or udpm://239.255.76.67:7667?ttl=0.
    #[arg(long, default_value = "")]
    pub lcm_url: String,
    /// Address to listen on: 127.0.0.1 for a viewer on this machine, 0.0.0.0 for the lab's.
    #[arg(long, default_value = "127.0.0.1")]
    pub host: String,
    #[arg(long, default_value_t = 8765)]
    pub port: u16,
    /// Rate caps, `REGEX=HZ` (whole channel names), first match applies; the state stream
    /// is capped at 100 Hz unless a cap names it.
    #[arg(long = "cap", value_name = "REGEX=HZ")]
    pub caps: Vec<String>,
    /// Policy files whose fields the scene draws, reloaded after each save.
    #[arg(long, value_name = "DIR")]
    pub policies: Option<PathBuf>,
    /// Only the LCM channels, no derived scene.
    #[arg(long)]
    pub no_scene: bool,
}

/// The state stream's default cap: a viewer redraws at most at its display rate.
const STATE_CAP_HZ: f64 = 100.0;

pub fn run_bridge(cmd: BridgeCommand) -> anyhow::Result<()> {
    let BridgeCommand::Foxglove(a) = cmd;
    let mut caps = Vec::new();
    for c in &a.caps {
        let (re, hz) = c
            .rsplit_once('=')
            .with_context(|| format!("--cap `{c}`: expected REGEX=HZ"))?;
        let hz: f64 = hz
            .parse()
            .ok()
            .filter(|h: &f64| h.is_finite() && *h > 0.0)
            .with_context(|| format!("--cap `{c}`: HZ must be a positive number"))?;
        caps.push((
            regex_lite::Regex::new(re).with_context(|| format!("--cap `{c}`"))?,
            hz,
        ));
    }
    let stop = crate::signals::stop_on_signals()?;
    let lcm = fluentpick_lcm::Lcm::new(&a.lcm_url)
        .with_context(|| format!("opening bus `{}`", a.lcm_url))?;
    let opts = bridge_options(&a.host, a.port, caps, !a.no_scene, a.policies);
    serve(&lcm, opts, stop, announce)?;
    Ok(())
}

/// The bridge's options, with the state stream's default cap after `caps`.
pub fn bridge_options(
    host: &str,
    port: u16,
    mut caps: Vec<(regex_lite::Regex, f64)>,
    scene: bool,
    policies: Option<PathBuf>,
) -> BridgeOptions {
    caps.push((
        regex_lite::Regex::new("FRANKA_STATE").expect("literal"),
        STATE_CAP_HZ,
    ));
    BridgeOptions {
        listen: format!("{host}:{port}"),
        caps,
        scene: scene.then(|| Scene::new(SceneChannels::default())),
        policies,
    }
}

/// Says where the bridge listens, once it does.
pub fn announce(addr: std::net::SocketAddr) {
    eprintln!(
        "Foxglove bridge on ws://{addr} (in Foxglove: Open connection > Foxglove WebSocket); \
         SIGINT or SIGTERM stops"
    );
}
