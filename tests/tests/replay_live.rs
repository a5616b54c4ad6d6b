//! Log-playback regression on a live session: the four nodes wired and run live over udpm (as
//! `fluentpick up` runs them, on the simulator), a scripted person teaching through TELEOP and
//! SIM_HAND, the reference `lcm-logger` recording it all; then every node replayed against
//! that log passes the tolerant comparison, as a lab's logs of teaching sessions would.
//!
//! A live log is not a lockstep one: the nodes step on the wall clock, the fit runs on a thread
//! for as long as it takes, and the logger stamps receive times. So the comparison matches by
//! time window and fields within tolerances; exact replay is for lockstep logs (replay_golden).
//!
//! Needs root, `ip` and the reference tools (skipped otherwise, unless
//! FLUENTPICK_REQUIRE_REFERENCE=1).

use fluentpick_gripper_scheduler::DelayEstimate;
use fluentpick_lcm::Lcm;
use fluentpick_replay::compare::{Mode, Tolerance, compare};
use fluentpick_replay::playback::{REPLAYABLE, ReplayOptions, read_log, replay};
use fluentpick_system::{Configs, NodeKind, System, Timing};
use fluentpick_tests::{ChildGuard, Venv, netns};
use std::process::Stdio;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

mod live_session;
use live_session::teach;

const URL: &str = "udpm://239.255.76.91:7691?ttl=0";

#[test]
fn a_live_session_recorded_by_the_reference_logger_replays_within_tolerance() {
    const T: &str = "a_live_session_recorded_by_the_reference_logger_replays_within_tolerance";
    let Some(venv) = Venv::find(T) else { return };
    let Some(ns) = netns(T, "replaylive") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("session.lcm");
    let mut configs = Configs::default();
    configs.attractor.policy_dir = dir.path().join("policies");

    let logger = ChildGuard::new(
        ns.command(venv.tool("lcm-logger"))
            .arg(format!("--lcm-url={URL}&recv_buf_size=4194304"))
            .args(["-f", "-q", "--flush-interval=20"])
            .arg(&log)
            .stdout(Stdio::null())
            .spawn()
            .expect("lcm-logger"),
    );
    // The logger subscribes when it starts; give it a moment before the session begins.
    std::thread::sleep(Duration::from_millis(300));
    let stop = AtomicBool::new(false);
    let (nodes, person) = std::thread::scope(|s| {
        let (ns, stop, configs) = (&ns, &stop, &configs);
        let nodes = s.spawn(move || -> Result<DelayEstimate, String> {
            ns.enter_current_thread().map_err(|e| e.to_string())?;
            let lcm = Lcm::new(URL).map_err(|e| e.to_string())?;
            let mut sys = System::wire(&REPLAYABLE, configs, &lcm, Timing::Live)
                .map_err(|e| e.to_string())?;
            fluentpick_node::run_live(&mut sys.nodes(), stop, Some(Duration::from_secs(60)))
                .map_err(|e| e.to_string())?;
            sys.gripper_scheduler
                .map(|g| g.delay_estimate())
                .ok_or_else(|| "no gripper scheduler".to_string())
        });
        let person = s.spawn(move || -> Result<(), String> {
            ns.enter_current_thread().map_err(|e| e.to_string())?;
            let lcm = Lcm::new(URL).map_err(|e| e.to_string())?;
            let r = teach(&lcm);
            stop.store(true, Ordering::Relaxed);
            r.map(|_| ())
        });
        (nodes.join().unwrap(), person.join().unwrap())
    });
    std::thread::sleep(Duration::from_millis(200));
    logger.interrupt_and_wait();
    let delay = nodes.expect("the nodes ran until stopped");
    person.expect("the session went as scripted");
    // One time base on the bus: live, the scheduler measured the hand's delay (the shim reports
    // the command and motion times in epoch µs, as every utime), and dropped none of it.
    assert!(
        delay.close.count() >= 1 && delay.rejected == 0,
        "live delay measurements: {delay:?}"
    );
    let measured = delay.close.mean().unwrap_or(f64::NAN);
    assert!((0.0..=2.0).contains(&measured), "{measured} s");

    let (events, damage) = read_log(&log).unwrap();
    assert_eq!(damage, 0, "the reference log reads whole");
    let replays = replay(&events, &REPLAYABLE, &configs, &ReplayOptions::default()).unwrap();
    let tolerance = Tolerance::parse(LIVE_TOLERANCE).unwrap();
    for r in &replays {
        assert!(
            !r.recorded.is_empty(),
            "{}: only {} outputs in the live log",
            r.node.name(),
            r.recorded.len()
        );
        let report = compare(&r.recorded, &r.replayed, &Mode::Tolerant(tolerance.clone()));
        assert!(report.passed, "{}:\n{}", r.node.name(), report.to_text());
    }
    // The tolerance still sees a change of behaviour: the attractor holding a little stiffer.
    let mut changed = configs.clone();
    changed.attractor.hold_stiffness *= 1.05;
    let r = &replay(
        &events,
        &[NodeKind::Attractor],
        &changed,
        &ReplayOptions::default(),
    )
    .unwrap()[0];
    let report = compare(&r.recorded, &r.replayed, &Mode::Tolerant(tolerance));
    assert!(!report.passed, "{}", report.to_text());
    let commands = report
        .channels
        .iter()
        .find(|c| c.channel == "FRANKA_COMMAND")
        .expect("FRANKA_COMMAND compared");
    assert!(
        commands.differing > commands.matched,
        "{}",
        report.to_text()
    );
}

/// How far a live run and its replay may differ. Live, a node steps a few hundred µs after the
/// millisecond and may read the state one tick older than replay gives it (udpm delivers after
/// the step that published it): positions then differ by the motion of a millisecond, speeds by
/// a few mm/s, a mode's stiffness ramp and the command counters by a tick, and an episode's
/// start by one attractor step (10 ms) either side. A live shim that misses a millisecond on a
/// loaded machine falls a step behind for the rest of a motion (2 mm at most here). On a busy
/// 2-core machine the live shim has missed up to 17 % of its milliseconds, and then up to one
/// state in five is off by more than these while it catches up (seen: FRANKA_STATE 4,980 of
/// 6,240 within them; FRANKA_GRIPPER_STATE 330 of 372). Replay steps every millisecond; stepping
/// it when the live node did is what would close this gap. A change of behaviour is far
/// outside it (below: most of FRANKA_COMMAND differs). The fit is made from these
/// samples, so its gains agree to a ten-thousandth. Times (`*_utime`) are matched by the window,
/// not compared.
const LIVE_TOLERANCE: &str = "window=20ms,abs=1e-3,rel=1e-4,pass=0.7,*.state_utime=ignore,\
    *.command_utime=ignore,*.start_utime=ignore,*.end_utime=ignore,\
    FRANKA_STATE.position=2e-3,FRANKA_STATE.attractor_position=2e-3,\
    FRANKA_STATE.linear_velocity=2e-2,FRANKA_STATE.external_force=0.5,\
    FRANKA_STATE.stiffness_translational=50,FRANKA_STATE.stiffness_rotational=1,\
    GRIPPER_TARGET.speed=1e-2,EPISODE.duration_s=0.02";
