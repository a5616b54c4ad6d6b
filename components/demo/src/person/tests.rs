//! The teacher's rules one at a time, on hand-made sights.

use super::*;
use fluentpick_sim::scenario::quat_wxyz;

fn scene() -> Scene {
    Scene {
        object: DVec3::new(0.55, -0.30, 0.0),
        object_radius: 0.0325,
        object_height: 0.20,
        finger_length: 0.054,
        goal: DVec3::new(0.50, 0.30, 0.16),
        goal_half_extent: DVec3::new(0.10, 0.08, 0.06),
        start: DVec3::new(0.35, -0.30, 0.25),
    }
}

/// The default teacher, but judging sets of three hands-off trials: the trial rules are the
/// same for any count, and three show what a set's mean does.
fn person() -> Person {
    person_with(Temperament {
        trials: 3,
        ..Temperament::default()
    })
}

fn person_with(temper: Temperament) -> Person {
    let mut p = Person::new(scene(), temper, 25, 10);
    p.demo_time_s = 13.0;
    p
}

fn robot(p: DVec3, v: DVec3) -> FrankaState {
    FrankaState {
        position: p.to_array(),
        linear_velocity: v.to_array(),
        ..Default::default()
    }
}

fn world(state: i8) -> SimWorld {
    SimWorld {
        num_objects: 1,
        names: vec!["bottle".into()],
        positions: vec![scene().object.to_array()],
        orientations: vec![[1.0, 0.0, 0.0, 0.0]],
        states: vec![state],
        ..Default::default()
    }
}

/// Fingers shut on nothing.
fn closed_hand() -> GripperState {
    GripperState {
        width: 0.0,
        max_width: 0.08,
        ..Default::default()
    }
}

fn open_hand() -> GripperState {
    GripperState {
        width: 0.08,
        max_width: 0.08,
        ..Default::default()
    }
}

fn idle() -> MudsStatus {
    MudsStatus {
        phase: MudsStatus::PHASE_IDLE,
        ..Default::default()
    }
}

/// One step of the person seeing the robot, the world and the hand (no status).
fn step_seeing(
    p: &mut Person,
    now_us: i64,
    robot: &FrankaState,
    world: &SimWorld,
    gripper: &GripperState,
) -> Acts {
    p.step(
        now_us,
        &Sight {
            robot: Some(robot),
            world: Some(world),
            gripper: Some(gripper),
            status: None,
            episodes: &[],
        },
    )
}

fn press(acts: &Acts) -> i8 {
    acts.teleop.as_ref().map_or(Teleop::CMD_NONE, |t| t.command)
}

#[test]
fn the_object_goes_back_only_once_the_robot_rests_at_home() {
    let mut p = person();
    p.start_round(0);
    let (w_toppled, w_upright) = (
        world(SimWorld::STATE_TOPPLED),
        world(SimWorld::STATE_UPRIGHT),
    );
    let (hand, status) = (open_hand(), idle());
    let home = scene().start;
    let step = |p: &mut Person, t_ms: i64, v: f64, w: &SimWorld| {
        let r = robot(home, DVec3::new(v, 0.0, 0.0));
        p.step(
            t_ms * 1000,
            &Sight {
                robot: Some(&r),
                world: Some(w),
                gripper: Some(&hand),
                status: Some(&status),
                episodes: &[],
            },
        )
    };
    assert_eq!(
        press(&step(&mut p, 300, 0.3, &w_toppled)),
        Teleop::CMD_GO_TO_START
    );
    // Still coming home: the toppled object stays where it is.
    let a = step(&mut p, 1200, 0.2, &w_toppled);
    assert!(a.reset.is_none());
    // At rest at home: put it back, then wait for it to be standing before executing.
    let a = step(&mut p, 1300, 0.0, &w_toppled);
    assert!(a.reset.is_some());
    assert_eq!(
        press(&step(&mut p, 1500, 0.0, &w_upright)),
        Teleop::CMD_NONE
    );
    assert_eq!(
        press(&step(&mut p, 1700, 0.0, &w_toppled)),
        Teleop::CMD_NONE
    );
    assert_eq!(
        press(&step(&mut p, 1710, 0.0, &w_upright)),
        Teleop::CMD_EXECUTE
    );
    assert!(matches!(p.stage, Stage::Execute { .. }));
}

/// Drives the approach along +x at `speed` through `x0..` and returns (time, x, teleop) of
/// every step of an execution round.
fn approach(p: &mut Person, speed: f64) -> Vec<(i64, f64, Teleop)> {
    let (w, hand) = (world(SimWorld::STATE_UPRIGHT), open_hand());
    p.stage = Stage::Execute { since_us: 0 };
    let mut out = Vec::new();
    for k in 0..100 {
        let t_us = 400_000 + k * 10_000;
        let x = 0.30 + speed * (t_us - 400_000) as f64 * 1e-6;
        let r = robot(DVec3::new(x, -0.30, 0.10), DVec3::new(speed, 0.0, 0.0));
        let acts = step_seeing(p, t_us, &r, &w, &hand);
        out.push((t_us, x, acts.teleop.unwrap()));
    }
    out
}

#[test]
fn close_is_one_gesture_a_fixed_time_before_contact_at_the_speed_it_will_meet_the_object() {
    let mut p = person();
    let steps = approach(&mut p, 0.2);
    let presses: Vec<_> = steps.iter().filter(|s| s.2.gripper_step == -1).collect();
    assert_eq!(presses.len(), 2, "one gesture of two steps");
    // The touch point is the object's surface plus 12 mm: 0.5055 m. At 0.2 m/s, 0.5 s before
    // contact is 10 cm before it.
    let touch = 0.55 - (0.0325 + 0.012);
    let lead_s = (touch - presses[0].1) / 0.2;
    assert!(
        (0.45..=0.5).contains(&lead_s),
        "first press {lead_s} s before contact"
    );
    assert_eq!(presses[1].0 - presses[0].0, 100_000, "one press per 0.1 s");
    // Slower: the same time before contact, nearer.
    let mut p = person();
    let steps = approach(&mut p, 0.15);
    let first = steps.iter().find(|s| s.2.gripper_step == -1).unwrap();
    let lead_s = (touch - first.1) / 0.15;
    assert!(
        (0.45..=0.5).contains(&lead_s),
        "first press {lead_s} s before contact"
    );
    // Faster than the person lets the hand meet the object: they will slow it to the contact
    // speed, so they time the press at that speed, not 20 cm out at 0.4 m/s.
    let mut p = person();
    let steps = approach(&mut p, 0.4);
    let first = steps.iter().find(|s| s.2.gripper_step == -1).unwrap();
    let lead_s = (touch - first.1) / p.plan.contact_speed;
    assert!(
        (0.45..=0.5).contains(&lead_s),
        "first press {lead_s} s before contact at the contact speed"
    );
}

#[test]
fn hands_off_trials_decide_the_end_of_the_teaching() {
    let mut p = person();
    let placed = Some(SimWorld::STATE_PLACED);
    // A corrected round under 95 % of 3 s earns a trial; it gives no corrections at all.
    p.judge(placed, (2.8, 1.0), None);
    assert!(p.plan.trial && p.teaching());
    let steps = approach(&mut p, 0.2);
    assert!(steps.iter().all(|(_, _, t)| t.gamma_step == 0
        && t.gripper_step == 0
        && t.attractor_correction == [0.0; 3]));
    // One slow draw of the gripper's delay (3.05 s) does not end the trials: the targets are
    // about the mean (2.83 s over these three, under 3 s).
    for t in [3.05, 2.7] {
        p.judge(placed, (t, 0.0), None);
        assert!(p.plan.trial && p.teaching());
    }
    p.judge(placed, (2.75, 0.0), None);
    assert!(!p.teaching(), "trusted alone");
    assert_eq!(p.teaching_rounds(), 4);
}

#[test]
fn the_default_teacher_trusts_two_hands_off_trials_in_a_row() {
    let mut p = person_with(Temperament::default());
    let placed = Some(SimWorld::STATE_PLACED);
    p.judge(placed, (2.8, 1.0), None);
    p.judge(placed, (2.9, 0.0), None);
    assert!(p.plan.trial && p.teaching(), "one trial is not a set");
    p.judge(placed, (2.95, 0.0), None);
    assert!(!p.teaching(), "two in a row inside the targets end it");
    assert_eq!(p.teaching_rounds(), 3);
    // One over the targets puts the person in doubt: a third, and the mean of the three
    // (3.02 s here) sends them back to correcting.
    let mut p = person_with(Temperament::default());
    p.judge(placed, (2.8, 1.0), None);
    p.judge(placed, (3.05, 0.0), None);
    p.judge(placed, (2.9, 0.0), None);
    assert!(p.plan.trial && p.teaching(), "in doubt, two are not enough");
    p.judge(placed, (3.1, 0.0), None);
    assert!(p.teaching() && !p.plan.trial && p.plan.speed_up);
}

#[test]
fn after_a_failed_trial_the_person_wants_one_more_in_a_row() {
    let mut p = person_with(Temperament::default());
    let placed = Some(SimWorld::STATE_PLACED);
    p.judge(placed, (2.8, 1.0), None);
    // The trial fails: the object fell over.
    p.judge(Some(SimWorld::STATE_TOPPLED), (1.5, 0.0), None);
    assert!(p.teaching() && !p.plan.trial && p.plan.trial_failed);
    p.judge(placed, (2.8, 1.0), None);
    for t in [2.7, 2.8] {
        p.judge(placed, (t, 0.0), None);
        assert!(p.teaching(), "two are no longer enough");
    }
    p.judge(placed, (2.75, 0.0), None);
    assert!(!p.teaching(), "three in a row are");
}

#[test]
fn three_trials_whose_mean_is_slow_send_the_teacher_back() {
    let mut p = person();
    let placed = Some(SimWorld::STATE_PLACED);
    p.judge(placed, (2.7, 1.0), None);
    // Each within 10 % of 3 s, but their mean (3.05 s) over it: back to correcting, faster.
    for t in [3.0, 3.08, 3.07] {
        p.judge(placed, (t, 0.0), None);
    }
    assert!(p.teaching() && !p.plan.trial && p.plan.speed_up);
    // A failed trial starts the count again: the next three are judged on their own.
    p.judge(placed, (2.7, 1.0), None);
    p.judge(placed, (2.6, 0.0), None);
    p.judge(Some(SimWorld::STATE_TOPPLED), (2.6, 0.0), None);
    assert!(p.teaching() && !p.plan.trial);
    p.judge(placed, (2.7, 1.0), None);
    for t in [2.8, 2.8] {
        p.judge(placed, (t, 0.0), None);
        assert!(p.teaching());
    }
    p.judge(placed, (2.8, 0.0), None);
    assert!(!p.teaching());
}

#[test]
fn a_corrected_round_alone_never_ends_the_teaching() {
    let mut p = person();
    for _ in 0..3 {
        p.judge(Some(SimWorld::STATE_PLACED), (2.0, 1.0), None);
        assert!(p.teaching());
        // The trial fails: the object fell over.
        p.judge(Some(SimWorld::STATE_TOPPLED), (2.0, 0.0), None);
        assert!(p.teaching() && p.plan.slow_down_near_object);
    }
}

/// A teacher who gives up at the round limit instead of starting over.
fn no_restarts() -> Temperament {
    Temperament {
        restarts: 0,
        ..Temperament::default()
    }
}

#[test]
fn the_round_limit_holds_even_when_the_last_round_earns_a_trial() {
    let mut p = Person::new(scene(), no_restarts(), 3, 10);
    p.demo_time_s = 13.0;
    let placed = Some(SimWorld::STATE_PLACED);
    p.judge(Some(SimWorld::STATE_TOPPLED), (2.0, 1.0), None);
    p.judge(placed, (2.7, 1.0), None);
    // The second trial would come after the limit: the teaching ends at three rounds.
    p.judge(placed, (2.9, 0.0), None);
    assert!(!p.teaching());
    assert_eq!(p.teaching_rounds(), 3);
    // A good corrected round as the last allowed one ends it too, with no trial after it.
    let mut p = Person::new(scene(), no_restarts(), 2, 10);
    p.demo_time_s = 13.0;
    p.judge(Some(SimWorld::STATE_TOPPLED), (2.0, 1.0), None);
    p.judge(placed, (2.7, 1.0), None);
    assert!(!p.teaching() && !p.plan.trial);
    assert_eq!(p.teaching_rounds(), 2);
}

#[test]
fn at_the_round_limit_the_person_starts_over_once_with_a_new_demonstration() {
    let mut p = Person::new(scene(), Temperament::default(), 2, 10);
    p.demo_time_s = 13.0;
    let toppled = Some(SimWorld::STATE_TOPPLED);
    p.judge(toppled, (2.0, 1.0), None);
    p.plan.close_lead_s = 0.3;
    p.plan.contact_speed = 0.1;
    p.plan.speed_up = false;
    p.judge(toppled, (2.0, 1.0), None);
    // Still teaching, with a fresh plan but what was learned of the object and the gripper.
    assert!(p.teaching());
    assert_eq!(p.demonstrations(), 2);
    assert!(p.plan.speed_up);
    assert_eq!((p.plan.close_lead_s, p.plan.contact_speed), (0.3, 0.1));
    // The next round: home, the object put back, then a demonstration instead of an execution.
    p.start_round(0);
    let (w, hand, status) = (world(SimWorld::STATE_UPRIGHT), open_hand(), idle());
    let home = robot(scene().start, DVec3::ZERO);
    let mut presses = Vec::new();
    for t_ms in (300..2000).step_by(10) {
        let a = p.step(
            t_ms * 1000,
            &Sight {
                robot: Some(&home),
                world: Some(&w),
                gripper: Some(&hand),
                status: Some(&status),
                episodes: &[],
            },
        );
        presses.push(press(&a));
    }
    assert!(presses.contains(&Teleop::CMD_RECORD_START), "{presses:?}");
    assert!(!presses.contains(&Teleop::CMD_EXECUTE));
    assert!(matches!(
        p.stage,
        Stage::Demonstrate { .. } | Stage::Turn { .. }
    ));
    // The new demonstration gets the limit's rounds again; at its end there is no third.
    p.judge(toppled, (2.0, 1.0), None);
    assert!(p.teaching());
    p.judge(toppled, (2.0, 1.0), None);
    assert!(!p.teaching());
    assert_eq!((p.teaching_rounds(), p.demonstrations()), (4, 2));
}

#[test]
fn a_person_adapting_taught_policies_never_starts_over() {
    let mut p = Person::adapting_taught(scene(), Temperament::default(), 1, 10, 13.0);
    p.judge(Some(SimWorld::STATE_TOPPLED), (2.0, 1.0), None);
    assert!(!p.teaching());
    assert_eq!(p.demonstrations(), 1);
}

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
fn holding_the_object_down_at_the_shelf_the_person_presses_open() {
    let shelf = scene().shelf_height();
    let open_pressed_moving = |base_above_shelf: f64, v: DVec3| {
        let mut p = person();
        p.this_round.grasped_seen = true;
        p.holding = true;
        let object = scene().goal.with_z(shelf + base_above_shelf);
        let mut teleop = p.teleop(1_000_000, true);
        let hand = object + DVec3::Z * 0.1;
        if v == DVec3::ZERO {
            p.this_round.still_since_us = Some(0);
        }
        p.correct(1_000_000, hand, v, Some(object), &mut teleop);
        teleop.gripper_step
    };
    let down = DVec3::NEG_Z * 0.1;
    let open_pressed = |base_above_shelf: f64| open_pressed_moving(base_above_shelf, down);
    assert_eq!(open_pressed(0.005), 1);
    assert_eq!(open_pressed(0.0), 1, "standing on the board");
    assert_eq!(open_pressed(-0.03), 0, "carried in under the board");
    assert_eq!(open_pressed(0.05), 0, "still coming down to the shelf");
    // Held still where the demonstration let it go (3 cm above the board), or near it: let
    // go there. Still far above it, or beside the shelf: not.
    let still = DVec3::ZERO;
    assert_eq!(
        open_pressed_moving(0.03, still),
        1,
        "at rest where it was let go"
    );
    assert_eq!(
        open_pressed_moving(0.04, still),
        1,
        "at rest 1 cm above that"
    );
    assert_eq!(
        open_pressed_moving(0.05, still),
        0,
        "at rest 2 cm above it: not yet"
    );
    assert_eq!(open_pressed_moving(0.10, still), 0, "at rest far above it");
    // Still coming down (faster than the 1 cm/s a person calls standing still): not yet.
    assert_eq!(
        open_pressed_moving(0.03, DVec3::NEG_Z * 0.015),
        0,
        "coming down to it"
    );
}

#[test]
fn an_object_knocked_over_on_the_way_in_teaches_a_gentler_approach() {
    let see_it_fall = |p: &mut Person, speed: f64| {
        p.this_round.toppled_seen = false;
        p.stage = Stage::Execute { since_us: 0 };
        // Still descending a little: only the speed along the table pushes the object.
        let r = robot(scene().object, DVec3::new(speed, 0.0, -0.1));
        let w = world(SimWorld::STATE_TOPPLED);
        step_seeing(p, 500_000, &r, &w, &open_hand());
    };
    // Near the object at `speed`, speeding up: which way does the person press γ?
    let gamma_near = |p: &mut Person, speed: f64| {
        p.plan.speed_up = true;
        p.plan.slow_down_near_object = false;
        p.last_gamma_press_us = 0;
        let grasp_point = p.legs[p.leg_of(Arrival::Close)].to;
        let mut teleop = p.teleop(1_000_000, true);
        let hand = grasp_point - DVec3::X * 0.05;
        let v = DVec3::X * speed;
        p.correct(1_000_000, hand, v, None, &mut teleop);
        teleop.gamma_step
    };
    let mut p = person();
    assert_eq!(gamma_near(&mut p, 0.16), 1, "at first 0.16 m/s is creeping");
    // A fast knock teaches nothing new: the person already meets it slower than that.
    see_it_fall(&mut p, 0.5);
    assert_eq!(p.plan.contact_speed, Temperament::default().contact_speed);
    see_it_fall(&mut p, 0.18);
    assert!((p.plan.contact_speed - 0.8 * 0.18).abs() < 1e-12);
    assert_eq!(gamma_near(&mut p, 0.16), -1, "now 0.16 m/s is rushing");
    assert_eq!(gamma_near(&mut p, 0.10), 1, "and 0.10 m/s creeping");
    // Falling after the grasp (set down badly) says nothing about the approach.
    p.this_round.grasped_seen = true;
    see_it_fall(&mut p, 0.06);
    assert!((p.plan.contact_speed - 0.8 * 0.18).abs() < 1e-12);
    // Never slower than the slowest approach the person will make.
    p.this_round.grasped_seen = false;
    see_it_fall(&mut p, 0.01);
    assert_eq!(
        p.plan.contact_speed,
        Temperament::default().min_contact_speed
    );
}

#[test]
fn the_hand_is_hurried_in_until_near_the_object_and_braked_from_farther_out() {
    // Speeding up, the hand `from` the taught grasp point coming at it at `speed`: which way
    // does the person press γ? (Contact speed 0.25 m/s; gentle within 5 cm, braking within 8.)
    let gamma_of = |mut p: Person, from: f64, speed: f64| {
        p.plan.speed_up = true;
        let grasp_point = p.legs[p.leg_of(Arrival::Close)].to;
        let mut teleop = p.teleop(1_000_000, true);
        let hand = grasp_point - DVec3::X * from;
        p.correct(1_000_000, hand, DVec3::X * speed, None, &mut teleop);
        teleop.gamma_step
    };
    let gamma_at = |from: f64, speed: f64| gamma_of(person(), from, speed);
    let t = Temperament::default();
    assert!(t.gentle_radius < 0.065 && 0.065 < t.braking_radius);
    // Between the two: hurried while under the contact speed, braked above it.
    assert_eq!(gamma_at(0.065, 0.22), 1, "hurried in");
    assert_eq!(gamma_at(0.065, 0.30), -1, "braked");
    // Within the gentle radius: left alone just under the contact speed.
    assert_eq!(gamma_at(0.03, 0.22), 0, "gentle");
    assert_eq!(gamma_at(0.03, 0.30), -1, "braked");
    // Beyond the braking radius: not braked, however fast.
    assert_eq!(gamma_at(0.12, 0.30), 1, "still on its way");
    // Adapting policies taught before to a moved object, the whole braking radius is gentle.
    let adapting = || Person::adapting_taught(scene(), Temperament::default(), 25, 10, 13.0);
    assert_eq!(gamma_of(adapting(), 0.065, 0.22), 0, "adapting: gentle");
    assert_eq!(gamma_of(adapting(), 0.065, 0.30), -1, "adapting: braked");
    // A model whose braking radius is inside its gentle radius is refused.
    let bad = Temperament {
        braking_radius: 0.04,
        ..Temperament::default()
    };
    let err = bad.validate("teacher.toml").unwrap_err().to_string();
    assert!(err.contains("braking_radius"), "{err}");
}

#[test]
fn fingers_closing_well_before_contact_get_an_open_press() {
    // The approach of `approach` (along +x at 0.1 m/s), with the fingers seen closing already.
    let presses_at = |x0: f64| {
        let mut p = person();
        p.stage = Stage::Execute { since_us: 0 };
        let w = world(SimWorld::STATE_UPRIGHT);
        let closing = GripperState {
            width: 0.07,
            moving: true,
            ..open_hand()
        };
        let mut opens = 0;
        for k in 0..30 {
            let x = x0 + 0.001 * k as f64;
            let r = robot(DVec3::new(x, -0.30, 0.10), DVec3::new(0.1, 0.0, 0.0));
            let acts = step_seeing(&mut p, 1_000_000 + k * 10_000, &r, &w, &closing);
            opens += i32::from(acts.teleop.unwrap().gripper_step == 1);
        }
        opens
    };
    // The touch point is 0.5055 m: from 0.40 m the object is 1 s away, so the fingers are early:
    // one gesture of two presses, 0.1 s apart, however long they go on closing.
    assert_eq!(presses_at(0.40), 2);
    // From 0.49 m it is 0.15 s away: the fingers will still be wide enough; no press.
    assert_eq!(presses_at(0.49), 0);
}

#[test]
fn an_object_pushed_far_along_is_still_the_object_not_the_transfer() {
    // Speeding up along the transfers, the person presses γ+ away from the object. Pushed
    // 12 cm past where it was taught (a heavy bottle slides), it is still the object: no γ+.
    let mut p = person();
    p.plan.speed_up = true;
    let grasp_point = p.legs[p.leg_of(Arrival::Close)].to;
    let object = scene().object + DVec3::X * 0.12;
    let hand = grasp_point + DVec3::X * 0.12;
    let mut teleop = p.teleop(1_000_000, true);
    p.correct(1_000_000, hand, DVec3::X * 0.1, Some(object), &mut teleop);
    assert_eq!(teleop.gamma_step, 0);
    // The same speed on the transfer, far from it, earns a press.
    let mut teleop = p.teleop(2_000_000, true);
    p.correct(
        2_000_000,
        grasp_point - DVec3::X * 0.2,
        DVec3::X * 0.1,
        Some(scene().object),
        &mut teleop,
    );
    assert_eq!(teleop.gamma_step, 1);
}

#[test]
fn pushing_the_object_along_the_person_keeps_the_push_slow() {
    let mut p = person();
    p.plan.speed_up = true;
    let object = scene().object;
    // The palm against the bottle (its centre 4.3 cm ahead).
    let hand = DVec3::new(object.x - 0.043, object.y, 0.10);
    let push = |p: &mut Person, t_s: i64, speed: f64| {
        let mut teleop = p.teleop(t_s * 1_000_000, true);
        p.correct(
            t_s * 1_000_000,
            hand,
            DVec3::X * speed,
            Some(object),
            &mut teleop,
        );
        teleop
    };
    // Touching but the object not yet sliding: 8 cm/s is a gentle contact, no press.
    assert_eq!(push(&mut p, 1, 0.08).gamma_step, 0);
    // Sliding along at 8 cm/s: by the time the fingers close it is far past its place.
    p.sliding = true;
    assert_eq!(push(&mut p, 2, 0.08).gamma_step, -1);
    // At 4 cm/s it may go on; slower than 3 cm/s the person pushes the stick on, never γ+
    // (it would spread back along the approach).
    let t = push(&mut p, 3, 0.04);
    assert_eq!((t.gamma_step, t.attractor_correction), (0, [0.0; 3]));
    let t = push(&mut p, 4, 0.01);
    assert_eq!(t.gamma_step, 0);
    // Gently: a firm push this near knocks a light object over.
    assert!(
        (t.attractor_correction[0] - p.temper.nudge_strength).abs() < 1e-12,
        "{t:?}"
    );
    assert!(p.temper.nudge_strength < p.temper.push_strength);
    // Held: this is the transfer now, sped up rather than held back.
    p.this_round.grasped_seen = true;
    let t = push(&mut p, 5, 0.08);
    assert_eq!((t.gamma_step, t.attractor_correction), (1, [0.0; 3]));
}

#[test]
fn a_robot_at_rest_short_of_the_object_is_nudged_on() {
    let mut p = person();
    let grasp_point = p.legs[p.leg_of(Arrival::Close)].to;
    // The stick the person gives at `at`, moving at `v`.
    let stick = |p: &mut Person, t_s: i64, at: DVec3, v: DVec3| {
        let mut teleop = p.teleop(t_s * 1_000_000, true);
        p.correct(t_s * 1_000_000, at, v, None, &mut teleop);
        DVec3::from_array(teleop.attractor_correction)
    };
    let short = grasp_point - DVec3::new(0.12, 0.0, -0.03);
    let u = stick(&mut p, 1, short, DVec3::X * 0.005);
    let toward = (grasp_point - short).normalize();
    assert!(
        (u - toward * p.temper.nudge_strength).length() < 1e-12,
        "{u}"
    );
    // Moving on its own, it is left alone.
    assert_eq!(stick(&mut p, 2, short, DVec3::X * 0.1), DVec3::ZERO);
    // At rest near it, but not yet touching it (4 cm short of the grasp point): nudged on too.
    let near = grasp_point - p.approach_direction() * 0.04;
    let u = stick(&mut p, 3, near, DVec3::ZERO);
    assert!(
        (u - p.approach_direction() * p.temper.nudge_strength).length() < 1e-9,
        "{u}"
    );
    // Where γ does nothing the stick is all the person has: the full push.
    p.gamma_works = false;
    let u = stick(&mut p, 4, near, DVec3::ZERO);
    assert!(
        (u - p.approach_direction() * p.temper.push_strength).length() < 1e-9,
        "{u}"
    );
}

#[test]
fn after_the_grasp_a_robot_at_rest_short_of_the_end_is_pushed_on_there() {
    let mut p = person();
    p.this_round.grasped_seen = true;
    let correct = |p: &mut Person, at: DVec3, v: DVec3, object: DVec3| {
        let mut teleop = p.teleop(1_000_000, true);
        p.correct(1_000_000, at, v, Some(object), &mut teleop);
        DVec3::from_array(teleop.attractor_correction)
    };
    // Let go, resting 6 cm short of where the demonstration ended: pushed on toward it.
    let end = p.demonstration_end();
    let short = end - DVec3::X * 0.06;
    let u = correct(&mut p, short, DVec3::ZERO, short + DVec3::X * 0.05);
    assert!(
        (u - DVec3::X * p.temper.push_strength).length() < 1e-12,
        "{u}"
    );
    // Resting where the execution does not count as arrived (2 cm from the end): pushed on.
    let tolerance = fluentpick_attractor::AttractorConfig::default().goal_tolerance_m;
    let unarrived = end - DVec3::X * (tolerance + 0.002);
    let u = correct(&mut p, unarrived, DVec3::ZERO, unarrived);
    assert!(
        (u - DVec3::X * p.temper.push_strength).length() < 1e-9,
        "{u}"
    );
    // Within `short_of_end` of it, or still moving: left alone.
    let near = end - DVec3::X * 0.5 * p.temper.short_of_end;
    assert_eq!(correct(&mut p, near, DVec3::ZERO, near), DVec3::ZERO);
    assert_eq!(correct(&mut p, short, DVec3::X * 0.1, short), DVec3::ZERO);
    // Still holding the object, at rest before the shelf: pushed on to where it was let go.
    p.holding = true;
    let before = p.place() - DVec3::Y * 0.1;
    let u = correct(&mut p, before, DVec3::ZERO, before);
    assert!(
        u.y > 0.0 && (u.length() - p.temper.push_strength).abs() < 1e-12,
        "{u}"
    );
    // ... but not once the object is down at the shelf (the person lets go there).
    let (g, board) = (scene().goal, scene().shelf_height());
    let down = g.with_z(board + 0.005);
    let mut teleop = p.teleop(2_000_000, true);
    p.correct(
        2_000_000,
        down + DVec3::Z * 0.1,
        DVec3::ZERO,
        Some(down),
        &mut teleop,
    );
    assert_eq!(teleop.attractor_correction, [0.0; 3]);
}

#[test]
fn rounds_that_stop_getting_faster_settle_the_speed_the_trials_are_judged_by() {
    let mut p = person();
    let placed = Some(SimWorld::STATE_PLACED);
    // A slow gripper: the rounds stall above the 2.85 s the targets ask for.
    for t in [4.0, 3.5, 3.45, 3.5] {
        p.judge(placed, (t, 1.0), None);
        assert!(!p.plan.trial, "still getting faster at {t} s");
    }
    assert_eq!(p.plan.settled_s, None);
    // The third round in a row no faster than 3.5 s by 0.1 s: settled at their mean.
    p.judge(placed, (3.42, 1.0), None);
    let settled = p.plan.settled_s.expect("settled");
    assert!(
        (settled - (3.45 + 3.5 + 3.42) / 3.0).abs() < 1e-12,
        "{settled}"
    );
    assert!(p.plan.trial, "trials next");
    // Trials within 10 % of it end the teaching.
    for t in [3.6, 3.7, 3.65] {
        assert!(p.teaching());
        p.judge(placed, (t, 0.0), None);
    }
    assert!(!p.teaching());
}

#[test]
fn the_plateau_is_judged_on_the_motion_not_on_the_wait_for_the_fingers() {
    let mut p = person();
    let placed = Some(SimWorld::STATE_PLACED);
    // (execution time, how long the hand pushed the object waiting for the fingers), s: the
    // gripper's delay scatters the times by half a second, the motion (the rest) is 3.0 s in
    // every round after the first.
    for (i, (t, pushed)) in [(4.0, 0.4), (3.5, 0.5), (3.0, 0.0), (3.7, 0.7), (3.4, 0.4)]
        .into_iter()
        .enumerate()
    {
        p.this_round.pushed_since_us = Some(1_000_000);
        p.this_round.held_since_us = Some(1_000_000 + (pushed * 1e6) as i64);
        p.judge(placed, (t, 1.0), None);
        // The 3.0 s round, half a second quicker than the one before, is no quicker a motion.
        assert_eq!(p.plan.settled_s.is_some(), i == 4, "round {i}");
    }
    let settled = p.plan.settled_s.expect("settled");
    assert!(
        (settled - (3.0 + 3.7 + 3.4) / 3.0).abs() < 1e-12,
        "{settled}"
    );
    assert!(p.plan.trial, "trials next");
}

#[test]
fn a_failed_round_says_nothing_of_the_speed() {
    let mut p = person();
    // Too slow: speed up next round ...
    p.judge(Some(SimWorld::STATE_PLACED), (5.0, 1.0), None);
    assert!(p.plan.speed_up);
    // ... and after a round that ended 1.1 s in, the object knocked over, still: its time
    // is not a speed.
    p.judge(Some(SimWorld::STATE_TOPPLED), (1.1, 0.2), None);
    assert!(p.plan.speed_up && p.plan.slow_down_near_object);
    // Fast enough: no more speed-up, and a trial that then fails, slowly, changes nothing ...
    p.judge(Some(SimWorld::STATE_PLACED), (2.5, 1.0), None);
    assert!(p.plan.trial && !p.plan.speed_up);
    p.judge(Some(SimWorld::STATE_DROPPED), (6.0, 0.0), None);
    assert!(!p.plan.trial && !p.plan.speed_up);
    // ... while a trial that succeeds slowly does.
    p.judge(Some(SimWorld::STATE_PLACED), (2.5, 1.0), None);
    p.judge(Some(SimWorld::STATE_PLACED), (3.5, 0.0), None);
    assert!(!p.plan.trial && p.plan.speed_up);
    // Where γ does nothing the hurry is the stick, which speeds the way in too: after a
    // topple, no hurry until a round succeeds.
    p.gamma_works = false;
    p.judge(Some(SimWorld::STATE_TOPPLED), (1.1, 0.2), None);
    assert!(!p.plan.speed_up);
    p.judge(Some(SimWorld::STATE_PLACED), (5.0, 1.0), None);
    assert!(p.plan.speed_up);
}

#[test]
fn a_second_set_of_trials_no_faster_than_the_first_ends_a_settled_teaching() {
    let mut p = person();
    let placed = Some(SimWorld::STATE_PLACED);
    for t in [3.5, 3.45, 3.5, 3.42] {
        p.judge(placed, (t, 1.0), None);
    }
    assert!(p.plan.trial);
    // Hands-off clearly slower than the settled speed: back to correcting ...
    for t in [4.0, 4.1, 4.0] {
        p.judge(placed, (t, 0.0), None);
    }
    assert!(p.teaching() && !p.plan.trial);
    // ... and after another corrected round, a set no faster than that one ends it.
    p.judge(placed, (3.45, 1.0), None);
    assert!(p.plan.trial);
    for t in [4.1, 4.0, 4.0] {
        assert!(p.teaching());
        p.judge(placed, (t, 0.0), None);
    }
    assert!(!p.teaching());
}

#[test]
fn one_trial_plainly_slower_than_the_targets_ends_the_trials() {
    let mut p = person();
    let placed = Some(SimWorld::STATE_PLACED);
    p.judge(placed, (2.8, 1.0), None);
    assert!(p.plan.trial);
    // 3.4 s is more than 10 % over the 3 s aimed at: no second trial.
    p.judge(placed, (3.4, 0.0), None);
    assert!(p.teaching() && !p.plan.trial && p.plan.speed_up);
    assert!(p.plan.trial_times_s.is_empty());
    // After a fast one too: two trials are not a set, whatever their mean (2.9 s here).
    p.judge(placed, (2.8, 1.0), None);
    p.judge(placed, (2.4, 0.0), None);
    assert!(p.plan.trial);
    p.judge(placed, (3.4, 0.0), None);
    assert!(p.teaching() && !p.plan.trial, "ended on two trials");
}

#[test]
fn standing_against_the_object_with_gamma_at_its_floor_earns_one_gamma_press() {
    let mut p = person();
    p.sliding = true;
    let object = scene().object;
    let hand = DVec3::new(object.x - 0.043, object.y, 0.10);
    let stand = |p: &mut Person, t_s: i64| {
        let mut teleop = p.teleop(t_s * 1_000_000, true);
        p.correct(
            t_s * 1_000_000,
            hand,
            DVec3::X * 0.004,
            Some(object),
            &mut teleop,
        );
        teleop.gamma_step
    };
    // γ still has room: the stick push is the person's answer, not γ.
    p.gamma_shown = 0.3;
    assert_eq!(stand(&mut p, 1), 0);
    // As low as it goes: one γ+, and only one this round.
    p.gamma_shown = 0.1;
    assert_eq!(stand(&mut p, 2), 1);
    assert_eq!(stand(&mut p, 3), 0);
    // Not once the fingers are closing: the pick is about to happen.
    p.this_round.unstuck_pressed = false;
    p.this_round.fingers_seen_closing = true;
    assert_eq!(stand(&mut p, 4), 0);
}

#[test]
fn the_miss_points_from_the_carried_object_to_where_it_can_be_let_down() {
    let p = person();
    let (g, h) = (scene().goal, scene().goal_half_extent);
    let board = scene().shelf_height();
    let over = g.with_z(board + 0.03);
    assert_eq!(p.miss(over), DVec3::ZERO, "over the board, low enough");
    // Past the far edge in y (the region shrunk by the 2 cm margin): back, and nothing else.
    let past = over + DVec3::Y * (h.y + 0.01);
    let m = p.miss(past);
    assert!((m.y + 0.03).abs() < 1e-9 && m.x == 0.0 && m.z == 0.0, "{m}");
    // Coming in from outside lower than the board plus the clearance: up too.
    let low = DVec3::new(g.x, g.y - h.y - 0.05, board - 0.02);
    let m = p.miss(low);
    assert!(m.y > 0.0 && (m.z - 0.035).abs() < 1e-9, "{m}");
    // Under the board already: not lifted into it.
    assert_eq!(p.miss(g.with_z(board - 0.03)), DVec3::ZERO);
    // Over the region but above its top: down to the top less the margin.
    let high = g.with_z(g.z + h.z + 0.1);
    assert!((p.miss(high).z + 0.12).abs() < 1e-9);
}

#[test]
fn a_release_after_the_motion_ended_is_where_the_object_was_let_go() {
    // A slow gripper opens once the execution is over, while the person watches the object
    // settle: that release counts as the round's, and is steered away from next round.
    let board = scene().shelf_height();
    let (g, h) = (scene().goal, scene().goal_half_extent);
    let held = g.with_z(board + 0.03) - DVec3::X * (h.x + 0.03);
    let mut p = person();
    p.this_round.grasped_seen = true;
    p.stage = Stage::Settle {
        since_us: 0,
        episode: (2.5, 1.0),
    };
    let at_rest = robot(held + DVec3::Z * 0.1, DVec3::ZERO);
    let mut carried = world(SimWorld::STATE_GRASPED);
    carried.positions[0] = held.to_array();
    step_seeing(&mut p, 100_000, &at_rest, &carried, &open_hand());
    assert!(p.holding && matches!(p.stage, Stage::Settle { .. }));
    let mut fallen = world(SimWorld::STATE_DROPPED);
    fallen.positions[0] = (held.with_z(0.0)).to_array();
    step_seeing(&mut p, 200_000, &at_rest, &fallen, &open_hand());
    assert_eq!(
        p.records().last().map(|r| r.outcome),
        Some(Outcome::Dropped)
    );
    assert_eq!(p.plan.steer_near, Some(held));
}

#[test]
fn a_release_off_the_board_is_steered_near_there_next_round_and_only_then() {
    let board = scene().shelf_height();
    let (g, h) = (scene().goal, scene().goal_half_extent);
    // 4 cm past the edge: 6 cm outside the region shrunk by the margin.
    let released = g.with_z(board + 0.03) + DVec3::Y * (h.y + 0.04);
    let correction_at = |p: &mut Person, object: DVec3| {
        p.this_round.grasped_seen = true;
        p.holding = true;
        let mut teleop = p.teleop(1_000_000, true);
        // Carried along at a steady speed (at rest, it would be pushed on to the place).
        p.correct(
            1_000_000,
            object + DVec3::Z * 0.1,
            DVec3::Y * 0.2,
            Some(object),
            &mut teleop,
        );
        DVec3::from_array(teleop.attractor_correction)
    };
    // Let go past the edge: dropped. Next round, carried near there, it is pushed back over.
    let mut p = person();
    p.this_round.released_at = Some(released);
    p.judge(Some(SimWorld::STATE_DROPPED), (3.5, 1.0), None);
    assert_eq!(p.plan.steer_near, Some(released));
    let push = correction_at(&mut p, released);
    assert!(push.y < 0.0 && push.x == 0.0, "{push}");
    assert!(
        (push.length() - p.temper.push_strength).abs() < 1e-9,
        "full push 4 cm off"
    );
    // Nearer the edge, a smaller push; far from that point, none.
    let nearer = correction_at(&mut p, released - DVec3::Y * 0.04);
    assert!(
        nearer.y < 0.0 && nearer.length() < push.length(),
        "{nearer}"
    );
    assert_eq!(
        correction_at(&mut p, scene().object.with_z(0.05)),
        DVec3::ZERO
    );
    // A round that let it go well over the board ends the steering.
    p.this_round.released_at = Some(g.with_z(board + 0.03));
    p.judge(Some(SimWorld::STATE_PLACED), (3.5, 1.0), None);
    assert_eq!(p.plan.steer_near, None);
    // Without a bad release, a carried object is never steered.
    let mut fresh = person();
    assert_eq!(correction_at(&mut fresh, released), DVec3::ZERO);
}

#[test]
fn a_person_executing_taught_policies_neither_demonstrates_nor_corrects() {
    let mut p = Person::executing_taught(scene(), Temperament::default(), 2, false);
    assert!(!p.teaching() && !p.finished());
    assert!(matches!(p.stage, Stage::Prepare { .. }));
    assert!(p.demo_time_s().is_nan());
    // Each judged execution counts down; two end it, with no teaching round recorded.
    for _ in 0..2 {
        p.judge(Some(SimWorld::STATE_PLACED), (2.8, 0.0), None);
    }
    assert!(p.finished());
    assert_eq!(p.teaching_rounds(), 0);
    assert!(p.records().iter().all(|r| r.autonomous));
}

#[test]
fn a_person_adapting_taught_policies_teaches_from_the_first_execution() {
    let mut p = Person::adapting_taught(scene(), Temperament::default(), 25, 2, 13.0);
    assert!(p.teaching() && matches!(p.stage, Stage::Prepare { .. }));
    assert_eq!(p.demo_time_s(), 13.0);
    // A slow first round is a teaching round, judged against the taught demonstration's time.
    p.judge(Some(SimWorld::STATE_PLACED), (5.0, 1.0), None);
    assert_eq!(p.teaching_rounds(), 1);
    assert!(p.plan.speed_up && !p.plan.trial);
}

#[test]
fn out_of_teaching_time_the_next_round_is_an_autonomous_execution() {
    let mut p = person().with_teaching_budget(Some(60.0));
    p.start_round(59_000_000);
    assert!(p.teaching(), "still in time");
    p.judge(Some(SimWorld::STATE_PLACED), (5.0, 1.0), None);
    p.start_round(61_000_000);
    assert!(!p.teaching() && matches!(p.stage, Stage::Prepare { .. }));
    assert_eq!(p.teaching_rounds(), 1);
}

/// What a person, with γ working or not, puts in the pad's message correcting once with the
/// hand at `hand` moving at `v` (the object where the scene has it).
fn correcting_once(gamma_works: bool, hand: DVec3, v: DVec3) -> Teleop {
    let mut p = person();
    p.gamma_works = gamma_works;
    let mut teleop = p.teleop(1_000_000, true);
    p.correct(1_000_000, hand, v, Some(scene().object), &mut teleop);
    teleop
}

#[test]
fn where_gamma_does_nothing_the_stick_slows_the_motion_instead() {
    let slow_down = |gamma_works: bool| {
        // Rushing at the object: 0.5 m/s, 5 cm short of it.
        let hand = scene().object + DVec3::new(-0.05, 0.0, 0.1);
        let teleop = correcting_once(gamma_works, hand, DVec3::new(0.5, 0.0, 0.0));
        (
            teleop.gamma_step,
            DVec3::from_array(teleop.attractor_correction),
        )
    };
    assert_eq!(slow_down(true), (-1, DVec3::ZERO));
    let (gamma, stick) = slow_down(false);
    assert_eq!(gamma, 0);
    assert!(
        stick.x < 0.0 && stick.y == 0.0,
        "against the motion: {stick}"
    );
}

#[test]
fn where_gamma_does_nothing_the_stick_hurries_only_a_motion_heading_where_it_should() {
    // On the way in, far from the object (no γ+ near it), at a cruising speed.
    let hand = DVec3::new(0.36, -0.30, 0.25);
    let hurry = |v: DVec3| {
        let teleop = correcting_once(false, hand, v);
        assert_eq!(teleop.gamma_step, 0);
        DVec3::from_array(teleop.attractor_correction)
    };
    // Heading at the object (+x, coming down): pushed on toward where the fingers take it.
    let on = hurry(DVec3::new(0.2, 0.0, -0.1));
    let p = person();
    let toward = (p.legs[p.leg_of(Arrival::Close)].to - hand).normalize();
    assert!(
        on.length() > 0.0 && on.normalize().dot(toward) > 0.999,
        "{on}"
    );
    // Heading away from it (up and back): no push, which would teach the field to run off.
    let off = hurry(DVec3::new(-0.1, 0.0, 0.2));
    assert_eq!(off, DVec3::ZERO);
}

/// The person's step in an execution, seeing the status line.
fn step_executing(p: &mut Person, now_us: i64, at: DVec3, status: &MudsStatus) -> Acts {
    p.step(
        now_us,
        &Sight {
            robot: Some(&robot(at, DVec3::ZERO)),
            world: Some(&world(SimWorld::STATE_UPRIGHT)),
            gripper: Some(&open_hand()),
            status: Some(status),
            episodes: &[],
        },
    )
}

#[test]
fn a_robot_stopped_for_uncertainty_is_guided_back_to_where_the_demonstration_passed() {
    let guide = GuideBack::of_demonstration(&scene(), &Temperament::default());
    let mut p = person().guiding_back_to(Some(guide));
    p.stage = Stage::Execute { since_us: 0 };
    let far = scene().object + DVec3::new(-0.2, 0.2, 0.2);
    let sure = MudsStatus {
        phase: MudsStatus::PHASE_EXECUTING,
        normalised_variance: 0.2,
        ..Default::default()
    };
    let arrested = MudsStatus {
        arrested: true,
        normalised_variance: 0.995,
        ..sure.clone()
    };
    // Sure: hands off.
    assert_eq!(step_executing(&mut p, 10_000, far, &sure).hand, None);
    // Stopped for uncertainty: the hand leads the arm toward the demonstration's approach,
    // by at most `guide_lead`.
    let acts = step_executing(&mut p, 20_000, far, &arrested);
    let hand = acts.hand.expect("the hand takes the arm");
    assert!(hand.active);
    let target = DVec3::from_array(hand.target_position);
    let to = scene().object + guide.from_object;
    let lead = Temperament::default().guide_lead;
    assert!(((target - far).length() - lead).abs() < 1e-9);
    assert!((target - far).dot(to - far) > 0.0, "toward the approach");
    // Unsure but not stopped and still moving on its own: not yet ...
    let mut q = person().guiding_back_to(Some(guide));
    q.stage = Stage::Execute { since_us: 0 };
    let unsure = MudsStatus {
        normalised_variance: 0.95,
        ..sure.clone()
    };
    assert_eq!(step_executing(&mut q, 10_000, far, &unsure).hand, None);
    // ... but standing still there for `guide_still_s`, it is.
    let acts = step_executing(&mut q, 10_000 + 400_000, far, &unsure);
    assert!(acts.hand.as_ref().is_some_and(|h| h.active), "{acts:?}");
    // Sure again: the hand lets go, and the round counts as guided.
    let acts = step_executing(&mut p, 30_000, to, &sure);
    assert!(acts.hand.is_some_and(|h| !h.active));
    assert!(p.this_round.guided);
    // A person who does not guide leaves it alone.
    let mut r = person();
    r.stage = Stage::Execute { since_us: 0 };
    assert_eq!(step_executing(&mut r, 20_000, far, &arrested).hand, None);
}

#[test]
fn holding_the_object_at_rest_where_the_policy_is_sure_the_arm_is_led_on_over_the_goal() {
    let guide = GuideBack::of_demonstration(&scene(), &Temperament::default());
    let mut p = person().guiding_back_to(Some(guide));
    p.stage = Stage::Execute { since_us: 0 };
    let sure = MudsStatus {
        phase: MudsStatus::PHASE_EXECUTING,
        normalised_variance: 0.4,
        ..Default::default()
    };
    let stuck = scene().object + DVec3::new(-0.05, 0.08, 0.25);
    let holding = |p: &mut Person, now_us: i64, at: DVec3| {
        p.step(
            now_us,
            &Sight {
                robot: Some(&robot(at, DVec3::ZERO)),
                world: Some(&SimWorld {
                    states: vec![SimWorld::STATE_GRASPED],
                    positions: vec![(at - DVec3::Z * 0.1).to_array()],
                    ..world(SimWorld::STATE_GRASPED)
                }),
                gripper: Some(&open_hand()),
                status: Some(&sure),
                episodes: &[],
            },
        )
    };
    // Moving off with it, or only just come to rest: hands off.
    assert_eq!(holding(&mut p, 10_000, stuck).hand, None);
    // At rest for `guide_still_s`: led on toward where the demonstration went over the goal.
    let acts = holding(&mut p, 10_000 + 400_000, stuck);
    let hand = acts.hand.expect("the hand leads it on");
    let lead = DVec3::from_array(hand.target_position) - stuck;
    let over_goal = p.over_goal();
    assert!((lead.length() - p.temper.guide_lead).abs() < 1e-9, "{lead}");
    assert!(lead.dot(over_goal - stuck) > 0.0, "toward the goal: {lead}");
    // It keeps leading while the arm moves, until it is near there; then it lets go.
    let on = stuck.lerp(over_goal, 0.5);
    assert!(holding(&mut p, 420_000, on).hand.is_some_and(|h| h.active));
    let there = over_goal - DVec3::X * 0.01;
    assert!(
        holding(&mut p, 430_000, there)
            .hand
            .is_some_and(|h| !h.active)
    );
    assert!(p.this_round.guided);
    // A person who does not guide (teaching, not E4) leaves it to the stall rule.
    let mut q = person();
    q.stage = Stage::Execute { since_us: 0 };
    holding(&mut q, 10_000, stuck);
    assert_eq!(holding(&mut q, 410_000, stuck).hand, None);
}

#[test]
fn a_grasp_on_air_moves_the_closing_the_way_the_object_was_seen() {
    let closed = closed_hand();
    let standing = Some(SimWorld::STATE_UPRIGHT);
    let step = Temperament::default().close_lead_step_s;
    // The object still well ahead of the fingers when they shut: too early, close later.
    let mut p = person();
    let lead = p.plan.close_lead_s;
    p.this_round.object_ahead_at_closing = Some(0.10);
    p.judge(standing, (3.0, 1.0), Some(&closed));
    assert!((p.plan.close_lead_s - (lead - step)).abs() < 1e-12);
    // Already between them (and got away): too late, close earlier.
    let mut p = person();
    p.this_round.object_ahead_at_closing = Some(0.0);
    p.judge(standing, (3.0, 1.0), Some(&closed));
    assert!((p.plan.close_lead_s - (lead + step)).abs() < 1e-12);
    assert_eq!(p.records.last().map(|r| r.outcome), Some(Outcome::Missed));
}

#[test]
fn the_fingers_are_judged_where_they_shut_not_where_they_started() {
    // The fingers start closing with the bottle 10 cm ahead, but the hand comes on fast and
    // they shut past its width with it between them: it got away, so they were late.
    let shut_with_the_hand_at = |ahead_at_start: f64, ahead_at_shut: f64| {
        let mut p = person();
        p.stage = Stage::Execute { since_us: 0 };
        let w = world(SimWorld::STATE_UPRIGHT);
        let o = scene().object;
        let at = |ahead: f64| robot(DVec3::new(o.x - ahead, o.y, 0.10), DVec3::X * 0.3);
        let width = |w: f64| GripperState {
            width: w,
            moving: true,
            ..open_hand()
        };
        step_seeing(&mut p, 1_000_000, &at(ahead_at_start), &w, &width(0.078));
        step_seeing(
            &mut p,
            1_010_000,
            &at(0.5 * (ahead_at_start + ahead_at_shut)),
            &w,
            &width(0.07),
        );
        step_seeing(&mut p, 1_020_000, &at(ahead_at_shut), &w, &width(0.06));
        let lead = p.plan.close_lead_s;
        p.judge(
            Some(SimWorld::STATE_UPRIGHT),
            (3.0, 1.0),
            Some(&GripperState {
                width: 0.0,
                ..open_hand()
            }),
        );
        p.plan.close_lead_s - lead
    };
    let step = Temperament::default().close_lead_step_s;
    assert!(
        (shut_with_the_hand_at(0.10, 0.01) - step).abs() < 1e-12,
        "late: close earlier"
    );
    assert!(
        (shut_with_the_hand_at(0.12, 0.10) + step).abs() < 1e-12,
        "early: close later"
    );
}

#[test]
fn a_grasp_that_closed_beside_the_object_steers_the_next_approach_over() {
    let closed = closed_hand();
    let mut p = person();
    // The object 3 cm to the left of the fingers (+y) as they closed, at their depth.
    let side = DVec3::new(0.0, 0.03, 0.0);
    p.this_round.object_ahead_at_closing = Some(0.0);
    p.this_round.object_beside_at_closing = Some(side);
    p.judge(Some(SimWorld::STATE_UPRIGHT), (3.0, 1.0), Some(&closed));
    assert_eq!(p.plan.steer_approach, Some(side));
    // The next approach, the object still 3 cm to the left of where the hand comes in: near
    // it, the stick goes left by what the person sees is off, and not once it is in line.
    let mut w = world(SimWorld::STATE_UPRIGHT);
    w.positions[0][1] += 0.03;
    p.stage = Stage::Execute { since_us: 0 };
    let mut steps = Vec::new();
    for k in 0..150 {
        let t_us = 400_000 + k * 10_000;
        let x = 0.20 + 0.2 * (t_us - 400_000) as f64 * 1e-6;
        let r = robot(DVec3::new(x, -0.30, 0.10), DVec3::new(0.2, 0.0, 0.0));
        let acts = step_seeing(&mut p, t_us, &r, &w, &open_hand());
        steps.push((x, acts.teleop.unwrap().attractor_correction));
    }
    let near: Vec<_> = steps.iter().filter(|(x, _)| *x > 0.45).collect();
    assert!(!near.is_empty());
    assert!(near.iter().all(|(_, c)| c[1] > 0.0), "{near:?}");
    // From `approach_steer_radius` out on, not before: the hand needs that much of the way in
    // to come across. In line with it, no steering either.
    let reach = Temperament::default().approach_steer_radius;
    let (far, within): (Vec<_>, Vec<_>) = steps
        .iter()
        .partition(|(x, _)| (0.55 - x).hypot(0.03) >= reach);
    assert!(
        !far.is_empty() && far.iter().all(|(_, c)| c[1] == 0.0),
        "{far:?}"
    );
    assert!(within.iter().all(|(_, c)| c[1] > 0.0), "{within:?}");
    let in_line = step_seeing(
        &mut p,
        2_000_000,
        &robot(DVec3::new(0.50, -0.27, 0.10), DVec3::new(0.2, 0.0, 0.0)),
        &w,
        &open_hand(),
    );
    assert_eq!(in_line.teleop.unwrap().attractor_correction[1], 0.0);
    // A grasp that held ends the steering; one a little off centre starts none.
    p.this_round.grasped_seen = true;
    p.judge(Some(SimWorld::STATE_PLACED), (3.0, 1.0), Some(&closed));
    assert_eq!(p.plan.steer_approach, None);
    let mut q = person();
    q.this_round.object_beside_at_closing = Some(DVec3::new(0.0, 0.01, 0.0));
    q.judge(Some(SimWorld::STATE_UPRIGHT), (3.0, 1.0), Some(&closed));
    assert_eq!(q.plan.steer_approach, None);
}

#[test]
fn steering_that_overshot_to_the_other_side_is_gentler_next_time() {
    let closed = closed_hand();
    let missed_beside = |p: &mut Person, y: f64| {
        p.this_round = ThisRound::default();
        p.this_round.object_ahead_at_closing = Some(0.0);
        p.this_round.object_beside_at_closing = Some(DVec3::new(0.0, y, 0.0));
        p.judge(Some(SimWorld::STATE_UPRIGHT), (3.0, 1.0), Some(&closed));
    };
    // The stick's sideways push 0.45 m along, the object 3 cm to the left of the way in.
    let push_at_the_object = |p: &mut Person| {
        p.this_round = ThisRound::default();
        p.stage = Stage::Execute { since_us: 0 };
        let mut w = world(SimWorld::STATE_UPRIGHT);
        w.positions[0][1] += 0.03;
        let r = robot(DVec3::new(0.45, -0.30, 0.10), DVec3::new(0.2, 0.0, 0.0));
        step_seeing(p, 1_000_000, &r, &w, &open_hand())
            .teleop
            .unwrap()
            .attractor_correction[1]
    };
    let mut p = person();
    missed_beside(&mut p, 0.03);
    missed_beside(&mut p, 0.04);
    let full = push_at_the_object(&mut p);
    assert!(
        full > 0.0 && p.plan.steer_gain == 1.0,
        "same side twice: as hard"
    );
    // Now 3 cm to the right: the last steering carried it across. Half as hard from now on
    // (`overshot_steer`), and half again when it overshoots back.
    missed_beside(&mut p, -0.03);
    assert_eq!(p.plan.steer_gain, 0.5);
    missed_beside(&mut p, 0.03);
    assert_eq!(p.plan.steer_gain, 0.25);
    let gentle = push_at_the_object(&mut p);
    assert!(
        (gentle - 0.25 * full).abs() < 1e-9,
        "{gentle} against {full}"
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

/// The γ presses of a person correcting `steps` 10 ms steps with the hand at `hand` moving
/// at `v`, after judging a successful round of `last_round_s` (the target is 2.85 s).
fn gamma_presses(last_round_s: f64, hand: DVec3, v: DVec3, steps: i64) -> Vec<i8> {
    let mut p = person();
    p.judge(Some(SimWorld::STATE_PLACED), (last_round_s, 1.0), None);
    assert!(p.plan.speed_up);
    (0..steps)
        .map(|k| {
            let now_us = 1_000_000 + k * 10_000;
            let mut teleop = p.teleop(now_us, true);
            p.correct(now_us, hand, v, Some(scene().object), &mut teleop);
            teleop.gamma_step
        })
        .filter(|&g| g != 0)
        .collect()
}

#[test]
fn the_further_off_the_speed_the_more_often_gamma_is_pressed() {
    // Cruising far from the object after a round a little too slow: the usual 10 a second.
    let far = DVec3::new(0.36, -0.30, 0.25);
    let cruise = DVec3::new(0.2, 0.0, 0.0);
    assert_eq!(gamma_presses(3.0, far, cruise, 100), vec![1; 10]);
    // After one that took 1.5 times the target, 15; after one of three times it, at most 20.
    assert_eq!(gamma_presses(2.85 * 1.5, far, cruise, 100).len(), 15);
    assert_eq!(gamma_presses(2.85 * 3.0, far, cruise, 100), vec![1; 20]);
    // A round time that is not a number leaves the usual rate.
    assert_eq!(gamma_presses(f64::NAN, far, cruise, 100), vec![1; 10]);
    // Coming at the object just over the contact speed (0.25 m/s): γ− 10 a second; at twice
    // it, twice as often, and no more at four times it.
    let near = scene().object + DVec3::new(-0.06, 0.0, 0.1);
    let at = |speed: f64| gamma_presses(3.0, near, DVec3::new(speed, 0.0, 0.0), 100);
    assert_eq!(at(0.26), vec![-1; 10]);
    assert_eq!(at(0.5), vec![-1; 20]);
    assert_eq!(at(1.0), vec![-1; 20]);
}

#[test]
fn a_hands_off_trial_is_recorded_as_one() {
    let mut p = person();
    let placed = Some(SimWorld::STATE_PLACED);
    // A corrected round inside the targets (3 s at 0.95), then the hands-off trial it earns.
    p.judge(placed, (2.7, 1.0), None);
    p.judge(placed, (2.8, 0.0), None);
    let trials: Vec<bool> = p.records.iter().map(|r| r.trial).collect();
    assert_eq!(trials, [false, true]);
}

#[test]
fn a_trial_that_stood_at_the_object_for_the_fingers_is_not_a_pick_on_the_move() {
    let placed = Some(SimWorld::STATE_PLACED);
    let o = scene().object;
    // A hands-off trial whose hand comes to the object at `speed` while the fingers are still
    // open, then is judged a success in 2.8 s.
    let trial_reaching_it_at = |p: &mut Person, speed: f64| {
        assert!(p.plan.trial);
        p.this_round = ThisRound::default();
        p.stage = Stage::Execute { since_us: 0 };
        let at = robot(DVec3::new(o.x - 0.04, o.y, 0.10), DVec3::X * speed);
        step_seeing(
            p,
            500_000,
            &at,
            &world(SimWorld::STATE_UPRIGHT),
            &open_hand(),
        );
        p.judge(placed, (2.8, 0.0), None);
    };
    let mut p = person_with(Temperament::default());
    p.judge(placed, (2.8, 1.0), None);
    trial_reaching_it_at(&mut p, 0.05);
    assert!(p.plan.trial, "moving through it: one trial of the set");
    trial_reaching_it_at(&mut p, 0.005);
    assert!(
        p.teaching() && !p.plan.trial && !p.plan.speed_up,
        "it stood at the object: back to correcting, and not for speed"
    );
    // Each time it stands again, the same; after `stood_trials` of them the person takes it
    // as what the set-up allows and judges the set as before.
    for _ in 1..Temperament::default().stood_trials {
        p.judge(placed, (2.8, 1.0), None);
        trial_reaching_it_at(&mut p, 0.005);
        assert!(p.teaching() && !p.plan.trial);
    }
    p.judge(placed, (2.8, 1.0), None);
    trial_reaching_it_at(&mut p, 0.005);
    trial_reaching_it_at(&mut p, 0.005);
    assert!(!p.teaching(), "two trials in the targets end it");
    // A corrected round that failed does not change that; once a hands-off trial failed, a
    // grasp that holds hands-off is what the person wants first.
    let mut p = person_with(Temperament::default());
    p.judge(Some(SimWorld::STATE_TOPPLED), (2.0, 1.0), None);
    p.judge(placed, (2.8, 1.0), None);
    trial_reaching_it_at(&mut p, 0.005);
    assert!(
        p.teaching() && !p.plan.trial,
        "after a failed corrected round, standing still sends back"
    );
    p.judge(placed, (2.8, 1.0), None);
    assert!(p.plan.trial);
    p.judge(Some(SimWorld::STATE_DROPPED), (2.0, 0.0), None);
    p.judge(placed, (2.8, 1.0), None);
    trial_reaching_it_at(&mut p, 0.005);
    assert!(p.plan.trial, "after a failed trial, standing is accepted");
    // So it is when adapting policies taught before.
    let mut p = Person::adapting_taught(scene(), Temperament::default(), 25, 10, 13.0);
    p.judge(placed, (2.8, 1.0), None);
    trial_reaching_it_at(&mut p, 0.005);
    assert!(p.plan.trial, "adapting, standing is accepted");
}
