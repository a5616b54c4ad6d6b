//! franka-rs's own client against the simulated FER: connect, setters, torque loops, and how
//! the loop ends (finish, reflex, stop, pulled cable).

use std::sync::Arc;
use std::time::{Duration, Instant};

use fluentpick_fci_sim::{SimRobotConfig, WireEventKind};
use franka::wire::robot::v5::RobotMode;
use franka::{FciVersion, FrankaError, MAX_CUTOFF_FREQUENCY, MoveStatus, Torques, motion_finished};

mod common;
use common::{connect, kinds, max_abs, position, start, wait_for, zero_for};

#[test]
fn connects_through_the_version_probe_and_reports_the_configured_arm() {
    let sim = start();
    let robot = connect(&sim);
    assert_eq!(robot.fci_version(), FciVersion::V5);
    assert_eq!(robot.server_version(), 5);

    let cfg = SimRobotConfig::default();
    let s = robot.read_once().unwrap();
    assert_eq!(s.q, cfg.q0);
    assert_eq!(s.F_T_EE, cfg.f_t_ee);
    assert_eq!(s.O_T_EE, sim.ee_pose());
    assert_eq!(s.robot_mode, franka::RobotMode::Idle);
    assert!((s.m_ee - 0.73).abs() < 1e-12);

    let kinds = kinds(&sim);
    let rejected = position(&kinds, |k| {
        *k == WireEventKind::ConnectRejected { version: 10 }
    });
    let connected = position(&kinds, |k| *k == WireEventKind::Connected { version: 5 });
    assert!(rejected < connected, "{kinds:?}");
}

#[test]
fn setters_are_recorded_with_their_values() {
    let sim = start();
    let robot = connect(&sim);
    robot
        .set_collision_behavior(
            [20.0; 7], [21.0; 7], [10.0; 7], [11.0; 7], [30.0; 6], [31.0; 6], [15.0; 6], [16.0; 6],
        )
        .unwrap();
    let inertia = [1e-3, 0.0, 0.0, 0.0, 2e-3, 0.0, 0.0, 0.0, 3e-3];
    robot.set_load(0.5, [0.0, 0.0, 0.05], inertia).unwrap();
    robot.set_joint_impedance([3000.0; 7]).unwrap();

    let kinds = kinds(&sim);
    assert!(kinds.contains(&WireEventKind::CollisionBehavior {
        lower_torque_acc: [20.0; 7],
        upper_torque_acc: [21.0; 7],
        lower_torque_nom: [10.0; 7],
        upper_torque_nom: [11.0; 7],
        lower_force_acc: [30.0; 6],
        upper_force_acc: [31.0; 6],
        lower_force_nom: [15.0; 6],
        upper_force_nom: [16.0; 6],
    }));
    assert!(kinds.contains(&WireEventKind::Load {
        mass: 0.5,
        f_x_cload: [0.0, 0.0, 0.05],
        inertia,
    }));
    assert!(kinds.contains(&WireEventKind::OtherSetter { command: 5 }));
    // The first read may return a state queued before the setter; the next one is newer.
    robot.read_once().unwrap();
    let s = robot.read_once().unwrap();
    assert_eq!(s.m_load, 0.5);
    assert_eq!(s.F_x_Cload, [0.0, 0.0, 0.05]);
}

#[test]
fn zero_torques_hold_the_arm_and_finish_cleanly() {
    let sim = start();
    let robot = connect(&sim);
    let q0 = sim.q();
    robot
        .control_torques(zero_for(300), true, MAX_CUTOFF_FREQUENCY)
        .expect("the loop ends with Success");

    let kinds = kinds(&sim);
    let started = position(&kinds, |k| matches!(k, WireEventKind::MoveStarted { .. }));
    let finished = position(&kinds, |k| *k == WireEventKind::MotionFinished);
    assert!(started < finished);
    assert_eq!(
        kinds[started],
        WireEventKind::MoveStarted {
            controller_mode: 2,
            motion_generator_mode: 1
        }
    );
    let moved: Vec<f64> = (0..7).map(|i| sim.q()[i] - q0[i]).collect();
    assert!(max_abs(&moved) < 1e-6, "{moved:?}");
    assert!(max_abs(&sim.dq()) < 1e-6);
    let torques = sim.torques();
    assert!(torques.len() >= 250, "{} commands", torques.len());
    assert!(torques.windows(2).all(|w| w[0].0 < w[1].0));
    assert_eq!(sim.robot_mode(), RobotMode::Idle);
}

#[test]
fn a_joint_pd_moves_joint_4_to_its_target() {
    let sim = start();
    let robot = connect(&sim);
    let mut target = sim.q();
    target[3] += 0.1;
    let mut start = None;
    let mut settled_at = None;
    robot
        .control_torques(
            |s, _| {
                let t = s.time.as_millis() - *start.get_or_insert(s.time.as_millis());
                let tau: [f64; 7] =
                    std::array::from_fn(|i| 50.0 * (target[i] - s.q[i]) - 10.0 * s.dq[i]);
                if (s.q[3] - target[3]).abs() >= 0.01 {
                    settled_at = None;
                } else if settled_at.is_none() {
                    settled_at = Some(t);
                }
                let cmd = Torques::new(tau);
                if t >= 2000 { motion_finished(cmd) } else { cmd }
            },
            true,
            MAX_CUTOFF_FREQUENCY,
        )
        .expect("the PD loop runs to its end");
    let settled_at = settled_at.expect("joint 4 settled within 0.01 rad");
    assert!(settled_at < 2000, "settled at {settled_at} ms");
    let q = sim.q();
    assert!((q[3] - target[3]).abs() < 0.01, "{q:?}");
    let others: Vec<f64> = (0..7)
        .filter(|&i| i != 3)
        .map(|i| q[i] - target[i])
        .collect();
    assert!(max_abs(&others) < 0.01, "{others:?}");
}

#[test]
fn a_reflex_aborts_the_loop_and_blocks_motion_until_recovery() {
    let sim = start();
    let robot = connect(&sim);
    let mut injected = false;
    let mut start = None;
    let result = robot.control_torques(
        |s, _| {
            let t = s.time.as_millis() - *start.get_or_insert(s.time.as_millis());
            if t >= 100 && !injected {
                sim.inject_reflex("cartesian_reflex");
                injected = true;
            }
            let cmd = Torques::new([0.0; 7]);
            if t >= 2000 { motion_finished(cmd) } else { cmd }
        },
        true,
        MAX_CUTOFF_FREQUENCY,
    );
    match result {
        Err(FrankaError::Control(e)) => {
            assert!(e.message.contains("cartesian_reflex"), "{}", e.message);
            assert_eq!(e.move_status, Some(MoveStatus::ReflexAborted));
            assert!(e.last_motion_errors.get("cartesian_reflex"));
        }
        other => panic!("expected a reflex, got {other:?}"),
    }
    assert_eq!(sim.robot_mode(), RobotMode::Reflex);

    match robot.control_torques(zero_for(50), true, MAX_CUTOFF_FREQUENCY) {
        Err(FrankaError::Command(message)) => assert!(message.contains("rejected"), "{message}"),
        other => panic!("expected a rejected Move, got {other:?}"),
    }
    robot.automatic_error_recovery().unwrap();
    assert_eq!(sim.robot_mode(), RobotMode::Idle);
    robot
        .control_torques(zero_for(50), true, MAX_CUTOFF_FREQUENCY)
        .expect("motion runs again after recovery");

    let kinds = kinds(&sim);
    let reflex = position(
        &kinds,
        |k| matches!(k, WireEventKind::Reflex { errors } if errors == &["cartesian_reflex"]),
    );
    let rejected = position(&kinds, |k| *k == WireEventKind::MoveRejected);
    let recovery = position(&kinds, |k| *k == WireEventKind::Recovery);
    let finished = position(&kinds, |k| *k == WireEventKind::MotionFinished);
    assert!(
        reflex < rejected && rejected < recovery && recovery < finished,
        "{kinds:?}"
    );
}

#[test]
fn stop_from_another_thread_preempts_the_loop() {
    let sim = start();
    let robot = Arc::new(connect(&sim));
    let stopper = {
        let robot = Arc::clone(&robot);
        std::thread::spawn(move || {
            std::thread::sleep(Duration::from_millis(200));
            robot.stop()
        })
    };
    let result = robot.control_torques(zero_for(5000), true, MAX_CUTOFF_FREQUENCY);
    match result {
        Err(FrankaError::Control(e)) => {
            assert!(e.message.contains("preempted"), "{}", e.message);
            assert_eq!(e.move_status, Some(MoveStatus::Preempted));
        }
        other => panic!("expected a preempted loop, got {other:?}"),
    }
    stopper.join().unwrap().expect("stop succeeds");
    let kinds = kinds(&sim);
    let stop = position(&kinds, |k| *k == WireEventKind::StopMove);
    assert_eq!(kinds[stop + 1], WireEventKind::Preempted, "{kinds:?}");
    robot
        .control_torques(zero_for(50), true, MAX_CUTOFF_FREQUENCY)
        .expect("a new motion starts after a stop");
}

#[test]
fn a_pulled_cable_ends_the_loop_with_an_error_within_the_udp_timeout() {
    let sim = start();
    let robot = connect(&sim);
    let mut dropped_at = None;
    let mut start = None;
    let result = robot.control_torques(
        |s, _| {
            let t = s.time.as_millis() - *start.get_or_insert(s.time.as_millis());
            if t >= 100 && dropped_at.is_none() {
                sim.drop_link();
                dropped_at = Some(Instant::now());
            }
            let cmd = Torques::new([0.0; 7]);
            if t >= 5000 { motion_finished(cmd) } else { cmd }
        },
        true,
        MAX_CUTOFF_FREQUENCY,
    );
    let waited = dropped_at.expect("the link was dropped").elapsed();
    assert!(result.is_err(), "{result:?}");
    assert!(waited < Duration::from_millis(1500), "{waited:?}");
    let kinds = wait_for(&sim, |k| *k == WireEventKind::Disconnected);
    let stopped = position(&kinds, |k| *k == WireEventKind::StreamStopped);
    let gone = position(&kinds, |k| *k == WireEventKind::Disconnected);
    assert!(stopped < gone, "{kinds:?}");
    assert_eq!(sim.robot_mode(), RobotMode::Reflex);
}
