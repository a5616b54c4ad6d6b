//! Executing: the motion, its end, the dead-man, γ, going to the start, arrests and idle.

use super::*;

#[test]
fn executes_toward_the_taught_motion_and_stops_at_the_goal() {
    let (mut core, mut t, mut us) = trained();
    execute_from(&mut core, &mut t, &mut us, START);
    assert_eq!(core.phase(), Phase::Executing);
    // Integrate a crude first-order robot that moves a fraction of the way to the attractor.
    let mut p = START;
    let mut episodes = Vec::new();
    for _ in 0..2000 {
        us += 10_000;
        let out = step_at_rest(&mut core, us, p, &[t.hold(us)]);
        episodes.extend(out.episodes);
        if core.phase() != Phase::Executing {
            break;
        }
        let cmd = out.command.unwrap();
        assert_eq!(cmd.kind, FrankaCommand::KIND_IMPEDANCE);
        let target = DVec3::from_array(cmd.attractor_position);
        assert!(
            (target - p).abs().max_element() <= 0.04 + 1e-9,
            "attractor within the 4 cm bound"
        );
        p += (target - p) * 0.5;
    }
    assert_eq!(core.phase(), Phase::Idle);
    assert_eq!(episodes.len(), 1);
    assert_eq!(episodes[0].note, "goal reached");
    assert!(p.distance(END) < 0.03, "ended at {p:?}");
    assert_eq!(core.round(), 1);
}

#[test]
fn a_hurried_motion_is_held_at_its_taught_end_and_comes_to_rest_there() {
    let (mut core, mut t, mut us) = trained_with(AttractorConfig {
        hold_at_taught_end: true,
        ..cfg()
    });
    execute_from(&mut core, &mut t, &mut us, START);
    let heading = (END - START).normalize();
    // A 1 kg hand on the commanded spring, critically damped at the base stiffness: it has
    // momentum, so a target past the end carries it past.
    let (mut p, mut v) = (START, DVec3::ZERO);
    let mut episodes = Vec::new();
    let mut furthest = f64::NEG_INFINITY;
    for step in 0..2000 {
        us += 10_000;
        // γ+ all along the way, up to its ceiling of 5.
        let hurry = Teleop {
            gamma_step: 1,
            ..t.hold(us)
        };
        let out = core.step(
            us,
            Inputs {
                state: Some(&state(us, p, v)),
                teleop: &[hurry],
                ..Default::default()
            },
        );
        episodes.extend(out.episodes);
        if core.phase() != Phase::Executing {
            break;
        }
        let cmd = out.command.unwrap();
        let target = DVec3::from_array(cmd.attractor_position);
        assert!(
            (target - END).dot(heading) <= 1e-9,
            "the attractor points past the end at step {step}: {target:?}"
        );
        let k = DVec3::from_array(cmd.stiffness_translational);
        let d = 2.0 * DVec3::splat(600.0_f64.sqrt());
        for _ in 0..10 {
            v += (k * (target - p) - d * v) * 1e-3;
            p += v * 1e-3;
        }
        furthest = furthest.max((p - END).dot(heading));
    }
    assert_eq!(episodes.len(), 1);
    assert_eq!(episodes[0].note, "goal reached");
    assert!(p.distance(END) < 0.02, "came to rest at {p:?}");
    assert!(furthest < 0.005, "went {furthest} m past the end");
}

#[test]
fn releasing_the_deadman_aborts_and_holds() {
    let (mut core, mut t, mut us) = trained();
    execute_from(&mut core, &mut t, &mut us, START);
    us += 10_000;
    let released = Teleop {
        deadman: false,
        ..t.hold(us)
    };
    let out = step_at_rest(&mut core, us, START, &[released]);
    assert_eq!(core.phase(), Phase::Idle);
    assert_eq!(out.episodes[0].outcome, Episode::OUTCOME_ABORTED);
    let cmd = out.command.unwrap();
    assert_eq!(cmd.kind, FrankaCommand::KIND_HOLD);
    assert!(!cmd.deadman);
}

#[test]
fn silence_from_the_teacher_counts_as_a_released_deadman() {
    let (mut core, mut t, mut us) = trained();
    execute_from(&mut core, &mut t, &mut us, START);
    for _ in 0..30 {
        us += 10_000;
        core.step(
            us,
            Inputs {
                state: Some(&state(us, START, DVec3::ZERO)),
                ..Default::default()
            },
        );
    }
    assert_eq!(
        core.phase(),
        Phase::Idle,
        "0.3 s without TELEOP ends the execution"
    );
}

#[test]
fn gamma_corrections_lengthen_the_attractor_and_reset_undoes_them() {
    let (mut core, mut t, mut us) = trained();
    let mid = START.lerp(END, 0.5);
    let attractor_at = |core: &mut AttractorCore, us: i64, teleop: &[Teleop]| {
        let out = core.step(
            us,
            Inputs {
                state: Some(&state(us, mid, DVec3::ZERO)),
                teleop,
                ..Default::default()
            },
        );
        (DVec3::from_array(out.command.unwrap().attractor_position) - mid).length()
    };
    us += 10_000;
    let go = t.say(us, Teleop::CMD_EXECUTE);
    let before = attractor_at(&mut core, us, &[go]);
    for _ in 0..10 {
        us += 10_000;
        let faster = Teleop {
            gamma_step: 1,
            ..t.hold(us)
        };
        attractor_at(&mut core, us, &[faster]);
    }
    us += 10_000;
    let after = attractor_at(&mut core, us, &[t.hold(us)]);
    assert!(
        after > before * 1.3,
        "γ steps speed up: {before} -> {after}"
    );
    us += 10_000;
    let stop = t.say(us, Teleop::CMD_STOP);
    let out = step_at_rest(&mut core, us, mid, &[stop]);
    assert_eq!(out.episodes[0].kind, Episode::KIND_CORRECTION_ROUND);
    assert!(out.episodes[0].feedback_s > 0.05);
    us += 10_000;
    let reset = t.say(us, Teleop::CMD_RESET);
    step_at_rest(&mut core, us, mid, &[reset]);
    us += 10_000;
    let go = t.say(us, Teleop::CMD_EXECUTE);
    let again = attractor_at(&mut core, us, &[go]);
    assert!(
        (again - before).abs() < 1e-9,
        "reset restores the trained policy"
    );
}

#[test]
fn goes_to_the_recorded_start() {
    let (mut core, mut t, mut us) = trained();
    us += 10_000;
    let home = t.say(us, Teleop::CMD_GO_TO_START);
    let out = step_at_rest(&mut core, us, END, &[home]);
    assert_eq!(core.phase(), Phase::GoingToStart);
    let cmd = out.command.unwrap();
    assert_eq!(cmd.kind, FrankaCommand::KIND_GO_TO);
    assert!(DVec3::from_array(cmd.attractor_position).distance(START) < 1e-9);
    let hand = out.gripper_target.unwrap();
    assert!(
        hand.active && hand.width == 0.08,
        "the hand opens on the way to the start"
    );
    us += 10_000;
    step_at_rest(&mut core, us, START, &[t.hold(us)]);
    assert_eq!(core.phase(), Phase::Idle);
}

#[test]
fn a_frame_arrest_stops_the_execution() {
    let (mut core, mut t, mut us) = trained();
    execute_from(&mut core, &mut t, &mut us, START);
    let arrest = ActiveFrame {
        frame: "world".into(),
        orientation: [1.0, 0.0, 0.0, 0.0],
        arrest: true,
        reason: "goal policy not confident here".into(),
        ..Default::default()
    };
    us += 10_000;
    let out = core.step(
        us,
        Inputs {
            state: Some(&state(us, START, DVec3::ZERO)),
            frame: Some(&arrest),
            teleop: &[t.hold(us)],
            training: None,
        },
    );
    assert_eq!(out.episodes[0].outcome, Episode::OUTCOME_ARRESTED);
    assert!(out.episodes[0].note.contains("not confident"));
}

#[test]
fn a_state_before_any_teleop_holds_with_the_deadman_released() {
    // No TELEOP yet: the dead-man check must not overflow on "never heard".
    let mut core = AttractorCore::new(cfg());
    let out = core.step(
        1_000_000,
        Inputs {
            state: Some(&state(1_000_000, START, DVec3::ZERO)),
            ..Default::default()
        },
    );
    let cmd = out.command.expect("a command once a state arrived");
    assert_eq!(cmd.kind, FrankaCommand::KIND_HOLD);
    assert!(!cmd.deadman);
}

#[test]
fn idle_holds_a_fixed_pose_while_the_robot_sags() {
    let mut core = AttractorCore::new(cfg());
    let mut held = Vec::new();
    for i in 0..5 {
        let us = i * 10_000;
        let sagging = START - DVec3::Z * (0.002 * i as f64);
        let out = core.step(
            us,
            Inputs {
                state: Some(&state(us, sagging, DVec3::ZERO)),
                ..Default::default()
            },
        );
        held.push(DVec3::from_array(out.command.unwrap().attractor_position));
    }
    assert!(held.iter().all(|&p| p == START), "{held:?}");
}

#[test]
fn the_configured_style_is_the_style_at_start() {
    let mut c = cfg();
    c.correction_style = CorrectionStyle::AttractorOnly;
    let mut core = AttractorCore::new(c);
    assert_eq!(core.style(), CorrectionStyle::AttractorOnly);
    let out = core.step(
        0,
        Inputs {
            state: Some(&state(0, START, DVec3::ZERO)),
            ..Default::default()
        },
    );
    assert_eq!(
        out.status.unwrap().correction_style,
        MudsStatus::STYLE_ATTRACTOR_ONLY
    );
}

/// The robot's state stops (the shim died, the link went): nothing is commanded from where the
/// robot was, the execution ends ("robot state lost"), and when the state is back the core holds
/// where the robot is found instead of setting off again by itself.
#[test]
fn without_robot_state_nothing_is_commanded_and_the_execution_ends() {
    let (mut core, mut t, mut us) = trained();
    execute_from(&mut core, &mut t, &mut us, START);
    assert_eq!(core.phase(), Phase::Executing);
    let mut commands = 0;
    let mut episodes = Vec::new();
    // 0.5 s of TELEOP only: no FRANKA_STATE.
    for _ in 0..50 {
        us += 10_000;
        let out = core.step(
            us,
            Inputs {
                teleop: &[t.hold(us)],
                ..Default::default()
            },
        );
        commands += usize::from(out.command.is_some());
        episodes.extend(out.episodes);
        if let Some(s) = out.status {
            if !episodes.is_empty() {
                assert!(s.arrested, "reported while the robot is not seen");
            }
        }
    }
    // Commands go on for the state timeout (0.1 s), then stop.
    assert!(
        (9..=11).contains(&commands),
        "{commands} commands without a state"
    );
    assert!(core.robot_lost());
    assert_eq!(episodes.len(), 1);
    assert_eq!(
        (episodes[0].outcome, episodes[0].note.as_str()),
        (Episode::OUTCOME_ABORTED, "robot state lost")
    );
    assert_eq!(core.phase(), Phase::Idle);
    // The state is back, the robot 5 cm away from where it was: held there.
    let found = START + DVec3::new(0.05, 0.0, 0.0);
    us += 10_000;
    let out = step_at_rest(&mut core, us, found, &[t.hold(us)]);
    let c = out.command.expect("commanding again");
    assert_eq!(c.kind, FrankaCommand::KIND_HOLD);
    assert!(DVec3::from_array(c.attractor_position).distance(found) < 1e-9);
    assert!(!core.robot_lost());
}
