//! [`FrankaIo`] with `franka-rs`: the torque loop on its own thread ([`control`]), the hand
//! on three of its own ([`hand`]), and the shim's node reading and writing both without ever
//! waiting on the robot.
//!
//! Threads and priorities, with `realtime = "enforce"`: the torque callback at
//! `control_priority`, the thread that steps the shim at `node_priority` (below it: the callback
//! may never wait for the node), the hand's threads at normal priority. With `"ignore"` every
//! thread runs at normal priority, so a test or a desk machine without PREEMPT_RT works too.

mod control;
mod hand;

use std::time::{Duration, Instant};

use fluentpick_robot::GripperCommand;

use super::config::{FrankaConfig, RealtimeMode};
use super::{ArmSample, Equilibrium, FrankaIo, RawGripper};

/// The franka-rs connection of a [`super::FrankaBackend`].
pub struct FrankaRsIo {
    realtime: RealtimeMode,
    node_priority: i32,
    control: control::Control,
    hand: hand::Hand,
}

impl std::fmt::Debug for FrankaRsIo {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FrankaRsIo")
            .field("fault", &self.control.fault())
            .finish()
    }
}

/// How long connecting and configuring, or stopping, may take before the backend gives up.
const TIMEOUT: Duration = Duration::from_secs(10);

impl FrankaRsIo {
    /// Connects to the arm and the hand, configures the arm (collision behaviour, load),
    /// checks its end-effector frame and starts the torque loop, holding where the arm is with
    /// `hold` stiffness (translational, rotational) until the first equilibrium arrives.
    pub fn connect(cfg: &FrankaConfig, hold: (f64, f64)) -> Result<Self, String> {
        let control = control::Control::start(cfg, hold, TIMEOUT)?;
        let gripper_address = if cfg.gripper_address.is_empty() {
            host_of(&cfg.address).to_string()
        } else {
            cfg.gripper_address.clone()
        };
        let hand = match hand::Hand::connect(&gripper_address) {
            Ok(h) => h,
            Err(e) => {
                let mut control = control;
                let _ = control.shutdown(TIMEOUT);
                return Err(format!("gripper at {gripper_address}: {e}"));
            }
        };
        Ok(FrankaRsIo {
            realtime: cfg.realtime,
            node_priority: cfg.node_priority,
            control,
            hand,
        })
    }
}

/// The host of `host` or `host:port`.
fn host_of(address: &str) -> &str {
    match address.rsplit_once(':') {
        Some((host, port)) if port.parse::<u16>().is_ok() => host,
        _ => address,
    }
}

/// Sets the calling thread's scheduling: SCHED_FIFO at `priority`, or normal with `None`.
fn set_thread_priority(priority: Option<i32>) -> Result<(), String> {
    match priority {
        Some(p) => franka::realtime::set_current_thread_scheduler_priority(p),
        None => {
            let param = libc::sched_param { sched_priority: 0 };
            // SAFETY: pthread_self() is the calling thread; param outlives the call.
            let rc = unsafe {
                libc::pthread_setschedparam(libc::pthread_self(), libc::SCHED_OTHER, &param)
            };
            if rc == 0 {
                Ok(())
            } else {
                Err(format!("pthread_setschedparam: error {rc}"))
            }
        }
    }
}

impl FrankaIo for FrankaRsIo {
    fn on_node_thread(&mut self) -> Result<(), String> {
        match self.realtime {
            RealtimeMode::Enforce => set_thread_priority(Some(self.node_priority)).map_err(|e| {
                format!(
                    "the shim's node thread at SCHED_FIFO {}: {e}",
                    self.node_priority
                )
            }),
            RealtimeMode::Ignore => Ok(()),
        }
    }
    fn sample(&mut self) -> ArmSample {
        self.control.sample()
    }
    fn set_equilibrium(&mut self, eq: &Equilibrium) {
        self.control.set_equilibrium(eq);
    }
    fn fault(&self) -> Option<String> {
        self.control.fault()
    }
    fn loop_started_ms(&self) -> u64 {
        self.control.loop_started_ms()
    }
    fn recover(&mut self) {
        self.control.recover();
    }
    fn shutdown(&mut self) -> Result<(), String> {
        let deadline = Instant::now() + TIMEOUT;
        let arm = self.control.shutdown(TIMEOUT);
        self.hand
            .shutdown(deadline.saturating_duration_since(Instant::now()));
        arm
    }
    fn gripper(&mut self, cmd: &GripperCommand) -> Result<(), String> {
        self.hand.command(cmd)
    }
    fn gripper_state(&mut self) -> Result<RawGripper, String> {
        self.hand.state()
    }
}

impl Drop for FrankaRsIo {
    fn drop(&mut self) {
        // A dropped connection still ends the torque loop the way the robot expects.
        let _ = self.shutdown();
    }
}
