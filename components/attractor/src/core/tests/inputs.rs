//! Inputs: bad, repeated, duplicated and overtaken messages.

use super::*;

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
