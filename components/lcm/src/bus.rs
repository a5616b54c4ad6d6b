//! The bus handle: [`Lcm`], chosen by URL, with raw and typed subscriptions.

use crate::clock::now_utime;
use crate::dispatch::{BusStats, Dispatcher, ReceivedMessage, SubQueue, WhenFull};
use crate::ratelimit::RateLimit;
use crate::udpm::wire::MAX_CHANNEL_LEN;
use crate::url::{FileMode, Url};
use crate::{LcmError, Message, file, udpm};
use regex_lite::Regex;
use std::borrow::Cow;
use std::marker::PhantomData;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

/// Queue length of [`Lcm::subscribe`]; use [`Lcm::subscribe_with_capacity`] for more.
pub const DEFAULT_QUEUE_CAPACITY: usize = 1000;

/// A handle on one bus instance. Clones share the instance; it closes when the last clone drops.
#[derive(Debug, Clone)]
pub struct Lcm {
    inner: Arc<Inner>,
}

#[derive(Debug)]
struct Inner {
    url: String,
    dispatcher: Arc<Dispatcher>,
    provider: Provider,
}

#[derive(Debug)]
enum Provider {
    Memq,
    Udpm(udpm::Udpm),
    FileRead(file::Player),
    FileWrite(file::Recorder),
}

impl Drop for Inner {
    fn drop(&mut self) {
        match &self.provider {
            Provider::Udpm(u) => u.shutdown(),
            Provider::FileRead(p) => p.shutdown(),
            Provider::FileWrite(r) => {
                if let Err(e) = r.flush() {
                    tracing::warn!(url = %self.url, "flushing log file: {e}");
                }
            }
            Provider::Memq => {}
        }
        self.dispatcher.close();
    }
}

/// Compiles an LCM channel pattern: a regex that must match the whole channel name.
pub fn channel_regex(pattern: &str) -> Result<Regex, LcmError> {
    Regex::new(&format!("^(?:{pattern})$")).map_err(|e| LcmError::InvalidRegex {
        pattern: pattern.to_string(),
        source: Box::new(e),
    })
}

/// The channel pattern that matches exactly the channel `name`.
pub fn literal_channel(name: &str) -> String {
    regex_lite::escape(name)
}

fn check_channel(channel: &str) -> Result<(), LcmError> {
    let bad = |why| {
        Err(LcmError::InvalidChannel {
            channel: channel.to_string(),
            why,
        })
    };
    if channel.len() > MAX_CHANNEL_LEN {
        return bad("longer than 63 bytes");
    }
    if channel.contains('\0') {
        return bad("contains a NUL byte");
    }
    Ok(())
}

impl Lcm {
    /// Opens a bus: `udpm://group:port?ttl=N&recv_buf_size=B`, `memq://` or
    /// `file://path?mode=r|w|a&speed=S`; `""` means `LCM_DEFAULT_URL` or the LCM default.
    pub fn new(url: &str) -> Result<Lcm, LcmError> {
        let (parsed, faults) = Url::parse_with_faults(url)?;
        let dispatcher = Dispatcher::new();
        if faults.any() {
            tracing::warn!(url, "injecting delivery faults: {faults:?}");
            dispatcher.set_faults(faults);
        }
        let provider = match parsed {
            Url::Memq => Provider::Memq,
            Url::Udpm(p) => Provider::Udpm(udpm::Udpm::new(p, dispatcher.clone())?),
            Url::File(p) => match p.mode {
                FileMode::Read => Provider::FileRead(file::Player::new(&p, dispatcher.clone())?),
                FileMode::Write | FileMode::Append => Provider::FileWrite(file::Recorder::new(&p)?),
            },
        };
        Ok(Lcm {
            inner: Arc::new(Inner {
                url: url.to_string(),
                dispatcher,
                provider,
            }),
        })
    }

    /// The URL this bus was opened with.
    pub fn url(&self) -> &str {
        &self.inner.url
    }

    /// Encodes and publishes `msg` on `channel`.
    pub fn publish<M: Message>(&self, channel: &str, msg: &M) -> Result<(), LcmError> {
        self.send(channel, Cow::Owned(msg.encode()?))
    }

    /// Publishes already encoded bytes.
    pub fn publish_raw(&self, channel: &str, data: &[u8]) -> Result<(), LcmError> {
        self.send(channel, Cow::Borrowed(data))
    }

    /// memq keeps the buffer (an encoded message is queued without a copy); the others send it.
    fn send(&self, channel: &str, data: Cow<'_, [u8]>) -> Result<(), LcmError> {
        check_channel(channel)?;
        match &self.inner.provider {
            Provider::Memq => {
                // Synchronous: the message is in every matching queue when publish returns.
                self.inner.dispatcher.dispatch(
                    channel,
                    data.into_owned(),
                    now_utime(),
                    None,
                    WhenFull::Drop,
                );
                Ok(())
            }
            Provider::Udpm(u) => u.publish(channel, &data),
            Provider::FileWrite(r) => r.write(channel, &data),
            Provider::FileRead(_) => Err(LcmError::Unsupported(
                "cannot publish to a file bus opened with mode=r".into(),
            )),
        }
    }

    /// Subscribes to every channel the regex matches in full, with [`DEFAULT_QUEUE_CAPACITY`].
    pub fn subscribe(&self, channel_regex: &str) -> Result<Subscription, LcmError> {
        self.subscribe_with_capacity(channel_regex, DEFAULT_QUEUE_CAPACITY)
    }

    /// As [`Lcm::subscribe`], with a queue of `capacity` messages; beyond it, network messages
    /// are dropped (counted, warned about) and file playback waits.
    pub fn subscribe_with_capacity(
        &self,
        channel_regex: &str,
        capacity: usize,
    ) -> Result<Subscription, LcmError> {
        self.subscribe_inner(channel_regex, capacity, true)
    }

    /// As [`Lcm::subscribe_with_capacity`], for a receiver outside the network the injected
    /// faults stand for ([`crate::Faults`]): a simulated person who sees the robot rather than
    /// its messages, or a recorder of what was sent. Without faults it is the same.
    pub fn subscribe_unfaulted(
        &self,
        channel_regex: &str,
        capacity: usize,
    ) -> Result<Subscription, LcmError> {
        self.subscribe_inner(channel_regex, capacity, false)
    }

    /// As [`Lcm::subscribe_typed`], outside the faulty network (see [`Lcm::subscribe_unfaulted`]).
    pub fn subscribe_typed_unfaulted<M: Message>(
        &self,
        channel_regex: &str,
    ) -> Result<TypedSubscription<M>, LcmError> {
        Ok(TypedSubscription::new(self.subscribe_unfaulted(
            channel_regex,
            DEFAULT_QUEUE_CAPACITY,
        )?))
    }

    fn subscribe_inner(
        &self,
        channel_regex: &str,
        capacity: usize,
        faulted: bool,
    ) -> Result<Subscription, LcmError> {
        let regex = self::channel_regex(channel_regex)?;
        let (id, queue) = self
            .inner
            .dispatcher
            .add(regex, channel_regex, capacity, faulted);
        let sub = Subscription {
            id,
            queue,
            dispatcher: self.inner.dispatcher.clone(),
        };
        if let Provider::Udpm(u) = &self.inner.provider {
            u.ensure_receiving()?;
        }
        Ok(sub)
    }

    /// Subscribes and decodes as `M`; undecodable messages are counted and skipped.
    pub fn subscribe_typed<M: Message>(
        &self,
        channel_regex: &str,
    ) -> Result<TypedSubscription<M>, LcmError> {
        Ok(TypedSubscription::new(self.subscribe(channel_regex)?))
    }

    /// Counters: received, delivered and dropped messages by reason.
    pub fn stats(&self) -> BusStats {
        self.inner.dispatcher.stats.snapshot()
    }

    /// Writes buffered events to disk (file buses in mode w/a; a no-op otherwise).
    pub fn flush(&self) -> Result<(), LcmError> {
        match &self.inner.provider {
            Provider::FileWrite(r) => r.flush(),
            _ => Ok(()),
        }
    }

    /// For a file bus in mode r: whether playback has delivered the whole log.
    pub fn playback_finished(&self) -> bool {
        matches!(self.inner.provider, Provider::FileRead(_)) && self.inner.dispatcher.is_closed()
    }
}

/// Raw messages of the channels one regex matches, from a bounded queue.
/// Dropping it unsubscribes.
#[derive(Debug)]
pub struct Subscription {
    id: u64,
    queue: Arc<SubQueue>,
    dispatcher: Arc<Dispatcher>,
}

impl Drop for Subscription {
    fn drop(&mut self) {
        self.dispatcher.remove(self.id);
    }
}

impl Subscription {
    /// Waits for the next message; `None` once the bus has closed (dropped, or file playback
    /// finished) and the queue is empty.
    pub fn recv(&self) -> Option<ReceivedMessage> {
        self.dispatcher.pop(&self.queue, None)
    }

    /// Waits at most `timeout`.
    pub fn recv_timeout(&self, timeout: Duration) -> Option<ReceivedMessage> {
        self.dispatcher
            .pop(&self.queue, Some(Instant::now() + timeout))
    }

    /// Takes a queued message without waiting.
    pub fn try_recv(&self) -> Option<ReceivedMessage> {
        self.dispatcher.try_pop(&self.queue)
    }

    /// Messages dropped because this queue was full.
    pub fn dropped(&self) -> u64 {
        self.queue.dropped()
    }

    /// Messages waiting, read without the queue's lock (may be stale by the time it is used).
    fn queued_hint(&self) -> usize {
        self.queue.queued()
    }

    /// Messages waiting in the queue.
    pub fn len(&self) -> usize {
        self.dispatcher.queued(&self.queue)
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Whether the bus has closed (no more messages will be queued).
    pub fn is_closed(&self) -> bool {
        self.dispatcher.is_closed()
    }
}

/// Decoded messages of type `M`. Short, corrupt or wrong-fingerprint messages are counted,
/// warned about (rate-limited) and skipped.
#[derive(Debug)]
pub struct TypedSubscription<M> {
    sub: Subscription,
    decode_errors: AtomicU64,
    warn: RateLimit,
    _type: PhantomData<fn() -> M>,
}

impl<M: Message> TypedSubscription<M> {
    fn new(sub: Subscription) -> Self {
        TypedSubscription {
            sub,
            decode_errors: AtomicU64::new(0),
            warn: RateLimit::new(Duration::from_secs(1)),
            _type: PhantomData,
        }
    }

    fn decode(&self, m: ReceivedMessage) -> Option<(Arc<str>, M)> {
        self.decode_from(m).map(|(c, v, _)| (c, v))
    }

    fn decode_from(
        &self,
        m: ReceivedMessage,
    ) -> Option<(Arc<str>, M, Option<std::net::SocketAddrV4>)> {
        match m.data.decode::<M>() {
            Ok(v) => Some((m.channel, v, m.sender)),
            Err(e) => {
                let n = self.decode_errors.fetch_add(1, Ordering::Relaxed) + 1;
                if let Some(suppressed) = self.warn.check() {
                    tracing::warn!(
                        channel = %m.channel,
                        r#type = M::TYPE_NAME,
                        bytes = m.data.len(),
                        total_errors = n,
                        suppressed,
                        "undecodable message dropped: {e}"
                    );
                }
                None
            }
        }
    }

    /// Takes the next decodable queued message without waiting.
    pub fn try_recv(&self) -> Option<(Arc<str>, M)> {
        loop {
            let m = self.sub.try_recv()?;
            if let Some(v) = self.decode(m) {
                return Some(v);
            }
        }
    }

    /// As [`try_recv`](Self::try_recv), with the sender ([`ReceivedMessage::sender`]).
    pub fn try_recv_from(&self) -> Option<(M, Option<std::net::SocketAddrV4>)> {
        loop {
            let m = self.sub.try_recv()?;
            if let Some((_, v, sender)) = self.decode_from(m) {
                return Some((v, sender));
            }
        }
    }

    /// Drains the queue and decodes only the newest message (falling back to older ones if it is
    /// undecodable): for state streams where only the latest value matters, so superseded
    /// messages cost no decoding.
    pub fn latest(&self) -> Option<(Arc<str>, M)> {
        let first = self.sub.try_recv()?;
        if self.sub.queued_hint() == 0 {
            // The usual case at a node's own rate: one message, no list to build.
            return self.decode(first);
        }
        // Sized once: a state stream read at a tenth of its rate queues ten.
        let mut queued = Vec::with_capacity(self.sub.queued_hint() + 1);
        queued.push(first);
        while let Some(m) = self.sub.try_recv() {
            queued.push(m);
        }
        while let Some(m) = queued.pop() {
            if let Some(v) = self.decode(m) {
                return Some(v);
            }
        }
        None
    }

    /// Drains the queue and returns its newest message undecoded: for a state stream a node
    /// reads only now and then, decoding it ([`decode_received`](Self::decode_received)) only
    /// when it needs the value.
    pub fn newest_undecoded(&self) -> Option<ReceivedMessage> {
        let mut newest = self.sub.try_recv()?;
        while let Some(m) = self.sub.try_recv() {
            newest = m;
        }
        Some(newest)
    }

    /// Decodes a message taken with [`newest_undecoded`](Self::newest_undecoded) (counted and
    /// logged when it does not decode).
    pub fn decode_received(&self, m: ReceivedMessage) -> Option<(Arc<str>, M)> {
        self.decode(m)
    }

    /// Waits at most `timeout` for the next decodable message.
    pub fn recv_timeout(&self, timeout: Duration) -> Option<(Arc<str>, M)> {
        let deadline = Instant::now() + timeout;
        loop {
            let m = self.sub.dispatcher.pop(&self.sub.queue, Some(deadline))?;
            if let Some(v) = self.decode(m) {
                return Some(v);
            }
        }
    }

    /// Waits for the next decodable message; `None` once the bus has closed and drained.
    pub fn recv(&self) -> Option<(Arc<str>, M)> {
        loop {
            let m = self.sub.recv()?;
            if let Some(v) = self.decode(m) {
                return Some(v);
            }
        }
    }

    /// Messages that could not be decoded as `M`.
    pub fn decode_errors(&self) -> u64 {
        self.decode_errors.load(Ordering::Relaxed)
    }

    /// Messages dropped because the queue was full.
    pub fn dropped(&self) -> u64 {
        self.sub.dropped()
    }

    /// The raw subscription underneath.
    pub fn raw(&self) -> &Subscription {
        &self.sub
    }
}
