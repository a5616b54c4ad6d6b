//! The simulated Franka Hand: the gripper protocol (version 3) on loopback.
//!
//! The TCP thread takes commands and answers `Stop` at once; a homing, move or grasp becomes
//! the running task, which the 1 kHz tick thread carries out by moving the fingers at the
//! commanded speed, answering it when it ends. A new task or a `Stop` aborts the running one,
//! which is answered `Aborted`, as the real hand does. Gripper states go out at `state_hz`.

mod fingers;
mod tcp;

use std::net::{Shutdown, SocketAddr, TcpListener, TcpStream, UdpSocket};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Instant;

use franka::wire::HeaderLayout;
use franka::wire::gripper::{GripperCommand, GripperStatus};
use zerocopy::IntoBytes;
use zerocopy::little_endian::U16;

use crate::lock;
use crate::net::write_message;

/// The simulated hand's parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct SimGripperConfig {
    /// Widest opening (m); also the width at start.
    pub max_width: f64,
    /// Fastest finger speed (m/s); faster requests are slowed to it.
    pub max_speed: f64,
    /// Gripper states per second.
    pub state_hz: f64,
    /// An object between the fingers this wide (m): closing fingers stop on it.
    pub object_width: Option<f64>,
}

impl Default for SimGripperConfig {
    fn default() -> SimGripperConfig {
        SimGripperConfig {
            max_width: 0.08,
            max_speed: 0.1,
            state_hz: 100.0,
            object_width: None,
        }
    }
}

/// Something the hand received or answered, with the server time it happened.
#[derive(Debug, Clone, PartialEq)]
pub struct GripperEvent {
    /// Microseconds since [`SimGripper::start`].
    pub at_us: u64,
    pub kind: GripperEventKind,
}

#[derive(Debug, Clone, PartialEq)]
pub enum GripperEventKind {
    Connected,
    Homing,
    Move {
        width: f64,
        speed: f64,
    },
    Grasp {
        width: f64,
        speed: f64,
        force: f64,
        eps_in: f64,
        eps_out: f64,
    },
    Stop,
    /// A reply went out.
    Replied {
        command: GripperCommand,
        status: GripperStatus,
    },
}

/// What the fingers are doing for the task.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum TaskKind {
    Move,
    Grasp {
        width: f64,
        eps_in: f64,
        eps_out: f64,
    },
    HomingClose,
    HomingOpen,
}

/// The running command: the fingers head for `target` at `speed`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Task {
    pub command: GripperCommand,
    pub command_id: u32,
    /// The connection it came on, which gets its reply.
    pub client: u64,
    pub kind: TaskKind,
    pub target: f64,
    pub speed: f64,
}

#[derive(Debug)]
pub(crate) struct Hand {
    pub width: f64,
    pub object: Option<f64>,
    pub grasped: bool,
    pub task: Option<Task>,
    pub events: Vec<GripperEvent>,
}

/// One connected client: like the hand's own server, several may be connected at once (a
/// program commanding it, another sending only its stops, a monitor).
#[derive(Debug)]
pub(crate) struct Client {
    pub id: u64,
    pub writer: TcpStream,
    pub udp: SocketAddr,
}

#[derive(Debug)]
pub(crate) struct Shared {
    pub cfg: SimGripperConfig,
    pub start: Instant,
    pub stop: AtomicBool,
    pub udp: UdpSocket,
    pub hand: Mutex<Hand>,
    /// The connected clients, for replies from any thread and the state stream. Lock after
    /// `hand`.
    pub clients: Mutex<Vec<Client>>,
}

impl Shared {
    pub(crate) fn record(&self, hand: &mut Hand, kind: GripperEventKind) {
        let at_us = self.start.elapsed().as_micros() as u64;
        hand.events.push(GripperEvent { at_us, kind });
    }

    /// Answers a command with a status and logs the reply.
    pub(crate) fn reply(
        &self,
        hand: &mut Hand,
        client: u64,
        command: GripperCommand,
        command_id: u32,
        status: GripperStatus,
    ) {
        let payload = U16::new(status.to_u16());
        let clients = lock(&self.clients);
        if let Some(stream) = clients.iter().find(|c| c.id == client).map(|c| &c.writer) {
            let sent = write_message(
                stream,
                HeaderLayout::Gripper,
                u32::from(command.to_u16()),
                command_id,
                payload.as_bytes(),
            );
            if let Err(e) = sent {
                tracing::debug!("fci-sim gripper: reply: {e}");
            }
        }
        self.record(hand, GripperEventKind::Replied { command, status });
    }

    /// Ends the running task, if any, with `Aborted`; the fingers stay where they are.
    pub(crate) fn abort_task(&self, hand: &mut Hand) {
        if let Some(task) = hand.task.take() {
            self.reply(
                hand,
                task.client,
                task.command,
                task.command_id,
                GripperStatus::Aborted,
            );
        }
    }
}

/// A running simulated hand; dropping it stops the threads and closes the sockets.
#[derive(Debug)]
pub struct SimGripper {
    shared: Arc<Shared>,
    address: String,
    threads: Vec<JoinHandle<()>>,
}

impl SimGripper {
    /// Starts the hand on loopback ports picked by the system, fingers open.
    pub fn start(cfg: SimGripperConfig) -> std::io::Result<SimGripper> {
        let listener = TcpListener::bind("127.0.0.1:0")?;
        let address = listener.local_addr()?.to_string();
        let udp = UdpSocket::bind("127.0.0.1:0")?;
        let hand = Hand {
            width: cfg.max_width,
            object: cfg.object_width,
            grasped: false,
            task: None,
            events: Vec::new(),
        };
        let shared = Arc::new(Shared {
            cfg,
            start: Instant::now(),
            stop: AtomicBool::new(false),
            udp,
            hand: Mutex::new(hand),
            clients: Mutex::new(Vec::new()),
        });
        let mut gripper = SimGripper {
            shared,
            address,
            threads: Vec::new(),
        };
        let shared = Arc::clone(&gripper.shared);
        gripper.threads.push(
            std::thread::Builder::new()
                .name("fci-sim-hand".into())
                .spawn(move || fingers::run(&shared))?,
        );
        let shared = Arc::clone(&gripper.shared);
        gripper.threads.push(
            std::thread::Builder::new()
                .name("fci-sim-hand-tcp".into())
                .spawn(move || tcp::serve(shared, listener))?,
        );
        Ok(gripper)
    }

    /// `"127.0.0.1:PORT"`, for `franka::Gripper::new`.
    pub fn address(&self) -> String {
        self.address.clone()
    }

    /// Finger opening now (m).
    pub fn width(&self) -> f64 {
        lock(&self.shared.hand).width
    }

    /// Everything of note so far, oldest first.
    pub fn events(&self) -> Vec<GripperEvent> {
        lock(&self.shared.hand).events.clone()
    }

    /// Puts an object between the fingers, or takes it away (a held object is then lost).
    pub fn set_object_width(&self, w: Option<f64>) {
        let mut hand = lock(&self.shared.hand);
        hand.object = w;
        if w.is_none() {
            hand.grasped = false;
        }
    }
}

impl Drop for SimGripper {
    fn drop(&mut self) {
        self.shared.stop.store(true, Ordering::Relaxed);
        for c in lock(&self.shared.clients).drain(..) {
            let _ = c.writer.shutdown(Shutdown::Both);
        }
        for thread in self.threads.drain(..) {
            let _ = thread.join();
        }
    }
}
