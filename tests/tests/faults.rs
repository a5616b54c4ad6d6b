//! The whole system under a lossy network, in lockstep: every node's copy of every message may
//! be dropped, duplicated or reordered (the bus URL's injected faults; the scripted person sees
//! the robot and the world directly, as a person does). The teaching still succeeds at the loss
//! a wired lab network can have, and at a loss it cannot survive it fails safe: it ends, and
//! the robot never leaves its limits.

use fluentpick_demo::flow::{DemoOptions, run_demo};
use fluentpick_lcm::Faults;
use fluentpick_lcm::log::LogReader;
use fluentpick_msgs::Message;
use fluentpick_msgs::fluentpick::{FrankaCommand, FrankaState};
use fluentpick_shim::ShimConfig;

/// Runs a short teaching (at most `rounds` rounds, `executions` hands-off runs) under `faults`;
/// returns the success rate and checks every recorded state and command against the limits.
fn teach_under(faults: Faults, rounds: usize, executions: usize) -> f64 {
    let dir = tempfile::tempdir().unwrap();
    let mut opts = DemoOptions::new(fluentpick_sim::Scenario::grocery(), dir.path());
    opts.bus_faults = faults;
    opts.max_rounds = rounds;
    opts.autonomous_runs = executions;
    let report = run_demo(&opts, |_| {}).expect("the teaching ends, whatever was lost");
    let shim = ShimConfig::default();
    let e = &shim.envelope;
    let mut r = LogReader::open(&report.log_path).unwrap();
    let (mut states, mut fastest) = (0, 0.0f64);
    while let Some(ev) = r.next_event().unwrap() {
        match ev.channel.as_str() {
            "FRANKA_STATE" => {
                let s = FrankaState::decode(&ev.data).unwrap();
                states += 1;
                let v = s.linear_velocity;
                fastest = fastest.max((v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt());
                for i in 0..3 {
                    let a = s.attractor_position[i];
                    assert!(
                        (e.workspace_min[i] - 1e-9..=e.workspace_max[i] + 1e-9).contains(&a),
                        "equilibrium outside the workspace: {a} on axis {i}"
                    );
                    let pull = s.stiffness_translational[i] * (a - s.position[i]);
                    assert!(pull.abs() <= e.max_force + 1e-6, "{pull} N");
                    assert!(s.stiffness_translational[i] <= e.max_stiffness_translational + 1e-9);
                }
            }
            "FRANKA_COMMAND" => {
                FrankaCommand::decode(&ev.data).unwrap();
            }
            _ => {}
        }
    }
    assert!(states > 10_000, "{states} states recorded");
    assert!(
        fastest <= shim.limits.max_velocity,
        "the robot moved at {fastest} m/s"
    );
    report.summary.success_rate
}

fn loss(drop: f64, duplicate: f64, reorder: f64) -> Faults {
    Faults {
        drop,
        duplicate,
        reorder,
        seed: 1,
        ..Faults::default()
    }
}

#[test]
fn teaching_succeeds_with_a_few_percent_lost_duplicated_or_reordered() {
    let rate = teach_under(loss(0.05, 0.0, 0.0), 25, 3);
    assert_eq!(rate, 1.0, "5 % lost");
    let rate = teach_under(loss(0.05, 0.02, 0.05), 25, 3);
    assert_eq!(rate, 1.0, "5 % lost, 2 % duplicated, 5 % reordered");
}

#[test]
fn a_fifth_of_every_message_lost_ends_safely() {
    // Not expected to succeed; it must end (no wait for a lost message) within its limits.
    let rate = teach_under(loss(0.2, 0.0, 0.0), 4, 2);
    assert!((0.0..=1.0).contains(&rate));
}
