//! Demonstrating: the hand's path, its grip of the object and its wrist.

use super::*;

/// Demonstrates with the robot following the hand's aim exactly, except `sag` lower, and
/// returns the aim of every step.
fn demonstrate(p: &mut Person, sag: f64, steps: i64) -> Vec<DVec3> {
    let (w, hand) = (world(SimWorld::STATE_UPRIGHT), open_hand());
    let mut at = scene().start;
    let mut aims = Vec::new();
    for k in 0..steps {
        let r = robot(at - DVec3::Z * sag, DVec3::ZERO);
        let acts = step_seeing(p, (k + 1) * 10_000, &r, &w, &hand);
        if let Some(aim) = acts.hand.filter(|h| h.active) {
            at = DVec3::from_array(aim.target_position);
            aims.push(at);
        }
    }
    aims
}

#[test]
fn a_short_object_is_held_low_enough_for_the_palm_to_meet_it() {
    let t = Temperament::default();
    let grasp_z = |height: f64| {
        let s = Scene {
            object_height: height,
            ..scene()
        };
        let legs = demonstration_legs(&s, &t);
        legs[legs.iter().position(|l| l.then == Arrival::Close).unwrap()]
            .to
            .z
            - s.object.z
    };
    // A 20 cm bottle at half its height: the palm (5.4 cm above the fingertips) is 4.6 cm
    // below its top.
    assert!((grasp_z(0.20) - 0.10).abs() < 1e-12);
    // A 12 cm object at half its height would leave the palm 0.6 cm below its top, which the
    // arm's compliance lifts over it: lower, the palm 3 cm below the top.
    let z = grasp_z(0.12);
    assert!(
        (0.12 - (z + 0.054) - t.palm_overlap).abs() < 1e-12,
        "fingertips at {z}"
    );
    // A very short one is held no lower than its lower quarter.
    assert!((grasp_z(0.06) - 0.015).abs() < 1e-12);
}

#[test]
fn a_demonstration_goes_on_when_a_heavy_object_sags_the_arm_below_the_aim() {
    let legs = demonstration_legs(&scene(), &Temperament::default());
    let (first_leg_end, touch) = (legs[0].to, legs[1].to);
    // On the second leg the aim heads from the first waypoint to the touch point.
    let left_first_leg = |aims: &[DVec3]| {
        aims.iter()
            .any(|a| a.distance(touch) < first_leg_end.distance(touch) - 0.01)
    };
    // The first leg takes about 1.5 s at the demonstration's speed; give it 4 s.
    let mut p = person();
    let aims = demonstrate(&mut p, 0.0, 400);
    assert!(left_first_leg(&aims), "following the hand exactly");
    // 2 cm under the aim (a 900 g bottle on the 400 N/m hand): still goes on, after resting.
    let mut p = person();
    let aims = demonstrate(&mut p, 0.02, 400);
    assert!(left_first_leg(&aims), "sagging 2 cm");
    // Without the rest rule the person would wait for ever at the first waypoint.
    let mut p = Person::new(
        scene(),
        Temperament {
            sag_rest_s: f64::INFINITY,
            ..Temperament::default()
        },
        25,
        10,
    );
    let aims = demonstrate(&mut p, 0.02, 400);
    assert!(!left_first_leg(&aims));
}

#[test]
fn carrying_a_heavy_object_the_person_lifts_by_what_is_missing() {
    let aim = DVec3::new(0.5, 0.0, 0.25);
    // The arm hangs `sag` under whatever the hand commands; returns the commanded height.
    let carry = |p: &mut Person, sag: f64, state: i8, from_us: i64, seconds: f64| {
        let mut commanded = aim.z;
        for k in 0..(seconds * 100.0) as i64 {
            let mut acts = Acts {
                hand: Some(p.hand(from_us + k * 10_000, Some(aim))),
                ..Default::default()
            };
            let ee = aim.with_z(commanded - sag);
            p.holding = state == SimWorld::STATE_GRASPED;
            p.hold_up_the_load(from_us + k * 10_000, Some(ee), &mut acts);
            commanded = acts.hand.unwrap().target_position[2];
        }
        commanded
    };
    let mut p = person();
    let lifted = carry(&mut p, 0.02, SimWorld::STATE_GRASPED, 0, 2.0);
    assert!(
        (lifted - aim.z - 0.02).abs() < 0.001,
        "the robot reaches the aim: {lifted}"
    );
    // The weight has gone (released): the person relaxes within a second or two.
    let relaxed = carry(&mut p, 0.0, SimWorld::STATE_PLACED, 2_000_000, 2.0);
    assert!((relaxed - aim.z).abs() < 0.001, "{relaxed}");
    // Nobody lifts without bound.
    let mut p = person();
    let capped = carry(&mut p, 0.20, SimWorld::STATE_GRASPED, 0, 5.0);
    assert!(
        (capped - aim.z - Temperament::default().max_load_lift).abs() < 1e-9,
        "{capped}"
    );
}

#[test]
fn the_wrist_turns_the_closing_axis_across_the_way_in_by_the_smaller_turn() {
    let down = DQuat::from_xyzw(1.0, 0.0, 0.0, 0.0);
    for (approach, turn_deg) in [
        (DVec3::X, 0.0),
        (DVec3::NEG_X, 0.0),
        (DVec3::Y, 90.0),
        (DVec3::new(1.0, 1.0, -0.3), 45.0),
        (DVec3::new(-1.0, 1.0, 0.0), 45.0),
        (DVec3::new(-1.0, 0.2, 0.0), (0.2f64).atan().to_degrees()),
    ] {
        let w = Wrist::turning_for(down, approach);
        assert!(
            (w.turn().to_degrees() - turn_deg).abs() < 1e-6,
            "{approach}: {w:?}"
        );
        // The closing axis (the hand's y) lies across the way in, and the hand still points down.
        let across = (w.grip * DVec3::Y).dot(approach.with_z(0.0).normalize());
        assert!(across.abs() < 1e-9, "{approach}: {across}");
        assert!(((w.grip * DVec3::Z).z + 1.0).abs() < 1e-9);
    }
}

#[test]
fn coming_at_the_object_from_the_side_the_hand_turns_the_robot_first_where_it_stands() {
    // The start 20 cm beside the object along y: the way in is along y, a quarter turn.
    let mut s = scene();
    s.start = s.object.with_z(0.25) + DVec3::new(0.0, 0.2, 0.0);
    let mut p = Person::new(s, Temperament::default(), 25, 10);
    let (w, hand) = (world(SimWorld::STATE_UPRIGHT), open_hand());
    let down = [0.0, 1.0, 0.0, 0.0];
    let mut q = quat_wxyz(down);
    let (mut turned_at, mut moved_at) = (None, None);
    for k in 0..600 {
        let r = FrankaState {
            orientation: [q.w, q.x, q.y, q.z],
            ..robot(s.start, DVec3::ZERO)
        };
        let acts = step_seeing(&mut p, (k + 1) * 10_000, &r, &w, &hand);
        let Some(h) = acts.hand.filter(|h| h.active) else {
            continue;
        };
        let aim = DVec3::from_array(h.target_position);
        if aim.distance(s.start) > 1e-9 {
            moved_at.get_or_insert(k);
            break;
        }
        assert!(
            h.rotational_stiffness > 0.0,
            "the wrist holds the robot while turning"
        );
        // The robot follows the wrist exactly.
        q = quat_wxyz(h.target_orientation);
        if q.angle_between(Wrist::turning_for(quat_wxyz(down), DVec3::NEG_Y).grip) < 1e-6 {
            turned_at.get_or_insert(k);
        }
    }
    let (turned_at, moved_at) = (turned_at.unwrap(), moved_at.unwrap());
    assert!(
        turned_at < moved_at,
        "turned at step {turned_at}, moved at {moved_at}"
    );
    // A quarter turn at 90°/s takes 1 s.
    assert!((95..=110).contains(&turned_at), "{turned_at}");

    // From behind the object (the shipped set-up) no turn is needed: the hand moves at once
    // and never twists the robot.
    let mut p = person();
    let r = FrankaState {
        orientation: down,
        ..robot(scene().start, DVec3::ZERO)
    };
    let acts = step_seeing(&mut p, 10_000, &r, &w, &hand);
    let acts2 = step_seeing(&mut p, 20_000, &r, &w, &hand);
    for a in [acts, acts2] {
        if let Some(h) = a.hand {
            assert_eq!(h.rotational_stiffness, 0.0);
        }
    }
    assert!(matches!(p.stage, Stage::Demonstrate { .. }));
}
