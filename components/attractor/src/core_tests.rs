//! The generator's phases, driven through the pure core with synthetic robot states.

use super::*;
use fluentpick_msgs::fluentpick::{
    ActiveFrame, Episode, FrankaCommand, FrankaState, MudsStatus, Teleop,
};

fn cfg() -> AttractorConfig {
    let mut c = AttractorConfig::default();
    c.muds.restarts = 2; // keep the fit quick; the optimiser is tested in the policy core
    c.autosave = false;
    c
}

fn state(us: i64, p: DVec3, v: DVec3) -> FrankaState {
    FrankaState {
        utime: us,
        position: p.to_array(),
        orientation: [0.0, 1.0, 0.0, 0.0], // pointing down
        linear_velocity: v.to_array(),
        ..Default::default()
    }
}

struct Teacher {
    seq: i32,
}

impl Teacher {
    fn say(&mut self, us: i64, command: i8) -> Teleop {
        self.seq += 1;
        Teleop {
            utime: us,
            connected: true,
            deadman: true,
            command,
            command_sequence: self.seq,
            ..Default::default()
        }
    }
    fn hold(&self, us: i64) -> Teleop {
        Teleop {
            utime: us,
            connected: true,
            deadman: true,
            command_sequence: self.seq,
            ..Default::default()
        }
    }
}

const START: DVec3 = DVec3::new(0.4, 0.0, 0.3);
const END: DVec3 = DVec3::new(0.6, 0.1, 0.3);

/// Records a 4 s straight demonstration at 100 Hz and trains; returns the core and the time.
fn trained() -> (AttractorCore, Teacher, i64) {
    let mut core = AttractorCore::new(cfg());
    let mut t = Teacher { seq: 0 };
    let mut us = 0;
    let rec = t.say(us, Teleop::CMD_RECORD_START);
    core.step(
        us,
        Inputs {
            state: Some(&state(us, START, DVec3::ZERO)),
            teleop: &[rec],
            ..Default::default()
        },
    );
    assert_eq!(core.phase(), Phase::Recording);
    for i in 1..=400 {
        us = i * 10_000;
        let s = i as f64 / 400.0;
        let p = START.lerp(END, s);
        let out = core.step(
            us,
            Inputs {
                state: Some(&state(us, p, (END - START) / 4.0)),
                teleop: &[t.hold(us)],
                ..Default::default()
            },
        );
        let cmd = out.command.expect("a command every 10 ms");
        assert_eq!(cmd.kind, FrankaCommand::KIND_COMPLIANT);
    }
    us += 10_000;
    let stop = t.say(us, Teleop::CMD_RECORD_STOP);
    let out = core.step(
        us,
        Inputs {
            state: Some(&state(us, END, DVec3::ZERO)),
            teleop: &[stop],
            ..Default::default()
        },
    );
    assert_eq!(core.phase(), Phase::Idle);
    let ep = &out.episodes[0];
    assert_eq!(ep.kind, Episode::KIND_DEMONSTRATION);
    assert!(
        (ep.duration_s - 4.0).abs() < 0.1,
        "demo duration {}",
        ep.duration_s
    );
    assert!(ep.points >= 30, "{} points", ep.points);
    (core, t, us)
}

#[test]
fn records_and_trains_one_policy_per_frame() {
    let (core, _, _) = trained();
    assert_eq!(core.policies().keys().collect::<Vec<_>>(), ["world"]);
}

#[test]
fn executes_toward_the_taught_motion_and_stops_at_the_goal() {
    let (mut core, mut t, mut us) = trained();
    us += 10_000;
    let go = t.say(us, Teleop::CMD_EXECUTE);
    core.step(
        us,
        Inputs {
            state: Some(&state(us, START, DVec3::ZERO)),
            teleop: &[go],
            ..Default::default()
        },
    );
    assert_eq!(core.phase(), Phase::Executing);
    // Integrate a crude first-order robot that moves a fraction of the way to the attractor.
    let mut p = START;
    let mut episodes = Vec::new();
    for _ in 0..2000 {
        us += 10_000;
        let out = core.step(
            us,
            Inputs {
                state: Some(&state(us, p, DVec3::ZERO)),
                teleop: &[t.hold(us)],
                ..Default::default()
            },
        );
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
fn releasing_the_deadman_aborts_and_holds() {
    let (mut core, mut t, mut us) = trained();
    us += 10_000;
    let go = t.say(us, Teleop::CMD_EXECUTE);
    core.step(
        us,
        Inputs {
            state: Some(&state(us, START, DVec3::ZERO)),
            teleop: &[go],
            ..Default::default()
        },
    );
    us += 10_000;
    let released = Teleop {
        deadman: false,
        ..t.hold(us)
    };
    let out = core.step(
        us,
        Inputs {
            state: Some(&state(us, START, DVec3::ZERO)),
            teleop: &[released],
            ..Default::default()
        },
    );
    assert_eq!(core.phase(), Phase::Idle);
    assert_eq!(out.episodes[0].outcome, Episode::OUTCOME_ABORTED);
    let cmd = out.command.unwrap();
    assert_eq!(cmd.kind, FrankaCommand::KIND_HOLD);
    assert!(!cmd.deadman);
}

#[test]
fn silence_from_the_teacher_counts_as_a_released_deadman() {
    let (mut core, mut t, mut us) = trained();
    us += 10_000;
    let go = t.say(us, Teleop::CMD_EXECUTE);
    core.step(
        us,
        Inputs {
            state: Some(&state(us, START, DVec3::ZERO)),
            teleop: &[go],
            ..Default::default()
        },
    );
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
    let out = core.step(
        us,
        Inputs {
            state: Some(&state(us, mid, DVec3::ZERO)),
            teleop: &[stop],
            ..Default::default()
        },
    );
    assert_eq!(out.episodes[0].kind, Episode::KIND_CORRECTION_ROUND);
    assert!(out.episodes[0].feedback_s > 0.05);
    us += 10_000;
    let reset = t.say(us, Teleop::CMD_RESET);
    core.step(
        us,
        Inputs {
            state: Some(&state(us, mid, DVec3::ZERO)),
            teleop: &[reset],
            ..Default::default()
        },
    );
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
    let out = core.step(
        us,
        Inputs {
            state: Some(&state(us, END, DVec3::ZERO)),
            teleop: &[home],
            ..Default::default()
        },
    );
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
    core.step(
        us,
        Inputs {
            state: Some(&state(us, START, DVec3::ZERO)),
            teleop: &[t.hold(us)],
            ..Default::default()
        },
    );
    assert_eq!(core.phase(), Phase::Idle);
}

#[test]
fn a_frame_arrest_stops_the_execution() {
    let (mut core, mut t, mut us) = trained();
    us += 10_000;
    let go = t.say(us, Teleop::CMD_EXECUTE);
    core.step(
        us,
        Inputs {
            state: Some(&state(us, START, DVec3::ZERO)),
            teleop: &[go],
            ..Default::default()
        },
    );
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
        },
    );
    assert_eq!(out.episodes[0].outcome, Episode::OUTCOME_ARRESTED);
    assert!(out.episodes[0].note.contains("not confident"));
}

#[test]
fn bad_inputs_are_counted_not_used() {
    let mut core = AttractorCore::new(cfg());
    let mut s = state(0, START, DVec3::ZERO);
    s.position[0] = f64::NAN;
    core.step(
        0,
        Inputs {
            state: Some(&s),
            ..Default::default()
        },
    );
    let mut t = Teacher { seq: 0 };
    let go = t.say(100_000, Teleop::CMD_EXECUTE);
    let out = core.step(
        100_000,
        Inputs {
            teleop: &[go],
            ..Default::default()
        },
    );
    assert_eq!(
        core.dropped_inputs(),
        2,
        "a NaN state and an execute without a policy"
    );
    assert!(out.command.is_none(), "no state yet: no command");
    let status = out.status.unwrap();
    assert_eq!(status.phase, MudsStatus::PHASE_IDLE);
    assert_eq!(status.dropped_inputs, 2);
}

#[test]
fn repeated_datagrams_are_not_second_presses() {
    let (mut core, mut t, mut us) = trained();
    us += 10_000;
    let toggle = t.say(us, Teleop::CMD_TOGGLE_STYLE);
    core.step(
        us,
        Inputs {
            state: Some(&state(us, START, DVec3::ZERO)),
            teleop: &[toggle.clone(), toggle.clone()],
            ..Default::default()
        },
    );
    assert_eq!(core.style(), CorrectionStyle::AttractorOnly);
}

#[test]
fn each_step_message_is_one_step_however_the_ticks_fall() {
    // γ after the steps, read back from MUDS_STATUS at the middle of the path.
    fn gamma_after(step_messages: usize, silent_ticks: usize) -> f64 {
        let (mut core, mut t, mut us) = trained();
        let mid = START.lerp(END, 0.5);
        us += 10_000;
        let go = t.say(us, Teleop::CMD_EXECUTE);
        core.step(
            us,
            Inputs {
                state: Some(&state(us, mid, DVec3::ZERO)),
                teleop: &[go],
                ..Default::default()
            },
        );
        // Several step messages may arrive within one tick; each counts once.
        us += 10_000;
        let steps: Vec<Teleop> = (0..step_messages)
            .map(|_| Teleop {
                gamma_step: 1,
                ..t.hold(us)
            })
            .collect();
        core.step(
            us,
            Inputs {
                state: Some(&state(us, mid, DVec3::ZERO)),
                teleop: &steps,
                ..Default::default()
            },
        );
        for _ in 0..silent_ticks {
            us += 10_000;
            core.step(
                us,
                Inputs {
                    state: Some(&state(us, mid, DVec3::ZERO)),
                    ..Default::default()
                },
            );
        }
        us += 100_000;
        let out = core.step(
            us,
            Inputs {
                state: Some(&state(us, mid, DVec3::ZERO)),
                teleop: &[t.hold(us)],
                ..Default::default()
            },
        );
        out.status.expect("status due").gamma
    }
    let one = gamma_after(1, 0);
    assert!(one > 1.0);
    assert_eq!(gamma_after(1, 8), one, "silent ticks do not repeat a step");
    assert!(
        gamma_after(2, 0) > one + 0.01,
        "two messages in one tick are two steps"
    );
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
