//! Subscriber queues and delivery: every provider hands complete messages to a [`Dispatcher`],
//! which puts them into the bounded queue of each subscription whose regex matches. The channel
//! name and payload are shared between those queues, not copied per subscriber.

use crate::faults::{Fate, FaultDice, Faults};
use crate::ratelimit::RateLimit;
use crate::{DecodeError, Message};
use regex_lite::Regex;
use std::any::Any;
use std::collections::{HashMap, VecDeque};
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Condvar, Mutex, OnceLock, RwLock};
use std::time::{Duration, Instant};

/// The bytes of one message, shared by every subscription it went to (a clone is one
/// reference-count increment). When several subscriptions got it, the first typed one to decode
/// it leaves the value here for the others: a 1 kHz state stream read by four nodes is decoded
/// once, not four times.
#[derive(Clone)]
pub struct Payload(Arc<PayloadInner>);

struct PayloadInner {
    bytes: Vec<u8>,
    /// How many queues the message went to: with one, keeping the decoded value only costs.
    shared_by: usize,
    decoded: OnceLock<Box<dyn Any + Send + Sync>>,
}

impl Payload {
    fn new(bytes: Vec<u8>, shared_by: usize) -> Self {
        Payload(Arc::new(PayloadInner {
            bytes,
            shared_by,
            decoded: OnceLock::new(),
        }))
    }

    /// Whether two payloads are one buffer (not merely equal bytes).
    pub fn ptr_eq(a: &Payload, b: &Payload) -> bool {
        Arc::ptr_eq(&a.0, &b.0)
    }

    /// Decodes the bytes as `M`, or clones what another subscription decoded them into.
    pub fn decode<M: Message>(&self) -> Result<M, DecodeError> {
        let inner = &*self.0;
        if let Some(v) = inner.decoded.get().and_then(|b| b.downcast_ref::<M>()) {
            return Ok(v.clone());
        }
        let v = M::decode(&inner.bytes)?;
        if inner.shared_by > 1 {
            // A subscriber of another type may have been first: then this one decodes each time.
            let _ = inner.decoded.set(Box::new(v.clone()));
        }
        Ok(v)
    }
}

impl std::ops::Deref for Payload {
    type Target = [u8];
    fn deref(&self) -> &[u8] {
        &self.0.bytes
    }
}

impl AsRef<[u8]> for Payload {
    fn as_ref(&self) -> &[u8] {
        &self.0.bytes
    }
}

impl From<Vec<u8>> for Payload {
    fn from(bytes: Vec<u8>) -> Self {
        Payload::new(bytes, 1)
    }
}

impl From<&[u8]> for Payload {
    fn from(bytes: &[u8]) -> Self {
        Payload::new(bytes.to_vec(), 1)
    }
}

impl PartialEq for Payload {
    fn eq(&self, other: &Self) -> bool {
        self.0.bytes == other.0.bytes
    }
}

impl Eq for Payload {}

impl std::fmt::Debug for Payload {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_tuple("Payload").field(&self.0.bytes).finish()
    }
}

/// One message as a subscriber receives it. Every subscriber of a message shares its channel
/// name and payload (a clone is two reference-count increments).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ReceivedMessage {
    pub channel: Arc<str>,
    pub data: Payload,
    /// Wall-clock receive time, microseconds since the Unix epoch (file playback: the event's
    /// timestamp), as LCM's `recv_utime`.
    pub recv_utime: i64,
    /// The UDP source of the datagram (udpm; each bus instance sends from its own socket), so
    /// a receiver can tell two publishers apart. `None` in-process (memq) and from a file.
    pub sender: Option<std::net::SocketAddrV4>,
}

/// What a provider does when a subscriber's queue is full.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum WhenFull {
    /// Network and in-process traffic: drop, count, warn (rate-limited).
    Drop,
    /// File playback: wait for room, nothing is lost.
    Block,
}

/// Counters of one bus instance. See [`crate::Lcm::stats`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct BusStats {
    /// Complete messages the provider received (before subscriber matching).
    pub received: u64,
    /// Copies put into subscriber queues.
    pub delivered: u64,
    /// Copies dropped because a subscriber's queue was full.
    pub dropped_queue_full: u64,
    /// Datagrams that were not LCM: too short, bad magic, bad channel name.
    pub dropped_bad_datagram: u64,
    /// Fragments that lied (sizes, offsets, counts, numbers, inconsistent repeats).
    pub dropped_bad_fragment: u64,
    /// Partial messages given up: evicted by the memory bounds or superseded by a reused seqno.
    pub dropped_incomplete: u64,
    /// Datagrams the kernel dropped because the socket buffer was full (Linux `SO_RXQ_OVFL`).
    pub dropped_kernel: u64,
    /// The kernel receive buffer the udpm socket got, in bytes (0 for other providers).
    pub recv_buf_bytes: u64,
    /// Copies dropped, duplicated or held back by injected faults (the URL's `fault_*`).
    pub injected_faults: u64,
}

#[derive(Debug, Default)]
pub(crate) struct StatsCounters {
    pub received: AtomicU64,
    pub delivered: AtomicU64,
    pub dropped_queue_full: AtomicU64,
    pub dropped_bad_datagram: AtomicU64,
    pub dropped_bad_fragment: AtomicU64,
    pub dropped_incomplete: AtomicU64,
    pub dropped_kernel: AtomicU64,
    pub recv_buf_bytes: AtomicU64,
    pub injected_faults: AtomicU64,
}

impl StatsCounters {
    pub fn snapshot(&self) -> BusStats {
        let g = |a: &AtomicU64| a.load(Ordering::Relaxed);
        BusStats {
            received: g(&self.received),
            delivered: g(&self.delivered),
            dropped_queue_full: g(&self.dropped_queue_full),
            dropped_bad_datagram: g(&self.dropped_bad_datagram),
            dropped_bad_fragment: g(&self.dropped_bad_fragment),
            dropped_incomplete: g(&self.dropped_incomplete),
            dropped_kernel: g(&self.dropped_kernel),
            recv_buf_bytes: g(&self.recv_buf_bytes),
            injected_faults: g(&self.injected_faults),
        }
    }
}

pub(crate) fn bump(a: &AtomicU64, n: u64) {
    a.fetch_add(n, Ordering::Relaxed);
}

#[derive(Debug)]
struct QueueState {
    items: VecDeque<ReceivedMessage>,
    /// A copy an injected fault holds back: delivered after the next one.
    held: Option<ReceivedMessage>,
    /// The subscription was dropped: stop delivering.
    unsubscribed: bool,
    /// Threads waiting in `pop` (for a message) and in a blocking `push` (for room): a notify
    /// costs a system call, so it is made only when someone waits.
    pop_waiters: usize,
    push_waiters: usize,
}

/// The bounded queue behind one subscription.
#[derive(Debug)]
pub(crate) struct SubQueue {
    state: Mutex<QueueState>,
    not_empty: Condvar,
    not_full: Condvar,
    capacity: usize,
    /// Messages queued, readable without the lock: an empty poll takes no lock.
    queued: AtomicUsize,
    dropped: AtomicU64,
    warn: RateLimit,
    pattern: String,
    /// Injected faults apply to this subscriber's copies.
    faulted: bool,
}

impl SubQueue {
    pub fn dropped(&self) -> u64 {
        self.dropped.load(Ordering::Relaxed)
    }

    /// Messages queued, without taking the lock.
    pub fn queued(&self) -> usize {
        self.queued.load(Ordering::Acquire)
    }
}

#[derive(Debug)]
struct Entry {
    id: u64,
    regex: Regex,
    queue: Arc<SubQueue>,
}

type StartHook = Box<dyn FnOnce() + Send>;

/// Subscriber registry and delivery, shared by the bus handle, its provider and subscriptions.
/// Channel names remembered by the match cache before it starts over (a flood of distinct names
/// cannot grow it without bound).
const MATCH_CACHE_MAX: usize = 1024;

/// Where messages on one channel name go, with the name shared by all of them.
#[derive(Clone)]
struct Route {
    channel: Arc<str>,
    queues: Arc<[Arc<SubQueue>]>,
}

pub(crate) struct Dispatcher {
    entries: RwLock<Vec<Entry>>,
    /// Which queues each channel name goes to: regex matching once per channel, not per message.
    /// Cleared whenever a subscription comes or goes (and when it grows past `MATCH_CACHE_MAX`).
    matches: Mutex<HashMap<String, Route, foldhash::fast::RandomState>>,
    next_id: AtomicU64,
    pub stats: StatsCounters,
    /// The provider has stopped (bus dropped, or file playback finished).
    closed: AtomicBool,
    /// Runs once, on the first receive call of any subscription (file playback starts then,
    /// as lcm-proj/lcm's file provider reads events only from `lcm_handle`).
    start_hook: Mutex<Option<StartHook>>,
    has_start_hook: AtomicBool,
    /// Injected faults, when the URL asked for them (`has_faults`: without a lock).
    faults: Mutex<Option<FaultDice>>,
    has_faults: AtomicBool,
    /// Copies a delay fault holds, and when each is due; a thread delivers them.
    delayed: Arc<DelayLine>,
}

/// Delayed copies: (due, queue, message), delivered by the thread `set_faults` starts.
#[derive(Default)]
struct DelayLine {
    held: Mutex<Vec<(Instant, Arc<SubQueue>, ReceivedMessage)>>,
    wake: Condvar,
}

impl std::fmt::Debug for Dispatcher {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Dispatcher")
            .field(
                "subscriptions",
                &self.entries.read().map(|e| e.len()).unwrap_or(0),
            )
            .field("closed", &self.closed.load(Ordering::Relaxed))
            .finish()
    }
}

/// The delay faults' thread: delivers each held copy when it is due; ends with the bus.
fn deliver_delayed(line: &DelayLine, dispatcher: &std::sync::Weak<Dispatcher>) {
    let mut held = line.held.lock().unwrap_or_else(|e| e.into_inner());
    loop {
        let Some(d) = dispatcher.upgrade() else {
            return;
        };
        if d.is_closed() {
            return;
        }
        let now = Instant::now();
        let (due, later): (Vec<_>, Vec<_>) = held.drain(..).partition(|(t, _, _)| *t <= now);
        *held = later;
        let next = held.iter().map(|(t, _, _)| *t).min();
        drop(held);
        for (_, q, m) in due {
            d.deliver_late(&q, m);
        }
        drop(d);
        held = line.held.lock().unwrap_or_else(|e| e.into_inner());
        // Wake at the next due copy, for a new one, or to notice the bus has gone.
        let wait = next.map_or(Duration::from_millis(100), |t| {
            t.saturating_duration_since(Instant::now())
                .min(Duration::from_millis(100))
        });
        held = line
            .wake
            .wait_timeout(held, wait)
            .unwrap_or_else(|e| e.into_inner())
            .0;
    }
}

impl Dispatcher {
    pub fn new() -> Arc<Self> {
        Arc::new(Dispatcher {
            entries: RwLock::new(Vec::new()),
            matches: Mutex::new(HashMap::default()),
            next_id: AtomicU64::new(1),
            stats: StatsCounters::default(),
            closed: AtomicBool::new(false),
            start_hook: Mutex::new(None),
            has_start_hook: AtomicBool::new(false),
            faults: Mutex::new(None),
            has_faults: AtomicBool::new(false),
            delayed: Arc::new(DelayLine::default()),
        })
    }

    pub fn set_faults(self: &Arc<Self>, faults: Faults) {
        *self.faults.lock().unwrap_or_else(|e| e.into_inner()) = Some(FaultDice::new(faults));
        self.has_faults.store(true, Ordering::Release);
        if faults.delay > 0.0 {
            let (line, me) = (self.delayed.clone(), Arc::downgrade(self));
            let spawned = std::thread::Builder::new()
                .name("lcm-fault-delay".into())
                .spawn(move || deliver_delayed(&line, &me));
            if let Err(e) = spawned {
                tracing::warn!("no thread for delay faults ({e}): delayed copies are dropped");
            }
        }
    }

    /// The fate of one copy: delivered unless faults were asked for.
    fn fate(&self) -> Fate {
        match self
            .faults
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .as_mut()
        {
            Some(d) => d.roll(),
            None => Fate::Deliver,
        }
    }

    pub fn set_start_hook(&self, hook: StartHook) {
        *self.start_hook.lock().unwrap_or_else(|e| e.into_inner()) = Some(hook);
        self.has_start_hook.store(true, Ordering::Release);
    }

    /// Every receive call passes here: a plain load, inlined, and the hook's run out of line.
    #[inline]
    fn run_start_hook(&self) {
        if self.has_start_hook.load(Ordering::Acquire) {
            self.take_and_run_start_hook();
        }
    }

    #[cold]
    fn take_and_run_start_hook(&self) {
        // The hook is set once.
        if self.has_start_hook.swap(false, Ordering::AcqRel) {
            let hook = self
                .start_hook
                .lock()
                .unwrap_or_else(|e| e.into_inner())
                .take();
            if let Some(h) = hook {
                h();
            }
        }
    }

    /// Registers a subscription; `regex` must already be anchored.
    pub fn add(
        &self,
        regex: Regex,
        pattern: &str,
        capacity: usize,
        faulted: bool,
    ) -> (u64, Arc<SubQueue>) {
        let queue = Arc::new(SubQueue {
            state: Mutex::new(QueueState {
                items: VecDeque::new(),
                held: None,
                unsubscribed: false,
                pop_waiters: 0,
                push_waiters: 0,
            }),
            not_empty: Condvar::new(),
            not_full: Condvar::new(),
            capacity: capacity.max(1),
            queued: AtomicUsize::new(0),
            dropped: AtomicU64::new(0),
            warn: RateLimit::new(Duration::from_secs(1)),
            pattern: pattern.to_string(),
            faulted,
        });
        let id = self.next_id.fetch_add(1, Ordering::Relaxed);
        let mut entries = self.entries.write().unwrap_or_else(|e| e.into_inner());
        entries.push(Entry {
            id,
            regex,
            queue: queue.clone(),
        });
        self.matches
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .clear();
        drop(entries);
        (id, queue)
    }

    pub fn remove(&self, id: u64) {
        let mut entries = self.entries.write().unwrap_or_else(|e| e.into_inner());
        if let Some(pos) = entries.iter().position(|e| e.id == id) {
            let e = entries.remove(pos);
            self.matches
                .lock()
                .unwrap_or_else(|e| e.into_inner())
                .clear();
            let mut st = e.queue.state.lock().unwrap_or_else(|e| e.into_inner());
            st.unsubscribed = true;
            e.queue.not_full.notify_all();
        }
    }

    /// Marks the provider finished and wakes every waiting receiver and blocked sender.
    pub fn close(&self) {
        self.closed.store(true, Ordering::Release);
        for e in self
            .entries
            .read()
            .unwrap_or_else(|e| e.into_inner())
            .iter()
        {
            let _guard = e.queue.state.lock().unwrap_or_else(|e| e.into_inner());
            e.queue.not_empty.notify_all();
            e.queue.not_full.notify_all();
        }
    }

    pub fn is_closed(&self) -> bool {
        self.closed.load(Ordering::Acquire)
    }

    fn deliver_late(&self, q: &SubQueue, m: ReceivedMessage) {
        self.push(q, m, WhenFull::Drop);
    }

    /// Delivers one complete message to every matching subscription.
    /// The queues `channel` goes to, from the cache or by matching every subscription.
    fn matching(&self, channel: &str) -> Route {
        // The registry's read lock is taken first, as `add` and `remove` take it before the
        // cache: the cache never outlives a change of the registry.
        let entries = self.entries.read().unwrap_or_else(|e| e.into_inner());
        let mut cache = self.matches.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(m) = cache.get(channel) {
            return m.clone();
        }
        let m = Route {
            channel: channel.into(),
            queues: entries
                .iter()
                .filter(|e| e.regex.is_match(channel))
                .map(|e| e.queue.clone())
                .collect(),
        };
        if cache.len() >= MATCH_CACHE_MAX {
            cache.clear();
        }
        cache.insert(channel.to_string(), m.clone());
        m
    }

    pub fn dispatch(
        &self,
        channel: &str,
        data: Vec<u8>,
        recv_utime: i64,
        sender: Option<std::net::SocketAddrV4>,
        when_full: WhenFull,
    ) {
        bump(&self.stats.received, 1);
        // Collect the queues and release the registry before pushing: a blocked (file playback)
        // push must not hold the lock that unsubscribing needs.
        let route = self.matching(channel);
        if route.queues.is_empty() {
            return;
        }
        let msg = ReceivedMessage {
            channel: route.channel,
            data: Payload::new(data, route.queues.len()),
            recv_utime,
            sender,
        };
        if !self.has_faults.load(Ordering::Acquire) {
            for q in route.queues.iter() {
                self.push(q, msg.clone(), when_full);
            }
            return;
        }
        for q in route.queues.iter() {
            if !q.faulted {
                self.push(q, msg.clone(), when_full);
                continue;
            }
            match self.fate() {
                Fate::Deliver => self.push(q, msg.clone(), when_full),
                Fate::Drop => bump(&self.stats.injected_faults, 1),
                Fate::Duplicate => {
                    bump(&self.stats.injected_faults, 1);
                    self.push(q, msg.clone(), when_full);
                    self.push(q, msg.clone(), when_full);
                }
                Fate::Delay => {
                    bump(&self.stats.injected_faults, 1);
                    let delay_ms = self
                        .faults
                        .lock()
                        .unwrap_or_else(|e| e.into_inner())
                        .as_ref()
                        .map_or(0.0, |d| d.delay_ms());
                    let due = Instant::now() + Duration::from_secs_f64(delay_ms / 1e3);
                    let mut held = self.delayed.held.lock().unwrap_or_else(|e| e.into_inner());
                    held.push((due, q.clone(), msg.clone()));
                    self.delayed.wake.notify_one();
                    continue;
                }
                Fate::HoldBack => {
                    bump(&self.stats.injected_faults, 1);
                    let earlier = q
                        .state
                        .lock()
                        .unwrap_or_else(|e| e.into_inner())
                        .held
                        .replace(msg.clone());
                    if let Some(m) = earlier {
                        self.push(q, m, when_full);
                    }
                    continue;
                }
            }
            // A copy held back comes after the one that overtook it.
            let held = q
                .state
                .lock()
                .unwrap_or_else(|e| e.into_inner())
                .held
                .take();
            if let Some(m) = held {
                self.push(q, m, when_full);
            }
        }
    }

    fn push(&self, q: &SubQueue, msg: ReceivedMessage, when_full: WhenFull) {
        let mut st = q.state.lock().unwrap_or_else(|e| e.into_inner());
        if when_full == WhenFull::Block {
            while st.items.len() >= q.capacity && !st.unsubscribed && !self.is_closed() {
                st.push_waiters += 1;
                st = q.not_full.wait(st).unwrap_or_else(|e| e.into_inner());
                st.push_waiters -= 1;
            }
            if st.unsubscribed || self.is_closed() {
                return;
            }
        }
        if st.items.len() >= q.capacity {
            drop(st);
            q.dropped.fetch_add(1, Ordering::Relaxed);
            bump(&self.stats.dropped_queue_full, 1);
            if let Some(suppressed) = q.warn.check() {
                tracing::warn!(
                    subscription = %q.pattern,
                    channel = %msg.channel,
                    capacity = q.capacity,
                    total_dropped = q.dropped(),
                    suppressed,
                    "subscriber queue full: message dropped"
                );
            }
            return;
        }
        st.items.push_back(msg);
        q.queued.store(st.items.len(), Ordering::Release);
        let waiting = st.pop_waiters > 0;
        drop(st);
        bump(&self.stats.delivered, 1);
        if waiting {
            q.not_empty.notify_one();
        }
    }

    /// Takes the next message if one is queued, without waiting (and without reading a clock).
    pub fn try_pop(&self, q: &SubQueue) -> Option<ReceivedMessage> {
        self.run_start_hook();
        if q.queued.load(Ordering::Acquire) == 0 {
            return None;
        }
        let mut st = q.state.lock().unwrap_or_else(|e| e.into_inner());
        let m = st.items.pop_front()?;
        q.queued.store(st.items.len(), Ordering::Release);
        let waiting = st.push_waiters > 0;
        drop(st);
        if waiting {
            q.not_full.notify_one();
        }
        Some(m)
    }

    /// Takes the next message, waiting until `deadline` (`None`: forever, `Some(now)`: no wait).
    /// Returns `None` on timeout, or when the provider has finished and the queue is empty.
    pub fn pop(&self, q: &SubQueue, deadline: Option<Instant>) -> Option<ReceivedMessage> {
        self.run_start_hook();
        let mut st = q.state.lock().unwrap_or_else(|e| e.into_inner());
        loop {
            if let Some(m) = st.items.pop_front() {
                q.queued.store(st.items.len(), Ordering::Release);
                let waiting = st.push_waiters > 0;
                drop(st);
                if waiting {
                    q.not_full.notify_one();
                }
                return Some(m);
            }
            if self.is_closed() {
                return None;
            }
            match deadline {
                None => {
                    st.pop_waiters += 1;
                    st = q.not_empty.wait(st).unwrap_or_else(|e| e.into_inner());
                    st.pop_waiters -= 1;
                }
                Some(d) => {
                    let now = Instant::now();
                    if now >= d {
                        return None;
                    }
                    st.pop_waiters += 1;
                    st = q
                        .not_empty
                        .wait_timeout(st, d - now)
                        .unwrap_or_else(|e| e.into_inner())
                        .0;
                    st.pop_waiters -= 1;
                }
            }
        }
    }

    pub fn queued(&self, q: &SubQueue) -> usize {
        q.state
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .items
            .len()
    }
}
