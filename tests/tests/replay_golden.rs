//! Log-playback regression: every golden log (tests/golden, recorded by scripts/golden.sh from
//! lockstep demo runs) replayed through every node must reproduce the node's recorded outputs
//! bit for bit; a node whose behaviour is changed on purpose fails, naming the message and field.

use fluentpick_demo::flow::{DemoOptions, demo_configs};
use fluentpick_replay::compare::{DivergenceKind, Mode, compare};
use fluentpick_replay::playback::{
    REPLAYABLE, ReplayOptions, blessed, publishers, read_log, replay,
};
use fluentpick_system::{Configs, NodeKind};
use std::path::{Path, PathBuf};

const GOLDEN: [&str; 2] = ["grocery", "table2-rigid-900g"];

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// The configurations the demo gave its nodes for `scenario`.
fn configs(scenario: &str) -> Configs {
    let path = root().join(format!("config/scenarios/{scenario}.toml"));
    let s = fluentpick_sim::Scenario::from_file(&path).unwrap();
    demo_configs(&DemoOptions::new(s, "")).unwrap()
}

fn golden(scenario: &str) -> Vec<fluentpick_replay::compare::Event> {
    let (events, damage) =
        read_log(&root().join(format!("tests/golden/{scenario}.lcmlog.gz"))).unwrap();
    assert_eq!(damage, 0, "{scenario}: the golden log is whole");
    events
}

#[test]
fn every_node_reproduces_every_golden_log_exactly() {
    for scenario in GOLDEN {
        let events = golden(scenario);
        let replays = replay(
            &events,
            &REPLAYABLE,
            &configs(scenario),
            &ReplayOptions::default(),
        )
        .unwrap();
        for r in &replays {
            let report = compare(&r.recorded, &r.replayed, &Mode::Exact);
            assert!(
                report.passed,
                "{scenario}, {}:\n{}",
                r.node.name(),
                report.to_text()
            );
            assert!(
                r.recorded.len() > 5,
                "{scenario}, {}: only {} outputs recorded",
                r.node.name(),
                r.recorded.len()
            );
        }
        // The logs hold what the issue asks of them: a demonstration, a corrected round and an
        // execution, and the attractor published every one of them again.
        let attractor = replays
            .iter()
            .find(|r| r.node == NodeKind::Attractor)
            .unwrap();
        let kinds: Vec<i8> = attractor
            .replayed
            .iter()
            .filter(|e| e.channel == "EPISODE")
            .map(|e| {
                use fluentpick_msgs::Message;
                fluentpick_msgs::fluentpick::Episode::decode(&e.data)
                    .unwrap()
                    .kind
            })
            .collect();
        use fluentpick_msgs::fluentpick::Episode;
        assert_eq!(
            kinds,
            [
                Episode::KIND_DEMONSTRATION,
                Episode::KIND_CORRECTION_ROUND,
                Episode::KIND_EXECUTION
            ],
            "{scenario}"
        );
    }
}

#[test]
fn a_changed_gain_fails_the_replay_and_names_the_message_and_field() {
    let events = golden("grocery");
    let mut configs = configs("grocery");
    // The hold stiffness the attractor commands before any policy: 600 N/m in the recording.
    configs.attractor.hold_stiffness = 650.0;
    let r = &replay(
        &events,
        &[NodeKind::Attractor],
        &configs,
        &ReplayOptions::default(),
    )
    .unwrap()[0];
    let report = compare(&r.recorded, &r.replayed, &Mode::Exact);
    assert!(!report.passed);
    let d = report.first_divergence.clone().expect("a divergence");
    assert_eq!(
        (d.channel.as_str(), d.kind, d.field.as_deref()),
        (
            "FRANKA_COMMAND",
            DivergenceKind::Differs,
            Some("stiffness_translational[0]")
        ),
        "{d:?}"
    );
    assert_eq!(
        (d.recorded.as_deref(), d.replayed.as_deref()),
        (Some("600.0"), Some("650.0"))
    );
    let text = report.to_text();
    assert!(
        text.contains("FRANKA_COMMAND") && text.trim_end().ends_with("FAIL"),
        "{text}"
    );
}

#[test]
fn a_window_of_the_log_replays_from_its_start_and_blessing_makes_a_change_the_expectation() {
    let events = golden("grocery");
    let mut configs = configs("grocery");
    // The first 2 s: the robot held at the start, the demonstration begun.
    let opts = ReplayOptions {
        to_us: Some(2_000_000),
        ..ReplayOptions::default()
    };
    let shim = &replay(&events, &[NodeKind::FrankaShim], &configs, &opts).unwrap()[0];
    assert!(compare(&shim.recorded, &shim.replayed, &Mode::Exact).passed);
    assert_eq!(shim.recorded.last().unwrap().time_us, 2_000_000);

    // A change on purpose, blessed: the new log is the expectation of the changed node (and
    // no longer of the old one), and nodes that do not read its outputs still reproduce it.
    let original = configs.clone();
    configs.attractor.hold_stiffness = 650.0;
    let changed = replay(&events, &[NodeKind::Attractor], &configs, &opts).unwrap();
    let window: Vec<_> = events
        .iter()
        .filter(|e| e.time_us <= 2_000_000)
        .cloned()
        .collect();
    let new_log = blessed(&window, &changed, &publishers(&configs).unwrap());
    assert_eq!(new_log.len(), window.len(), "one output replaced by one");
    let passes = |configs: &Configs, node: NodeKind| {
        let r = &replay(&new_log, &[node], configs, &opts).unwrap()[0];
        compare(&r.recorded, &r.replayed, &Mode::Exact).passed
    };
    assert!(passes(&configs, NodeKind::Attractor));
    assert!(!passes(&original, NodeKind::Attractor));
    assert!(passes(&configs, NodeKind::FrameSwitcher));
    assert!(passes(&configs, NodeKind::GripperScheduler));
}
