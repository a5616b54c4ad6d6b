//! The end effector's impedance dynamics against the analytic second-order response.
mod common;

use common::{DT, act, down, empty};
use fluentpick_sim::{Actuation, World};
use glam::{DQuat, DVec3};

/// x(t) for a unit step of a second-order system with natural frequency w and damping ratio z.
fn step_response(w: f64, z: f64, t: f64) -> f64 {
    if (z - 1.0).abs() < 1e-9 {
        1.0 - (1.0 + w * t) * (-w * t).exp()
    } else if z < 1.0 {
        let wd = w * (1.0 - z * z).sqrt();
        1.0 - (-z * w * t).exp() * ((wd * t).cos() + z / (1.0 - z * z).sqrt() * (wd * t).sin())
    } else {
        let s = (z * z - 1.0).sqrt();
        let (r1, r2) = (-w * (z - s), -w * (z + s));
        1.0 - (r2 * (r1 * t).exp() - r1 * (r2 * t).exp()) / (r2 - r1)
    }
}

fn check_translation(k: f64, mass: f64, zeta: f64) {
    let mut s = empty();
    s.robot.mass = mass;
    s.robot.damping_ratio = zeta;
    let mut w = World::new(&s);
    let x0 = w.ee().position;
    let delta = DVec3::new(0.1, -0.05, 0.02);
    let omega = (k / mass).sqrt();
    let mut worst = 0.0f64;
    for i in 1..=1500 {
        w.step(DT, &act(x0 + delta, k));
        let t = i as f64 * DT;
        let expect = x0 + delta * step_response(omega, zeta, t);
        worst = worst.max((w.ee().position - expect).length());
    }
    // Semi-implicit Euler at 1 kHz: the error stays below 1.5 % of the step.
    assert!(
        worst < 0.015 * delta.length(),
        "K={k} m={mass} zeta={zeta}: worst error {worst}"
    );
    assert!((w.ee().position - (x0 + delta)).length() < 1e-3);
}

#[test]
fn translational_step_matches_analytic_second_order() {
    check_translation(600.0, 1.0, 1.0); // the authors' K_mean, critically damped
    check_translation(2000.0, 1.0, 1.0);
    check_translation(600.0, 2.5, 0.7); // underdamped, heavier
    check_translation(300.0, 1.0, 1.5); // overdamped
}

#[test]
fn rotational_step_matches_analytic_second_order() {
    let s = empty();
    let mut w = World::new(&s);
    let q0 = w.ee().orientation;
    let angle = 0.3;
    let target = DQuat::from_rotation_z(angle) * q0;
    let kr: f64 = 30.0;
    let omega = kr.sqrt();
    let mut worst = 0.0f64;
    for i in 1..=2000 {
        let a = Actuation {
            attractor_position: w.ee().position,
            attractor_orientation: target,
            stiffness_translational: DVec3::splat(600.0),
            stiffness_rotational: DVec3::splat(kr),
        };
        w.step(DT, &a);
        let t = i as f64 * DT;
        let got = (w.ee().orientation * q0.inverse()).to_scaled_axis().z;
        worst = worst.max((got - angle * step_response(omega, 1.0, t)).abs());
    }
    assert!(worst < 0.015 * angle, "worst {worst}");
}

#[test]
fn compliant_arm_follows_the_hand_and_table_stops_it() {
    let s = empty();
    let mut w = World::new(&s);
    let p0 = w.ee().position;
    // Zero stiffness: a 2 N push moves it freely (no damping at K = 0).
    w.set_hand_force(DVec3::new(2.0, 0.0, 0.0));
    for _ in 0..500 {
        w.step(DT, &Actuation::compliant(p0, down()));
    }
    let moved = w.ee().position.x - p0.x;
    assert!((moved - 0.5 * 2.0 * 0.25).abs() < 0.005, "moved {moved}");
    assert!((w.ee().external_force.x - 2.0).abs() < 1e-12);
    // Pressing down: the table holds the fingertips at its height.
    let mut w = World::new(&s);
    w.set_hand_force(DVec3::new(0.0, 0.0, -20.0));
    for _ in 0..2000 {
        w.step(DT, &act(w.ee().position, 0.0));
    }
    assert!(w.ee().position.z >= 0.0 && w.ee().position.z < 1e-9);
    assert!(w.ee().linear_velocity.z.abs() < 1e-9);
}

#[test]
fn non_finite_actuation_does_not_poison_the_state() {
    let s = empty();
    let mut w = World::new(&s);
    let bad = Actuation {
        attractor_position: DVec3::new(f64::NAN, 0.0, f64::INFINITY),
        attractor_orientation: DQuat::from_xyzw(f64::NAN, 0.0, 0.0, 0.0),
        stiffness_translational: DVec3::new(f64::NAN, -5.0, 1e300),
        stiffness_rotational: DVec3::splat(f64::NEG_INFINITY),
    };
    for _ in 0..100 {
        w.step(DT, &bad);
    }
    let e = w.ee();
    assert!(e.position.is_finite() && e.orientation.is_finite() && e.linear_velocity.is_finite());
}

#[test]
fn a_hand_spring_guides_the_compliant_arm_with_bounded_force() {
    let s = empty();
    let mut w = World::new(&s);
    let target = w.ee().position + DVec3::new(0.2, 0.1, -0.1);
    w.set_hand_spring(Some(fluentpick_sim::HandSpring::new(
        target, 200.0, 15.0, 1.0,
    )));
    let mut worst = 0.0f64;
    for _ in 0..3000 {
        w.step(DT, &Actuation::compliant(w.ee().position, down()));
        worst = worst.max(w.ee().external_force.length());
    }
    assert!((w.ee().position - target).length() < 2e-3);
    assert!(worst <= 15.0 + 1e-9, "force {worst}");
    w.set_hand_spring(None);
    w.step(DT, &Actuation::compliant(w.ee().position, down()));
    assert_eq!(w.ee().external_force, DVec3::ZERO);
}

#[test]
fn a_hand_twist_turns_the_compliant_arm_with_bounded_torque_and_a_bad_one_does_nothing() {
    use fluentpick_sim::{HandSpring, HandTwist};
    let s = empty();
    let mut w = World::new(&s);
    let at = w.ee().position;
    let target = DQuat::from_rotation_z(1.2) * down();
    let twist = HandTwist::new(target, 20.0, 5.0, s.robot.inertia);
    assert!(twist.is_some());
    w.set_hand_spring(Some(
        HandSpring::new(at, 400.0, 40.0, 1.0).with_twist(twist),
    ));
    let mut worst = 0.0f64;
    for _ in 0..4000 {
        w.step(DT, &Actuation::compliant(w.ee().position, down()));
        worst = worst.max(w.ee().external_torque.length());
    }
    assert!(w.ee().orientation.angle_between(target) < 1e-3);
    assert!(worst <= 5.0 + 1e-9, "torque {worst}");
    assert!(
        (w.ee().position - at).length() < 1e-3,
        "turned where it stands"
    );
    // No rotation, no stiffness: no twist.
    assert!(HandTwist::new(DQuat::from_xyzw(0.0, 0.0, 0.0, 0.0), 20.0, 5.0, 1.0).is_none());
    assert!(HandTwist::new(DQuat::from_xyzw(f64::NAN, 0.0, 0.0, 1.0), 20.0, 5.0, 1.0).is_none());
    assert!(HandTwist::new(target, 0.0, 5.0, 1.0).is_none());
    assert!(HandTwist::new(target, f64::NAN, 5.0, 1.0).is_none());
    // A hostile setting is held to a hand's.
    let t = HandTwist::new(target, 1e12, f64::INFINITY, 1.0).unwrap();
    assert_eq!(t.stiffness, fluentpick_sim::MAX_WRIST_STIFFNESS);
    assert_eq!(t.max_torque, 0.0, "a torque that is not finite gives none");
    let t = HandTwist::new(target, 1e12, 1e12, 1.0).unwrap();
    assert_eq!(t.max_torque, fluentpick_sim::MAX_WRIST_TORQUE);
}
