//! fluentpick's udpm against the reference LCM (PyPI `lcm` 1.5.3), inside a private network
//! namespace: the reference publishes and fluentpick receives, fluentpick publishes and the
//! reference `lcm-logger` records, the reference `lcm-logplayer` replays into fluentpick.
//! Messages span empty, short, the short/fragment boundary and fragmented ones over 1 MiB.

use fluentpick_lcm::log::{LogReader, LogWriter};
use fluentpick_lcm::{Lcm, Subscription};
use fluentpick_tests::{ChildGuard, NetNs, Venv, netns};
use std::collections::BTreeMap;
use std::process::Stdio;
use std::time::{Duration, Instant};

const URL: &str = "udpm://239.255.76.67:7667?ttl=0";
/// Sizes around every boundary: a channel "TEST_n" (6 bytes) + NUL + 65492 is the largest
/// short message; 65493 is the smallest fragmented one.
const SIZES: [usize; 9] = [
    0,
    1,
    200,
    65492,
    65493,
    65500,
    131_000,
    1 << 20,
    (1 << 20) + 54_321,
];

/// The payload both sides compute: byte k of message i is (31 i + 7 k) mod 251.
fn payload(i: usize, n: usize) -> Vec<u8> {
    (0..n).map(|k| ((i * 31 + k * 7) % 251) as u8).collect()
}

const PY_PAYLOAD: &str = "
def payload(i, n):
    block = bytes((i * 31 + k * 7) % 251 for k in range(251))
    # (31 i + 7 k) mod 251 is periodic in k with period 251
    return (block * (n // 251 + 2))[:n]
";

fn subscribe_in(ns: &NetNs, pattern: &str) -> (Lcm, Subscription) {
    ns.run(|| {
        let lcm = Lcm::new(URL).expect("udpm bus in namespace");
        let sub = lcm
            .subscribe_with_capacity(pattern, 10_000)
            .expect("subscribe");
        (lcm, sub)
    })
    .expect("enter namespace")
}

fn collect(sub: &Subscription, n: usize, timeout: Duration) -> BTreeMap<String, Vec<u8>> {
    let deadline = Instant::now() + timeout;
    let mut got = BTreeMap::new();
    while got.len() < n {
        let left = deadline.saturating_duration_since(Instant::now());
        let Some(m) = sub.recv_timeout(left) else {
            break;
        };
        got.insert(m.channel.to_string(), m.data.to_vec());
    }
    got
}

fn check_all(got: &BTreeMap<String, Vec<u8>>) {
    for (i, &n) in SIZES.iter().enumerate() {
        let ch = format!("TEST_{i}");
        let data = got
            .get(&ch)
            .unwrap_or_else(|| panic!("{ch} ({n} bytes) not received"));
        assert!(
            *data == payload(i, n),
            "{ch}: {} bytes differ from the {n} sent",
            data.len()
        );
    }
}

#[test]
fn reference_python_publishes_fluentpick_receives() {
    const T: &str = "reference_python_publishes_fluentpick_receives";
    let Some(venv) = Venv::find(T) else { return };
    let Some(ns) = netns(T, "py2fp") else { return };
    let (lcm, sub) = subscribe_in(&ns, "TEST_.*");
    let script = format!(
        "{PY_PAYLOAD}
import lcm, sys, time
lc = lcm.LCM(sys.argv[1])
sizes = [int(s) for s in sys.argv[2].split(',')]
for i, n in enumerate(sizes):
    lc.publish('TEST_%d' % i, payload(i, n))
    time.sleep(0.01)
"
    );
    let sizes: Vec<String> = SIZES.iter().map(|s| s.to_string()).collect();
    fluentpick_tests::run_python(&venv, Some(&ns), &script, &[URL, &sizes.join(",")]);
    let got = collect(&sub, SIZES.len(), Duration::from_secs(10));
    check_all(&got);
    let stats = lcm.stats();
    assert_eq!(
        stats.dropped_bad_fragment + stats.dropped_bad_datagram + stats.dropped_incomplete,
        0,
        "{stats:?}"
    );
}

#[test]
fn two_reference_senders_fragmenting_at_once() {
    const T: &str = "two_reference_senders_fragmenting_at_once";
    let Some(venv) = Venv::find(T) else { return };
    let Some(ns) = netns(T, "2snd") else { return };
    let (lcm, sub) = subscribe_in(&ns, "S[AB]_.*");
    // Each sender publishes 8 fragmented messages back to back; the receiver sees the fragments
    // of both interleaved and must keep them apart by sender address.
    let script = format!(
        "{PY_PAYLOAD}
import lcm, sys
lc = lcm.LCM(sys.argv[1])
tag, base = sys.argv[2], int(sys.argv[3])
for i in range(8):
    lc.publish('S%s_%d' % (tag, i), payload(base + i, 300000 + 1000 * i))
"
    );
    let spawn = |tag: &str, base: &str| {
        ns.command(venv.python())
            .args(["-c", &script, URL, tag, base])
            .stdout(Stdio::null())
            .spawn()
            .expect("python")
    };
    let (a, b) = (
        ChildGuard::new(spawn("A", "0")),
        ChildGuard::new(spawn("B", "100")),
    );
    let got = collect(&sub, 16, Duration::from_secs(10));
    for (tag, base) in [("A", 0), ("B", 100)] {
        for i in 0..8 {
            let ch = format!("S{tag}_{i}");
            let data = got
                .get(&ch)
                .unwrap_or_else(|| panic!("{ch} missing; stats {:?}", lcm.stats()));
            assert!(
                *data == payload(base + i, 300_000 + 1000 * i),
                "{ch} corrupted"
            );
        }
    }
    drop((a, b));
}

#[test]
fn fluentpick_publishes_reference_logger_records() {
    const T: &str = "fluentpick_publishes_reference_logger_records";
    let Some(venv) = Venv::find(T) else { return };
    let Some(ns) = netns(T, "fp2log") else { return };
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("ref.lcm");
    let logger = ChildGuard::new(
        ns.command(venv.tool("lcm-logger"))
            // the reference's default kernel buffer loses 1 MiB bursts; LCM's documented remedy
            .arg(format!("--lcm-url={URL}&recv_buf_size=4194304"))
            .args(["-f", "-q", "--flush-interval=20"])
            .arg(&path)
            .stdout(Stdio::null())
            .spawn()
            .expect("lcm-logger"),
    );
    let lcm = ns.run(|| Lcm::new(URL).expect("udpm bus")).unwrap();
    // Wait until the logger records: probe until its file has something in it.
    let deadline = Instant::now() + Duration::from_secs(10);
    while std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0) == 0 {
        assert!(
            Instant::now() < deadline,
            "lcm-logger never recorded the probe"
        );
        lcm.publish_raw("PROBE", b"probe").unwrap();
        std::thread::sleep(Duration::from_millis(50));
    }
    for (i, &n) in SIZES.iter().enumerate() {
        lcm.publish_raw(&format!("TEST_{i}"), &payload(i, n))
            .unwrap();
        std::thread::sleep(Duration::from_millis(5));
    }
    std::thread::sleep(Duration::from_millis(300));
    logger.interrupt_and_wait();
    let mut r = LogReader::open(&path).unwrap();
    let mut got = BTreeMap::new();
    let mut order = vec![];
    while let Some(e) = r.next_event().unwrap() {
        if e.channel.starts_with("TEST_") {
            order.push(e.channel.clone());
            got.insert(e.channel, e.data);
        }
    }
    assert!(
        r.damage().is_empty(),
        "reference log read with damage: {:?}",
        r.damage()
    );
    check_all(&got);
    let expected: Vec<String> = (0..SIZES.len()).map(|i| format!("TEST_{i}")).collect();
    assert_eq!(
        order, expected,
        "each message recorded exactly once, in order"
    );
}

#[test]
fn reference_logplayer_replays_into_fluentpick() {
    const T: &str = "reference_logplayer_replays_into_fluentpick";
    let Some(venv) = Venv::find(T) else { return };
    let Some(ns) = netns(T, "play2fp") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("play.lcm");
    let mut w = LogWriter::create(&path).unwrap();
    let t0 = 1_700_000_000_000_000i64;
    for (i, &n) in SIZES.iter().enumerate() {
        w.write(t0 + i as i64 * 5_000, &format!("TEST_{i}"), &payload(i, n))
            .unwrap();
    }
    w.sync().unwrap();
    drop(w);
    let (_lcm, sub) = subscribe_in(&ns, "TEST_.*");
    let out = ns
        .command(venv.tool("lcm-logplayer"))
        .arg(format!("--lcm-url={URL}"))
        .arg(&path)
        .output()
        .expect("lcm-logplayer");
    assert!(
        out.status.success(),
        "lcm-logplayer: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let got = collect(&sub, SIZES.len(), Duration::from_secs(10));
    check_all(&got);
}
