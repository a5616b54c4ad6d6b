//! The whole teaching flow end to end in lockstep: the default scenario and three other seeds,
//! and the determinism of a run.

use fluentpick_demo::flow::{DemoOptions, run_demo};
use fluentpick_demo::person::Outcome;
use fluentpick_sim::Scenario;

fn run(seed: Option<u64>) -> (fluentpick_demo::flow::DemoReport, tempfile::TempDir) {
    let dir = tempfile::tempdir().unwrap();
    let mut opts = DemoOptions::new(Scenario::grocery(), dir.path());
    opts.seed = seed;
    let report = run_demo(&opts, |_| {}).expect("the teaching flow finishes");
    (report, dir)
}

fn check(seed: Option<u64>) {
    let (r, dir) = run(seed);
    let s = &r.summary;
    eprintln!("seed {seed:?}: {s:?}");
    // One slow demonstration, as a person gives it (the paper's average is 11 s).
    assert!(
        (9.0..=16.0).contains(&s.demo_time_s),
        "demo {} s",
        s.demo_time_s
    );
    assert!(s.rounds >= 1);
    let autonomous: Vec<_> = r.records.iter().filter(|r| r.autonomous).collect();
    assert_eq!(autonomous.len(), 10, "ten autonomous executions");
    // The teaching made the robot at least 4x faster than the person showed it, within the
    // target's 3 s, in a number of rounds near the paper's teachers' 10.4 (seeds 1-5 take 13
    // on average, seed 4 the most, 20), and it picks every time despite the stochastic gripper
    // delay (the target is 95 %: ten of ten).
    assert!(s.speedup >= 4.0, "speed-up {}", s.speedup);
    assert!(s.exec_time_s <= 3.0, "execution {} s", s.exec_time_s);
    assert!(s.rounds <= 21, "{} rounds", s.rounds);
    assert!(s.success_rate >= 0.95, "success {}", s.success_rate);
    let successes = autonomous
        .iter()
        .filter(|r| r.outcome == Outcome::Success)
        .count();
    assert_eq!(successes as f64 / 10.0, s.success_rate);
    // The pick analysis, read back from the log, saw the same ten executions take hold of the
    // object (a placed object was held).
    assert_eq!(r.picks.executions, 10, "{:?}", r.picks);
    assert!(r.picks.grasped >= successes, "{:?}", r.picks);
    // ... and took hold of it without stopping: the hand pushed it along while the fingers
    // closed (never under 1 cm/s), every time on these seeds.
    assert!(r.picks.on_the_move >= 9, "{:?}", r.picks);
    // Everything a user is promised in the output directory.
    assert!(std::fs::metadata(&r.log_path).unwrap().len() > 1_000_000);
    for f in [
        "object.policy.json",
        "object.meta.json",
        "goal.policy.json",
        "goal.meta.json",
        "policies.set.json",
    ] {
        assert!(r.policy_dir.join(f).exists(), "{f} saved");
    }
    for f in [
        "field_object.png",
        "field_object.svg",
        "field_goal.png",
        "field_goal.svg",
    ] {
        assert!(dir.path().join(f).exists(), "{f} drawn");
    }
}

#[test]
fn the_default_scenario_is_taught() {
    check(None);
}

#[test]
fn seed_2_is_taught() {
    check(Some(2));
}

#[test]
fn seed_3_is_taught() {
    check(Some(3));
}

#[test]
fn seed_4_is_taught() {
    check(Some(4));
}

#[test]
fn coming_at_the_object_from_the_side_the_hand_turns_and_every_execution_picks() {
    // The start 20 cm beside the bottle along +y: the way in is across the hand's start
    // orientation, whose fingers would close along it and push the bottle away.
    let mut scenario = Scenario::grocery();
    let object = scenario.objects[0].position;
    scenario.robot.start_position = [object[0], object[1] + 0.2, 0.25];
    let dir = tempfile::tempdir().unwrap();
    let r = run_demo(&DemoOptions::new(scenario, dir.path()), |_| {}).unwrap();
    let s = &r.summary;
    eprintln!("from the side: {s:?}");
    assert!(s.success_rate >= 0.95, "success {}", s.success_rate);
    assert!(s.exec_time_s <= 3.0, "execution {} s", s.exec_time_s);
    // The taught start is turned a quarter turn about the vertical: the closing axis (the
    // hand's y) lies along x, across the way in.
    let meta: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(r.policy_dir.join("object.meta.json")).unwrap(),
    )
    .unwrap();
    let q: Vec<f64> = serde_json::from_value(meta["recording_start_orientation_wxyz"].clone())
        .expect("the start orientation is saved");
    let q = glam::DQuat::from_xyzw(q[1], q[2], q[3], q[0]);
    let closing_axis = q * glam::DVec3::Y;
    assert!(closing_axis.x.abs() > 0.99, "closing along {closing_axis}");
}

#[test]
fn two_runs_with_one_seed_write_identical_logs() {
    let short = |dir: &std::path::Path| {
        let mut opts = DemoOptions::new(Scenario::grocery(), dir);
        opts.max_rounds = 2;
        opts.autonomous_runs = 1;
        opts.seed = Some(7);
        run_demo(&opts, |_| {}).unwrap()
    };
    let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let (ra, rb) = (short(a.path()), short(b.path()));
    assert_eq!(ra.summary, rb.summary);
    let (la, lb) = (
        std::fs::read(&ra.log_path).unwrap(),
        std::fs::read(&rb.log_path).unwrap(),
    );
    assert!(la.len() > 100_000);
    assert!(la == lb, "the logs of two runs with one seed differ");
    let pa = std::fs::read(ra.policy_dir.join("goal.policy.json")).unwrap();
    let pb = std::fs::read(rb.policy_dir.join("goal.policy.json")).unwrap();
    assert_eq!(pa, pb);
}
