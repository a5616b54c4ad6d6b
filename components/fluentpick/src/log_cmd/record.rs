//! Recording the bus into a log, never over one that exists.

use anyhow::{Context, bail};
use fluentpick_lcm::Subscription;
use fluentpick_lcm::log::LogWriter;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// How often `log record` pushes buffered events to the file (as lcm-logger's default).
const FLUSH_INTERVAL: Duration = Duration::from_millis(100);

/// A new log in `dir` named by the UTC time `utime` falls in, `session-20261217T064500Z.lcm`
/// (`-2`, `-3`, ... when a session started in the same second); `dir` is made if missing.
pub(super) fn open_session_file(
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

/// The log `log record` writes: a new file, or with `append` the end of an existing one. An
/// existing file is never truncated: a session's log is the lab's data.
pub(super) fn open_record_file(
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

#[cfg(test)]
mod tests {
    use super::*;
    use fluentpick_lcm::log::LogReader;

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
