//! The shim's pure core: commands in, a safe impedance setpoint out, once per 1 kHz cycle, with
//! injected time. Everything a bus input can do passes through here.
//!
//! Order of authority: dead-man released > invalid (rejected) > stale (hold) > envelope clamps.

use fluentpick_msgs::fluentpick as msg;
use fluentpick_robot::{Actuation, EeState, GripperAction, GripperCommand, rotation_error};
use glam::{DQuat, DVec3};

use crate::config::{Envelope, Limits, ShimConfig};
use crate::motion::{DT, Motion};

/// `franka_command_t.kind` values.
pub const KIND_IMPEDANCE: i8 = 0;
pub const KIND_GO_TO: i8 = 1;
pub const KIND_COMPLIANT: i8 = 2;
pub const KIND_HOLD: i8 = 3;
pub const KIND_RECOVER: i8 = 4;

/// An impedance command as it arrives (the fields of `franka_command_t`).
/// An impedance command as it arrives (FRANKA_COMMAND).
pub type Command = msg::FrankaCommand;

/// What arrived for one 1 kHz cycle.
#[derive(Debug, Clone, Copy)]
pub struct Inputs<'a> {
    /// The robot's measured state at the start of the cycle.
    pub measured: &'a EeState,
    /// FRANKA_COMMAND messages since the last cycle, in order.
    pub commands: &'a [Command],
    /// FRANKA_GRIPPER_COMMAND messages since the last cycle, in order.
    pub gripper_commands: &'a [msg::GripperCommand],
    /// Why the robot is not following torques now (a reflex, a lost link); `None` when it is.
    pub fault: Option<&'a str>,
}

/// What one cycle decided.
#[derive(Debug, Clone, PartialEq)]
pub struct Outputs {
    /// The impedance setpoint to apply, inside the safety envelope.
    pub setpoint: Actuation,
    /// One per command of the inputs, in order.
    pub verdicts: Vec<Verdict>,
    /// Gripper commands to send to the hand, made safe, with their sequence numbers.
    pub gripper: Vec<(i32, GripperCommand)>,
    /// A RECOVER command arrived while the robot is faulted: ask the robot to recover.
    pub recover: bool,
}

/// `franka_state_t.mode` values.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    Idle = 0,
    Impedance = 1,
    Compliant = 2,
    GoTo = 3,
    Hold = 4,
    Halted = 5,
    /// The robot stopped following (a reflex, a lost link): holding, refusing motion commands
    /// until a RECOVER command brings it back.
    Fault = 6,
}

/// What became of one command.
#[derive(Debug, Clone, PartialEq)]
pub enum Verdict {
    Accepted,
    Clamped(String),
    Rejected(String),
}

/// The counters reported in `FRANKA_STATE`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Counters {
    pub command_utime: i64,
    pub commands_accepted: i32,
    pub commands_rejected: i32,
    pub commands_clamped: i32,
    pub stale_holds: i32,
    pub last_rejection: String,
    pub gripper_rejected: i32,
    /// Gripper commands that repeated the last one's sequence (a scheduler sending a command
    /// again that was not lost after all, or a duplicated datagram): not restarted.
    pub gripper_repeats: i32,
    /// The sequence of the last gripper command passed to the hand.
    pub gripper_last_sequence: Option<i32>,
}

/// Logging reasons, each rate-limited on its own.
#[derive(Clone, Copy)]
enum Why {
    Rejected = 0,
    Clamped = 1,
    Stale = 2,
    Halt = 3,
    Motion = 4,
    Gripper = 5,
    Fault = 6,
}

/// The core. See the module docs.
#[derive(Debug)]
pub struct ShimCore {
    env: Envelope,
    limits: Limits,
    go_to_limits: Limits,
    motion: Motion,
    mode: Mode,
    k_target: (DVec3, DVec3),
    k: (DVec3, DVec3),
    last_rx_us: Option<i64>,
    measured: EeState,
    out: Actuation,
    counters: Counters,
    last_log_us: [i64; 7],
    suppressed: [u32; 7],
    /// A hold began since the last cycle: anchor it on this cycle's measurement.
    fresh_hold: bool,
    /// (utime, target) of the last accepted impedance command: the stream's velocity.
    last_impedance: Option<(i64, DVec3)>,
    /// Why the robot faulted, while in [`Mode::Fault`].
    fault: Option<String>,
    /// A RECOVER command arrived during a fault and has not been passed on yet.
    recover_requested: bool,
}

fn finite(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
}

impl ShimCore {
    /// Starts idle, holding `measured` (the robot's pose at start-up).
    pub fn new(cfg: &ShimConfig, measured: &EeState) -> Self {
        let env = cfg.envelope.clone();
        let hold = (
            DVec3::splat(env.hold_stiffness_translational),
            DVec3::splat(env.hold_stiffness_rotational),
        );
        let mut motion = Motion::new(measured.position, measured.orientation);
        motion.set_limits(&cfg.limits);
        ShimCore {
            limits: cfg.limits.clone(),
            go_to_limits: cfg.go_to_limits.clone(),
            motion,
            mode: Mode::Idle,
            k_target: hold,
            k: hold,
            last_rx_us: None,
            measured: *measured,
            out: Actuation {
                attractor_position: measured.position,
                attractor_orientation: measured.orientation,
                stiffness_translational: hold.0,
                stiffness_rotational: hold.1,
            },
            counters: Counters::default(),
            last_log_us: [i64::MIN; 7],
            suppressed: [0; 7],
            fresh_hold: false,
            last_impedance: None,
            fault: None,
            recover_requested: false,
            env,
        }
    }

    pub fn mode(&self) -> Mode {
        self.mode
    }
    pub fn counters(&self) -> &Counters {
        &self.counters
    }
    /// The setpoint of the last cycle.
    pub fn output(&self) -> &Actuation {
        &self.out
    }

    fn log(&mut self, now_us: i64, why: Why, msg: &str) {
        let i = why as usize;
        let interval = (self.env.log_interval_ms * 1e3) as i64;
        if self.last_log_us[i] == i64::MIN || now_us - self.last_log_us[i] >= interval {
            let n = std::mem::take(&mut self.suppressed[i]);
            tracing::warn!(utime = now_us, suppressed = n, "franka shim: {msg}");
            self.last_log_us[i] = now_us;
        } else {
            self.suppressed[i] += 1;
        }
    }

    fn reject(&mut self, now_us: i64, why: String) -> Verdict {
        self.counters.commands_rejected += 1;
        self.counters.last_rejection = why.clone();
        self.log(now_us, Why::Rejected, &format!("command rejected: {why}"));
        Verdict::Rejected(why)
    }

    /// Holds where the robot is now: the equilibrium at the measured pose, at rest.
    fn hold_here(&mut self) {
        let m = self.measured;
        self.motion.reset(m.position, m.orientation);
        self.k_target = (
            DVec3::splat(self.env.hold_stiffness_translational),
            DVec3::splat(self.env.hold_stiffness_rotational),
        );
        self.fresh_hold = true;
    }

    fn workspace(&self) -> (DVec3, DVec3) {
        (
            DVec3::from_array(self.env.workspace_min),
            DVec3::from_array(self.env.workspace_max),
        )
    }

    /// One FRANKA_COMMAND, received at `now_us`.
    fn on_command(&mut self, now_us: i64, c: &Command) -> Verdict {
        // The dead-man first: whatever else the message says, released means halt, now.
        if !c.deadman {
            if self.mode == Mode::Fault {
                // Already holding, and only a recovery leaves a fault.
            } else if self.mode == Mode::Idle {
                // Never commanded yet (a node starting before the teacher): nothing to stop.
                tracing::info!(utime = now_us, "franka shim: dead-man not held: holding");
                self.mode = Mode::Halted;
                self.hold_here();
            } else if self.mode != Mode::Halted {
                self.log(now_us, Why::Halt, "dead-man released: halted");
                self.mode = Mode::Halted;
                self.hold_here();
            }
            self.counters.commands_accepted += 1;
            self.counters.command_utime = c.utime;
            self.last_rx_us = Some(now_us);
            return Verdict::Accepted;
        }
        for (name, ok) in [
            ("attractor_position", finite(&c.attractor_position)),
            ("attractor_orientation", finite(&c.attractor_orientation)),
            (
                "stiffness_translational",
                finite(&c.stiffness_translational),
            ),
            ("stiffness_rotational", finite(&c.stiffness_rotational)),
        ] {
            if !ok {
                return self.reject(now_us, format!("non-finite value in {name}"));
            }
        }
        if !(KIND_IMPEDANCE..=KIND_RECOVER).contains(&c.kind) {
            return self.reject(now_us, format!("unknown kind {}", c.kind));
        }
        if let Some(why) = &self.fault {
            if c.kind != KIND_RECOVER {
                let why = format!("robot fault ({why}): send RECOVER first");
                return self.reject(now_us, why);
            }
            self.recover_requested = true;
        }
        if c.kind == KIND_RECOVER {
            // Outside a fault there is nothing to recover; the command changes nothing.
            self.counters.commands_accepted += 1;
            self.counters.command_utime = c.utime;
            self.last_rx_us = Some(now_us);
            return Verdict::Accepted;
        }
        let [w, x, y, z] = c.attractor_orientation;
        let q = DQuat::from_xyzw(x, y, z, w);
        let norm = q.length();
        if !(0.5..=1.5).contains(&norm) {
            return self.reject(
                now_us,
                format!("attractor_orientation is not a unit quaternion (norm {norm:.3})"),
            );
        }
        let q = q / norm;

        let mut clamps: Vec<&'static str> = Vec::new();
        let clamp_k =
            |v: [f64; 3], max: f64, clamps: &mut Vec<&'static str>, what: &'static str| {
                let v = DVec3::from_array(v);
                let c = v.clamp(DVec3::ZERO, DVec3::splat(max));
                if c != v {
                    clamps.push(what);
                }
                c
            };
        let kt = clamp_k(
            c.stiffness_translational,
            self.env.max_stiffness_translational,
            &mut clamps,
            "translational stiffness outside [0, max]",
        );
        let kr = clamp_k(
            c.stiffness_rotational,
            self.env.max_stiffness_rotational,
            &mut clamps,
            "rotational stiffness outside [0, max]",
        );
        let (lo, hi) = self.workspace();
        let p = DVec3::from_array(c.attractor_position);
        let mut target = p.clamp(lo, hi);
        if target != p {
            clamps.push("attractor outside the workspace");
        }

        match c.kind {
            KIND_IMPEDANCE => {
                let m = self.measured;
                let d = target - m.position;
                if d.length() > self.env.max_attractor_distance {
                    target = m.position + d * (self.env.max_attractor_distance / d.length());
                    target = target.clamp(lo, hi);
                    clamps.push("attractor too far from the end effector");
                }
                let mut tq = q;
                let angle = rotation_error(q, m.orientation).length();
                if angle > self.env.max_rotation_distance {
                    tq = m
                        .orientation
                        .slerp(q, self.env.max_rotation_distance / angle);
                    clamps.push("attractor orientation too far from the end effector's");
                }
                // The stream's own rate: how fast the attractor moves between commands.
                let velocity = match self.last_impedance {
                    Some((t0, p0))
                        if self.mode == Mode::Impedance
                            && c.utime > t0
                            && c.utime - t0 <= 100_000 =>
                    {
                        (target - p0) / ((c.utime - t0) as f64 * 1e-6)
                    }
                    _ => DVec3::ZERO,
                };
                self.last_impedance = Some((c.utime, target));
                if self.mode != Mode::Impedance {
                    self.motion.set_limits(&self.limits);
                }
                self.motion.set_streaming_target(target, tq, velocity);
                self.k_target = (kt, kr);
                self.mode = Mode::Impedance;
            }
            KIND_GO_TO => {
                if self.mode != Mode::GoTo {
                    self.motion.set_limits(&self.go_to_limits);
                }
                self.motion.set_target(target, q);
                self.k_target = (kt, kr);
                self.mode = Mode::GoTo;
            }
            KIND_COMPLIANT => {
                self.mode = Mode::Compliant;
                self.k_target = (DVec3::ZERO, DVec3::ZERO);
            }
            _ => {
                // A stream of HOLD commands holds one pose: re-anchoring on every command
                // would let a payload drag the robot down a little each time.
                if self.mode != Mode::Hold {
                    self.mode = Mode::Hold;
                    self.hold_here();
                }
            }
        }
        self.counters.commands_accepted += 1;
        self.counters.command_utime = c.utime;
        self.last_rx_us = Some(now_us);
        if clamps.is_empty() {
            Verdict::Accepted
        } else {
            let why = clamps.join("; ");
            self.counters.commands_clamped += 1;
            self.counters.last_rejection = why.clone();
            self.log(now_us, Why::Clamped, &format!("command clamped: {why}"));
            Verdict::Clamped(why)
        }
    }

    /// A command the node did not pass on (a second commander, a source not allowed): counted
    /// and reported as a rejection, logged at a limited rate.
    pub fn refuse_command(&mut self, now_us: i64, why: &str) {
        self.counters.commands_rejected += 1;
        self.counters.last_rejection = why.to_string();
        self.log(now_us, Why::Rejected, &format!("command refused: {why}"));
    }

    /// Enters or leaves [`Mode::Fault`] as the robot reports: a fault holds where the robot is
    /// and names its reason in `last_rejection`; its end holds too, until the next command.
    fn track_fault(&mut self, now_us: i64, fault: Option<&str>) {
        match (fault, self.fault.as_deref()) {
            (Some(why), known) if known != Some(why) => {
                let first = known.is_none();
                self.fault = Some(why.to_string());
                self.counters.last_rejection = format!("robot fault: {why}");
                if first {
                    tracing::error!(utime = now_us, "franka shim: robot fault: {why}");
                    self.mode = Mode::Fault;
                    self.last_impedance = None;
                    self.hold_here();
                } else {
                    self.log(now_us, Why::Fault, &format!("robot fault: {why}"));
                }
            }
            (None, Some(_)) => {
                tracing::info!(utime = now_us, "franka shim: robot recovered: holding");
                self.fault = None;
                self.recover_requested = false;
                self.mode = Mode::Hold;
                self.hold_here();
            }
            _ => {}
        }
    }

    /// One 1 kHz cycle at `now_us`: takes the commands that arrived, then computes the setpoint
    /// for the measured state.
    pub fn step(&mut self, now_us: i64, inputs: Inputs<'_>) -> Outputs {
        self.track_fault(now_us, inputs.fault);
        let verdicts = inputs
            .commands
            .iter()
            .map(|c| self.on_command(now_us, c))
            .collect();
        let gripper = inputs
            .gripper_commands
            .iter()
            .filter_map(|g| {
                if self.counters.gripper_last_sequence == Some(g.sequence) {
                    self.counters.gripper_repeats += 1;
                    return None;
                }
                let c = self.decode_gripper(now_us, g)?;
                let c = self.check_gripper(now_us, &c)?;
                self.counters.gripper_last_sequence = Some(g.sequence);
                Some((g.sequence, c))
            })
            .collect();
        let setpoint = self.tick(now_us, inputs.measured);
        Outputs {
            setpoint,
            verdicts,
            gripper,
            recover: std::mem::take(&mut self.recover_requested),
        }
    }

    /// The hand's action from its LCM code; an unknown one is dropped and logged.
    fn decode_gripper(&mut self, now_us: i64, g: &msg::GripperCommand) -> Option<GripperCommand> {
        let action = match g.action {
            msg::GripperCommand::ACTION_MOVE => GripperAction::Move,
            msg::GripperCommand::ACTION_GRASP => GripperAction::Grasp,
            msg::GripperCommand::ACTION_STOP => GripperAction::Stop,
            msg::GripperCommand::ACTION_HOMING => GripperAction::Homing,
            _ => {
                self.counters.gripper_rejected += 1;
                self.log(
                    now_us,
                    Why::Gripper,
                    &format!(
                        "gripper command with an unknown action {} dropped",
                        g.action
                    ),
                );
                return None;
            }
        };
        Some(GripperCommand {
            action,
            width: g.width,
            speed: g.speed,
            force: g.force,
        })
    }

    /// A gripper command made safe: finite, width within [0, 0.08] m, speed within (0, 0.1] m/s,
    /// force within [0, 70] N (the Franka Hand's continuous force).
    fn check_gripper(&mut self, now_us: i64, c: &GripperCommand) -> Option<GripperCommand> {
        if !(c.width.is_finite() && c.speed.is_finite() && c.force.is_finite()) {
            self.counters.gripper_rejected += 1;
            self.log(
                now_us,
                Why::Gripper,
                "gripper command rejected: non-finite value",
            );
            return None;
        }
        let speed = if c.action == GripperAction::Move || c.action == GripperAction::Grasp {
            c.speed.clamp(0.001, 0.1)
        } else {
            c.speed
        };
        Some(GripperCommand {
            action: c.action,
            width: c.width.clamp(0.0, 0.08),
            speed,
            force: c.force.clamp(0.0, 70.0),
        })
    }

    /// One 1 kHz cycle at `now_us` with the robot's measured state: the setpoint to apply.
    fn tick(&mut self, now_us: i64, measured: &EeState) -> Actuation {
        let ok = measured.position.is_finite() && measured.orientation.is_finite();
        if ok {
            self.measured = *measured;
        }
        let timeout_us = (self.env.command_timeout_ms * 1e3) as i64;
        let stale = self.last_rx_us.is_none_or(|t| now_us - t > timeout_us);
        if matches!(self.mode, Mode::Impedance | Mode::Compliant) && stale {
            self.counters.stale_holds += 1;
            self.counters.last_rejection =
                format!("no command for {} ms: holding", self.env.command_timeout_ms);
            let msg = self.counters.last_rejection.clone();
            self.log(now_us, Why::Stale, &msg);
            self.mode = Mode::Hold;
            self.hold_here();
        }
        let (lo, hi) = self.workspace();
        match self.mode {
            Mode::Idle | Mode::Hold | Mode::Halted | Mode::Fault => {
                if std::mem::take(&mut self.fresh_hold) {
                    let m = self.measured;
                    self.motion.reset(m.position, m.orientation);
                }
            }
            Mode::Compliant => {
                // The equilibrium follows the robot, so stiffening later pulls nowhere.
                let m = self.measured;
                self.motion.reset(m.position.clamp(lo, hi), m.orientation);
            }
            Mode::Impedance | Mode::GoTo => {
                self.motion.step();
                if self.motion.failed {
                    self.log(
                        now_us,
                        Why::Motion,
                        "trajectory generation failed: holding the equilibrium",
                    );
                }
            }
        }
        self.motion.confine(lo, hi);
        let eq = self.motion.eq;

        // Stiffness ramps toward its target, never steps.
        let step = |k: DVec3, t: DVec3, rate: f64| {
            k + (t - k).clamp(DVec3::splat(-rate * DT), DVec3::splat(rate * DT))
        };
        self.k.0 = step(self.k.0, self.k_target.0, self.env.max_stiffness_rate);
        self.k.1 = step(
            self.k.1,
            self.k_target.1,
            self.env.max_stiffness_rate_rotational,
        );

        // The pull is bounded: beyond the distance bound the stiffness shrinks so the spring
        // acts as if the equilibrium were at the bound; then force and torque are capped.
        let m = self.measured;
        let limit = |k: DVec3, delta: DVec3, dmax: f64, fmax: f64| {
            let mut k = k;
            let d = delta.length();
            if d > dmax {
                k *= dmax / d;
            }
            let f = (k * delta).length();
            if f > fmax {
                k *= fmax / f;
            }
            k
        };
        let kt = limit(
            self.k.0,
            eq.position - m.position,
            self.env.max_attractor_distance,
            self.env.max_force,
        );
        let kr = limit(
            self.k.1,
            rotation_error(eq.orientation, m.orientation),
            self.env.max_rotation_distance,
            self.env.max_torque,
        );
        self.out = Actuation {
            attractor_position: eq.position,
            attractor_orientation: eq.orientation,
            stiffness_translational: kt,
            stiffness_rotational: kr,
        };
        self.out
    }
}
