//! The pick analysis on hand-made logs.

use super::*;

fn robot(utime: i64, speed: f64) -> FrankaState {
    FrankaState {
        utime,
        linear_velocity: [speed * 0.6, speed * 0.8, 0.0],
        ..Default::default()
    }
}

fn hand(utime: i64, moving: bool, is_grasped: bool, motion_start_utime: i64) -> GripperState {
    GripperState {
        utime,
        moving,
        is_grasped,
        motion_start_utime,
        ..Default::default()
    }
}

fn episode(round: i32, kind: i8, start_utime: i64, end_utime: i64) -> Episode {
    Episode {
        round,
        kind,
        outcome: Episode::OUTCOME_SUCCESS,
        start_utime,
        end_utime,
        ..Default::default()
    }
}

/// The hand moves at `speeds[i]` in 10 ms steps from t = 0; the fingers move from
/// `close_ms` and hold from `hold_ms` (the hand reports that motion's start); one execution
/// spans the whole.
fn run(speeds: &[f64], close_ms: i64, hold_ms: i64) -> PickAnalyzer {
    let mut a = PickAnalyzer::new();
    for (i, &s) in speeds.iter().enumerate() {
        let t = i as i64 * 10_000;
        a.robot(&robot(t, s));
        let moving = t >= close_ms * 1000 && t < hold_ms * 1000;
        let start = if t >= close_ms * 1000 {
            close_ms * 1000
        } else {
            0
        };
        a.gripper(&hand(t, moving, t >= hold_ms * 1000, start));
    }
    a.episode(&episode(
        7,
        Episode::KIND_EXECUTION,
        0,
        speeds.len() as i64 * 10_000,
    ));
    a
}

fn grasp(a: &PickAnalyzer, i: usize) -> Grasped {
    a.episodes()[i].grasp.expect("a grasp")
}

#[test]
fn misses_that_started_sooner_than_any_grasp_that_held_say_so() {
    let episode = |grasp_start: Option<f64>, miss_start: Option<f64>| EpisodePick {
        round: 1,
        kind: Episode::KIND_EXECUTION,
        outcome: 0,
        duration_s: 3.0,
        grasp: grasp_start.map(|t| Grasped {
            closing_start_s: t,
            grasp_s: t + 0.1,
            speed_at_grasp: 0.05,
            min_speed_while_closing: 0.04,
            close_command_s: 0.0,
        }),
        closing: miss_start.map(|t| ClosingAt {
            closing_s: t,
            object_ahead_m: 0.064,
            object_beside_m: 0.007,
        }),
    };
    let text = |episodes: &[EpisodePick]| PickAnalyzer::sum(episodes.iter()).missed.text().unwrap();
    // Fingers that held started at 0.74 s and later; the miss started at 0.58 s.
    let sooner = text(&[
        episode(Some(0.9), None),
        episode(None, Some(0.58)),
        episode(Some(0.74), None),
    ]);
    assert!(
        sooner.contains("by 0.58 s into the motion: sooner than any closing that held (0.74 s)"),
        "{sooner}"
    );
    // A miss later than a grasp that held is not the delay's doing: nothing more is said.
    let later = text(&[episode(Some(0.5), None), episode(None, Some(0.58))]);
    assert!(!later.contains("sooner"), "{later}");
    // Nothing held: no comparison.
    assert!(!text(&[episode(None, Some(0.58))]).contains("sooner"));
}

#[test]
fn a_closing_on_air_says_where_the_object_was_from_the_fingers() {
    // The hand at the origin moving along +x at 5 cm/s, the object 7 cm ahead and 1 cm to
    // the side; the fingers open and start closing at 0.1 s, never holding.
    let mut a = PickAnalyzer::new();
    a.object(&NamedPose {
        valid: true,
        position: [0.07, 0.01, 0.0],
        ..Default::default()
    });
    let state = |t: i64| FrankaState {
        utime: t,
        position: [0.0, 0.0, 0.1],
        orientation: [0.0, 1.0, 0.0, 0.0],
        linear_velocity: [0.05, 0.0, 0.0],
        ..Default::default()
    };
    let fingers = |t: i64, moving: bool, width: f64| GripperState {
        utime: t,
        moving,
        width,
        ..Default::default()
    };
    for (t, moving, width) in [
        (0, false, 0.08),
        (100_000, true, 0.08),
        (120_000, true, 0.075),
        (300_000, false, 0.0),
        // Opening again: not a closing.
        (400_000, true, 0.0),
        (420_000, true, 0.01),
        (600_000, false, 0.08),
    ] {
        a.robot(&state(t));
        a.gripper(&fingers(t, moving, width));
    }
    a.episode(&Episode {
        kind: Episode::KIND_EXECUTION,
        start_utime: 0,
        end_utime: 700_000,
        ..Default::default()
    });
    let e = &a.episodes()[0];
    assert!(e.grasp.is_none());
    let c = e.closing.expect("the closing is seen");
    assert!((c.closing_s - 0.1).abs() < 1e-9);
    assert!((c.object_ahead_m - 0.07).abs() < 1e-9, "{c:?}");
    assert!((c.object_beside_m - 0.01).abs() < 1e-9, "{c:?}");
    let missed = a.executions().missed;
    assert_eq!(missed.count, 1);
    let text = missed.text().unwrap();
    assert!(
        text.contains("7.0 cm ahead") && text.contains("1.0 cm to the side"),
        "{text}"
    );
    // Without a tracked object, nothing is said.
    let mut b = PickAnalyzer::new();
    b.robot(&state(0));
    b.gripper(&fingers(100_000, true, 0.08));
    b.gripper(&fingers(120_000, true, 0.07));
    assert!(b.closings.is_empty());
    assert_eq!(MissedClosings::NONE.text(), None);
}

#[test]
fn a_hand_that_keeps_pushing_picks_on_the_move() {
    let mut speeds = vec![0.2; 100];
    speeds[60..].fill(0.3);
    let a = run(&speeds, 400, 600);
    assert_eq!(a.episodes()[0].round, 7);
    let g = grasp(&a, 0);
    assert!((g.closing_start_s - 0.4).abs() < 1e-9);
    assert!((g.grasp_s - 0.6).abs() < 1e-9);
    assert!((g.speed_at_grasp - 0.3).abs() < 1e-12);
    assert!((g.min_speed_while_closing - 0.2).abs() < 1e-12);
    assert!(g.on_the_move());
    let s = a.executions();
    assert_eq!((s.executions, s.grasped, s.on_the_move), (1, 1, 1));
    assert_eq!(s.mean_speed_text(), "mean speed at grasp 0.300 m/s");
}

#[test]
fn the_close_command_the_delay_and_the_time_after_the_grasp_are_summed_up() {
    // Two executions of 1 s: close sent at 0.1 s, fingers from 0.4 s (a 0.3 s delay), held
    // at 0.6 s; then one whose hand does not say when its command went.
    let mut a = PickAnalyzer::new();
    for (k, command) in [100_000, 0].into_iter().enumerate() {
        let t0 = k as i64 * 1_000_000;
        for i in 0..100i64 {
            let t = t0 + i * 10_000;
            a.robot(&robot(t, 0.2));
            let mut h = hand(t, (40..60).contains(&i), i >= 60, t0 + 400_000);
            h.last_command_utime = if command > 0 { t0 + command } else { 0 };
            a.gripper(&h);
        }
        a.gripper(&hand(t0 + 999_000, false, false, 0));
        let mut e = episode(k as i32, Episode::KIND_EXECUTION, t0, t0 + 1_000_000);
        e.duration_s = 1.0;
        a.episode(&e);
    }
    let g = grasp(&a, 0);
    assert!((g.close_command_s - 0.1).abs() < 1e-9, "{g:?}");
    assert!(grasp(&a, 1).close_command_s.is_nan());
    let s = a.summary(|_| true);
    assert_eq!(s.grasped, 2);
    assert!((s.timing.close_command_s - 0.1).abs() < 1e-9, "{s:?}");
    assert!((s.timing.delay_s - 0.3).abs() < 1e-9, "{s:?}");
    assert!((s.timing.grasp_s - 0.6).abs() < 1e-9, "{s:?}");
    assert!((s.timing.after_grasp_s - 0.4).abs() < 1e-9, "{s:?}");
}

#[test]
fn a_hand_that_rests_while_the_fingers_close_is_not_on_the_move() {
    // It stops for 50 ms in the middle of the closing, then sets off again before the grasp.
    let mut speeds = vec![0.2; 100];
    speeds[45..50].fill(0.0);
    let a = run(&speeds, 400, 600);
    let g = grasp(&a, 0);
    assert_eq!(g.min_speed_while_closing, 0.0);
    assert!((g.speed_at_grasp - 0.2).abs() < 1e-12);
    assert!(!g.on_the_move());
    assert_eq!(a.executions().on_the_move, 0);
    // A stop before the fingers start does not count against the pick.
    let mut speeds = vec![0.2; 100];
    speeds[20..30].fill(0.0);
    assert!(grasp(&run(&speeds, 400, 600), 0).on_the_move());
}

#[test]
fn the_window_starts_when_the_fingers_of_the_grasp_started() {
    // The hand reports the moving flag from the command (franka backend: `busy`), but the
    // fingers' start from the width: the stop before they started does not count.
    let mut a = PickAnalyzer::new();
    for i in 0..100i64 {
        let t = i * 10_000;
        a.robot(&robot(t, if (30..35).contains(&i) { 0.0 } else { 0.1 }));
        let start = if i >= 50 { 500_000 } else { 0 };
        a.gripper(&hand(t, (20..60).contains(&i), i >= 60, start));
    }
    a.episode(&episode(1, Episode::KIND_EXECUTION, 0, 1_000_000));
    let g = grasp(&a, 0);
    assert!((g.closing_start_s - 0.5).abs() < 1e-9, "{g:?}");
    assert!(g.on_the_move());
    // Without a reported start, the window opens as the moving flag rose, at 0.2 s.
    let mut a = PickAnalyzer::new();
    for i in 0..100i64 {
        let t = i * 10_000;
        a.robot(&robot(t, if (30..35).contains(&i) { 0.0 } else { 0.1 }));
        a.gripper(&hand(t, (20..60).contains(&i), i >= 60, 0));
    }
    a.episode(&episode(1, Episode::KIND_EXECUTION, 0, 1_000_000));
    let g = grasp(&a, 0);
    assert!((g.closing_start_s - 0.2).abs() < 1e-9, "{g:?}");
    assert!(!g.on_the_move());
}

#[test]
fn an_episode_without_a_grasp_is_reported_as_such() {
    let a = run(&[0.1; 50], 200, 10_000);
    assert_eq!(a.episodes()[0].round, 7);
    assert!(a.episodes()[0].grasp.is_none());
    let s = a.executions();
    assert_eq!((s.executions, s.grasped), (1, 0));
    assert!(s.mean_speed_at_grasp.is_nan());
    assert_eq!(s.mean_speed_text(), "nothing grasped");
}

#[test]
fn a_grasp_stamped_just_after_its_episode_ended_still_belongs_to_it() {
    let mut a = PickAnalyzer::new();
    a.robot(&robot(0, 0.1));
    a.gripper(&hand(0, true, false, 0));
    a.gripper(&hand(1_020_000, false, true, 100));
    a.episode(&episode(1, Episode::KIND_EXECUTION, 0, 1_000_000));
    a.gripper(&hand(1_500_000, false, false, 0));
    a.gripper(&hand(3_000_000, false, true, 2_900_000));
    a.episode(&episode(2, Episode::KIND_EXECUTION, 2_000_000, 2_800_000));
    assert!(a.episodes()[0].grasp.is_some());
    // 200 ms after the end, it is not the episode's.
    assert!(a.episodes()[1].grasp.is_none());
}

#[test]
fn an_episode_logged_before_its_grasp_still_gets_it() {
    let mut a = PickAnalyzer::new();
    a.robot(&robot(0, 0.1));
    a.gripper(&hand(0, true, false, 0));
    // Over udpm the EPISODE of another process may arrive before the hand's last state.
    a.episode(&episode(1, Episode::KIND_EXECUTION, 0, 1_000_000));
    a.gripper(&hand(990_000, false, true, 10));
    assert!((grasp(&a, 0).grasp_s - 0.99).abs() < 1e-9);
}

#[test]
fn grasps_belong_to_the_episode_they_happen_in() {
    let mut a = PickAnalyzer::new();
    // The demonstration grasps (0-1 s) and opens; an execution grasps again (2-3 s).
    for (t, moving, held, start) in [
        (100_000, true, false, 100_000),
        (300_000, false, true, 100_000),
        (1_500_000, true, false, 1_500_000),
        (1_600_000, false, false, 1_500_000),
        (2_200_000, true, false, 2_200_000),
        (2_400_000, false, true, 2_200_000),
    ] {
        a.robot(&robot(t, 0.05));
        a.gripper(&hand(t, moving, held, start));
    }
    a.episode(&episode(0, Episode::KIND_DEMONSTRATION, 0, 1_000_000));
    a.episode(&episode(1, Episode::KIND_EXECUTION, 2_000_000, 3_000_000));
    let kinds: Vec<i8> = a.episodes().iter().map(|e| e.kind).collect();
    assert_eq!(
        kinds,
        [Episode::KIND_DEMONSTRATION, Episode::KIND_EXECUTION]
    );
    assert!((grasp(&a, 0).grasp_s - 0.3).abs() < 1e-9);
    // The execution's closing started with its own motion at 2.2 s, not the opening.
    assert!((grasp(&a, 1).closing_start_s - 0.2).abs() < 1e-9);
    assert_eq!(a.executions().executions, 1);
}

#[test]
fn executions_are_those_after_the_last_corrected_round_of_the_last_teaching() {
    let mut a = PickAnalyzer::new();
    // A teaching, then a second one whose rounds are numbered from 1 again.
    let plan = [
        (0, Episode::KIND_DEMONSTRATION),
        (1, Episode::KIND_CORRECTION_ROUND),
        (2, Episode::KIND_EXECUTION),
        (3, Episode::KIND_CORRECTION_ROUND),
        (4, Episode::KIND_EXECUTION),
        (5, Episode::KIND_EXECUTION),
        (0, Episode::KIND_DEMONSTRATION),
        (1, Episode::KIND_CORRECTION_ROUND),
        (2, Episode::KIND_EXECUTION),
        (3, Episode::KIND_EXECUTION),
        (4, Episode::KIND_EXECUTION),
    ];
    for (i, &(round, kind)) in plan.iter().enumerate() {
        let t = i as i64 * 1_000_000;
        a.robot(&robot(t, 0.1));
        a.gripper(&hand(t + 100_000, true, false, t + 100_000));
        a.gripper(&hand(t + 200_000, false, true, t + 100_000));
        a.gripper(&hand(t + 500_000, false, false, t + 100_000));
        a.episode(&episode(round, kind, t, t + 900_000));
    }
    assert_eq!(a.episodes().len(), plan.len());
    assert_eq!(a.executions().executions, 3);
    // A run's own autonomous executions are its last ones, whatever their numbers; never
    // more than the log has.
    assert_eq!(a.last_executions(2).executions, 2);
    assert_eq!(a.last_executions(9).executions, 6);
    assert_eq!(a.last_executions(0).executions, 0);
    let firsts = a.summary(|e| e.kind == Episode::KIND_DEMONSTRATION);
    assert_eq!((firsts.executions, firsts.grasped), (2, 2));
}

#[test]
fn a_non_finite_velocity_is_ignored() {
    let mut a = PickAnalyzer::new();
    a.robot(&robot(0, 0.1));
    a.robot(&FrankaState {
        utime: 5_000,
        linear_velocity: [f64::NAN, 0.0, 0.0],
        ..Default::default()
    });
    a.gripper(&hand(0, true, false, 0));
    a.gripper(&hand(10_000, false, true, 1));
    a.episode(&episode(1, Episode::KIND_EXECUTION, 0, 20_000));
    assert!((grasp(&a, 0).speed_at_grasp - 0.1).abs() < 1e-12);
}

/// A log of one execution in which the hand closes on the move at 0.1 m/s, with one
/// FRANKA_STATE that does not decode.
fn write_sample_log(path: &Path) {
    use fluentpick_lcm::log::LogWriter;
    let mut w = LogWriter::create(path).unwrap();
    for i in 0..50i64 {
        let t = i * 10_000;
        w.write(t, "FRANKA_STATE", &robot(t, 0.1).encode().unwrap())
            .unwrap();
        let start = if i >= 10 { 100_000 } else { 0 };
        let g = hand(t, (10..20).contains(&i), i >= 20, start);
        w.write(t, "FRANKA_GRIPPER_STATE", &g.encode().unwrap())
            .unwrap();
    }
    w.write(500_000, "FRANKA_STATE", b"not a state").unwrap();
    let e = episode(3, Episode::KIND_EXECUTION, 0, 490_000);
    w.write(500_000, "EPISODE", &e.encode().unwrap()).unwrap();
    w.sync().unwrap();
}

#[test]
fn a_log_is_read_and_what_does_not_decode_is_counted() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("picks.lcmlog");
    write_sample_log(&path);
    let picks = picks_in_log(&path, PickChannels::default()).unwrap();
    let a = &picks.analysis;
    assert_eq!(picks.undecodable, 1);
    assert_eq!(picks.damaged_stretches, 0);
    assert!(
        picks
            .loss_text()
            .unwrap()
            .contains("1 messages did not decode")
    );
    assert_eq!(a.episodes()[0].round, 3);
    let g = grasp(a, 0);
    assert!((g.closing_start_s - 0.1).abs() < 1e-9 && (g.grasp_s - 0.2).abs() < 1e-9);
    assert!(g.on_the_move());
    assert!(picks_in_log(&dir.path().join("missing"), PickChannels::default()).is_err());
}

#[test]
fn a_damaged_log_says_what_it_lost() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("picks.lcmlog");
    write_sample_log(&path);
    // An event header in the middle broken (its sync word): the reader resynchronises at
    // the next event and reports the stretch it skipped.
    let mut bytes = std::fs::read(&path).unwrap();
    let sync = 0xEDA1_DA01u32.to_be_bytes();
    let headers: Vec<usize> = (0..bytes.len() - 4)
        .filter(|&i| bytes[i..i + 4] == sync)
        .collect();
    let mid = headers[headers.len() / 2];
    bytes[mid] ^= 0xFF;
    std::fs::write(&path, &bytes).unwrap();
    let picks = picks_in_log(&path, PickChannels::default()).unwrap();
    assert!(
        picks.damaged_stretches >= 1 && picks.damaged_bytes > 0,
        "{picks:?}"
    );
    assert!(!picks.whole());
    assert!(picks.loss_text().unwrap().contains("damaged"));
}
