//! The torque loop: one thread that owns the `franka::Robot`, configures it, runs
//! `control_torques` with the impedance law, and after a fault waits for a recovery.
//!
//! The hand-over with the node is two triple buffers, wait-free on both sides: equilibria in,
//! samples out. The callback holds where the arm is when no equilibrium arrived for
//! `node_timeout_ms` (the node stalled or died) and after every (re)start until the node
//! hands over a new one.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, mpsc};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use franka::{Frame, FrankaError, Model, RealtimeConfig, Robot, RobotOptions, RobotState, Torques};
use triple_buffer::{Input, Output};

use super::super::config::{FrankaConfig, RealtimeMode};
use super::super::impedance::{self, Arm, Equilibrium, Gains};
use super::super::{ArmSample, check_end_effector};
use super::set_thread_priority;

/// What the node side holds of the torque loop.
pub(super) struct Control {
    equilibria: Input<Equilibrium>,
    samples: Output<ArmSample>,
    shared: Arc<Shared>,
    thread: Option<JoinHandle<()>>,
}

#[derive(Default)]
struct Shared {
    stop: AtomicBool,
    recover: AtomicBool,
    fault: Mutex<Option<String>>,
    /// The robot time of the running loop's first state (`u64::MAX` before a recovered
    /// loop's first state).
    loop_start_ms: AtomicU64,
}

impl Shared {
    fn set_fault(&self, why: Option<String>) {
        if let Ok(mut f) = self.fault.lock() {
            *f = why;
        }
    }
}

/// Node-side halves of the buffers, sent back once the robot is connected and configured.
type Ready = Result<(Input<Equilibrium>, Output<ArmSample>), String>;

impl Control {
    /// Connects on a new thread (franka-rs raises the thread that connects to SCHED_FIFO 99,
    /// so that is the control thread, never the caller) and waits until the loop runs.
    pub(super) fn start(
        cfg: &FrankaConfig,
        hold: (f64, f64),
        timeout: Duration,
    ) -> Result<Self, String> {
        let shared = Arc::new(Shared::default());
        let (ready_tx, ready_rx) = mpsc::channel::<Ready>();
        let thread = {
            let (cfg, shared) = (cfg.clone(), Arc::clone(&shared));
            std::thread::Builder::new()
                .name("franka-control".into())
                .spawn(move || run(&cfg, hold, &shared, ready_tx))
                .map_err(|e| e.to_string())?
        };
        let (equilibria, samples) = match ready_rx.recv_timeout(timeout) {
            Ok(Ok(halves)) => halves,
            Ok(Err(e)) => {
                let _ = thread.join();
                return Err(e);
            }
            Err(_) => {
                shared.stop.store(true, Ordering::Relaxed);
                return Err(format!(
                    "the robot at {} did not answer within {timeout:?}",
                    cfg.address
                ));
            }
        };
        Ok(Control {
            equilibria,
            samples,
            shared,
            thread: Some(thread),
        })
    }

    pub(super) fn sample(&mut self) -> ArmSample {
        self.samples.update();
        *self.samples.peek_output_buffer()
    }

    pub(super) fn set_equilibrium(&mut self, eq: &Equilibrium) {
        self.equilibria.write(*eq);
    }

    pub(super) fn fault(&self) -> Option<String> {
        if self.thread.as_ref().is_some_and(|t| t.is_finished())
            && !self.shared.stop.load(Ordering::Relaxed)
        {
            return Some("the torque loop's thread ended (see the log)".into());
        }
        self.shared.fault.lock().ok().and_then(|f| f.clone())
    }

    pub(super) fn loop_started_ms(&self) -> u64 {
        self.shared.loop_start_ms.load(Ordering::Relaxed)
    }

    pub(super) fn recover(&self) {
        self.shared.recover.store(true, Ordering::Relaxed);
    }

    /// Finishes the motion (the robot stops the loop itself) and joins the thread.
    pub(super) fn shutdown(&mut self, timeout: Duration) -> Result<(), String> {
        self.shared.stop.store(true, Ordering::Relaxed);
        let Some(thread) = self.thread.take() else {
            return Ok(());
        };
        let deadline = Instant::now() + timeout;
        while !thread.is_finished() {
            if Instant::now() > deadline {
                return Err(format!("the torque loop did not end within {timeout:?}"));
            }
            std::thread::sleep(Duration::from_millis(1));
        }
        thread
            .join()
            .map_err(|_| "the torque loop panicked".to_string())
    }
}

/// Connects and configures: collision behaviour, load, the end-effector check, the model.
fn connect(cfg: &FrankaConfig) -> Result<(Robot, Model, RobotState), String> {
    let rt = match cfg.realtime {
        RealtimeMode::Enforce => RealtimeConfig::Enforce,
        RealtimeMode::Ignore => RealtimeConfig::Ignore,
    };
    let at = |what: &str, e: FrankaError| format!("{what} ({}): {e}", cfg.address);
    let robot = Robot::with_options(&cfg.address, RobotOptions::new(rt))
        .map_err(|e| at("connecting to the robot", e))?;
    match cfg.realtime {
        RealtimeMode::Enforce => set_thread_priority(Some(cfg.control_priority)).map_err(|e| {
            format!(
                "the torque loop at SCHED_FIFO {}: {e}",
                cfg.control_priority
            )
        })?,
        // franka-rs raised this thread anyway; without real-time it must not starve the rest.
        RealtimeMode::Ignore => {
            let _ = set_thread_priority(None);
        }
    }
    let c = &cfg.collision;
    robot
        .set_collision_behavior(
            c.lower_torque,
            c.upper_torque,
            c.lower_torque,
            c.upper_torque,
            c.lower_force,
            c.upper_force,
            c.lower_force,
            c.upper_force,
        )
        .map_err(|e| at("setting the collision behaviour", e))?;
    let l = &cfg.load;
    robot
        .set_load(l.mass, l.center_of_mass, l.inertia)
        .map_err(|e| at("setting the load", e))?;
    let state = robot.read_once().map_err(|e| at("reading the state", e))?;
    check_end_effector(&state.F_T_EE, &cfg.end_effector)?;
    let model = robot.load_model().map_err(|e| at("loading the model", e))?;
    Ok((robot, model, state))
}

/// The equilibrium that holds the pose `o_t_ee`.
fn hold_at(o_t_ee: &[f64; 16], (kt, kr): (f64, f64)) -> Equilibrium {
    let (p, q) = super::super::decompose(o_t_ee);
    Equilibrium {
        position: p.to_array(),
        orientation_xyzw: [q.x, q.y, q.z, q.w],
        stiffness_translational: [kt; 3],
        stiffness_rotational: [kr; 3],
        based_on_ms: 0,
    }
}

fn sample_of(s: &RobotState, twist: [f64; 6]) -> ArmSample {
    ArmSample {
        robot_time_ms: s.time.as_millis(),
        o_t_ee: s.O_T_EE,
        twist,
        o_f_ext_hat_k: s.O_F_ext_hat_K,
    }
}

/// What ended a torque loop, for the bus and the log.
fn describe(e: &FrankaError) -> String {
    match e {
        FrankaError::Control(c) => {
            let first = c.message.lines().next().unwrap_or_default();
            let errors = c.last_motion_errors.names();
            if errors.is_empty() {
                first.to_string()
            } else {
                format!("reflex {}: {first}", errors.join(", "))
            }
        }
        other => other.to_string(),
    }
}

/// The control thread's body.
fn run(cfg: &FrankaConfig, hold: (f64, f64), shared: &Shared, ready: mpsc::Sender<Ready>) {
    let (mut robot, mut model, state) = match connect(cfg) {
        Ok(r) => r,
        Err(e) => {
            let _ = ready.send(Err(e));
            return;
        }
    };
    let (eq_in, mut equilibria) = triple_buffer::triple_buffer(&hold_at(&state.O_T_EE, hold));
    let (mut samples, out) = triple_buffer::triple_buffer(&sample_of(&state, [0.0; 6]));
    if ready.send(Ok((eq_in, out))).is_err() {
        return;
    }
    let node_timeout_ms = cfg.node_timeout_ms.ceil() as u64;
    let stop: &AtomicBool = &shared.stop;
    while !stop.load(Ordering::Relaxed) {
        let mut gains = Gains {
            damping_ratio: cfg.damping_ratio,
            nullspace_stiffness: cfg.nullspace_stiffness,
            q_nullspace: [0.0; 7],
        };
        let mut holding: Option<Equilibrium> = None;
        let mut since_update_ms = 0u64;
        let mut first = true;
        let mut start_ms = 0u64;
        let result = robot.control_torques(
            |s: &RobotState, period: franka::Duration| {
                if first {
                    // Each (re)start holds where the arm is until the node speaks from a
                    // state of this loop, and keeps the elbow where it is now.
                    first = false;
                    start_ms = s.time.as_millis();
                    gains.q_nullspace = s.q;
                    holding = Some(hold_at(&s.O_T_EE, hold));
                }
                let jacobian = model.zero_jacobian(Frame::EndEffector, s);
                let coriolis = model.coriolis(s);
                samples.write(sample_of(s, impedance::twist(&jacobian, &s.dq)));
                shared.loop_start_ms.store(start_ms, Ordering::Relaxed);
                if equilibria.update() && equilibria.peek_output_buffer().based_on_ms >= start_ms {
                    since_update_ms = 0;
                    holding = None;
                } else {
                    since_update_ms += period.as_millis();
                    if since_update_ms > node_timeout_ms && holding.is_none() {
                        holding = Some(hold_at(&s.O_T_EE, hold));
                    }
                }
                let eq = holding.as_ref().unwrap_or(equilibria.peek_output_buffer());
                let arm = Arm {
                    o_t_ee: &s.O_T_EE,
                    jacobian: &jacobian,
                    q: &s.q,
                    dq: &s.dq,
                    coriolis: &coriolis,
                };
                let mut t = Torques::new(impedance::torques(&arm, eq, &gains));
                t.motion_finished = stop.load(Ordering::Relaxed);
                t
            },
            // The authors' controllers limit the torque rate to 1 N m per ms.
            true,
            cfg.cutoff_frequency,
        );
        let Err(e) = result else {
            break; // finished on request
        };
        let why = describe(&e);
        tracing::error!("franka: the torque loop ended: {why}");
        // A RECOVER asked for before this fault is not one for it.
        shared.recover.store(false, Ordering::Relaxed);
        // A lost link leaves franka-rs's connection closed: recovering is connecting anew.
        let link_lost = matches!(e, FrankaError::Network(_));
        shared.set_fault(Some(why.clone()));
        match wait_for_recovery(cfg, shared, &robot, &why, link_lost) {
            Recovery::Recovered => {}
            Recovery::Reconnected(r, m) => {
                robot = *r;
                model = *m;
            }
            Recovery::Stopped => return,
        }
    }
}

enum Recovery {
    Recovered,
    Reconnected(Box<Robot>, Box<Model>),
    Stopped,
}

/// After a fault: waits for a RECOVER, then runs libfranka's automatic error recovery (or
/// connects anew when the link was lost); a failed attempt stays a fault, with its reason.
fn wait_for_recovery(
    cfg: &FrankaConfig,
    shared: &Shared,
    robot: &Robot,
    why: &str,
    link_lost: bool,
) -> Recovery {
    loop {
        if shared.stop.load(Ordering::Relaxed) {
            return Recovery::Stopped;
        }
        if shared.recover.swap(false, Ordering::Relaxed) {
            tracing::info!("franka: recovering from: {why}");
            if link_lost {
                // A robot that lost its client mid-motion is in a reflex of its own
                // (communication constraints): recover it on the new connection too.
                let connected = connect(cfg).and_then(|(r, m, _)| {
                    r.automatic_error_recovery()
                        .map_err(|e| format!("recovery after connecting: {e}"))?;
                    Ok((r, m))
                });
                match connected {
                    Ok((r, m)) => {
                        shared.loop_start_ms.store(u64::MAX, Ordering::Relaxed);
                        shared.set_fault(None);
                        return Recovery::Reconnected(Box::new(r), Box::new(m));
                    }
                    Err(e) => shared.set_fault(Some(format!("{why}; reconnecting failed: {e}"))),
                }
            } else {
                match robot.automatic_error_recovery() {
                    Ok(()) => {
                        shared.loop_start_ms.store(u64::MAX, Ordering::Relaxed);
                        shared.set_fault(None);
                        return Recovery::Recovered;
                    }
                    Err(e) => shared.set_fault(Some(format!("{why}; recovery failed: {e}"))),
                }
            }
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}
