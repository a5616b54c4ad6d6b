//! The real-robot backend. [`FrankaBackend`] turns the shim's setpoints into calls on a
//! [`FrankaIo`], the boundary in franka-rs's own conventions (column-major `O_T_EE`,
//! quaternions `[x, y, z, w]`, wrench `O_F_ext_hat_K`). [`FrankaRsIo`] (cargo feature
//! `franka`) implements it with the `franka-rs` crate; tests use a double at the same boundary.
//!
//! This backend has NOT been run on a robot: it compiles against franka-rs 0.4 and passes the
//! backend contract tests through a test double only.

use fluentpick_robot::{
    Actuation, BackendError, EeState, GripperCommand, GripperStatus, RobotBackend,
};
use glam::{DMat3, DQuat, DVec3};

/// A robot state as franka-rs reports it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RawState {
    /// End-effector pose in the base frame, column-major 4×4.
    pub o_t_ee: [f64; 16],
    /// Estimated external wrench on the end effector, base frame: force then torque.
    pub o_f_ext_hat_k: [f64; 6],
}

/// The Franka Hand's state as franka-rs reports it, plus whether a command is executing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RawGripper {
    pub width: f64,
    pub max_width: f64,
    pub is_grasped: bool,
    pub busy: bool,
}

/// Everything the backend needs from a Franka, in franka-rs's conventions.
pub trait FrankaIo {
    fn state(&mut self) -> Result<RawState, String>;
    /// The equilibrium pose: position (m) and unit quaternion `[x, y, z, w]`.
    fn set_target(&mut self, position: [f64; 3], orientation_xyzw: [f64; 4]) -> Result<(), String>;
    /// Translational (N/m) and rotational (N·m/rad) stiffness per base axis.
    fn set_stiffness(
        &mut self,
        translational: [f64; 3],
        rotational: [f64; 3],
    ) -> Result<(), String>;
    /// Starts a gripper command without waiting for it.
    fn gripper(&mut self, cmd: &GripperCommand) -> Result<(), String>;
    fn gripper_state(&mut self) -> Result<RawGripper, String>;
}

/// A [`RobotBackend`] over any [`FrankaIo`].
#[derive(Debug)]
pub struct FrankaBackend<Io: FrankaIo> {
    io: Io,
    last: Option<(DVec3, DQuat)>,
    dt: f64,
    velocity: (DVec3, DVec3),
    last_stiffness: Option<([f64; 3], [f64; 3])>,
    sequence: i32,
    command_us: i64,
    now_us: i64,
    /// The last polled finger width, and the width when the last command went out: the real
    /// hand does not report when its fingers start, so the backend sees it in the width.
    polled_width: Option<f64>,
    width_at_command: Option<f64>,
    motion_start_us: i64,
}

/// Finger travel (m) that counts as the fingers having started: above the width's noise, and
/// 5 ms of travel at the hand's top speed.
const MOTION_START_TRAVEL_M: f64 = 0.0005;

impl<Io: FrankaIo> FrankaBackend<Io> {
    pub fn new(io: Io) -> Self {
        FrankaBackend {
            io,
            last: None,
            dt: 0.001,
            velocity: (DVec3::ZERO, DVec3::ZERO),
            last_stiffness: None,
            sequence: -1,
            command_us: 0,
            now_us: 0,
            polled_width: None,
            width_at_command: None,
            motion_start_us: 0,
        }
    }
    pub fn io(&self) -> &Io {
        &self.io
    }
    pub fn io_mut(&mut self) -> &mut Io {
        &mut self.io
    }
}

/// Position and orientation of a column-major homogeneous transform.
pub fn decompose(t: &[f64; 16]) -> (DVec3, DQuat) {
    let r = DMat3::from_cols_array(&[t[0], t[1], t[2], t[4], t[5], t[6], t[8], t[9], t[10]]);
    (
        DVec3::new(t[12], t[13], t[14]),
        DQuat::from_mat3(&r).normalize(),
    )
}

/// The column-major transform of a pose.
pub fn compose(p: DVec3, q: DQuat) -> [f64; 16] {
    let r = DMat3::from_quat(q).to_cols_array();
    [
        r[0], r[1], r[2], 0.0, r[3], r[4], r[5], 0.0, r[6], r[7], r[8], 0.0, p.x, p.y, p.z, 1.0,
    ]
}

impl<Io: FrankaIo> RobotBackend for FrankaBackend<Io> {
    fn read_state(&mut self, now_us: i64) -> Result<EeState, BackendError> {
        // The gripper's times are reported on the clock the shim steps on (the bus's).
        self.now_us = now_us;
        let raw = self.io.state().map_err(BackendError::Robot)?;
        if !raw
            .o_t_ee
            .iter()
            .chain(raw.o_f_ext_hat_k.iter())
            .all(|x| x.is_finite())
        {
            return Err(BackendError::Robot("non-finite robot state".into()));
        }
        let (p, q) = decompose(&raw.o_t_ee);
        // Velocity from consecutive 1 kHz poses (the measured twist is not in every FCI version).
        if let Some((p0, q0)) = self.last {
            let mut dq = q * q0.inverse();
            if dq.w < 0.0 {
                dq = -dq;
            }
            self.velocity = ((p - p0) / self.dt, dq.to_scaled_axis() / self.dt);
        }
        self.last = Some((p, q));
        let w = raw.o_f_ext_hat_k;
        Ok(EeState {
            position: p,
            orientation: q,
            linear_velocity: self.velocity.0,
            angular_velocity: self.velocity.1,
            external_force: DVec3::new(w[0], w[1], w[2]),
            external_torque: DVec3::new(w[3], w[4], w[5]),
        })
    }

    fn apply(&mut self, s: &Actuation) -> Result<(), BackendError> {
        let q = s.attractor_orientation;
        self.io
            .set_target(s.attractor_position.to_array(), [q.x, q.y, q.z, q.w])
            .map_err(BackendError::Robot)?;
        let k = (
            s.stiffness_translational.to_array(),
            s.stiffness_rotational.to_array(),
        );
        // Stiffness changes go out only when they change (a retune is not free on the robot).
        if self.last_stiffness != Some(k) {
            self.io
                .set_stiffness(k.0, k.1)
                .map_err(BackendError::Robot)?;
            self.last_stiffness = Some(k);
        }
        Ok(())
    }

    fn advance(&mut self, _now_us: i64, dt_s: f64) -> Result<(), BackendError> {
        // The robot runs on its own clock; only the velocity estimate needs the period.
        if dt_s.is_finite() && dt_s > 0.0 {
            self.dt = dt_s;
        }
        Ok(())
    }

    fn gripper_command(&mut self, sequence: i32, cmd: &GripperCommand) -> Result<(), BackendError> {
        self.sequence = sequence;
        self.command_us = self.now_us;
        self.width_at_command = self.polled_width;
        self.motion_start_us = 0;
        self.io.gripper(cmd).map_err(BackendError::Gripper)
    }

    fn gripper_state(&mut self) -> Result<GripperStatus, BackendError> {
        let g = self.io.gripper_state().map_err(BackendError::Gripper)?;
        if self.sequence >= 0 && self.motion_start_us == 0 {
            // The first poll after a command is the reference when none came before it.
            let from = *self.width_at_command.get_or_insert(g.width);
            if (g.width - from).abs() > MOTION_START_TRAVEL_M {
                self.motion_start_us = self.now_us;
            }
        }
        self.polled_width = Some(g.width);
        Ok(GripperStatus {
            width: g.width,
            max_width: g.max_width,
            is_grasped: g.is_grasped,
            busy: g.busy,
            moving: g.busy,
            last_sequence: self.sequence,
            last_command_utime: self.command_us,
            // Seen in the width, so up to one poll late.
            motion_start_utime: self.motion_start_us,
        })
    }
}

/// `franka-rs` at the boundary: a Cartesian target-control session and the gripper on a
/// worker thread (its calls block until the motion ends).
#[cfg(feature = "franka")]
pub use real::FrankaRsIo;

#[cfg(feature = "franka")]
mod real {
    use std::sync::mpsc::{Sender, channel};
    use std::sync::{Arc, Mutex};

    use franka::robot::target_control::TuningUpdate;
    use franka::{CartesianTargetControl, Gripper, RealtimeConfig, Robot, TargetControlOptions};

    use super::{FrankaIo, RawGripper, RawState};
    use fluentpick_robot::{GripperAction, GripperCommand};

    /// The lowest Cartesian stiffness franka-rs's live tuning accepts; "compliant" maps to it.
    const MIN_STIFFNESS: f64 = 50.0;
    const MAX_STIFFNESS: f64 = 3000.0;

    pub struct FrankaRsIo {
        control: CartesianTargetControl,
        gripper_tx: Sender<GripperCommand>,
        gripper: Arc<Mutex<RawGripper>>,
    }

    impl std::fmt::Debug for FrankaRsIo {
        fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            f.write_str("FrankaRsIo")
        }
    }

    impl FrankaRsIo {
        /// Connects to the arm and the hand at `address` and starts Cartesian target control.
        pub fn connect(address: &str) -> Result<Self, String> {
            let robot =
                Arc::new(Robot::new(address, RealtimeConfig::Enforce).map_err(|e| e.to_string())?);
            // Kinesthetic teaching moves the arm far from where the session started.
            let options = TargetControlOptions {
                max_deviation: 1.5,
                max_angular_deviation: std::f64::consts::PI,
                ..TargetControlOptions::default()
            };
            let control = robot
                .start_cartesian_target_control(options)
                .map_err(|e| e.to_string())?;
            let hand = Gripper::new(address).map_err(|e| e.to_string())?;
            let first = hand.read_once().map_err(|e| e.to_string())?;
            let state = Arc::new(Mutex::new(RawGripper {
                width: first.width,
                max_width: first.max_width,
                is_grasped: first.is_grasped,
                busy: false,
            }));
            let (tx, rx) = channel::<GripperCommand>();
            let shared = Arc::clone(&state);
            std::thread::spawn(move || {
                while let Ok(cmd) = rx.recv() {
                    if let Ok(mut s) = shared.lock() {
                        s.busy = true;
                    }
                    let result = match cmd.action {
                        GripperAction::Move => hand.move_gripper(cmd.width, cmd.speed),
                        GripperAction::Grasp => {
                            hand.grasp(cmd.width, cmd.speed, cmd.force, 0.08, 0.08)
                        }
                        GripperAction::Stop => hand.stop(),
                        GripperAction::Homing => hand.homing(),
                    };
                    if let Err(e) = result {
                        tracing::warn!("gripper command failed: {e}");
                    }
                    if let (Ok(g), Ok(mut s)) = (hand.read_once(), shared.lock()) {
                        *s = RawGripper {
                            width: g.width,
                            max_width: g.max_width,
                            is_grasped: g.is_grasped,
                            busy: false,
                        };
                    }
                }
            });
            Ok(FrankaRsIo {
                control,
                gripper_tx: tx,
                gripper: state,
            })
        }
    }

    impl FrankaIo for FrankaRsIo {
        fn state(&mut self) -> Result<RawState, String> {
            let s = self.control.state();
            Ok(RawState {
                o_t_ee: s.O_T_EE,
                o_f_ext_hat_k: s.O_F_ext_hat_K,
            })
        }
        fn set_target(
            &mut self,
            position: [f64; 3],
            orientation_xyzw: [f64; 4],
        ) -> Result<(), String> {
            self.control
                .set_target(position, orientation_xyzw)
                .map_err(|e| e.to_string())
        }
        fn set_stiffness(
            &mut self,
            translational: [f64; 3],
            _rotational: [f64; 3],
        ) -> Result<(), String> {
            // franka-rs tunes one Cartesian stiffness (its preset scaled); use the stiffest axis.
            let k = translational
                .iter()
                .cloned()
                .fold(0.0, f64::max)
                .clamp(MIN_STIFFNESS, MAX_STIFFNESS);
            let mut update = TuningUpdate::default();
            update.cartesian_stiffness = Some(k);
            self.control
                .tune(&update)
                .map(|_| ())
                .map_err(|e| e.to_string())
        }
        fn gripper(&mut self, cmd: &GripperCommand) -> Result<(), String> {
            self.gripper_tx.send(*cmd).map_err(|e| e.to_string())
        }
        fn gripper_state(&mut self) -> Result<RawGripper, String> {
            self.gripper.lock().map(|g| *g).map_err(|e| e.to_string())
        }
    }
}
