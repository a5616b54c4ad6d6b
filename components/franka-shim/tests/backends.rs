//! One contract, two backends: the simulator and the Franka backend through a double at its
//! franka-rs boundary.
mod support;

use fluentpick_shim::RobotBackend;
use fluentpick_shim::franka::{FrankaBackend, compose, decompose};
use fluentpick_sim::SimBackend;
use fluentpick_sim::{Actuation, GripperCommand, Scenario};
use glam::{DQuat, DVec3};
use support::fake_franka::FakeFrankaIo;

fn scenario() -> Scenario {
    let mut s = Scenario::grocery();
    s.objects.clear();
    s.robot.start_position = [0.5, 0.0, 0.3];
    s.gripper_delay = fluentpick_sim::DelayDistribution::Fixed { delay_s: 0.2 };
    s
}

/// The clock the shim steps a backend on: epoch µs, as live.
const EPOCH_US: i64 = 1_797_482_255_420_000;

/// `tick` lets one millisecond pass on the robot side, the shim's cycle at `now` µs: reading the
/// state, then advancing.
fn contract<B: RobotBackend>(mut b: B, mut tick: impl FnMut(&mut B, i64)) {
    let mut now = EPOCH_US;
    let s0 = b.read_state(now).unwrap();
    assert!(
        (s0.position - DVec3::new(0.5, 0.0, 0.3)).length() < 1e-9,
        "{:?}",
        s0.position
    );
    assert!(
        s0.orientation
            .angle_between(DQuat::from_xyzw(1.0, 0.0, 0.0, 0.0))
            < 1e-9
    );

    // Holding: stays put.
    let hold = Actuation {
        attractor_position: s0.position,
        attractor_orientation: s0.orientation,
        stiffness_translational: DVec3::splat(1000.0),
        stiffness_rotational: DVec3::splat(30.0),
    };
    for _ in 0..200 {
        b.apply(&hold).unwrap();
        now += 1000;
        tick(&mut b, now);
    }
    assert!((b.read_state(now).unwrap().position - s0.position).length() < 1e-9);

    // Tracking: a setpoint 3 cm away is reached, with the velocity reported on the way.
    let goal = s0.position + DVec3::new(0.03, -0.02, 0.01);
    let mut max_speed = 0.0f64;
    for _ in 0..1500 {
        b.apply(&Actuation {
            attractor_position: goal,
            ..hold
        })
        .unwrap();
        now += 1000;
        tick(&mut b, now);
        max_speed = max_speed.max(b.read_state(now).unwrap().linear_velocity.length());
    }
    let s = b.read_state(now).unwrap();
    assert!((s.position - goal).length() < 1e-3, "{:?}", s.position);
    assert!(max_speed > 0.05 && s.linear_velocity.length() < 0.01);

    // Rotation: a 0.2 rad turn about z is followed.
    let turned = DQuat::from_rotation_z(0.2) * s0.orientation;
    for _ in 0..2500 {
        b.apply(&Actuation {
            attractor_position: goal,
            attractor_orientation: turned,
            ..hold
        })
        .unwrap();
        now += 1000;
        tick(&mut b, now);
    }
    assert!(b.read_state(now).unwrap().orientation.angle_between(turned) < 5e-3);

    // Gripper: busy during its delay, then the fingers close.
    let g0 = b.gripper_state().unwrap();
    assert!((g0.width - 0.08).abs() < 1e-9 && !g0.busy);
    let sent_at = now;
    b.gripper_command(0, &GripperCommand::move_to(0.02, 0.1))
        .unwrap();
    now += 1000;
    tick(&mut b, now);
    let g = b.gripper_state().unwrap();
    assert!(g.busy && g.last_sequence == 0);
    // On the clock the backend is stepped on (the bus's), not the robot's own.
    assert_eq!(g.last_command_utime, sent_at);
    assert_eq!(
        g.motion_start_utime, 0,
        "the fingers are still in their delay"
    );
    let mut started = 0;
    for _ in 0..1500 {
        b.apply(&Actuation {
            attractor_position: goal,
            attractor_orientation: turned,
            ..hold
        })
        .unwrap();
        now += 1000;
        tick(&mut b, now);
        // The start is reported exactly (sim) or seen in the width within 5 ms (franka).
        let g = b.gripper_state().unwrap();
        if started == 0 && g.motion_start_utime > 0 {
            started = g.motion_start_utime;
        }
    }
    let g = b.gripper_state().unwrap();
    assert!((g.width - 0.02).abs() < 1e-9 && !g.busy, "{g:?}");
    let delay_s = (started - g.last_command_utime) as f64 * 1e-6;
    assert!(
        (0.199..0.206).contains(&delay_s),
        "measured delay {delay_s} s"
    );
    assert_eq!(g.motion_start_utime, started, "the start stays put");
}

#[test]
fn sim_backend_satisfies_the_contract() {
    contract(SimBackend::new(&scenario()), |b, now| {
        b.read_state(now).unwrap();
        b.advance(now, 0.001).unwrap()
    });
}

#[test]
fn franka_backend_satisfies_the_contract_through_its_boundary() {
    let b = FrankaBackend::new(FakeFrankaIo::new(&scenario()), 50.0);
    contract(b, |b, now| {
        b.read_state(now).unwrap();
        b.advance(now, 0.001).unwrap();
        b.io_mut().run_robot(0.001);
    });
}

#[test]
fn franka_backend_reports_the_force_on_the_end_effector() {
    let mut b = FrankaBackend::new(FakeFrankaIo::new(&scenario()), 50.0);
    let s = b.read_state(0).unwrap();
    b.apply(&Actuation::compliant(s.position, s.orientation))
        .unwrap();
    // A hand pushes the end effector: the bus carries that push, not libfranka's reaction.
    b.io_mut().world.set_hand_force(DVec3::new(1.0, -2.0, 3.0));
    b.io_mut().run_robot(0.001);
    assert_eq!(
        b.read_state(1000).unwrap().external_force,
        DVec3::new(1.0, -2.0, 3.0)
    );
    for i in 0..200 {
        b.io_mut().run_robot(0.001);
        b.read_state(2000 + i * 1000).unwrap();
    }
    // ... and the compliant arm moves the way it is pushed, at the velocity reported.
    let s2 = b.read_state(300_000).unwrap();
    let moved = s2.position - s.position;
    assert!(moved.dot(DVec3::new(1.0, -2.0, 3.0)) > 0.0, "{moved}");
    assert!(s2.linear_velocity.dot(DVec3::new(1.0, -2.0, 3.0)) > 0.0);
}

#[test]
fn franka_backend_passes_faults_recoveries_and_shutdown_through() {
    let mut b = FrankaBackend::new(FakeFrankaIo::new(&scenario()), 50.0);
    b.read_state(0).unwrap();
    b.read_state(1000).unwrap();
    assert_eq!(
        b.io().node_thread_calls,
        1,
        "set up once, from the node's thread"
    );
    assert_eq!(b.fault(), None);
    b.io_mut().fault = Some("reflex cartesian_reflex".into());
    assert_eq!(b.fault().as_deref(), Some("reflex cartesian_reflex"));
    b.recover().unwrap();
    assert_eq!((b.io().recoveries, b.fault()), (1, None));
    b.shutdown().unwrap();
    assert_eq!(b.io().shutdowns, 1);
}

#[test]
fn franka_backend_reports_a_lost_link_when_the_robot_state_stops() {
    let mut b = FrankaBackend::new(FakeFrankaIo::new(&scenario()), 50.0);
    // The node reads the start at 0, then steps on the bus's clock: a jump, not silence.
    b.read_state(0).unwrap();
    b.read_state(EPOCH_US).unwrap();
    assert_eq!(b.fault(), None);
    let mut now = EPOCH_US;
    for _ in 0..20 {
        b.io_mut().run_robot(0.001);
        b.read_state(now).unwrap();
        now += 1000;
    }
    assert_eq!(b.fault(), None);
    // The robot's clock stops: 50 ms later that is a fault, with its age.
    for _ in 0..50 {
        b.read_state(now).unwrap();
        now += 1000;
    }
    assert_eq!(b.fault(), None, "within the timeout");
    b.read_state(now).unwrap();
    let why = b.fault().expect("a lost link");
    assert!(why.contains("no robot state for 51 ms"), "{why}");
    // A new state clears it.
    b.io_mut().run_robot(0.001);
    b.read_state(now + 1000).unwrap();
    assert_eq!(b.fault(), None);
}

#[test]
fn the_end_effector_check_accepts_the_hand_and_refuses_the_flange() {
    use fluentpick_shim::franka::check_end_effector;
    use fluentpick_shim::franka::config::EndEffector;
    let hand = EndEffector::default();
    // Desk's numbers for the Franka Hand (0.7071, not cos 45° exactly).
    #[allow(clippy::approx_constant)]
    let c = 0.7071;
    let desk = [
        c, -c, 0.0, 0.0, c, c, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.1034, 1.0,
    ];
    check_end_effector(&desk, &hand).unwrap();
    let flange = compose(DVec3::ZERO, DQuat::IDENTITY);
    let why = check_end_effector(&flange, &hand).unwrap_err();
    assert!(
        why.contains("103.4 mm and 45.0° apart") && why.contains("Desk"),
        "{why}"
    );
}

#[test]
fn pose_conversions_round_trip() {
    let p = DVec3::new(0.3, -0.2, 0.5);
    for q in [
        DQuat::IDENTITY,
        DQuat::from_xyzw(1.0, 0.0, 0.0, 0.0),
        DQuat::from_euler(glam::EulerRot::XYZ, 0.3, -1.2, 2.9),
    ] {
        let (p2, q2) = decompose(&compose(p, q));
        assert!((p2 - p).length() < 1e-12 && q2.angle_between(q) < 1e-9);
    }
}

#[test]
fn after_a_fault_the_backend_waits_for_the_restarted_loops_first_state() {
    let mut b = FrankaBackend::new(FakeFrankaIo::new(&scenario()), 50.0);
    for t in 0..5 {
        b.io_mut().run_robot(0.001);
        b.read_state(EPOCH_US + t * 1000).unwrap();
    }
    b.io_mut().fault = Some("reflex cartesian_reflex".into());
    assert!(b.fault().is_some());
    // Recovered, but the new loop has not run yet: still a fault for the core ...
    b.io_mut().fault = None;
    b.io_mut().loop_started_ms = u64::MAX;
    assert!(b.fault().is_some_and(|w| w.contains("recovering")));
    // ... nor while the states are older than the new loop's first ...
    b.io_mut().loop_started_ms = 8;
    b.io_mut().run_robot(0.001);
    b.read_state(EPOCH_US + 6000).unwrap();
    assert!(b.fault().is_some(), "state 6 is from before the loop");
    // ... and none once the shim has read one of its own.
    for t in 7..10 {
        b.io_mut().run_robot(0.001);
        b.read_state(EPOCH_US + t * 1000).unwrap();
    }
    assert_eq!(b.fault(), None);
    // The equilibria say which state they were planned from.
    let s = b.read_state(EPOCH_US + 10_000).unwrap();
    b.apply(&Actuation::compliant(s.position, s.orientation))
        .unwrap();
    assert_eq!(b.io().eq.map(|e| e.based_on_ms), Some(9));
}

#[test]
fn a_hand_that_cannot_be_read_does_not_stop_the_arm() {
    let mut b = FrankaBackend::new(FakeFrankaIo::new(&scenario()), 50.0);
    b.io_mut().hand_lost = true;
    b.io_mut().run_robot(0.001);
    assert!(
        b.read_state(EPOCH_US).is_ok(),
        "the arm's state still reads"
    );
    assert!(b.gripper_state().is_err(), "the hand's error is the hand's");
}
