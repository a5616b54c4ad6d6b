//! The 1 kHz robot cycle: take the client's commands, check them, integrate, send a state.
//!
//! Commands are read from the same UDP socket the states leave from, because the client sends
//! to wherever its last state came from. A command received during tick k acts from tick k on,
//! so the client's loop sees the one-cycle delay a real robot has.

use std::io::ErrorKind;
use std::mem::size_of;
use std::net::SocketAddr;
use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

use franka::wire::f64s_to_f64;
use franka::wire::robot::v5;
use zerocopy::{FromBytes, IntoBytes};

use super::WireEventKind;
use super::state;
use super::world::{Mode, Shared, World};
use crate::arm::Arm;
use crate::clock::Ticker;
use crate::lock;

/// Robot time per tick.
const DT: f64 = 1e-3;

/// Ticks a motion may wait for its first command before the robot gives up on the client.
const STARTUP_GRACE: u64 = 1000;

/// The FER's joint velocity limits (rad/s); above them the robot stops with a reflex.
const MAX_JOINT_VELOCITY: [f64; 7] = [2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61];

/// A state held back by a fault, and when to send it.
struct Delayed {
    due: Instant,
    to: SocketAddr,
    bytes: Vec<u8>,
}

pub(crate) fn run(shared: Arc<Shared>, mut arm: Arm) {
    if let Err(e) = shared.udp.set_nonblocking(true) {
        tracing::error!("fci-sim: UDP socket: {e}");
        return;
    }
    let period = DT * (1.0 - shared.cfg.clock_skew_ppm * 1e-6);
    let mut ticker = Ticker::new(period);
    let mut delayed = Vec::new();
    while !shared.stop.load(Ordering::Relaxed) {
        ticker.wait();
        tick(&shared, &mut arm, &mut delayed);
        send_due(&shared, &mut delayed);
    }
}

fn tick(shared: &Shared, arm: &mut Arm, delayed: &mut Vec<Delayed>) {
    let mut w = lock(&shared.world);
    w.message_id += 1;
    let id = w.message_id;
    receive_commands(shared, &mut w);
    watch_commands(shared, &mut w, id);
    let injected = std::mem::take(&mut w.pending_reflex);
    if !injected.is_empty() {
        shared.raise_reflex(&mut w, &injected);
    }
    if w.load != arm.load() {
        arm.set_load(w.load);
    }

    if w.in_motion() {
        arm.step(&w.tau, &w.f_ext, DT);
        if (0..7).any(|i| arm.dq[i].abs() > MAX_JOINT_VELOCITY[i]) {
            shared.raise_reflex(&mut w, &["joint_velocity_violation".to_string()]);
            arm.hold();
        }
    } else {
        arm.hold();
    }

    let kin = arm.kinematics();
    w.q = arm.q;
    w.dq = arm.dq;
    w.pose = kin.pose;
    let tau = w.tau;
    w.reported_tau.put(id, tau);

    let Some(client) = w.client.filter(|_| !w.link_down) else {
        return;
    };
    let bytes = state::build(&shared.cfg, &w, arm, &kin).as_bytes().to_vec();
    let faults = w.faults;
    drop(w);
    let every = |n: u32| n > 0 && id % u64::from(n) == 0;
    if every(faults.drop_every) {
        return;
    }
    if every(faults.delay_every) {
        let due = Instant::now() + Duration::from_millis(faults.delay_ms);
        delayed.push(Delayed {
            due,
            to: client,
            bytes,
        });
        return;
    }
    send(shared, client, &bytes);
}

fn send(shared: &Shared, to: SocketAddr, bytes: &[u8]) {
    if let Err(e) = shared.udp.send_to(bytes, to) {
        tracing::debug!("fci-sim: state to {to}: {e}");
    }
}

fn send_due(shared: &Shared, delayed: &mut Vec<Delayed>) {
    if delayed.is_empty() {
        return;
    }
    let now = Instant::now();
    delayed.retain(|d| {
        if d.due > now {
            return true;
        }
        send(shared, d.to, &d.bytes);
        false
    });
}

/// Drains every command that arrived since the last tick, oldest first.
fn receive_commands(shared: &Shared, w: &mut World) {
    let mut buf = [0u8; 512];
    loop {
        match shared.udp.recv_from(&mut buf) {
            Ok((n, from)) => match v5::RobotCommand::read_from_bytes(&buf[..n]) {
                Ok(command) => on_command(shared, w, &command),
                Err(_) => tracing::debug!(
                    "fci-sim: {n}-byte datagram from {from}, want {}",
                    size_of::<v5::RobotCommand>()
                ),
            },
            Err(e) if e.kind() == ErrorKind::WouldBlock => return,
            Err(e) => {
                tracing::debug!("fci-sim: UDP receive: {e}");
                return;
            }
        }
    }
}

fn on_command(shared: &Shared, w: &mut World, command: &v5::RobotCommand) {
    let echo = command.message_id.get();
    let tau = f64s_to_f64(&command.control.tau_J_d);
    let finished = command.motion.motion_generation_finished != 0;
    let command_id = {
        let Mode::Move(m) = &mut w.mode else {
            return;
        };
        // Older than the newest command, or answering a state from before this motion.
        if echo < m.started_at || m.last_echo.is_some_and(|last| echo < last) {
            return;
        }
        m.last_echo = Some(echo);
        m.fresh = true;
        m.command_id
    };
    w.log_torque(echo, tau);
    let reference = w.reported_tau.get(echo).unwrap_or(w.tau);
    let limit = shared.cfg.torque_rate_limit;
    if (0..7).any(|i| (tau[i] - reference[i]).abs() > limit) {
        shared.raise_reflex(w, &["controller_torque_discontinuity".to_string()]);
        return;
    }
    w.tau = tau;
    if finished {
        w.go_idle();
        let status = v5::MoveStatus::Success.to_u8();
        shared.reply(v5::Command::Move.to_u32(), command_id, &[status]);
        shared.record(w, WireEventKind::MotionFinished);
    }
}

/// The robot's watchdog: a client that stops answering states gets a reflex.
fn watch_commands(shared: &Shared, w: &mut World, id: u64) {
    let Mode::Move(m) = &mut w.mode else {
        return;
    };
    let lagging = match m.last_echo {
        None => id - m.started_at > STARTUP_GRACE,
        Some(echo) => {
            m.close_tick();
            id - echo > shared.cfg.max_command_lag
        }
    };
    if lagging {
        shared.raise_reflex(w, &["communication_constraints_violation".to_string()]);
    }
}
