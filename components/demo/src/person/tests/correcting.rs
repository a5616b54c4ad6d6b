//! Correcting: what the person presses and pushes within a round, from what they see.

use super::*;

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
fn the_hand_is_hurried_in_until_near_the_object_and_braked_from_farther_out() {
    // Speeding up, the hand `from` the taught grasp point coming at it at `speed`: which way
    // does the person press γ? (Contact speed 0.25 m/s; gentle within 5 cm, braking within 8.)
    let gamma_of = |mut p: Person, from: f64, speed: f64| {
        p.plan.speed_up = true;
        let grasp_point = p.grasp_point();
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
    let grasp_point = p.grasp_point();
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
    let grasp_point = p.grasp_point();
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
    let toward = (p.grasp_point() - hand).normalize();
    assert!(
        on.length() > 0.0 && on.normalize().dot(toward) > 0.999,
        "{on}"
    );
    // Heading away from it (up and back): no push, which would teach the field to run off.
    let off = hurry(DVec3::new(-0.1, 0.0, 0.2));
    assert_eq!(off, DVec3::ZERO);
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
fn the_person_corrects_a_round_only_once_it_has_been_under_way_their_reaction_time() {
    // The approach of `approach` starts 0.4 s into the round: a person reacting in 0.3 s
    // closes on it; one reacting in 1.5 s has not yet begun when it reaches the object.
    let closes = |reaction_s: f64| {
        let mut p = person_with(Temperament {
            reaction_s,
            ..Temperament::default()
        });
        let steps = approach(&mut p, 0.2);
        let first_act = steps.iter().find(|s| {
            s.2.gripper_step != 0 || s.2.gamma_step != 0 || s.2.attractor_correction != [0.0; 3]
        });
        first_act.map(|s| s.0)
    };
    let quick = closes(Temperament::default().reaction_s).expect("a quick person acts");
    assert!(quick >= 400_000);
    assert_eq!(closes(1.5), None, "nothing before 1.5 s into the round");
    let slow = closes(0.6).expect("acts after 0.6 s");
    assert!(
        slow >= 600_000 && slow > quick,
        "{slow} µs against {quick} µs"
    );
}

#[test]
fn a_shaky_hand_shakes_only_the_stick_it_pushes() {
    // A robot resting short of the object is nudged on: exactly by a steady hand, with a
    // tremor on top by a shaky one; the presses are the same.
    let run = |stick_noise: f64| {
        let mut p = person_with(Temperament {
            stick_noise,
            ..Temperament::default()
        })
        .shaking_from(3);
        p.stage = Stage::Execute { since_us: 0 };
        let (w, hand) = (world(SimWorld::STATE_UPRIGHT), open_hand());
        let short = robot(DVec3::new(0.40, -0.30, 0.10), DVec3::ZERO);
        (0..50)
            .map(|k| {
                step_seeing(&mut p, 400_000 + k * 10_000, &short, &w, &hand)
                    .teleop
                    .unwrap()
            })
            .collect::<Vec<_>>()
    };
    let (steady, shaky) = (run(0.0), run(0.1));
    let pushed = |t: &Teleop| t.attractor_correction != [0.0; 3];
    assert!(steady.iter().any(pushed), "the steady hand nudges");
    for (a, b) in steady.iter().zip(&shaky) {
        assert_eq!(pushed(a), pushed(b));
        assert_eq!(
            (a.gamma_step, a.gripper_step),
            (b.gamma_step, b.gripper_step)
        );
        if pushed(a) {
            assert_ne!(a.attractor_correction, b.attractor_correction);
            let off = DVec3::from_array(a.attractor_correction)
                - DVec3::from_array(b.attractor_correction);
            assert!(off.length() < 0.6, "{off}");
        }
    }
}

#[test]
fn a_hand_high_over_the_object_is_neither_at_it_nor_about_to_take_it() {
    let p = person();
    let o = scene().object;
    let grasp_point = p.grasp_point();
    // Beside it, the fingertips below its top: at it. The same spot 5 cm over its top: not.
    assert!(p.at_the_object(grasp_point, o));
    assert!(!p.at_the_object(grasp_point.with_z(o.z + 0.25), o));
    // Coming down onto where the fingers take it from above its top (at 20 cm), at the
    // speed the person lets it meet the object: the press waits until the hand is the close
    // lead's time from the top.
    let close_pressed = |height: f64| {
        let mut p = person();
        let mut teleop = p.teleop(1_000_000, true);
        let v = DVec3::NEG_Z * p.plan.contact_speed;
        p.correct(
            1_000_000,
            grasp_point.with_z(height),
            v,
            Some(o),
            &mut teleop,
        );
        teleop.gripper_step == -1
    };
    let lead_m = Temperament::default().close_lead_s * Temperament::default().contact_speed;
    assert!(!close_pressed(o.z + 0.20 + lead_m + 0.05), "high over it");
    assert!(
        close_pressed(o.z + 0.20 + lead_m - 0.01),
        "about to reach its top"
    );
    // Over the object, 2 cm short of the grasp point and heading away from it along the
    // table, however fast it comes down (a demonstration from above goes out before it comes
    // in); or right over the grasp point and not coming down: no press at all.
    let pressed_moving = |at: DVec3, v: DVec3| {
        let mut q = person();
        let mut teleop = q.teleop(1_000_000, true);
        q.correct(1_000_000, at, v, Some(o), &mut teleop);
        teleop.gripper_step == -1
    };
    let over = grasp_point.with_z(o.z + 0.22);
    let going_out = DVec3::new(-0.1, 0.0, -0.5);
    assert!(
        !pressed_moving(over - DVec3::X * 0.02, going_out),
        "going out"
    );
    assert!(!pressed_moving(over, DVec3::ZERO), "hovering over it");
    // Both there along the table and coming down to its top in time: pressed.
    assert!(
        pressed_moving(over, DVec3::new(0.0, 0.0, -0.2)),
        "coming down onto it"
    );
}
