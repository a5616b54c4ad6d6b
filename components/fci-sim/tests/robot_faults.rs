//! The robot's own checks and the injected faults, seen through franka-rs's client.

use std::time::{Duration, Instant};

use fluentpick_fci_sim::{SimRobot, SimRobotConfig, StateFaults, WireEventKind};
use franka::wire::robot::v5::RobotMode;
use franka::{FrankaError, MAX_CUTOFF_FREQUENCY, Torques, motion_finished};

mod common;
use common::{connect, kinds, max_abs, position, start, zero_for};

/// Runs a loop expected to end in a reflex and returns the exception's message.
fn reflex_message(result: franka::FrankaResult<()>) -> String {
    match result {
        Err(FrankaError::Control(e)) => e.message,
        other => panic!("expected a reflex, got {other:?}"),
    }
}

#[test]
fn an_unlimited_torque_step_is_a_torque_discontinuity() {
    let sim = start();
    let robot = connect(&sim);
    let mut tau = [0.0; 7];
    tau[0] = 5.0;
    let result = robot.control_torques(|_, _| Torques::new(tau), false, MAX_CUTOFF_FREQUENCY);
    let message = reflex_message(result);
    assert!(
        message.contains("controller_torque_discontinuity"),
        "{message}"
    );
    assert_eq!(sim.robot_mode(), RobotMode::Reflex);
}

#[test]
fn a_stalled_callback_is_a_communication_violation() {
    let sim = start();
    let robot = connect(&sim);
    let mut start = None;
    let mut stalled = false;
    let result = robot.control_torques(
        |s, _| {
            let t = s.time.as_millis() - *start.get_or_insert(s.time.as_millis());
            if t >= 100 && !stalled {
                stalled = true;
                std::thread::sleep(Duration::from_millis(60));
            }
            let cmd = Torques::new([0.0; 7]);
            if t >= 2000 { motion_finished(cmd) } else { cmd }
        },
        true,
        MAX_CUTOFF_FREQUENCY,
    );
    let message = reflex_message(result);
    assert!(
        message.contains("communication_constraints_violation"),
        "{message}"
    );
}

#[test]
fn an_external_force_is_reported_as_the_robots_reaction_and_moves_the_arm() {
    let sim = start();
    let robot = connect(&sim);
    sim.set_external_force([0.0, 0.0, 5.0]);
    let pose = sim.ee_pose();
    std::thread::sleep(Duration::from_millis(50));
    assert_eq!(sim.ee_pose(), pose, "the idle robot holds its joints");

    let s = robot.read_once().unwrap();
    assert_eq!(&s.O_F_ext_hat_K[..3], &[-0.0, -0.0, -5.0]);
    // The hand points down, so the push up is along the end effector's -z: the reaction is +z.
    assert!(
        (s.K_F_ext_hat_K[2] - 5.0).abs() < 1e-3,
        "{:?}",
        s.K_F_ext_hat_K
    );

    robot
        .control_torques(zero_for(200), true, MAX_CUTOFF_FREQUENCY)
        .unwrap();
    assert!(
        sim.ee_pose()[14] > pose[14] + 1e-3,
        "the push lifts the hand"
    );
}

#[test]
fn lost_and_late_states_only_lengthen_the_period() {
    let sim = start();
    let robot = connect(&sim);
    sim.set_state_faults(StateFaults {
        drop_every: 10,
        delay_every: 7,
        delay_ms: 3,
    });
    let mut periods = Vec::new();
    let mut last = 0;
    let mut inner = zero_for(300);
    robot
        .control_torques(
            |s, dt| {
                periods.push(dt.as_millis());
                assert!(s.time.as_millis() > last, "states arrive in id order");
                last = s.time.as_millis();
                inner(s, dt)
            },
            true,
            MAX_CUTOFF_FREQUENCY,
        )
        .expect("the loop survives lost states");
    assert!(periods.iter().any(|&p| p >= 2), "{periods:?}");
}

#[test]
fn clock_skew_runs_robot_time_fast() {
    let cfg = SimRobotConfig {
        clock_skew_ppm: 50_000.0,
        ..SimRobotConfig::default()
    };
    let sim = SimRobot::start(cfg).unwrap();
    let robot = connect(&sim);
    // The socket buffer holds only the oldest states after a pause: the first read after it
    // empties the queue, the second gets a fresh state.
    let now = || {
        robot.read_once().unwrap();
        (robot.read_once().unwrap().time.as_millis(), Instant::now())
    };
    let (t0, w0) = now();
    std::thread::sleep(Duration::from_millis(500));
    let (t1, w1) = now();
    let ratio = (t1 - t0) as f64 / (w1 - w0).as_secs_f64() / 1000.0;
    assert!((ratio - 1.05).abs() < 0.02, "robot/wall time {ratio}");
}

#[test]
fn a_client_can_connect_again_after_leaving() {
    let sim = start();
    drop(connect(&sim));
    let robot = connect(&sim);
    robot
        .control_torques(zero_for(50), true, MAX_CUTOFF_FREQUENCY)
        .unwrap();
    let kinds = kinds(&sim);
    let gone = position(&kinds, |k| *k == WireEventKind::Disconnected);
    let again = kinds
        .iter()
        .rposition(|k| *k == WireEventKind::Connected { version: 5 })
        .unwrap();
    assert!(gone < again, "{kinds:?}");
    assert!(max_abs(&sim.dq()) < 1e-9);
}
