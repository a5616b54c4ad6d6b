//! Replaying nodes against a log: each node gets the recorded messages of its input channels,
//! in log time, on the injected clock (no wall-clock waiting), and what it publishes is
//! collected for [`crate::compare`].
//!
//! Open loop: a replayed node sees what the *recorded* run published, not what the replayed
//! nodes publish, so a change in one node shows in its own outputs, not in the others'.
//!
//! A lockstep run (the demo) ticks every millisecond, steps each node in [`NodeKind`] order in
//! the ticks it is due at its own period ([`fluentpick_node::lockstep::due`]), and stamps each
//! message with the tick it was published in. Replay steps a node in the same ticks. To give a node exactly what it had,
//! a message of tick `t` reaches it in tick `t` when its publisher steps before it, and in tick
//! `t + 1 ms` otherwise (channels no wired node publishes, such as the scripted teacher's, come
//! from after every node). Replay of such a log reproduces it bit for bit.

use crate::compare::Event;
use fluentpick_attractor::glue::FramePolicy;
use fluentpick_lcm::Lcm;
use fluentpick_lcm::log::LogReader;
use fluentpick_node::Node;
use fluentpick_system::{Configs, NodeKind, System, TeacherSource, Timing, WireError};
use std::collections::{BTreeMap, HashMap};
use std::io::Read;
use std::path::{Path, PathBuf};
use thiserror::Error;

/// The lockstep tick: the shim's 1 kHz.
pub const TICK_US: i64 = 1000;

#[derive(Debug, Error)]
pub enum ReplayError {
    #[error("reading {path}")]
    Read {
        path: String,
        source: std::io::Error,
    },
    #[error(transparent)]
    Wire(#[from] WireError),
    #[error(transparent)]
    Lcm(#[from] fluentpick_lcm::LcmError),
    #[error("replay: {0}")]
    Step(#[from] fluentpick_node::StepFailure),
    #[error("policies: {0}")]
    Policies(std::io::Error),
    #[error("reading a policy save of the replayed attractor: {0}")]
    PolicySave(#[from] fluentpick_attractor::glue::PolicyError),
}

/// The largest log replayed, bytes (inflated): replay holds every event in memory.
pub const MAX_LOG_BYTES: u64 = 4 << 30;

/// Reads a whole LCM log (`.gz`: gzip-compressed) of at most [`MAX_LOG_BYTES`] into memory,
/// with its damage count.
pub fn read_log(path: &Path) -> Result<(Vec<Event>, usize), ReplayError> {
    let err = |source| ReplayError::Read {
        path: path.display().to_string(),
        source,
    };
    let mut bytes = fluentpick_config::read_limited(path, MAX_LOG_BYTES).map_err(err)?;
    if path.extension().is_some_and(|e| e == "gz") {
        // Bounded as it is inflated: a small file can claim any size.
        let mut plain = Vec::new();
        flate2::read::GzDecoder::new(bytes.as_slice())
            .take(MAX_LOG_BYTES + 1)
            .read_to_end(&mut plain)
            .map_err(err)?;
        if plain.len() as u64 > MAX_LOG_BYTES {
            return Err(err(std::io::Error::new(
                std::io::ErrorKind::InvalidData,
                format!("inflates to more than the {MAX_LOG_BYTES} bytes a replayed log may have"),
            )));
        }
        bytes = plain;
    }
    let mut reader = LogReader::new(std::io::Cursor::new(bytes)).map_err(err)?;
    let mut events = Vec::new();
    while let Some(e) = reader.next_event().map_err(err)? {
        events.push(Event {
            time_us: e.timestamp,
            channel: e.channel,
            data: e.data,
        });
    }
    Ok((events, reader.damage().len()))
}

/// Writes events as an LCM log (`.gz`: gzip-compressed), event numbers from 0.
pub fn write_log(path: &Path, events: &[Event]) -> std::io::Result<()> {
    let mut w = fluentpick_lcm::log::LogWriter::new(Vec::new());
    for e in events {
        w.write(e.time_us, &e.channel, &e.data)?;
    }
    let bytes = w.into_inner();
    let tmp = path.with_extension("tmp");
    if path.extension().is_some_and(|e| e == "gz") {
        use std::io::Write;
        let mut gz = flate2::write::GzEncoder::new(
            std::fs::File::create(&tmp)?,
            flate2::Compression::best(),
        );
        gz.write_all(&bytes)?;
        gz.finish()?.sync_all()?;
    } else {
        std::fs::write(&tmp, &bytes)?;
    }
    std::fs::rename(&tmp, path)
}

/// What to replay.
#[derive(Debug, Clone, Default)]
pub struct ReplayOptions {
    /// Only log time in [from, to] (µs, as in the log).
    pub from_us: Option<i64>,
    pub to_us: Option<i64>,
    /// Policy files the attractor starts with (copied; replay never writes to them).
    pub policies: Option<PathBuf>,
}

/// One node's replay: what the log recorded on its output channels and what it published.
#[derive(Debug, Clone)]
pub struct NodeReplay {
    pub node: NodeKind,
    pub outputs: Vec<String>,
    pub recorded: Vec<Event>,
    pub replayed: Vec<Event>,
}

/// The nodes `--node all` replays: every node whose inputs are on the bus. The joystick
/// teacher's input is the gamepad, which no log holds.
pub const REPLAYABLE: [NodeKind; 4] = [
    NodeKind::FrankaShim,
    NodeKind::FrameSwitcher,
    NodeKind::Attractor,
    NodeKind::GripperScheduler,
];

/// Replays each node of `kinds` on its own against `events` (a log's, in log order).
pub fn replay(
    events: &[Event],
    kinds: &[NodeKind],
    configs: &Configs,
    opts: &ReplayOptions,
) -> Result<Vec<NodeReplay>, ReplayError> {
    let window = window(events, opts);
    let publishers = publishers(configs)?;
    kinds
        .iter()
        .map(|&kind| {
            replay_one(&window, kind, configs, &publishers, opts, &mut |_, _, _| {
                Ok(())
            })
        })
        .collect()
}

/// The events of the options' time window.
fn window<'a>(events: &'a [Event], opts: &ReplayOptions) -> Vec<&'a Event> {
    events
        .iter()
        .filter(|e| opts.from_us.is_none_or(|f| e.time_us >= f))
        .filter(|e| opts.to_us.is_none_or(|t| e.time_us <= t))
        .collect()
}

/// Policies the replayed attractor saved, from `time_us` (the log time of the step) on.
#[derive(Debug, Clone)]
pub struct PolicySave {
    pub time_us: i64,
    pub policies: BTreeMap<String, FramePolicy>,
}

/// Every save of the attractor's policies when it is replayed over `events` (after the
/// demonstration's fit and after each corrected round, as autosave makes them): the policies
/// as the run had them, round by round, refitted from the log's demonstration and corrections.
/// Exact for a lockstep log replayed with the run's attractor configuration.
pub fn policy_saves(
    events: &[Event],
    configs: &Configs,
    opts: &ReplayOptions,
) -> Result<Vec<PolicySave>, ReplayError> {
    let window = window(events, opts);
    let mut configs = configs.clone();
    configs.attractor.autosave = true;
    let episode = configs.attractor.channels.episode.clone();
    let publishers = publishers(&configs)?;
    let mut saves = Vec::new();
    let mut last_set: Option<Vec<u8>> = None;
    // A save ends a demonstration or a round, so it comes in a step that published an episode.
    let mut observe = |now: i64, dir: &Path, published: &[Event]| -> Result<(), ReplayError> {
        if !published.iter().any(|e| e.channel == episode) {
            return Ok(());
        }
        let Ok(set) = std::fs::read(fluentpick_attractor::store::set_file(dir)) else {
            return Ok(());
        };
        if last_set.as_ref() != Some(&set) {
            saves.push(PolicySave {
                time_us: now,
                policies: fluentpick_attractor::store::load_policies(dir)?,
            });
            last_set = Some(set);
        }
        Ok(())
    };
    replay_one(
        &window,
        NodeKind::Attractor,
        &configs,
        &publishers,
        opts,
        &mut observe,
    )?;
    Ok(saves)
}

/// Called after each step of a replayed node: the step's time, the node's policy directory and
/// what it published in the step.
type Observer<'a> = dyn FnMut(i64, &Path, &[Event]) -> Result<(), ReplayError> + 'a;

/// Which node publishes each channel, as its place in the lockstep order.
pub type Publishers = HashMap<String, usize>;

/// The publishers of the system `configs` describe.
pub fn publishers(configs: &Configs) -> Result<Publishers, ReplayError> {
    let mut configs = configs.clone();
    // Only the ports matter here: a teacher that listens to no pad has the same ones.
    configs.teacher.source = TeacherSource::None;
    let lcm = Lcm::new("memq://")?;
    let mut sys = System::wire(&NodeKind::ALL, &configs, &lcm, Timing::Stepped)?;
    let mut ranks = HashMap::new();
    for (rank, node) in sys.nodes().iter().enumerate() {
        for out in node.ports().outputs {
            ranks.entry(out).or_insert(rank);
        }
    }
    Ok(ranks)
}

fn replay_one(
    window: &[&Event],
    kind: NodeKind,
    configs: &Configs,
    publishers: &Publishers,
    opts: &ReplayOptions,
    observe: &mut Observer<'_>,
) -> Result<NodeReplay, ReplayError> {
    let rank = NodeKind::ALL.iter().position(|&k| k == kind).unwrap_or(0);
    let mut configs = configs.clone();
    // The attractor saves after every round: never over the policies of the recorded run.
    let policy_dir = tempfile::tempdir().map_err(ReplayError::Policies)?;
    if let Some(from) = &opts.policies {
        fluentpick_attractor::store::copy_policy_files(from, policy_dir.path())
            .map_err(ReplayError::Policies)?;
    }
    configs.attractor.policy_dir = policy_dir.path().to_path_buf();
    let lcm = Lcm::new("memq://")?;
    let mut sys = System::wire(&[kind], &configs, &lcm, Timing::Stepped)?;
    let mut nodes = sys.nodes();
    let node: &mut dyn Node = &mut *nodes.remove(0);
    let ports = node.ports();
    let out_sub = lcm.subscribe_with_capacity(&any_of(&ports.outputs), 1 << 20)?;
    let is_input = |c: &str| ports.inputs.iter().any(|i| i == c);
    let is_output = |c: &str| ports.outputs.iter().any(|o| o == c);
    let recorded: Vec<Event> = window
        .iter()
        .filter(|e| is_output(&e.channel))
        .map(|e| (*e).clone())
        .collect();
    let inputs: Vec<&Event> = window
        .iter()
        .copied()
        .filter(|e| is_input(&e.channel))
        .collect();
    let mut replayed = Vec::new();
    if let (Some(first), Some(last)) = (window.first(), window.last()) {
        let start = opts.from_us.unwrap_or(first.time_us).div_euclid(TICK_US) * TICK_US;
        let end = opts.to_us.unwrap_or(last.time_us);
        // A message of tick t is seen in t if its publisher stepped before this node, else in
        // the next tick.
        // A live log's times are receive times, a little after the step that published: the
        // tick is the millisecond they fall in.
        let seen_at = |e: &Event| {
            let before = publishers.get(&e.channel).is_some_and(|&r| r < rank);
            let tick = e.time_us.div_euclid(TICK_US) * TICK_US;
            if before { tick } else { tick + TICK_US }
        };
        let mut pending: Vec<(i64, &Event)> = inputs.iter().map(|e| (seen_at(e), *e)).collect();
        // Stable: messages seen in the same tick keep their log order.
        pending.sort_by_key(|&(t, _)| t);
        let mut next = 0;
        let mut now = start;
        while now <= end {
            while next < pending.len() && pending[next].0 <= now {
                let e = pending[next].1;
                lcm.publish_raw(&e.channel, &e.data)?;
                next += 1;
            }
            if !fluentpick_node::lockstep::due(now, TICK_US, node.period_us()) {
                now += TICK_US;
                continue;
            }
            node.step(now)
                .map_err(|error| fluentpick_node::StepFailure {
                    node: node.name().to_string(),
                    now_us: now,
                    error,
                })?;
            let before = replayed.len();
            while let Some(m) = out_sub.try_recv() {
                replayed.push(Event {
                    time_us: now,
                    channel: m.channel.to_string(),
                    data: m.data.to_vec(),
                });
            }
            observe(now, policy_dir.path(), &replayed[before..])?;
            now += TICK_US;
        }
    }
    Ok(NodeReplay {
        node: kind,
        outputs: ports.outputs,
        recorded,
        replayed,
    })
}

/// The channel pattern matching exactly these names.
fn any_of(names: &[String]) -> String {
    let alts: Vec<String> = names
        .iter()
        .map(|n| fluentpick_lcm::literal_channel(n))
        .collect();
    if alts.is_empty() {
        // Matches no channel name (names are never empty).
        "(?:)".into()
    } else {
        alts.join("|")
    }
}

/// The log with each replayed node's recorded outputs replaced by what it published now (the
/// blessed expectation). An event goes where its tick and its publisher's place in the
/// lockstep order put it; events of one publisher in one tick keep their order.
pub fn blessed(events: &[Event], replays: &[NodeReplay], publishers: &Publishers) -> Vec<Event> {
    let replaced: Vec<&String> = replays.iter().flat_map(|r| &r.outputs).collect();
    let rank = |channel: &str| {
        publishers
            .get(channel)
            .copied()
            .unwrap_or(NodeKind::ALL.len())
    };
    let mut keyed: Vec<((i64, usize, usize), &Event)> = events
        .iter()
        .enumerate()
        .filter(|(_, e)| !replaced.contains(&&e.channel))
        .map(|(i, e)| ((e.time_us, rank(&e.channel), i), e))
        .collect();
    let mut order = events.len();
    for r in replays {
        for e in &r.replayed {
            keyed.push(((e.time_us, rank(&e.channel), order), e));
            order += 1;
        }
    }
    keyed.sort_by_key(|(k, _)| *k);
    keyed.into_iter().map(|(_, e)| e.clone()).collect()
}
