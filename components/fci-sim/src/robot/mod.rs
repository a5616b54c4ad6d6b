//! The simulated FER: an FCI v5 server on loopback with a dynamic arm behind it.
//!
//! Two threads run it. The TCP thread serves one client connection at a time and answers every
//! request. The tick thread runs the 1 kHz cycle: it reads the client's torque commands,
//! integrates the arm and sends a state datagram. The handle reads what happened (events,
//! torques, the arm) and injects faults and forces.

mod state;
mod tcp;
mod tick;
mod world;

use std::net::{Shutdown, TcpListener, UdpSocket};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Instant;

use franka::Errors;
use franka::wire::robot::v5;

use crate::arm::Arm;
pub use crate::config::SimRobotConfig;
use crate::lock;
use world::{Mode, Shared, World};

/// State datagrams to lose or hold back, counted by state id.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct StateFaults {
    /// Drop every Nth state (0: none).
    pub drop_every: u32,
    /// Hold back every Nth state (0: none) for `delay_ms`, so it arrives late, after newer ones.
    pub delay_every: u32,
    pub delay_ms: u64,
}

/// Something the robot received or did, with the server time it happened.
#[derive(Debug, Clone, PartialEq)]
pub struct WireEvent {
    /// Microseconds since [`SimRobot::start`].
    pub at_us: u64,
    pub kind: WireEventKind,
}

// A few events a session: the thresholds' size does not matter.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq)]
pub enum WireEventKind {
    /// A v5 session started.
    Connected {
        version: u16,
    },
    /// A `Connect` with another version was refused (franka-rs's v10 probe).
    ConnectRejected {
        version: u16,
    },
    CollisionBehavior {
        lower_torque_acc: [f64; 7],
        upper_torque_acc: [f64; 7],
        lower_torque_nom: [f64; 7],
        upper_torque_nom: [f64; 7],
        lower_force_acc: [f64; 6],
        upper_force_acc: [f64; 6],
        lower_force_nom: [f64; 6],
        upper_force_nom: [f64; 6],
    },
    Load {
        mass: f64,
        f_x_cload: [f64; 3],
        inertia: [f64; 9],
    },
    /// Any other setter or query that was taken, by its v5 command id.
    OtherSetter {
        command: u32,
    },
    /// A `Move` was answered `MotionStarted`; the request's modes.
    MoveStarted {
        controller_mode: u32,
        motion_generator_mode: u32,
    },
    /// The client's finished flag arrived and the `Move` was answered `Success`.
    MotionFinished,
    StopMove,
    /// A `StopMove` ended a running motion, answered `Preempted`.
    Preempted,
    Reflex {
        errors: Vec<String>,
    },
    /// `automatic_error_recovery` cleared the errors.
    Recovery,
    /// A `Move` was refused (in a reflex, during a motion, or not a torque motion).
    MoveRejected,
    /// The state stream stopped: `drop_link`, the session's end, or the server's.
    StreamStopped,
    /// A v5 session's connection ended.
    Disconnected,
}

/// A running simulated robot; dropping it stops the threads and closes the sockets.
#[derive(Debug)]
pub struct SimRobot {
    shared: Arc<Shared>,
    address: String,
    threads: Vec<JoinHandle<()>>,
}

impl SimRobot {
    /// Starts the robot on loopback ports picked by the system.
    pub fn start(cfg: SimRobotConfig) -> std::io::Result<SimRobot> {
        let listener = TcpListener::bind("127.0.0.1:0")?;
        let address = listener.local_addr()?.to_string();
        let udp = UdpSocket::bind("127.0.0.1:0")?;
        let arm = Arm::new(&cfg);
        let world = World::new(arm.q, arm.kinematics().pose);
        let shared = Arc::new(Shared {
            cfg,
            start: Instant::now(),
            stop: AtomicBool::new(false),
            udp,
            world: Mutex::new(world),
            writer: Mutex::new(None),
        });
        let mut robot = SimRobot {
            shared,
            address,
            threads: Vec::new(),
        };
        let shared = Arc::clone(&robot.shared);
        robot.threads.push(
            std::thread::Builder::new()
                .name("fci-sim-tick".into())
                .spawn(move || tick::run(shared, arm))?,
        );
        let shared = Arc::clone(&robot.shared);
        robot.threads.push(
            std::thread::Builder::new()
                .name("fci-sim-tcp".into())
                .spawn(move || tcp::serve(shared, listener))?,
        );
        Ok(robot)
    }

    /// `"127.0.0.1:PORT"`, for `franka::Robot::new`.
    pub fn address(&self) -> String {
        self.address.clone()
    }

    /// `O_T_EE` now, column-major.
    pub fn ee_pose(&self) -> [f64; 16] {
        lock(&self.shared.world).pose
    }

    pub fn q(&self) -> [f64; 7] {
        lock(&self.shared.world).q
    }

    pub fn dq(&self) -> [f64; 7] {
        lock(&self.shared.world).dq
    }

    pub fn robot_mode(&self) -> v5::RobotMode {
        match lock(&self.shared.world).mode {
            Mode::Idle => v5::RobotMode::Idle,
            Mode::Move(_) => v5::RobotMode::Move,
            Mode::Reflex => v5::RobotMode::Reflex,
        }
    }

    /// Everything of note so far, oldest first.
    pub fn events(&self) -> Vec<WireEvent> {
        lock(&self.shared.world).events.clone()
    }

    /// Every torque command received during a motion, with the state id it answers; the last
    /// 120 s are kept.
    pub fn torques(&self) -> Vec<(u64, [f64; 7])> {
        lock(&self.shared.world).torques.iter().copied().collect()
    }

    /// A person's force on the end effector (N, base frame), acting on the arm while it moves.
    /// The state reports the force the robot applies, `-f`.
    pub fn set_external_force(&self, f: [f64; 3]) {
        lock(&self.shared.world).f_ext = f;
    }

    /// Raises a reflex with this error (a name from `franka::ERROR_NAMES`) on the next tick.
    ///
    /// # Panics
    /// If the name is not an FCI error name.
    pub fn inject_reflex(&self, error_name: &str) {
        assert!(
            Errors::index_of(error_name).is_some(),
            "not an FCI error name: {error_name}"
        );
        let mut w = lock(&self.shared.world);
        w.pending_reflex.push(error_name.to_string());
    }

    /// Pulls the cable: no more states, and the TCP connection closes. A client that connects
    /// again gets a new session.
    pub fn drop_link(&self) {
        self.cut_link();
    }

    fn cut_link(&self) {
        let mut w = lock(&self.shared.world);
        if w.client.is_some() && !w.link_down {
            w.link_down = true;
            self.shared.record(&mut w, WireEventKind::StreamStopped);
        }
        if let Some(stream) = lock(&self.shared.writer).take() {
            let _ = stream.shutdown(Shutdown::Both);
        }
    }

    /// Late and lost states from now on.
    pub fn set_state_faults(&self, f: StateFaults) {
        lock(&self.shared.world).faults = f;
    }

    /// Stops the threads and closes the sockets (as dropping does).
    pub fn stop(self) {}
}

impl Drop for SimRobot {
    fn drop(&mut self) {
        self.shared.stop.store(true, Ordering::Relaxed);
        self.cut_link();
        for thread in self.threads.drain(..) {
            let _ = thread.join();
        }
    }
}
