//! Training: recording, the fit away and back, saving.

use super::*;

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

#[test]
fn records_and_trains_one_policy_per_frame() {
    let (core, _, _) = trained();
    assert_eq!(core.policies().keys().collect::<Vec<_>>(), ["world"]);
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
