//! Behaviour tests of the scheduler core, driven in simulated time.

use super::*;

const TICK_US: i64 = 10_000; // 100 Hz, the GRIPPER_TARGET rate

fn target(width: f64) -> Target {
    Target {
        utime: 0,
        active: true,
        width,
        confidence: 1.0,
        closing_distance: -1.0,
        speed: 0.0,
    }
}

fn open_hand() -> HandState {
    HandState {
        width: 0.08,
        last_sequence: -1,
        ..HandState::default()
    }
}

/// Deterministic pseudo-random numbers in [0, 1) (64-bit LCG, top bits).
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

fn run_widths(s: &mut GripperScheduler, widths: &[f64]) -> Vec<(i64, Command)> {
    let mut out = Vec::new();
    for (i, w) in widths.iter().enumerate() {
        let now = (i as i64 + 1) * TICK_US;
        let inputs = Inputs {
            target: Some(target(*w)),
            hand: (i == 0).then(open_hand),
            ee_speed: None,
        };
        if let Some(c) = s.step(now, &inputs) {
            out.push((now, c));
        }
    }
    out
}

#[test]
fn noisy_width_near_threshold_does_not_chatter() {
    // A slow close then open, each with ±3 mm noise around the crossing.
    let mut rng = Lcg(7);
    let mut widths = Vec::new();
    for i in 0..400 {
        let base = 0.08 - 0.02 * i as f64 / 400.0; // 0.08 -> 0.06
        widths.push(base + (rng.next() - 0.5) * 0.003);
    }
    for i in 0..400 {
        let base = 0.06 + 0.025 * i as f64 / 400.0; // 0.06 -> 0.085
        widths.push(base + (rng.next() - 0.5) * 0.003);
    }
    let mut s = GripperScheduler::new(Config::default());
    let cmds = run_widths(&mut s, &widths);
    let actions: Vec<_> = cmds.iter().map(|(_, c)| c.action).collect();
    assert_eq!(actions, vec![Action::Grasp, Action::Move], "{cmds:?}");
    // The same stream with a single threshold (no band) chatters: the band is what prevents it.
    let mut single = Config::default();
    single.open_above_m = single.close_below_m;
    let mut s = GripperScheduler::new(single);
    assert!(run_widths(&mut s, &widths).len() > 4);
}

#[test]
fn width_inside_the_band_keeps_the_last_decision() {
    let mut s = GripperScheduler::new(Config::default());
    let mut widths = vec![0.08; 10];
    widths.extend(vec![0.072; 50]); // inside the band: stays open
    widths.extend(vec![0.05; 10]); // grasp
    widths.extend(vec![0.072; 50]); // inside the band: stays closed
    let cmds = run_widths(&mut s, &widths);
    assert_eq!(cmds.len(), 1);
    assert_eq!(cmds[0].1.action, Action::Grasp);
    assert_eq!(cmds[0].0, 61 * TICK_US);
}

#[test]
fn commands_never_repeat_and_sequences_increment() {
    let mut rng = Lcg(42);
    let widths: Vec<f64> = (0..5000).map(|_| rng.next() * 0.08).collect();
    let mut s = GripperScheduler::new(Config::default());
    let cmds = run_widths(&mut s, &widths);
    assert!(cmds.len() > 100, "the random stream should toggle often");
    for pair in cmds.windows(2) {
        assert_ne!(pair[0].1.action, pair[1].1.action, "repeated command");
        assert_eq!(pair[1].1.sequence, pair[0].1.sequence + 1);
    }
    assert_eq!(cmds[0].1.sequence, 1);
}

/// A command lost on the way: the hand keeps reporting the previous sequence, so the same
/// command (same sequence) goes again every `resend_after_s`, at most `max_resends` times,
/// and stops once the hand reports it.
#[test]
fn a_command_the_hand_never_reports_is_sent_again_with_its_sequence() {
    let cfg = Config::default();
    let mut s = GripperScheduler::new(cfg.clone());
    let hand_at = |t: i64, seq: i32| HandState {
        utime: t,
        last_sequence: seq,
        ..open_hand()
    };
    let mut sent = Vec::new();
    for i in 0..600 {
        let now = (i + 1) * TICK_US;
        let w = if i < 10 { 0.08 } else { 0.0 };
        // The hand reports every 20 ms; the grasp (sequence 1) arrives on the 4th try.
        let seq = if sent.len() >= 4 { 1 } else { -1 };
        let inputs = Inputs {
            target: Some(target(w)),
            hand: (i % 2 == 0).then(|| hand_at(now, seq)),
            ee_speed: None,
        };
        if let Some(c) = s.step(now, &inputs) {
            sent.push((now, c));
        }
    }
    let seqs: Vec<i32> = sent.iter().map(|(_, c)| c.sequence).collect();
    assert_eq!(seqs, [1, 1, 1, 1], "{sent:?}");
    assert!(sent.iter().all(|(_, c)| c.action == Action::Grasp));
    let gaps: Vec<i64> = sent.windows(2).map(|w| w[1].0 - w[0].0).collect();
    let after = (cfg.resend_after_s * 1e6) as i64;
    assert!(
        gaps.iter()
            .all(|&g| (after..=after + 2 * TICK_US).contains(&g)),
        "{gaps:?}"
    );
    assert_eq!(s.resends(), 3);
    // A hand that never takes it: no more than max_resends.
    let mut s = GripperScheduler::new(cfg.clone());
    let mut n = 0;
    for i in 0..10_000 {
        let now = (i + 1) * TICK_US;
        let inputs = Inputs {
            target: Some(target(if i < 10 { 0.08 } else { 0.0 })),
            hand: Some(hand_at(now, -1)),
            ee_speed: None,
        };
        n += usize::from(s.step(now, &inputs).is_some());
    }
    assert_eq!(n, 1 + cfg.max_resends as usize);
}

#[test]
fn grasp_uses_the_authors_parameters() {
    let mut s = GripperScheduler::new(Config::default());
    let cmds = run_widths(&mut s, &[0.08, 0.0]);
    let c = cmds[0].1;
    assert_eq!(
        (c.action, c.width, c.speed, c.force),
        (Action::Grasp, 0.0, 0.1, 5.0)
    );
}

#[test]
fn open_hand_and_open_target_send_nothing() {
    let mut s = GripperScheduler::new(Config::default());
    assert!(run_widths(&mut s, &[0.08; 100]).is_empty());
    // With no hand state at all, a close is still sent (it is the command that matters).
    let mut s = GripperScheduler::new(Config::default());
    let c = s.step(
        0,
        &Inputs {
            target: Some(target(0.0)),
            ..Inputs::default()
        },
    );
    assert_eq!(c.map(|c| c.action), Some(Action::Grasp));
}

#[test]
fn inactive_or_stale_target_sends_nothing() {
    let mut s = GripperScheduler::new(Config::default());
    let hand = Some(open_hand());
    let mut t = target(0.0);
    t.active = false;
    assert_eq!(
        s.step(
            0,
            &Inputs {
                target: Some(t),
                hand,
                ee_speed: None
            }
        ),
        None
    );
    // An active close request, then silence: after the timeout nothing new is sent.
    let mut s = GripperScheduler::new(Config::default());
    assert!(
        s.step(
            0,
            &Inputs {
                target: Some(target(0.08)),
                hand,
                ee_speed: None
            }
        )
        .is_none()
    );
    s.cfg.close_below_m = 0.09; // the old target would now mean "close"
    s.cfg.open_above_m = 0.09;
    assert_eq!(
        s.step(300_000, &Inputs::default()),
        None,
        "stale target must not act"
    );
}

/// A Franka Hand stand-in: motion starts a given delay after each command.
struct SimHand {
    state: HandState,
    start_at: Option<i64>,
}

impl SimHand {
    fn new() -> Self {
        Self {
            state: open_hand(),
            start_at: None,
        }
    }
    fn command(&mut self, now: i64, c: &Command, delay_us: i64) {
        self.state.last_sequence = c.sequence;
        self.state.last_command_utime = now;
        self.state.motion_start_utime = 0;
        self.state.busy = true;
        self.start_at = Some(now + delay_us);
    }
    fn tick(&mut self, now: i64) -> HandState {
        if let Some(at) = self.start_at {
            if now >= at {
                self.state.motion_start_utime = at;
                self.state.moving = true;
                self.start_at = None;
            }
        }
        self.state.utime = now;
        self.state
    }
}

#[test]
fn delay_estimate_converges_on_a_simulated_delay_stream() {
    // Delays uniform in the paper's measured range 0.56–1.54 s: mean 1.05 s, σ = 0.98/√12.
    let mut rng = Lcg(3);
    let mut s = GripperScheduler::new(Config::default());
    let mut hand = SimHand::new();
    let mut now = 0;
    let mut true_close = RunningStats::default();
    for cycle in 0..400 {
        let width = if cycle % 2 == 0 { 0.0 } else { 0.08 };
        // 2 s per phase; the hand state arrives at 50 Hz.
        for k in 0..200 {
            now += TICK_US;
            let inputs = Inputs {
                target: Some(target(width)),
                hand: (k % 2 == 0).then(|| hand.tick(now)),
                ee_speed: None,
            };
            if let Some(c) = s.step(now, &inputs) {
                let delay_s = 0.56 + 0.98 * rng.next();
                if c.action == Action::Grasp {
                    true_close.push(delay_s);
                }
                hand.command(now, &c, (delay_s * 1e6) as i64);
            }
        }
    }
    let est = s.delay_estimate();
    assert_eq!(est.close.count(), 200);
    assert_eq!(est.open.count(), 200);
    assert_eq!(est.rejected, 0);
    // The hand reports the true motion start (even though its state arrives only at 50 Hz).
    let mean = est.close.mean().unwrap();
    let err = mean - true_close.mean().unwrap();
    assert!(
        err.abs() < 1e-5,
        "mean {mean}, truth {:?}",
        true_close.mean()
    );
    assert!((mean - 1.05).abs() < 0.06, "mean {mean}");
    let sd = est.close.std_dev().unwrap();
    assert!((sd - 0.98 / 12f64.sqrt()).abs() < 0.04, "sd {sd}");
    assert_eq!(est.lead_s, mean);
}

#[test]
fn implausible_delay_is_rejected_and_counted() {
    let mut s = GripperScheduler::new(Config::default());
    let c = s
        .step(
            1_000_000,
            &Inputs {
                target: Some(target(0.0)),
                ..Inputs::default()
            },
        )
        .unwrap();
    let mut h = open_hand();
    h.last_sequence = c.sequence;
    h.motion_start_utime = 500_000; // before the command: a clock mix-up
    s.step(
        1_010_000,
        &Inputs {
            hand: Some(h),
            ..Inputs::default()
        },
    );
    let est = s.delay_estimate();
    assert_eq!((est.rejected, est.close.count()), (1, 0));
    assert_eq!(
        est.lead_s,
        Config::default().delay.prior_s,
        "prior until measured"
    );
}

/// The end effector approaches the closing point at constant speed; the taught width closes
/// there. Returns (time of the grasp command, time the EE reaches the closing point) in µs.
fn approach(cfg: Config, speed: f64, ee_speed_from_state: bool) -> (i64, i64, Vec<Command>) {
    let mut s = GripperScheduler::new(cfg);
    let start_distance = 0.5;
    let reach_us = (start_distance / speed * 1e6) as i64;
    let mut grasp_at = None;
    let mut cmds = Vec::new();
    for i in 0..=(reach_us / TICK_US + 50) {
        let now = i * TICK_US;
        let d = start_distance - speed * now as f64 / 1e6;
        let t = Target {
            width: if d > 0.0 { 0.08 } else { 0.0 },
            closing_distance: d.max(0.0),
            speed: if ee_speed_from_state { 0.0 } else { speed },
            ..target(0.08)
        };
        let inputs = Inputs {
            target: Some(t),
            hand: (i == 0).then(open_hand),
            ee_speed: ee_speed_from_state.then_some(speed),
        };
        if let Some(c) = s.step(now, &inputs) {
            if c.action == Action::Grasp && grasp_at.is_none() {
                grasp_at = Some(now);
            }
            cmds.push(c);
        }
    }
    (grasp_at.expect("a grasp is sent"), reach_us, cmds)
}

#[test]
fn anticipation_sends_close_early_by_the_estimated_delay() {
    let mut cfg = Config::default();
    cfg.anticipation.enabled = true;
    for (speed, from_state) in [(0.25, false), (0.5, true), (0.2, true)] {
        let (grasp_at, reach_at, cmds) = approach(cfg.clone(), speed, from_state);
        let lead_us = (cfg.delay.prior_s * 1e6) as i64;
        assert!(
            (grasp_at - (reach_at - lead_us)).abs() <= TICK_US,
            "speed {speed}: grasp at {grasp_at}, expected {}",
            reach_at - lead_us
        );
        assert_eq!(
            cmds.len(),
            1,
            "no reopen once the taught width confirms: {cmds:?}"
        );
        assert_eq!(cmds[0].reason, Reason::Anticipated);
    }
}

#[test]
fn anticipation_off_reproduces_the_paper() {
    let (grasp_at, reach_at, cmds) = approach(Config::default(), 0.25, false);
    assert!(grasp_at >= reach_at && grasp_at - reach_at <= TICK_US);
    assert_eq!(cmds[0].reason, Reason::Threshold);
}

#[test]
fn anticipation_uses_the_measured_delay_with_margin() {
    let mut cfg = Config::default();
    cfg.anticipation.enabled = true;
    cfg.anticipation.sigma_margin = 2.0;
    let mut s = GripperScheduler::new(cfg);
    for (i, d) in [0.5, 0.7].iter().enumerate() {
        s.pending.push_back(Sent {
            sequence: 100 + i as i32,
            utime: 0,
            action: Action::Grasp,
        });
        let mut h = open_hand();
        h.last_sequence = 100 + i as i32;
        h.motion_start_utime = (d * 1e6) as i64;
        s.observe_hand(h);
    }
    let sd = (0.02f64).sqrt(); // sample σ of {0.5, 0.7}
    assert!(
        (s.lead_s() - (0.6 + 2.0 * sd)).abs() < 1e-9,
        "{}",
        s.lead_s()
    );
}

#[test]
fn unconfirmed_early_close_is_withdrawn_once() {
    // The robot approaches, the close goes out early, then the robot stops short (e.g. the
    // teacher released the dead-man): the width never closes, so the hand reopens once.
    let mut cfg = Config::default();
    cfg.anticipation.enabled = true;
    let lead = cfg.delay.prior_s;
    let timeout = cfg.anticipation.confirm_timeout_s;
    let mut s = GripperScheduler::new(cfg);
    let mut cmds = Vec::new();
    for i in 0..1000 {
        let now = i * TICK_US;
        let t_s = now as f64 / 1e6;
        let d = (0.5 - 0.25 * t_s).max(0.1); // stops 10 cm short, at t = 1.6 s
        let speed = if d > 0.1 { 0.25 } else { 0.02 };
        let t = Target {
            closing_distance: d,
            speed,
            ..target(0.08)
        };
        let inputs = Inputs {
            target: Some(t),
            hand: (i == 0).then(open_hand),
            ee_speed: None,
        };
        if let Some(c) = s.step(now, &inputs) {
            cmds.push((now, c));
        }
    }
    assert_eq!(cmds.len(), 2, "{cmds:?}");
    let (t_close, close) = cmds[0];
    let (t_open, open) = cmds[1];
    assert_eq!(
        (close.action, close.reason),
        (Action::Grasp, Reason::Anticipated)
    );
    assert_eq!(
        (open.action, open.reason),
        (Action::Move, Reason::Withdrawn)
    );
    let waited = (t_open - t_close) as f64 / 1e6;
    assert!((waited - (lead + timeout)).abs() <= 0.011, "{waited}");
}
