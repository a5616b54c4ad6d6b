//! The LCM event-log format (lcm-proj/lcm `eventlog.c`), big-endian:
//! `u32 0xEDA1DA01, i64 event_number, i64 timestamp, u32 channel_len, u32 data_len, channel, data`.
//!
//! [`LogReader`] survives damage: when the bytes at the expected place are not a plausible event
//! it scans for the next sync word that starts one, reports what it skipped ([`Damage`]), and
//! goes on. An event is taken as is when it ends at the end of the file or where another sync
//! word starts, unless the event there is not the next in number and one inside it is (a length
//! corrupted by exactly the size of the events after it); when it ends elsewhere, its lengths
//! are trusted only if no plausible event starts inside it (so a corrupted length cannot
//! swallow the intact events after it).

use std::fs::File;
use std::io::{self, BufReader, BufWriter, Read, Seek, SeekFrom, Write};
use std::path::Path;

/// The word every event starts with.
pub const SYNC: u32 = 0xEDA1_DA01;
/// Bytes before the channel name.
pub const HEADER_LEN: u64 = 28;
/// Channel names must be shorter than this (as the reference reader checks).
pub const MAX_CHANNEL_LEN: usize = 999;

/// One logged message.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LogEvent {
    pub event_number: i64,
    /// Microseconds since the Unix epoch.
    pub timestamp: i64,
    pub channel: String,
    pub data: Vec<u8>,
}

/// A stretch of a log that held no readable event.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Damage {
    /// File offset where the unreadable bytes start.
    pub offset: u64,
    /// How many bytes were skipped.
    pub skipped: u64,
}

impl std::fmt::Display for Damage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "damaged log: skipped {} bytes at offset {}",
            self.skipped, self.offset
        )
    }
}

/// What [`LogReader::next_record`] found next.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum LogRecord {
    Event(LogEvent),
    Damage(Damage),
}

#[derive(Debug, Clone, Copy)]
struct Header {
    event_number: i64,
    timestamp: i64,
    channel_len: u32,
    data_len: u32,
}

impl Header {
    fn total_len(&self) -> u64 {
        HEADER_LEN + self.channel_len as u64 + self.data_len as u64
    }
}

/// Reads events from a log, resynchronising after damage.
#[derive(Debug)]
pub struct LogReader<R: Read + Seek> {
    inner: BufReader<R>,
    /// Where `inner` is positioned.
    cur: u64,
    /// Where the next record starts.
    pos: u64,
    len: u64,
    damage: Vec<Damage>,
}

impl LogReader<File> {
    /// Opens a log file.
    pub fn open(path: impl AsRef<Path>) -> io::Result<Self> {
        Self::new(File::open(path)?)
    }
}

impl<R: Read + Seek> LogReader<R> {
    /// Reads from the start of `inner`; its length is taken now (a growing file is read up to
    /// the length it had).
    pub fn new(mut inner: R) -> io::Result<Self> {
        let len = inner.seek(SeekFrom::End(0))?;
        inner.seek(SeekFrom::Start(0))?;
        Ok(LogReader {
            inner: BufReader::with_capacity(1 << 16, inner),
            cur: 0,
            pos: 0,
            len,
            damage: vec![],
        })
    }

    /// Every damaged stretch met so far.
    pub fn damage(&self) -> &[Damage] {
        &self.damage
    }

    /// The next event, skipping (and recording in [`LogReader::damage`]) damaged stretches.
    pub fn next_event(&mut self) -> io::Result<Option<LogEvent>> {
        loop {
            match self.next_record()? {
                None => return Ok(None),
                Some(LogRecord::Event(e)) => return Ok(Some(e)),
                Some(LogRecord::Damage(_)) => {}
            }
        }
    }

    /// The next event or damaged stretch.
    pub fn next_record(&mut self) -> io::Result<Option<LogRecord>> {
        if self.pos >= self.len {
            return Ok(None);
        }
        let start = self.pos;
        if let Some(h) = self.header_at(start)? {
            let end = start + h.total_len();
            let confirmed = end == self.len || self.sync_at(end)?;
            let trusted = if confirmed {
                // A length corrupted by exactly the size of the events after it also ends on a
                // sync word (or at the end): trust it when the event there is the next one in
                // number, or when none inside it is.
                self.numbered_after_at(end, h.event_number)?
                    || !self.numbered_after_inside(start + 1, end, h.event_number)?
            } else {
                // Does a plausible event start inside this one? Then its lengths are corrupt.
                match self.next_plausible(start + 1)? {
                    Some(q) => q >= end,
                    None => true,
                }
            };
            if trusted {
                let ev = self.read_event(start, &h)?;
                self.pos = end;
                return Ok(Some(LogRecord::Event(ev)));
            }
        }
        let next = self.next_plausible(start + 1)?.unwrap_or(self.len);
        let d = Damage {
            offset: start,
            skipped: next - start,
        };
        self.damage.push(d);
        self.pos = next;
        Ok(Some(LogRecord::Damage(d)))
    }

    fn seek_to(&mut self, pos: u64) -> io::Result<()> {
        if pos != self.cur {
            self.inner.seek_relative(pos as i64 - self.cur as i64)?;
            self.cur = pos;
        }
        Ok(())
    }

    fn read_at(&mut self, pos: u64, buf: &mut [u8]) -> io::Result<()> {
        self.seek_to(pos)?;
        self.inner.read_exact(buf)?;
        self.cur += buf.len() as u64;
        Ok(())
    }

    fn sync_at(&mut self, pos: u64) -> io::Result<bool> {
        if pos + 4 > self.len {
            return Ok(false);
        }
        let mut b = [0u8; 4];
        self.read_at(pos, &mut b)?;
        Ok(u32::from_be_bytes(b) == SYNC)
    }

    /// A header at `pos` with a sync word, a channel shorter than 1000 bytes, and an event that
    /// fits in the file.
    fn header_at(&mut self, pos: u64) -> io::Result<Option<Header>> {
        if pos + HEADER_LEN > self.len {
            return Ok(None);
        }
        let mut b = [0u8; HEADER_LEN as usize];
        self.read_at(pos, &mut b)?;
        if u32::from_be_bytes(b[0..4].try_into().unwrap()) != SYNC {
            return Ok(None);
        }
        let h = Header {
            event_number: i64::from_be_bytes(b[4..12].try_into().unwrap()),
            timestamp: i64::from_be_bytes(b[12..20].try_into().unwrap()),
            channel_len: u32::from_be_bytes(b[20..24].try_into().unwrap()),
            data_len: u32::from_be_bytes(b[24..28].try_into().unwrap()),
        };
        if h.channel_len as usize > MAX_CHANNEL_LEN || pos + h.total_len() > self.len {
            return Ok(None);
        }
        Ok(Some(h))
    }

    fn read_event(&mut self, pos: u64, h: &Header) -> io::Result<LogEvent> {
        let mut channel = vec![0u8; h.channel_len as usize];
        self.read_at(pos + HEADER_LEN, &mut channel)?;
        // bounded: header_at checked that the event fits in the file
        let mut data = vec![0u8; h.data_len as usize];
        self.read_at(pos + HEADER_LEN + h.channel_len as u64, &mut data)?;
        Ok(LogEvent {
            event_number: h.event_number,
            timestamp: h.timestamp,
            channel: String::from_utf8_lossy(&channel).into_owned(),
            data,
        })
    }

    /// Whether the event at `pos` is numbered right after `number`.
    fn numbered_after_at(&mut self, pos: u64, number: i64) -> io::Result<bool> {
        Ok(self
            .header_at(pos)?
            .is_some_and(|h| h.event_number == number.wrapping_add(1)))
    }

    /// Whether a plausible event numbered right after `number` starts in `from..end`.
    fn numbered_after_inside(&mut self, from: u64, end: u64, number: i64) -> io::Result<bool> {
        let mut at = from;
        while let Some(q) = self.next_plausible(at)?.filter(|&q| q < end) {
            if self.numbered_after_at(q, number)? {
                return Ok(true);
            }
            at = q + 1;
        }
        Ok(false)
    }

    /// The first offset at or after `from` where a plausible event header starts.
    fn next_plausible(&mut self, from: u64) -> io::Result<Option<u64>> {
        let mut at = from;
        while let Some(q) = self.find_sync(at)? {
            if self.header_at(q)?.is_some() {
                return Ok(Some(q));
            }
            at = q + 1;
        }
        Ok(None)
    }

    /// The first offset at or after `from` holding the sync word.
    fn find_sync(&mut self, from: u64) -> io::Result<Option<u64>> {
        let pat = SYNC.to_be_bytes();
        let mut chunk = vec![0u8; 1 << 16];
        let mut at = from;
        while at + 4 <= self.len {
            let n = ((self.len - at) as usize).min(chunk.len());
            self.read_at(at, &mut chunk[..n])?;
            if let Some(i) = chunk[..n].windows(4).position(|w| w == pat) {
                return Ok(Some(at + i as u64));
            }
            // keep 3 bytes of overlap so a word split across chunks is found
            at += (n as u64).saturating_sub(3).max(1);
        }
        Ok(None)
    }
}

impl<R: Read + Seek> Iterator for LogReader<R> {
    type Item = io::Result<LogEvent>;
    fn next(&mut self) -> Option<Self::Item> {
        self.next_event().transpose()
    }
}

/// Writes events, numbering them from 0 (or from where an appended log left off).
#[derive(Debug)]
pub struct LogWriter<W: Write> {
    inner: W,
    next_event_number: i64,
    bytes: u64,
}

impl LogWriter<BufWriter<File>> {
    /// Creates (truncates) a log file.
    pub fn create(path: impl AsRef<Path>) -> io::Result<Self> {
        Ok(LogWriter::new(BufWriter::with_capacity(
            1 << 20,
            File::create(path)?,
        )))
    }

    /// Opens a log for appending; numbering continues after its last readable event.
    pub fn append(path: impl AsRef<Path>) -> io::Result<Self> {
        let path = path.as_ref();
        let mut next = 0;
        if path.exists() {
            let mut r = LogReader::open(path)?;
            while let Some(e) = r.next_event()? {
                next = e.event_number + 1;
            }
        }
        let f = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(path)?;
        let mut w = LogWriter::new(BufWriter::with_capacity(1 << 20, f));
        w.next_event_number = next;
        Ok(w)
    }

    /// Flushes and asks the OS to put the data on disk.
    pub fn sync(&mut self) -> io::Result<()> {
        self.inner.flush()?;
        self.inner.get_ref().sync_all()
    }
}

impl<W: Write> LogWriter<W> {
    pub fn new(inner: W) -> Self {
        LogWriter {
            inner,
            next_event_number: 0,
            bytes: 0,
        }
    }

    /// Appends an event with the next event number; returns that number.
    pub fn write(&mut self, timestamp: i64, channel: &str, data: &[u8]) -> io::Result<i64> {
        let n = self.next_event_number;
        self.write_numbered(n, timestamp, channel, data)?;
        Ok(n)
    }

    /// Appends an event keeping its own number (copying or filtering logs); later
    /// [`LogWriter::write`] calls continue after it.
    pub fn write_event(&mut self, e: &LogEvent) -> io::Result<()> {
        self.write_numbered(e.event_number, e.timestamp, &e.channel, &e.data)
    }

    fn write_numbered(
        &mut self,
        number: i64,
        timestamp: i64,
        channel: &str,
        data: &[u8],
    ) -> io::Result<()> {
        if channel.len() > MAX_CHANNEL_LEN {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                format!(
                    "channel name of {} bytes: log channels must be under 1000 bytes",
                    channel.len()
                ),
            ));
        }
        let data_len = u32::try_from(data.len())
            .map_err(|_| io::Error::new(io::ErrorKind::InvalidInput, "event data over 4 GiB"))?;
        let mut h = [0u8; HEADER_LEN as usize];
        h[0..4].copy_from_slice(&SYNC.to_be_bytes());
        h[4..12].copy_from_slice(&number.to_be_bytes());
        h[12..20].copy_from_slice(&timestamp.to_be_bytes());
        h[20..24].copy_from_slice(&(channel.len() as u32).to_be_bytes());
        h[24..28].copy_from_slice(&data_len.to_be_bytes());
        self.inner.write_all(&h)?;
        self.inner.write_all(channel.as_bytes())?;
        self.inner.write_all(data)?;
        self.next_event_number = number + 1;
        self.bytes += HEADER_LEN + channel.len() as u64 + data.len() as u64;
        Ok(())
    }

    /// Events written so far continue from this number.
    pub fn next_event_number(&self) -> i64 {
        self.next_event_number
    }

    /// Bytes written by this writer.
    pub fn bytes_written(&self) -> u64 {
        self.bytes
    }

    pub fn flush(&mut self) -> io::Result<()> {
        self.inner.flush()
    }

    pub fn get_ref(&self) -> &W {
        &self.inner
    }

    pub fn into_inner(self) -> W {
        self.inner
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Cursor;

    fn ev(n: i64, ch: &str, data: &[u8]) -> LogEvent {
        LogEvent {
            event_number: n,
            timestamp: 1_000_000 + n,
            channel: ch.into(),
            data: data.to_vec(),
        }
    }

    fn write_all(events: &[LogEvent]) -> Vec<u8> {
        let mut w = LogWriter::new(Vec::new());
        for e in events {
            w.write_event(e).unwrap();
        }
        w.into_inner()
    }

    fn read_all(bytes: Vec<u8>) -> (Vec<LogEvent>, Vec<Damage>) {
        let mut r = LogReader::new(Cursor::new(bytes)).unwrap();
        let mut out = vec![];
        while let Some(e) = r.next_event().unwrap() {
            out.push(e);
        }
        (out, r.damage().to_vec())
    }

    #[test]
    fn byte_layout() {
        let bytes = write_all(&[ev(0, "AB", b"xyz")]);
        assert_eq!(
            bytes,
            [
                &[0xed, 0xa1, 0xda, 0x01][..],
                &0i64.to_be_bytes(),
                &1_000_000i64.to_be_bytes(),
                &2u32.to_be_bytes(),
                &3u32.to_be_bytes(),
                b"AB",
                b"xyz"
            ]
            .concat()
        );
    }

    #[test]
    fn round_trip_and_numbering() {
        let mut w = LogWriter::new(Vec::new());
        assert_eq!(w.write(5, "A", b"1").unwrap(), 0);
        assert_eq!(w.write(6, "B", b"").unwrap(), 1);
        let (events, damage) = read_all(w.into_inner());
        assert_eq!(events.len(), 2);
        assert_eq!(
            events[1],
            LogEvent {
                event_number: 1,
                timestamp: 6,
                channel: "B".into(),
                data: vec![]
            }
        );
        assert!(damage.is_empty());
    }

    #[test]
    fn truncated_tail_is_reported() {
        let events = vec![ev(0, "A", &[1; 100]), ev(1, "B", &[2; 100])];
        let mut bytes = write_all(&events);
        bytes.truncate(bytes.len() - 10);
        let (got, damage) = read_all(bytes);
        assert_eq!(got, events[..1]);
        assert_eq!(
            damage,
            vec![Damage {
                offset: 129,
                skipped: 129 - 10
            }]
        );
    }

    #[test]
    fn corrupt_length_does_not_swallow_later_events() {
        let events: Vec<_> = (0..4).map(|i| ev(i, "C", &[i as u8; 50])).collect();
        let mut bytes = write_all(&events);
        // event 1's data_len (offset 79 + 24) claims far more than it has
        let at = 79 + 24;
        bytes[at..at + 4].copy_from_slice(&120u32.to_be_bytes());
        let (got, damage) = read_all(bytes);
        assert_eq!(
            got,
            vec![events[0].clone(), events[2].clone(), events[3].clone()]
        );
        assert_eq!(
            damage,
            vec![Damage {
                offset: 79,
                skipped: 79
            }]
        );
    }

    #[test]
    fn damaged_sync_word_keeps_the_neighbours() {
        let events: Vec<_> = (0..3).map(|i| ev(i, "C", &[7; 50])).collect();
        let mut bytes = write_all(&events);
        bytes[79] ^= 0x10;
        let (got, damage) = read_all(bytes);
        assert_eq!(got, vec![events[0].clone(), events[2].clone()]);
        assert_eq!(
            damage,
            vec![Damage {
                offset: 79,
                skipped: 79
            }]
        );
    }

    #[test]
    fn a_length_grown_by_exactly_the_next_event_does_not_swallow_it() {
        // Event 2 is 128 bytes long; one flipped bit makes event 1's data 128 bytes longer, so
        // it ends right where event 3 starts, on a sync word.
        let events = vec![
            ev(0, "C", &[1; 10]),
            ev(1, "C", &[2; 10]),
            ev(2, "C", &[3; 99]),
            ev(3, "C", &[4; 10]),
        ];
        let mut bytes = write_all(&events);
        let event_1 = 39;
        assert_eq!(
            u32::from_be_bytes(bytes[event_1..event_1 + 4].try_into().unwrap()),
            SYNC
        );
        bytes[event_1 + 27] ^= 0x80;
        let (got, damage) = read_all(bytes);
        assert_eq!(
            got,
            vec![events[0].clone(), events[2].clone(), events[3].clone()]
        );
        assert_eq!(damage.len(), 1);
        // Events numbered with gaps (a log cut by channel) are still taken as they are.
        let gaps: Vec<_> = [0, 5, 9].iter().map(|&i| ev(i, "C", &[7; 20])).collect();
        assert_eq!(read_all(write_all(&gaps)).0, gaps);
    }

    #[test]
    fn overlong_channel_is_rejected() {
        let mut w = LogWriter::new(Vec::new());
        assert!(w.write(0, &"x".repeat(1000), b"").is_err());
        assert!(w.write(0, &"x".repeat(999), b"").is_ok());
    }
}
