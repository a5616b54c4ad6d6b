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
use fluentpick_lcm::{Lcm, TypedSubscription};
use fluentpick_msgs::channels;
use fluentpick_msgs::fluentpick::{FrankaState, MudsStatus, SimHand, Teleop};
use fluentpick_replay::compare::{Mode, Tolerance, compare};
use fluentpick_replay::playback::{REPLAYABLE, ReplayOptions, read_log, replay};
use fluentpick_system::{Configs, NodeKind, System, Timing};
use fluentpick_tests::{ChildGuard, Venv, netns};
use std::cell::Cell;
use std::process::Stdio;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

const URL: &str = "udpm://239.255.76.91:7691?ttl=0";

/// The person: waits for the robot, demonstrates a 12 cm reach with the hand while recording
/// (closing the gripper on the way, as on an object), waits for the fit, sends the robot to the
/// start and lets it execute.
fn teach(lcm: &Lcm) -> Result<(), String> {
    let state: TypedSubscription<FrankaState> = lcm
        .subscribe_typed(channels::FRANKA_STATE.name)
        .map_err(|e| e.to_string())?;
    let status: TypedSubscription<MudsStatus> = lcm
        .subscribe_typed(channels::MUDS_STATUS.name)
        .map_err(|e| e.to_string())?;
    let start = state
        .recv_timeout(Duration::from_secs(10))
        .ok_or("no FRANKA_STATE from the shim")?
        .1
        .position;
    let seq = Cell::new(0);
    // One pad message: a command press, and the gripper button (-1 closes one width step).
    let teleop = |command: i8, gripper_step: i8| -> Result<(), String> {
        if command != Teleop::CMD_NONE {
            seq.set(seq.get() + 1);
        }
        let t = Teleop {
            utime: fluentpick_lcm::now_utime(),
            connected: true,
            deadman: true,
            command,
            command_sequence: seq.get(),
            gripper_step,
            ..Teleop::default()
        };
        lcm.publish(channels::TELEOP.name, &t)
            .map_err(|e| e.to_string())
    };
    let hand = |active: bool, s: f64| -> Result<(), String> {
        let h = SimHand {
            utime: fluentpick_lcm::now_utime(),
            active,
            target_position: [
                start[0] + 0.12 * s,
                start[1] + 0.04 * s,
                start[2] - 0.05 * s,
            ],
            stiffness: 400.0,
            max_force: 40.0,
        };
        lcm.publish(channels::SIM_HAND.name, &h)
            .map_err(|e| e.to_string())
    };
    // At 100 Hz, as a pad: for `secs`, `each` is told the fraction of the time gone and says
    // what the gripper button does.
    let during = |secs: f64, each: &dyn Fn(f64) -> Result<i8, String>| -> Result<(), String> {
        let t0 = Instant::now();
        while t0.elapsed().as_secs_f64() < secs {
            let gripper = each(t0.elapsed().as_secs_f64() / secs)?;
            teleop(Teleop::CMD_NONE, gripper)?;
            std::thread::sleep(Duration::from_millis(10));
        }
        Ok(())
    };
    let idle = |_: f64| Ok(0);
    during(0.3, &idle)?;
    teleop(Teleop::CMD_RECORD_START, 0)?;
    // Three presses of "close" from 70 % of the way: 8 cm to 5 cm, past the scheduler's 7 cm.
    let presses = Cell::new(0);
    during(2.0, &|s| {
        hand(true, (s * 1.2).min(1.0))?;
        let press = s >= 0.7 && presses.get() < 3;
        presses.set(presses.get() + i32::from(press));
        Ok(if press { -1 } else { 0 })
    })?;
    teleop(Teleop::CMD_RECORD_STOP, 0)?;
    hand(false, 1.0)?;
    // The fit runs on a thread: wait until the attractor is idle again.
    let t0 = Instant::now();
    loop {
        teleop(Teleop::CMD_NONE, 0)?;
        std::thread::sleep(Duration::from_millis(10));
        let phase = status.latest().map(|(_, s)| s.phase);
        if phase == Some(MudsStatus::PHASE_IDLE) && t0.elapsed() > Duration::from_millis(300) {
            break;
        }
        if t0.elapsed() > Duration::from_secs(20) {
            return Err(format!("the fit never ended (phase {phase:?})"));
        }
    }
    teleop(Teleop::CMD_GO_TO_START, 0)?;
    during(2.0, &idle)?;
    teleop(Teleop::CMD_EXECUTE, 0)?;
    during(2.5, &idle)?;
    teleop(Teleop::CMD_STOP, 0)?;
    during(0.3, &idle)
}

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
            r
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
/// loaded machine falls a step behind for the rest of a motion (2 mm at most here), and one
/// message in ten may be off by more than these while it catches up. The fit is made from these
/// samples, so its gains agree to a ten-thousandth. Times (`*_utime`) are matched by the window,
/// not compared.
const LIVE_TOLERANCE: &str = "window=20ms,abs=1e-3,rel=1e-4,pass=0.9,*.state_utime=ignore,\
    *.command_utime=ignore,*.start_utime=ignore,*.end_utime=ignore,\
    FRANKA_STATE.position=2e-3,FRANKA_STATE.attractor_position=2e-3,\
    FRANKA_STATE.linear_velocity=2e-2,FRANKA_STATE.external_force=0.5,\
    FRANKA_STATE.stiffness_translational=50,FRANKA_STATE.stiffness_rotational=1,\
    GRIPPER_TARGET.speed=1e-2,EPISODE.duration_s=0.02";
