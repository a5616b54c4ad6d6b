//! A live teaching session over a lossy network: the four nodes run live over udpm in a private
//! namespace with 5 % of their received copies dropped, 2 % duplicated, 2 % reordered and 2 %
//! delayed by 20 ms (the bus URL's injected faults); the scripted person of the live-session
//! tests teaches as usual. The demonstration is fitted and the execution reaches the goal.
//!
//! Needs root and `ip` (skipped otherwise, unless FLUENTPICK_REQUIRE_REFERENCE=1).

mod live_session;

use fluentpick_lcm::Lcm;
use fluentpick_msgs::fluentpick::Episode;
use fluentpick_replay::playback::REPLAYABLE;
use fluentpick_system::{Configs, System, Timing};
use fluentpick_tests::netns;
use live_session::teach;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

const URL: &str = "udpm://239.255.76.93:7693?ttl=0";
const FAULTS: &str = "&fault_drop=0.05&fault_dup=0.02&fault_reorder=0.02&fault_delay=0.02&fault_delay_ms=20&fault_seed=5";

#[test]
fn a_live_session_over_a_lossy_network_still_teaches_and_reaches_the_goal() {
    const T: &str = "a_live_session_over_a_lossy_network_still_teaches_and_reaches_the_goal";
    let Some(ns) = netns(T, "lossylive") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let mut configs = Configs::default();
    configs.attractor.policy_dir = dir.path().join("policies");
    let stop = AtomicBool::new(false);
    let (nodes, person) = std::thread::scope(|s| {
        let (ns, stop, configs) = (&ns, &stop, &configs);
        let nodes = s.spawn(move || -> Result<u64, String> {
            ns.enter_current_thread().map_err(|e| e.to_string())?;
            let lcm = Lcm::new(&format!("{URL}{FAULTS}")).map_err(|e| e.to_string())?;
            let mut sys = System::wire(&REPLAYABLE, configs, &lcm, Timing::Live)
                .map_err(|e| e.to_string())?;
            fluentpick_node::run_live(&mut sys.nodes(), stop, Some(Duration::from_secs(60)))
                .map_err(|e| e.to_string())?;
            Ok(lcm.stats().injected_faults)
        });
        let person = s.spawn(move || -> Result<Vec<Episode>, String> {
            ns.enter_current_thread().map_err(|e| e.to_string())?;
            // The person sees the robot directly: their own bus has no faults.
            let lcm = Lcm::new(URL).map_err(|e| e.to_string())?;
            let episodes = lcm
                .subscribe_typed::<Episode>("EPISODE")
                .map_err(|e| e.to_string())?;
            let r = teach(&lcm);
            stop.store(true, Ordering::Relaxed);
            r?;
            Ok(std::iter::from_fn(|| episodes.try_recv().map(|(_, e)| e)).collect())
        });
        (nodes.join().unwrap(), person.join().unwrap())
    });
    let injected = nodes.expect("the nodes ran until stopped");
    let episodes = person.expect("the session went as scripted, whatever was lost");
    assert!(injected > 100, "faults were injected: {injected}");
    let kinds: Vec<(i8, &str)> = episodes.iter().map(|e| (e.kind, e.note.as_str())).collect();
    assert!(
        kinds.iter().any(|(k, _)| *k == Episode::KIND_DEMONSTRATION),
        "{kinds:?}"
    );
    assert!(
        kinds
            .iter()
            .any(|(k, note)| *k != Episode::KIND_DEMONSTRATION && *note == "goal reached"),
        "the execution reaches the goal: {kinds:?}"
    );
}
