//! Timing: output rates under jittered ticks, and the feedback time.

use super::*;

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
