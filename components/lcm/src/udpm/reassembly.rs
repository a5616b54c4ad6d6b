//! Fragment reassembly: a pure core (no sockets, no clocks), keyed by (sender, seqno).
//!
//! Memory is bounded by what has actually arrived, never by what a header claims: fragments are
//! stored as received and only copied into one buffer once the message is complete. The store
//! holds at most `max_buffers` partial messages and `max_total_bytes` of fragment data; beyond
//! that the least recently updated partial messages are evicted (as lcm-proj/lcm does with
//! 16 MiB / 1000 buffers). The one message being added to may exceed the byte cap alone (up to
//! `max_message_size`) so that large legitimate messages still arrive, but then it is the only one
//! held.

use super::wire::{self, FragmentHeader};
use std::collections::{BTreeMap, HashMap, HashSet, VecDeque};
use std::hash::Hash;

/// Bounds of the reassembly store.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Limits {
    pub max_total_bytes: usize,
    pub max_buffers: usize,
    pub max_message_size: usize,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            max_total_bytes: 16 << 20,
            max_buffers: 1000,
            max_message_size: wire::MAX_MESSAGE_SIZE,
        }
    }
}

/// Bookkeeping cost charged per stored fragment and per partial message, on top of the bytes.
const FRAGMENT_OVERHEAD: usize = 64;
const BUFFER_OVERHEAD: usize = 256;
/// Keys of recently completed messages remembered, so a late duplicate fragment of a message
/// already delivered does not deliver it again (or start a stale partial).
const RECENT: usize = 256;

/// Why a fragment (or the partial message it belonged to) was dropped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reject {
    /// `msg_size` above the LCM maximum (2^28).
    TooLarge,
    /// `fragments_in_msg` is 0, or `fragment_no >= fragments_in_msg`.
    BadFragmentNumber,
    /// Fragment 0 with a missing/overlong/non-UTF-8 channel or a non-zero offset.
    BadChannel,
    /// `offset + length` beyond `msg_size`, or more bytes than the message holds.
    BeyondMessage,
    /// Same fragment number seen before with another offset or length.
    Inconsistent,
    /// All fragments arrived but they do not tile the message exactly (overlaps or gaps).
    BadCoverage,
}

/// What one fragment did.
#[derive(Debug, PartialEq, Eq)]
pub enum Outcome {
    /// Stored; the message is not complete yet.
    Pending,
    /// An exact repeat of a fragment already held: ignored.
    Duplicate,
    /// The message is complete.
    Complete { channel: String, data: Vec<u8> },
    /// Dropped (nothing stored for it; with [`Reject::BadCoverage`] the partial message is gone too).
    Rejected(Reject),
}

#[derive(Debug)]
struct Partial {
    msg_size: u32,
    fragments_in_msg: u16,
    channel: Option<String>,
    /// fragment_no -> (offset, bytes)
    fragments: HashMap<u16, (u32, Vec<u8>)>,
    data_bytes: usize,
    cost: usize,
    tick: u64,
}

/// Counters the store keeps about partial messages it gave up on.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ReassemblyCounters {
    /// Partial messages evicted to respect the limits.
    pub evicted: u64,
    /// Partial messages replaced by a new message with the same key but another size or count.
    pub superseded: u64,
}

/// Reassembles fragments from many senders at once. `S` identifies a sender (a socket address).
#[derive(Debug)]
pub struct Reassembler<S: Hash + Eq + Clone> {
    limits: Limits,
    partials: HashMap<(S, u32), Partial>,
    /// tick -> key, oldest first: the eviction order.
    lru: BTreeMap<u64, (S, u32)>,
    tick: u64,
    total_cost: usize,
    counters: ReassemblyCounters,
    recent: VecDeque<((S, u32), u32)>,
    recent_set: HashSet<((S, u32), u32)>,
}

impl<S: Hash + Eq + Clone> Reassembler<S> {
    pub fn new(limits: Limits) -> Self {
        Reassembler {
            limits,
            partials: HashMap::new(),
            lru: BTreeMap::new(),
            tick: 0,
            total_cost: 0,
            counters: ReassemblyCounters::default(),
            recent: VecDeque::with_capacity(RECENT),
            recent_set: HashSet::with_capacity(RECENT),
        }
    }

    /// Bytes currently charged to partial messages (data plus bookkeeping).
    pub fn memory_bytes(&self) -> usize {
        self.total_cost
    }

    /// Partial messages held.
    pub fn partial_count(&self) -> usize {
        self.partials.len()
    }

    pub fn counters(&self) -> ReassemblyCounters {
        self.counters
    }

    /// Accepts one fragment: `body` is the datagram after the 20-byte header.
    pub fn accept(&mut self, sender: &S, h: &FragmentHeader, body: &[u8]) -> Outcome {
        if h.msg_size as usize > self.limits.max_message_size {
            return Outcome::Rejected(Reject::TooLarge);
        }
        if h.fragments_in_msg == 0 || h.fragment_no >= h.fragments_in_msg {
            return Outcome::Rejected(Reject::BadFragmentNumber);
        }
        let (channel, data) = if h.fragment_no == 0 {
            match wire::split_channel(body) {
                Some((c, d)) if h.fragment_offset == 0 => (Some(c), d),
                _ => return Outcome::Rejected(Reject::BadChannel),
            }
        } else {
            (None, body)
        };
        let end = h.fragment_offset as u64 + data.len() as u64;
        if end > h.msg_size as u64 {
            return Outcome::Rejected(Reject::BeyondMessage);
        }

        let key = (sender.clone(), h.seqno);
        if self.recent_set.contains(&(key.clone(), h.msg_size)) {
            return Outcome::Duplicate;
        }
        // A key reused with another size or count: the old partial message is stale.
        if let Some(p) = self.partials.get(&key) {
            if p.msg_size != h.msg_size || p.fragments_in_msg != h.fragments_in_msg {
                self.remove(&key);
                self.counters.superseded += 1;
            }
        }
        if let Some(p) = self.partials.get(&key) {
            if let Some((off, bytes)) = p.fragments.get(&h.fragment_no) {
                return if *off == h.fragment_offset && bytes.as_slice() == data {
                    Outcome::Duplicate
                } else {
                    Outcome::Rejected(Reject::Inconsistent)
                };
            }
            if p.data_bytes + data.len() > p.msg_size as usize {
                return Outcome::Rejected(Reject::BeyondMessage);
            }
        }

        let is_new = !self.partials.contains_key(&key);
        let cost = data.len() + FRAGMENT_OVERHEAD + if is_new { BUFFER_OVERHEAD } else { 0 };
        self.make_room(&key, is_new, cost);

        self.tick += 1;
        let tick = self.tick;
        let p = self.partials.entry(key.clone()).or_insert_with(|| Partial {
            msg_size: h.msg_size,
            fragments_in_msg: h.fragments_in_msg,
            channel: None,
            fragments: HashMap::new(),
            data_bytes: 0,
            cost: 0,
            tick,
        });
        self.lru.remove(&p.tick);
        p.tick = tick;
        self.lru.insert(tick, key.clone());
        if let Some(c) = channel {
            p.channel = Some(c.to_string());
        }
        p.fragments
            .insert(h.fragment_no, (h.fragment_offset, data.to_vec()));
        p.data_bytes += data.len();
        p.cost += cost;
        self.total_cost += cost;

        if p.fragments.len() < p.fragments_in_msg as usize || p.channel.is_none() {
            return Outcome::Pending;
        }
        let p = self.remove(&key).expect("partial present");
        let msg_size = p.msg_size;
        match assemble(p) {
            Some((channel, data)) => {
                self.remember_completed(key, msg_size);
                Outcome::Complete { channel, data }
            }
            None => Outcome::Rejected(Reject::BadCoverage),
        }
    }

    fn remember_completed(&mut self, key: (S, u32), msg_size: u32) {
        if self.recent.len() == RECENT {
            if let Some(old) = self.recent.pop_front() {
                self.recent_set.remove(&old);
            }
        }
        self.recent.push_back((key.clone(), msg_size));
        self.recent_set.insert((key, msg_size));
    }

    /// Evicts least recently updated partial messages (never `keep`) until `cost` more fits.
    fn make_room(&mut self, keep: &(S, u32), is_new: bool, cost: usize) {
        loop {
            let too_many = is_new && self.partials.len() >= self.limits.max_buffers;
            let too_big = self.total_cost + cost > self.limits.max_total_bytes;
            if !too_many && !too_big {
                return;
            }
            let victim = self.lru.values().find(|k| *k != keep).cloned();
            match victim {
                Some(k) => {
                    self.remove(&k);
                    self.counters.evicted += 1;
                }
                // Only the message being added remains: let it grow (bounded by its msg_size).
                None => return,
            }
        }
    }

    fn remove(&mut self, key: &(S, u32)) -> Option<Partial> {
        let p = self.partials.remove(key)?;
        self.lru.remove(&p.tick);
        self.total_cost -= p.cost;
        Some(p)
    }
}

/// Copies the fragments into one buffer if they tile `0..msg_size` exactly.
fn assemble(p: Partial) -> Option<(String, Vec<u8>)> {
    let mut frags: Vec<(u32, Vec<u8>)> = p.fragments.into_values().collect();
    frags.sort_unstable_by_key(|(off, _)| *off);
    let mut data = Vec::with_capacity(p.msg_size as usize);
    for (off, bytes) in frags {
        if off as usize != data.len() {
            return None;
        }
        data.extend_from_slice(&bytes);
    }
    if data.len() != p.msg_size as usize {
        return None;
    }
    Some((p.channel?, data))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::udpm::wire::{Datagram, encode_fragments, parse};

    fn feed(r: &mut Reassembler<u32>, sender: u32, dgram: &[u8]) -> Outcome {
        match parse(dgram).unwrap() {
            Datagram::Fragment { header, body } => r.accept(&sender, &header, body),
            Datagram::Short { .. } => panic!("short"),
        }
    }

    #[test]
    fn reassembles_two_senders_interleaved() {
        let mut r = Reassembler::new(Limits::default());
        let a: Vec<u8> = (0..5000u32).map(|i| i as u8).collect();
        let b: Vec<u8> = (0..4000u32).map(|i| (i * 7) as u8).collect();
        let fa = encode_fragments(3, "A", &a, 1000).unwrap();
        let fb = encode_fragments(3, "B", &b, 700).unwrap();
        let mut done = vec![];
        for i in 0..fa.len().max(fb.len()) {
            for (s, f) in [(1, fa.get(i)), (2, fb.get(i))] {
                if let Some(f) = f {
                    if let Outcome::Complete { channel, data } = feed(&mut r, s, f) {
                        done.push((channel, data));
                    }
                }
            }
        }
        done.sort();
        assert!(done == vec![("A".to_string(), a), ("B".to_string(), b)]);
        assert_eq!(r.memory_bytes(), 0);
        assert_eq!(r.partial_count(), 0);
    }

    #[test]
    fn rejects_lies() {
        let mut r = Reassembler::new(Limits::default());
        let h = |msg_size, off, no, n| FragmentHeader {
            seqno: 1,
            msg_size,
            fragment_offset: off,
            fragment_no: no,
            fragments_in_msg: n,
        };
        assert_eq!(
            r.accept(&0, &h((1 << 28) + 1, 0, 1, 2), b"x"),
            Outcome::Rejected(Reject::TooLarge)
        );
        assert_eq!(
            r.accept(&0, &h(10, 0, 2, 2), b"x"),
            Outcome::Rejected(Reject::BadFragmentNumber)
        );
        assert_eq!(
            r.accept(&0, &h(10, 0, 0, 0), b"x"),
            Outcome::Rejected(Reject::BadFragmentNumber)
        );
        assert_eq!(
            r.accept(&0, &h(10, 9, 1, 2), b"xy"),
            Outcome::Rejected(Reject::BeyondMessage)
        );
        assert_eq!(
            r.accept(&0, &h(10, u32::MAX, 1, 2), b"xy"),
            Outcome::Rejected(Reject::BeyondMessage)
        );
        assert_eq!(
            r.accept(&0, &h(10, 0, 0, 2), b"nonul"),
            Outcome::Rejected(Reject::BadChannel)
        );
        assert_eq!(
            r.accept(&0, &h(10, 3, 0, 2), b"c\0x"),
            Outcome::Rejected(Reject::BadChannel)
        );
        let long = [vec![b'a'; 64], vec![0]].concat();
        assert_eq!(
            r.accept(&0, &h(10, 0, 0, 2), &long),
            Outcome::Rejected(Reject::BadChannel)
        );
        assert_eq!(r.memory_bytes(), 0);
        // same fragment number, other bytes
        assert_eq!(r.accept(&0, &h(10, 5, 1, 2), b"abcde"), Outcome::Pending);
        assert_eq!(r.accept(&0, &h(10, 5, 1, 2), b"abcde"), Outcome::Duplicate);
        assert_eq!(
            r.accept(&0, &h(10, 4, 1, 2), b"abcde"),
            Outcome::Rejected(Reject::Inconsistent)
        );
        // fragments that overlap instead of tiling
        assert_eq!(
            r.accept(&0, &h(10, 0, 0, 2), b"c\0abcd"),
            Outcome::Rejected(Reject::BadCoverage)
        );
        assert_eq!(r.partial_count(), 0);
        // reused seqno with another size supersedes the stale partial
        assert_eq!(r.accept(&0, &h(10, 5, 1, 2), b"abcde"), Outcome::Pending);
        assert_eq!(
            r.accept(&0, &h(20, 10, 1, 2), b"0123456789"),
            Outcome::Pending
        );
        assert_eq!(r.counters().superseded, 1);
        assert_eq!(r.partial_count(), 1);
    }

    #[test]
    fn evicts_oldest_beyond_buffer_count() {
        let limits = Limits {
            max_total_bytes: 1 << 20,
            max_buffers: 3,
            max_message_size: 1 << 28,
        };
        let mut r = Reassembler::new(limits);
        for seq in 0..5u32 {
            let h = FragmentHeader {
                seqno: seq,
                msg_size: 4,
                fragment_offset: 2,
                fragment_no: 1,
                fragments_in_msg: 2,
            };
            assert_eq!(r.accept(&9, &h, b"zz"), Outcome::Pending);
        }
        assert_eq!(r.partial_count(), 3);
        assert_eq!(r.counters().evicted, 2);
        // the newest survive: completing seq 4 works, seq 0 is gone
        let h0 = |seqno| FragmentHeader {
            seqno,
            msg_size: 4,
            fragment_offset: 0,
            fragment_no: 0,
            fragments_in_msg: 2,
        };
        assert_eq!(
            r.accept(&9, &h0(4), b"c\0ab"),
            Outcome::Complete {
                channel: "c".into(),
                data: b"abzz".to_vec()
            }
        );
        assert_eq!(r.accept(&9, &h0(0), b"c\0ab"), Outcome::Pending);
    }
}
