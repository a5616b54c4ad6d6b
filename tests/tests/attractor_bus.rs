//! The attractor generator through the bus (memq, lockstep on simulated time): a stand-in robot
//! answers FRANKA_COMMAND with FRANKA_STATE every 1 ms, the test plays the teacher on TELEOP and
//! the frame switcher on ACTIVE_FRAME, and everything is judged from what the node publishes.
//! Recording, training, executing, correcting, go-to-start, reset, save (and a failed save), load,
//! the dead-man and two policy frames.

#[path = "attractor_bus/world.rs"]
mod world;

use fluentpick_msgs::fluentpick::{ActiveFrame, Episode, FrankaCommand, MudsStatus, Teleop};
use glam::DVec3;
use world::*;

#[test]
fn a_state_before_any_teleop_is_held_without_the_deadman() {
    let mut w = World::new(|_| {});
    w.run_for(0.2);
    let cmd = w
        .commands
        .last()
        .expect("commands once a state arrived")
        .1
        .clone();
    assert_eq!(cmd.kind, FrankaCommand::KIND_HOLD);
    assert!(
        !cmd.deadman,
        "no teacher heard: the dead-man counts as released"
    );
    assert!(DVec3::from_array(cmd.attractor_position).distance(START) < 1e-12);
    let s = w.last_status();
    assert_eq!(s.phase, MudsStatus::PHASE_IDLE);
    assert_eq!(s.points, 0);
}

#[test]
fn recording_is_compliant_and_training_reports_the_demonstration() {
    let mut w = World::new(|_| {});
    w.run_for(0.1);
    let demo = w.record_demo(None);
    let during: Vec<&FrankaCommand> = w
        .commands
        .iter()
        .filter(|(t, _)| *t > demo.start + 20_000 && *t < demo.stop)
        .map(|(_, c)| c)
        .collect();
    assert!(
        during.len() > 300,
        "{} commands while recording",
        during.len()
    );
    for c in &during {
        assert_eq!(c.kind, FrankaCommand::KIND_COMPLIANT);
        assert_eq!(c.stiffness_translational, [0.0; 3]);
        assert_eq!(c.stiffness_rotational, [0.0; 3]);
    }
    assert!(
        w.statuses_between(demo.start, demo.stop)
            .any(|s| s.phase == MudsStatus::PHASE_RECORDING)
    );
    // The taught width: open until the teacher's "close" press, closed after it.
    let widths: Vec<(i64, f64)> = w
        .targets
        .iter()
        .filter(|(t, g)| *t > demo.start + 20_000 && *t < demo.stop && g.active)
        .map(|(t, g)| (*t, g.width))
        .collect();
    assert!(widths.iter().all(|&(t, wd)| if t < demo.close - 10_000 {
        wd == OPEN
    } else if t > demo.close + 20_000 {
        wd == 0.0
    } else {
        true
    }));

    let ep = &demo.episode;
    assert_eq!(ep.kind, Episode::KIND_DEMONSTRATION);
    assert_eq!(ep.outcome, Episode::OUTCOME_NONE);
    assert!(
        ep.note.starts_with("trained 1 frame(s): world"),
        "{}",
        ep.note
    );
    // The motion lasts MOVE_S (+ the still end); the still start is not counted.
    assert!(
        ep.duration_s > MOVE_S - 0.3 && ep.duration_s < MOVE_S + STILL_S + 0.05,
        "demonstration duration {}",
        ep.duration_s
    );
    assert!((20..=80).contains(&ep.points), "{} points", ep.points);
    w.run_for(0.3);
    let s = w.last_status();
    assert_eq!(s.phase, MudsStatus::PHASE_IDLE);
    assert_eq!(
        s.points, ep.points,
        "MUDS_STATUS reports the trained policy"
    );
    assert_eq!(s.frame, "world");
    assert!(s.alpha > 0.0);
    let (policy, meta) = w.policy_files("world");
    assert!(
        policy.is_file() && meta.is_file(),
        "autosaved after training"
    );
}

#[test]
fn go_to_start_then_execute_follows_the_taught_path_to_the_goal() {
    let mut w = World::new(|_| {});
    let demo = w.record_demo(None);
    assert!(
        w.robot.p.distance(END) < 1e-9,
        "the hand left the robot at the end"
    );
    let sent = w.now;
    w.go_to_start();
    let goto: Vec<&FrankaCommand> = w
        .commands_since(sent)
        .filter(|c| c.kind == FrankaCommand::KIND_GO_TO)
        .collect();
    assert!(goto.len() > 10);
    for c in &goto {
        assert!(
            DVec3::from_array(c.attractor_position).distance(START) < 1e-9,
            "GO_TO the recorded start"
        );
        assert_eq!(c.stiffness_translational, [600.0; 3]);
    }
    assert!(
        w.robot.p.distance(START) < 0.005,
        "arrived: {:?}",
        w.robot.p
    );
    assert_eq!(w.last_status().phase, MudsStatus::PHASE_IDLE);

    let from = w.now;
    let ep = w.execute_round(|_, _| {});
    assert_eq!(ep.kind, Episode::KIND_EXECUTION);
    assert_eq!(ep.outcome, Episode::OUTCOME_NONE);
    assert_eq!(ep.note, "goal reached");
    assert_eq!(ep.round, 1);
    assert_eq!(ep.feedback_s, 0.0);
    assert!(w.robot.p.distance(END) < 0.02, "ended at {:?}", w.robot.p);
    assert!(
        ep.duration_s > 0.5 && ep.duration_s < 3.0 * MOVE_S,
        "{}",
        ep.duration_s
    );
    let impedance = w
        .commands_since(from)
        .filter(|c| c.kind == FrankaCommand::KIND_IMPEDANCE)
        .count();
    assert!(
        impedance as f64 >= ep.duration_s * 100.0 - 2.0,
        "{impedance} IMPEDANCE commands"
    );
    let off = w.max_distance_from(&demo.path, from);
    eprintln!(
        "demonstration {:.2} s, {} points; execution {:.2} s, {off:.4} m off the path, ends {:.4} m from the goal",
        demo.episode.duration_s,
        demo.episode.points,
        ep.duration_s,
        w.robot.p.distance(END)
    );
    assert!(
        off < 0.015,
        "executed path strays {off} m from the taught one"
    );
    // The gripper closes where it was taught to: open at the start, closed at the goal.
    let active: Vec<f64> = w
        .targets
        .iter()
        .filter(|(t, g)| *t > from && g.active)
        .map(|(_, g)| g.width)
        .collect();
    assert!(
        active.first().unwrap() > &0.07 && active.last().unwrap() < &0.07,
        "{:?}..{:?}",
        active.first(),
        active.last()
    );
    w.run_for(0.2);
    let s = w.last_status();
    assert_eq!((s.phase, s.round), (MudsStatus::PHASE_IDLE, 1));
}

#[test]
fn gamma_steps_shorten_the_next_round_and_reset_restores_the_trained_behaviour() {
    let mut w = World::new(|_| {});
    let demo = w.record_demo(None);
    let trained_points = demo.episode.points;
    let (policy_file, _) = w.policy_files("world");
    let after_training = std::fs::read(&policy_file).unwrap();
    w.go_to_start();
    let base = w.execute_round(|_, _| {});
    assert_eq!(
        std::fs::read(&policy_file).unwrap(),
        after_training,
        "an uncorrected round saves nothing"
    );

    // A correction round: γ up every 100 ms while executing.
    w.go_to_start();
    let corrected = w.execute_round(|w, k| {
        if k % 10 == 0 {
            w.teacher.steps.push_back((1, 0));
        }
    });
    assert_eq!(corrected.kind, Episode::KIND_CORRECTION_ROUND);
    assert!(corrected.feedback_s > 0.05, "{}", corrected.feedback_s);
    assert_ne!(
        std::fs::read(&policy_file).unwrap(),
        after_training,
        "the corrected round was saved"
    );

    w.go_to_start();
    let faster = w.execute_round(|_, _| {});
    assert_eq!(faster.note, "goal reached");
    assert_eq!(faster.kind, Episode::KIND_EXECUTION);
    eprintln!(
        "execution {:.2} s; after a γ round ({:.2} s of feedback) {:.2} s",
        base.duration_s, corrected.feedback_s, faster.duration_s
    );
    assert!(
        faster.duration_s < 0.8 * base.duration_s,
        "γ corrections speed up the next round: {} s -> {} s",
        base.duration_s,
        faster.duration_s
    );
    assert!(w.robot.p.distance(END) < 0.02);

    w.press(Teleop::CMD_RESET);
    w.run_for(0.2);
    let s = w.last_status();
    assert_eq!(
        (s.round, s.points),
        (0, trained_points),
        "reset: round 0, the trained points"
    );
    w.go_to_start();
    let again = w.execute_round(|_, _| {});
    assert!(
        (again.duration_s - base.duration_s).abs() < 0.03 * base.duration_s,
        "after reset the round takes as long as the first: {} vs {}",
        again.duration_s,
        base.duration_s
    );
}

#[test]
fn an_attractor_correction_shifts_the_path_and_reset_undoes_it() {
    let mid = (START.x + END.x) / 2.0;
    let mut w = World::new(|_| {});
    let demo = w.record_demo(None);
    w.go_to_start();
    let from = w.now;
    w.execute_round(|_, _| {});
    let base_z = w.max_z_since(from);
    assert!(
        (base_z - Z).abs() < 0.005,
        "the taught path is flat: max z {base_z}"
    );
    let base_mid_z = w.z_where_x_passes(mid, from);

    // Push up (+z, half the stick) for 0.1 s as the robot nears the middle; the teacher stops
    // the round once past it (the corrected labels reach the goal too: the GP is smooth).
    w.go_to_start();
    let round = w.push_up_round_near(mid);
    assert_eq!(round.kind, Episode::KIND_CORRECTION_ROUND);
    assert_eq!(round.note, "stopped by the teacher");
    assert!(
        (round.feedback_s - 0.1).abs() < 0.015,
        "{}",
        round.feedback_s
    );

    // The next round, uncorrected, rises where it was pushed.
    w.go_to_start();
    let from = w.now;
    let mut passed_at = None;
    w.execute_round(|w, k| {
        if passed_at.is_none() && w.robot.p.x > mid + 0.02 {
            passed_at = Some(k);
            w.teacher.commands.push_back(Teleop::CMD_STOP);
        }
    });
    let raised_mid_z = w.z_where_x_passes(mid, from);
    eprintln!("z at mid-path: {base_mid_z:.4} m, after the push {raised_mid_z:.4} m");
    assert!(
        raised_mid_z > base_mid_z + 0.01,
        "the path rises where it was pushed: z {base_mid_z} -> {raised_mid_z} at x = {mid}"
    );

    w.press(Teleop::CMD_RESET);
    w.go_to_start();
    let from = w.now;
    let again = w.execute_round(|_, _| {});
    assert_eq!(again.note, "goal reached");
    // It starts within the 5 mm start tolerance of the recorded start, then stays flat.
    let reset_z = w.max_z_since(from);
    assert!(
        reset_z < Z + 0.006,
        "reset restores the flat path: max z {reset_z}"
    );
    assert!((w.z_where_x_passes(mid, from) - base_mid_z).abs() < 0.002);
    assert!(w.max_distance_from(&demo.path, from) < 0.015);
}

#[test]
fn a_loaded_policy_commands_bit_for_bit_what_the_saved_one_did() {
    let mut a = World::new(|_| {});
    a.record_demo(None);
    a.go_to_start();
    a.execute_round(|w, k| {
        if k % 20 == 0 {
            w.teacher.steps.push_back((1, 0));
        }
        let mid = (START.x + END.x) / 2.0;
        w.teacher.correction = if (w.robot.p.x - mid).abs() < 0.03 {
            [0.0, 0.5, 0.0]
        } else {
            [0.0; 3]
        };
    });
    a.teacher.correction = [0.0; 3];
    a.run_for(0.1);
    let dir = a.policy_dir().to_path_buf();

    // A fresh node that loads, and one that does not: driven by the same scripted states.
    let script = Replay::along(&a.demo_path());
    let t0 = a.now + 1_000_000;
    let saved = script.run(&mut a.bus, false, t0);
    let mut fresh = Replay::fresh_node(&dir);
    let loaded = script.run(&mut fresh, true, t0);
    let impedance = |out: &[Vec<u8>]| {
        out.iter()
            .filter(|b| command_kind(b) == Some(FrankaCommand::KIND_IMPEDANCE))
            .count()
    };
    assert!(impedance(&saved) > 50, "the saved policy executes");
    assert_eq!(saved.len(), loaded.len());
    for (i, (x, y)) in saved.iter().zip(&loaded).enumerate() {
        assert!(x == y, "message {i} differs after CMD_LOAD");
    }
    let mut unloaded = Replay::fresh_node(&dir);
    let without = script.run(&mut unloaded, false, t0);
    assert_eq!(
        impedance(&without),
        0,
        "without CMD_LOAD there is nothing to execute"
    );
}

#[test]
fn releasing_the_deadman_mid_execution_holds_and_aborts() {
    for (release, note) in [
        (Release::Deadman, "dead-man released"),
        (Release::Disconnect, "gamepad disconnected"),
        (Release::Silence, "dead-man released"),
    ] {
        let mut w = World::new(|_| {});
        w.record_demo(None);
        w.go_to_start();
        w.press(Teleop::CMD_EXECUTE);
        w.run_for(0.5);
        assert_eq!(w.last_status().phase, MudsStatus::PHASE_EXECUTING);
        let moved = w.robot.p;
        assert!(moved.distance(START) > 0.01, "moving before the release");
        let at = w.now;
        match release {
            Release::Deadman => w.teacher.deadman = false,
            Release::Disconnect => w.teacher.connected = false,
            Release::Silence => w.teacher.silent = true,
        }
        w.run_for(0.5);
        let ep = w.episodes.last().expect("the execution ended").clone();
        assert_eq!(ep.outcome, Episode::OUTCOME_ABORTED, "{release:?}");
        assert_eq!(ep.note, note, "{release:?}");
        let first_hold = w
            .commands
            .iter()
            .find(|(t, c)| *t >= at && c.kind == FrankaCommand::KIND_HOLD)
            .expect("HOLD after the release");
        let delay_s = (first_hold.0 - at) as f64 * 1e-6;
        let limit = if release == Release::Silence {
            0.27
        } else {
            0.011
        };
        assert!(delay_s <= limit, "{release:?}: HOLD after {delay_s} s");
        assert!(!first_hold.1.deadman);
        assert!(
            w.commands_since(first_hold.0)
                .all(|c| c.kind == FrankaCommand::KIND_HOLD)
        );
        let stopped = w.robot.p;
        w.run_for(0.3);
        assert!(w.robot.p.distance(stopped) < 1e-9, "the robot holds still");
        assert_eq!(w.last_status().phase, MudsStatus::PHASE_IDLE);
    }
}

#[test]
fn two_frames_each_get_a_policy_and_the_goal_frame_carries_the_motion_along() {
    let mut w = World::new(|_| {});
    let object = frame_msg("object", OBJECT_POSE, false);
    let goal = frame_msg("goal", GOAL_POSE, false);
    let demo = w.record_demo(Some((object.clone(), goal.clone())));
    assert!(
        demo.episode
            .note
            .starts_with("trained 2 frame(s): goal, object"),
        "{}",
        demo.episode.note
    );

    // Execute with the goal moved 3 cm in +y: the switch happens where it did while teaching.
    let shift = DVec3::new(0.0, 0.03, 0.0);
    let moved_goal = frame_msg("goal", GOAL_POSE + shift, false);
    w.go_to_start();
    w.publish_frame(&object);
    w.run_for(0.2);
    assert_eq!(w.last_status().frame, "object");
    assert!(w.last_status().points > 0);
    let ep = w.execute_round(|w, _| {
        let f = if w.robot.p.x < SWITCH_X {
            &object
        } else {
            &moved_goal
        };
        w.publish_frame(f);
    });
    assert_eq!(ep.note, "goal reached");
    eprintln!(
        "moved goal: ends {:.4} m from the moved goal, {:.4} m from the taught one",
        w.robot.p.distance(END + shift),
        w.robot.p.distance(END)
    );
    assert!(
        w.robot.p.distance(END + shift) < 0.015 && w.robot.p.distance(END) > 0.02,
        "the goal policy ends at the moved goal: {:?}",
        w.robot.p
    );
    assert!(
        w.statuses.iter().any(|(_, s)| s.frame == "goal"
            && s.phase == MudsStatus::PHASE_EXECUTING
            && s.points > 0)
    );

    // An arrest on ACTIVE_FRAME stops the motion and says why.
    w.go_to_start();
    w.publish_frame(&object);
    w.press(Teleop::CMD_EXECUTE);
    w.run_for(0.3);
    let mut arrest = frame_msg("object", OBJECT_POSE, true);
    arrest.reason = "goal policy not confident here".into();
    w.publish_frame(&arrest);
    w.run_for(0.1);
    let ep = w.episodes.last().unwrap();
    assert_eq!(ep.outcome, Episode::OUTCOME_ARRESTED);
    assert!(ep.note.contains("not confident"), "{}", ep.note);
    assert_eq!(w.commands.last().unwrap().1.kind, FrankaCommand::KIND_HOLD);
}

fn frame_msg(name: &str, p: DVec3, arrest: bool) -> ActiveFrame {
    ActiveFrame {
        frame: name.into(),
        position: p.to_array(),
        orientation: [1.0, 0.0, 0.0, 0.0],
        arrest,
        reason: format!("{name} frame"),
        ..Default::default()
    }
}

/// Go-to-start targets the first recorded tick, after training and after CMD_LOAD alike (the
/// recorded start is saved with the policies).
#[test]
fn go_to_start_after_load_targets_the_same_start() {
    let mut a = World::new(|_| {});
    a.record_demo(None);
    let go_to_target = |w: &mut World| {
        let from = w.now;
        w.press(Teleop::CMD_GO_TO_START);
        w.run_for(0.05);
        let c = w
            .commands_since(from)
            .find(|c| c.kind == FrankaCommand::KIND_GO_TO)
            .expect("GO_TO")
            .clone();
        (c.attractor_position, c.attractor_orientation)
    };
    let trained = go_to_target(&mut a);
    let dir = a.policy_dir();
    let mut b = World::new(|c| c.policy_dir = dir);
    b.robot.p = END;
    b.run_for(0.05);
    b.press(Teleop::CMD_LOAD);
    let loaded = go_to_target(&mut b);
    assert_eq!(trained, loaded, "go-to-start after CMD_LOAD");
}

#[test]
fn cmd_save_writes_the_policies_and_a_failed_save_is_counted_not_fatal() {
    let mut w = World::new(|c| c.autosave = false);
    w.record_demo(None);
    let (policy, meta) = w.policy_files("world");
    assert!(!policy.exists(), "no autosave: nothing written yet");
    w.press(Teleop::CMD_SAVE);
    w.run_for(0.2);
    assert!(
        policy.is_file() && meta.is_file(),
        "CMD_SAVE wrote both files"
    );
    assert_eq!(
        (w.last_status().saves, w.last_status().save_failures),
        (1, 0)
    );
    let trained = std::fs::read(&policy).unwrap();

    // A corrected round changes the policy in memory only, until the next CMD_SAVE.
    w.go_to_start();
    let mid = (START.x + END.x) / 2.0;
    w.push_up_round_near(mid);
    w.run_for(0.2);
    assert_eq!(std::fs::read(&policy).unwrap(), trained);
    w.press(Teleop::CMD_SAVE);
    w.run_for(0.2);
    assert_ne!(
        std::fs::read(&policy).unwrap(),
        trained,
        "the corrected policy saved"
    );
    assert_eq!(w.last_status().saves, 2);

    // The policy directory becomes unwritable (here: a file stands in its place). The save
    // fails, MUDS_STATUS counts it, and the robot still executes the policy in memory (reset
    // to the trained one, which runs to the goal).
    w.press(Teleop::CMD_RESET);
    let dir = w.policy_dir();
    std::fs::remove_dir_all(&dir).unwrap();
    std::fs::write(&dir, b"not a directory").unwrap();
    w.press(Teleop::CMD_SAVE);
    w.run_for(0.2);
    assert_eq!(
        (w.last_status().saves, w.last_status().save_failures),
        (2, 1)
    );
    w.go_to_start();
    let e = w.execute_round(|_, _| {});
    assert_eq!(e.note, "goal reached", "{e:?}");
}
