//! franka-rs's gripper client against the simulated Franka Hand.

use std::sync::Arc;
use std::time::{Duration, Instant};

use fluentpick_fci_sim::{GripperEventKind, SimGripper, SimGripperConfig};
use franka::wire::gripper::{GripperCommand, GripperStatus};
use franka::{FrankaError, Gripper};

#[test]
fn homing_move_and_a_stopped_grasp() {
    let sim = SimGripper::start(SimGripperConfig::default()).unwrap();
    let gripper = Arc::new(Gripper::new(&sim.address()).unwrap());
    assert_eq!(gripper.server_version(), 3);

    assert!(gripper.homing().unwrap());
    assert!((sim.width() - 0.08).abs() < 1e-9);
    assert!(gripper.move_gripper(0.04, 0.1).unwrap());
    assert!((sim.width() - 0.04).abs() < 1e-6, "{}", sim.width());
    let state = gripper.read_once().unwrap();
    assert!((state.width - 0.04).abs() < 1e-6);
    assert!(!state.is_grasped);

    let grasp = {
        let gripper = Arc::clone(&gripper);
        std::thread::spawn(move || gripper.grasp(0.0, 0.05, 20.0, 0.005, 0.005))
    };
    std::thread::sleep(Duration::from_millis(100));
    let asked = Instant::now();
    assert!(gripper.stop().unwrap());
    let took = asked.elapsed();
    // franka-rs's client polls its socket in 10 ms reads under a lock the grasp thread holds,
    // so most of this is the client's; the server's own latency is checked below.
    assert!(took < Duration::from_millis(100), "stop took {took:?}");
    match grasp.join().unwrap() {
        Err(FrankaError::Command(message)) => assert!(message.contains("aborted"), "{message}"),
        other => panic!("expected an aborted grasp, got {other:?}"),
    }
    let width = sim.width();
    assert!(
        width < 0.04 && width > 0.02,
        "the fingers stopped on the way: {width}"
    );

    let kinds: Vec<GripperEventKind> = sim.events().into_iter().map(|e| e.kind).collect();
    let stop = kinds
        .iter()
        .position(|k| *k == GripperEventKind::Stop)
        .unwrap();
    assert_eq!(
        &kinds[stop + 1..stop + 3],
        &[
            GripperEventKind::Replied {
                command: GripperCommand::Stop,
                status: GripperStatus::Success
            },
            GripperEventKind::Replied {
                command: GripperCommand::Grasp,
                status: GripperStatus::Aborted
            },
        ]
    );
}

#[test]
fn a_grasp_holds_an_object_of_the_expected_width_only() {
    let cfg = SimGripperConfig {
        max_speed: 0.2,
        object_width: Some(0.05),
        ..SimGripperConfig::default()
    };
    let sim = SimGripper::start(cfg).unwrap();
    let gripper = Gripper::new(&sim.address()).unwrap();

    assert!(
        !gripper.grasp(0.03, 0.2, 20.0, 0.005, 0.005).unwrap(),
        "too wide"
    );
    assert!(!gripper.read_once().unwrap().is_grasped);
    assert!(gripper.move_gripper(0.08, 0.2).unwrap());

    assert!(gripper.grasp(0.052, 0.2, 20.0, 0.005, 0.005).unwrap());
    let state = gripper.read_once().unwrap();
    assert!(state.is_grasped);
    assert!((state.width - 0.05).abs() < 1e-9);
    assert!(
        !gripper.move_gripper(0.02, 0.2).unwrap(),
        "the object blocks the fingers"
    );

    assert!(gripper.move_gripper(0.08, 0.2).unwrap());
    assert!(!gripper.read_once().unwrap().is_grasped, "opening lets go");
    sim.set_object_width(None);
    assert!(
        !gripper.grasp(0.03, 0.2, 20.0, 0.005, 0.005).unwrap(),
        "nothing to hold"
    );
}

#[test]
fn out_of_range_commands_fail_and_states_keep_coming() {
    let sim = SimGripper::start(SimGripperConfig::default()).unwrap();
    let gripper = Gripper::new(&sim.address()).unwrap();
    match gripper.move_gripper(0.2, 0.1) {
        Err(FrankaError::Command(message)) => assert!(message.contains("failed"), "{message}"),
        other => panic!("expected a failed move, got {other:?}"),
    }
    let first = gripper.read_once().unwrap();
    let second = gripper.read_once().unwrap();
    assert!(second.time > first.time);
    assert!((second.max_width - 0.08).abs() < 1e-12);
}
