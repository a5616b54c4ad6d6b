//! The Franka Hand through franka-rs, whose calls block until the hand is done: one thread
//! runs the motions (move, grasp, homing), one sends Stops the moment they come (a Stop may
//! not wait behind the grasp it is to abort), and one reads the hand's state all the time, so
//! the width is fresh while the fingers move. The Stops go over a connection of their own: on
//! a shared one, franka-rs's reader waiting for the grasp's reply holds the socket in 10 ms
//! turns, and the Stop would wait for them.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, mpsc};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use fluentpick_robot::{GripperAction, GripperCommand};
use franka::Gripper;

use super::super::RawGripper;
use super::set_thread_priority;

/// Width tolerances of a grasp, m: any width counts, the scheduler judges the grasp itself.
const GRASP_EPSILON: f64 = 0.08;

pub(super) struct Hand {
    motions: Option<mpsc::Sender<GripperCommand>>,
    stops: Option<mpsc::Sender<()>>,
    shared: Arc<Shared>,
    threads: Vec<JoinHandle<()>>,
    /// The last reading taken from `shared.state`.
    last: Result<RawGripper, String>,
}

struct Shared {
    state: Mutex<Result<RawGripper, String>>,
    /// Motions sent and not yet finished.
    pending: AtomicUsize,
    /// A motion is executing on the hand now.
    running: AtomicBool,
    quit: AtomicBool,
}

impl Hand {
    pub(super) fn connect(address: &str) -> Result<Self, String> {
        let gripper = Arc::new(Gripper::new(address).map_err(|e| e.to_string())?);
        let stopper = Gripper::new(address).map_err(|e| format!("a second connection: {e}"))?;
        let first = gripper.read_once().map_err(|e| e.to_string())?;
        let first_state = RawGripper {
            width: first.width,
            max_width: first.max_width,
            is_grasped: first.is_grasped,
            busy: false,
        };
        let shared = Arc::new(Shared {
            state: Mutex::new(Ok(first_state)),
            pending: AtomicUsize::new(0),
            running: AtomicBool::new(false),
            quit: AtomicBool::new(false),
        });
        let (motion_tx, motion_rx) = mpsc::channel::<GripperCommand>();
        let (stop_tx, stop_rx) = mpsc::channel::<()>();
        let spawn = |name: &str, body: Box<dyn FnOnce() + Send>| {
            std::thread::Builder::new()
                .name(name.into())
                .spawn(move || {
                    // Below the control and node threads, whatever the caller runs at.
                    let _ = set_thread_priority(None);
                    body()
                })
                .map_err(|e| e.to_string())
        };
        let threads = vec![
            spawn("franka-hand", {
                let (g, s) = (Arc::clone(&gripper), Arc::clone(&shared));
                Box::new(move || run_motions(&g, &s, motion_rx))
            })?,
            spawn("franka-hand-stop", {
                Box::new(move || {
                    while stop_rx.recv().is_ok() {
                        if let Err(e) = stopper.stop() {
                            tracing::warn!("franka hand: stop failed: {e}");
                        }
                    }
                })
            })?,
            spawn("franka-hand-state", {
                let (g, s) = (gripper, Arc::clone(&shared));
                Box::new(move || poll_state(&g, &s))
            })?,
        ];
        Ok(Hand {
            motions: Some(motion_tx),
            stops: Some(stop_tx),
            last: Ok(first_state),
            shared,
            threads,
        })
    }

    /// A Stop goes out at once; a motion preempts the one running (as the hand's own
    /// interface would have it), so it never queues behind a long grasp.
    pub(super) fn command(&self, cmd: &GripperCommand) -> Result<(), String> {
        let gone = || "the hand's threads have ended".to_string();
        let stop = || {
            self.stops
                .as_ref()
                .ok_or_else(gone)?
                .send(())
                .map_err(|_| gone())
        };
        if cmd.action == GripperAction::Stop {
            return stop();
        }
        if self.shared.running.load(Ordering::Acquire) {
            stop()?;
        }
        self.shared.pending.fetch_add(1, Ordering::AcqRel);
        self.motions
            .as_ref()
            .ok_or_else(gone)?
            .send(*cmd)
            .map_err(|_| gone())
    }

    /// The newest reading without waiting: the node's 1 kHz cycle never waits on the
    /// thread that reads the hand (it runs at normal priority); while that thread writes, the
    /// reading before serves.
    pub(super) fn state(&mut self) -> Result<RawGripper, String> {
        match self.shared.state.try_lock() {
            Ok(s) => self.last = s.clone(),
            Err(std::sync::TryLockError::WouldBlock) => {}
            Err(std::sync::TryLockError::Poisoned(_)) => {
                return Err("the hand's state is poisoned".to_string());
            }
        }
        let mut g = self.last.clone()?;
        g.busy = self.shared.pending.load(Ordering::Acquire) > 0;
        Ok(g)
    }

    /// Ends the threads (a motion in progress is left to finish on the hand).
    pub(super) fn shutdown(&mut self, timeout: Duration) {
        self.shared.quit.store(true, Ordering::Relaxed);
        self.motions = None;
        self.stops = None;
        let deadline = Instant::now() + timeout;
        for t in self.threads.drain(..) {
            while !t.is_finished() && Instant::now() < deadline {
                std::thread::sleep(Duration::from_millis(1));
            }
            if t.is_finished() {
                let _ = t.join();
            }
        }
    }
}

fn run_motions(g: &Gripper, shared: &Shared, rx: mpsc::Receiver<GripperCommand>) {
    while let Ok(cmd) = rx.recv() {
        shared.running.store(true, Ordering::Release);
        let result = match cmd.action {
            GripperAction::Move => g.move_gripper(cmd.width, cmd.speed),
            GripperAction::Grasp => g.grasp(
                cmd.width,
                cmd.speed,
                cmd.force,
                GRASP_EPSILON,
                GRASP_EPSILON,
            ),
            GripperAction::Homing => g.homing(),
            GripperAction::Stop => g.stop(),
        };
        shared.running.store(false, Ordering::Release);
        shared.pending.fetch_sub(1, Ordering::AcqRel);
        match result {
            Ok(true) => {}
            Ok(false) => tracing::info!("franka hand: {:?} ended without success", cmd.action),
            Err(e) => tracing::info!("franka hand: {:?}: {e}", cmd.action),
        }
    }
}

fn poll_state(g: &Gripper, shared: &Shared) {
    while !shared.quit.load(Ordering::Relaxed) {
        let next = g.read_once().map(|s| RawGripper {
            width: s.width,
            max_width: s.max_width,
            is_grasped: s.is_grasped,
            busy: false,
        });
        let failed = next.is_err();
        if let Ok(mut s) = shared.state.lock() {
            *s = next.map_err(|e| e.to_string());
        }
        if failed {
            std::thread::sleep(Duration::from_millis(100));
        }
    }
}
