//! Executing: setting up each round, which kind comes next, and guiding a robot the policy is unsure about.

use super::*;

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
fn the_fingers_are_seen_open_and_closing_against_the_width_the_hand_opens_to() {
    // A hand that opens to 10 cm: at 8 cm and moving it is closing, at rest there it is not
    // open; at rest at 10 cm it is.
    let mut p = person();
    p.scene.open_width = 0.10;
    let hand = |width: f64, moving: bool| GripperState {
        width,
        max_width: 0.10,
        moving,
        busy: moving,
        ..Default::default()
    };
    assert!(p.fingers_open(&hand(0.10, false)));
    assert!(!p.fingers_open(&hand(0.08, false)));
    assert!(!p.fingers_open(&hand(0.10, true)));
    let r = robot(scene().start, DVec3::ZERO);
    let w = world(SimWorld::STATE_UPRIGHT);
    p.stage = Stage::Execute { since_us: 0 };
    let barely = 0.10 - 0.5 * p.temper.closing_seen;
    step_seeing(&mut p, 10_000, &r, &w, &hand(barely, true));
    assert!(!p.this_round.fingers_seen_closing);
    step_seeing(&mut p, 20_000, &r, &w, &hand(0.08, true));
    assert!(p.this_round.fingers_seen_closing);
}

#[test]
fn a_hand_held_down_on_the_table_is_stopped_even_moving() {
    let stall_s = Temperament::default().stall_s;
    // Stop pressed within `for_s` of the hand coming to `z` moving at `v`?
    let stop_pressed = |z: f64, v: DVec3, for_s: f64| {
        let mut p = person();
        p.stage = Stage::Execute { since_us: 0 };
        let (w, hand) = (world(SimWorld::STATE_UPRIGHT), open_hand());
        let at = DVec3::new(0.40, -0.10, z);
        (0..(for_s * 100.0) as i64).any(|k| {
            let acts = step_seeing(&mut p, 500_000 + k * 10_000, &robot(at, v), &w, &hand);
            press(&acts) == Teleop::CMD_STOP
        })
    };
    // Shaking to and fro along the table at 0.6 m/s: never still, but failed all the same,
    // once it stayed down as long as a stall ...
    assert!(stop_pressed(0.001, DVec3::X * 0.6, stall_s + 0.1));
    assert!(stop_pressed(0.0, DVec3::X * 0.6, stall_s + 0.1));
    // ... not a brush against it.
    assert!(!stop_pressed(0.001, DVec3::X * 0.6, stall_s - 0.1));
    // Low over it on the way in (a short object is held 2.5 cm up): not.
    assert!(!stop_pressed(0.02, DVec3::X * 0.6, stall_s + 0.1));
}
