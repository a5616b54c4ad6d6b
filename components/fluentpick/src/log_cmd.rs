//! `fluentpick log dump|record|play`: read, record and replay LCM event logs.

use anyhow::{Context, bail};
use fluentpick_lcm::log::{LogEvent, LogReader, LogRecord, LogWriter};
use fluentpick_lcm::{Lcm, Subscription, channel_regex};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// `log play --speed` bounds: slower than a thousandth, a log's minutes become months.
const MIN_SPEED: f64 = 1e-3;
const MAX_SPEED: f64 = 1e3;
/// `log play --max-gap` bound, s (a day).
const MAX_GAP_S: f64 = 86_400.0;

/// Queue between the receive thread and the file writer of `log record`: deep enough that a
/// slow disk moment loses nothing.
const RECORD_QUEUE: usize = 100_000;
/// How often `log record` pushes buffered events to the file (as lcm-logger's default).
const FLUSH_INTERVAL: Duration = Duration::from_millis(100);

#[derive(Debug, clap::Subcommand)]
pub enum LogCommand {
    /// Print every event of a log; with --json one object per line.
    Dump {
        file: PathBuf,
        /// `{"event": N, "timestamp": T, "channel": "NAME", "type": "package.type_t", "message": {...}}`
        #[arg(long)]
        json: bool,
    },
    /// For every round and execution in a log: the hand's speed when the fingers took hold of
    /// the object and its slowest speed while they closed (was the pick made on the move?).
    Picks {
        file: PathBuf,
        /// One JSON object per episode, then one with the executions' summary.
        #[arg(long)]
        json: bool,
    },
    /// Record bus traffic into a log until SIGINT or SIGTERM, then flush and close it.
    Record {
        /// LCM URL; default `LCM_DEFAULT_URL` or udpm://239.255.76.67:7667?ttl=0.
        #[arg(long, default_value = "")]
        lcm_url: String,
        /// Channels to record (a regex matching whole channel names).
        #[arg(long, default_value = ".*")]
        channel: String,
        /// Add to FILE if it exists (numbering continues) instead of refusing to overwrite it.
        #[arg(long, conflicts_with = "session_dir")]
        append: bool,
        /// Instead of FILE: a new file in DIR for this session, `session-<UTC time>.lcm`.
        #[arg(long, value_name = "DIR", conflicts_with = "file")]
        session_dir: Option<PathBuf>,
        #[arg(required_unless_present = "session_dir")]
        file: Option<PathBuf>,
    },
    /// Convert a log to MCAP for Foxglove: every event as JSON with its type's JSON Schema,
    /// plus the derived 3D scene (frames, gripper, objects, goal, attractor, paths, fields).
    Mcap(crate::foxglove_cmd::McapArgs),
    /// Replay a log onto the bus with its original timing (scaled by --speed).
    Play {
        #[arg(long, default_value = "")]
        lcm_url: String,
        /// Playback speed factor, from 0.001 to 1000; 0 plays as fast as possible.
        #[arg(long, default_value_t = 1.0)]
        speed: f64,
        /// The longest pause played, in log seconds: a longer gap (an idle stretch, or a
        /// damaged timestamp) is cut to it, with a warning.
        #[arg(long, default_value_t = 10.0)]
        max_gap: f64,
        /// Channels to replay (a regex matching whole channel names).
        #[arg(long, default_value = ".*")]
        channel: String,
        file: PathBuf,
    },
}

pub fn run(cmd: LogCommand) -> anyhow::Result<()> {
    match cmd {
        LogCommand::Dump { file, json } => {
            let stdout = std::io::stdout();
            let mut out = std::io::BufWriter::new(stdout.lock());
            match dump(&file, json, &mut out).and_then(|s| Ok((s, out.flush()?))) {
                Ok((summary, ())) => {
                    eprintln!("{summary}");
                    Ok(())
                }
                // `fluentpick log dump x | head` is fine
                Err(e) if is_broken_pipe(&e) => Ok(()),
                Err(e) => Err(e),
            }
        }
        LogCommand::Mcap(args) => crate::foxglove_cmd::run_mcap(args),
        LogCommand::Picks { file, json } => {
            let mut out = std::io::stdout().lock();
            match picks(&file, json, &mut out) {
                Err(e) if is_broken_pipe(&e) => Ok(()),
                r => r,
            }
        }
        LogCommand::Record {
            lcm_url,
            channel,
            append,
            session_dir,
            file,
        } => {
            let stop = crate::signals::stop_on_signals()?;
            let lcm = Lcm::new(&lcm_url).with_context(|| format!("opening bus `{lcm_url}`"))?;
            let sub = lcm.subscribe_with_capacity(&channel, RECORD_QUEUE)?;
            let (file, mut w) = match (file, session_dir) {
                (Some(file), _) => {
                    let w = open_record_file(&file, append)?;
                    (file, w)
                }
                (None, Some(dir)) => open_session_file(&dir, fluentpick_lcm::now_utime())?,
                (None, None) => unreachable!("clap requires FILE or --session-dir"),
            };
            eprintln!(
                "recording channels `{channel}` from {} to {} (receive buffer {} bytes); \
                 SIGINT or SIGTERM stops",
                if lcm_url.is_empty() {
                    "the default URL"
                } else {
                    &lcm_url
                },
                file.display(),
                lcm.stats().recv_buf_bytes
            );
            let counts = record(&sub, &mut w, &stop)?;
            w.sync()
                .with_context(|| format!("closing {}", file.display()))?;
            let s = lcm.stats();
            eprintln!(
                "recorded {} events ({} bytes) to {}; dropped: {} queue full, {} kernel buffer, \
                 {} incomplete, {} bad fragments, {} bad datagrams",
                counts.events,
                counts.bytes,
                file.display(),
                s.dropped_queue_full,
                s.dropped_kernel,
                s.dropped_incomplete,
                s.dropped_bad_fragment,
                s.dropped_bad_datagram
            );
            Ok(())
        }
        LogCommand::Play {
            lcm_url,
            speed,
            max_gap,
            channel,
            file,
        } => {
            if !(speed == 0.0 || (MIN_SPEED..=MAX_SPEED).contains(&speed)) {
                bail!(
                    "--speed must be 0 (as fast as possible) or from {MIN_SPEED} to {MAX_SPEED}, got {speed}"
                );
            }
            if !(max_gap.is_finite() && (0.0..=MAX_GAP_S).contains(&max_gap)) {
                bail!("--max-gap must be from 0 to {MAX_GAP_S} s, got {max_gap}");
            }
            refuse_writing_over(&lcm_url, &file)?;
            let stop = crate::signals::stop_on_signals()?;
            let lcm = Lcm::new(&lcm_url).with_context(|| format!("opening bus `{lcm_url}`"))?;
            let pace = Pace {
                speed,
                max_gap_us: (max_gap * 1e6) as i64,
            };
            let n = play(&lcm, &file, pace, &channel, &stop)?;
            eprintln!("played {n} events from {}", file.display());
            Ok(())
        }
    }
}

fn is_broken_pipe(e: &anyhow::Error) -> bool {
    e.chain().any(|c| {
        c.downcast_ref::<std::io::Error>()
            .is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
    })
}

/// Prints every event of `file` to `out`; returns a one-line summary (events, damage).
pub fn dump(file: &Path, json: bool, out: &mut impl Write) -> anyhow::Result<String> {
    let mut r = LogReader::open(file).with_context(|| format!("opening {}", file.display()))?;
    let mut events = 0u64;
    while let Some(rec) = r
        .next_record()
        .with_context(|| format!("reading {}", file.display()))?
    {
        match rec {
            LogRecord::Event(e) => {
                events += 1;
                if json {
                    writeln!(out, "{}", event_json(&e))?;
                } else {
                    writeln!(out, "{}", event_line(&e))?;
                }
            }
            LogRecord::Damage(d) => tracing::warn!(log = %file.display(), "{d}"),
        }
    }
    let skipped: u64 = r.damage().iter().map(|d| d.skipped).sum();
    Ok(if r.damage().is_empty() {
        format!("{events} events")
    } else {
        format!(
            "{events} events; {} damaged stretches ({skipped} bytes) skipped",
            r.damage().len()
        )
    })
}

/// Prints the pick analysis of `file` (see `fluentpick_demo::picks`): one row per episode in
/// the order they ended, then the executions' summary. With `json`, one object per line, each
/// tagged `"type": "episode"` or `"type": "summary"`.
pub fn picks(file: &Path, json: bool, out: &mut impl Write) -> anyhow::Result<()> {
    use fluentpick_demo::picks::{STILL_SPEED, picks_in_log};
    use fluentpick_msgs::fluentpick::Episode;
    let read = picks_in_log(file, Default::default())?;
    let a = &read.analysis;
    let kind = |k: i8| match k {
        Episode::KIND_DEMONSTRATION => "demonstration".to_string(),
        Episode::KIND_CORRECTION_ROUND => "round".to_string(),
        Episode::KIND_EXECUTION => "execution (hands-off)".to_string(),
        other => format!("kind {other}"),
    };
    let s = a.executions();
    if json {
        for e in a.episodes() {
            let mut v = serde_json::to_value(e)?;
            v["type"] = "episode".into();
            writeln!(out, "{v}")?;
        }
        let mut v = serde_json::to_value(s)?;
        v["type"] = "summary".into();
        v["whole_log"] = read.whole().into();
        v["damaged_bytes"] = read.damaged_bytes.into();
        v["undecodable"] = read.undecodable.into();
        writeln!(out, "{v}")?;
    } else {
        writeln!(
            out,
            "| round | kind                   | closing at [s] | grasp at [s] | speed at grasp [m/s] | slowest while closing [m/s] | on the move |"
        )?;
        writeln!(
            out,
            "|------:|:-----------------------|---------------:|-------------:|---------------------:|----------------------------:|:-----------:|"
        )?;
        for e in a.episodes() {
            match e.grasp {
                Some(g) => writeln!(
                    out,
                    "| {:>5} | {:<22} | {:>14.2} | {:>12.2} | {:>20.3} | {:>27.3} | {:^11} |",
                    e.round,
                    kind(e.kind),
                    g.closing_start_s,
                    g.grasp_s,
                    g.speed_at_grasp,
                    g.min_speed_while_closing,
                    if g.on_the_move() { "yes" } else { "no" }
                )?,
                None => writeln!(
                    out,
                    "| {:>5} | {:<22} | {:>14} | {:>12} | {:>20} | {:>27} | {:^11} |",
                    e.round,
                    kind(e.kind),
                    e.closing
                        .map_or(String::new(), |c| format!("{:.2}", c.closing_s)),
                    "no grasp",
                    "",
                    "",
                    ""
                )?,
            }
        }
        writeln!(
            out,
            "hands-off executions after the last corrected round: {} of {} grasped, {} on the \
             move (never slower than {STILL_SPEED} m/s while the fingers closed); {}",
            s.grasped,
            s.executions,
            s.on_the_move,
            s.mean_speed_text()
        )?;
        if let Some(t) = s.missed.text() {
            writeln!(out, "of those that did not grasp, {t}")?;
        }
    }
    if let Some(loss) = read.loss_text() {
        if !json {
            writeln!(out, "incomplete: {loss}")?;
        }
        eprintln!("warning: {}: {loss}", file.display());
    }
    Ok(())
}

fn fingerprint_of(data: &[u8]) -> Option<u64> {
    data.get(..8)
        .map(|b| u64::from_be_bytes(b.try_into().expect("8 bytes")))
}

/// `event timestamp channel size type`, one line.
fn event_line(e: &LogEvent) -> String {
    let ty = match fingerprint_of(&e.data) {
        Some(fp) => match fluentpick_msgs::registry::type_by_fingerprint(fp) {
            Some(t) => t.name.to_string(),
            None => format!("unknown fingerprint {fp:016x}"),
        },
        None => "no fingerprint".to_string(),
    };
    format!(
        "{:>8} {} {:<24} {:>9} bytes  {ty}",
        e.event_number,
        e.timestamp,
        printable(&e.channel),
        e.data.len()
    )
}

/// A channel name as it can go to a terminal: control characters (escape sequences, bells,
/// carriage returns from a hostile or damaged log) written as `\u{..}` escapes.
fn printable(name: &str) -> std::borrow::Cow<'_, str> {
    if name.chars().any(char::is_control) {
        name.chars()
            .map(|c| {
                if c.is_control() {
                    c.escape_unicode().to_string()
                } else {
                    c.to_string()
                }
            })
            .collect::<String>()
            .into()
    } else {
        name.into()
    }
}

/// One JSON object, keys in the documented order.
pub fn event_json(e: &LogEvent) -> String {
    let channel = serde_json::Value::String(e.channel.clone());
    let head = format!(
        "{{\"event\": {}, \"timestamp\": {}, \"channel\": {channel}",
        e.event_number, e.timestamp
    );
    let Some(fp) = fingerprint_of(&e.data) else {
        return format!("{head}, \"type\": null, \"fingerprint\": null}}");
    };
    match fluentpick_msgs::registry::type_by_fingerprint(fp) {
        None => format!("{head}, \"type\": null, \"fingerprint\": \"{fp:016x}\"}}"),
        Some(t) => {
            let name = serde_json::Value::String(t.name.to_string());
            match (t.decode_json)(&e.data) {
                Ok(msg) => format!("{head}, \"type\": {name}, \"message\": {msg}}}"),
                Err(err) => {
                    let err = serde_json::Value::String(err.to_string());
                    format!("{head}, \"type\": {name}, \"message\": null, \"error\": {err}}}")
                }
            }
        }
    }
}

/// The log `log record` writes: a new file, or with `append` the end of an existing one. An
/// existing file is never truncated: a session's log is the lab's data.
/// A new log in `dir` named by the UTC time `utime` falls in, `session-20261217T064500Z.lcm`
/// (`-2`, `-3`, ... when a session started in the same second); `dir` is made if missing.
fn open_session_file(
    dir: &Path,
    utime: i64,
) -> anyhow::Result<(PathBuf, LogWriter<std::io::BufWriter<std::fs::File>>)> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let stamp = utc_stamp(utime);
    for n in 1..1000 {
        let name = match n {
            1 => format!("session-{stamp}.lcm"),
            n => format!("session-{stamp}-{n}.lcm"),
        };
        let path = dir.join(name);
        if !path.exists() {
            let w = open_record_file(&path, false)?;
            return Ok((path, w));
        }
    }
    bail!("{}: 999 sessions started in {stamp}", dir.display())
}

/// `YYYYMMDDTHHMMSSZ` of a Unix time in µs (the civil calendar from days since 1970, as in
/// H. Hinnant's `civil_from_days`; no date crate is needed for one file name).
fn utc_stamp(utime: i64) -> String {
    let secs = utime.div_euclid(1_000_000);
    let (days, rem) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!(
        "{year:04}{month:02}{day:02}T{:02}{:02}{:02}Z",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    )
}

fn open_record_file(
    file: &Path,
    append: bool,
) -> anyhow::Result<LogWriter<std::io::BufWriter<std::fs::File>>> {
    if append {
        return LogWriter::append(file)
            .with_context(|| format!("opening {} to append", file.display()));
    }
    let f = std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(file)
        .map_err(|e| {
            if e.kind() == std::io::ErrorKind::AlreadyExists {
                anyhow::anyhow!(
                    "{} exists: give a new name, or --append to add to it",
                    file.display()
                )
            } else {
                anyhow::Error::new(e).context(format!("creating {}", file.display()))
            }
        })?;
    Ok(LogWriter::new(std::io::BufWriter::with_capacity(
        1 << 20,
        f,
    )))
}

/// What `log record` wrote.
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq)]
pub struct RecordCounts {
    pub events: u64,
    pub bytes: u64,
}

/// Writes every message of `sub` to `w` until `stop` is set, then drains what is queued.
pub fn record<W: Write>(
    sub: &Subscription,
    w: &mut LogWriter<W>,
    stop: &AtomicBool,
) -> anyhow::Result<RecordCounts> {
    let mut counts = RecordCounts::default();
    let mut last_flush = Instant::now();
    let mut write =
        |m: fluentpick_lcm::ReceivedMessage, w: &mut LogWriter<W>| -> anyhow::Result<()> {
            w.write(m.recv_utime, &m.channel, &m.data)
                .context("writing event")?;
            counts.events += 1;
            counts.bytes += m.data.len() as u64;
            Ok(())
        };
    while !stop.load(Ordering::Acquire) {
        match sub.recv_timeout(Duration::from_millis(50)) {
            Some(m) => write(m, w)?,
            None if sub.is_closed() => break,
            None => {}
        }
        if last_flush.elapsed() >= FLUSH_INTERVAL {
            w.flush().context("flushing log")?;
            last_flush = Instant::now();
        }
    }
    while let Some(m) = sub.try_recv() {
        write(m, w)?;
    }
    w.flush().context("flushing log")?;
    Ok(counts)
}

/// A file bus that writes the log being played would truncate it before a byte is read.
fn refuse_writing_over(lcm_url: &str, file: &Path) -> anyhow::Result<()> {
    use fluentpick_lcm::{FileMode, Url};
    let url = if lcm_url.is_empty() {
        std::env::var("LCM_DEFAULT_URL").unwrap_or_default()
    } else {
        lcm_url.to_string()
    };
    let Ok(Url::File(p)) = Url::parse(&url) else {
        return Ok(());
    };
    if p.mode == FileMode::Read {
        return Ok(());
    }
    let same = match (std::fs::canonicalize(&p.path), std::fs::canonicalize(file)) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    };
    if same {
        bail!(
            "--lcm-url {url} would write over {}, the log being played: give another file",
            file.display()
        );
    }
    Ok(())
}

/// How `log play` keeps time: log spacing divided by `speed` (0: no waiting), no pause longer
/// than `max_gap_us` of log time.
#[derive(Debug, Clone, Copy)]
pub struct Pace {
    pub speed: f64,
    pub max_gap_us: i64,
}

/// Publishes the events of `file` whose channel matches, keeping their spacing as `pace` says.
/// A timestamp that goes back plays at once; a gap longer than the pace allows is cut to it,
/// with a warning. Returns how many were published.
pub fn play(
    lcm: &Lcm,
    file: &Path,
    pace: Pace,
    channel: &str,
    stop: &AtomicBool,
) -> anyhow::Result<u64> {
    let re = channel_regex(channel)?;
    let mut r = LogReader::open(file).with_context(|| format!("opening {}", file.display()))?;
    // Log time played so far (gaps cut), and the previous event's timestamp.
    let start = Instant::now();
    let mut played_us: i64 = 0;
    let mut previous: Option<i64> = None;
    let mut n = 0;
    while let Some(rec) = r
        .next_record()
        .with_context(|| format!("reading {}", file.display()))?
    {
        if stop.load(Ordering::Acquire) {
            break;
        }
        let e = match rec {
            LogRecord::Event(e) => e,
            LogRecord::Damage(d) => {
                tracing::warn!(log = %file.display(), "{d}");
                continue;
            }
        };
        if !re.is_match(&e.channel) {
            continue;
        }
        let gap = previous.map_or(0, |t| e.timestamp.saturating_sub(t).max(0));
        previous = Some(e.timestamp);
        if gap > pace.max_gap_us {
            tracing::warn!(
                log = %file.display(),
                event = e.event_number,
                gap_s = gap as f64 / 1e6,
                "log time jumps: playing on after {} s",
                pace.max_gap_us as f64 / 1e6
            );
        }
        played_us = played_us.saturating_add(gap.min(pace.max_gap_us));
        if pace.speed > 0.0 {
            let due = Duration::try_from_secs_f64(played_us as f64 / 1e6 / pace.speed)
                .unwrap_or(Duration::MAX);
            while let Some(wait) = due.checked_sub(start.elapsed()).filter(|w| !w.is_zero()) {
                if stop.load(Ordering::Acquire) {
                    return Ok(n);
                }
                std::thread::sleep(wait.min(Duration::from_millis(100)));
            }
        }
        lcm.publish_raw(&e.channel, &e.data)
            .with_context(|| format!("publishing event {} on {}", e.event_number, e.channel))?;
        n += 1;
    }
    Ok(n)
}

#[cfg(test)]
mod tests {
    use super::*;
    use fluentpick_lcm::Message;

    fn sample_log(dir: &Path) -> PathBuf {
        let path = dir.join("a.lcm");
        let mut w = LogWriter::create(&path).unwrap();
        let info = fluentpick_msgs::registry::all_types()[0];
        let teleop = fluentpick_msgs::fluentpick::Teleop::default();
        w.write(10, "TELEOP", &teleop.encode().unwrap()).unwrap();
        w.write(20, "RAW", &0xdead_beef_0000_0001u64.to_be_bytes())
            .unwrap();
        w.write(30, "SHORT", b"abc").unwrap();
        w.write(40, "BAD", &info.fingerprint.to_be_bytes()).unwrap();
        w.sync().unwrap();
        path
    }

    #[test]
    fn dump_json_lines() {
        let dir = tempfile::tempdir().unwrap();
        let path = sample_log(dir.path());
        let mut out = Vec::new();
        let summary = dump(&path, true, &mut out).unwrap();
        assert_eq!(summary, "4 events");
        let text = String::from_utf8(out).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 4);
        assert!(lines[0].starts_with(
            "{\"event\": 0, \"timestamp\": 10, \"channel\": \"TELEOP\", \"type\": \"fluentpick.teleop_t\", \"message\": {"
        ), "{}", lines[0]);
        let v: serde_json::Value = serde_json::from_str(lines[0]).unwrap();
        assert_eq!(v["message"]["utime"], 0);
        assert_eq!(
            lines[1],
            "{\"event\": 1, \"timestamp\": 20, \"channel\": \"RAW\", \"type\": null, \"fingerprint\": \"deadbeef00000001\"}"
        );
        assert_eq!(
            lines[2],
            "{\"event\": 2, \"timestamp\": 30, \"channel\": \"SHORT\", \"type\": null, \"fingerprint\": null}"
        );
        let bad: serde_json::Value = serde_json::from_str(lines[3]).unwrap();
        assert!(
            bad["type"].is_string() && bad["message"].is_null() && bad["error"].is_string(),
            "{bad}"
        );
    }

    #[test]
    fn picks_tells_each_episode_and_sums_up_the_executions() {
        use fluentpick_msgs::fluentpick::{Episode, FrankaState, GripperState};
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("p.lcm");
        let mut w = LogWriter::create(&path).unwrap();
        // Round 1 corrected, stopping while the fingers close; round 2 hands-off, on the move;
        // round 3 hands-off, the fingers never hold.
        for (round, kind, stops, holds) in [
            (1, Episode::KIND_CORRECTION_ROUND, true, true),
            (2, Episode::KIND_EXECUTION, false, true),
            (3, Episode::KIND_EXECUTION, false, false),
        ] {
            let t0 = round as i64 * 1_000_000;
            for i in 0..50i64 {
                let t = t0 + i * 10_000;
                let speed = if stops && i == 15 { 0.0 } else { 0.1 };
                let robot = FrankaState {
                    utime: t,
                    linear_velocity: [speed, 0.0, 0.0],
                    ..Default::default()
                };
                let hand = GripperState {
                    utime: t,
                    moving: (10..20).contains(&i),
                    is_grasped: holds && i >= 20,
                    motion_start_utime: if i >= 10 { t0 + 100_000 } else { 0 },
                    ..Default::default()
                };
                w.write(t, "FRANKA_STATE", &robot.encode().unwrap())
                    .unwrap();
                w.write(t, "FRANKA_GRIPPER_STATE", &hand.encode().unwrap())
                    .unwrap();
            }
            let e = Episode {
                round,
                kind,
                start_utime: t0,
                end_utime: t0 + 500_000,
                ..Default::default()
            };
            w.write(t0 + 500_000, "EPISODE", &e.encode().unwrap())
                .unwrap();
            let open = GripperState {
                utime: t0 + 600_000,
                ..Default::default()
            };
            w.write(
                t0 + 600_000,
                "FRANKA_GRIPPER_STATE",
                &open.encode().unwrap(),
            )
            .unwrap();
        }
        w.sync().unwrap();
        let mut out = Vec::new();
        picks(&path, false, &mut out).unwrap();
        let text = String::from_utf8(out).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 6, "{text}");
        fn cells(l: &str) -> Vec<&str> {
            l.split('|').map(str::trim).collect()
        }
        // Every row has the header's seven cells.
        for l in &lines[..5] {
            assert_eq!(cells(l).len(), 9, "{l}");
        }
        assert_eq!(
            cells(lines[2]),
            ["", "1", "round", "0.10", "0.20", "0.100", "0.000", "no", ""]
        );
        assert_eq!(
            cells(lines[3]),
            [
                "",
                "2",
                "execution (hands-off)",
                "0.10",
                "0.20",
                "0.100",
                "0.100",
                "yes",
                ""
            ]
        );
        assert_eq!(
            cells(lines[4]),
            [
                "",
                "3",
                "execution (hands-off)",
                "",
                "no grasp",
                "",
                "",
                "",
                ""
            ]
        );
        assert!(
            lines[5].starts_with(
                "hands-off executions after the last corrected round: 1 of 2 grasped, 1 on the move"
            ),
            "{text}"
        );
        let mut out = Vec::new();
        picks(&path, true, &mut out).unwrap();
        let text = String::from_utf8(out).unwrap();
        let v: Vec<serde_json::Value> = text
            .lines()
            .map(|l| serde_json::from_str(l).unwrap())
            .collect();
        assert_eq!(v.len(), 4);
        assert_eq!(v[0]["type"], "episode");
        assert_eq!(v[0]["round"], 1);
        assert_eq!(v[1]["min_speed_while_closing"], 0.1);
        assert!(v[2].get("grasp_s").is_none(), "{}", v[2]);
        assert_eq!(v[3]["type"], "summary");
        assert_eq!(v[3]["executions"], 2);
        assert_eq!(v[3]["on_the_move"], 1);
    }

    #[test]
    fn dump_reports_damage_and_keeps_going() {
        let dir = tempfile::tempdir().unwrap();
        let path = sample_log(dir.path());
        let mut bytes = std::fs::read(&path).unwrap();
        bytes.truncate(bytes.len() - 2);
        std::fs::write(&path, bytes).unwrap();
        let mut out = Vec::new();
        let summary = dump(&path, false, &mut out).unwrap();
        assert!(
            summary.starts_with("3 events; 1 damaged stretches"),
            "{summary}"
        );
        assert_eq!(String::from_utf8(out).unwrap().lines().count(), 3);
    }

    #[test]
    fn record_then_play_round_trip_over_memq() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("rec.lcm");
        let bus = Lcm::new("memq://").unwrap();
        let sub = bus.subscribe_with_capacity("K.*", 1000).unwrap();
        for i in 0..100u8 {
            bus.publish_raw(if i % 2 == 0 { "KEEP" } else { "SKIP" }, &[i; 3])
                .unwrap();
            bus.publish_raw("KEEP2", &[i]).unwrap();
        }
        let stop = AtomicBool::new(true); // already asked to stop: drains the queue and returns
        let mut w = LogWriter::create(&path).unwrap();
        let counts = record(&sub, &mut w, &stop).unwrap();
        drop(w);
        assert_eq!(
            counts,
            RecordCounts {
                events: 150,
                bytes: 50 * 3 + 100
            }
        );

        let target = Lcm::new("memq://").unwrap();
        let got = target.subscribe_with_capacity(".*", 1000).unwrap();
        let fast = Pace {
            speed: 0.0,
            max_gap_us: 10_000_000,
        };
        let n = play(&target, &path, fast, "KEEP", &AtomicBool::new(false)).unwrap();
        assert_eq!(n, 50);
        let first = got.try_recv().unwrap();
        assert_eq!((&*first.channel, &*first.data), ("KEEP", &[0u8; 3][..]));
        assert_eq!(got.len(), 49);
    }

    /// A timestamp damaged to 2^62 in the middle of a log: played at once, not waited for
    /// (the wait was 146,000 years), and the events after it keep their spacing.
    #[test]
    fn play_cuts_a_corrupt_timestamp_gap_to_the_maximum_pause() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("jump.lcm");
        let mut w = LogWriter::create(&path).unwrap();
        w.write(1_000_000, "A", b"1").unwrap();
        w.write(1_i64 << 62, "A", b"2").unwrap();
        w.write((1_i64 << 62) + 20_000, "A", b"3").unwrap();
        w.write(5, "A", b"4").unwrap(); // and one back in time
        w.sync().unwrap();
        let bus = Lcm::new("memq://").unwrap();
        let got = bus.subscribe(".*").unwrap();
        let pace = Pace {
            speed: 1.0,
            max_gap_us: 50_000,
        };
        let t0 = Instant::now();
        let n = play(&bus, &path, pace, ".*", &AtomicBool::new(false)).unwrap();
        let took = t0.elapsed();
        assert_eq!(n, 4);
        assert_eq!(got.len(), 4);
        // 50 ms for the cut gap, 20 ms after it, nothing for the step back.
        assert!(
            took >= Duration::from_millis(65) && took < Duration::from_secs(2),
            "{took:?}"
        );
    }

    #[test]
    fn a_channel_name_with_control_bytes_prints_escaped() {
        assert_eq!(printable("FRANKA_STATE"), "FRANKA_STATE");
        let hostile = "X\u{1b}[2J\rY\u{7}";
        let shown = printable(hostile);
        assert!(!shown.chars().any(char::is_control), "{shown:?}");
        assert_eq!(shown, "X\\u{1b}[2J\\u{d}Y\\u{7}");
    }

    #[test]
    fn record_refuses_an_existing_log_unless_appending() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("session.lcm");
        let mut w = LogWriter::create(&path).unwrap();
        w.write(1, "A", b"kept").unwrap();
        w.sync().unwrap();
        drop(w);
        let len = std::fs::metadata(&path).unwrap().len();
        let err = open_record_file(&path, false).unwrap_err().to_string();
        assert!(err.contains("exists") && err.contains("--append"), "{err}");
        assert_eq!(std::fs::metadata(&path).unwrap().len(), len, "untouched");
        let mut w = open_record_file(&path, true).unwrap();
        w.write(2, "A", b"added").unwrap();
        w.sync().unwrap();
        let mut r = LogReader::open(&path).unwrap();
        let numbers: Vec<i64> = std::iter::from_fn(|| r.next_event().unwrap())
            .map(|e| e.event_number)
            .collect();
        assert_eq!(numbers, [0, 1]);
        let fresh = dir.path().join("new.lcm");
        assert!(open_record_file(&fresh, false).is_ok());
    }

    #[test]
    fn play_refuses_a_file_bus_that_writes_over_the_log_it_plays() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("p.lcm");
        LogWriter::create(&path).unwrap().sync().unwrap();
        for mode in ["w", "a"] {
            let url = format!("file://{}?mode={mode}", path.display());
            let err = refuse_writing_over(&url, &path).unwrap_err().to_string();
            assert!(err.contains("write over"), "{err}");
        }
        let other = format!("file://{}?mode=w", dir.path().join("q.lcm").display());
        assert!(refuse_writing_over(&other, &path).is_ok());
        let read = format!("file://{}?mode=r", path.display());
        assert!(refuse_writing_over(&read, &path).is_ok());
        assert!(refuse_writing_over("memq://", &path).is_ok());
    }

    #[test]
    fn utc_stamps_match_the_calendar() {
        assert_eq!(utc_stamp(0), "19700101T000000Z");
        // 2026-12-17 06:45:00 UTC and the leap day of 2024
        assert_eq!(utc_stamp(1_797_489_900_000_000), "20261217T064500Z");
        assert_eq!(utc_stamp(1_709_164_799_000_000), "20240228T235959Z");
        assert_eq!(utc_stamp(1_709_164_800_000_000), "20240229T000000Z");
        assert_eq!(utc_stamp(-1), "19691231T235959Z");
    }

    #[test]
    fn session_files_are_new_each_time_in_the_same_second() {
        let dir = tempfile::tempdir().unwrap();
        let logs = dir.path().join("logs");
        let t = 1_797_489_900_000_000;
        let (a, wa) = open_session_file(&logs, t).unwrap();
        let (b, wb) = open_session_file(&logs, t + 500_000).unwrap();
        drop((wa, wb));
        assert_eq!(a, logs.join("session-20261217T064500Z.lcm"));
        assert_eq!(b, logs.join("session-20261217T064500Z-2.lcm"));
    }
}
