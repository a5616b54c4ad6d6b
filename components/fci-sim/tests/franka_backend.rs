//! The franka backend against the simulated FCI robot: what goes over the wire at connect, how
//! it follows the shim's equilibria, and the faults a real robot has. One robot at a time: each
//! test holds [`serial`], so the 1 kHz threads of two tests never share the two cores.

use std::sync::{Mutex, MutexGuard};
use std::time::{Duration, Instant};

use fluentpick_fci_sim::{
    GripperEventKind, SimGripper, SimGripperConfig, SimRobot, SimRobotConfig, StateFaults,
    WireEventKind,
};
use fluentpick_robot::{EeState, GripperCommand, RobotBackend};
use fluentpick_shim::config::RealtimeMode;
use fluentpick_shim::core::{KIND_COMPLIANT, KIND_IMPEDANCE, KIND_RECOVER};
use fluentpick_shim::franka::config::FrankaConfig;
use fluentpick_shim::franka::{FrankaBackend, FrankaRsIo};
use fluentpick_shim::{Command, Inputs, Mode, ShimConfig, ShimCore, Verdict};
use glam::{DQuat, DVec3};

fn serial() -> MutexGuard<'static, ()> {
    static ONE: Mutex<()> = Mutex::new(());
    ONE.lock().unwrap_or_else(|e| e.into_inner())
}

struct Lab {
    robot: SimRobot,
    hand: SimGripper,
    shim: ShimConfig,
}

impl Lab {
    fn start(robot: SimRobotConfig) -> Lab {
        let robot = SimRobot::start(robot).expect("the simulated robot starts");
        let hand = SimGripper::start(SimGripperConfig::default()).expect("the simulated hand");
        let shim = ShimConfig {
            franka: FrankaConfig {
                address: robot.address(),
                gripper_address: hand.address(),
                realtime: RealtimeMode::Ignore,
                ..FrankaConfig::default()
            },
            ..ShimConfig::default()
        };
        Lab { robot, hand, shim }
    }
    fn connect(&self) -> Result<FrankaBackend<FrankaRsIo>, String> {
        let e = &self.shim.envelope;
        let io = FrankaRsIo::connect(
            &self.shim.franka,
            (e.hold_stiffness_translational, e.hold_stiffness_rotational),
        )?;
        Ok(FrankaBackend::new(io, self.shim.franka.link_timeout_ms))
    }
    fn events(&self) -> Vec<WireEventKind> {
        self.robot.events().into_iter().map(|e| e.kind).collect()
    }
}

/// The robot connected, the shim's core over it holding the start for 100 ms.
fn holding(robot: SimRobotConfig) -> (Lab, Shim<FrankaBackend<FrankaRsIo>>) {
    let lab = Lab::start(robot);
    let mut shim = Shim::new(&lab.shim, lab.connect().unwrap(), true);
    shim.run(0.1, |_, _| None);
    (lab, shim)
}

/// One cycle's record.
#[derive(Debug, Clone)]
struct Cycle {
    t_s: f64,
    state: EeState,
    mode: Mode,
    last_rejection: String,
    verdict: Option<Verdict>,
}

/// The shim's core over a backend, one cycle per millisecond: on wall time for the robot, in
/// lockstep (advancing the backend) for the simulator.
struct Shim<B: RobotBackend> {
    core: ShimCore,
    backend: B,
    live: bool,
    /// Time since the start: the wall clock's on the robot, simulated on the simulator.
    t_s: f64,
    next_command_s: f64,
    log: Vec<Cycle>,
}

impl<B: RobotBackend> Shim<B> {
    fn new(cfg: &ShimConfig, mut backend: B, live: bool) -> Self {
        let start = backend.read_state(fluentpick_lcm::now_utime()).unwrap();
        Shim {
            core: ShimCore::new(cfg, &start),
            backend,
            live,
            t_s: 0.0,
            next_command_s: 0.0,
            log: Vec::new(),
        }
    }
    /// Runs `seconds`, a cycle every millisecond (a late cycle is not made up, as the live
    /// runner does); `command(t, measured)` is asked for a FRANKA_COMMAND at 100 Hz, the
    /// attractor's rate.
    fn run(&mut self, seconds: f64, mut command: impl FnMut(f64, &EeState) -> Option<Command>) {
        let begin = Instant::now();
        let t0 = self.t_s;
        let mut k = 0u64;
        while self.t_s - t0 < seconds - 1e-9 {
            if self.live {
                let due = begin + Duration::from_millis(k);
                while Instant::now() < due {
                    std::thread::sleep(Duration::from_micros(100));
                }
                let elapsed = begin.elapsed();
                k = elapsed.as_millis() as u64 + 1;
                self.t_s = t0 + elapsed.as_secs_f64();
            }
            let now = if self.live {
                fluentpick_lcm::now_utime()
            } else {
                (self.t_s * 1e6).round() as i64
            };
            let m = self.backend.read_state(now).unwrap();
            let fault = self.backend.fault();
            let c = if self.t_s >= self.next_command_s - 1e-9 {
                self.next_command_s += 0.01;
                command(self.t_s, &m)
            } else {
                None
            };
            let out = self.core.step(
                now,
                Inputs {
                    measured: &m,
                    commands: c.as_slice(),
                    gripper_commands: &[],
                    fault: fault.as_deref(),
                },
            );
            if out.recover {
                self.backend.recover().unwrap();
            }
            self.backend.apply(&out.setpoint).unwrap();
            if !self.live {
                self.backend.advance(now, 0.001).unwrap();
            }
            self.log.push(Cycle {
                t_s: self.t_s,
                state: m,
                mode: self.core.mode(),
                last_rejection: self.core.counters().last_rejection.clone(),
                verdict: out.verdicts.into_iter().next(),
            });
            if !self.live {
                self.t_s += 0.001;
            }
        }
    }
    /// The cycle at `t` (the last one at or before it).
    fn at(&self, t: f64) -> &Cycle {
        let i = self.log.partition_point(|c| c.t_s <= t);
        &self.log[i.saturating_sub(1)]
    }
    fn last(&self) -> &Cycle {
        self.log.last().expect("a cycle ran")
    }
}

fn command(kind: i8, p: DVec3, q: DQuat, k: f64) -> Command {
    Command {
        utime: fluentpick_lcm::now_utime(),
        state_utime: 0,
        kind,
        deadman: true,
        attractor_position: p.to_array(),
        attractor_orientation: [q.w, q.x, q.y, q.z],
        stiffness_translational: [k; 3],
        stiffness_rotational: [30.0; 3],
    }
}

#[test]
fn connect_configures_the_robot_and_a_stop_finishes_the_motion() {
    let _one = serial();
    let lab = Lab::start(SimRobotConfig::default());
    let mut backend = lab.connect().expect("connects");
    let ev = lab.events();
    let c = &lab.shim.franka.collision;
    assert!(
        ev.contains(&WireEventKind::CollisionBehavior {
            lower_torque_acc: c.lower_torque,
            upper_torque_acc: c.upper_torque,
            lower_torque_nom: c.lower_torque,
            upper_torque_nom: c.upper_torque,
            lower_force_acc: c.lower_force,
            upper_force_acc: c.upper_force,
            lower_force_nom: c.lower_force,
            upper_force_nom: c.upper_force,
        }),
        "{ev:?}"
    );
    let l = &lab.shim.franka.load;
    assert!(ev.contains(&WireEventKind::Load {
        mass: l.mass,
        f_x_cload: l.center_of_mass,
        inertia: l.inertia,
    }));
    let configured = ev
        .iter()
        .position(|e| matches!(e, WireEventKind::Load { .. }))
        .unwrap();
    let started = ev
        .iter()
        .position(|e| {
            matches!(
                e,
                WireEventKind::MoveStarted {
                    controller_mode: 2,
                    ..
                }
            )
        })
        .expect("a torque loop with the external controller");
    assert!(configured < started, "configured before the motion: {ev:?}");

    // Holding for a while: the arm stays, no reflex.
    let p0 = lab.robot.ee_pose();
    let mut shim = Shim::new(&lab.shim, backend, true);
    shim.run(0.3, |_, _| None);
    let p1 = lab.robot.ee_pose();
    let drift = DVec3::new(p1[12] - p0[12], p1[13] - p0[13], p1[14] - p0[14]).length();
    assert!(drift < 2e-3, "held within 2 mm, drifted {drift} m");
    backend = shim.backend;
    backend.shutdown().unwrap();
    let ev = lab.events();
    let finished = ev
        .iter()
        .position(|e| *e == WireEventKind::MotionFinished)
        .unwrap_or_else(|| panic!("the motion ends with the finished flag: {ev:?}"));
    assert!(
        !ev.iter()
            .any(|e| matches!(e, WireEventKind::Reflex { .. } | WireEventKind::Preempted)),
        "{ev:?}"
    );
    assert!(
        !ev[..finished].contains(&WireEventKind::StreamStopped),
        "the motion is finished before the stream stops: {ev:?}"
    );
    drop(backend);
}

#[test]
fn a_robot_whose_end_effector_is_not_the_hand_is_refused() {
    let _one = serial();
    let flange = SimRobotConfig {
        f_t_ee: [
            1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0,
        ],
        ..SimRobotConfig::default()
    };
    let lab = Lab::start(flange);
    let why = lab.connect().expect_err("a flange is not the hand");
    assert!(why.contains("F_T_EE") && why.contains("Desk"), "{why}");
    assert!(
        !lab.events()
            .iter()
            .any(|e| matches!(e, WireEventKind::MoveStarted { .. })),
        "no motion starts on a refused robot"
    );
}

/// A step of the attractor 8 cm along y (stiffness 2000 N/m), streamed at 100 Hz for
/// `seconds`, from where the arm started.
fn step_along_y(shim: &mut Shim<impl RobotBackend>, seconds: f64) -> DVec3 {
    let start = shim
        .log
        .first()
        .map(|c| c.state)
        .unwrap_or_else(|| shim.backend.read_state(0).unwrap());
    let target = start.position + DVec3::new(0.0, 0.08, 0.0);
    let q = start.orientation;
    shim.run(seconds, |_, _| {
        Some(command(KIND_IMPEDANCE, target, q, 2000.0))
    });
    target
}

/// How long after `from` the path first comes within `d` of `target`.
fn reach_time(log: &[Cycle], from: f64, target: DVec3, d: f64) -> Option<f64> {
    log.iter()
        .filter(|c| c.t_s >= from)
        .find(|c| (c.state.position - target).length() < d)
        .map(|c| c.t_s - from)
}

#[test]
fn the_arm_follows_the_shims_equilibrium_as_the_simulator_does() {
    let _one = serial();
    let lab = Lab::start(SimRobotConfig::default());
    let mut robot = Shim::new(&lab.shim, lab.connect().unwrap(), true);
    robot.run(0.1, |_, _| None);
    let start = robot.last().state;
    let robot_step = robot.t_s;
    let target = step_along_y(&mut robot, 1.2);

    // The built-in simulator from the same pose, through the same core and commands.
    let mut scenario = fluentpick_sim::Scenario::grocery();
    scenario.objects.clear();
    let q = start.orientation;
    scenario.robot.start_position = start.position.to_array();
    scenario.robot.start_orientation = [q.w, q.x, q.y, q.z];
    let mut sim = Shim::new(&lab.shim, fluentpick_sim::SimBackend::new(&scenario), false);
    sim.run(0.1, |_, _| None);
    let sim_step = sim.t_s;
    step_along_y(&mut sim, 1.2);

    let (tr, ts) = (
        reach_time(&robot.log, robot_step, target, 0.008).expect("the robot gets within 8 mm"),
        reach_time(&sim.log, sim_step, target, 0.008).expect("the simulator gets within 8 mm"),
    );
    let end = robot.last().state.position;
    let apart = sim
        .log
        .iter()
        .filter(|c| c.t_s >= sim_step)
        .map(|c| {
            let on_robot = robot.at(robot_step + (c.t_s - sim_step));
            (on_robot.state.position - c.state.position).length()
        })
        .fold(0.0, f64::max);
    let peak = robot
        .log
        .iter()
        .map(|c| c.state.linear_velocity.length())
        .fold(0.0, f64::max);
    eprintln!(
        "within 8 mm: robot {tr:.3} s, simulator {ts:.3} s; paths at most {apart:.4} m apart; \
         peak {peak:.2} m/s"
    );
    assert!(
        (end - target).length() < 3e-3,
        "the robot settles at {end}, target {target}"
    );
    // The same motion at the same pace: arrival within 60 ms of each other, and the paths,
    // millisecond by millisecond from the step, within 3.5 cm (the Panda's apparent mass of a
    // few kg starts a little later than the simulator's 1 kg under the same spring).
    assert!(
        (tr - ts).abs() < 0.06,
        "robot {tr:.3} s, simulator {ts:.3} s"
    );
    assert!(apart < 0.035, "the paths were {apart} m apart");
    assert!(peak > 0.3, "a fast step, peak {peak} m/s");

    // On the wire: the torque never changed faster than 1 N m per millisecond.
    let taus = lab.robot.torques();
    // Per state the command answers: a state the client skipped (a late cycle) allows the
    // limit once for each millisecond.
    let worst = taus
        .windows(2)
        .map(|w| {
            let ms = w[1].0.saturating_sub(w[0].0).max(1) as f64;
            (0..7)
                .map(|j| (w[1].1[j] - w[0].1[j]).abs() / ms)
                .fold(0.0, f64::max)
        })
        .fold(0.0, f64::max);
    eprintln!(
        "largest torque step on the wire: {worst:.3} N m in 1 ms ({} commands)",
        taus.len()
    );
    assert!(worst <= 1.0 + 1e-6, "torque rate {worst} N m per ms");
}

#[test]
fn a_reflex_mid_motion_is_a_fault_until_recovered_on_command() {
    let _one = serial();
    let (lab, mut shim) = holding(SimRobotConfig::default());
    let start = shim.last().state;
    let target = start.position + DVec3::new(0.0, 0.08, 0.0);
    let q = start.orientation;
    let go = |_: f64, _: &EeState| Some(command(KIND_IMPEDANCE, target, q, 2000.0));
    shim.run(0.03, go);
    lab.robot.inject_reflex("cartesian_reflex");
    shim.run(0.2, go);
    let c = shim.last().clone();
    assert_eq!(c.mode, Mode::Fault);
    assert!(
        c.last_rejection.contains("cartesian_reflex"),
        "the reason is on the bus: {:?}",
        c.last_rejection
    );
    let refused = shim
        .log
        .iter()
        .rev()
        .take(150)
        .filter_map(|c| c.verdict.clone())
        .next();
    assert!(
        matches!(&refused, Some(Verdict::Rejected(w)) if w.contains("send RECOVER")),
        "{refused:?}"
    );
    let at_fault = lab.robot.ee_pose();

    // RECOVER: the robot recovers, the torque loop starts again holding where the arm is.
    let mut sent = false;
    shim.run(0.4, |_, m| {
        (!std::mem::replace(&mut sent, true))
            .then(|| command(KIND_RECOVER, m.position, m.orientation, 0.0))
    });
    assert_eq!(shim.last().mode, Mode::Hold);
    let ev = lab.events();
    let recovered = ev
        .iter()
        .position(|e| *e == WireEventKind::Recovery)
        .expect("recovered");
    assert!(
        ev[recovered..]
            .iter()
            .any(|e| matches!(e, WireEventKind::MoveStarted { .. })),
        "{ev:?}"
    );
    let now = lab.robot.ee_pose();
    let jump = DVec3::new(
        now[12] - at_fault[12],
        now[13] - at_fault[13],
        now[14] - at_fault[14],
    );
    assert!(jump.length() < 5e-3, "no jump after recovery: {jump}");
    // ... and follows commands again.
    shim.run(0.8, go);
    assert!((shim.last().state.position - target).length() < 0.01);
    // A RECOVER asked for while nothing was wrong does not recover the next reflex.
    shim.backend.recover().unwrap();
    lab.robot.inject_reflex("joint_reflex");
    shim.run(0.3, go);
    assert_eq!(
        shim.last().mode,
        Mode::Fault,
        "{}",
        shim.last().last_rejection
    );
}

#[test]
fn a_dropped_link_is_a_fault_within_the_link_timeout_and_recovers_by_connecting_anew() {
    let _one = serial();
    let (lab, mut shim) = holding(SimRobotConfig::default());
    // The link drops while the arm moves: it stops beyond the last state the shim saw.
    step_along_y(&mut shim, 0.06);
    let dropped = shim.t_s;
    lab.robot.drop_link();
    shim.run(0.12, |_, _| None);
    let first = shim
        .log
        .iter()
        .find(|c| c.mode == Mode::Fault)
        .map(|c| (c.t_s - dropped) * 1e3)
        .expect("a fault within 120 ms");
    eprintln!("the lost link was a fault {first:.0} ms after it dropped");
    assert!(first <= 80.0, "seen {first:.0} ms after the link dropped");
    // Seen by the backend's clock on the states, or by franka-rs on the closed connection.
    let why = &shim.last().last_rejection;
    assert!(
        why.contains("no robot state") || why.contains("closed connection"),
        "{why}"
    );
    // franka-rs gives up on the connection; RECOVER connects anew and the arm holds again.
    let waited = Instant::now();
    while !shim.last().last_rejection.contains("libfranka") {
        assert!(
            waited.elapsed() < Duration::from_secs(3),
            "{}",
            shim.last().last_rejection
        );
        shim.run(0.05, |_, _| None);
    }
    let at_recovery = position_of(&lab.robot.ee_pose());
    let mut sent = false;
    shim.run(1.0, |_, m| {
        (!std::mem::replace(&mut sent, true))
            .then(|| command(KIND_RECOVER, m.position, m.orientation, 0.0))
    });
    assert_eq!(
        shim.last().mode,
        Mode::Hold,
        "{}",
        shim.last().last_rejection
    );
    // It holds where the arm stopped, not where the shim last saw it before the link went.
    let jump = (position_of(&lab.robot.ee_pose()) - at_recovery).length();
    eprintln!("after reconnecting, the arm moved {jump:.4} m");
    assert!(jump < 3e-3, "the arm moved {jump} m after the recovery");
    let sessions = lab
        .events()
        .iter()
        .filter(|e| matches!(e, WireEventKind::Connected { .. }))
        .count();
    assert_eq!(sessions, 2, "connected anew");
    let t = Instant::now();
    shim.backend.shutdown().ok();
    assert!(
        t.elapsed() < Duration::from_secs(3),
        "shutdown took {:?}",
        t.elapsed()
    );
}

#[test]
fn late_and_lost_state_packets_are_ridden_out() {
    let _one = serial();
    let (lab, mut shim) = holding(SimRobotConfig::default());
    let p0 = shim.last().state.position;
    lab.robot.set_state_faults(StateFaults {
        drop_every: 7,
        delay_every: 5,
        delay_ms: 2,
    });
    shim.run(1.0, |_, _| None);
    assert!(shim.log.iter().all(|c| c.mode != Mode::Fault), "no fault");
    assert!((shim.last().state.position - p0).length() < 2e-3);
    assert!(
        !lab.events()
            .iter()
            .any(|e| matches!(e, WireEventKind::Reflex { .. })),
        "{:?}",
        lab.events()
    );
}

#[test]
fn velocity_and_wrench_are_measured_with_the_bus_conventions_under_clock_skew() {
    let _one = serial();
    let (lab, mut shim) = holding(SimRobotConfig {
        clock_skew_ppm: 200.0,
        ..SimRobotConfig::default()
    });
    // Compliant, and a person pushes the hand with 5 N along +x.
    lab.robot.set_external_force([5.0, 0.0, 0.0]);
    shim.run(0.4, |_, m| {
        Some(command(KIND_COMPLIANT, m.position, m.orientation, 0.0))
    });
    let moving = &shim.log[200..];
    let f = moving.last().unwrap().state.external_force;
    assert!(
        (f.x - 5.0).abs() < 0.5 && f.y.abs() < 0.5,
        "the push as it acts on the hand: {f}"
    );
    let dx = moving.last().unwrap().state.position.x - moving[0].state.position.x;
    assert!(
        dx > 0.005,
        "the compliant arm moves the way it is pushed: {dx} m"
    );
    // The measured velocity changes smoothly; differences of polled poses would read 0 for a
    // repeated state and 2v for a skipped one.
    let v: Vec<f64> = moving.iter().map(|c| c.state.linear_velocity.x).collect();
    let worst = v
        .windows(2)
        .map(|w| (w[1] - w[0]).abs())
        .fold(0.0, f64::max);
    let mean = v.iter().sum::<f64>() / v.len() as f64;
    assert!(mean > 0.01, "moving at {mean} m/s");
    eprintln!("velocity: mean {mean:.3} m/s, largest step between cycles {worst:.4} m/s");
    assert!(
        worst < 0.2 * mean.max(0.05),
        "a velocity jump of {worst} m/s at {mean} m/s"
    );
    let polled: Vec<f64> = moving
        .windows(2)
        .map(|w| (w[1].state.position.x - w[0].state.position.x) / 0.001)
        .collect();
    let off = polled
        .iter()
        .filter(|p| (*p - mean).abs() > 0.5 * mean)
        .count();
    eprintln!(
        "pose differences off by more than half the speed: {off} of {}",
        polled.len()
    );
}

#[test]
fn a_gripper_stop_during_a_grasp_reaches_the_hand_at_once() {
    let _one = serial();
    let lab = Lab::start(SimRobotConfig::default());
    let mut backend = lab.connect().unwrap();
    let t0 = fluentpick_lcm::now_utime();
    backend.read_state(t0).unwrap();
    let w0 = backend.gripper_state().unwrap().width;
    backend
        .gripper_command(1, &GripperCommand::grasp(0.0, 0.05, 20.0))
        .unwrap();
    let mut widths = Vec::new();
    let begin = Instant::now();
    while begin.elapsed() < Duration::from_millis(300) {
        backend.read_state(fluentpick_lcm::now_utime()).unwrap();
        widths.push(backend.gripper_state().unwrap().width);
        std::thread::sleep(Duration::from_millis(1));
    }
    let g = backend.gripper_state().unwrap();
    assert!(g.busy && g.width < w0 - 0.005, "closing: {g:?}");
    assert!(
        g.motion_start_utime > 0,
        "the start is seen while the fingers move"
    );
    let mut distinct = widths.clone();
    distinct.dedup();
    assert!(
        distinct.len() > 10,
        "the width is read while moving: {} values",
        distinct.len()
    );

    let stops_before = count_stops(&lab.hand);
    let sent = Instant::now();
    backend
        .gripper_command(
            2,
            &GripperCommand {
                action: fluentpick_robot::GripperAction::Stop,
                width: 0.0,
                speed: 0.0,
                force: 0.0,
            },
        )
        .unwrap();
    while count_stops(&lab.hand) == stops_before {
        assert!(
            sent.elapsed() < Duration::from_millis(500),
            "no Stop reached the hand"
        );
        std::thread::yield_now();
    }
    let took = sent.elapsed();
    eprintln!("the Stop reached the hand {took:?} after the command");
    assert!(
        took < Duration::from_millis(10),
        "the Stop took {took:?} to reach the hand"
    );
    std::thread::sleep(Duration::from_millis(100));
    let w1 = lab.hand.width();
    std::thread::sleep(Duration::from_millis(100));
    assert!((lab.hand.width() - w1).abs() < 1e-6, "the fingers stopped");
    backend.read_state(fluentpick_lcm::now_utime()).unwrap();
    assert!(!backend.gripper_state().unwrap().busy);
    assert!(lab.hand.events().iter().any(|e| matches!(
        &e.kind,
        GripperEventKind::Replied { status, .. } if format!("{status:?}").contains("Abort")
    )));
}

fn count_stops(hand: &SimGripper) -> usize {
    hand.events()
        .iter()
        .filter(|e| e.kind == GripperEventKind::Stop)
        .count()
}

#[test]
fn stopping_the_live_runner_finishes_the_torque_loop() {
    // SIGINT and SIGTERM set the runner's stop flag (`fluentpick run`, `up`): this path.
    use std::sync::atomic::{AtomicBool, Ordering};
    let _one = serial();
    let lab = Lab::start(SimRobotConfig::default());
    let lcm = fluentpick_lcm::Lcm::new("memq://").unwrap();
    let backend = Box::new(lab.connect().unwrap());
    let mut node = fluentpick_shim::node::ShimNode::new(&lab.shim, backend, &lcm).unwrap();
    let stop = AtomicBool::new(false);
    std::thread::scope(|s| {
        s.spawn(|| {
            std::thread::sleep(Duration::from_millis(300));
            stop.store(true, Ordering::Relaxed);
        });
        fluentpick_node::run_live(&mut [&mut node], &stop, Some(Duration::from_secs(5))).unwrap();
    });
    let ev = lab.events();
    assert!(ev.contains(&WireEventKind::MotionFinished), "{ev:?}");
    assert!(
        !ev.iter().any(|e| matches!(e, WireEventKind::Reflex { .. })),
        "{ev:?}"
    );
}

/// The scheduling policy (0: SCHED_OTHER, 1: SCHED_FIFO) and name of every thread of this
/// process, from /proc.
fn thread_policies() -> Vec<(String, u32)> {
    let mut out = Vec::new();
    for task in std::fs::read_dir("/proc/self/task").unwrap().flatten() {
        let Ok(stat) = std::fs::read_to_string(task.path().join("stat")) else {
            continue;
        };
        // The name is in parentheses and may hold spaces; the fields after it are plain.
        let (Some(open), Some(close)) = (stat.find('('), stat.rfind(')')) else {
            continue;
        };
        let name = stat[open + 1..close].to_string();
        // Field 41 (policy) is the 39th after the name.
        if let Some(policy) = stat[close + 2..]
            .split(' ')
            .nth(38)
            .and_then(|p| p.parse().ok())
        {
            out.push((name, policy));
        }
    }
    out
}

#[test]
fn without_real_time_every_thread_runs_at_normal_priority() {
    // franka-rs raises the thread that connects to SCHED_FIFO 99 where it may (as root); with
    // `realtime = "ignore"` the backend puts it back, and starts nothing above normal.
    let _one = serial();
    let lab = Lab::start(SimRobotConfig::default());
    let backend = lab.connect().unwrap();
    let threads = thread_policies();
    assert!(
        threads.iter().any(|(n, _)| n == "franka-control"),
        "the control thread is found: {threads:?}"
    );
    assert!(
        threads.iter().all(|&(_, policy)| policy == 0),
        "every thread at SCHED_OTHER: {threads:?}"
    );
    drop(backend);
}

#[test]
fn enforcing_real_time_without_a_real_time_kernel_is_refused() {
    let _one = serial();
    if std::fs::read_to_string("/sys/kernel/realtime").is_ok_and(|s| s.trim() == "1") {
        eprintln!("a PREEMPT_RT kernel: nothing to refuse here");
        return;
    }
    let mut lab = Lab::start(SimRobotConfig::default());
    lab.shim.franka.realtime = RealtimeMode::Enforce;
    let why = lab.connect().expect_err("refused without real time");
    assert!(why.to_lowercase().contains("real"), "{why}");
    assert!(
        !lab.events()
            .iter()
            .any(|e| matches!(e, WireEventKind::MoveStarted { .. })),
        "no motion starts"
    );
}

fn position_of(pose: &[f64; 16]) -> DVec3 {
    DVec3::new(pose[12], pose[13], pose[14])
}

#[test]
fn a_silent_node_leaves_the_arm_held_where_it_is() {
    let _one = serial();
    let (lab, mut shim) = holding(SimRobotConfig::default());
    let start = shim.last().state;
    // The equilibrium races ahead of the arm toward the target ...
    let target = step_along_y(&mut shim, 0.05);
    let q = start.orientation;
    let last_eq = shim.core.output().attractor_position;
    // ... then nobody steps the shim: after `node_timeout_ms` the callback holds the arm where
    // it is instead of pulling it on to an equilibrium no one updates.
    std::thread::sleep(Duration::from_millis(400));
    let a = position_of(&lab.robot.ee_pose());
    std::thread::sleep(Duration::from_millis(50));
    let b = position_of(&lab.robot.ee_pose());
    assert!(
        (b - a).length() < 1e-3,
        "at rest: moved {} m",
        (b - a).length()
    );
    let short = (last_eq - b).length();
    eprintln!("held {short:.4} m short of the last equilibrium");
    assert!(
        short > 0.01,
        "held short of the last equilibrium: {short} m"
    );
    assert!((b - start.position).length() < 0.05);
    // The node back: it follows again.
    shim.run(0.8, |_, _| Some(command(KIND_IMPEDANCE, target, q, 2000.0)));
    assert!((shim.last().state.position - target).length() < 0.01);
}
