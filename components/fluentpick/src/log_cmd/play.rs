//! Playing a log onto the bus with its timing, never over itself.

use anyhow::{Context, bail};
use fluentpick_lcm::log::{LogReader, LogRecord};
use fluentpick_lcm::{Lcm, channel_regex};
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// A file bus that writes the log being played would truncate it before a byte is read.
pub(super) fn refuse_writing_over(lcm_url: &str, file: &Path) -> anyhow::Result<()> {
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
    use crate::log_cmd::record::{RecordCounts, record};
    use fluentpick_lcm::log::LogWriter;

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
}
