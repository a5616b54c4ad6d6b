//! The lockstep harness of `attractor_bus`: the attractor node on a memq bus, a stand-in robot,
//! the test's teacher, and logs of everything the node publishes.
//!
//! Each 1 ms of simulated time: the teacher publishes TELEOP (every 10 ms), the node steps, its
//! output is logged, and the robot reads the newest FRANKA_COMMAND, moves and publishes
//! FRANKA_STATE. The robot is a first-order impedance follower (velocity = K/D · (attractor − x),
//! D fixed), still in HOLD or when halted, and in COMPLIANT mode it goes where the scripted hand
//! takes it.

use fluentpick_attractor::{AttractorConfig, AttractorNode, FitRunner};
use fluentpick_lcm::{Lcm, Message, Subscription, TypedSubscription};
use fluentpick_msgs::channels;
use fluentpick_msgs::fluentpick::{
    ActiveFrame, Episode, FrankaCommand, FrankaState, GripperTarget, MudsStatus, Teleop,
};
use glam::DVec3;
use std::collections::VecDeque;
use std::path::{Path, PathBuf};

pub const START: DVec3 = DVec3::new(0.40, 0.0, Z);
pub const END: DVec3 = DVec3::new(0.60, 0.10, Z);
/// The demonstration is flat, so a push in z is easy to see.
pub const Z: f64 = 0.25;
/// The hand rests this long before and after the motion.
pub const STILL_S: f64 = 0.3;
pub const MOVE_S: f64 = 3.0;
/// Sideways bulge of the taught path (m), so "follows the path" is more than a straight line.
const BUMP: f64 = 0.03;
pub const OPEN: f64 = 0.08;
/// Two-frame demonstrations switch from the object to the goal frame here.
pub const SWITCH_X: f64 = 0.5;
pub const OBJECT_POSE: DVec3 = DVec3::new(0.45, 0.0, 0.05);
pub const GOAL_POSE: DVec3 = DVec3::new(0.62, 0.12, 0.05);
/// Damping of the stand-in robot, N·s/m.
const DAMPING: f64 = 100.0;
const MAX_SPEED: f64 = 0.5;
const DOWN: [f64; 4] = [0.0, 1.0, 0.0, 0.0];
pub const T0: i64 = 1_000_000;
const DT_US: i64 = 1000;

/// The hand's scripted path, `t_s` after the recording began.
pub fn hand(t_s: f64) -> DVec3 {
    let tau = ((t_s - STILL_S) / MOVE_S).clamp(0.0, 1.0);
    let s = tau * tau * tau * (10.0 - 15.0 * tau + 6.0 * tau * tau); // minimum jerk
    START.lerp(END, s) + DVec3::new(0.0, BUMP * (std::f64::consts::PI * s).sin(), 0.0)
}

/// An attractor node with its bus, on its own memq instance.
pub struct NodeOnBus {
    pub lcm: Lcm,
    pub node: AttractorNode,
}

pub fn test_config(dir: &Path) -> AttractorConfig {
    let mut cfg = AttractorConfig::default();
    cfg.muds.restarts = 2;
    cfg.policy_dir = dir.to_path_buf();
    cfg.execution_timeout_s = 10.0;
    cfg
}

pub struct Robot {
    pub p: DVec3,
    pub v: DVec3,
    /// While set: the recording began at this utime and the hand moves the robot.
    pub hand_origin: Option<i64>,
    mode: i8,
    sub: TypedSubscription<FrankaCommand>,
    last: Option<FrankaCommand>,
}

impl Robot {
    fn step(&mut self, lcm: &Lcm, now: i64) {
        while let Some((_, c)) = self.sub.try_recv() {
            self.last = Some(c);
        }
        let dt = DT_US as f64 * 1e-6;
        let before = self.p;
        match &self.last {
            None => self.mode = FrankaState::MODE_IDLE,
            Some(c) if !c.deadman && c.kind != FrankaCommand::KIND_COMPLIANT => {
                self.mode = FrankaState::MODE_HALTED
            }
            Some(c) => match c.kind {
                FrankaCommand::KIND_COMPLIANT => {
                    self.mode = FrankaState::MODE_COMPLIANT;
                    if let Some(origin) = self.hand_origin {
                        self.p = hand((now + DT_US - origin) as f64 * 1e-6);
                    }
                }
                FrankaCommand::KIND_IMPEDANCE | FrankaCommand::KIND_GO_TO => {
                    self.mode = if c.kind == FrankaCommand::KIND_GO_TO {
                        FrankaState::MODE_GO_TO
                    } else {
                        FrankaState::MODE_IMPEDANCE
                    };
                    let k = DVec3::from_array(c.stiffness_translational);
                    let a = DVec3::from_array(c.attractor_position);
                    self.p += (k / DAMPING * (a - self.p)).clamp_length_max(MAX_SPEED) * dt;
                }
                _ => self.mode = FrankaState::MODE_HOLD,
            },
        }
        self.v = (self.p - before) / dt;
        self.publish(lcm, now + DT_US);
    }

    fn publish(&self, lcm: &Lcm, utime: i64) {
        let s = FrankaState {
            utime,
            mode: self.mode,
            position: self.p.to_array(),
            orientation: DOWN,
            linear_velocity: self.v.to_array(),
            attractor_orientation: DOWN,
            ..Default::default()
        };
        lcm.publish(channels::FRANKA_STATE.name, &s).unwrap();
    }
}

/// The test's teacher: silent until the first press, then TELEOP every 10 ms.
#[derive(Debug)]
pub struct Teacher {
    pub active: bool,
    pub silent: bool,
    pub connected: bool,
    pub deadman: bool,
    pub correction: [f64; 3],
    pub commands: VecDeque<i8>,
    /// (γ step, gripper step), one pair per message.
    pub steps: VecDeque<(i8, i8)>,
    seq: i32,
}

impl Teacher {
    fn message(&mut self, now: i64) -> Option<Teleop> {
        if !self.active || self.silent {
            return None;
        }
        let command = self.commands.pop_front().unwrap_or(Teleop::CMD_NONE);
        if command != Teleop::CMD_NONE {
            self.seq += 1;
        }
        let (gamma_step, gripper_step) = self.steps.pop_front().unwrap_or((0, 0));
        Some(Teleop {
            utime: now,
            connected: self.connected,
            deadman: self.deadman && self.connected,
            attractor_correction: self.correction,
            gamma_step,
            gripper_step,
            command,
            command_sequence: self.seq,
        })
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Release {
    Deadman,
    Disconnect,
    Silence,
}

/// What `record_demo` did.
pub struct Demo {
    pub start: i64,
    pub stop: i64,
    /// When the teacher pressed "close".
    pub close: i64,
    pub episode: Episode,
    /// The hand's path, 1 ms apart.
    pub path: Vec<DVec3>,
}

pub struct World {
    pub bus: NodeOnBus,
    pub robot: Robot,
    pub teacher: Teacher,
    pub now: i64,
    pub commands: Vec<(i64, FrankaCommand)>,
    pub targets: Vec<(i64, GripperTarget)>,
    pub statuses: Vec<(i64, MudsStatus)>,
    pub episodes: Vec<Episode>,
    pub trajectory: Vec<(i64, DVec3)>,
    subs: (
        TypedSubscription<FrankaCommand>,
        TypedSubscription<GripperTarget>,
        TypedSubscription<MudsStatus>,
        TypedSubscription<Episode>,
    ),
    demo_path: Vec<DVec3>,
    dir: tempfile::TempDir,
}

impl World {
    /// Fits run inline, in the step that asks for them (as in lockstep).
    pub fn new(tweak: impl FnOnce(&mut AttractorConfig)) -> World {
        World::with_fits(FitRunner::Inline, tweak)
    }

    pub fn with_fits(fits: FitRunner, tweak: impl FnOnce(&mut AttractorConfig)) -> World {
        let dir = tempfile::tempdir().unwrap();
        let mut cfg = test_config(&dir.path().join("policies"));
        tweak(&mut cfg);
        let lcm = Lcm::new("memq://").unwrap();
        let node = AttractorNode::new(cfg, &lcm, fits).unwrap();
        let robot = Robot {
            p: START,
            v: DVec3::ZERO,
            hand_origin: None,
            mode: FrankaState::MODE_IDLE,
            sub: lcm.subscribe_typed(channels::FRANKA_COMMAND.name).unwrap(),
            last: None,
        };
        robot.publish(&lcm, T0);
        let subs = (
            lcm.subscribe_typed(channels::FRANKA_COMMAND.name).unwrap(),
            lcm.subscribe_typed(channels::GRIPPER_TARGET.name).unwrap(),
            lcm.subscribe_typed(channels::MUDS_STATUS.name).unwrap(),
            lcm.subscribe_typed(channels::EPISODE.name).unwrap(),
        );
        World {
            bus: NodeOnBus { lcm, node },
            robot,
            teacher: Teacher {
                active: false,
                silent: false,
                connected: true,
                deadman: true,
                correction: [0.0; 3],
                commands: VecDeque::new(),
                steps: VecDeque::new(),
                seq: 0,
            },
            now: T0,
            commands: Vec::new(),
            targets: Vec::new(),
            statuses: Vec::new(),
            episodes: Vec::new(),
            trajectory: Vec::new(),
            subs,
            demo_path: Vec::new(),
            dir,
        }
    }

    /// One millisecond.
    pub fn tick(&mut self) {
        let lcm = &self.bus.lcm;
        if (self.now - T0) % 10_000 == 0 {
            if let Some(t) = self.teacher.message(self.now) {
                lcm.publish(channels::TELEOP.name, &t).unwrap();
            }
        }
        self.bus.node.step(self.now).unwrap();
        while let Some((_, c)) = self.subs.0.try_recv() {
            self.commands.push((self.now, c));
        }
        while let Some((_, g)) = self.subs.1.try_recv() {
            self.targets.push((self.now, g));
        }
        while let Some((_, s)) = self.subs.2.try_recv() {
            self.statuses.push((self.now, s));
        }
        while let Some((_, e)) = self.subs.3.try_recv() {
            self.episodes.push(e);
        }
        self.robot.step(lcm, self.now);
        self.trajectory.push((self.now, self.robot.p));
        self.now += DT_US;
    }

    pub fn run_for(&mut self, s: f64) {
        for _ in 0..(s * 1000.0).round() as i64 {
            self.tick();
        }
    }

    /// Runs until `done` or `max_s`; whether `done` became true.
    pub fn run_until(&mut self, max_s: f64, mut done: impl FnMut(&World) -> bool) -> bool {
        let end = self.now + (max_s * 1e6) as i64;
        while self.now < end {
            self.tick();
            if done(self) {
                return true;
            }
        }
        false
    }

    /// Presses a teaching button and waits until the message went out.
    pub fn press(&mut self, cmd: i8) {
        self.teacher.active = true;
        self.teacher.commands.push_back(cmd);
        while !self.teacher.commands.is_empty() {
            self.tick();
        }
        self.tick();
    }

    pub fn publish_frame(&self, f: &ActiveFrame) {
        let msg = ActiveFrame {
            utime: self.now,
            ..f.clone()
        };
        self.bus
            .lcm
            .publish(channels::ACTIVE_FRAME.name, &msg)
            .unwrap();
    }

    /// Records the scripted demonstration (with the gripper closed at 80 % of the motion); with
    /// `frames`, publishes the first until the hand passes SWITCH_X, then the second.
    pub fn record_demo(&mut self, frames: Option<(ActiveFrame, ActiveFrame)>) -> Demo {
        if let Some((first, _)) = &frames {
            self.publish_frame(first);
        }
        let start = self.now;
        self.robot.hand_origin = Some(start);
        self.press(Teleop::CMD_RECORD_START);
        let total_s = 2.0 * STILL_S + MOVE_S;
        let close = start + ((STILL_S + 0.8 * MOVE_S) * 1e6) as i64;
        while self.now < start + (total_s * 1e6) as i64 {
            if self.now == close {
                self.teacher.steps.push_back((0, -1));
            }
            if let Some((a, b)) = &frames {
                let f = if self.robot.p.x < SWITCH_X { a } else { b };
                self.publish_frame(f);
            }
            self.tick();
        }
        let stop = self.now;
        let n = self.episodes.len();
        self.press(Teleop::CMD_RECORD_STOP);
        let trained = self.run_until(0.5, |w| w.episodes.len() > n) || {
            // A fit on its own thread takes wall time: go on ticking until it is back.
            let give_up = std::time::Instant::now() + std::time::Duration::from_secs(20);
            while self.episodes.len() <= n && std::time::Instant::now() < give_up {
                self.tick();
                std::thread::sleep(std::time::Duration::from_micros(200));
            }
            self.episodes.len() > n
        };
        assert!(trained, "no EPISODE after the recording");
        self.robot.hand_origin = None;
        self.demo_path = (0..=((STILL_S + MOVE_S) * 1000.0) as i64)
            .map(|ms| hand(ms as f64 * 1e-3))
            .collect();
        Demo {
            start,
            stop,
            close,
            episode: self.episodes[n].clone(),
            path: self.demo_path.clone(),
        }
    }

    /// Presses "go to start" and waits until MUDS_STATUS says idle again.
    pub fn go_to_start(&mut self) {
        let from = self.now;
        self.press(Teleop::CMD_GO_TO_START);
        let seen = |w: &World, phase| {
            w.statuses
                .iter()
                .any(|(t, s)| *t >= from && s.phase == phase)
        };
        assert!(
            self.run_until(5.0, |w| seen(w, MudsStatus::PHASE_GOING_TO_START)),
            "never going to start"
        );
        let going = self.now;
        assert!(
            self.run_until(8.0, |w| w
                .statuses
                .iter()
                .any(|(t, s)| *t > going && s.phase == MudsStatus::PHASE_IDLE)),
            "go-to-start did not finish; robot at {:?}",
            self.robot.p
        );
    }

    /// Presses "execute" (dead-man held) and runs, calling `each(world, ms)` every millisecond,
    /// until the EPISODE of the round.
    pub fn execute_round(&mut self, mut each: impl FnMut(&mut World, u64)) -> Episode {
        self.teacher.deadman = true;
        let n = self.episodes.len();
        self.press(Teleop::CMD_EXECUTE);
        for k in 0..12_000 {
            each(self, k);
            self.tick();
            if self.episodes.len() > n {
                self.teacher.steps.clear();
                return self.episodes[n].clone();
            }
        }
        panic!("no EPISODE within 12 s; robot at {:?}", self.robot.p);
    }

    /// A corrected round: the stick pushes up (+z, half the stick) for 0.1 s as the robot
    /// nears x = `x`, and the teacher stops the round 0.6 s after the push began.
    pub fn push_up_round_near(&mut self, x: f64) -> Episode {
        let mut pushed_at = None;
        self.execute_round(|w, k| {
            if pushed_at.is_none() && w.robot.p.x > x - 0.02 {
                pushed_at = Some(k);
            }
            let pushing = pushed_at.is_some_and(|p| k < p + 100);
            w.teacher.correction = if pushing { [0.0, 0.0, 0.5] } else { [0.0; 3] };
            if pushed_at.is_some_and(|p| k == p + 600) {
                w.teacher.commands.push_back(Teleop::CMD_STOP);
            }
        })
    }

    pub fn last_status(&self) -> MudsStatus {
        self.statuses.last().expect("a MUDS_STATUS").1.clone()
    }

    pub fn statuses_between(&self, a: i64, b: i64) -> impl Iterator<Item = &MudsStatus> {
        self.statuses
            .iter()
            .filter(move |(t, _)| *t >= a && *t < b)
            .map(|(_, s)| s)
    }

    pub fn commands_since(&self, t: i64) -> impl Iterator<Item = &FrankaCommand> {
        self.commands
            .iter()
            .filter(move |(u, _)| *u >= t)
            .map(|(_, c)| c)
    }

    /// The farthest the robot went from the taught path since `from` (10 ms samples).
    pub fn max_distance_from(&self, path: &[DVec3], from: i64) -> f64 {
        self.trajectory
            .iter()
            .filter(|(t, _)| *t >= from)
            .step_by(10)
            .map(|(_, p)| {
                path.iter()
                    .map(|q| q.distance(*p))
                    .fold(f64::INFINITY, f64::min)
            })
            .fold(0.0, f64::max)
    }

    pub fn max_z_since(&self, from: i64) -> f64 {
        self.trajectory
            .iter()
            .filter(|(t, _)| *t >= from)
            .map(|(_, p)| p.z)
            .fold(f64::NEG_INFINITY, f64::max)
    }

    /// The robot's z when its x first exceeded `x` after `from`.
    pub fn z_where_x_passes(&self, x: f64, from: i64) -> f64 {
        self.trajectory
            .iter()
            .find(|(t, p)| *t >= from && p.x > x)
            .expect("the robot passed x")
            .1
            .z
    }

    pub fn demo_path(&self) -> Vec<DVec3> {
        self.demo_path.clone()
    }

    pub fn policy_dir(&self) -> PathBuf {
        self.dir.path().join("policies")
    }

    pub fn policy_files(&self, frame: &str) -> (PathBuf, PathBuf) {
        let d = self.policy_dir();
        (
            d.join(format!("{frame}.policy.json")),
            d.join(format!("{frame}.meta.json")),
        )
    }
}

/// A fixed script of states along a path with "execute" held: what two nodes are fed to compare
/// their output byte for byte.
pub struct Replay {
    states: Vec<DVec3>,
}

impl Replay {
    pub fn along(path: &[DVec3]) -> Replay {
        Replay {
            states: path.to_vec(),
        }
    }

    /// A node that has never seen a demonstration, reading `dir`.
    /// A new node over `dir` that loads nothing by itself (the policies come only by CMD_LOAD).
    pub fn fresh_node(dir: &Path) -> NodeOnBus {
        let lcm = Lcm::new("memq://").unwrap();
        let cfg = AttractorConfig {
            load_on_start: false,
            ..test_config(dir)
        };
        let node = AttractorNode::new(cfg, &lcm, FitRunner::Inline).unwrap();
        NodeOnBus { lcm, node }
    }

    /// Runs the script from `t0` (optionally after a CMD_LOAD); every FRANKA_COMMAND and
    /// GRIPPER_TARGET the node publishes from `t0` on, encoded, in order.
    pub fn run(&self, n: &mut NodeOnBus, load: bool, t0: i64) -> Vec<Vec<u8>> {
        let out: Subscription = n
            .lcm
            .subscribe_with_capacity("FRANKA_COMMAND|GRIPPER_TARGET", 100_000)
            .unwrap();
        let teleop = |utime, command, command_sequence| Teleop {
            utime,
            connected: true,
            deadman: true,
            command,
            command_sequence,
            ..Default::default()
        };
        if load {
            let t = t0 - 20_000;
            n.lcm
                .publish(channels::TELEOP.name, &teleop(t, Teleop::CMD_LOAD, 90_000))
                .unwrap();
            n.node.step(t).unwrap();
        }
        while out.try_recv().is_some() {}
        for (i, p) in self.states.iter().enumerate() {
            let now = t0 + i as i64 * DT_US;
            let state = FrankaState {
                utime: now,
                mode: FrankaState::MODE_IMPEDANCE,
                position: p.to_array(),
                orientation: DOWN,
                ..Default::default()
            };
            n.lcm.publish(channels::FRANKA_STATE.name, &state).unwrap();
            if i % 10 == 0 {
                let (cmd, seq) = if i == 0 {
                    (Teleop::CMD_EXECUTE, 90_001)
                } else {
                    (Teleop::CMD_NONE, 90_001)
                };
                n.lcm
                    .publish(channels::TELEOP.name, &teleop(now, cmd, seq))
                    .unwrap();
            }
            n.node.step(now).unwrap();
        }
        // Inactive GRIPPER_TARGETs ("keep the gripper as it is") are not the policy's output.
        let mut got = Vec::new();
        while let Some(m) = out.try_recv() {
            if GripperTarget::decode(&m.data).is_ok_and(|g| !g.active) {
                continue;
            }
            got.push(m.data.to_vec());
        }
        got
    }
}

/// The kind of an encoded FRANKA_COMMAND (None for other messages).
pub fn command_kind(bytes: &[u8]) -> Option<i8> {
    FrankaCommand::decode(bytes).ok().map(|c| c.kind)
}
