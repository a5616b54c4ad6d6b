//! fluentpick in Foxglove (`fluentpick_foxglove`): `fluentpick log mcap` (a log as an MCAP
//! file) and `fluentpick bridge foxglove` (the live bus over Foxglove's WebSocket protocol).

use anyhow::Context;
use fluentpick_attractor::CorrectionStyle;
use fluentpick_foxglove::bridge::{BridgeOptions, serve};
use fluentpick_foxglove::{ExportOptions, Scene, SceneChannels, export};
use std::path::{Path, PathBuf};

#[derive(Debug, clap::Args)]
pub struct McapArgs {
    /// The LCM log.
    pub input: PathBuf,
    /// The MCAP file to write (replaced if it exists).
    pub output: PathBuf,
    /// Only LCM channels matching this regex (whole names); the scene still sees every channel.
    #[arg(long)]
    pub channel: Option<String>,
    /// Policy files whose fields the scene draws; default `policies/` beside the log, if there.
    #[arg(long, value_name = "DIR")]
    pub policies: Option<PathBuf>,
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
    let scene = if a.no_scene {
        None
    } else {
        Some(scene_with_policies(&a.input, a.policies.as_deref())?)
    };
    let summary = export(&a.input, &a.output, ExportOptions { channel, scene })?;
    if a.json {
        println!(
            "{}",
            serde_json::json!({
                "events": summary.events, "messages": summary.messages,
                "non_finite": summary.non_finite, "raw": summary.raw,
                "filtered": summary.filtered, "damaged": summary.damaged,
            })
        );
    } else {
        let total: u64 = summary.messages.values().sum();
        eprintln!(
            "{}: {} events -> {total} messages on {} topics ({} with a non-finite float, {} kept \
             as raw LCM, {} filtered out, {} damaged stretches skipped)",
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

/// The scene, with the policies of `dir` (or of `policies/` beside the log when it exists).
pub fn scene_with_policies(log: &Path, dir: Option<&Path>) -> anyhow::Result<Scene> {
    let mut scene = Scene::new(SceneChannels::default());
    let beside = log.parent().map(|p| p.join("policies"));
    let dir = match (dir, beside) {
        (Some(d), _) => Some(d.to_path_buf()),
        (None, Some(b)) if b.join("policies.set.json").exists() => Some(b),
        _ => None,
    };
    if let Some(dir) = dir {
        let policies = fluentpick_attractor::store::load_policies(&dir)
            .with_context(|| format!("loading policies from {}", dir.display()))?;
        scene.set_policies(policies, CorrectionStyle::GammaBounded);
    }
    Ok(scene)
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
    let stop = crate::log_cmd::stop_on_signals()?;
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
