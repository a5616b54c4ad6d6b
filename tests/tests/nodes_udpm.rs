//! Every teaching node alone on a real udpm bus, inside a private network namespace: the node
//! runs in-process, wired and run live as `fluentpick run` does, on a thread whose sockets live in the namespace,
//! and a probe on the same bus sees its periodic output, sends it an input, sees the reaction,
//! then sets the stop flag and checks the node returns cleanly.
//!
//! Needs root and `ip` (skipped otherwise, unless FLUENTPICK_REQUIRE_REFERENCE=1). Each test has
//! its own namespace and its own group and port.

use fluentpick_lcm::{Lcm, Message, TypedSubscription, now_utime};
use fluentpick_msgs::fluentpick::{
    ActiveFrame, Episode, FrankaCommand, FrankaState, GripperCommand, GripperState, GripperTarget,
    MudsStatus, NamedPose, Teleop,
};
use fluentpick_system::{Configs, NodeKind, System, Timing};
use fluentpick_tests::{NetNs, netns};
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// Sets the stop flag when the probe ends, also by a panic, so the node thread always returns.
struct StopOnDrop<'a>(&'a AtomicBool);

impl Drop for StopOnDrop<'_> {
    fn drop(&mut self) {
        self.0.store(true, Ordering::Relaxed);
    }
}

/// Runs `node` (given its udpm bus, created inside the namespace) on one thread and `probe` on
/// another, both in `ns`; returns what the probe returned once the node has stopped.
fn live<R: Send>(
    ns: &NetNs,
    url: &str,
    node: impl FnOnce(Lcm, &AtomicBool) -> Result<(), String> + Send,
    probe: impl FnOnce(&Lcm) -> R + Send,
) -> R {
    let stop = AtomicBool::new(false);
    let (node_result, probe_result, stop_latency) = std::thread::scope(|s| {
        let stop = &stop;
        let node_thread = s.spawn(move || {
            ns.enter_current_thread().map_err(|e| e.to_string())?;
            let lcm = Lcm::new(url).map_err(|e| format!("udpm bus in the namespace: {e}"))?;
            node(lcm, stop)
        });
        let probe_thread = s.spawn(move || {
            let _stop = StopOnDrop(stop);
            ns.enter_current_thread()
                .expect("probe enters the namespace");
            let lcm = Lcm::new(url).expect("probe bus");
            probe(&lcm)
        });
        let probe_result = probe_thread.join();
        let stopped = Instant::now();
        let node_result = node_thread.join();
        (node_result, probe_result, stopped.elapsed())
    });
    let node_result = node_result.unwrap_or_else(|p| std::panic::resume_unwind(p));
    let out = match probe_result {
        Ok(r) => r,
        Err(p) => {
            if let Err(e) = &node_result {
                eprintln!("the node had ended with: {e}");
            }
            std::panic::resume_unwind(p)
        }
    };
    node_result.expect("the node returns Ok after the stop flag");
    assert!(
        stop_latency < Duration::from_millis(500),
        "the node took {stop_latency:?} to stop"
    );
    out
}

/// One node wired and run live as `fluentpick run` does, until `stop`.
fn run_node(kind: NodeKind, configs: Configs, lcm: Lcm, stop: &AtomicBool) -> Result<(), String> {
    let mut sys = System::wire(&[kind], &configs, &lcm, Timing::Live).map_err(|e| e.to_string())?;
    fluentpick_node::run_live(&mut sys.nodes(), stop, None)
        .map(|_| ())
        .map_err(|e| e.to_string())
}

fn sub<M: Message>(lcm: &Lcm, channel: &str) -> TypedSubscription<M> {
    lcm.subscribe_typed(channel).expect("subscribe")
}

/// The first message within `timeout` that satisfies `pred`.
fn wait_for<M: Message>(
    s: &TypedSubscription<M>,
    timeout: Duration,
    mut pred: impl FnMut(&M) -> bool,
) -> Option<M> {
    let deadline = Instant::now() + timeout;
    loop {
        let left = deadline.saturating_duration_since(Instant::now());
        let (_, m) = s.recv_timeout(left)?;
        if pred(&m) {
            return Some(m);
        }
    }
}

/// Everything that arrives within `d`.
fn collect<M: Message>(s: &TypedSubscription<M>, d: Duration) -> Vec<M> {
    let deadline = Instant::now() + d;
    let mut out = Vec::new();
    while let Some((_, m)) = s.recv_timeout(deadline.saturating_duration_since(Instant::now())) {
        out.push(m);
    }
    out
}

fn drain<M: Message>(s: &TypedSubscription<M>) {
    while s.try_recv().is_some() {}
}

const SEC: Duration = Duration::from_secs(1);

#[test]
fn attractor_alone_over_udpm_records_and_trains() {
    const T: &str = "attractor_alone_over_udpm_records_and_trains";
    let Some(ns) = netns(T, "attr") else { return };
    let url = "udpm://239.255.77.1:7701?ttl=0";
    let dir = tempfile::tempdir().unwrap();
    let mut cfg = fluentpick_attractor::AttractorConfig::default();
    cfg.muds.restarts = 2;
    cfg.policy_dir = dir.path().to_path_buf();
    let node = move |lcm, stop: &AtomicBool| {
        run_node(
            NodeKind::Attractor,
            Configs {
                attractor: cfg,
                ..Configs::default()
            },
            lcm,
            stop,
        )
    };
    let episode = live(&ns, url, node, |lcm| {
        let status = sub::<MudsStatus>(lcm, "MUDS_STATUS");
        let commands = sub::<FrankaCommand>(lcm, "FRANKA_COMMAND");
        let episodes = sub::<Episode>(lcm, "EPISODE");
        let first = wait_for(&status, SEC, |_| true).expect("MUDS_STATUS over udpm");
        assert_eq!((first.phase, first.points), (MudsStatus::PHASE_IDLE, 0));
        let next = wait_for(&status, SEC, |_| true).expect("a second MUDS_STATUS");
        let gap_ms = (next.utime - first.utime) / 1000;
        assert!(
            (50..=250).contains(&gap_ms),
            "MUDS_STATUS every {gap_ms} ms"
        );

        // The teacher and the robot, over udpm: hold still, record 1 s along +x, stop.
        let start = [0.4, 0.0, 0.3];
        let mut seq = 0;
        let mut teleop = |command: i8| {
            if command != Teleop::CMD_NONE {
                seq += 1;
            }
            let t = Teleop {
                utime: now_utime(),
                connected: true,
                deadman: true,
                command,
                command_sequence: seq,
                ..Default::default()
            };
            lcm.publish("TELEOP", &t).unwrap();
        };
        let state = |p: [f64; 3]| {
            let s = FrankaState {
                utime: now_utime(),
                position: p,
                orientation: [0.0, 1.0, 0.0, 0.0],
                ..Default::default()
            };
            lcm.publish("FRANKA_STATE", &s).unwrap();
            s.utime
        };
        let mut sent = Vec::new();
        for _ in 0..20 {
            sent.push(state(start));
            teleop(Teleop::CMD_NONE);
            std::thread::sleep(Duration::from_millis(10));
        }
        let hold = wait_for(&commands, SEC, |c| c.kind == FrankaCommand::KIND_HOLD)
            .expect("HOLD answering FRANKA_STATE");
        assert_eq!(hold.attractor_position, start);
        assert!(hold.deadman);
        assert!(
            sent.contains(&hold.state_utime),
            "answers a state it was sent"
        );

        teleop(Teleop::CMD_RECORD_START);
        for i in 0..=100 {
            state([start[0] + 0.001 * i as f64, 0.0, 0.3]);
            teleop(Teleop::CMD_NONE);
            std::thread::sleep(Duration::from_millis(10));
        }
        assert!(
            wait_for(&commands, SEC, |c| c.kind == FrankaCommand::KIND_COMPLIANT).is_some(),
            "compliant while recording"
        );
        drain(&status);
        teleop(Teleop::CMD_RECORD_STOP);
        // A monitor sees the Training phase, with the points being fitted, before the fit.
        let training = wait_for(&status, SEC, |s| s.phase != MudsStatus::PHASE_RECORDING)
            .expect("a status after the stop");
        assert_eq!(training.phase, MudsStatus::PHASE_TRAINING);
        assert!(training.points > 0);
        let ep = wait_for(&episodes, 2 * SEC, |e| {
            e.kind == Episode::KIND_DEMONSTRATION
        })
        .expect("EPISODE after the recording");
        let trained = wait_for(&status, SEC, |s| {
            s.points > 0 && s.phase != MudsStatus::PHASE_TRAINING
        })
        .expect("trained status");
        assert_eq!(trained.phase, MudsStatus::PHASE_IDLE);

        // The live rates over 2 s: commands at 100 Hz, status at 10 Hz (a tick that woke a few
        // µs early used to be skipped: 65 Hz and 9.3 Hz), with the robot's state coming in (without
        // it, the attractor commands nothing).
        let end = start[0] + 0.1;
        state([end, 0.0, 0.3]);
        drain(&commands);
        drain(&status);
        let until = Instant::now() + 2 * SEC;
        while Instant::now() < until {
            state([end, 0.0, 0.3]);
            std::thread::sleep(Duration::from_millis(5));
        }
        let (c, s) = (
            collect(&commands, Duration::ZERO),
            collect(&status, Duration::ZERO),
        );
        eprintln!(
            "over udpm in 2 s: {} FRANKA_COMMAND, {} MUDS_STATUS",
            c.len(),
            s.len()
        );
        assert!(
            (190..=210).contains(&c.len()),
            "{} commands in 2 s",
            c.len()
        );
        assert!((18..=22).contains(&s.len()), "{} statuses in 2 s", s.len());
        ep
    });
    assert!(episode.points > 0, "{episode:?}");
    // 1 s of motion, as the wall clock of a busy machine allows.
    assert!(
        (0.7..2.0).contains(&episode.duration_s),
        "{} s",
        episode.duration_s
    );
    assert!(
        dir.path().join("world.policy.json").is_file(),
        "autosaved after training"
    );
}

#[test]
fn frame_switcher_alone_over_udpm_follows_poses_and_the_grasp() {
    const T: &str = "frame_switcher_alone_over_udpm_follows_poses_and_the_grasp";
    let Some(ns) = netns(T, "frame") else { return };
    let url = "udpm://239.255.77.2:7702?ttl=0";
    let cfg = fluentpick_frame_switcher::Config::default();
    let config_object = cfg.object.position;
    let node = move |lcm, stop: &AtomicBool| {
        run_node(
            NodeKind::FrameSwitcher,
            Configs {
                frame_switcher: cfg,
                ..Configs::default()
            },
            lcm,
            stop,
        )
    };
    live(&ns, url, node, |lcm| {
        let frames = sub::<ActiveFrame>(lcm, "ACTIVE_FRAME");
        wait_for(&frames, SEC, |_| true).expect("ACTIVE_FRAME over udpm");
        let periodic = collect(&frames, Duration::from_millis(550));
        eprintln!("over udpm in 0.55 s: {} ACTIVE_FRAME", periodic.len());
        assert!(
            (4..=7).contains(&periodic.len()),
            "{} ACTIVE_FRAME in 0.55 s at 10 Hz",
            periodic.len()
        );
        for f in &periodic {
            assert_eq!(f.frame, "object");
            assert_eq!(f.position, config_object);
            assert!(!f.arrest);
        }

        // Perception moves the object: the next ACTIVE_FRAME carries the new pose.
        let seen = [0.42, 0.07, 0.02];
        let pose = NamedPose {
            utime: now_utime(),
            name: "object".into(),
            valid: true,
            position: seen,
            orientation: [1.0, 0.0, 0.0, 0.0],
        };
        lcm.publish("OBJECT_FRAME", &pose).unwrap();
        wait_for(&frames, SEC, |f| f.position == seen).expect("the object pose from the bus");

        // The hand reports a grasp (50 Hz): after the debounce, the goal frame.
        let t0 = Instant::now();
        let grasped = loop {
            let g = GripperState {
                utime: now_utime(),
                width: 0.03,
                max_width: 0.08,
                is_grasped: true,
                last_sequence: -1,
                ..Default::default()
            };
            lcm.publish("FRANKA_GRIPPER_STATE", &g).unwrap();
            if let Some(f) = wait_for(&frames, Duration::from_millis(20), |f| f.frame == "goal") {
                break f;
            }
            assert!(t0.elapsed() < SEC, "no switch to the goal frame");
        };
        assert_eq!(grasped.switches, 1);
        assert!(grasped.reason.contains("grasped"), "{}", grasped.reason);
    });
}

#[test]
fn gripper_scheduler_alone_over_udpm_commands_once_per_decision() {
    const T: &str = "gripper_scheduler_alone_over_udpm_commands_once_per_decision";
    let Some(ns) = netns(T, "grip") else { return };
    let url = "udpm://239.255.77.3:7703?ttl=0";
    let cfg = fluentpick_gripper_scheduler::Config::default();
    let node = move |lcm, stop: &AtomicBool| {
        run_node(
            NodeKind::GripperScheduler,
            Configs {
                gripper_scheduler: cfg,
                ..Configs::default()
            },
            lcm,
            stop,
        )
    };
    let (close, open) = live(&ns, url, node, |lcm| {
        let commands = sub::<GripperCommand>(lcm, "FRANKA_GRIPPER_COMMAND");
        assert!(
            collect(&commands, Duration::from_millis(150)).is_empty(),
            "nothing to do without a target"
        );
        let target = |width: f64, for_ms: u64| {
            let end = Instant::now() + Duration::from_millis(for_ms);
            while Instant::now() < end {
                let t = GripperTarget {
                    utime: now_utime(),
                    active: true,
                    width,
                    confidence: 1.0,
                    closing_distance: -1.0,
                    speed: 0.0,
                };
                lcm.publish("GRIPPER_TARGET", &t).unwrap();
                std::thread::sleep(Duration::from_millis(10));
            }
            collect(&commands, Duration::from_millis(50))
        };
        (target(0.0, 250), target(0.08, 250))
    });
    assert_eq!(close.len(), 1, "one command for a held decision: {close:?}");
    assert_eq!(close[0].action, GripperCommand::ACTION_GRASP);
    assert_eq!(
        (close[0].sequence, close[0].width, close[0].force),
        (1, 0.0, 5.0)
    );
    assert_eq!(open.len(), 1, "{open:?}");
    assert_eq!(open[0].action, GripperCommand::ACTION_MOVE);
    assert_eq!((open[0].sequence, open[0].width), (2, 0.08));
}

fn teacher_config(source: fluentpick_teacher::SourceKind) -> fluentpick_teacher::Config {
    fluentpick_teacher::Config {
        source,
        status_line: false,
        ..Default::default()
    }
}

#[test]
fn joystick_teacher_without_a_pad_sends_a_released_deadman_at_100_hz() {
    const T: &str = "joystick_teacher_without_a_pad_sends_a_released_deadman_at_100_hz";
    let Some(ns) = netns(T, "nopad") else { return };
    let url = "udpm://239.255.77.4:7704?ttl=0";
    let cfg = teacher_config(fluentpick_teacher::SourceKind::None);
    let node = move |lcm, stop: &AtomicBool| {
        run_node(
            NodeKind::JoystickTeacher,
            Configs {
                teacher: cfg,
                ..Configs::default()
            },
            lcm,
            stop,
        )
    };
    let got = live(&ns, url, node, |lcm| {
        let teleop = sub::<Teleop>(lcm, "TELEOP");
        wait_for(&teleop, SEC, |_| true).expect("TELEOP over udpm");
        collect(&teleop, Duration::from_millis(500))
    });
    eprintln!("over udpm in 0.5 s: {} TELEOP", got.len());
    assert!(
        (42..=55).contains(&got.len()),
        "{} TELEOP in 0.5 s at 100 Hz",
        got.len()
    );
    assert!(
        got.iter()
            .all(|t| !t.deadman && !t.connected && t.command == 0)
    );
}

#[test]
fn joystick_teacher_plays_a_script_and_shows_the_bus_status() {
    const T: &str = "joystick_teacher_plays_a_script_and_shows_the_bus_status";
    let Some(ns) = netns(T, "script") else { return };
    let url = "udpm://239.255.77.5:7705?ttl=0";
    let dir = tempfile::tempdir().unwrap();
    let script = dir.path().join("press.toml");
    std::fs::write(
        &script,
        "[[event]]\nt = 0.1\nbutton = \"right_trigger\"\npressed = true\n\n\
         [[event]]\nt = 0.2\ntap = \"south\"\n",
    )
    .unwrap();
    let mut cfg = teacher_config(fluentpick_teacher::SourceKind::Script);
    cfg.script = script;

    // The scripted pad, through the live runner: dead-man, then "execute" once.
    let node_cfg = cfg.clone();
    let node = move |lcm, stop: &AtomicBool| {
        run_node(
            NodeKind::JoystickTeacher,
            Configs {
                teacher: node_cfg,
                ..Configs::default()
            },
            lcm,
            stop,
        )
    };
    let got = live(&ns, url, node, |lcm| {
        let teleop = sub::<Teleop>(lcm, "TELEOP");
        let press = wait_for(&teleop, SEC, |t| t.command == Teleop::CMD_EXECUTE)
            .expect("the scripted press");
        (press, collect(&teleop, Duration::from_millis(400)))
    });
    let (press, got) = got;
    assert!(got.len() >= 5);
    assert!(got.iter().all(|t| t.connected && t.deadman));
    // One press: repeated under its sequence while held (a lost datagram does not lose it),
    // then no command.
    let repeats = got
        .iter()
        .take_while(|t| t.command == Teleop::CMD_EXECUTE)
        .count();
    assert!(
        got[repeats..]
            .iter()
            .all(|t| t.command == Teleop::CMD_NONE && t.command_sequence == press.command_sequence),
        "a press is one press"
    );
    assert!(repeats < got.len(), "the hold ends");

    // MUDS_STATUS and EPISODE over udpm reach the status line.
    let line = Mutex::new(String::new());
    let node = |lcm, stop: &AtomicBool| {
        let mut n = fluentpick_teacher::TeacherNode::new(cfg, &lcm).map_err(|e| e.to_string())?;
        while !stop.load(Ordering::Relaxed) {
            n.step(now_utime()).map_err(|e| e.to_string())?;
            *line.lock().unwrap() = n.status_line();
            std::thread::sleep(Duration::from_millis(1));
        }
        Ok(())
    };
    let shown = live(&ns, url, node, |lcm| {
        let t0 = Instant::now();
        loop {
            let s = MudsStatus {
                utime: now_utime(),
                phase: MudsStatus::PHASE_EXECUTING,
                round: 3,
                frame: "goal".into(),
                gamma: 1.5,
                ..Default::default()
            };
            lcm.publish("MUDS_STATUS", &s).unwrap();
            let e = Episode {
                utime: now_utime(),
                round: 2,
                kind: Episode::KIND_CORRECTION_ROUND,
                duration_s: 2.5,
                ..Default::default()
            };
            lcm.publish("EPISODE", &e).unwrap();
            std::thread::sleep(Duration::from_millis(20));
            let l = line.lock().unwrap().clone();
            if l.contains("executing") && l.contains("last:") && !l.contains("last: none") {
                break l;
            }
            assert!(
                t0.elapsed() < SEC,
                "status line never showed the bus: {l:?}"
            );
        }
    });
    assert!(
        shown.contains("round 3") && shown.contains("goal frame") && shown.contains("2.50 s"),
        "{shown}"
    );
}

/// An impedance command toward `p`, hand down, 600 N/m, stamped now.
fn impedance_at(p: [f64; 3]) -> FrankaCommand {
    FrankaCommand {
        utime: now_utime(),
        kind: FrankaCommand::KIND_IMPEDANCE,
        deadman: true,
        attractor_position: p,
        attractor_orientation: [0.0, 1.0, 0.0, 0.0],
        stiffness_translational: [600.0; 3],
        stiffness_rotational: [30.0; 3],
        ..FrankaCommand::default()
    }
}

/// Two publishers on FRANKA_COMMAND (a second attractor, `up` in one terminal and a node in
/// another): the shim follows the first, refuses and reports the second, and hands over only
/// once the first has fallen silent.
#[test]
fn franka_shim_over_udpm_follows_one_commander_at_a_time() {
    const T: &str = "franka_shim_over_udpm_follows_one_commander_at_a_time";
    let Some(ns) = netns(T, "cmdr") else { return };
    let url = "udpm://239.255.77.9:7709?ttl=0";
    let node =
        |lcm: Lcm, stop: &AtomicBool| run_node(NodeKind::FrankaShim, Configs::default(), lcm, stop);
    let (while_both, after_handover) = live(&ns, url, node, |a| {
        let b = Lcm::new(url).expect("a second publisher");
        let state = sub::<FrankaState>(a, "FRANKA_STATE");
        let start = wait_for(&state, SEC, |_| true)
            .expect("the shim runs")
            .position;
        let command = |dx: f64| impedance_at([start[0] + dx, start[1], start[2]]);
        for _ in 0..60 {
            a.publish("FRANKA_COMMAND", &command(0.05)).unwrap();
            b.publish("FRANKA_COMMAND", &command(-0.05)).unwrap();
            std::thread::sleep(Duration::from_millis(10));
        }
        drain(&state);
        let while_both = wait_for(&state, SEC, |_| true).unwrap();
        // The first falls silent: after the handover the second is followed.
        for _ in 0..150 {
            b.publish("FRANKA_COMMAND", &command(-0.05)).unwrap();
            std::thread::sleep(Duration::from_millis(10));
        }
        drain(&state);
        let after = wait_for(&state, SEC, |_| true).unwrap();
        (while_both, (after, start))
    });
    let (after, start) = after_handover;
    assert!(
        while_both.attractor_position[0] > start[0] + 0.03,
        "follows the first commander: {:?}",
        while_both.attractor_position
    );
    assert!(
        while_both.commands_rejected >= 40,
        "{}",
        while_both.commands_rejected
    );
    assert!(
        while_both
            .last_rejection
            .contains("a second commander on FRANKA_COMMAND"),
        "{}",
        while_both.last_rejection
    );
    assert!(
        after.attractor_position[0] < start[0] - 0.03,
        "the second after the handover: {:?}",
        after.attractor_position
    );
}

/// The commander dies mid-motion (its process killed: its stream just stops): the shim holds
/// where the robot is within 100 ms, and says so.
#[test]
fn franka_shim_over_udpm_holds_within_100_ms_when_its_commander_dies() {
    const T: &str = "franka_shim_over_udpm_holds_within_100_ms_when_its_commander_dies";
    let Some(ns) = netns(T, "cmddie") else { return };
    let url = "udpm://239.255.77.11:7711?ttl=0";
    let node =
        |lcm: Lcm, stop: &AtomicBool| run_node(NodeKind::FrankaShim, Configs::default(), lcm, stop);
    let (held_after, hold) = live(&ns, url, node, |a| {
        let state = sub::<FrankaState>(a, "FRANKA_STATE");
        let start = wait_for(&state, SEC, |_| true)
            .expect("the shim runs")
            .position;
        // A stream moving the attractor along +x at 0.2 m/s, as an execution does.
        let t0 = Instant::now();
        for i in 0..50 {
            let c = impedance_at([start[0] + 0.002 * i as f64 + 0.02, start[1], start[2]]);
            a.publish("FRANKA_COMMAND", &c).unwrap();
            std::thread::sleep(Duration::from_millis(10));
        }
        let died = Instant::now();
        assert!(died - t0 > Duration::from_millis(400));
        let hold =
            wait_for(&state, SEC, |s| s.mode == FrankaState::MODE_HOLD).expect("the shim holds");
        (died.elapsed(), hold)
    });
    assert!(
        held_after < Duration::from_millis(100),
        "held {held_after:?} after the last command"
    );
    assert!(hold.stale_holds >= 1);
    assert!(
        hold.last_rejection.contains("holding"),
        "{}",
        hold.last_rejection
    );
}

/// Two teachers on TELEOP (a pad teacher in another terminal beside `up`): the attractor follows
/// the first, counts the second's messages as dropped inputs, and does not act on its presses.
#[test]
fn attractor_over_udpm_follows_one_teacher_at_a_time() {
    const T: &str = "attractor_over_udpm_follows_one_teacher_at_a_time";
    let Some(ns) = netns(T, "teach2") else { return };
    let url = "udpm://239.255.77.13:7713?ttl=0";
    let dir = tempfile::tempdir().unwrap();
    let cfg = fluentpick_attractor::AttractorConfig {
        policy_dir: dir.path().to_path_buf(),
        ..Default::default()
    };
    let node = move |lcm: Lcm, stop: &AtomicBool| {
        run_node(
            NodeKind::Attractor,
            Configs {
                attractor: cfg,
                ..Configs::default()
            },
            lcm,
            stop,
        )
    };
    let last = live(&ns, url, node, |a| {
        let b = Lcm::new(url).expect("a second teacher");
        let status = sub::<MudsStatus>(a, "MUDS_STATUS");
        let pad = |command: i8, seq: i32| Teleop {
            utime: now_utime(),
            connected: true,
            deadman: true,
            command,
            command_sequence: seq,
            ..Default::default()
        };
        for i in 0..120 {
            let s = FrankaState {
                utime: now_utime(),
                position: [0.4, 0.0, 0.3],
                orientation: [0.0, 1.0, 0.0, 0.0],
                ..Default::default()
            };
            a.publish("FRANKA_STATE", &s).unwrap();
            a.publish("TELEOP", &pad(Teleop::CMD_NONE, 0)).unwrap();
            // After 0.2 s a second teacher joins and keeps pressing "record".
            if i >= 20 {
                b.publish("TELEOP", &pad(Teleop::CMD_RECORD_START, 1))
                    .unwrap();
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        drain(&status);
        wait_for(&status, SEC, |_| true).expect("MUDS_STATUS")
    });
    assert_eq!(
        last.phase,
        MudsStatus::PHASE_IDLE,
        "the second teacher's press was refused"
    );
    assert!(last.dropped_inputs >= 80, "{} dropped", last.dropped_inputs);
}
