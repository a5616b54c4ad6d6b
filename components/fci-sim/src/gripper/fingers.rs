//! The hand's 1 kHz tick: move the fingers for the running task, send states.

use std::net::SocketAddr;
use std::sync::atomic::Ordering;

use franka::wire::gripper::{GripperState, GripperStatus};
use zerocopy::IntoBytes;
use zerocopy::little_endian::{F64, U16, U32};

use super::{Hand, Shared, Task, TaskKind};
use crate::clock::Ticker;
use crate::lock;

const DT: f64 = 1e-3;

/// What the hand reports as its temperature (°C).
const TEMPERATURE: u16 = 30;

pub(crate) fn run(shared: &Shared) {
    let ticks_per_state = (1.0 / (shared.cfg.state_hz.max(1.0) * DT)).round().max(1.0) as u64;
    let mut ticker = Ticker::new(DT);
    let mut tick = 0u64;
    let mut message_id = 0u32;
    while !shared.stop.load(Ordering::Relaxed) {
        ticker.wait();
        tick += 1;
        let mut hand = lock(&shared.hand);
        advance(shared, &mut hand);
        if tick % ticks_per_state != 0 {
            continue;
        }
        // The client reads the id as milliseconds, so it follows the clock.
        let now_ms = shared.start.elapsed().as_millis() as u32;
        message_id = now_ms.max(message_id + 1);
        let state = GripperState {
            message_id: U32::new(message_id),
            width: F64::new(hand.width),
            max_width: F64::new(shared.cfg.max_width),
            is_grasped: u8::from(hand.grasped),
            temperature: U16::new(TEMPERATURE),
        };
        drop(hand);
        let to: Vec<SocketAddr> = lock(&shared.clients).iter().map(|c| c.udp).collect();
        for client in to {
            send(shared, client, state.as_bytes());
        }
    }
}

fn send(shared: &Shared, to: SocketAddr, bytes: &[u8]) {
    if let Err(e) = shared.udp.send_to(bytes, to) {
        tracing::debug!("fci-sim gripper: state to {to}: {e}");
    }
}

/// Moves the fingers one tick toward the task's target, stopping on an object when closing
/// onto it, and answers the task when the fingers got where they go.
fn advance(shared: &Shared, hand: &mut Hand) {
    let Some(task) = hand.task else {
        return;
    };
    let contact = hand.object.filter(|&o| task.target < o && hand.width >= o);
    let stop_at = contact.unwrap_or(task.target);
    let step = task.speed * DT;
    let gap = stop_at - hand.width;
    if gap.abs() > step {
        hand.width += step.copysign(gap);
        return;
    }
    hand.width = stop_at;
    finish(shared, hand, task, contact);
}

fn finish(shared: &Shared, hand: &mut Hand, task: Task, contact: Option<f64>) {
    let status = match task.kind {
        TaskKind::HomingClose => {
            hand.task = Some(Task {
                kind: TaskKind::HomingOpen,
                target: shared.cfg.max_width,
                ..task
            });
            return;
        }
        TaskKind::HomingOpen => GripperStatus::Success,
        TaskKind::Move if contact.is_some() => GripperStatus::Unsuccessful,
        TaskKind::Move => GripperStatus::Success,
        TaskKind::Grasp {
            width,
            eps_in,
            eps_out,
        } => {
            let held = contact.is_some_and(|o| o >= width - eps_in && o <= width + eps_out);
            hand.grasped = held;
            if held {
                GripperStatus::Success
            } else {
                GripperStatus::Unsuccessful
            }
        }
    };
    hand.task = None;
    shared.reply(hand, task.client, task.command, task.command_id, status);
}
