//! The live bus in Foxglove: a WebSocket server speaking Foxglove's protocol (subprotocol
//! `foxglove.sdk.v1`, or the older name `foxglove.websocket.v1`) that advertises every LCM
//! channel it has seen, with its type's JSON Schema, and the derived scene topics.
//!
//! [`Translator`] is the pure part: bus messages in, advertisements and message frames out, with
//! a rate cap per topic. [`serve`] runs it: one thread reads the bus, one accepts viewers, one
//! thread per viewer writes what it subscribed to. A slow viewer never holds up the bus: its
//! queue is bounded and what does not fit is dropped and counted.

use crate::json::JsonConverter;
use crate::scene::Scene;
use serde_json::{Value, json};
use std::collections::HashMap;
use std::net::{TcpListener, TcpStream};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, mpsc};
use std::time::{Duration, Instant};
use tungstenite::Message as WsMessage;
use tungstenite::handshake::server::{ErrorResponse, Request, Response};

/// The subprotocols a viewer may ask for, preferred first.
pub const SUBPROTOCOLS: [&str; 2] = ["foxglove.sdk.v1", "foxglove.websocket.v1"];
/// Binary opcode of a message frame.
const MESSAGE_DATA: u8 = 1;
/// Frames queued per viewer before new ones are dropped.
const VIEWER_QUEUE: usize = 8192;

/// One advertised channel.
#[derive(Debug, Clone, PartialEq)]
pub struct Advert {
    pub id: u32,
    pub topic: String,
    pub schema_name: String,
    pub schema: String,
}

impl Advert {
    fn to_json(&self) -> Value {
        json!({"id": self.id, "topic": self.topic, "encoding": "json",
               "schemaName": self.schema_name, "schemaEncoding": "jsonschema",
               "schema": self.schema})
    }
}

/// What the translator asks the server to send.
#[derive(Debug, Clone, PartialEq)]
pub enum Outgoing {
    Advertise(Advert),
    Data {
        channel: u32,
        time_ns: u64,
        payload: Arc<[u8]>,
    },
}

/// Bus messages to Foxglove frames.
#[derive(Debug)]
pub struct Translator {
    converter: JsonConverter,
    scene: Option<Scene>,
    /// (topic, schema name) → channel id; a topic whose messages need the relaxed schema gets
    /// a second channel.
    ids: HashMap<(String, String, bool), u32>,
    next_id: u32,
    caps: Vec<(regex_lite::Regex, i64)>,
    last_sent: HashMap<String, i64>,
    pub undecodable: u64,
    pub capped: u64,
}

impl Translator {
    /// `caps`: (channel regex, the most messages per second) applied in order, first match.
    pub fn new(scene: Option<Scene>, caps: Vec<(regex_lite::Regex, f64)>) -> Self {
        Translator {
            converter: JsonConverter::new(),
            scene,
            ids: HashMap::new(),
            next_id: 1,
            caps: caps
                .into_iter()
                .map(|(re, hz)| (re, (1e6 / hz.max(1e-3)).round() as i64))
                .collect(),
            last_sent: HashMap::new(),
            undecodable: 0,
            capped: 0,
        }
    }

    pub fn scene_mut(&mut self) -> Option<&mut Scene> {
        self.scene.as_mut()
    }

    /// Frames for one bus message received at `time_us`.
    pub fn translate(&mut self, channel: &str, time_us: i64, bytes: &[u8]) -> Vec<Outgoing> {
        let mut out = Vec::new();
        let scene: Vec<_> = match self.scene.as_mut() {
            Some(s) => s.handle(channel, time_us, bytes),
            None => Vec::new(),
        };
        for m in scene {
            let schema = m.schema;
            self.push(
                &mut out,
                m.topic,
                schema.name(),
                schema.json_schema(),
                false,
                time_us,
                &m.value,
            );
        }
        if self.capped_now(channel, time_us) {
            self.capped += 1;
            return out;
        }
        match self.converter.convert(bytes) {
            Ok(m) => {
                let schema = if m.non_finite {
                    m.info.json_schema_relaxed
                } else {
                    m.info.json_schema
                };
                self.push(
                    &mut out,
                    channel,
                    m.info.name,
                    schema,
                    m.non_finite,
                    time_us,
                    &m.value,
                );
            }
            Err(why) => {
                self.undecodable += 1;
                tracing::debug!(channel, "not bridged: {why}");
            }
        }
        out
    }

    fn capped_now(&mut self, channel: &str, t: i64) -> bool {
        let Some(period) = self
            .caps
            .iter()
            .find(|(re, _)| re.find(channel).is_some_and(|m| m.len() == channel.len()))
            .map(|(_, p)| *p)
        else {
            return false;
        };
        match self.last_sent.get(channel) {
            Some(last) if t >= *last && t - last < period => true,
            _ => {
                self.last_sent.insert(channel.to_string(), t);
                false
            }
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn push(
        &mut self,
        out: &mut Vec<Outgoing>,
        topic: &str,
        schema_name: &str,
        schema: &str,
        relaxed: bool,
        time_us: i64,
        value: &Value,
    ) {
        let key = (topic.to_string(), schema_name.to_string(), relaxed);
        let id = match self.ids.get(&key) {
            Some(id) => *id,
            None => {
                let id = self.next_id;
                self.next_id += 1;
                self.ids.insert(key, id);
                out.push(Outgoing::Advertise(Advert {
                    id,
                    topic: topic.to_string(),
                    schema_name: schema_name.to_string(),
                    schema: schema.to_string(),
                }));
                id
            }
        };
        out.push(Outgoing::Data {
            channel: id,
            time_ns: u64::try_from(time_us).unwrap_or(0).saturating_mul(1000),
            payload: value.to_string().into_bytes().into(),
        });
    }
}

/// A message frame: opcode, subscription id, timestamp (ns), payload.
pub fn message_frame(subscription: u32, time_ns: u64, payload: &[u8]) -> Vec<u8> {
    let mut b = Vec::with_capacity(13 + payload.len());
    b.push(MESSAGE_DATA);
    b.extend_from_slice(&subscription.to_le_bytes());
    b.extend_from_slice(&time_ns.to_le_bytes());
    b.extend_from_slice(payload);
    b
}

/// A message's payload with its time (ns).
pub type Stamped = (u64, Arc<[u8]>);

/// The server's shared state: what has been advertised, each channel's last message, and each
/// viewer's queue.
#[derive(Debug, Default)]
pub struct Hub {
    adverts: Mutex<Vec<Advert>>,
    /// A viewer that subscribes gets the channel's last message at once, as from a latched
    /// topic: the field, the goal and the last episode change rarely, and a viewer that
    /// connects late would otherwise see none of them until the next change.
    latest: Mutex<HashMap<u32, Stamped>>,
    viewers: Mutex<Vec<mpsc::SyncSender<Outgoing>>>,
    pub dropped: AtomicU64,
    pub viewers_connected: AtomicU64,
}

impl Hub {
    /// Hands frames to every viewer (never blocking: a full queue drops the frame).
    pub fn broadcast(&self, frames: Vec<Outgoing>) {
        let mut viewers = self.viewers.lock().unwrap_or_else(|e| e.into_inner());
        for f in frames {
            match &f {
                Outgoing::Advertise(a) => self
                    .adverts
                    .lock()
                    .unwrap_or_else(|e| e.into_inner())
                    .push(a.clone()),
                Outgoing::Data {
                    channel,
                    time_ns,
                    payload,
                } => {
                    self.latest
                        .lock()
                        .unwrap_or_else(|e| e.into_inner())
                        .insert(*channel, (*time_ns, payload.clone()));
                }
            }
            viewers.retain(|v| match v.try_send(f.clone()) {
                Ok(()) => true,
                Err(mpsc::TrySendError::Full(_)) => {
                    self.dropped.fetch_add(1, Ordering::Relaxed);
                    true
                }
                Err(mpsc::TrySendError::Disconnected(_)) => false,
            });
        }
    }

    /// The last message sent on `channel`: (time in ns, payload).
    pub fn latest(&self, channel: u32) -> Option<Stamped> {
        self.latest
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .get(&channel)
            .cloned()
    }
}

/// Accepts viewers on `listener` until `stop`; each runs on its own thread.
pub fn accept_viewers(listener: TcpListener, hub: Arc<Hub>, name: String, stop: Arc<AtomicBool>) {
    if let Err(e) = listener.set_nonblocking(true) {
        tracing::error!("bridge: cannot poll the listening socket: {e}");
        return;
    }
    while !stop.load(Ordering::Relaxed) {
        match listener.accept() {
            Ok((stream, peer)) => {
                let (hub, name, stop) = (hub.clone(), name.clone(), stop.clone());
                std::thread::spawn(move || {
                    tracing::info!(%peer, "viewer connected");
                    match serve_viewer(stream, &hub, &name, &stop) {
                        Ok(()) => tracing::info!(%peer, "viewer left"),
                        Err(e) => tracing::info!(%peer, "viewer left: {e}"),
                    }
                });
            }
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {
                std::thread::sleep(Duration::from_millis(20));
            }
            Err(e) => tracing::warn!("bridge: accept failed: {e}"),
        }
    }
}

fn serve_viewer(
    stream: TcpStream,
    hub: &Hub,
    name: &str,
    stop: &AtomicBool,
) -> Result<(), tungstenite::Error> {
    stream.set_nonblocking(false)?;
    let choose = |req: &Request, mut res: Response| -> Result<Response, ErrorResponse> {
        let offered: Vec<String> = req
            .headers()
            .get_all("sec-websocket-protocol")
            .iter()
            .filter_map(|h| h.to_str().ok())
            .flat_map(|h| h.split(',').map(|p| p.trim().to_string()))
            .collect();
        match SUBPROTOCOLS
            .iter()
            .find(|p| offered.iter().any(|o| o == *p))
        {
            Some(p) => {
                res.headers_mut()
                    .insert("sec-websocket-protocol", p.parse().expect("ASCII"));
                Ok(res)
            }
            None => {
                let mut err = ErrorResponse::new(Some(format!(
                    "ask for the subprotocol {}",
                    SUBPROTOCOLS.join(" or ")
                )));
                *err.status_mut() = tungstenite::http::StatusCode::BAD_REQUEST;
                Err(err)
            }
        }
    };
    let mut ws = tungstenite::accept_hdr(stream, choose).map_err(|e| match e {
        tungstenite::HandshakeError::Failure(e) => e,
        tungstenite::HandshakeError::Interrupted(_) => tungstenite::Error::ConnectionClosed,
    })?;
    // Short reads, so the loop also drains the queue.
    ws.get_ref()
        .set_read_timeout(Some(Duration::from_millis(5)))?;
    let (tx, rx) = mpsc::sync_channel(VIEWER_QUEUE);
    let known: Vec<Advert> = {
        // Registered under the viewers lock, so no advert falls between the list and the queue.
        let mut viewers = hub.viewers.lock().unwrap_or_else(|e| e.into_inner());
        viewers.push(tx);
        hub.adverts
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .clone()
    };
    hub.viewers_connected.fetch_add(1, Ordering::Relaxed);
    ws.send(WsMessage::text(
        json!({"op": "serverInfo", "name": name, "capabilities": [],
               "supportedEncodings": [], "metadata": {}, "sessionId": session_id()})
        .to_string(),
    ))?;
    if !known.is_empty() {
        let channels: Vec<Value> = known.iter().map(Advert::to_json).collect();
        ws.send(WsMessage::text(
            json!({"op": "advertise", "channels": channels}).to_string(),
        ))?;
    }
    // channel id → subscription ids
    let mut subscriptions: HashMap<u32, Vec<u32>> = HashMap::new();
    while !stop.load(Ordering::Relaxed) {
        let started = Instant::now();
        while let Ok(f) = rx.try_recv() {
            match f {
                Outgoing::Advertise(a) => ws.write(WsMessage::text(
                    json!({"op": "advertise", "channels": [a.to_json()]}).to_string(),
                ))?,
                Outgoing::Data {
                    channel,
                    time_ns,
                    payload,
                } => {
                    for sub in subscriptions.get(&channel).into_iter().flatten() {
                        ws.write(WsMessage::binary(message_frame(*sub, time_ns, &payload)))?;
                    }
                }
            }
            if started.elapsed() > Duration::from_millis(20) {
                break;
            }
        }
        ws.flush()?;
        match ws.read() {
            Ok(WsMessage::Text(t)) => {
                for (sub, channel) in on_request(&t, &mut subscriptions) {
                    if let Some((time_ns, payload)) = hub.latest(channel) {
                        ws.write(WsMessage::binary(message_frame(sub, time_ns, &payload)))?;
                    }
                }
            }
            Ok(WsMessage::Close(_)) => return Ok(()),
            Ok(_) => {}
            Err(tungstenite::Error::Io(e))
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) => {}
            Err(e) => return Err(e),
        }
    }
    let _ = ws.close(None);
    let _ = ws.flush();
    Ok(())
}

/// A viewer's `subscribe` / `unsubscribe`; anything else is ignored (logged). Returns the new
/// subscriptions: (subscription id, channel id).
fn on_request(text: &str, subscriptions: &mut HashMap<u32, Vec<u32>>) -> Vec<(u32, u32)> {
    let mut added = Vec::new();
    let Ok(v) = serde_json::from_str::<Value>(text) else {
        tracing::debug!("viewer sent text that is not JSON");
        return added;
    };
    let ids = |key: &str| -> Vec<Value> {
        v.get(key)
            .and_then(Value::as_array)
            .cloned()
            .unwrap_or_default()
    };
    match v.get("op").and_then(Value::as_str) {
        Some("subscribe") => {
            for s in ids("subscriptions") {
                let (Some(id), Some(ch)) = (
                    s.get("id").and_then(Value::as_u64),
                    s.get("channelId").and_then(Value::as_u64),
                ) else {
                    continue;
                };
                let (Ok(id), Ok(ch)) = (u32::try_from(id), u32::try_from(ch)) else {
                    continue;
                };
                subscriptions.entry(ch).or_default().push(id);
                added.push((id, ch));
            }
        }
        Some("unsubscribe") => {
            let gone: Vec<u64> = ids("subscriptionIds")
                .iter()
                .filter_map(Value::as_u64)
                .collect();
            for subs in subscriptions.values_mut() {
                subs.retain(|s| !gone.contains(&u64::from(*s)));
            }
        }
        op => tracing::debug!(?op, "viewer request not handled"),
    }
    added
}

fn session_id() -> String {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_millis())
        .to_string()
}

/// What the bridge serves.
#[derive(Debug)]
pub struct BridgeOptions {
    /// Address to listen on, e.g. `127.0.0.1:8765`.
    pub listen: String,
    /// (channel regex, most messages per second), first match applies.
    pub caps: Vec<(regex_lite::Regex, f64)>,
    /// The scene, or `None` for the LCM channels alone.
    pub scene: Option<Scene>,
    /// Policy files to draw the fields of, reloaded when they change (the attractor saves
    /// after every round).
    pub policies: Option<std::path::PathBuf>,
}

/// How often the policy files are checked for a new save.
const POLICY_POLL: Duration = Duration::from_secs(1);

/// Runs the bridge on `lcm` until `stop`; tells `bound` the address once it listens.
pub fn serve(
    lcm: &fluentpick_lcm::Lcm,
    opts: BridgeOptions,
    stop: Arc<AtomicBool>,
    bound: impl FnOnce(std::net::SocketAddr),
) -> Result<(), BridgeError> {
    let sub = lcm.subscribe_with_capacity(".*", 100_000)?;
    let listener = TcpListener::bind(&opts.listen).map_err(|source| BridgeError::Listen {
        address: opts.listen.clone(),
        source,
    })?;
    bound(
        listener
            .local_addr()
            .map_err(|source| BridgeError::Listen {
                address: opts.listen.clone(),
                source,
            })?,
    );
    let hub = Arc::new(Hub::default());
    let acceptor = {
        let (hub, stop) = (hub.clone(), stop.clone());
        std::thread::spawn(move || accept_viewers(listener, hub, "fluentpick".to_string(), stop))
    };
    let mut translator = Translator::new(opts.scene, opts.caps);
    let mut watched = opts.policies.map(|dir| (dir, None));
    let mut next_poll = Instant::now();
    while !stop.load(Ordering::Relaxed) {
        if Instant::now() >= next_poll {
            next_poll = Instant::now() + POLICY_POLL;
            if let (Some((dir, seen)), Some(scene)) = (watched.as_mut(), translator.scene_mut()) {
                reload_if_saved(dir, seen, scene);
            }
        }
        let Some(m) = sub.recv_timeout(Duration::from_millis(50)) else {
            continue;
        };
        let frames = translator.translate(&m.channel, m.recv_utime, &m.data);
        hub.broadcast(frames);
    }
    let _ = acceptor.join();
    tracing::info!(
        undecodable = translator.undecodable,
        capped = translator.capped,
        dropped_for_slow_viewers = hub.dropped.load(Ordering::Relaxed),
        "bridge stopped"
    );
    Ok(())
}

/// Loads the policies again when their set file's time changed since `seen`.
fn reload_if_saved(
    dir: &std::path::Path,
    seen: &mut Option<std::time::SystemTime>,
    scene: &mut Scene,
) {
    let Ok(modified) =
        std::fs::metadata(fluentpick_attractor::store::set_file(dir)).and_then(|m| m.modified())
    else {
        return;
    };
    if *seen == Some(modified) {
        return;
    }
    match fluentpick_attractor::store::load_policies(dir) {
        Ok(p) => {
            tracing::info!(frames = p.len(), dir = %dir.display(), "policies (re)loaded for the field");
            *seen = Some(modified);
            scene.set_policies(p);
        }
        // A save in progress: the next poll sees it whole.
        Err(e) => tracing::debug!(dir = %dir.display(), "policies not loaded yet: {e}"),
    }
}

#[derive(Debug, thiserror::Error)]
pub enum BridgeError {
    #[error("bus: {0}")]
    Bus(#[from] fluentpick_lcm::LcmError),
    #[error("listening on {address}: {source}")]
    Listen {
        address: String,
        source: std::io::Error,
    },
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::SceneChannels;
    use fluentpick_lcm::Message;
    use fluentpick_msgs::fluentpick::{FrankaState, Teleop};

    fn state(t: i64) -> Vec<u8> {
        FrankaState {
            utime: t,
            orientation: [1.0, 0.0, 0.0, 0.0],
            ..Default::default()
        }
        .encode()
        .unwrap()
    }

    #[test]
    fn advertises_each_channel_once_then_sends_its_messages() {
        let mut t = Translator::new(None, Vec::new());
        let first = t.translate("TELEOP", 0, &Teleop::default().encode().unwrap());
        let Outgoing::Advertise(a) = &first[0] else {
            panic!("{first:?}")
        };
        assert_eq!(
            (a.id, a.topic.as_str(), a.schema_name.as_str()),
            (1, "TELEOP", "fluentpick.teleop_t")
        );
        assert!(a.schema.contains("\"title\":\"fluentpick.teleop_t\""));
        assert!(matches!(first[1], Outgoing::Data { channel: 1, .. }));
        let second = t.translate("TELEOP", 10_000, &Teleop::default().encode().unwrap());
        assert_eq!(second.len(), 1);
        let Outgoing::Data {
            time_ns, payload, ..
        } = &second[0]
        else {
            panic!()
        };
        assert_eq!(*time_ns, 10_000_000);
        let v: Value = serde_json::from_slice(payload).unwrap();
        assert_eq!(v, Teleop::default().to_json());
    }

    #[test]
    fn caps_heavy_channels_and_keeps_the_scene() {
        let caps = vec![(regex_lite::Regex::new("FRANKA_STATE").unwrap(), 100.0)];
        let mut t = Translator::new(Some(Scene::new(SceneChannels::default())), caps);
        let mut state_frames = 0;
        let mut tf_frames = 0;
        let mut ids = HashMap::new();
        for i in 0..1000 {
            for f in t.translate("FRANKA_STATE", i * 1000, &state(i * 1000)) {
                match f {
                    Outgoing::Advertise(a) => {
                        ids.insert(a.id, a.topic);
                    }
                    Outgoing::Data { channel, .. } => match ids[&channel].as_str() {
                        "FRANKA_STATE" => state_frames += 1,
                        "/tf" => tf_frames += 1,
                        _ => {}
                    },
                }
            }
        }
        assert_eq!(state_frames, 100);
        assert_eq!(tf_frames, 100);
        assert_eq!(t.capped, 900);
    }

    #[test]
    fn frames_messages_as_the_protocol_says() {
        let f = message_frame(7, 0x0102_0304_0506_0708, b"{}");
        assert_eq!(f, [1, 7, 0, 0, 0, 8, 7, 6, 5, 4, 3, 2, 1, b'{', b'}']);
    }

    #[test]
    fn subscribes_and_unsubscribes() {
        let mut subs = HashMap::new();
        let added = on_request(
            r#"{"op":"subscribe","subscriptions":[{"id":5,"channelId":2},{"id":6,"channelId":2}]}"#,
            &mut subs,
        );
        assert_eq!(subs[&2], vec![5, 6]);
        assert_eq!(added, [(5, 2), (6, 2)]);
        let gone = on_request(r#"{"op":"unsubscribe","subscriptionIds":[5]}"#, &mut subs);
        assert_eq!(subs[&2], vec![6]);
        assert!(gone.is_empty());
        assert!(on_request("not json", &mut subs).is_empty());
        let bad = on_request(
            r#"{"op":"subscribe","subscriptions":[{"id":-1,"channelId":"x"}]}"#,
            &mut subs,
        );
        assert!(bad.is_empty());
        assert_eq!(subs.len(), 1);
    }

    /// A viewer that connects after a message went out still gets it when it subscribes.
    #[test]
    fn a_late_viewer_gets_each_channel_s_last_message_on_subscribing() {
        let hub = Arc::new(Hub::default());
        let advert = Advert {
            id: 1,
            topic: "/scene/field".into(),
            schema_name: "foxglove.SceneUpdate".into(),
            schema: "{}".into(),
        };
        let data = |n: u8| Outgoing::Data {
            channel: 1,
            time_ns: u64::from(n),
            payload: Arc::from(vec![b'0' + n]),
        };
        hub.broadcast(vec![Outgoing::Advertise(advert), data(1), data(2)]);
        assert_eq!(hub.latest(1).map(|(t, _)| t), Some(2));
        assert_eq!(hub.latest(9), None);

        let listener = TcpListener::bind("127.0.0.1:0").unwrap();
        let addr = listener.local_addr().unwrap();
        let stop = Arc::new(AtomicBool::new(false));
        let acceptor = {
            let (hub, stop) = (hub.clone(), stop.clone());
            std::thread::spawn(move || accept_viewers(listener, hub, "test".into(), stop))
        };
        let mut request =
            tungstenite::client::IntoClientRequest::into_client_request(format!("ws://{addr}"))
                .unwrap();
        request
            .headers_mut()
            .insert("sec-websocket-protocol", SUBPROTOCOLS[0].parse().unwrap());
        let stream = TcpStream::connect(addr).unwrap();
        // Fails rather than hangs when no frame comes.
        stream
            .set_read_timeout(Some(Duration::from_secs(5)))
            .unwrap();
        let (mut ws, _) = tungstenite::client(request, stream).unwrap();
        let mut ops = Vec::new();
        while ops.len() < 2 {
            if let WsMessage::Text(t) = ws.read().unwrap() {
                let v: Value = serde_json::from_str(&t).unwrap();
                ops.push(v["op"].as_str().unwrap().to_string());
            }
        }
        assert_eq!(ops, ["serverInfo", "advertise"]);
        ws.send(WsMessage::text(
            r#"{"op":"subscribe","subscriptions":[{"id":7,"channelId":1}]}"#,
        ))
        .unwrap();
        let frame = loop {
            if let WsMessage::Binary(b) = ws.read().unwrap() {
                break b;
            }
        };
        assert_eq!(&frame[..], &message_frame(7, 2, b"2")[..]);
        stop.store(true, Ordering::Relaxed);
        acceptor.join().unwrap();
    }
}
