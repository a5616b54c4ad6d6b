//! Behaviour tests of the teacher core with the default F710 mapping.
#![allow(clippy::identity_op)] // `1 * MS` reads as a time

use super::*;

const MS: i64 = 1000;

fn core() -> TeacherCore {
    TeacherCore::new(Mapping::default(), TeleopTiming::default())
}

fn press(button: Button) -> PadEvent {
    PadEvent::Button {
        button,
        pressed: true,
    }
}

fn release(button: Button) -> PadEvent {
    PadEvent::Button {
        button,
        pressed: false,
    }
}

fn axis(axis: Axis, value: f64) -> PadEvent {
    PadEvent::Axis { axis, value }
}

/// A connected pad with the dead-man held.
fn held() -> TeacherCore {
    let mut c = core();
    c.step(0, &[PadEvent::Connected, axis(Axis::RightTrigger, 1.0)]);
    c
}

/// Runs 1 ms ticks from `t0` to `t1` (exclusive), events at their tick; returns every message.
fn run(c: &mut TeacherCore, t0: i64, t1: i64, events: &[(i64, PadEvent)]) -> Vec<Teleop> {
    (t0..t1)
        .step_by(MS as usize)
        .filter_map(|t| {
            let evs: Vec<PadEvent> = events
                .iter()
                .filter(|(at, _)| *at == t)
                .map(|(_, e)| *e)
                .collect();
            c.step(t, &evs)
        })
        .collect()
}

#[test]
fn publishes_at_100_hz() {
    let mut c = held();
    let msgs = run(&mut c, 1 * MS, 1000 * MS, &[]);
    assert_eq!(msgs.len(), 99);
    assert!(msgs.windows(2).all(|w| w[1].utime - w[0].utime == 10 * MS));
}

#[test]
fn sticks_map_to_base_axes_with_dead_zone() {
    let mut c = held();
    c.step(
        1 * MS,
        &[
            axis(Axis::LeftStickY, 1.0),
            axis(Axis::LeftStickX, 0.525),
            axis(Axis::RightStickY, -0.03),
        ],
    );
    let u = c.correction();
    // Left stick up = +x; left stick right = −y; right stick y = z (here inside the dead-zone).
    assert_eq!(u[0], 1.0);
    assert!((u[1] + 0.5).abs() < 1e-12, "{u:?}");
    assert_eq!(u[2], 0.0);
    c.step(
        2 * MS,
        &[axis(Axis::RightStickY, -1.0), axis(Axis::RightStickX, 1.0)],
    );
    assert_eq!(c.correction()[2], -1.0, "right stick x is unmapped");
    let m = c.step(10 * MS, &[]).expect("due");
    assert_eq!(m.attractor_correction, c.correction());
}

#[test]
fn deadman_gates_corrections_and_release_is_published_at_once() {
    let mut c = core();
    c.step(0, &[PadEvent::Connected, axis(Axis::LeftStickY, 0.8)]);
    assert!(!c.deadman());
    assert_eq!(
        c.correction(),
        [0.0; 3],
        "no corrections without the dead-man"
    );
    // Trigger as an analog axis: pressed at the 0.5 threshold.
    c.step(1 * MS, &[axis(Axis::RightTrigger, 0.49)]);
    assert!(!c.deadman());
    c.step(2 * MS, &[axis(Axis::RightTrigger, 0.5)]);
    assert!(c.deadman());
    assert!(c.correction()[0] > 0.7);
    // ... or as a digital button.
    let m = c
        .step(3 * MS, &[axis(Axis::RightTrigger, 0.0)])
        .expect("release is urgent");
    assert!(!m.deadman && m.attractor_correction == [0.0; 3]);
    let m = c
        .step(4 * MS, &[press(Button::RightTrigger)])
        .expect("press is urgent too");
    assert!(m.deadman);
    // The left trigger is not the dead-man.
    c.step(
        5 * MS,
        &[release(Button::RightTrigger), press(Button::LeftTrigger)],
    );
    assert!(!c.deadman());
}

#[test]
fn disconnect_counts_as_a_released_deadman() {
    let mut c = held();
    c.step(1 * MS, &[axis(Axis::LeftStickY, 1.0)]);
    assert!(c.deadman());
    let m = c
        .step(2 * MS, &[PadEvent::Disconnected])
        .expect("published at once");
    assert_eq!(
        (m.connected, m.deadman, m.attractor_correction),
        (false, false, [0.0; 3])
    );
    // Buttons from a vanished pad are ignored; reconnecting starts from all released.
    c.step(3 * MS, &[press(Button::RightTrigger)]);
    assert!(!c.deadman());
    let m = c
        .step(4 * MS, &[PadEvent::Connected])
        .expect("reconnect published");
    assert!(m.connected && !m.deadman);
    assert_eq!(c.correction(), [0.0; 3]);
    // A pad that never connected reads released.
    let fresh = core();
    assert!(!fresh.connected() && !fresh.deadman());
}

#[test]
fn every_command_button_sends_its_command_once_per_press() {
    let cases = [
        (Button::West, TeachCommand::RecordStart),
        (Button::North, TeachCommand::RecordStop),
        (Button::South, TeachCommand::Execute),
        (Button::East, TeachCommand::Stop),
        (Button::Start, TeachCommand::GoToStart),
        (Button::Select, TeachCommand::Reset),
        (Button::DpadRight, TeachCommand::Save),
        (Button::DpadLeft, TeachCommand::Load),
        (Button::RightThumb, TeachCommand::ToggleStyle),
    ];
    let mut c = core();
    c.step(0, &[PadEvent::Connected]); // commands do not need the dead-man
    let mut t = 10 * MS;
    for (i, (button, cmd)) in cases.iter().enumerate() {
        // Held for half a second: still one command.
        let msgs = run(
            &mut c,
            t,
            t + 500 * MS,
            &[
                (t + 3 * MS, press(*button)),
                (t + 400 * MS, release(*button)),
            ],
        );
        let with: Vec<_> = msgs
            .iter()
            .filter(|m| m.command != TeachCommand::None)
            .collect();
        assert_eq!(with.len(), 1, "{button}: {with:?}");
        assert_eq!(with[0].command, *cmd);
        assert_eq!(with[0].command_sequence, i as i32 + 1);
        assert!(
            msgs.iter()
                .all(|m| m.command_sequence == with[0].command_sequence || m.utime < with[0].utime)
        );
        t += 500 * MS;
    }
    assert_eq!(TeachCommand::ToggleStyle.code(), 9);
}

#[test]
fn two_presses_between_messages_are_two_commands() {
    let mut c = core();
    c.step(0, &[PadEvent::Connected]);
    let evs = [
        press(Button::South),
        release(Button::South),
        press(Button::East),
    ];
    c.step(1 * MS, &evs);
    let msgs = run(&mut c, 2 * MS, 50 * MS, &[]);
    let cmds: Vec<_> = msgs
        .iter()
        .filter(|m| m.command != TeachCommand::None)
        .map(|m| (m.command, m.command_sequence))
        .collect();
    assert_eq!(
        cmds,
        vec![(TeachCommand::Execute, 1), (TeachCommand::Stop, 2)]
    );
}

#[test]
fn command_hold_repeats_with_the_same_sequence() {
    let timing = TeleopTiming {
        command_hold_s: 0.05,
        ..TeleopTiming::default()
    };
    let mut c = TeacherCore::new(Mapping::default(), timing);
    c.step(0, &[PadEvent::Connected]);
    let msgs = run(&mut c, 1 * MS, 200 * MS, &[(5 * MS, press(Button::South))]);
    let with: Vec<_> = msgs
        .iter()
        .filter(|m| m.command == TeachCommand::Execute)
        .collect();
    assert_eq!(with.len(), 5, "50 ms at 100 Hz");
    assert!(with.iter().all(|m| m.command_sequence == 1));
}

#[test]
fn steps_are_one_per_press_and_repeat_while_held() {
    let mut c = held();
    // γ up tapped twice, gripper close held for 1 s: 1 + repeats after 0.5 s every 0.2 s.
    let events = [
        (100 * MS, press(Button::DpadUp)),
        (150 * MS, release(Button::DpadUp)),
        (200 * MS, press(Button::DpadUp)),
        (250 * MS, release(Button::DpadUp)),
        (1000 * MS, press(Button::LeftBumper)),
        (2000 * MS, release(Button::LeftBumper)),
        (2100 * MS, press(Button::DpadDown)),
        (2110 * MS, release(Button::DpadDown)),
    ];
    let msgs = run(&mut c, 1 * MS, 3000 * MS, &events);
    let gamma: i32 = msgs.iter().map(|m| i32::from(m.gamma_step)).sum();
    let gamma_msgs = msgs.iter().filter(|m| m.gamma_step != 0).count();
    assert_eq!((gamma, gamma_msgs), (1, 3), "+1 +1 −1");
    let grip: Vec<i8> = msgs
        .iter()
        .map(|m| m.gripper_step)
        .filter(|s| *s != 0)
        .collect();
    // Press at 1.0 s, repeats at 1.5, 1.7, 1.9 s.
    assert_eq!(grip, vec![-1; 4]);
    assert!(
        msgs.iter()
            .all(|m| m.gamma_step.abs() <= 1 && m.gripper_step.abs() <= 1)
    );
}

#[test]
fn steps_need_the_deadman() {
    let mut c = core();
    c.step(0, &[PadEvent::Connected]);
    let msgs = run(
        &mut c,
        1 * MS,
        100 * MS,
        &[
            (5 * MS, press(Button::DpadUp)),
            (6 * MS, release(Button::DpadUp)),
        ],
    );
    assert!(msgs.iter().all(|m| m.gamma_step == 0));
    let timing = TeleopTiming {
        corrections_need_deadman: false,
        ..TeleopTiming::default()
    };
    let mut c = TeacherCore::new(Mapping::default(), timing);
    c.step(0, &[PadEvent::Connected, axis(Axis::LeftStickX, -1.0)]);
    assert_eq!(c.correction(), [0.0, 1.0, 0.0]);
}

#[test]
fn a_custom_mapping_moves_the_controls() {
    let text = "deadman = \"left_bumper\"\n[axes.z]\naxis = \"right_stick_x\"\nscale = -0.5\n[steps]\ngripper_close = \"left_trigger\"\n";
    let m = Mapping::from_toml_str(text, "custom.toml").unwrap();
    let mut c = TeacherCore::new(m, TeleopTiming::default());
    c.step(
        0,
        &[
            PadEvent::Connected,
            press(Button::LeftBumper),
            axis(Axis::RightStickX, 1.0),
        ],
    );
    assert!(c.deadman());
    assert_eq!(c.correction(), [0.0, 0.0, -0.5]);
}
