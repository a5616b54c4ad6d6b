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
    let b = FrankaBackend::new(FakeFrankaIo::new(&scenario()));
    contract(b, |b, now| {
        b.read_state(now).unwrap();
        b.advance(now, 0.001).unwrap();
        b.io_mut().run_robot(0.001);
    });
}

#[test]
fn franka_backend_retunes_only_on_change_and_converts_wrenches() {
    let mut b = FrankaBackend::new(FakeFrankaIo::new(&scenario()));
    let s = b.read_state(0).unwrap();
    let a = Actuation {
        attractor_position: s.position,
        attractor_orientation: s.orientation,
        stiffness_translational: DVec3::splat(800.0),
        stiffness_rotational: DVec3::splat(20.0),
    };
    for _ in 0..50 {
        b.apply(&a).unwrap();
        b.advance(0, 0.001).unwrap();
        b.io_mut().run_robot(0.001);
    }
    assert_eq!(b.io().stiffness_calls, 1);
    b.io_mut().world.set_hand_force(DVec3::new(1.0, -2.0, 3.0));
    b.io_mut().run_robot(0.001);
    assert_eq!(
        b.read_state(0).unwrap().external_force,
        DVec3::new(1.0, -2.0, 3.0)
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
