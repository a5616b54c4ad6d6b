//! The robot's shared state and the transitions both server threads make.
//!
//! One mutex guards everything the TCP thread and the tick thread touch. Terminal `Move`
//! replies are only written while it is held, so a motion ends exactly once whichever thread
//! ends it (a finish flag, a `StopMove`, a reflex).

use std::collections::VecDeque;
use std::net::{SocketAddr, TcpStream, UdpSocket};
use std::sync::Mutex;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

use franka::Errors;
use franka::errors::ERROR_COUNT;
use franka::wire::HeaderLayout;
use franka::wire::robot::v5;

use super::{SimRobotConfig, StateFaults, WireEvent, WireEventKind};
use crate::arm::Load;
use crate::lock;
use crate::net::write_message;

/// Torque commands kept for [`super::SimRobot::torques`]: 120 s at 1 kHz.
const TORQUE_LOG_CAP: usize = 120_000;

/// Ticks of command success the rate in the state is taken over.
const SUCCESS_WINDOW: usize = 100;

/// How many past states' `tau_J_d` are kept to check a command against.
const TAU_HISTORY: usize = 256;

/// What the robot is doing.
#[derive(Debug)]
pub(crate) enum Mode {
    Idle,
    Move(Motion),
    Reflex,
}

/// A running `Move` and its command bookkeeping.
#[derive(Debug)]
pub(crate) struct Motion {
    /// The `Move` request's id: its terminal reply goes under it.
    pub command_id: u32,
    /// The motion generator the state reports (state numbering).
    pub motion_generator: u8,
    /// The state id the motion started at.
    pub started_at: u64,
    /// The newest state id a command has echoed; `None` before the first command.
    pub last_echo: Option<u64>,
    /// A command arrived since the last tick.
    pub fresh: bool,
    window: VecDeque<bool>,
}

impl Motion {
    pub(crate) fn new(command_id: u32, motion_generator: u8, started_at: u64) -> Motion {
        Motion {
            command_id,
            motion_generator,
            started_at,
            last_echo: None,
            fresh: false,
            window: VecDeque::with_capacity(SUCCESS_WINDOW),
        }
    }

    /// Records whether this tick got a fresh command.
    pub(crate) fn close_tick(&mut self) {
        if self.window.len() == SUCCESS_WINDOW {
            self.window.pop_front();
        }
        self.window.push_back(self.fresh);
        self.fresh = false;
    }

    pub(crate) fn success_rate(&self) -> f64 {
        if self.window.is_empty() {
            return 1.0;
        }
        self.window.iter().filter(|&&ok| ok).count() as f64 / self.window.len() as f64
    }
}

/// The `tau_J_d` each recent state reported, by state id. The client rate-limits a command
/// against the state it answers, so that is what a command is checked against.
#[derive(Debug)]
pub(crate) struct TauHistory(Vec<(u64, [f64; 7])>);

impl TauHistory {
    fn new() -> TauHistory {
        TauHistory(vec![(0, [0.0; 7]); TAU_HISTORY])
    }

    pub(crate) fn put(&mut self, id: u64, tau: [f64; 7]) {
        self.0[id as usize % TAU_HISTORY] = (id, tau);
    }

    pub(crate) fn get(&self, id: u64) -> Option<[f64; 7]> {
        let (stored, tau) = self.0[id as usize % TAU_HISTORY];
        (stored == id).then_some(tau)
    }
}

#[derive(Debug)]
pub(crate) struct World {
    pub mode: Mode,
    /// Where states go; `None` without a connected session.
    pub client: Option<SocketAddr>,
    /// `drop_link` was called: send nothing until the session ends.
    pub link_down: bool,
    /// Id of the newest state (one per tick).
    pub message_id: u64,
    /// The torque acting now: the newest command in a motion, else zero.
    pub tau: [f64; 7],
    pub reported_tau: TauHistory,
    pub f_ext: [f64; 3],
    pub load: Load,
    pub errors: [bool; ERROR_COUNT],
    pub reflex_reason: [bool; ERROR_COUNT],
    pub pending_reflex: Vec<String>,
    pub faults: StateFaults,
    pub q: [f64; 7],
    pub dq: [f64; 7],
    pub pose: [f64; 16],
    pub events: Vec<WireEvent>,
    pub torques: VecDeque<(u64, [f64; 7])>,
}

impl World {
    pub(crate) fn new(q: [f64; 7], pose: [f64; 16]) -> World {
        World {
            mode: Mode::Idle,
            client: None,
            link_down: false,
            message_id: 0,
            tau: [0.0; 7],
            reported_tau: TauHistory::new(),
            f_ext: [0.0; 3],
            load: Load::NONE,
            errors: [false; ERROR_COUNT],
            reflex_reason: [false; ERROR_COUNT],
            pending_reflex: Vec::new(),
            faults: StateFaults::default(),
            q,
            dq: [0.0; 7],
            pose,
            events: Vec::new(),
            torques: VecDeque::new(),
        }
    }

    pub(crate) fn in_motion(&self) -> bool {
        matches!(self.mode, Mode::Move(_))
    }

    pub(crate) fn log_torque(&mut self, id: u64, tau: [f64; 7]) {
        if self.torques.len() == TORQUE_LOG_CAP {
            self.torques.pop_front();
        }
        self.torques.push_back((id, tau));
    }

    /// `(motion_generator_mode, controller_mode, robot_mode)` as the state reports them.
    pub(crate) fn wire_modes(&self) -> (u8, u8, u8) {
        let idle = (
            v5::MotionGeneratorMode::Idle.to_u8(),
            v5::ControllerMode::JointImpedance.to_u8(),
        );
        match &self.mode {
            Mode::Idle => (idle.0, idle.1, v5::RobotMode::Idle.to_u8()),
            Mode::Reflex => (idle.0, idle.1, v5::RobotMode::Reflex.to_u8()),
            Mode::Move(m) => (
                m.motion_generator,
                v5::ControllerMode::ExternalController.to_u8(),
                v5::RobotMode::Move.to_u8(),
            ),
        }
    }

    /// Leaves a motion: the robot's own controller holds the arm and reports no torque.
    pub(crate) fn go_idle(&mut self) {
        self.mode = Mode::Idle;
        self.tau = [0.0; 7];
    }
}

/// Everything the server threads and the handle share.
#[derive(Debug)]
pub(crate) struct Shared {
    pub cfg: SimRobotConfig,
    pub start: Instant,
    pub stop: AtomicBool,
    pub udp: UdpSocket,
    pub world: Mutex<World>,
    /// The connected session's socket, for replies from any thread. Lock after `world`.
    pub writer: Mutex<Option<TcpStream>>,
}

impl Shared {
    pub(crate) fn now_us(&self) -> u64 {
        self.start.elapsed().as_micros() as u64
    }

    pub(crate) fn record(&self, w: &mut World, kind: WireEventKind) {
        let at_us = self.now_us();
        w.events.push(WireEvent { at_us, kind });
    }

    /// Replies on the connected session; without one the reply is lost, as on a dead link.
    pub(crate) fn reply(&self, command: u32, command_id: u32, payload: &[u8]) {
        if let Some(stream) = lock(&self.writer).as_ref() {
            if let Err(e) = write_message(stream, HeaderLayout::Robot, command, command_id, payload)
            {
                tracing::debug!("fci-sim: reply to command {command}: {e}");
            }
        }
    }

    /// Stops the robot with a reflex: the error flags go into the state, a running `Move` is
    /// answered `ReflexAborted`, and new motions are refused until a recovery.
    pub(crate) fn raise_reflex(&self, w: &mut World, names: &[String]) {
        for name in names {
            if let Some(i) = Errors::index_of(name) {
                w.errors[i] = true;
                w.reflex_reason[i] = true;
            }
        }
        if let Mode::Move(m) = &w.mode {
            let status = v5::MoveStatus::ReflexAborted.to_u8();
            self.reply(v5::Command::Move.to_u32(), m.command_id, &[status]);
        }
        w.mode = Mode::Reflex;
        w.tau = [0.0; 7];
        let errors = names.to_vec();
        self.record(w, WireEventKind::Reflex { errors });
    }
}
