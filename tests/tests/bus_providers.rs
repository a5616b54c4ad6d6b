//! The memq and file providers, subscriptions (regex, bounded queues, typed decoding) and, in a
//! private namespace, udpm self-delivery and hostile datagrams.

use fluentpick_lcm::log::{LogReader, LogWriter};
use fluentpick_lcm::{DecodeError, EncodeError, Lcm, Message, Payload, Reader};
use fluentpick_tests::netns;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Duration;

/// How many times a `Counted` was decoded (only one test uses the type).
static COUNTED_DECODES: AtomicUsize = AtomicUsize::new(0);

/// `int32 value;`, counting its decodings.
#[derive(Debug, Clone, PartialEq, Default)]
struct Counted(i32);

impl Message for Counted {
    const FINGERPRINT: u64 = 0x1111_2222_3333_4444;
    const TYPE_NAME: &'static str = "test.counted_t";
    fn encode_body(&self, buf: &mut Vec<u8>) -> Result<(), EncodeError> {
        buf.extend_from_slice(&self.0.to_be_bytes());
        Ok(())
    }
    fn decode_body(r: &mut Reader<'_>) -> Result<Self, DecodeError> {
        COUNTED_DECODES.fetch_add(1, Ordering::SeqCst);
        Ok(Counted(r.i32()?))
    }
    fn to_json(&self) -> serde_json::Value {
        serde_json::json!({"value": self.0})
    }
}

/// Another type, for a subscription of the wrong type.
#[derive(Debug, Clone, PartialEq, Default)]
struct Other;

impl Message for Other {
    const FINGERPRINT: u64 = 0x0fed_cba9_8765_4321;
    const TYPE_NAME: &'static str = "test.other_t";
    fn encode_body(&self, _buf: &mut Vec<u8>) -> Result<(), EncodeError> {
        Ok(())
    }
    fn decode_body(_r: &mut Reader<'_>) -> Result<Self, DecodeError> {
        Ok(Other)
    }
    fn to_json(&self) -> serde_json::Value {
        serde_json::json!({})
    }
}

/// A tiny hand-written message: `int64 utime; int32 value;`.
#[derive(Debug, Clone, PartialEq, Default)]
struct Sample {
    utime: i64,
    value: i32,
}

impl Message for Sample {
    const FINGERPRINT: u64 = 0x0123_4567_89ab_cdef;
    const TYPE_NAME: &'static str = "test.sample_t";
    fn encode_body(&self, buf: &mut Vec<u8>) -> Result<(), EncodeError> {
        buf.extend_from_slice(&self.utime.to_be_bytes());
        buf.extend_from_slice(&self.value.to_be_bytes());
        Ok(())
    }
    fn decode_body(r: &mut Reader<'_>) -> Result<Self, DecodeError> {
        Ok(Sample {
            utime: r.i64()?,
            value: r.i32()?,
        })
    }
    fn to_json(&self) -> serde_json::Value {
        serde_json::json!({"utime": self.utime, "value": self.value})
    }
}

#[test]
fn memq_delivers_synchronously_with_full_match_regex() {
    let lcm = Lcm::new("memq://").unwrap();
    let pose = lcm.subscribe("POSE").unwrap();
    let any_state = lcm.subscribe("STATE_.*").unwrap();
    lcm.publish_raw("POSE", b"a").unwrap();
    lcm.publish_raw("POSE_EXTRA", b"b").unwrap(); // "POSE" must match the whole name
    lcm.publish_raw("STATE_ARM", b"c").unwrap();
    lcm.publish_raw("XSTATE_ARM", b"d").unwrap();
    // no waiting: delivery happened inside publish
    assert_eq!(&*pose.try_recv().unwrap().data, b"a");
    assert!(pose.try_recv().is_none());
    let m = any_state.try_recv().unwrap();
    assert_eq!((&*m.channel, &*m.data), ("STATE_ARM", &b"c"[..]));
    assert!(any_state.try_recv().is_none());
    // clones share the instance
    let clone = lcm.clone();
    clone.publish_raw("POSE", b"e").unwrap();
    assert_eq!(&*pose.try_recv().unwrap().data, b"e");
    assert!(Lcm::new("memq://").unwrap().subscribe("(").is_err());
}

#[test]
fn subscribers_of_one_message_share_its_payload() {
    let lcm = Lcm::new("memq://").unwrap();
    let (a, b) = (
        lcm.subscribe("POSE").unwrap(),
        lcm.subscribe("PO.*").unwrap(),
    );
    lcm.publish_raw("POSE", &[7u8; 4096]).unwrap();
    let (ma, mb) = (a.try_recv().unwrap(), b.try_recv().unwrap());
    assert_eq!(ma, mb);
    // One buffer and one channel name for both, not a copy each.
    assert!(Payload::ptr_eq(&ma.data, &mb.data));
    assert!(std::sync::Arc::ptr_eq(&ma.channel, &mb.channel));
    // The name is shared across messages too: the route remembers it.
    lcm.publish_raw("POSE", b"x").unwrap();
    assert!(std::sync::Arc::ptr_eq(
        &ma.channel,
        &a.try_recv().unwrap().channel
    ));
}

#[test]
fn typed_subscribers_of_one_message_decode_it_once() {
    let lcm = Lcm::new("memq://").unwrap();
    let subs: Vec<_> = (0..4)
        .map(|_| lcm.subscribe_typed::<Counted>("S").unwrap())
        .collect();
    let lone = lcm.subscribe_typed::<Counted>("LONE").unwrap();
    let before = COUNTED_DECODES.load(Ordering::SeqCst);
    let sent = Counted(-3);
    lcm.publish("S", &sent).unwrap();
    for s in &subs {
        assert_eq!(s.latest().unwrap().1, sent);
    }
    assert_eq!(COUNTED_DECODES.load(Ordering::SeqCst) - before, 1);
    // A message only one subscription gets is decoded by it, and the bytes stay as they were.
    lcm.publish("LONE", &sent).unwrap();
    assert_eq!(lone.try_recv().unwrap().1, sent);
    assert_eq!(COUNTED_DECODES.load(Ordering::SeqCst) - before, 2);
}

#[test]
fn subscribers_of_different_types_each_get_their_own_decoding() {
    let lcm = Lcm::new("memq://").unwrap();
    let right = lcm.subscribe_typed::<Sample>("S").unwrap();
    let wrong = lcm.subscribe_typed::<Other>("S").unwrap();
    let raw = lcm.subscribe("S").unwrap();
    let sent = Sample { utime: 1, value: 2 };
    lcm.publish("S", &sent).unwrap();
    // The wrong type is decoded first, fails on the fingerprint and caches nothing.
    assert!(wrong.try_recv().is_none());
    assert_eq!(wrong.decode_errors(), 1);
    assert_eq!(right.try_recv().unwrap().1, sent);
    assert_eq!(&*raw.try_recv().unwrap().data, &sent.encode().unwrap()[..]);
}

#[test]
fn full_queue_drops_and_counts() {
    let lcm = Lcm::new("memq://").unwrap();
    let sub = lcm.subscribe_with_capacity("C", 3).unwrap();
    for i in 0..10u8 {
        lcm.publish_raw("C", &[i]).unwrap();
    }
    assert_eq!(sub.dropped(), 7);
    assert_eq!(lcm.stats().dropped_queue_full, 7);
    let got: Vec<u8> = std::iter::from_fn(|| sub.try_recv())
        .map(|m| m.data[0])
        .collect();
    assert_eq!(
        got,
        vec![0, 1, 2],
        "the oldest are kept, newer ones dropped"
    );
    drop(sub);
    lcm.publish_raw("C", &[0]).unwrap(); // unsubscribed: nothing queued, nothing dropped
    assert_eq!(lcm.stats().dropped_queue_full, 7);
}

#[test]
fn typed_subscription_counts_bad_messages_and_never_panics() {
    let lcm = Lcm::new("memq://").unwrap();
    let sub = lcm.subscribe_typed::<Sample>("S").unwrap();
    lcm.publish("S", &Sample { utime: 1, value: 2 }).unwrap();
    lcm.publish_raw("S", &[]).unwrap(); // short
    lcm.publish_raw("S", &0u64.to_be_bytes()).unwrap(); // wrong fingerprint
    lcm.publish_raw("S", &Sample::FINGERPRINT.to_be_bytes())
        .unwrap(); // truncated body
    lcm.publish("S", &Sample { utime: 3, value: 4 }).unwrap();
    assert_eq!(
        sub.try_recv(),
        Some(("S".into(), Sample { utime: 1, value: 2 }))
    );
    assert_eq!(
        sub.recv_timeout(Duration::from_millis(10)),
        Some(("S".into(), Sample { utime: 3, value: 4 }))
    );
    assert_eq!(sub.decode_errors(), 3);
    assert!(sub.try_recv().is_none());
}

#[test]
fn latest_decodes_only_the_newest_and_falls_back_past_a_bad_one() {
    let lcm = Lcm::new("memq://").unwrap();
    let sub = lcm.subscribe_typed::<Sample>("S").unwrap();
    for i in 0..5 {
        lcm.publish(
            "S",
            &Sample {
                utime: i,
                value: i as i32,
            },
        )
        .unwrap();
    }
    lcm.publish_raw("S", &[1, 2, 3]).unwrap(); // the newest is corrupt
    assert_eq!(
        sub.latest(),
        Some(("S".into(), Sample { utime: 4, value: 4 }))
    );
    assert_eq!(
        sub.decode_errors(),
        1,
        "only the corrupt newest was decoded and failed"
    );
    assert!(sub.latest().is_none(), "the queue was drained");
}

#[test]
fn subscriptions_made_or_dropped_after_a_channel_was_seen_are_honoured() {
    let lcm = Lcm::new("memq://").unwrap();
    let first = lcm.subscribe("A").unwrap();
    lcm.publish_raw("A", &[1]).unwrap(); // the channel's subscribers are now remembered
    let second = lcm.subscribe("A|B").unwrap();
    lcm.publish_raw("A", &[2]).unwrap();
    drop(first);
    lcm.publish_raw("A", &[3]).unwrap();
    assert_eq!(second.try_recv().map(|m| m.data.to_vec()), Some(vec![2]));
    assert_eq!(second.try_recv().map(|m| m.data.to_vec()), Some(vec![3]));
    assert!(second.try_recv().is_none());
    assert_eq!(lcm.stats().dropped_queue_full, 0);
}

#[test]
fn file_write_then_play_back() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bus.lcm");
    {
        let w = Lcm::new(&format!("file://{}?mode=w", path.display())).unwrap();
        for i in 0..50i32 {
            w.publish(
                "A",
                &Sample {
                    utime: i as i64,
                    value: i,
                },
            )
            .unwrap();
            w.publish_raw("B", &[i as u8]).unwrap();
        }
        assert!(w.subscribe("A").unwrap().try_recv().is_none());
    }
    {
        let a = Lcm::new(&format!("file://{}?mode=a", path.display())).unwrap();
        a.publish_raw("B", &[200]).unwrap();
    }
    let mut r = LogReader::open(&path).unwrap();
    let numbers: Vec<i64> = std::iter::from_fn(|| r.next_event().unwrap())
        .map(|e| e.event_number)
        .collect();
    assert_eq!(
        numbers,
        (0..101).collect::<Vec<_>>(),
        "append continues the numbering"
    );

    // Playback as fast as possible into a tiny queue: waits instead of dropping.
    let bus = Lcm::new(&format!("file://{}?mode=r&speed=0", path.display())).unwrap();
    let a = bus.subscribe_typed::<Sample>("A").unwrap();
    let b = bus.subscribe_with_capacity("B", 2).unwrap();
    // A full queue holds playback back, so drain the subscriptions in turn.
    let (mut got_a, mut got_b) = (vec![], vec![]);
    while !(bus.playback_finished() && a.raw().is_empty() && b.is_empty()) {
        if let Some((_, s)) = a.recv_timeout(Duration::from_millis(1)) {
            got_a.push(s.value);
        }
        if let Some(m) = b.try_recv() {
            got_b.push(m.data[0]);
        }
    }
    assert_eq!(got_a, (0..50).collect::<Vec<_>>());
    assert_eq!(got_b.len(), 51);
    assert_eq!(got_b[50], 200);
    assert_eq!(b.dropped(), 0);
    assert!(bus.playback_finished());
    assert!(bus.publish_raw("A", b"x").is_err());
}

#[test]
fn file_playback_keeps_time_at_speed() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("timed.lcm");
    let mut w = LogWriter::create(&path).unwrap();
    for i in 0..5 {
        w.write(1_000_000 + i * 50_000, "T", &[i as u8]).unwrap(); // 50 ms apart
    }
    drop(w);
    let bus = Lcm::new(&format!("file://{}?speed=2", path.display())).unwrap();
    let sub = bus.subscribe("T").unwrap();
    let t0 = std::time::Instant::now();
    let n = std::iter::from_fn(|| sub.recv()).count();
    let took = t0.elapsed();
    assert_eq!(n, 5);
    // 200 ms of log at speed 2: about 100 ms
    assert!(
        took >= Duration::from_millis(95) && took < Duration::from_millis(1000),
        "{took:?}"
    );
}

#[test]
fn bad_urls_and_channels_are_errors() {
    assert!(Lcm::new("udpm://1.2.3.4:7667").is_err());
    assert!(Lcm::new("file:///nonexistent/dir/x.lcm?mode=r").is_err());
    let lcm = Lcm::new("memq://").unwrap();
    assert!(lcm.publish_raw(&"x".repeat(64), b"").is_err());
    assert!(lcm.publish_raw("a\0b", b"").is_err());
}

#[test]
fn udpm_self_delivery_and_hostile_datagrams_in_namespace() {
    const T: &str = "udpm_self_delivery_and_hostile_datagrams_in_namespace";
    let Some(ns) = netns(T, "self") else { return };
    let url = "udpm://239.255.76.67:7667?ttl=0";
    let (lcm, sub, other, raw) = ns
        .run(|| {
            let lcm = Lcm::new(url).unwrap();
            let sub = lcm.subscribe_with_capacity(".*", 1000).unwrap();
            let other = Lcm::new(url).unwrap(); // a second instance shares the port
            let raw = std::net::UdpSocket::bind("0.0.0.0:0").unwrap();
            (lcm, sub, other, raw)
        })
        .unwrap();
    let big: Vec<u8> = (0..(3 << 20)).map(|i: u32| (i % 253) as u8).collect();
    lcm.publish_raw("SELF", b"hello").unwrap();
    other.publish_raw("BIG", &big).unwrap();
    let a = sub.recv_timeout(Duration::from_secs(5)).unwrap();
    let b = sub.recv_timeout(Duration::from_secs(5)).unwrap();
    assert_eq!((&*a.channel, &*a.data), ("SELF", &b"hello"[..]));
    assert!(&*b.channel == "BIG" && *b.data == *big);
    assert!(a.recv_utime > 1_600_000_000_000_000);

    // hostile datagrams: garbage, lying fragments (huge sizes, bad numbers, long channel)
    let dest = "239.255.76.67:7667";
    let frag = |size: u32, off: u32, no: u16, n: u16, body: &[u8]| {
        let mut d = vec![0x4c, 0x43, 0x30, 0x33, 0, 0, 0, 9];
        d.extend_from_slice(&size.to_be_bytes());
        d.extend_from_slice(&off.to_be_bytes());
        d.extend_from_slice(&no.to_be_bytes());
        d.extend_from_slice(&n.to_be_bytes());
        d.extend_from_slice(body);
        d
    };
    let hostile = [
        b"xx".to_vec(),
        b"NOTLCM-AT-ALL".to_vec(),
        frag(1 << 30, 0, 1, 2, b"x"),
        frag(100, 99, 1, 2, b"xy"),
        frag(100, 0, 3, 2, b"x"),
        frag(100, 0, 0, 2, &[b'a'; 80]),
    ];
    for d in &hostile {
        raw.send_to(d, dest).unwrap();
    }
    lcm.publish_raw("AFTER", b"still fine").unwrap();
    let c = sub.recv_timeout(Duration::from_secs(5)).unwrap();
    assert_eq!(&*c.channel, "AFTER");
    let s = lcm.stats();
    assert_eq!(s.dropped_bad_datagram, 2, "{s:?}");
    assert_eq!(s.dropped_bad_fragment, 4, "{s:?}");
    assert!(s.recv_buf_bytes >= 4 << 20, "receive buffer {s:?}");
}

/// Faults asked for on the URL: each subscriber's copy is dropped, duplicated or held back
/// behind the next one on its own, in the asked proportions, from a seeded stream.
#[test]
fn injected_faults_drop_duplicate_and_reorder_each_subscribers_copy() {
    let run = |url: &str| {
        let lcm = Lcm::new(url).unwrap();
        let (a, b) = (
            lcm.subscribe_with_capacity("F", 20_000).unwrap(),
            lcm.subscribe_with_capacity("F", 20_000).unwrap(),
        );
        for i in 0..10_000u32 {
            lcm.publish_raw("F", &i.to_be_bytes()).unwrap();
        }
        let got = |s: &fluentpick_lcm::Subscription| -> Vec<u32> {
            std::iter::from_fn(|| s.try_recv())
                .map(|m| u32::from_be_bytes(m.data[..4].try_into().unwrap()))
                .collect()
        };
        (got(&a), got(&b), lcm.stats().injected_faults)
    };
    let (a, b, injected) =
        run("memq://?fault_drop=0.1&fault_dup=0.05&fault_reorder=0.05&fault_seed=4");
    let distinct = |v: &[u32]| v.iter().collect::<std::collections::BTreeSet<_>>().len();
    for got in [&a, &b] {
        let lost = 10_000 - distinct(got);
        assert!((800..1200).contains(&lost), "lost {lost} of 10000");
        let dups = got.len() - distinct(got);
        assert!((350..650).contains(&dups), "{dups} duplicates");
        let swaps = got.windows(2).filter(|w| w[1] < w[0]).count();
        assert!((300..700).contains(&swaps), "{swaps} reordered");
    }
    assert_ne!(a, b, "each subscriber's copies meet their own faults");
    assert!(injected > 3000, "{injected}");
    // The same seed gives the same faults; without faults, everything in order.
    assert_eq!(
        run("memq://?fault_drop=0.1&fault_dup=0.05&fault_reorder=0.05&fault_seed=4").0,
        a
    );
    let (clean, _, none) = run("memq://");
    assert_eq!(clean, (0..10_000).collect::<Vec<_>>());
    assert_eq!(none, 0);
}

/// A delay fault delivers a copy that much later on the wall clock (a live bus's network delay).
#[test]
fn delayed_copies_arrive_later_on_the_wall_clock() {
    let lcm = Lcm::new("memq://?fault_delay=0.3&fault_delay_ms=40&fault_seed=2").unwrap();
    let sub = lcm.subscribe_with_capacity("D", 10_000).unwrap();
    let sent = std::time::Instant::now();
    for i in 0..1000u32 {
        lcm.publish_raw("D", &i.to_be_bytes()).unwrap();
    }
    let now: Vec<u32> = std::iter::from_fn(|| sub.try_recv())
        .map(|m| u32::from_be_bytes(m.data[..4].try_into().unwrap()))
        .collect();
    assert!(
        sent.elapsed() < Duration::from_millis(30),
        "the check ran late"
    );
    assert!((600..800).contains(&now.len()), "{} at once", now.len());
    std::thread::sleep(Duration::from_millis(150));
    let later: Vec<u32> = std::iter::from_fn(|| sub.try_recv())
        .map(|m| u32::from_be_bytes(m.data[..4].try_into().unwrap()))
        .collect();
    assert_eq!(now.len() + later.len(), 1000, "every delayed copy came");
    let mut all: Vec<u32> = now.iter().chain(&later).copied().collect();
    all.sort_unstable();
    assert_eq!(all, (0..1000).collect::<Vec<_>>());
}
