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

/// One step with the robot resting at `p` and these TELEOP messages.
fn step_at_rest(core: &mut AttractorCore, us: i64, p: DVec3, teleop: &[Teleop]) -> Outputs {
    core.step(
        us,
        Inputs {
            state: Some(&state(us, p, DVec3::ZERO)),
            teleop,
            ..Default::default()
        },
    )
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
    trained_with(cfg())
}

fn trained_with(c: AttractorConfig) -> (AttractorCore, Teacher, i64) {
    let (mut core, t, us, training, job) = recorded_with(c);
    let out = core.step(us, Inputs::training(job.run()));
    assert_eq!(core.phase(), Phase::Idle);
    let ep = &out.episodes[0];
    assert_eq!(
        ep.points, training.points,
        "the status announced the points"
    );
    assert_eq!(ep.kind, Episode::KIND_DEMONSTRATION);
    assert!(
        (ep.duration_s - 4.0).abs() < 0.1,
        "demo duration {}",
        ep.duration_s
    );
    assert!(ep.points >= 30, "{} points", ep.points);
    (core, t, us)
}

/// Records the demonstration of [`trained`] and stops: the core asks for the fit. Returns the
/// Training status and the fit too.
fn recorded() -> (AttractorCore, Teacher, i64, MudsStatus, TrainingJob) {
    recorded_with(cfg())
}

fn recorded_with(c: AttractorConfig) -> (AttractorCore, Teacher, i64, MudsStatus, TrainingJob) {
    let mut core = AttractorCore::new(c);
    let mut t = Teacher { seq: 0 };
    let mut us = 0;
    let rec = t.say(us, Teleop::CMD_RECORD_START);
    step_at_rest(&mut core, us, START, &[rec]);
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
    let out = step_at_rest(&mut core, us, END, &[stop]);
    // The stop reports Training (with the points to fit) before the fit runs.
    assert_eq!(core.phase(), Phase::Training);
    assert!(out.episodes.is_empty(), "no fit yet");
    let training = out.status.expect("a status as training starts");
    assert_eq!(training.phase, MudsStatus::PHASE_TRAINING);
    let job = out.training.expect("the fit is asked for");
    assert!(core.training_in_flight());
    (core, t, us, training, job)
}

#[test]
fn a_fit_asked_for_leaves_the_core_holding_until_it_comes_back() {
    let (mut core, mut t, mut us, training, job) = recorded();
    // Half a second of the loop while the fit is away: the robot is held, Training is
    // reported, and commands that would replace the recording or the policies are refused.
    let dropped = core.dropped_inputs();
    let (mut holds, mut statuses) = (0, 0);
    for k in 0..50 {
        us += 10_000;
        let teleop = match k {
            10 => t.say(us, Teleop::CMD_EXECUTE),
            20 => t.say(us, Teleop::CMD_RECORD_START),
            30 => t.say(us, Teleop::CMD_LOAD),
            40 => t.say(us, Teleop::CMD_GO_TO_START),
            // The policies to save are the ones the fit will bring.
            45 => t.say(us, Teleop::CMD_SAVE),
            _ => t.hold(us),
        };
        let out = step_at_rest(&mut core, us, END, &[teleop]);
        let cmd = out.command.expect("a command every 10 ms");
        assert_eq!(cmd.kind, FrankaCommand::KIND_HOLD);
        holds += 1;
        if let Some(s) = out.status {
            assert_eq!(
                (s.phase, s.points),
                (MudsStatus::PHASE_TRAINING, training.points)
            );
            statuses += 1;
        }
        assert!(out.episodes.is_empty() && out.requests.is_empty());
        assert!(out.training.is_none(), "asked for once");
    }
    assert_eq!((holds, statuses), (50, 5));
    assert_eq!(core.dropped_inputs(), dropped + 5);
    assert_eq!(core.phase(), Phase::Training);

    let out = core.step(us, Inputs::training(job.run()));
    assert_eq!(core.phase(), Phase::Idle);
    assert!(!core.training_in_flight());
    let ep = &out.episodes[0];
    assert_eq!(
        (ep.kind, ep.points),
        (Episode::KIND_DEMONSTRATION, training.points)
    );
    // A second answer has nobody waiting for it.
    let out = core.step(us, Inputs::training(TrainingOutcome::lost("late")));
    assert!(out.episodes.is_empty());
    execute_from(&mut core, &mut t, &mut us, START);
    assert_eq!(core.phase(), Phase::Executing);
}

#[test]
fn a_fit_that_never_comes_back_ends_the_training_with_its_reason() {
    let (mut core, _, us, _, _job) = recorded();
    let out = core.step(
        us,
        Inputs::training(TrainingOutcome::lost("the fit thread ended")),
    );
    assert_eq!(core.phase(), Phase::Idle);
    assert_eq!(
        out.episodes[0].note,
        "training failed: the fit thread ended"
    );
    assert!(core.policies().is_empty());
}

/// 10 ms on, presses "execute" with the robot resting at `at`.
fn execute_from(core: &mut AttractorCore, t: &mut Teacher, us: &mut i64, at: DVec3) {
    *us += 10_000;
    let go = t.say(*us, Teleop::CMD_EXECUTE);
    step_at_rest(core, *us, at, &[go]);
}

#[test]
fn records_and_trains_one_policy_per_frame() {
    let (core, _, _) = trained();
    assert_eq!(core.policies().keys().collect::<Vec<_>>(), ["world"]);
}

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
    step_at_rest(&mut core, us, START, &[toggle.clone(), toggle.clone()]);
    assert_eq!(core.style(), CorrectionStyle::AttractorOnly);
}

#[test]
fn each_step_message_is_one_step_however_the_ticks_fall() {
    // γ after the steps, read back from MUDS_STATUS at the middle of the path.
    fn gamma_after(step_messages: usize, silent_ticks: usize) -> f64 {
        let (mut core, mut t, mut us) = trained();
        let mid = START.lerp(END, 0.5);
        execute_from(&mut core, &mut t, &mut us, mid);
        // Several step messages may arrive within one tick; each counts once.
        us += 10_000;
        // Distinct messages (a pad's are a publish period apart) queued for one tick.
        let steps: Vec<Teleop> = (0..step_messages)
            .map(|i| Teleop {
                gamma_step: 1,
                ..t.hold(us - 1000 * (step_messages - 1 - i) as i64)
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
        let out = step_at_rest(&mut core, us, mid, &[t.hold(us)]);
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

/// On a lossy network a TELEOP can arrive twice or after a newer one: neither steps γ again.
#[test]
fn a_duplicated_or_overtaken_teleop_is_not_a_second_step() {
    let (mut core, t, mut us) = trained();
    let mid = START.lerp(END, 0.5);
    us += 10_000;
    let step = Teleop {
        gamma_step: 1,
        ..t.hold(us)
    };
    let older = Teleop {
        gamma_step: 1,
        ..t.hold(us - 5000)
    };
    let dropped = core.dropped_inputs();
    core.step(
        us,
        Inputs {
            state: Some(&state(us, mid, DVec3::ZERO)),
            teleop: &[step.clone(), step, older],
            ..Default::default()
        },
    );
    assert_eq!(core.dropped_inputs(), dropped + 2);
    us += 100_000;
    let twice = step_at_rest(&mut core, us, mid, &[t.hold(us)])
        .status
        .expect("status")
        .gamma;
    let (mut fresh, t2, mut us2) = trained();
    us2 += 10_000;
    fresh.step(
        us2,
        Inputs {
            state: Some(&state(us2, mid, DVec3::ZERO)),
            teleop: &[Teleop {
                gamma_step: 1,
                ..t2.hold(us2)
            }],
            ..Default::default()
        },
    );
    us2 += 100_000;
    let once = step_at_rest(&mut fresh, us2, mid, &[t2.hold(us2)])
        .status
        .expect("status")
        .gamma;
    assert_eq!(twice, once, "one step, however often the message came");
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

/// Deterministic jitter in [−200, 200] µs (xorshift64), so the tick times are reproducible.
struct Jitter(u64);

impl Jitter {
    fn next_us(&mut self) -> i64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 % 401) as i64 - 200
    }
}

/// Tick times 10 ms apart, each up to 200 µs early or late, from `from_us`.
fn jittered_ticks(from_us: i64, n: usize, seed: u64) -> Vec<i64> {
    let mut j = Jitter(seed);
    (0..n as i64)
        .map(|k| from_us + k * 10_000 + j.next_us())
        .collect()
}

/// (command times, status times) of an idle core fed `ticks`.
fn idle_outputs(ticks: &[i64]) -> (Vec<i64>, Vec<i64>) {
    let mut core = AttractorCore::new(cfg());
    let (mut commands, mut statuses) = (Vec::new(), Vec::new());
    for &us in ticks {
        let out = core.step(
            us,
            Inputs {
                state: Some(&state(us, START, DVec3::ZERO)),
                ..Default::default()
            },
        );
        if out.command.is_some() {
            commands.push(us);
        }
        if out.status.is_some() {
            statuses.push(us);
        }
    }
    (commands, statuses)
}

fn per_second(times: &[i64], from_us: i64, seconds: i64) -> Vec<usize> {
    (0..seconds)
        .map(|s| {
            let (a, b) = (from_us + s * 1_000_000, from_us + (s + 1) * 1_000_000);
            times.iter().filter(|&&t| t >= a && t < b).count()
        })
        .collect()
}

#[test]
fn ticks_at_the_period_with_jitter_keep_100_hz_and_10_hz_status() {
    // A live loop ticks at exactly the command period and wakes a little early or late; the old
    // "now + period" rule skipped every tick that came early (65 Hz commands, 9.3 Hz status).
    let from = 1_000_000;
    let ticks = jittered_ticks(from, 1000, 7);
    let early = ticks.windows(2).filter(|w| w[1] - w[0] < 10_000).count();
    assert!(early > 300, "{early} ticks came early");
    let (commands, statuses) = idle_outputs(&ticks);
    let hz = per_second(&commands, from, 9);
    let status_hz = per_second(&statuses, from, 9);
    eprintln!("commands per second {hz:?}, statuses per second {status_hz:?}");
    assert!(hz.iter().all(|&n| n.abs_diff(100) <= 1), "{hz:?}");
    assert!(
        status_hz.iter().all(|&n| n.abs_diff(10) <= 1),
        "{status_hz:?}"
    );
    assert!(commands.len().abs_diff(1000) <= 1 && statuses.len().abs_diff(100) <= 1);
}

#[test]
fn ticks_every_millisecond_still_give_100_hz() {
    let from = 1_000_000;
    let ticks: Vec<i64> = (0..3000).map(|ms| from + ms * 1000).collect();
    let (commands, statuses) = idle_outputs(&ticks);
    assert_eq!(per_second(&commands, from, 3), [100, 100, 100]);
    assert_eq!(per_second(&statuses, from, 3), [10, 10, 10]);
    assert!(
        commands.windows(2).all(|w| w[1] - w[0] == 10_000),
        "on the 10 ms grid, as lockstep always was"
    );
}

/// The EPISODE of an execution at the middle of the path in which the teacher pushes the
/// stick for `[a, a + 1 s)`; the core is ticked at `ticks` and hears TELEOP every 10 ms.
fn feedback_over(ticks: impl Fn(i64) -> Vec<i64>) -> Episode {
    let (mut core, mut t, mut us) = trained();
    let mid = START.lerp(END, 0.5);
    execute_from(&mut core, &mut t, &mut us, mid);
    let a = us + 100_000;
    let (mut heard, mut out) = (us, Vec::new());
    for now in ticks(us + 1000) {
        let push = now >= a && now < a + 1_000_000;
        let teleop: Vec<Teleop> = if now - heard >= 9_500 {
            heard = now;
            vec![Teleop {
                attractor_correction: if push { [0.0, 0.0, 0.5] } else { [0.0; 3] },
                ..t.hold(now)
            }]
        } else {
            vec![]
        };
        core.step(
            now,
            Inputs {
                state: Some(&state(now, mid, DVec3::ZERO)),
                teleop: &teleop,
                ..Default::default()
            },
        );
        us = now;
    }
    assert_eq!(core.phase(), Phase::Executing);
    us += 10_000;
    let stop = t.say(us, Teleop::CMD_STOP);
    out.extend(step_at_rest(&mut core, us, mid, &[stop]).episodes);
    assert_eq!(out.len(), 1);
    out.remove(0)
}

#[test]
fn feedback_time_is_the_time_corrections_were_given() {
    // 1.5 s of ticks 10 ms apart, some early; the stick is pushed for 1.00 s of it.
    let ep = feedback_over(|from| jittered_ticks(from, 150, 11));
    assert_eq!(ep.kind, Episode::KIND_CORRECTION_ROUND);
    assert!((ep.feedback_s - 1.0).abs() <= 0.02, "{}", ep.feedback_s);
    // Ticks every 1 ms: the same time, not ten times it.
    let ep = feedback_over(|from| (0..1500).map(|ms| from + ms * 1000).collect());
    assert!((ep.feedback_s - 1.0).abs() <= 0.02, "{}", ep.feedback_s);
    // An overloaded loop, ticking every 15 ms: still the time, not ticks ÷ 100 Hz (0.67 s).
    let ep = feedback_over(|from| (0..100).map(|k| from + k * 15_000).collect());
    assert!((ep.feedback_s - 1.0).abs() <= 0.02, "{}", ep.feedback_s);
}

#[test]
fn training_is_reported_before_the_fit_and_a_command_with_the_stop_meets_training() {
    let (mut core, mut t, us) = trained();
    // A second recording whose stop arrives in the same tick as "execute": the execute meets
    // the Training phase (dropped, counted) and the fit comes back before anything moves.
    let mut us = us + 10_000;
    let rec = t.say(us, Teleop::CMD_RECORD_START);
    step_at_rest(&mut core, us, END, &[rec]);
    for i in 1..=300 {
        us += 10_000;
        let p = END.lerp(START, i as f64 / 300.0);
        step_at_rest(&mut core, us, p, &[t.hold(us)]);
    }
    us += 10_000;
    let stop = t.say(us, Teleop::CMD_RECORD_STOP);
    let go = t.say(us, Teleop::CMD_EXECUTE);
    // At END, where this demonstration began (its goal is START).
    let out = step_at_rest(&mut core, us, END, &[stop, go]);
    assert_eq!(core.dropped_inputs(), 1);
    assert_eq!(core.phase(), Phase::Training);
    assert!(out.episodes.is_empty());
    let out = core.step(us, Inputs::training(out.training.unwrap().run()));
    assert_eq!(core.phase(), Phase::Idle);
    assert_eq!(out.episodes[0].kind, Episode::KIND_DEMONSTRATION);
    assert_eq!(out.episodes[0].end_utime, us);
    // The status of the stop's step announces the points the episode then reports.
    let (mut core, mut t, mut us) = (AttractorCore::new(cfg()), Teacher { seq: 0 }, 0);
    let rec = t.say(us, Teleop::CMD_RECORD_START);
    step_at_rest(&mut core, us, START, &[rec]);
    for i in 1..=200 {
        us = i * 10_000;
        core.step(
            us,
            Inputs {
                state: Some(&state(us, START.lerp(END, i as f64 / 200.0), DVec3::ZERO)),
                ..Default::default()
            },
        );
    }
    let stop_at = us + 10_000;
    let stop = t.say(stop_at, Teleop::CMD_RECORD_STOP);
    let out = core.step(
        stop_at,
        Inputs {
            teleop: &[stop],
            ..Default::default()
        },
    );
    let status = out.status.expect("Training is reported at once");
    assert_eq!(status.phase, MudsStatus::PHASE_TRAINING);
    assert!(status.points >= 15, "{} points to fit", status.points);
    let job = out.training.expect("the fit is asked for");
    let out = core.step(stop_at + 1000, Inputs::training(job.run()));
    assert_eq!(core.phase(), Phase::Idle);
    let ep = &out.episodes[0];
    assert_eq!((ep.points, ep.end_utime), (status.points, stop_at));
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

#[test]
fn a_command_while_the_fit_is_away_meets_training_and_stop_abandons_it() {
    let (mut core, mut t, mut us, _, job) = recorded();
    // A command right after the stop meets the Training phase.
    us += 10_000;
    let go = t.say(us, Teleop::CMD_EXECUTE);
    let out = step_at_rest(&mut core, us, END, &[go]);
    assert!(out.episodes.is_empty() && core.training_in_flight());
    assert_eq!(core.phase(), Phase::Training);
    // The teacher gives up on it: idle at once, and the late answer changes nothing.
    us += 10_000;
    let stop = t.say(us, Teleop::CMD_STOP);
    step_at_rest(&mut core, us, END, &[stop]);
    assert_eq!(core.phase(), Phase::Idle);
    assert!(!core.training_in_flight());
    let out = core.step(us, Inputs::training(job.run()));
    assert!(out.episodes.is_empty() && core.policies().is_empty());
}

#[test]
fn saving_with_no_policy_is_refused_not_counted() {
    let mut core = AttractorCore::new(cfg());
    let mut t = Teacher { seq: 0 };
    let save = t.say(0, Teleop::CMD_SAVE);
    let out = step_at_rest(&mut core, 0, START, &[save]);
    assert!(out.requests.is_empty());
    assert_eq!(core.dropped_inputs(), 1);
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

fn dmp_cfg() -> AttractorConfig {
    let mut c = cfg();
    c.correction_style = CorrectionStyle::Dmp;
    c
}

/// Teleop holding the stick at `u` (base axes).
fn stick(t: &Teacher, us: i64, u: DVec3) -> Teleop {
    Teleop {
        attractor_correction: u.to_array(),
        ..t.hold(us)
    }
}

/// One execution in the DMP style with a robot that moves half way to the attractor every
/// 10 ms, the stick held at `u` throughout; returns the commands' attractors, the episodes,
/// and τ at the end of every tick.
fn dmp_round(
    core: &mut AttractorCore,
    t: &mut Teacher,
    us: &mut i64,
    u: DVec3,
) -> (Vec<DVec3>, Vec<Episode>, Vec<f64>) {
    execute_from(core, t, us, START);
    assert_eq!(core.phase(), Phase::Executing);
    let (mut p, mut targets, mut episodes, mut taus) = (START, Vec::new(), Vec::new(), Vec::new());
    for _ in 0..3000 {
        *us += 10_000;
        let out = step_at_rest(core, *us, p, &[stick(t, *us, u)]);
        episodes.extend(out.episodes);
        if core.phase() != Phase::Executing {
            break;
        }
        taus.push(core.dmp_tau().expect("a DMP runs").1);
        let target = DVec3::from_array(out.command.unwrap().attractor_position);
        targets.push(target);
        p += (target - p) * 0.5;
    }
    (targets, episodes, taus)
}

#[test]
fn the_dmp_style_streams_the_dmp_attractor_and_the_policies_give_the_rest() {
    let (mut core, mut t, mut us) = trained_with(dmp_cfg());
    // Trained with the policy, from the same demonstration.
    let taught = core.policies()["world"]
        .dmp()
        .expect("a DMP per frame")
        .clone();
    assert!((taught.goal() - core.policies()["world"].taught_end_local()).length() < 1e-12);
    let labels = |core: &AttractorCore| {
        let gp = core.policies()["world"].policy().gp();
        gp.labels().to_vec()
    };
    let before = labels(&core);
    execute_from(&mut core, &mut t, &mut us, START);
    // The same DMP, started at the robot, stepped with the robot's positions.
    let mut reference = taught.clone();
    reference.start_at(START, DVec3::ZERO);
    // The execute step was its first (dt 0).
    reference.step(0.0, START, DVec3::ZERO);
    let mut p = START;
    let mut episodes = Vec::new();
    for k in 0..3000 {
        us += 10_000;
        let u = if (100..150).contains(&k) {
            DVec3::new(0.0, 0.0, 0.5)
        } else {
            DVec3::ZERO
        };
        let out = step_at_rest(&mut core, us, p, &[stick(&t, us, u)]);
        episodes.extend(out.episodes);
        if core.phase() != Phase::Executing {
            break;
        }
        let want = reference.step(0.01, p, u);
        let cmd = out.command.unwrap();
        assert_eq!(cmd.kind, FrankaCommand::KIND_IMPEDANCE);
        let got = DVec3::from_array(cmd.attractor_position);
        assert!(
            (got - want.attractor).length() < 1e-12,
            "tick {k}: {got} vs {want:?}"
        );
        assert_eq!(cmd.stiffness_translational, [600.0; 3]);
        // Orientation from the MUDS policy: the taught one (pointing down).
        let q = quat_from_wxyz(cmd.attractor_orientation).unwrap();
        assert!(q.angle_between(quat_from_wxyz([0.0, 1.0, 0.0, 0.0]).unwrap()) < 1e-6);
        if let Some(s) = out.status {
            assert_eq!(s.correction_style, MudsStatus::STYLE_DMP);
        }
        let g = out.gripper_target.expect("the gripper follows the policy");
        assert!(g.active && (g.width - 0.08).abs() < 1e-9);
        p += (got - p) * 0.5;
    }
    assert_eq!(episodes.len(), 1);
    assert_eq!(episodes[0].note, "goal reached");
    assert_eq!(episodes[0].kind, Episode::KIND_CORRECTION_ROUND);
    assert!(episodes[0].feedback_s > 0.4 && episodes[0].feedback_s < 0.6);
    // The stick went to the DMP, not into the MUDS policies.
    assert_eq!(labels(&core), before);
    // The style button does not leave the baseline.
    us += 10_000;
    let toggle = t.say(us, Teleop::CMD_TOGGLE_STYLE);
    let dropped = core.dropped_inputs();
    step_at_rest(&mut core, us, p, &[toggle]);
    assert_eq!(
        (core.style(), core.dropped_inputs()),
        (CorrectionStyle::Dmp, dropped + 1)
    );
}

#[test]
fn tau_follows_the_stick_along_or_against_the_motion_and_a_corrected_round_teaches_the_dmp() {
    let dir = (END - START).normalize();
    let mut taus = Vec::new();
    let mut learned = Vec::new();
    for u in [DVec3::ZERO, 0.5 * dir, -0.5 * dir] {
        let (mut core, mut t, mut us) = trained_with(dmp_cfg());
        let tau0 = core.policies()["world"].dmp().unwrap().nominal_tau();
        let (_, episodes, tau) = dmp_round(&mut core, &mut t, &mut us, u);
        // The extreme τ of the round, away from the nominal.
        let far = tau
            .iter()
            .copied()
            .max_by(|a, b| (a - tau0).abs().total_cmp(&(b - tau0).abs()))
            .unwrap();
        taus.push((tau0, far, episodes));
        learned.push(core.policies()["world"].dmp().unwrap().nominal_tau() / tau0);
    }
    let (tau0, free, ref e) = taus[0];
    assert_eq!(e[0].note, "goal reached");
    // Uncorrected, the robot's small lag slows the phase a little, and nothing is learned.
    assert!(free > tau0 && free < 1.05 * tau0, "{free} vs {tau0}");
    assert_eq!(learned[0], 1.0);
    // Pushed ahead: the phase hurries (τ shrinks), the round is shorter and the DMP learns
    // the faster motion.
    let (_, ahead, ref e) = taus[1];
    assert!(ahead < 0.7 * tau0, "{ahead} vs {tau0}");
    assert_eq!(e[0].note, "goal reached");
    assert!(e[0].duration_s < taus[0].2[0].duration_s);
    assert!(learned[1] < 0.9, "learned τ ratio {}", learned[1]);
    // Held back: it slows down (τ grows).
    let (_, behind, _) = taus[2];
    assert!(behind > 1.4 * tau0, "{behind} vs {tau0}");
}

#[test]
fn a_corrected_dmp_is_saved_and_loaded_and_reset_returns_to_the_demonstration() {
    let (mut core, mut t, mut us) = trained_with(dmp_cfg());
    let tau0 = core.policies()["world"].dmp().unwrap().nominal_tau();
    // Sideways: the learned path moves over by about the correction.
    let side = DVec3::new(0.0, 0.0, 0.5);
    let (_, episodes, _) = dmp_round(&mut core, &mut t, &mut us, side);
    assert_eq!(episodes[0].note, "goal reached");
    let learned = core.policies()["world"].dmp().unwrap().clone();
    assert!(core.policies()["world"].meta.dmp_path.is_some());
    assert!(learned.goal().z > END.z + 0.015, "goal {}", learned.goal());
    let dir = tempfile::tempdir().unwrap();
    crate::store::save_policies(dir.path(), core.policies()).unwrap();
    let mut loaded = crate::store::load_policies(dir.path()).unwrap();
    let dmp = loaded
        .get_mut("world")
        .unwrap()
        .dmp_mut(&AttractorConfig::default().dmp)
        .unwrap();
    assert!((dmp.goal() - learned.goal()).length() < 1e-12);
    assert!((dmp.nominal_tau() - learned.nominal_tau()).abs() < 1e-12);
    // A core started with the loaded policies runs the learned DMP.
    let mut again = AttractorCore::new(dmp_cfg());
    again.install_policies(loaded);
    let (targets, _, _) = dmp_round(&mut again, &mut t, &mut us, DVec3::ZERO);
    assert!(targets.last().unwrap().z > END.z + 0.01);
    // Reset: the demonstration's DMP again.
    us += 10_000;
    let reset = t.say(us, Teleop::CMD_RESET);
    step_at_rest(&mut core, us, START, &[reset]);
    assert!(core.policies()["world"].meta.dmp_path.is_none());
    let (targets, _, _) = dmp_round(&mut core, &mut t, &mut us, DVec3::ZERO);
    assert!((targets.last().unwrap().z - END.z).abs() < 0.005);
    assert_eq!(core.policies()["world"].dmp().unwrap().nominal_tau(), tau0);
    // Policies saved by a MUDS style carry no DMP path: their files are as before.
    let (muds, _, _) = trained();
    let other = tempfile::tempdir().unwrap();
    crate::store::save_policies(other.path(), muds.policies()).unwrap();
    let meta = std::fs::read_to_string(other.path().join("world.meta.json")).unwrap();
    assert!(!meta.contains("dmp"), "{meta}");
}

#[test]
fn a_round_cut_short_teaches_the_corrected_part_and_keeps_the_rest_of_the_path() {
    let (mut core, mut t, mut us) = trained_with(dmp_cfg());
    let taught = core.policies()["world"].dmp().unwrap().clone();
    execute_from(&mut core, &mut t, &mut us, START);
    // 1 s pushed sideways, 0.5 s free, then the dead-man is let go half way.
    let mut p = START;
    for k in 0..150 {
        us += 10_000;
        let u = if k < 100 {
            DVec3::new(0.0, 0.0, 0.5)
        } else {
            DVec3::ZERO
        };
        let out = step_at_rest(&mut core, us, p, &[stick(&t, us, u)]);
        p += (DVec3::from_array(out.command.unwrap().attractor_position) - p) * 0.5;
    }
    us += 10_000;
    let released = Teleop {
        deadman: false,
        ..t.hold(us)
    };
    let out = step_at_rest(&mut core, us, p, &[released]);
    assert_eq!(out.episodes[0].outcome, Episode::OUTCOME_ABORTED);
    let fp = &core.policies()["world"];
    let learned = fp.dmp().unwrap();
    // The corrected part moved up by about the correction; the rest, and the goal, stayed.
    let path = fp.dmp_path();
    let highest = path.iter().map(|p| p.z).fold(f64::MIN, f64::max);
    assert!(highest > START.z + 0.015, "{highest}");
    assert!((learned.goal() - taught.goal()).length() < 1e-3);
    assert!((learned.nominal_tau() - taught.nominal_tau()).abs() < 0.3);
}
