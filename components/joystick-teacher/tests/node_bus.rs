//! The teacher node over memq in simulated time, with in-memory and scripted sources.

use fluentpick_lcm::Lcm;
use fluentpick_msgs::fluentpick::{Episode, MudsStatus, Teleop};
use fluentpick_teacher::{
    Axis, Button, Config, MemorySource, PadEvent, ScriptSource, SourceKind, TeacherNode,
    parse_script,
};

#[test]
fn memory_pad_drives_teleop_on_the_bus() {
    let lcm = Lcm::new("memq://").unwrap();
    let sub = lcm.subscribe_typed::<Teleop>("TELEOP").unwrap();
    let (src, pad) = MemorySource::new();
    let mut node = TeacherNode::with_source(Config::default(), &lcm, Box::new(src)).unwrap();
    pad.push(PadEvent::Connected);
    pad.push(PadEvent::Axis {
        axis: Axis::RightTrigger,
        value: 1.0,
    });
    pad.push(PadEvent::Axis {
        axis: Axis::LeftStickY,
        value: 1.0,
    });
    pad.push(PadEvent::Button {
        button: Button::South,
        pressed: true,
    });
    for t in (0..100_000).step_by(1000) {
        node.step(t).unwrap();
    }
    let msgs: Vec<Teleop> = std::iter::from_fn(|| sub.try_recv().map(|(_, m)| m)).collect();
    assert_eq!(msgs.len(), 10, "100 Hz for 0.1 s");
    assert!(
        msgs.iter()
            .all(|m| m.connected && m.deadman && m.attractor_correction == [1.0, 0.0, 0.0])
    );
    // One press, repeated (same sequence) while the command is held, so a lost datagram
    // does not lose it.
    let mut cmds: Vec<_> = msgs
        .iter()
        .filter(|m| m.command != Teleop::CMD_NONE)
        .map(|m| (m.command, m.command_sequence))
        .collect();
    assert!(cmds.len() > 1, "repeated: {cmds:?}");
    cmds.dedup();
    assert_eq!(cmds, [(Teleop::CMD_EXECUTE, 1)]);
    // The pad goes away: the next message (at once) has the dead-man released.
    pad.push(PadEvent::Disconnected);
    node.step(100_500).unwrap();
    let (_, m) = sub.try_recv().expect("published at once");
    assert_eq!(
        (m.utime, m.connected, m.deadman, m.attractor_correction),
        (100_500, false, false, [0.0; 3])
    );
}

#[test]
fn scripted_session_replays_in_lockstep() {
    let lcm = Lcm::new("memq://").unwrap();
    let sub = lcm.subscribe_typed::<Teleop>("TELEOP").unwrap();
    let script = "0.1,tap,west,\n0.5,tap,north,\n1.0,axis,right_trigger,1\n1.1,tap,south,\n1.2,tap,dpad_up,\n2.0,disconnect,,\n";
    let src = ScriptSource::new("t.csv", parse_script(script, "t.csv").unwrap());
    let mut node = TeacherNode::with_source(Config::default(), &lcm, Box::new(src)).unwrap();
    let start = 7_000_000; // the script's clock starts at the first step
    for t in (start..start + 2_500_000).step_by(1000) {
        node.step(t).unwrap();
    }
    let msgs: Vec<Teleop> = std::iter::from_fn(|| sub.try_recv().map(|(_, m)| m)).collect();
    let mut cmds: Vec<(i8, i32)> = msgs
        .iter()
        .filter(|m| m.command != 0)
        .map(|m| (m.command, m.command_sequence))
        .collect();
    // Each press is repeated while held; its sequence makes it one press.
    cmds.dedup();
    assert_eq!(
        cmds,
        vec![
            (Teleop::CMD_RECORD_START, 1),
            (Teleop::CMD_RECORD_STOP, 2),
            (Teleop::CMD_EXECUTE, 3)
        ]
    );
    assert_eq!(msgs.iter().map(|m| i32::from(m.gamma_step)).sum::<i32>(), 1);
    let held: Vec<_> = msgs.iter().filter(|m| m.deadman).collect();
    assert!((held[0].utime - (start + 1_000_000)).abs() <= 1000);
    assert!(msgs.last().is_some_and(|m| !m.connected && !m.deadman));
}

#[test]
fn status_line_follows_muds_status_and_episode() {
    let lcm = Lcm::new("memq://").unwrap();
    let cfg = Config {
        source: SourceKind::None,
        ..Config::default()
    };
    let mut node = TeacherNode::new(cfg, &lcm).unwrap();
    node.step(0).unwrap();
    assert_eq!(node.status_line(), "waiting for MUDS_STATUS | last: none");
    let s = MudsStatus {
        phase: MudsStatus::PHASE_EXECUTING,
        round: 2,
        gamma: 1.25,
        normalised_variance: 0.3,
        frame: "object".into(),
        ..Default::default()
    };
    lcm.publish("MUDS_STATUS", &s).unwrap();
    let e = Episode {
        kind: Episode::KIND_EXECUTION,
        outcome: Episode::OUTCOME_SUCCESS,
        round: 2,
        duration_s: 2.5,
        ..Default::default()
    };
    lcm.publish("EPISODE", &e).unwrap();
    node.step(1000).unwrap();
    let line = node.status_line();
    assert!(
        line.starts_with("executing | round 2 | γ 1.25 | var 0.30"),
        "{line}"
    );
    assert!(line.ends_with("last: execution 2 2.50 s success"), "{line}");
    assert!(!line.contains("SAVE FAILED"), "{line}");
    // The attractor's autosave fails, then the next one works.
    for (saves, save_failures, warned) in [(0, 1, true), (1, 1, false)] {
        let s = MudsStatus {
            saves,
            save_failures,
            ..s.clone()
        };
        lcm.publish("MUDS_STATUS", &s).unwrap();
        node.step(2000).unwrap();
        let line = node.status_line();
        assert_eq!(line.contains("SAVE FAILED ×1"), warned, "{line}");
    }
    // No pad: TELEOP says disconnected, dead-man released.
    assert!(!node.core().connected() && !node.core().deadman());
}

#[test]
fn source_errors_are_clear() {
    let lcm = Lcm::new("memq://").unwrap();
    let cfg = Config {
        source: SourceKind::Script,
        script: "/nonexistent/teach.toml".into(),
        ..Config::default()
    };
    let e = TeacherNode::new(cfg, &lcm).unwrap_err();
    assert!(
        e.to_string()
            .starts_with("`script`: /nonexistent/teach.toml"),
        "{e}"
    );
    #[cfg(not(feature = "gamepad"))]
    {
        let e = TeacherNode::new(Config::default(), &lcm).unwrap_err();
        assert!(
            matches!(e, fluentpick_teacher::NodeError::NoGamepadSupport),
            "{e}"
        );
        assert!(e.to_string().contains("--features gamepad"));
    }
}

#[test]
fn command_codes_match_the_message_consts() {
    use fluentpick_teacher::TeachCommand as C;
    let pairs = [
        (C::None, Teleop::CMD_NONE),
        (C::RecordStart, Teleop::CMD_RECORD_START),
        (C::RecordStop, Teleop::CMD_RECORD_STOP),
        (C::Execute, Teleop::CMD_EXECUTE),
        (C::Stop, Teleop::CMD_STOP),
        (C::GoToStart, Teleop::CMD_GO_TO_START),
        (C::Reset, Teleop::CMD_RESET),
        (C::Save, Teleop::CMD_SAVE),
        (C::Load, Teleop::CMD_LOAD),
        (C::ToggleStyle, Teleop::CMD_TOGGLE_STYLE),
    ];
    for (c, code) in pairs {
        assert_eq!(c.code(), code, "{}", c.name());
    }
}
