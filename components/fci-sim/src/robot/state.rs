//! The 2373-byte FCI v5 state datagram, filled from the arm and the shared state.

use franka::robot_state::IDENTITY_TRANSFORM;
use franka::wire::f64s_to_wire;
use franka::wire::robot::v5;
use zerocopy::little_endian::{F64, U64};

use super::SimRobotConfig;
use super::world::{Mode, World};
use crate::arm::{Arm, Kinematics, jacobian_transpose_times};

/// Gravity in the base frame, as a level-mounted robot reports it.
const GRAVITY: [f64; 3] = [0.0, 0.0, -9.81];

/// Builds the state for the current tick.
///
/// The external wrench is reported with libfranka's sign, the force the robot applies (the
/// opposite of the push), in the base frame and in the stiffness frame K; K is the end effector
/// here because `EE_T_K` is the identity.
pub(crate) fn build(
    cfg: &SimRobotConfig,
    w: &World,
    arm: &Arm,
    kin: &Kinematics,
) -> v5::RobotState {
    let q = arm.q;
    let dq = arm.dq;
    let f_robot = [-w.f_ext[0], -w.f_ext[1], -w.f_ext[2]];
    let o_f = [f_robot[0], f_robot[1], f_robot[2], 0.0, 0.0, 0.0];
    // R^T f with R the rotation part of O_T_EE (column-major: R[i][j] = pose[4 j + i])
    let mut k_f = [0.0; 6];
    for (j, out) in k_f.iter_mut().take(3).enumerate() {
        *out = (0..3).map(|i| kin.pose[4 * j + i] * f_robot[i]).sum();
    }
    let tau_ext = jacobian_transpose_times(&kin.jacobian, &f_robot);
    let tau_j: [f64; 7] = std::array::from_fn(|i| w.tau[i] + kin.gravity[i]);
    let elbow = [q[2], q[3].signum()];
    let (motion_generator_mode, controller_mode, robot_mode) = w.wire_modes();
    let rate = match &w.mode {
        Mode::Move(m) => m.success_rate(),
        _ => 1.0,
    };
    let load = w.load;
    let pose = f64s_to_wire(&kin.pose);
    v5::RobotState {
        message_id: U64::new(w.message_id),
        O_T_EE: pose,
        O_T_EE_d: pose,
        O_T_EE_c: pose,
        F_T_EE: f64s_to_wire(&cfg.f_t_ee),
        F_T_NE: f64s_to_wire(&cfg.f_t_ee),
        NE_T_EE: f64s_to_wire(&IDENTITY_TRANSFORM),
        EE_T_K: f64s_to_wire(&IDENTITY_TRANSFORM),
        m_ee: F64::new(cfg.m_ee),
        I_ee: f64s_to_wire(&cfg.i_ee),
        F_x_Cee: f64s_to_wire(&cfg.f_x_cee),
        m_load: F64::new(load.mass),
        I_load: f64s_to_wire(&load.inertia),
        F_x_Cload: f64s_to_wire(&load.f_x_cload),
        elbow: f64s_to_wire(&elbow),
        elbow_d: f64s_to_wire(&elbow),
        elbow_c: f64s_to_wire(&elbow),
        tau_J: f64s_to_wire(&tau_j),
        tau_J_d: f64s_to_wire(&w.tau),
        q: f64s_to_wire(&q),
        q_d: f64s_to_wire(&q),
        dq: f64s_to_wire(&dq),
        tau_ext_hat_filtered: f64s_to_wire(&tau_ext),
        O_F_ext_hat_K: f64s_to_wire(&o_f),
        K_F_ext_hat_K: f64s_to_wire(&k_f),
        O_ddP_O: f64s_to_wire(&GRAVITY),
        theta: f64s_to_wire(&q),
        dtheta: f64s_to_wire(&dq),
        motion_generator_mode,
        controller_mode,
        errors: w.errors.map(u8::from),
        reflex_reason: w.reflex_reason.map(u8::from),
        robot_mode,
        control_command_success_rate: F64::new(rate),
        ..Default::default()
    }
}
