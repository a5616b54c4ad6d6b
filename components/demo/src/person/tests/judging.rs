//! Judging: what a round's outcome makes of the plan for the next, and when the teaching ends.

use super::*;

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
        let grasp_point = p.grasp_point();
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
    // A grasp that held ends the steering, in a round slow enough to correct the next and in
    // one fast enough to earn a hands-off trial; one a little off centre starts none.
    p.this_round.grasped_seen = true;
    p.judge(Some(SimWorld::STATE_PLACED), (3.0, 1.0), Some(&closed));
    assert_eq!(p.plan.steer_approach, None);
    let mut fast = person();
    fast.plan.steer_approach = Some(side);
    fast.this_round.grasped_seen = true;
    fast.judge(Some(SimWorld::STATE_PLACED), (2.0, 1.0), Some(&closed));
    assert!(fast.plan.trial);
    assert_eq!(fast.plan.steer_approach, None);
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

#[test]
fn a_grasp_that_shut_over_the_object_was_early() {
    let standing = Some(SimWorld::STATE_UPRIGHT);
    let step = Temperament::default().close_lead_step_s;
    // At the object along the table, but above its top, as the person saw the fingers shut
    // past its width: the hand had yet to come down. At its height: late.
    let shut_at = |height: f64| {
        let mut p = person();
        p.stage = Stage::Execute { since_us: 0 };
        let (w, o) = (world(SimWorld::STATE_UPRIGHT), scene().object);
        let at = robot(DVec3::new(o.x - 0.01, o.y, height), DVec3::X * 0.1);
        for (k, width) in [0.078, 0.07, 0.06].into_iter().enumerate() {
            let fingers = GripperState {
                width,
                moving: true,
                ..open_hand()
            };
            step_seeing(&mut p, 1_000_000 + k as i64 * 10_000, &at, &w, &fingers);
        }
        let lead = p.plan.close_lead_s;
        p.judge(standing, (3.0, 1.0), Some(&closed_hand()));
        p.plan.close_lead_s - lead
    };
    let top = scene().object.z + scene().object_height;
    assert!((shut_at(top + 0.05) + step).abs() < 1e-12, "over it: early");
    assert!((shut_at(0.10) - step).abs() < 1e-12, "at its height: late");
}

#[test]
fn a_round_that_passed_high_over_the_object_steers_the_next_approach_down() {
    let o = scene().object;
    let margin = Temperament::default().above_margin;
    // An execution whose hand passes over the object along +x at `height`, the fingers open,
    // and ends with the object standing where it was.
    let pass_over = |p: &mut Person, height: f64| {
        p.this_round = ThisRound::default();
        p.stage = Stage::Execute { since_us: 0 };
        let w = world(SimWorld::STATE_UPRIGHT);
        for k in 0..40 {
            let x = o.x - 0.10 + 0.005 * k as f64;
            let r = robot(DVec3::new(x, o.y, height), DVec3::X * 0.2);
            step_seeing(p, 400_000 + k * 10_000, &r, &w, &open_hand());
        }
        p.judge(
            Some(SimWorld::STATE_UPRIGHT),
            (3.0, 1.0),
            Some(&open_hand()),
        );
    };
    let mut p = person();
    let grasp_z = p.grasp_point().z;
    // A few centimetres off the height shown: the fingers take it there, no steering.
    pass_over(&mut p, grasp_z + 0.5 * margin);
    assert!(!p.plan.steer_down);
    pass_over(&mut p, grasp_z + margin + 0.03);
    assert!(p.plan.steer_down);
    // The next approach: the stick goes down while the hand heads in high, by how high it is,
    // and not once the hand heads away.
    let push_z = |p: &mut Person, height: f64, vx: f64| {
        p.this_round = ThisRound::default();
        let mut teleop = p.teleop(1_000_000, true);
        let hand = DVec3::new(o.x - 0.08, o.y, height);
        p.correct(1_000_000, hand, DVec3::X * vx, Some(o), &mut teleop);
        teleop.attractor_correction[2]
    };
    let (higher, high) = (
        push_z(&mut p, grasp_z + 0.04, 0.2),
        push_z(&mut p, grasp_z + 0.02, 0.2),
    );
    assert!(higher < high && high < 0.0, "{higher} {high}");
    assert_eq!(push_z(&mut p, grasp_z + 0.04, -0.2), 0.0);
    // A grasp that held ends it, in a round slow enough to correct the next ...
    p.this_round.grasped_seen = true;
    p.judge(
        Some(SimWorld::STATE_PLACED),
        (3.0, 1.0),
        Some(&closed_hand()),
    );
    assert!(!p.plan.steer_down);
    // ... and in one fast enough to earn a hands-off trial.
    let mut q = person();
    q.plan.steer_down = true;
    q.this_round.grasped_seen = true;
    q.judge(
        Some(SimWorld::STATE_PLACED),
        (2.0, 1.0),
        Some(&closed_hand()),
    );
    assert!(q.plan.trial && !q.plan.steer_down);
}
