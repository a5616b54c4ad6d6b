//! The shim core: Ruckig limits, the safety envelope under hostile input, stale hold, halt.
use fluentpick_shim::core::{KIND_COMPLIANT, KIND_GO_TO, KIND_HOLD, KIND_IMPEDANCE, KIND_RECOVER};
use fluentpick_shim::motion::{DT, Motion};
use fluentpick_shim::{Command, Inputs, Limits, Mode, RobotBackend, ShimConfig, ShimCore, Verdict};
use fluentpick_sim::SimBackend;
use fluentpick_sim::{Actuation, Scenario};
use glam::{DQuat, DVec3};
use proptest::prelude::*;

fn down() -> [f64; 4] {
    [0.0, 1.0, 0.0, 0.0]
}

fn cmd(kind: i8, p: DVec3, k: f64) -> Command {
    Command {
        utime: 0,
        state_utime: 0,
        kind,
        deadman: true,
        attractor_position: p.to_array(),
        attractor_orientation: down(),
        stiffness_translational: [k; 3],
        stiffness_rotational: [30.0; 3],
    }
}

struct Rig {
    core: ShimCore,
    sim: SimBackend,
    now: i64,
}

impl Rig {
    fn new() -> Self {
        Self::with_config(&ShimConfig::default())
    }
    fn with_config(cfg: &ShimConfig) -> Self {
        let mut s = Scenario::grocery();
        s.objects.clear();
        s.robot.start_position = [0.5, 0.0, 0.3];
        let mut sim = SimBackend::new(&s);
        let core = ShimCore::new(cfg, &sim.read_state(0).unwrap());
        Rig { core, sim, now: 0 }
    }
    /// One cycle: read, (command), tick, apply, advance.
    fn cycle(&mut self, c: Option<&Command>) -> (Actuation, Option<Verdict>) {
        let (a, v, _) = self.cycle_with_fault(c, None);
        (a, v)
    }
    /// One cycle while the robot reports `fault`; also whether the core asked to recover.
    fn cycle_with_fault(
        &mut self,
        c: Option<&Command>,
        fault: Option<&str>,
    ) -> (Actuation, Option<Verdict>, bool) {
        let m = self.sim.read_state(0).unwrap();
        let out = self.core.step(
            self.now,
            Inputs {
                measured: &m,
                commands: c.map(std::slice::from_ref).unwrap_or_default(),
                gripper_commands: &[],
                fault,
            },
        );
        let (a, v) = (out.setpoint, out.verdicts.into_iter().next());
        self.sim.apply(&a).unwrap();
        self.sim.advance(0, DT).unwrap();
        self.now += 1000;
        (a, v, out.recover)
    }
    fn ee(&mut self) -> DVec3 {
        self.sim.read_state(0).unwrap().position
    }
}

#[test]
fn ruckig_output_stays_within_every_limit() {
    let l = Limits::FRANKA;
    let mut m = Motion::new(
        DVec3::new(0.5, 0.0, 0.3),
        DQuat::from_xyzw(1.0, 0.0, 0.0, 0.0),
    );
    m.set_limits(&l);
    let targets = [
        (DVec3::new(0.8, 0.4, 0.6), DQuat::from_rotation_z(0.0)),
        (DVec3::new(0.2, -0.5, 0.1), DQuat::from_rotation_x(2.0)),
        (DVec3::new(0.5, 0.0, 0.3), DQuat::from_rotation_y(-1.0)),
    ];
    let (mut v0, mut w0, mut a0) = (DVec3::ZERO, DVec3::ZERO, DVec3::ZERO);
    let mut p0 = m.eq.position;
    let mut steps = 0;
    for (i, (p, q)) in targets.iter().enumerate() {
        m.set_target(*p, *q);
        // Switch targets mid-motion too (the online case).
        let n = if i == 0 { 150 } else { 3000 };
        for _ in 0..n {
            let e = m.step();
            assert!(!m.failed);
            let a = (e.velocity - v0) / DT;
            let j = (a - a0) / DT;
            assert!(
                e.velocity.length() <= l.max_velocity + 1e-9,
                "v {}",
                e.velocity.length()
            );
            assert!(((e.position - p0) / DT).length() <= l.max_velocity + 1e-6);
            assert!(e.angular_velocity.length() <= l.max_rotational_velocity + 1e-9);
            assert!(
                a.length() <= l.max_acceleration * 1.001 + 1e-6,
                "a {}",
                a.length()
            );
            assert!(
                ((e.angular_velocity - w0) / DT).length()
                    <= l.max_rotational_acceleration * 1.001 + 1e-6
            );
            assert!(j.length() <= l.max_jerk * 1.01 + 1e-3, "j {}", j.length());
            (v0, w0, a0, p0) = (e.velocity, e.angular_velocity, a, e.position);
            steps += 1;
        }
    }
    assert!(steps > 6000);
    assert!((m.eq.position - targets[2].0).length() < 1e-9 && m.finished);
    assert!(m.eq.orientation.angle_between(targets[2].1) < 1e-6);
}

#[test]
fn impedance_commands_move_the_equilibrium_smoothly() {
    let mut r = Rig::new();
    let start = r.ee();
    let goal = start + DVec3::new(0.05, 0.0, 0.0);
    let mut prev = start;
    for i in 0..1000 {
        let c = (i % 10 == 0).then(|| cmd(KIND_IMPEDANCE, goal, 1000.0));
        let (a, v) = r.cycle(c.as_ref());
        if let Some(v) = v {
            assert_eq!(v, Verdict::Accepted);
        }
        assert!(
            (a.attractor_position - prev).length() <= 1.7 * DT + 1e-9,
            "the equilibrium never jumps"
        );
        prev = a.attractor_position;
    }
    assert_eq!(r.core.mode(), Mode::Impedance);
    assert!((r.ee() - goal).length() < 2e-3, "tracks: {:?}", r.ee());
    assert!(r.core.counters().commands_accepted == 100);
}

#[test]
fn stale_commands_make_it_hold_where_it_is() {
    let mut r = Rig::new();
    let goal = r.ee() + DVec3::new(0.08, 0.0, 0.0);
    for i in 0..200 {
        let c = (i % 10 == 0).then(|| cmd(KIND_IMPEDANCE, goal, 1000.0));
        r.cycle(c.as_ref());
    }
    assert_eq!(r.core.mode(), Mode::Impedance);
    // The stream stops at t = 0.19 s: 50 ms later (and not before) the shim holds.
    let mut held_at = None;
    for i in 0..200 {
        let before = r.ee();
        let (a, _) = r.cycle(None);
        if r.core.mode() == Mode::Hold && held_at.is_none() {
            held_at = Some(i);
            assert!(
                (a.attractor_position - before).length() < 1e-12,
                "holds where it is"
            );
        }
    }
    let i = held_at.expect("went to hold");
    assert!((39..=42).contains(&i), "held after {i} ms of silence");
    assert_eq!(r.core.counters().stale_holds, 1);
    assert!(r.core.counters().last_rejection.contains("no command"));
    // A fresh command resumes from the hold pose.
    let (_, v) = r.cycle(Some(&cmd(KIND_IMPEDANCE, goal, 1000.0)));
    assert_eq!(v, Some(Verdict::Accepted));
    assert_eq!(r.core.mode(), Mode::Impedance);
}

#[test]
fn releasing_the_deadman_halts_within_one_cycle() {
    let mut r = Rig::new();
    let far = r.ee() + DVec3::new(0.09, 0.0, 0.0);
    for i in 0..150 {
        let c = (i % 10 == 0).then(|| cmd(KIND_IMPEDANCE, far, 3000.0));
        r.cycle(c.as_ref());
    }
    assert!(
        r.sim.read_state(0).unwrap().linear_velocity.length() > 0.1,
        "moving fast"
    );
    let mut halt = cmd(KIND_IMPEDANCE, far, 3000.0);
    halt.deadman = false;
    halt.attractor_position = [f64::NAN; 3]; // even a broken message halts
    let before = r.ee();
    let (a, _) = r.cycle(Some(&halt));
    assert_eq!(r.core.mode(), Mode::Halted);
    assert!(
        (a.attractor_position - before).length() < 1e-12,
        "the same cycle's setpoint pulls nowhere"
    );
    // Commands with the dead-man released keep it halted; it comes to rest near the halt point.
    for i in 0..500 {
        let c = (i % 10 == 0).then(|| {
            let mut c = cmd(KIND_IMPEDANCE, far, 3000.0);
            c.deadman = false;
            c
        });
        let (a, _) = r.cycle(c.as_ref());
        assert!((a.attractor_position - before).length() < 1e-12);
    }
    assert!(r.sim.read_state(0).unwrap().linear_velocity.length() < 1e-3);
    assert!((r.ee() - before).length() < 0.02);
}

#[test]
fn a_released_deadman_before_any_command_holds_the_start_pose() {
    // Nodes starting before the teacher: the first commands say the dead-man is not held.
    let mut r = Rig::new();
    assert_eq!(r.core.mode(), Mode::Idle);
    let start = r.ee();
    let mut c = cmd(KIND_IMPEDANCE, start + DVec3::new(0.09, 0.0, 0.0), 3000.0);
    c.deadman = false;
    for i in 0..300 {
        let (a, v) = r.cycle((i % 10 == 0).then_some(&c));
        assert!((a.attractor_position - start).length() < 1e-9);
        if let Some(v) = v {
            assert_eq!(v, Verdict::Accepted);
        }
    }
    assert_eq!(r.core.mode(), Mode::Halted);
    assert!((r.ee() - start).length() < 1e-3, "held where it started");
    // The dead-man held: commands move it again.
    c.deadman = true;
    r.cycle(Some(&c));
    assert_eq!(r.core.mode(), Mode::Impedance);
}

#[test]
fn invalid_commands_are_rejected_and_counted() {
    let mut r = Rig::new();
    let p = r.ee();
    let mut c = cmd(KIND_IMPEDANCE, p, 600.0);
    c.stiffness_translational[1] = f64::INFINITY;
    assert!(
        matches!(r.cycle(Some(&c)).1, Some(Verdict::Rejected(w)) if w.contains("stiffness_translational"))
    );
    let mut c = cmd(7, p, 600.0);
    c.kind = 7;
    assert!(
        matches!(r.cycle(Some(&c)).1, Some(Verdict::Rejected(w)) if w.contains("unknown kind"))
    );
    let mut c = cmd(KIND_IMPEDANCE, p, 600.0);
    c.attractor_orientation = [0.0; 4];
    assert!(matches!(r.cycle(Some(&c)).1, Some(Verdict::Rejected(w)) if w.contains("quaternion")));
    let c = cmd(KIND_IMPEDANCE, p + DVec3::new(5.0, 0.0, 0.0), 1e9);
    assert!(
        matches!(r.cycle(Some(&c)).1, Some(Verdict::Clamped(w)) if w.contains("workspace") && w.contains("stiffness"))
    );
    let k = r.core.counters();
    assert_eq!(
        (k.commands_rejected, k.commands_clamped, k.commands_accepted),
        (3, 1, 1)
    );
    assert_eq!(r.core.mode(), Mode::Impedance);
}

#[test]
fn compliant_then_go_to_then_hold() {
    let mut r = Rig::new();
    let p0 = r.ee();
    r.sim.world_mut().set_hand_force(DVec3::new(3.0, 0.0, 0.0));
    for i in 0..600 {
        let c = (i % 10 == 0).then(|| cmd(KIND_COMPLIANT, p0, 600.0));
        r.cycle(c.as_ref());
    }
    assert_eq!(r.core.mode(), Mode::Compliant);
    assert!(r.ee().x > p0.x + 0.05, "the hand moved the compliant arm");
    r.sim.world_mut().set_hand_force(DVec3::ZERO);
    // Go-to is a single command: it finishes without a stream and lands on the goal.
    let goal = DVec3::new(0.45, 0.1, 0.35);
    r.cycle(Some(&cmd(KIND_GO_TO, goal, 1500.0)));
    for _ in 0..5000 {
        r.cycle(None);
    }
    assert_eq!(r.core.mode(), Mode::GoTo);
    assert!((r.ee() - goal).length() < 2e-3, "at {:?}", r.ee());
    r.cycle(Some(&cmd(KIND_HOLD, goal, 0.0)));
    assert_eq!(r.core.mode(), Mode::Hold);
}

fn hostile_command() -> impl Strategy<Value = (Command, u8)> {
    let num = prop_oneof![
        4 => -2.0f64..2.0,
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => Just(f64::NEG_INFINITY),
        1 => -1e12f64..1e12,
    ];
    let k = prop_oneof![3 => 0.0f64..5000.0, 1 => -1e6f64..1e9, 1 => Just(f64::NAN)];
    (
        -1i8..6,
        prop::bool::weighted(0.95),
        prop::array::uniform3(num.clone()),
        prop::array::uniform4(num),
        prop::array::uniform3(k.clone()),
        prop::array::uniform3(k),
        0u8..40,
    )
        .prop_map(|(kind, deadman, p, q, kt, kr, gap)| {
            (
                Command {
                    utime: 0,
                    state_utime: 0,
                    kind,
                    deadman,
                    attractor_position: p,
                    attractor_orientation: q,
                    stiffness_translational: kt,
                    stiffness_rotational: kr,
                },
                gap,
            )
        })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    /// Whatever arrives, every setpoint is finite, inside the workspace, within the stiffness,
    /// force and torque limits, and moves no faster than the velocity limit.
    #[test]
    fn no_command_stream_gets_past_the_envelope(stream in prop::collection::vec(hostile_command(), 20..60)) {
        let cfg = ShimConfig::default();
        let e = &cfg.envelope;
        let (lo, hi) = (DVec3::from_array(e.workspace_min), DVec3::from_array(e.workspace_max));
        let mut r = Rig::new();
        let mut prev = r.core.output().attractor_position;
        for (c, gap) in &stream {
            for i in 0..=*gap as usize {
                let m = r.sim.read_state(0).unwrap();
                let (a, _) = r.cycle((i == 0).then_some(c));
                let (p, q) = (a.attractor_position, a.attractor_orientation);
                let (kt, kr) = (a.stiffness_translational, a.stiffness_rotational);
                prop_assert!(p.is_finite() && q.is_finite() && kt.is_finite() && kr.is_finite());
                prop_assert!((q.length() - 1.0).abs() < 1e-9);
                prop_assert!(p.cmpge(lo - 1e-12).all() && p.cmple(hi + 1e-12).all(), "outside the box: {p:?}");
                prop_assert!(kt.cmpge(DVec3::ZERO).all() && kt.max_element() <= e.max_stiffness_translational + 1e-9);
                prop_assert!(kr.cmpge(DVec3::ZERO).all() && kr.max_element() <= e.max_stiffness_rotational + 1e-9);
                prop_assert!((kt * (p - m.position)).length() <= e.max_force + 1e-6);
                // The pull never exceeds that of an attractor at the distance bound.
                prop_assert!((kt * (p - m.position)).length() <= kt.max_element() * e.max_attractor_distance + 1e-6);
                let step = (p - prev).length() / DT;
                // Jumps are allowed only toward the robot (hold / halt anchor on it).
                if r.core.mode() != Mode::Halted && r.core.mode() != Mode::Hold && r.core.mode() != Mode::Compliant {
                    prop_assert!(step <= cfg.limits.max_velocity + 1e-6, "equilibrium at {step} m/s");
                }
                prev = p;
                let s = r.sim.read_state(0).unwrap();
                prop_assert!(s.position.is_finite() && s.linear_velocity.is_finite());
            }
        }
        let k = r.core.counters();
        prop_assert_eq!(
            (k.commands_accepted + k.commands_rejected) as usize,
            stream.len()
        );
    }
}

#[test]
fn a_stream_of_hold_commands_holds_one_pose_under_a_steady_load() {
    let mut r = Rig::new();
    let p0 = r.ee();
    // A steady downward load, as a carried object: the arm sags once, then stays.
    r.sim.world_mut().set_hand_force(DVec3::new(0.0, 0.0, -2.5));
    for i in 0..2000 {
        let c = (i % 10 == 0).then(|| cmd(KIND_HOLD, p0, 0.0));
        r.cycle(c.as_ref());
    }
    assert_eq!(r.core.mode(), Mode::Hold);
    let sag = p0.z - r.ee().z;
    assert!(
        sag > 0.0 && sag < 0.005,
        "sagged {sag} m under 2.5 N: a static offset, not a drift"
    );
}

#[test]
fn a_moving_attractor_stream_is_followed_at_its_own_speed_within_the_limits() {
    let mut r = Rig::new();
    let start = r.ee();
    let lim = ShimConfig::default().limits;
    let per_axis_acc = lim.max_acceleration / 3f64.sqrt();
    // The attractor leads the robot by 3 cm and moves at 0.6 m/s along y, 100 Hz.
    let speed = 0.6;
    let mut eq = Vec::new();
    for i in 0..600 {
        let c = (i % 10 == 0).then(|| {
            let mut c = cmd(
                KIND_IMPEDANCE,
                start + DVec3::Y * (0.03 + speed * i as f64 * 1e-3),
                2000.0,
            );
            c.utime = i * 1000;
            c
        });
        let (a, _) = r.cycle(c.as_ref());
        eq.push(a.attractor_position);
    }
    let v: Vec<f64> = eq.windows(2).map(|w| (w[1].y - w[0].y) / DT).collect();
    let late = &v[400..];
    let mean = late.iter().sum::<f64>() / late.len() as f64;
    assert!(
        (mean - speed).abs() < 0.05,
        "the equilibrium moves at {mean} m/s, the stream at {speed}"
    );
    let acc: Vec<f64> = v.windows(2).map(|w| ((w[1] - w[0]) / DT).abs()).collect();
    let (at, worst) = acc
        .iter()
        .enumerate()
        .fold((0, 0.0f64), |b, (i, &a)| if a > b.1 { (i, a) } else { b });
    let near = &v[at.saturating_sub(3)..(at + 4).min(v.len())];
    assert!(
        worst <= per_axis_acc * 1.01,
        "acceleration {worst} > {per_axis_acc} at cycle {at}: {near:?}"
    );
    // When the stream stops, the equilibrium brakes to rest instead of stopping dead.
    let before_stop = *v.last().unwrap();
    let (a1, _) = r.cycle(None);
    let (a2, _) = r.cycle(None);
    let v_after = (a2.attractor_position.y - a1.attractor_position.y) / DT;
    assert!(
        before_stop > 0.3 && v_after > 0.3,
        "still moving right after the last setpoint: {v_after}"
    );
}

/// The swing (max − min of x, m) over the last second of a 4 s stream that is a feedback law, as
/// the policy's is: every 10 ms the attractor is recomputed from the measured pose, pulling
/// towards an end point 5 cm ahead with the gain of a large γ at the end of a taught motion
/// (slope 3.5), held within the 4 cm bound by raising the stiffness (up to 2000 N/m), as the
/// policy's force-to-impedance rule does.
fn swing_under_high_gain_feedback(limits: Limits) -> f64 {
    let cfg = ShimConfig {
        limits,
        ..ShimConfig::default()
    };
    let mut r = Rig::with_config(&cfg);
    let end = r.ee() + DVec3::X * 0.05;
    let (gain, k0, bound, k_max) = (3.5, 600.0, 0.04, 2000.0);
    let mut xs = Vec::new();
    for i in 0..4000 {
        let c = (i % 10 == 0).then(|| {
            let x = r.ee();
            let want = -gain * (x.x - end.x);
            let (d, k) = if (k0 * want).abs() > k0 * bound {
                (bound.copysign(want), (k0 * want.abs() / bound).min(k_max))
            } else {
                (want, k0)
            };
            let mut c = cmd(KIND_IMPEDANCE, DVec3::new(x.x + d, end.y, end.z), k0);
            c.stiffness_translational[0] = k;
            c.utime = i * 1000;
            c
        });
        r.cycle(c.as_ref());
        xs.push(r.ee().x);
    }
    let late = &xs[3000..];
    let (lo, hi) = late
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    hi - lo
}

#[test]
fn a_high_gain_feedback_stream_comes_to_rest() {
    let swing = swing_under_high_gain_feedback(ShimConfig::default().limits);
    assert!(
        swing < 0.002,
        "still swinging {swing} m about the end point"
    );
    // Why tracking gets more acceleration than Franka's motion generators: at 13 m/s² the
    // equilibrium lags the stream and the same law swings about the end point for ever.
    let swing = swing_under_high_gain_feedback(Limits::FRANKA);
    assert!(swing > 0.01, "Franka's limits: swing {swing} m");
}

/// Commands over a real network do not arrive every 10 ms: a stream moving at 0.2 m/s, sent at
/// 8–14 ms intervals with a 25 ms gap every 25th, is followed at its own speed, and the spring's
/// force changes by at most 1 kN/s (the scale of libfranka's torque-rate limit at the joints).
/// Measured: 299 N/s with the tracking limits, 235 N/s with Franka's.
#[test]
fn a_jittered_stream_is_followed_without_force_jumps() {
    let mut r = Rig::new();
    let start = r.ee();
    let speed = 0.2;
    let (mut next, mut k) = (0i64, 0u64);
    let (mut eq, mut force_rate) = (Vec::new(), Vec::new());
    let mut last_force: Option<f64> = None;
    for i in 0..3000i64 {
        let c = (i == next).then(|| {
            k += 1;
            next = i + if k % 25 == 0 {
                25
            } else {
                8 + ((k * 7919) % 7) as i64
            };
            let p = start + DVec3::Y * (0.03 + speed * i as f64 * 1e-3);
            let mut c = cmd(KIND_IMPEDANCE, p, 1000.0);
            c.utime = i * 1000;
            c
        });
        let m = r.sim.read_state(0).unwrap();
        let (a, _) = r.cycle(c.as_ref());
        eq.push(a.attractor_position.y);
        let f = a.stiffness_translational.y * (a.attractor_position.y - m.position.y);
        if let Some(l) = last_force {
            force_rate.push(((f - l) / DT).abs());
        }
        last_force = Some(f);
    }
    let mean = (eq[2500] - eq[500]) / (2000.0 * DT);
    assert!((mean - speed).abs() < 0.01, "followed at {mean} m/s");
    let worst = force_rate[500..].iter().fold(0.0f64, |a, &b| a.max(b));
    assert!(worst < 1000.0, "force rate {worst} N/s");
}

/// A go-to sent while the equilibrium tracks a fast stream: it brakes under the tracking limits
/// it was moving with (a few millimetres), then keeps to the go-to limits all the way, instead
/// of running on towards the workspace wall while slowing at the go-to acceleration.
#[test]
fn a_go_to_during_fast_tracking_brakes_then_keeps_to_the_go_to_limits() {
    let cfg = ShimConfig::default();
    let mut r = Rig::with_config(&cfg);
    let far = DVec3::new(0.85, -0.30, 0.25);
    let mut eq = Vec::new();
    for i in 0..300 {
        let c = (i % 10 == 0).then(|| {
            let mut c = cmd(KIND_IMPEDANCE, far, 2000.0);
            c.utime = i * 1000;
            c
        });
        eq.push(r.cycle(c.as_ref()).0.attractor_position);
    }
    let at_switch = *eq.last().unwrap();
    let v_switch = (eq[299] - eq[298]) / DT;
    assert!(
        v_switch.x > 0.5,
        "tracking fast before the go-to: {v_switch}"
    );
    let home = DVec3::new(0.35, -0.30, 0.25);
    let mut after = Vec::new();
    for i in 300..4300 {
        let c = (i % 10 == 0).then(|| {
            let mut c = cmd(KIND_GO_TO, home, 1000.0);
            c.utime = i * 1000;
            c
        });
        after.push(r.cycle(c.as_ref()).0.attractor_position);
    }
    let max_x = after.iter().map(|p| p.x).fold(f64::MIN, f64::max);
    assert!(
        max_x - at_switch.x < 0.02,
        "ran on {} mm past the switch",
        (max_x - at_switch.x) * 1e3
    );
    let speeds: Vec<f64> = after
        .windows(2)
        .map(|w| (w[1] - w[0]).length() / DT)
        .collect();
    // The brake takes v/a of the tracking limits (about 15 ms); from 50 ms on, go-to limits.
    let go_to_max = cfg.go_to_limits.max_velocity * 1.01;
    let worst = speeds[50..].iter().copied().fold(0.0, f64::max);
    assert!(
        worst <= go_to_max,
        "{worst} m/s after the brake, go-to limit {go_to_max}"
    );
    let end = *after.last().unwrap();
    assert!(end.distance(home) < 1e-3, "reached {end}, sent {home}");
}

/// One stretch of a valid command stream: a kind, a target and how long it is sent, ms.
fn segment() -> impl Strategy<Value = (i8, [f64; 3], u16)> {
    (
        prop_oneof![
            4 => Just(KIND_IMPEDANCE),
            3 => Just(KIND_GO_TO),
            1 => Just(KIND_HOLD),
            1 => Just(KIND_COMPLIANT)
        ],
        (0.2f64..0.8, -0.5f64..0.5, 0.05f64..0.6),
        20u16..400,
    )
        .prop_map(|(kind, (x, y, z), ms)| (kind, [x, y, z], ms))
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    /// Across every switch between modes the equilibrium keeps to the limits: never faster or
    /// harder than tracking allows, and in a go-to, once braked from the motion it came with,
    /// never faster than the go-to's own velocity limit.
    #[test]
    fn every_mode_switch_keeps_the_equilibrium_within_its_limits(stream in prop::collection::vec(segment(), 3..12)) {
        let cfg = ShimConfig::default();
        let (track, go_to) = (&cfg.limits, &cfg.go_to_limits);
        let per_axis_acc = track.max_acceleration / 3f64.sqrt();
        let mut r = Rig::new();
        let mut prev: Option<(DVec3, DVec3, Mode)> = None;
        let mut t = 0i64;
        for (kind, target, ms) in &stream {
            let mut since_switch = 0u32;
            let v_at_switch = prev.map_or(0.0, |(_, v, _)| v.length());
            for i in 0..*ms as i64 {
                let c = (i % 10 == 0).then(|| {
                    let mut c = cmd(*kind, DVec3::from_array(*target), 1500.0);
                    c.utime = t;
                    c
                });
                let (a, _) = r.cycle(c.as_ref());
                t += 1000;
                since_switch += 1;
                let p = a.attractor_position;
                let mode = r.core.mode();
                if let Some((p0, v0, m0)) = prev {
                    let v = (p - p0) / DT;
                    let moving = |m: Mode| matches!(m, Mode::Impedance | Mode::GoTo);
                    if moving(mode) && moving(m0) {
                        prop_assert!(v.length() <= track.max_velocity + 1e-6, "{} m/s in {mode:?}", v.length());
                        let acc = (v - v0) / DT;
                        prop_assert!(acc.abs().max_element() <= per_axis_acc * 1.01, "{acc} m/s² in {mode:?}");
                    }
                    // Braking from the switch's speed takes v/a plus the jerk ramps; allow 60 ms.
                    let braked = since_switch as f64 * DT > v_at_switch / per_axis_acc + 0.06;
                    if mode == Mode::GoTo && m0 == Mode::GoTo && braked {
                        prop_assert!(v.length() <= go_to.max_velocity * 1.01, "go-to at {} m/s", v.length());
                    }
                    prev = Some((p, v, mode));
                } else {
                    prev = Some((p, DVec3::ZERO, mode));
                }
            }
        }
    }
}

/// A gripper command repeating the last one's sequence (sent again by a scheduler that did not
/// see it taken, or duplicated by the network) is not passed on: the hand would restart it.
#[test]
fn a_repeated_gripper_sequence_is_not_restarted() {
    use fluentpick_msgs::fluentpick::GripperCommand as Msg;
    let mut r = Rig::new();
    let grasp = |sequence| Msg {
        utime: 0,
        sequence,
        action: Msg::ACTION_GRASP,
        width: 0.0,
        speed: 0.1,
        force: 5.0,
        epsilon_inner: 0.005,
        epsilon_outer: 0.08,
    };
    let m = r.sim.read_state(0).unwrap();
    let out = r.core.step(
        0,
        Inputs {
            measured: &m,
            commands: &[],
            gripper_commands: &[grasp(5), grasp(5), grasp(6), grasp(6)],
            fault: None,
        },
    );
    let passed: Vec<i32> = out.gripper.iter().map(|(s, _)| *s).collect();
    assert_eq!(passed, [5, 6]);
    assert_eq!(r.core.counters().gripper_repeats, 2);
}

#[test]
fn a_robot_fault_holds_refuses_motion_and_recovers_only_on_command() {
    let mut r = Rig::new();
    let p0 = r.ee();
    for _ in 0..20 {
        r.cycle(Some(&cmd(
            KIND_IMPEDANCE,
            p0 + DVec3::new(0.05, 0.0, 0.0),
            800.0,
        )));
    }
    assert_eq!(r.core.mode(), Mode::Impedance);
    let reflex = "reflex cartesian_reflex: motion aborted by reflex";
    let (a, _, _) = r.cycle_with_fault(None, Some(reflex));
    assert_eq!(r.core.mode(), Mode::Fault);
    assert_eq!(
        r.core.counters().last_rejection,
        format!("robot fault: {reflex}")
    );
    assert!(
        (a.attractor_position - r.ee()).length() < 2e-3,
        "a fault holds where the robot is"
    );
    // Motion commands are refused, naming the fault; a released dead-man changes nothing.
    let (_, v, _) = r.cycle_with_fault(
        Some(&cmd(KIND_IMPEDANCE, p0 + DVec3::new(0.05, 0.0, 0.0), 800.0)),
        Some(reflex),
    );
    assert!(
        matches!(&v, Some(Verdict::Rejected(why)) if why.contains("send RECOVER")),
        "{v:?}"
    );
    let mut released = cmd(KIND_HOLD, p0, 0.0);
    released.deadman = false;
    r.cycle_with_fault(Some(&released), Some(reflex));
    assert_eq!(r.core.mode(), Mode::Fault);
    // RECOVER is passed on once; the robot's fault clearing ends the mode, holding.
    let (_, v, recover) = r.cycle_with_fault(Some(&cmd(KIND_RECOVER, p0, 0.0)), Some(reflex));
    assert_eq!((v, recover), (Some(Verdict::Accepted), true));
    let (_, _, again) = r.cycle_with_fault(None, Some(reflex));
    assert!(!again);
    r.cycle_with_fault(None, None);
    assert_eq!(r.core.mode(), Mode::Hold);
    // Outside a fault RECOVER does nothing.
    let (_, v, recover) = r.cycle_with_fault(Some(&cmd(KIND_RECOVER, p0, 0.0)), None);
    assert_eq!(
        (v, recover, r.core.mode()),
        (Some(Verdict::Accepted), false, Mode::Hold)
    );
    r.cycle(Some(&cmd(KIND_IMPEDANCE, p0, 800.0)));
    assert_eq!(r.core.mode(), Mode::Impedance);
}
