//! The attractor node through the bus, with the lockstep harness of `tests/tests/attractor_bus.rs`
//! (shared, not copied): the correction styles, executing from a pose part-way along the taught
//! path, and the Training phase as a monitor sees it (fitted in the loop, and on a thread).

// Not every helper of the shared harness is used here.
#[allow(dead_code)]
#[path = "../../../tests/tests/attractor_bus/world.rs"]
mod world;

use fluentpick_attractor::{AttractorNode, CorrectionStyle, FitRunner};
use fluentpick_msgs::fluentpick::{Episode, FrankaCommand, MudsStatus, Teleop};
use world::*;

/// Every label of the world policy: unchanged labels mean the policy was not corrected.
fn labels(w: &World) -> Vec<f64> {
    w.bus.node.core().policies()["world"]
        .policy()
        .gp()
        .labels()
        .to_vec()
}

/// γ up in every TELEOP message (every 10 ms) for the whole round.
fn press_gamma(w: &mut World, k: u64) {
    if k % 10 == 0 {
        w.teacher.steps.push_back((1, 0));
    }
}

/// The executing statuses since `from`.
fn executing_since(w: &World, from: i64) -> Vec<MudsStatus> {
    w.statuses
        .iter()
        .filter(|(t, s)| *t >= from && s.phase == MudsStatus::PHASE_EXECUTING)
        .map(|(_, s)| s.clone())
        .collect()
}

/// A round with γ pressed throughout, in the attractor-only style: nothing is corrected.
fn assert_gamma_presses_ignored(w: &mut World) -> Episode {
    let before = labels(w);
    w.go_to_start();
    let from = w.now;
    let ep = w.execute_round(press_gamma);
    assert_eq!(ep.note, "goal reached");
    assert_eq!(
        ep.kind,
        Episode::KIND_EXECUTION,
        "γ presses are no correction"
    );
    assert_eq!(ep.feedback_s, 0.0);
    let statuses = executing_since(w, from);
    assert!(statuses.len() > 10, "{} statuses", statuses.len());
    for s in &statuses {
        assert_eq!(s.correction_style, MudsStatus::STYLE_ATTRACTOR_ONLY);
        assert_eq!(s.gamma, 1.0, "no γ in the attractor-only style");
    }
    assert!(labels(w) == before, "γ presses left the policy as it was");
    ep
}

#[test]
fn attractor_only_ignores_gamma_steps_but_attractor_corrections_shape_the_motion() {
    let mid = (START.x + END.x) / 2.0;
    let mut w = World::new(|c| c.correction_style = CorrectionStyle::AttractorOnly);
    w.run_for(0.1);
    assert_eq!(
        w.last_status().correction_style,
        MudsStatus::STYLE_ATTRACTOR_ONLY
    );
    w.record_demo(None);
    w.go_to_start();
    let from = w.now;
    let base = w.execute_round(|_, _| {});
    assert_eq!(base.note, "goal reached");
    let base_mid_z = w.z_where_x_passes(mid, from);

    let pressed = assert_gamma_presses_ignored(&mut w);
    assert!(
        (pressed.duration_s - base.duration_s).abs() < 0.03 * base.duration_s,
        "γ presses leave the speed alone: {} s vs {} s",
        pressed.duration_s,
        base.duration_s
    );

    // The stick still corrects: push up for 0.1 s near the middle, then stop the round.
    let before = labels(&w);
    w.go_to_start();
    let round = w.push_up_round_near(mid);
    assert_eq!(round.kind, Episode::KIND_CORRECTION_ROUND);
    assert!(
        (round.feedback_s - 0.1).abs() < 0.015,
        "{}",
        round.feedback_s
    );
    assert!(labels(&w) != before, "the push corrected the policy");
    w.go_to_start();
    let from = w.now;
    w.execute_round(|w, _| {
        if w.robot.p.x > mid + 0.02 && w.teacher.commands.is_empty() {
            w.teacher.commands.push_back(Teleop::CMD_STOP);
        }
    });
    let raised_mid_z = w.z_where_x_passes(mid, from);
    eprintln!(
        "attractor only: z at mid-path {base_mid_z:.4} m, after the push {raised_mid_z:.4} m"
    );
    assert!(
        raised_mid_z > base_mid_z + 0.01,
        "the path rises where it was pushed: z {base_mid_z} -> {raised_mid_z}"
    );
}

#[test]
fn the_style_toggle_switches_how_the_next_execution_takes_gamma() {
    let mut w = World::new(|_| {});
    w.record_demo(None);
    w.run_for(0.2);
    assert_eq!(
        w.last_status().correction_style,
        MudsStatus::STYLE_GAMMA_BOUNDED
    );
    w.press(Teleop::CMD_TOGGLE_STYLE);
    w.run_for(0.2);
    assert_eq!(
        w.last_status().correction_style,
        MudsStatus::STYLE_ATTRACTOR_ONLY
    );
    assert_gamma_presses_ignored(&mut w);

    w.press(Teleop::CMD_TOGGLE_STYLE);
    w.run_for(0.2);
    assert_eq!(
        w.last_status().correction_style,
        MudsStatus::STYLE_GAMMA_BOUNDED
    );
    let before = labels(&w);
    w.go_to_start();
    let from = w.now;
    let ep = w.execute_round(press_gamma);
    assert_eq!(ep.kind, Episode::KIND_CORRECTION_ROUND);
    assert!(ep.feedback_s > 0.5, "{}", ep.feedback_s);
    let max_gamma = executing_since(&w, from)
        .iter()
        .map(|s| s.gamma)
        .fold(0.0, f64::max);
    assert!(max_gamma > 1.1, "γ rises again: {max_gamma}");
    assert!(labels(&w) != before, "γ presses corrected the policy");
}

#[test]
fn executing_from_a_pose_part_way_along_the_path_reaches_the_goal() {
    let mut w = World::new(|_| {});
    let demo = w.record_demo(None);
    for fraction in [0.4, 0.6] {
        // Put the robot on the taught path (as the simulator would), without going to start.
        let on_path = hand(STILL_S + fraction * MOVE_S);
        w.robot.p = on_path;
        w.run_for(0.2);
        assert_eq!(w.last_status().phase, MudsStatus::PHASE_IDLE);
        assert!(on_path.distance(START) > 0.05 && on_path.distance(END) > 0.05);
        let from = w.now;
        let ep = w.execute_round(|_, _| {});
        eprintln!(
            "from {fraction} of the path: {:.2} s, ends {:.4} m from the goal",
            ep.duration_s,
            w.robot.p.distance(END)
        );
        assert_eq!(
            (ep.outcome, ep.note.as_str()),
            (Episode::OUTCOME_NONE, "goal reached"),
            "from {fraction}"
        );
        assert!(w.robot.p.distance(END) < 0.02, "ended at {:?}", w.robot.p);
        assert!(
            ep.duration_s < 2.0 * MOVE_S * (1.0 - fraction) + 1.0,
            "from {fraction}: {} s",
            ep.duration_s
        );
        assert!(
            w.commands_since(from)
                .all(|c| c.kind != FrankaCommand::KIND_GO_TO),
            "no go-to-start"
        );
        // It carries on from there: never back towards the start, and along the taught path.
        let back = w
            .trajectory
            .iter()
            .filter(|(t, _)| *t >= from)
            .map(|(_, p)| on_path.x - p.x)
            .fold(0.0, f64::max);
        assert!(back < 0.005, "from {fraction}: went {back} m back");
        let off = w.max_distance_from(&demo.path, from);
        assert!(off < 0.015, "from {fraction}: {off} m off the path");
    }
}

#[test]
fn the_training_phase_is_on_the_bus_between_recording_and_idle() {
    let mut w = World::new(|_| {});
    let demo = w.record_demo(None);
    w.run_for(0.3);
    // The phase changes from just after the record press (which takes a tick or two).
    let mut phases: Vec<(i64, &MudsStatus)> = Vec::new();
    for (t, s) in w.statuses.iter().filter(|(t, _)| *t >= demo.start + 20_000) {
        if phases.last().is_none_or(|(_, p)| p.phase != s.phase) {
            phases.push((*t, s));
        }
    }
    let seq: Vec<i8> = phases.iter().map(|(_, s)| s.phase).collect();
    assert_eq!(
        seq,
        [
            MudsStatus::PHASE_RECORDING,
            MudsStatus::PHASE_TRAINING,
            MudsStatus::PHASE_IDLE
        ],
        "phases on MUDS_STATUS"
    );
    let (at, training) = phases[1];
    assert!(at >= demo.stop, "after the stop");
    // The node fits in the same step, once the status is out: the lockstep timing is kept.
    assert_eq!(demo.episode.utime, at);
    assert_eq!(
        training.points, demo.episode.points,
        "the points being fitted"
    );
    let once = w
        .statuses
        .iter()
        .filter(|(_, s)| s.phase == MudsStatus::PHASE_TRAINING)
        .count();
    assert_eq!(once, 1);
}

#[test]
fn a_fit_on_its_own_thread_leaves_the_loop_holding_and_reporting() {
    let mut w = World::with_fits(FitRunner::Thread, |_| {});
    let demo = w.record_demo(None);
    w.run_for(0.2);
    assert_eq!(
        w.last_status().phase,
        MudsStatus::PHASE_IDLE,
        "idle after the fit"
    );
    let training: Vec<_> = w
        .statuses
        .iter()
        .filter(|(_, s)| s.phase == MudsStatus::PHASE_TRAINING)
        .collect();
    assert!(!training.is_empty());
    for (_, s) in &training {
        assert_eq!(s.points, demo.episode.points, "the points being fitted");
    }
    // The fit came back in a later step than the one that started it (in the loop, the two
    // are the same step), and meanwhile the robot was held at the command rate.
    let (from, to) = (training[0].0, demo.episode.utime);
    assert!(to > from, "installed at {to}, started at {from}");
    let held: Vec<_> = w
        .commands
        .iter()
        .filter(|(t, _)| *t >= from && *t < to)
        .collect();
    let expected = ((to - from) / 10_000) as usize;
    assert!(
        held.len() + 1 >= expected && held.len() <= expected + 1,
        "{} commands in {} ms of training",
        held.len(),
        (to - from) / 1000
    );
    assert!(held.iter().all(|(_, c)| c.kind == FrankaCommand::KIND_HOLD));
    // The policy it installed executes.
    w.go_to_start();
    assert_eq!(w.execute_round(|_, _| {}).note, "goal reached");
}

#[test]
fn a_node_stopped_while_a_fit_runs_waits_for_it_and_saves_the_policy() {
    let mut w = World::with_fits(FitRunner::Thread, |_| {});
    w.robot.hand_origin = Some(w.now);
    w.press(Teleop::CMD_RECORD_START);
    w.run_for(2.0 * STILL_S + MOVE_S);
    // Stop recording and look at once: the step after would install a fit that came back fast.
    w.teacher.commands.push_back(Teleop::CMD_RECORD_STOP);
    while !w.teacher.commands.is_empty() {
        w.tick();
    }
    assert!(
        w.bus.node.core().training_in_flight(),
        "the fit is on its thread"
    );
    // What a live runner does when told to stop.
    w.bus
        .node
        .finish_background_fit(std::time::Duration::from_secs(30))
        .unwrap();
    // Installed and saved by the call itself, before any further step.
    assert!(!w.bus.node.core().training_in_flight());
    let (policy, meta) = w.policy_files("world");
    assert!(policy.is_file() && meta.is_file(), "autosaved");
    w.run_for(0.01);
    let demo = w
        .episodes
        .iter()
        .find(|e| e.kind == Episode::KIND_DEMONSTRATION)
        .expect("the demonstration's episode");
    assert!(demo.note.starts_with("trained 1 frame"), "{}", demo.note);
}

/// The attractor restarted (killed mid-session, or a new `up`): it goes on with the policies of
/// the last whole save instead of starting empty; with `load_on_start = false` it starts empty.
#[test]
fn a_restarted_attractor_goes_on_with_the_saved_policies() {
    let mut w = World::with_fits(FitRunner::Inline, |_| {});
    w.robot.hand_origin = Some(w.now);
    w.press(Teleop::CMD_RECORD_START);
    w.run_for(2.0 * STILL_S + MOVE_S);
    w.press(Teleop::CMD_RECORD_STOP);
    w.run_for(0.1);
    let (policy, _) = w.policy_files("world");
    assert!(policy.is_file(), "autosaved");
    let cfg = w.bus.node.core().config().clone();
    let before = w.bus.node.core().policies()["world"].points();
    let lcm = fluentpick_lcm::Lcm::new("memq://").unwrap();
    let again = AttractorNode::new(cfg.clone(), &lcm, FitRunner::Inline).unwrap();
    let loaded = again.core().policies();
    assert_eq!(loaded.keys().collect::<Vec<_>>(), ["world"]);
    assert_eq!(loaded["world"].points(), before);
    let fresh = AttractorNode::new(
        fluentpick_attractor::AttractorConfig {
            load_on_start: false,
            ..cfg
        },
        &lcm,
        FitRunner::Inline,
    )
    .unwrap();
    assert!(fresh.core().policies().is_empty());
}
