//! Behaviour tests of the switcher core, in simulated time.

use super::*;
use std::cell::RefCell;

const TICK_US: i64 = 10_000;

fn switcher() -> FrameSwitcher {
    FrameSwitcher::new(Config::default())
}

/// Steps with a grasp signal from `t0` for `n` ticks, returning every message.
fn run(
    s: &mut FrameSwitcher,
    t0: i64,
    n: i64,
    grasped: bool,
    c: &dyn Confidence,
) -> Vec<ActiveFrame> {
    (0..n)
        .filter_map(|i| {
            let inputs = Inputs {
                grasped: Some(grasped),
                ee_position: Some(DVec3::new(0.5, 0.01, 0.06)),
                ..Inputs::default()
            };
            s.step(t0 + i * TICK_US, &inputs, c)
        })
        .collect()
}

fn confident(_: &str, _: DVec3) -> Option<f64> {
    Some(0.1)
}

fn unconfident(_: &str, _: DVec3) -> Option<f64> {
    Some(0.97)
}

#[test]
fn starts_in_the_object_frame_with_its_pose() {
    let mut s = switcher();
    let m = s
        .step(0, &Inputs::default(), &NoConfidence)
        .expect("first message");
    assert_eq!(m.frame, Frame::Object);
    assert_eq!(m.pose.position, DVec3::new(0.5, 0.0, 0.05));
    assert_eq!((m.arrest, m.switches), (false, 0));
}

#[test]
fn switches_to_goal_on_a_debounced_grasp_and_back_on_release() {
    let mut s = FrameSwitcher::new(Config {
        return_on_release: true,
        ..Config::default()
    });
    run(&mut s, 0, 10, false, &confident);
    // A 30 ms grasp blip (shorter than the 50 ms debounce) does not switch.
    let blip = run(&mut s, 100_000, 3, true, &confident);
    assert!(blip.iter().all(|m| m.frame == Frame::Object));
    run(&mut s, 130_000, 20, false, &confident);
    assert_eq!(s.frame(), Frame::Object);
    // A held grasp switches after 50 ms.
    let msgs = run(&mut s, 1_000_000, 20, true, &confident);
    let first_goal = msgs
        .iter()
        .find(|m| m.frame == Frame::Goal)
        .expect("switched");
    assert_eq!(first_goal.utime, 1_050_000);
    assert_eq!(first_goal.switches, 1);
    assert_eq!(first_goal.pose.position, DVec3::new(0.5, 0.3, 0.05));
    assert!(!first_goal.arrest);
    assert!(
        first_goal.reason.contains("confident"),
        "{}",
        first_goal.reason
    );
    // Released: back to the object frame after the 100 ms release debounce.
    let msgs = run(&mut s, 2_000_000, 20, false, &confident);
    let back = msgs
        .iter()
        .find(|m| m.frame == Frame::Object)
        .expect("back");
    assert_eq!(back.utime, 2_100_000);
    assert_eq!(back.switches, 2);
    assert!(back.reason.contains("released"));
}

#[test]
fn by_default_a_release_keeps_the_goal_frame() {
    let mut s = switcher();
    run(&mut s, 0, 20, true, &confident);
    assert_eq!(s.frame(), Frame::Goal);
    let after = run(&mut s, 1_000_000, 30, false, &confident);
    assert!(
        after.iter().all(|m| m.frame == Frame::Goal),
        "placing does not switch back"
    );
}

#[test]
fn unconfident_goal_policy_arrests_with_a_reason() {
    let mut s = switcher();
    let msgs = run(&mut s, 0, 20, true, &unconfident);
    let m = msgs
        .iter()
        .find(|m| m.frame == Frame::Goal)
        .expect("switched");
    assert!(m.arrest, "{m:?}");
    assert!(
        m.reason.contains("not confident") && m.reason.contains("0.97"),
        "{}",
        m.reason
    );
    // The arrest is held on the periodic messages until a release or reset.
    let later = run(&mut s, 1_000_000, 30, true, &confident);
    assert!(!later.is_empty() && later.iter().all(|m| m.arrest));
    let m = s
        .step(
            2_000_000,
            &Inputs {
                reset: true,
                grasped: Some(true),
                ..Inputs::default()
            },
            &confident,
        )
        .expect("reset message");
    assert_eq!((m.frame, m.arrest), (Frame::Object, false));
    // Still holding after the reset is not a new grasp.
    assert!(
        run(&mut s, 2_010_000, 30, true, &confident)
            .iter()
            .all(|m| m.frame == Frame::Object)
    );
}

#[test]
fn confidence_is_asked_in_the_goal_frame_at_the_ee_position() {
    let asked = RefCell::new(Vec::new());
    let probe = |frame: &str, p: DVec3| {
        asked.borrow_mut().push((frame.to_string(), p));
        Some(0.2)
    };
    let mut cfg = Config::default();
    // Goal frame rotated 90° about z: base +y is the frame's -x.
    let h = std::f64::consts::FRAC_1_SQRT_2;
    cfg.goal.orientation = [h, 0.0, 0.0, h];
    let mut s = FrameSwitcher::new(cfg);
    run(&mut s, 0, 10, true, &probe);
    let asked = asked.into_inner();
    assert_eq!(asked.len(), 1, "asked once, at the switch");
    assert_eq!(asked[0].0, "goal");
    // EE (0.5, 0.01, 0.06) relative to goal (0.5, 0.3, 0.05) is (0, -0.29, 0.01) in the base;
    // in the rotated frame that is (-0.29, 0, 0.01).
    assert!(
        (asked[0].1 - DVec3::new(-0.29, 0.0, 0.01)).length() < 1e-9,
        "{:?}",
        asked[0].1
    );
}

#[test]
fn a_late_bus_answer_is_awaited_then_judged() {
    let answer = RefCell::new(None);
    let late = |_: &str, _: DVec3| *answer.borrow();
    let mut s = switcher();
    run(&mut s, 0, 10, true, &late);
    assert!(s.awaiting_confidence());
    *answer.borrow_mut() = Some(0.95);
    let msgs = run(&mut s, 100_000, 1, true, &late);
    assert!(msgs[0].arrest, "a change is published at once: {msgs:?}");
    assert!(!s.awaiting_confidence());
}

#[test]
fn no_answer_times_out_unchecked_or_arrests_by_config() {
    let mut s = switcher();
    run(&mut s, 0, 100, true, &NoConfidence);
    assert!(!s.arrested());
    assert!(!s.awaiting_confidence());
    let mut cfg = Config::default();
    cfg.confidence.arrest_when_unknown = true;
    let mut s = FrameSwitcher::new(cfg);
    let msgs = run(&mut s, 0, 100, true, &NoConfidence);
    let arrest = msgs.iter().find(|m| m.arrest).expect("arrested");
    // Switch at 50 ms, answer timeout 0.5 s.
    assert_eq!(arrest.utime, 550_000);
    assert!(
        arrest.reason.contains("no confidence answer"),
        "{}",
        arrest.reason
    );
}

#[test]
fn publishes_on_change_and_at_10_hz() {
    let mut s = switcher();
    let msgs = run(&mut s, 0, 100, false, &confident); // 1 s
    let times: Vec<i64> = msgs.iter().map(|m| m.utime).collect();
    assert_eq!(times, (0..10).map(|i| i * 100_000).collect::<Vec<_>>());
    // A switch in between is published at once and does not shift the 10 Hz grid.
    let msgs = run(&mut s, 1_000_000, 30, true, &confident);
    let times: Vec<i64> = msgs.iter().map(|m| m.utime).collect();
    assert_eq!(times, vec![1_000_000, 1_050_000, 1_100_000, 1_200_000]);
}

#[test]
fn poses_follow_the_bus_unless_invalid() {
    let mut s = switcher();
    let seen = Pose::from_wxyz([0.4, -0.1, 0.02], [1.0, 0.0, 0.0, 0.0]);
    let inputs = Inputs {
        object_pose: Some(PoseUpdate {
            valid: true,
            pose: seen,
        }),
        ..Inputs::default()
    };
    assert_eq!(s.step(0, &inputs, &NoConfidence).unwrap().pose, seen);
    let lost = Pose::from_wxyz([9.0, 9.0, 9.0], [1.0, 0.0, 0.0, 0.0]);
    let inputs = Inputs {
        object_pose: Some(PoseUpdate {
            valid: false,
            pose: lost,
        }),
        ..Inputs::default()
    };
    assert_eq!(
        s.step(100_000, &inputs, &NoConfidence).unwrap().pose,
        seen,
        "invalid pose ignored"
    );
    let cfg = Config {
        poses_from_bus: false,
        ..Config::default()
    };
    let mut s = FrameSwitcher::new(cfg);
    let inputs = Inputs {
        object_pose: Some(PoseUpdate {
            valid: true,
            pose: seen,
        }),
        ..Inputs::default()
    };
    assert_eq!(
        s.step(0, &inputs, &NoConfidence).unwrap().pose.position,
        DVec3::new(0.5, 0.0, 0.05)
    );
}

fn object_seen_at(x: f64) -> Inputs {
    Inputs {
        object_pose: Some(PoseUpdate {
            valid: true,
            pose: Pose::from_wxyz([x, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0]),
        }),
        ..Inputs::default()
    }
}

#[test]
fn a_tracked_object_is_followed_at_its_own_rate() {
    let mut s = switcher();
    assert!(s.step(0, &Inputs::default(), &NoConfidence).is_some());
    // Each new pose of the active frame goes out at once, between the 10 Hz messages ...
    let m = s
        .step(30_000, &object_seen_at(0.51), &NoConfidence)
        .unwrap();
    assert_eq!(m.pose.position.x, 0.51);
    let m = s
        .step(60_000, &object_seen_at(0.52), &NoConfidence)
        .unwrap();
    assert_eq!((m.utime, m.pose.position.x), (60_000, 0.52));
    // ... an unchanged one does not.
    assert!(
        s.step(70_000, &object_seen_at(0.52), &NoConfidence)
            .is_none()
    );
    // In the goal frame the object's pose is not the active one: no extra message.
    run(&mut s, 100_000, 10, true, &confident);
    assert_eq!(s.frame(), Frame::Goal);
    let mut grasped = object_seen_at(0.60);
    grasped.grasped = Some(true);
    let m = s.step(195_000, &grasped, &confident);
    assert!(m.is_none(), "{m:?}");
}

fn fingers(width: f64, busy: bool) -> Inputs {
    Inputs {
        grasped: Some(false),
        fingers: Some(Fingers { width, busy }),
        ..Inputs::default()
    }
}

#[test]
fn fingers_closed_on_nothing_arrest_the_object_frame() {
    let mut s = switcher();
    s.step(0, &fingers(0.08, false), &NoConfidence);
    // Closing is not a miss, nor is a grasp that holds something wide.
    s.step(10_000, &fingers(0.03, true), &NoConfidence);
    s.step(20_000, &fingers(0.002, true), &NoConfidence);
    assert!(!s.arrested());
    // Closed all the way, at rest, holding nothing: the pick missed.
    let m = s.step(30_000, &fingers(0.0, false), &NoConfidence).unwrap();
    assert!(
        m.arrest && m.reason.contains("closed on nothing"),
        "{}",
        m.reason
    );
    // Go-to-start lifts it, and fingers still closed then are not a new miss ...
    let mut reset = fingers(0.0, false);
    reset.reset = true;
    let m = s.step(40_000, &reset, &NoConfidence).unwrap();
    assert!(!m.arrest && m.frame == Frame::Object);
    s.step(50_000, &fingers(0.0, false), &NoConfidence);
    assert!(!s.arrested());
    // ... until they open and close on nothing again.
    s.step(60_000, &fingers(0.08, false), &NoConfidence);
    s.step(70_000, &fingers(0.0, false), &NoConfidence);
    assert!(s.arrested());

    // Switched off by config; and never in the goal frame (a release at the shelf opens).
    let mut off = FrameSwitcher::new(Config {
        arrest_on_missed_grasp: false,
        ..Config::default()
    });
    off.step(0, &fingers(0.08, false), &NoConfidence);
    off.step(10_000, &fingers(0.0, false), &NoConfidence);
    assert!(!off.arrested());
    let mut s = switcher();
    s.step(0, &fingers(0.08, false), &NoConfidence);
    run(&mut s, 10_000, 10, true, &confident);
    assert_eq!(s.frame(), Frame::Goal);
    // Dropped in the goal frame, fingers closing all the way: no arrest there.
    s.step(200_000, &fingers(0.0, false), &confident);
    assert!(!s.arrested());
    // Fingers found closed at start-up are no miss.
    let mut s = switcher();
    s.step(0, &fingers(0.0, false), &NoConfidence);
    assert!(!s.arrested());
}

#[test]
fn a_grasp_reported_on_closed_fingers_is_a_miss_not_a_grasp() {
    // The Franka Hand calls a grasp that closed on air successful (8 cm tolerance).
    let mut s = switcher();
    s.step(0, &fingers(0.08, false), &NoConfidence);
    let mut on_air = fingers(0.0, false);
    on_air.grasped = Some(true);
    for i in 1..20 {
        s.step(i * TICK_US, &on_air, &confident);
    }
    assert_eq!(s.frame(), Frame::Object, "no switch to the goal frame");
    assert!(s.arrested());
}

#[test]
fn a_tracked_object_pushed_too_far_unheld_arrests() {
    let executing = |x: f64, on: bool| Inputs {
        executing: Some(on),
        ..object_seen_at(x)
    };
    let mut s = switcher();
    s.step(0, &object_seen_at(0.55), &NoConfidence);
    // Outside an execution (the person putting the object back, say) nothing is measured.
    s.step(10_000, &object_seen_at(0.90), &NoConfidence);
    assert!(!s.arrested());
    // The execution begins; its first pose seen is where the object stood.
    s.step(20_000, &executing(0.55, true), &NoConfidence);
    // Pushed 19 cm: still within the 20 cm (a first, fast round pushes 15 cm).
    s.step(30_000, &object_seen_at(0.74), &NoConfidence);
    assert!(!s.arrested());
    let m = s
        .step(40_000, &object_seen_at(0.76), &NoConfidence)
        .unwrap();
    assert!(
        m.arrest && m.reason.contains("pushed 0.21 m"),
        "{}",
        m.reason
    );
    // The next execution measures afresh, from its own first pose (not a stale one).
    let mut reset = executing(0.76, false);
    reset.reset = true;
    s.step(50_000, &reset, &NoConfidence);
    s.step(
        60_000,
        &Inputs {
            executing: Some(true),
            ..Inputs::default()
        },
        &NoConfidence,
    );
    s.step(70_000, &object_seen_at(0.40), &NoConfidence);
    s.step(80_000, &object_seen_at(0.55), &NoConfidence);
    assert!(
        !s.arrested(),
        "measured from 0.40, the first pose of this execution"
    );
    s.step(90_000, &object_seen_at(0.61), &NoConfidence);
    assert!(s.arrested());
    // Held, it may travel: the goal frame leads.
    let mut reset = executing(0.55, false);
    reset.reset = true;
    s.step(100_000, &reset, &NoConfidence);
    s.step(110_000, &executing(0.55, true), &NoConfidence);
    run(&mut s, 120_000, 10, true, &confident);
    assert_eq!(s.frame(), Frame::Goal);
    let mut carried = object_seen_at(0.9);
    carried.grasped = Some(true);
    s.step(250_000, &carried, &confident);
    assert!(!s.arrested());
    // 0: no limit.
    let mut s = FrameSwitcher::new(Config {
        max_object_travel: 0.0,
        ..Config::default()
    });
    s.step(0, &executing(0.55, true), &NoConfidence);
    s.step(10_000, &object_seen_at(0.95), &NoConfidence);
    assert!(!s.arrested());
}

#[test]
fn world_mode_never_switches() {
    let cfg = Config {
        mode: Mode::World,
        ..Config::default()
    };
    let mut s = FrameSwitcher::new(cfg);
    let msgs = run(&mut s, 0, 100, true, &unconfident);
    assert!(
        msgs.iter()
            .all(|m| m.frame == Frame::World && !m.arrest && m.pose == Pose::IDENTITY)
    );
}

#[test]
fn the_end_effector_is_read_only_around_a_switch_that_checks_confidence() {
    let mut s = switcher();
    run(&mut s, 0, 10, false, &confident);
    // Open hand in the object frame: no use for it.
    assert!(!s.reads_ee_position(None) && !s.reads_ee_position(Some(false)));
    // A grasp report, and then the debounce that may switch on it.
    assert!(s.reads_ee_position(Some(true)));
    run(&mut s, 100_000, 2, true, &confident);
    assert!(s.reads_ee_position(None));
    // Switched and answered: the goal frame has no more use for it ...
    run(&mut s, 120_000, 10, true, &confident);
    assert_eq!(s.frame(), Frame::Goal);
    assert!(!s.reads_ee_position(None));
    // ... unless an answer is still awaited.
    let mut s = switcher();
    run(&mut s, 0, 10, false, &confident);
    run(&mut s, 100_000, 10, true, &|_: &str, _: DVec3| None);
    assert!(s.awaiting_confidence() && s.reads_ee_position(None));
    // The world mode never checks.
    let mut s = FrameSwitcher::new(Config {
        mode: Mode::World,
        ..Config::default()
    });
    assert!(!s.reads_ee_position(Some(true)));
    run(&mut s, 0, 10, true, &confident);
    assert!(!s.reads_ee_position(None));
}
