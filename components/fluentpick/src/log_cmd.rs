//! `fluentpick log dump|picks|record|mcap|play`: read, record and replay LCM event logs. The
//! command line is here; reading (`read`), recording (`record`) and playing (`play`) each have
//! their module.

mod play;
mod read;
mod record;

use anyhow::{Context, bail};
use fluentpick_lcm::Lcm;
use play::{Pace, play, refuse_writing_over};
use read::{dump, picks};
use record::{open_record_file, open_session_file, record};
use std::io::Write;
use std::path::PathBuf;

/// `log play --speed` bounds: slower than a thousandth, a log's minutes become months.
const MIN_SPEED: f64 = 1e-3;
const MAX_SPEED: f64 = 1e3;
/// `log play --max-gap` bound, s (a day).
const MAX_GAP_S: f64 = 86_400.0;

/// Queue between the receive thread and the file writer of `log record`: deep enough that a
/// slow disk moment loses nothing.
const RECORD_QUEUE: usize = 100_000;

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
