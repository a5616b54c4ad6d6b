//! The real-robot backend. [`FrankaBackend`] turns the shim's setpoints into equilibria for a
//! [`FrankaIo`], the boundary in franka-rs's conventions (column-major `O_T_EE`, quaternions
//! `[x, y, z, w]`, libfranka's wrench sign). [`FrankaRsIo`] (cargo feature `franka`) implements
//! it with the `franka-rs` crate: a 1 kHz torque callback evaluates the authors' Cartesian
//! impedance law ([`impedance`]) toward the equilibrium the shim plans at its own limits.
//! The tests drive it against a simulated FCI robot (`fluentpick-fci-sim`) and a double at
//! this boundary. docs/LAB.md says what it sets on the robot and what each fault does.

pub mod config;
pub mod impedance;

use fluentpick_robot::{
    Actuation, BackendError, EeState, GripperAction, GripperCommand, GripperStatus, RobotBackend,
};
use glam::{DMat3, DQuat, DVec3};

pub use impedance::Equilibrium;

/// One robot state as the torque callback saw it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmSample {
    /// The robot's clock (its state counter), ms: tells a fresh sample from a repeated one.
    pub robot_time_ms: u64,
    /// End-effector pose in the base frame, column-major 4×4.
    pub o_t_ee: [f64; 16],
    /// J(q) q̇: linear then angular velocity, base frame.
    pub twist: [f64; 6],
    /// libfranka's estimated external wrench (O_F_ext_hat_K): the force and torque the robot
    /// exerts on its surroundings, the opposite of what acts on the end effector.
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

/// Everything the backend needs from a Franka, in franka-rs's conventions. No call may block
/// on the robot: the node's cycle is the shim's 1 kHz.
pub trait FrankaIo {
    /// Called once from the thread that steps the shim (to set its priority).
    fn on_node_thread(&mut self) -> Result<(), String> {
        Ok(())
    }
    /// The newest sample of the torque callback.
    fn sample(&mut self) -> ArmSample;
    /// Hands the equilibrium to the torque callback (it never waits for it).
    fn set_equilibrium(&mut self, eq: &Equilibrium);
    /// Why the torque loop is not running (a reflex, a lost link, a failed recovery).
    fn fault(&self) -> Option<String>;
    /// The robot time (ms) of the torque loop's first state; `u64::MAX` while a recovered
    /// loop has not started yet.
    fn loop_started_ms(&self) -> u64 {
        0
    }
    /// Asks for an automatic error recovery and a new torque loop; returns at once.
    fn recover(&mut self);
    /// Ends the torque loop cleanly and waits for it.
    fn shutdown(&mut self) -> Result<(), String>;
    /// Starts a gripper command without waiting for it; a Stop goes out at once.
    fn gripper(&mut self, cmd: &GripperCommand) -> Result<(), String>;
    fn gripper_state(&mut self) -> Result<RawGripper, String>;
}

/// A [`RobotBackend`] over any [`FrankaIo`].
#[derive(Debug)]
pub struct FrankaBackend<Io: FrankaIo> {
    io: Io,
    link_timeout_us: i64,
    node_thread_ready: bool,
    /// The robot time of the last sample and the bus time it was first seen.
    last_robot_ms: Option<u64>,
    fresh_at_us: i64,
    last_call_us: Option<i64>,
    stale_fault: Option<String>,
    /// A fault was seen and the new loop's first state not yet: still a fault for the core,
    /// so its hold anchors on a state the new loop measured.
    recovering: std::cell::Cell<bool>,
    sequence: i32,
    command_us: i64,
    now_us: i64,
    /// The width when the last command went out, and when the fingers were seen to start:
    /// the hand does not report its motion start, so the backend sees it in the width.
    width_at_command: Option<f64>,
    last_width: Option<f64>,
    motion_start_us: i64,
}

/// Finger travel (m) that counts as the fingers having started: above the width's noise, and
/// 5 ms of travel at the hand's top speed.
const MOTION_START_TRAVEL_M: f64 = 0.0005;

impl<Io: FrankaIo> FrankaBackend<Io> {
    /// A backend that reports a lost link after `link_timeout_ms` without a new robot state.
    pub fn new(io: Io, link_timeout_ms: f64) -> Self {
        FrankaBackend {
            io,
            link_timeout_us: (link_timeout_ms * 1e3) as i64,
            node_thread_ready: false,
            last_robot_ms: None,
            fresh_at_us: 0,
            last_call_us: None,
            stale_fault: None,
            recovering: std::cell::Cell::new(false),
            sequence: -1,
            command_us: 0,
            now_us: 0,
            width_at_command: None,
            last_width: None,
            motion_start_us: 0,
        }
    }
    pub fn io(&self) -> &Io {
        &self.io
    }
    pub fn io_mut(&mut self) -> &mut Io {
        &mut self.io
    }

    /// Watches the finger width every cycle, so the motion start is seen within a
    /// millisecond of the hand reporting it.
    fn watch_fingers(&mut self) -> Result<RawGripper, BackendError> {
        let g = self.io.gripper_state().map_err(BackendError::Gripper)?;
        if self.sequence >= 0 && self.motion_start_us == 0 {
            let from = *self.width_at_command.get_or_insert(g.width);
            if (g.width - from).abs() > MOTION_START_TRAVEL_M {
                self.motion_start_us = self.now_us;
            }
        }
        self.last_width = Some(g.width);
        Ok(g)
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

/// Checks the robot's flange-to-end-effector transform (F_T_EE, as set in Desk) against the
/// one the policies assume; the error says what differs and what to do.
pub fn check_end_effector(f_t_ee: &[f64; 16], want: &config::EndEffector) -> Result<(), String> {
    let (p, q) = decompose(f_t_ee);
    let want_p = DVec3::from_array(want.translation);
    let want_q = DQuat::from_rotation_z(want.yaw_deg.to_radians());
    let dp = (p - want_p).length();
    let da = q.angle_between(want_q).to_degrees();
    if dp <= want.tolerance_m && da <= want.tolerance_deg {
        return Ok(());
    }
    let (axis, angle) = q.to_axis_angle();
    Err(format!(
        "the robot's end-effector frame (F_T_EE: translation [{:.4}, {:.4}, {:.4}] m, rotation \
         {:.1}° about [{:.2}, {:.2}, {:.2}]) is not the one configured in franka.end_effector \
         (translation {:?} m, {:.1}° about z): {:.1} mm and {:.1}° apart. Set the end effector \
         to the Franka Hand in Desk, or configure franka.end_effector for yours",
        p.x,
        p.y,
        p.z,
        angle.to_degrees(),
        axis.x,
        axis.y,
        axis.z,
        want.translation,
        want.yaw_deg,
        dp * 1e3,
        da
    ))
}

impl<Io: FrankaIo> RobotBackend for FrankaBackend<Io> {
    fn read_state(&mut self, now_us: i64) -> Result<EeState, BackendError> {
        if !self.node_thread_ready {
            self.io.on_node_thread().map_err(BackendError::Robot)?;
            self.node_thread_ready = true;
        }
        // The gripper's times are on the clock the shim steps on (the bus's).
        self.now_us = now_us;
        // The hand's state is its own business: a lost hand does not stop the arm.
        let _ = self.watch_fingers();
        let s = self.io.sample();
        // A clock that went back or jumped by more than a second (the first read at 0, then
        // the bus's epoch time) starts the count anew: it measures silence, not the jump.
        let jumped = self
            .last_call_us
            .is_none_or(|t| now_us < t || now_us - t > 1_000_000);
        self.last_call_us = Some(now_us);
        if jumped {
            self.fresh_at_us = now_us;
        }
        if self.last_robot_ms != Some(s.robot_time_ms) {
            self.last_robot_ms = Some(s.robot_time_ms);
            self.fresh_at_us = now_us;
            self.stale_fault = None;
        } else if self.stale_fault.is_none() && now_us - self.fresh_at_us > self.link_timeout_us {
            self.stale_fault = Some(format!(
                "no robot state for {} ms (link lost?)",
                (now_us - self.fresh_at_us) / 1000
            ));
        }
        if !s
            .o_t_ee
            .iter()
            .chain(s.twist.iter())
            .chain(s.o_f_ext_hat_k.iter())
            .all(|x| x.is_finite())
        {
            return Err(BackendError::Robot("non-finite robot state".into()));
        }
        let (p, q) = decompose(&s.o_t_ee);
        let [vx, vy, vz, wx, wy, wz] = s.twist;
        let w = s.o_f_ext_hat_k;
        Ok(EeState {
            position: p,
            orientation: q,
            linear_velocity: DVec3::new(vx, vy, vz),
            angular_velocity: DVec3::new(wx, wy, wz),
            // The bus carries the wrench acting on the end effector.
            external_force: -DVec3::new(w[0], w[1], w[2]),
            external_torque: -DVec3::new(w[3], w[4], w[5]),
        })
    }

    fn apply(&mut self, s: &Actuation) -> Result<(), BackendError> {
        let q = s.attractor_orientation;
        self.io.set_equilibrium(&Equilibrium {
            position: s.attractor_position.to_array(),
            orientation_xyzw: [q.x, q.y, q.z, q.w],
            stiffness_translational: s.stiffness_translational.to_array(),
            stiffness_rotational: s.stiffness_rotational.to_array(),
            based_on_ms: self.last_robot_ms.unwrap_or(0),
        });
        Ok(())
    }

    fn advance(&mut self, _now_us: i64, _dt_s: f64) -> Result<(), BackendError> {
        // The robot runs on its own clock.
        Ok(())
    }

    fn gripper_command(&mut self, sequence: i32, cmd: &GripperCommand) -> Result<(), BackendError> {
        self.sequence = sequence;
        self.command_us = self.now_us;
        self.width_at_command = self.last_width;
        self.motion_start_us = 0;
        if cmd.action == GripperAction::Stop {
            // Nothing starts moving on a Stop.
            self.width_at_command = None;
        }
        self.io.gripper(cmd).map_err(BackendError::Gripper)
    }

    fn gripper_state(&mut self) -> Result<GripperStatus, BackendError> {
        let g = self.watch_fingers()?;
        Ok(GripperStatus {
            width: g.width,
            max_width: g.max_width,
            is_grasped: g.is_grasped,
            busy: g.busy,
            moving: g.busy,
            last_sequence: self.sequence,
            last_command_utime: self.command_us,
            motion_start_utime: self.motion_start_us,
        })
    }

    fn fault(&self) -> Option<String> {
        if let Some(why) = self.io.fault().or_else(|| self.stale_fault.clone()) {
            self.recovering.set(true);
            return Some(why);
        }
        if self.recovering.get() {
            let fresh = self
                .last_robot_ms
                .is_some_and(|t| t >= self.io.loop_started_ms());
            if !fresh {
                return Some("recovering: waiting for the restarted loop's first state".into());
            }
            self.recovering.set(false);
        }
        None
    }

    fn recover(&mut self) -> Result<(), BackendError> {
        self.io.recover();
        Ok(())
    }

    fn shutdown(&mut self) -> Result<(), BackendError> {
        self.io.shutdown().map_err(BackendError::Robot)
    }
}

/// `franka-rs` at the boundary.
#[cfg(feature = "franka")]
pub use real::FrankaRsIo;

#[cfg(feature = "franka")]
mod real;
