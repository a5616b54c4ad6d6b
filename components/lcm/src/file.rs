//! The `file://` provider: mode `r` plays a log into subscribers, modes `w`/`a` write every
//! published message as an event.

use crate::LcmError;
use crate::clock::now_utime;
use crate::dispatch::{Dispatcher, WhenFull};
use crate::log::{LogReader, LogWriter};
use crate::url::{FileMode, FileParams};
use std::fs::File;
use std::io::BufWriter;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// Plays a log file. Playback starts with the first receive call on any subscription (as the
/// reference provider reads only inside `lcm_handle`), so every subscription made before sees
/// every event; a full queue makes playback wait rather than drop.
#[derive(Debug)]
pub(crate) struct Player {
    stop: Arc<AtomicBool>,
    thread: Arc<Mutex<Option<JoinHandle<()>>>>,
}

impl Player {
    pub fn new(p: &FileParams, dispatcher: Arc<Dispatcher>) -> Result<Self, LcmError> {
        let reader = LogReader::open(&p.path)
            .map_err(|e| LcmError::io(format!("opening log {}", p.path.display()), e))?;
        let stop = Arc::new(AtomicBool::new(false));
        let thread = Arc::new(Mutex::new(None));
        let speed = p.speed;
        let path = p.path.display().to_string();
        let (stop2, thread2) = (stop.clone(), thread.clone());
        let weak = Arc::downgrade(&dispatcher);
        dispatcher.set_start_hook(Box::new(move || {
            let Some(d) = weak.upgrade() else { return };
            let spawned = std::thread::Builder::new()
                .name("lcm-file-play".into())
                .spawn(move || play(reader, d, speed, stop2, path));
            match spawned {
                Ok(h) => *thread2.lock().unwrap_or_else(|e| e.into_inner()) = Some(h),
                Err(e) => tracing::error!("cannot start log playback thread: {e}"),
            }
        }));
        Ok(Player { stop, thread })
    }

    pub fn shutdown(&self) {
        self.stop.store(true, Ordering::Release);
        let handle = self.thread.lock().unwrap_or_else(|e| e.into_inner()).take();
        if let Some(h) = handle {
            // The dispatcher is closed right after this; a blocked push wakes then. Do not join
            // here (it may be waiting on that close), the thread ends by itself.
            drop(h);
        }
    }
}

fn play(
    mut reader: LogReader<File>,
    d: Arc<Dispatcher>,
    speed: f64,
    stop: Arc<AtomicBool>,
    path: String,
) {
    let start = Instant::now();
    let mut first_ts: Option<i64> = None;
    loop {
        if stop.load(Ordering::Acquire) {
            break;
        }
        let ev = match reader.next_record() {
            Ok(Some(crate::log::LogRecord::Event(ev))) => ev,
            Ok(Some(crate::log::LogRecord::Damage(dmg))) => {
                tracing::warn!(log = %path, "{dmg}");
                continue;
            }
            Ok(None) => break,
            Err(e) => {
                tracing::error!(log = %path, "reading log: {e}");
                break;
            }
        };
        if speed > 0.0 {
            let t0 = *first_ts.get_or_insert(ev.timestamp);
            let due = Duration::from_secs_f64((ev.timestamp - t0).max(0) as f64 / 1e6 / speed);
            while let Some(wait) = due.checked_sub(start.elapsed()) {
                if wait.is_zero() || stop.load(Ordering::Acquire) {
                    break;
                }
                std::thread::sleep(wait.min(Duration::from_millis(100)));
            }
        }
        d.dispatch(&ev.channel, ev.data, ev.timestamp, None, WhenFull::Block);
    }
    d.close();
}

/// Writes published messages to a log.
#[derive(Debug)]
pub(crate) struct Recorder {
    writer: Mutex<LogWriter<BufWriter<File>>>,
}

impl Recorder {
    pub fn new(p: &FileParams) -> Result<Self, LcmError> {
        let w = match p.mode {
            FileMode::Append => LogWriter::append(&p.path),
            _ => LogWriter::create(&p.path),
        }
        .map_err(|e| LcmError::io(format!("opening log {} for writing", p.path.display()), e))?;
        Ok(Recorder {
            writer: Mutex::new(w),
        })
    }

    pub fn write(&self, channel: &str, data: &[u8]) -> Result<(), LcmError> {
        let mut w = self.writer.lock().unwrap_or_else(|e| e.into_inner());
        w.write(now_utime(), channel, data)
            .map(|_| ())
            .map_err(|e| LcmError::io("writing log event", e))
    }

    pub fn flush(&self) -> Result<(), LcmError> {
        self.writer
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .flush()
            .map_err(|e| LcmError::io("flushing log", e))
    }
}
