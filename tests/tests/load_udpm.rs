//! Control traffic under load: the four nodes run live over udpm in a private namespace while
//! another publisher floods the same group with 1 MiB messages at 20 Hz (20 MiB/s, each one
//! 17 fragments). The control messages keep their latency (FRANKA_STATE p99 under 2 ms from the
//! shim's stamp to the receiver's) and none is lost: every command the attractor sent, the shim
//! took. The same run without the flood comes first, as the reference. A command is stamped
//! with the state it answers, so its age also holds the attractor's wake-up and the receive
//! threads' scheduling: on a shared 2-core machine its p99 alone varies from 1.1 to 4.5 ms with
//! or without the flood, and the shim's own missed cycles add to it. So the bound that matters
//! to the shim is on the attractor's lag (the newest state out against the one a command
//! answers): at p99 under the command period; the age gets two periods.
//!
//! Needs root and `ip` (skipped otherwise, unless FLUENTPICK_REQUIRE_REFERENCE=1).

use fluentpick_lcm::{Lcm, Message};
use fluentpick_msgs::fluentpick::{FrankaCommand, FrankaState};
use fluentpick_replay::playback::REPLAYABLE;
use fluentpick_system::{Configs, System, Timing};
use fluentpick_tests::netns;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

const URL: &str = "udpm://239.255.77.20:7720?ttl=0";

fn percentile(v: &mut [i64], q: f64) -> i64 {
    v.sort_unstable();
    v[((v.len() - 1) as f64 * q).round() as usize]
}

/// What the probe saw in 3 s: latencies (µs), states, commands, floods received, commands the
/// shim took, and the probe's bus counters; and how many floods were sent.
struct Seen {
    /// FRANKA_STATE: receive time minus the shim's stamp.
    latency: Vec<i64>,
    /// FRANKA_COMMAND: receive time minus its stamp, which is the state it answers (so about a
    /// millisecond more by construction).
    command_age: Vec<i64>,
    /// FRANKA_COMMAND: how much newer the newest state the probe had seen was than the one the
    /// command answers: the attractor's own lag, without the shim's missed cycles in it.
    command_lag: Vec<i64>,
    states: usize,
    commands: usize,
    floods_received: usize,
    taken: i32,
    stats: fluentpick_lcm::BusStats,
    floods_sent: u32,
}

fn measure(ns: &fluentpick_tests::NetNs, flood_on: bool) -> Seen {
    let dir = tempfile::tempdir().unwrap();
    let mut configs = Configs::default();
    configs.attractor.policy_dir = dir.path().to_path_buf();
    let stop = AtomicBool::new(false);
    let flooding = AtomicBool::new(flood_on);
    std::thread::scope(|s| {
        let (stop, flooding, configs) = (&stop, &flooding, &configs);
        let nodes = s.spawn(move || {
            ns.enter_current_thread().unwrap();
            let lcm = Lcm::new(URL).unwrap();
            let mut sys = System::wire(&REPLAYABLE, configs, &lcm, Timing::Live).unwrap();
            fluentpick_node::run_live(&mut sys.nodes(), stop, Some(Duration::from_secs(30)))
                .unwrap();
        });
        let flood = s.spawn(move || {
            ns.enter_current_thread().unwrap();
            let lcm = Lcm::new(URL).unwrap();
            let big = vec![0x5a_u8; 1 << 20];
            let mut n = 0u32;
            while flooding.load(Ordering::Relaxed) {
                lcm.publish_raw("FLOOD", &big).unwrap();
                n += 1;
                std::thread::sleep(Duration::from_millis(50));
            }
            n
        });
        let probe = s.spawn(move || {
            ns.enter_current_thread().unwrap();
            let lcm = Lcm::new(&format!("{URL}&recv_buf_size=8388608")).unwrap();
            let states = lcm
                .subscribe_with_capacity("FRANKA_STATE", 100_000)
                .unwrap();
            let commands = lcm
                .subscribe_with_capacity("FRANKA_COMMAND", 100_000)
                .unwrap();
            let flood = lcm.subscribe_with_capacity("FLOOD", 1000).unwrap();
            // Settle, then measure for 3 s.
            std::thread::sleep(Duration::from_millis(500));
            while states.try_recv().is_some() || commands.try_recv().is_some() {}
            let first = states
                .recv_timeout(Duration::from_secs(1))
                .map(|m| FrankaState::decode(&m.data).unwrap())
                .expect("FRANKA_STATE");
            let mut seen = Seen {
                latency: Vec::new(),
                command_age: Vec::new(),
                command_lag: Vec::new(),
                states: 0,
                commands: 0,
                floods_received: 0,
                taken: 0,
                stats: Default::default(),
                floods_sent: 0,
            };
            let mut last = first.clone();
            let until = Instant::now() + Duration::from_secs(3);
            while Instant::now() < until {
                while let Some(m) = states.try_recv() {
                    let st = FrankaState::decode(&m.data).unwrap();
                    seen.latency.push(m.recv_utime - st.utime);
                    seen.states += 1;
                    last = st;
                }
                while let Some(m) = commands.try_recv() {
                    let c = FrankaCommand::decode(&m.data).unwrap();
                    seen.command_age.push(m.recv_utime - c.utime);
                    seen.command_lag.push((last.utime - c.utime).max(0));
                    seen.commands += 1;
                }
                while flood.try_recv().is_some() {
                    seen.floods_received += 1;
                }
                std::thread::sleep(Duration::from_micros(200));
            }
            // The commands the shim took while the probe counted them (one may be in flight at
            // either end).
            seen.taken = last.commands_accepted - first.commands_accepted;
            seen.stats = lcm.stats();
            seen
        });
        let mut seen = probe.join().unwrap();
        flooding.store(false, Ordering::Relaxed);
        stop.store(true, Ordering::Relaxed);
        seen.floods_sent = flood.join().unwrap();
        nodes.join().unwrap();
        seen
    })
}

#[test]
fn control_messages_keep_their_latency_under_a_flood_of_large_messages() {
    const T: &str = "control_messages_keep_their_latency_under_a_flood_of_large_messages";
    let Some(ns) = netns(T, "load") else { return };
    // The same system without the flood first: the reference the flood is measured against.
    for flood in [false, true] {
        let mut s = measure(&ns, flood);
        let (p50, p99, max) = (
            percentile(&mut s.latency, 0.5),
            percentile(&mut s.latency, 0.99),
            percentile(&mut s.latency, 1.0),
        );
        let age_p99 = percentile(&mut s.command_age, 0.99);
        let lag_p99 = percentile(&mut s.command_lag, 0.99);
        eprintln!(
            "3 s, flood {}: {} FRANKA_STATE, {} FRANKA_COMMAND ({} taken by the shim), {} of {} \
             floods received; state latency p50 {p50} us, p99 {p99} us, max {max} us; command age \
             p99 {age_p99} us, lag p99 {lag_p99} us; dropped: {} \
             kernel, {} incomplete, {} queue full",
            if flood { "1 MiB x 20 Hz" } else { "off" },
            s.states,
            s.commands,
            s.taken,
            s.floods_received,
            s.floods_sent,
            s.stats.dropped_kernel,
            s.stats.dropped_incomplete,
            s.stats.dropped_queue_full
        );
        if flood {
            assert!(s.floods_received >= 40, "the flood was on");
        }
        // The shim's live loop ran (in the dev profile, on two cores it shares with the flood
        // and the receivers: 87-92 % of its 3,000 cycles alone, 79 % once in the full suite).
        assert!(s.states > 2200, "{} states in 3 s", s.states);
        assert!(p99 < 2000, "state latency p99 {p99} us");
        // A command answers a state younger than one command period (100 Hz) than the newest
        // one out; its age from the state's stamp also holds the shim's own missed cycles
        // (under the flood it ran 84-92 % of them), so that gets a second period.
        assert!(lag_p99 < 10_000, "command lag p99 {lag_p99} us");
        assert!(age_p99 < 20_000, "command age p99 {age_p99} us");
        assert!(
            (s.taken - s.commands as i32).abs() <= 2,
            "the shim took {} of {} commands",
            s.taken,
            s.commands
        );
    }
}
