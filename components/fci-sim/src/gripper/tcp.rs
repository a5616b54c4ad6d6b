//! The hand's TCP command channel.

use std::net::{SocketAddr, TcpListener, TcpStream};
use std::sync::Arc;

use franka::wire::HeaderLayout;
use franka::wire::gripper::{
    GRIPPER_VERSION, GraspRequest, GripperCommand, GripperConnectRequest, GripperConnectResponse,
    GripperConnectStatus, GripperMoveRequest, GripperStatus,
};
use zerocopy::little_endian::U16;
use zerocopy::{FromBytes, IntoBytes};

use super::{Client, GripperEventKind, Hand, Shared, Task, TaskKind};
use crate::lock;
use crate::net::{Message, accept_loop, for_each_message, write_message};

/// Accepts clients, each on a thread of its own, until the hand stops.
pub(crate) fn serve(shared: Arc<Shared>, listener: TcpListener) {
    let mut threads = Vec::new();
    let mut next_id = 0u64;
    accept_loop(listener, &shared.stop, |stream, peer| {
        next_id += 1;
        let (shared, id) = (Arc::clone(&shared), next_id);
        let spawned = std::thread::Builder::new()
            .name("fci-sim-hand-client".into())
            .spawn(move || serve_connection(&shared, id, stream, peer));
        match spawned {
            Ok(t) => threads.push(t),
            Err(e) => tracing::warn!("fci-sim gripper: client thread: {e}"),
        }
        threads.retain(|t: &std::thread::JoinHandle<()>| !t.is_finished());
    });
    for t in threads {
        let _ = t.join();
    }
}

fn serve_connection(shared: &Shared, id: u64, mut stream: TcpStream, peer: SocketAddr) {
    let mut connected = false;
    let layout = HeaderLayout::Gripper;
    for_each_message(
        &mut stream,
        layout,
        &shared.stop,
        peer,
        |stream, message| {
            let command = GripperCommand::from_u16(message.command as u16);
            if command == Some(GripperCommand::Connect) {
                connected = connect(shared, id, stream, peer, &message) || connected;
                return;
            }
            let mut hand = lock(&shared.hand);
            match command {
                Some(command) if connected => handle(shared, &mut hand, id, command, &message),
                _ => {
                    let fail = U16::new(GripperStatus::Fail.to_u16());
                    let _ = write_message(
                        stream,
                        layout,
                        message.command,
                        message.command_id,
                        fail.as_bytes(),
                    );
                }
            }
        },
    );
    if connected {
        let mut hand = lock(&shared.hand);
        // A motion whose client left has no one to answer; the fingers stop where they are.
        if hand.task.is_some_and(|t| t.client == id) {
            hand.task = None;
        }
        lock(&shared.clients).retain(|c| c.id != id);
    }
}

fn connect(
    shared: &Shared,
    id: u64,
    stream: &TcpStream,
    peer: SocketAddr,
    message: &Message,
) -> bool {
    let Ok((request, _)) = GripperConnectRequest::read_from_prefix(&message.payload) else {
        tracing::warn!("fci-sim gripper: short Connect from {peer}");
        return false;
    };
    let ok = request.version.get() == GRIPPER_VERSION;
    let status = if ok {
        GripperConnectStatus::Success
    } else {
        GripperConnectStatus::IncompatibleLibraryVersion
    };
    let response = GripperConnectResponse {
        status: U16::new(status.to_u16()),
        version: U16::new(GRIPPER_VERSION),
    };
    if ok {
        let mut hand = lock(&shared.hand);
        if let Ok(writer) = stream.try_clone() {
            let mut clients = lock(&shared.clients);
            clients.retain(|c| c.id != id);
            clients.push(Client {
                id,
                writer,
                udp: SocketAddr::new(peer.ip(), request.udp_port.get()),
            });
        }
        shared.record(&mut hand, GripperEventKind::Connected);
    }
    let _ = write_message(
        stream,
        HeaderLayout::Gripper,
        message.command,
        message.command_id,
        response.as_bytes(),
    );
    ok
}

fn handle(
    shared: &Shared,
    hand: &mut Hand,
    client: u64,
    command: GripperCommand,
    message: &Message,
) {
    let cfg = &shared.cfg;
    let id = message.command_id;
    let in_range = |w: f64| (0.0..=cfg.max_width + 1e-9).contains(&w);
    let task = match command {
        GripperCommand::Stop => {
            shared.record(hand, GripperEventKind::Stop);
            shared.reply(hand, client, command, id, GripperStatus::Success);
            shared.abort_task(hand);
            hand.grasped = false;
            return;
        }
        GripperCommand::Homing => {
            shared.record(hand, GripperEventKind::Homing);
            Some((TaskKind::HomingClose, 0.0, cfg.max_speed))
        }
        GripperCommand::Move => {
            let request = GripperMoveRequest::read_from_prefix(&message.payload).ok();
            request.and_then(|(r, _)| {
                let (width, speed) = (r.width.get(), r.speed.get());
                shared.record(hand, GripperEventKind::Move { width, speed });
                (in_range(width) && speed > 0.0).then_some((
                    TaskKind::Move,
                    width,
                    speed.min(cfg.max_speed),
                ))
            })
        }
        GripperCommand::Grasp => {
            let request = GraspRequest::read_from_prefix(&message.payload).ok();
            request.and_then(|(r, _)| {
                let (width, speed, force) = (r.width.get(), r.speed.get(), r.force.get());
                let (eps_in, eps_out) = (r.epsilon_inner.get(), r.epsilon_outer.get());
                shared.record(
                    hand,
                    GripperEventKind::Grasp {
                        width,
                        speed,
                        force,
                        eps_in,
                        eps_out,
                    },
                );
                let kind = TaskKind::Grasp {
                    width,
                    eps_in,
                    eps_out,
                };
                // The fingers close until they touch something or pass the tolerance band.
                let target = (width - eps_in).max(0.0);
                (in_range(width) && speed > 0.0 && force >= 0.0).then_some((
                    kind,
                    target,
                    speed.min(cfg.max_speed),
                ))
            })
        }
        GripperCommand::Connect => None,
    };
    let Some((kind, target, speed)) = task else {
        shared.reply(hand, client, command, id, GripperStatus::Fail);
        return;
    };
    shared.abort_task(hand);
    if target > hand.width || kind == TaskKind::HomingClose {
        // Opening (and homing) lets go of whatever was held.
        hand.grasped = false;
    }
    hand.task = Some(Task {
        command,
        command_id: id,
        client,
        kind,
        target,
        speed,
    });
}
