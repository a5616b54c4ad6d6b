//! The robot's TCP command channel: the `Connect` handshake and every v5 request.
//!
//! Every request is answered under its `command_id`, because the client blocks on that id
//! with no timeout. Only FCI v5 is accepted: franka-rs's `Auto` policy probes with v10 first
//! and, told the server speaks 5, reconnects as v5 on a new connection.

use std::net::{SocketAddr, TcpListener, TcpStream};
use std::sync::Arc;

use franka::robot_state::IDENTITY_TRANSFORM;
use franka::wire::robot::v5::{self, Command};
use franka::wire::{HeaderLayout, f64s_to_f64, f64s_to_wire};
use zerocopy::{FromBytes, FromZeros, IntoBytes};

use super::WireEventKind;
use super::world::{Mode, Motion, Shared, World};
use crate::arm::Load;
use crate::lock;
use crate::net::{Message, accept_loop, for_each_message, write_message};

pub(crate) fn serve(shared: Arc<Shared>, listener: TcpListener) {
    accept_loop(listener, &shared.stop, |stream, peer| {
        serve_connection(&shared, stream, peer)
    });
}

fn serve_connection(shared: &Shared, mut stream: TcpStream, peer: SocketAddr) {
    let mut connected = false;
    let layout = HeaderLayout::Robot;
    for_each_message(
        &mut stream,
        layout,
        &shared.stop,
        peer,
        |stream, message| {
            if message.command == Command::Connect.to_u32() {
                connected = connect(shared, stream, peer, &message) || connected;
            } else if connected {
                handle(shared, &message);
            } else {
                let not_possible = v5::CommandStatus::CommandNotPossibleRejected.to_u8();
                let _ = write_message(
                    stream,
                    layout,
                    message.command,
                    message.command_id,
                    &[not_possible],
                );
            }
        },
    );
    if connected {
        end_session(shared);
    }
}

/// Answers a `Connect`; returns whether a v5 session started.
fn connect(shared: &Shared, stream: &TcpStream, peer: SocketAddr, message: &Message) -> bool {
    let Ok((request, _)) = v5::ConnectRequest::read_from_prefix(&message.payload) else {
        tracing::warn!("fci-sim: short Connect from {peer}");
        return false;
    };
    let version = request.version.get();
    if version != v5::ROBOT_VERSION {
        let response = v5::ConnectResponse::new(
            v5::ConnectStatus::IncompatibleLibraryVersion,
            v5::ROBOT_VERSION,
        );
        let _ = write_message(
            stream,
            HeaderLayout::Robot,
            message.command,
            message.command_id,
            response.as_bytes(),
        );
        let mut w = lock(&shared.world);
        shared.record(&mut w, WireEventKind::ConnectRejected { version });
        return false;
    }
    *lock(&shared.writer) = stream.try_clone().ok();
    let mut w = lock(&shared.world);
    w.client = Some(SocketAddr::new(peer.ip(), request.udp_port.get()));
    w.link_down = false;
    shared.record(&mut w, WireEventKind::Connected { version });
    let response = v5::ConnectResponse::new(v5::ConnectStatus::Success, v5::ROBOT_VERSION);
    shared.reply(message.command, message.command_id, response.as_bytes());
    true
}

/// The session is gone: stop streaming, and a motion it ran ends in a reflex, as on a robot
/// whose controller stopped hearing from its client.
fn end_session(shared: &Shared) {
    *lock(&shared.writer) = None;
    let mut w = lock(&shared.world);
    if !w.link_down {
        shared.record(&mut w, WireEventKind::StreamStopped);
    }
    w.client = None;
    w.link_down = false;
    if w.in_motion() {
        shared.raise_reflex(&mut w, &["communication_constraints_violation".to_string()]);
    }
    shared.record(&mut w, WireEventKind::Disconnected);
}

fn handle(shared: &Shared, message: &Message) {
    let mut w = lock(&shared.world);
    let w = &mut *w;
    let payload = &message.payload;
    match Command::from_u32(message.command) {
        Some(Command::Move) => start_move(shared, w, message),
        Some(Command::StopMove) => stop_move(shared, w, message),
        Some(Command::AutomaticErrorRecovery) => recover(shared, w, message),
        Some(Command::SetCollisionBehavior) => {
            let event = v5::SetCollisionBehaviorRequest::read_from_prefix(payload)
                .ok()
                .map(|(r, _)| WireEventKind::CollisionBehavior {
                    lower_torque_acc: f64s_to_f64(&r.lower_torque_thresholds_acceleration),
                    upper_torque_acc: f64s_to_f64(&r.upper_torque_thresholds_acceleration),
                    lower_torque_nom: f64s_to_f64(&r.lower_torque_thresholds_nominal),
                    upper_torque_nom: f64s_to_f64(&r.upper_torque_thresholds_nominal),
                    lower_force_acc: f64s_to_f64(&r.lower_force_thresholds_acceleration),
                    upper_force_acc: f64s_to_f64(&r.upper_force_thresholds_acceleration),
                    lower_force_nom: f64s_to_f64(&r.lower_force_thresholds_nominal),
                    upper_force_nom: f64s_to_f64(&r.upper_force_thresholds_nominal),
                });
            setter(shared, w, message, event);
        }
        Some(Command::SetLoad) => {
            let load = v5::SetLoadRequest::read_from_prefix(payload)
                .ok()
                .map(|(r, _)| Load {
                    mass: r.m_load.get(),
                    f_x_cload: f64s_to_f64(&r.F_x_Cload),
                    inertia: f64s_to_f64(&r.I_load),
                });
            let event = load.map(|l| WireEventKind::Load {
                mass: l.mass,
                f_x_cload: l.f_x_cload,
                inertia: l.inertia,
            });
            if setter(shared, w, message, event) {
                w.load = load.unwrap_or(Load::NONE);
            }
        }
        Some(
            Command::SetJointImpedance
            | Command::SetCartesianImpedance
            | Command::SetGuidingMode
            | Command::SetEEToK
            | Command::SetNEToEE
            | Command::SetFilters,
        ) => {
            let event = WireEventKind::OtherSetter {
                command: message.command,
            };
            setter(shared, w, message, Some(event));
        }
        Some(Command::GetCartesianLimit) => {
            let mut response = v5::GetCartesianLimitResponse::new_zeroed();
            response.object_frame = f64s_to_wire(&IDENTITY_TRANSFORM);
            record_other(shared, w, message);
            shared.reply(message.command, message.command_id, response.as_bytes());
        }
        Some(Command::LoadModelLibrary) => {
            // The client uses franka-rs's native FER model; there is no library to hand out.
            record_other(shared, w, message);
            let status = v5::LoadModelLibraryStatus::Error.to_u8();
            shared.reply(message.command, message.command_id, &[status]);
        }
        Some(Command::Connect) | None => {
            tracing::warn!("fci-sim: unknown command {}", message.command);
            let status = v5::CommandStatus::CommandNotPossibleRejected.to_u8();
            shared.reply(message.command, message.command_id, &[status]);
        }
    }
}

fn record_other(shared: &Shared, w: &mut World, message: &Message) {
    let command = message.command;
    shared.record(w, WireEventKind::OtherSetter { command });
}

/// Answers a setter; the robot refuses them during a motion. Returns whether it was taken.
fn setter(shared: &Shared, w: &mut World, message: &Message, event: Option<WireEventKind>) -> bool {
    let status = match event {
        _ if w.in_motion() => v5::GetterSetterStatus::CommandNotPossibleRejected,
        None => v5::GetterSetterStatus::InvalidArgumentRejected,
        Some(event) => {
            shared.record(w, event);
            v5::GetterSetterStatus::Success
        }
    };
    shared.reply(message.command, message.command_id, &[status.to_u8()]);
    status == v5::GetterSetterStatus::Success
}

/// Starts a torque motion: `MotionStarted` now, the terminal reply when it ends.
fn start_move(shared: &Shared, w: &mut World, message: &Message) {
    let request = v5::MoveRequest::read_from_prefix(&message.payload).ok();
    let external = v5::MoveControllerMode::ExternalController.to_u32();
    let status = match request {
        _ if !matches!(w.mode, Mode::Idle) => v5::MoveStatus::CommandNotPossibleRejected,
        Some((r, _)) if r.controller_mode.get() == external => {
            let (controller_mode, motion_generator_mode) =
                (r.controller_mode.get(), r.motion_generator_mode.get());
            match v5::MoveMotionGeneratorMode::from_u32(motion_generator_mode) {
                Some(mode) => {
                    // The state numbers motion generators from 1: 0 is Idle.
                    let reported = mode.to_u32() as u8 + 1;
                    w.mode = Mode::Move(Motion::new(message.command_id, reported, w.message_id));
                    w.tau = [0.0; 7];
                    w.reflex_reason = [false; franka::errors::ERROR_COUNT];
                    shared.record(
                        w,
                        WireEventKind::MoveStarted {
                            controller_mode,
                            motion_generator_mode,
                        },
                    );
                    v5::MoveStatus::MotionStarted
                }
                None => v5::MoveStatus::InvalidArgumentRejected,
            }
        }
        // Only the client's own torque controller is simulated.
        _ => v5::MoveStatus::InvalidArgumentRejected,
    };
    if status != v5::MoveStatus::MotionStarted {
        shared.record(w, WireEventKind::MoveRejected);
    }
    shared.reply(message.command, message.command_id, &[status.to_u8()]);
}

/// `StopMove` always succeeds; a running motion is answered `Preempted`.
fn stop_move(shared: &Shared, w: &mut World, message: &Message) {
    shared.record(w, WireEventKind::StopMove);
    let success = v5::StopMoveStatus::Success.to_u8();
    shared.reply(message.command, message.command_id, &[success]);
    if let Mode::Move(m) = &w.mode {
        let command_id = m.command_id;
        w.go_idle();
        let preempted = v5::MoveStatus::Preempted.to_u8();
        shared.reply(Command::Move.to_u32(), command_id, &[preempted]);
        shared.record(w, WireEventKind::Preempted);
    }
}

fn recover(shared: &Shared, w: &mut World, message: &Message) {
    let status = if w.in_motion() {
        v5::AutomaticErrorRecoveryStatus::CommandNotPossibleRejected
    } else {
        w.errors = [false; franka::errors::ERROR_COUNT];
        w.go_idle();
        shared.record(w, WireEventKind::Recovery);
        v5::AutomaticErrorRecoveryStatus::Success
    };
    shared.reply(message.command, message.command_id, &[status.to_u8()]);
}
