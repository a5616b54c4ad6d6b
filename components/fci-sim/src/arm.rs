//! The simulated arm: FER rigid-body dynamics from franka-rs's native model.
//!
//! The real robot adds gravity to the client's torque itself, so the arm here is integrated
//! without gravity: `(M(q) + diag(armature)) ddq + C(q, dq) dq = tau + J^T [f; 0] - D dq`.
//! Each 1 ms tick is split into substeps holding the torque (semi-implicit Euler), which keeps
//! a stiff Cartesian impedance stable. Joints stop at the FER's position limits.

use franka::model::DEFAULT_GRAVITY_EARTH;
use franka::rate_limiting::fer::JOINT_POSITION_LIMITS;
use franka::robot_state::{IDENTITY_TRANSFORM, combine_center_of_mass, combine_inertia_tensor};
use franka::{Frame, Model};
use nalgebra::{SMatrix, SVector};

use crate::config::SimRobotConfig;

/// Substeps per 1 ms tick.
const SUBSTEPS: usize = 4;

/// A payload from `SetLoad`: mass, centre of mass in the flange frame, inertia about it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Load {
    pub mass: f64,
    pub f_x_cload: [f64; 3],
    pub inertia: [f64; 9],
}

impl Load {
    pub(crate) const NONE: Load = Load {
        mass: 0.0,
        f_x_cload: [0.0; 3],
        inertia: [0.0; 9],
    };
}

/// Pose, Jacobian and gravity torque at the arm's current joint angles.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Kinematics {
    /// `O_T_EE`, column-major.
    pub pose: [f64; 16],
    /// Zero Jacobian of the end effector, column-major 6x7.
    pub jacobian: [f64; 42],
    /// The torque that holds the arm against gravity.
    pub gravity: [f64; 7],
}

/// Joint state plus the fixed parameters the dynamics need.
pub(crate) struct Arm {
    model: Model,
    f_t_ee: [f64; 16],
    m_ee: f64,
    f_x_cee: [f64; 3],
    i_ee: [f64; 9],
    load: Load,
    m_total: f64,
    f_x_ctotal: [f64; 3],
    i_total: [f64; 9],
    damping: [f64; 7],
    armature: [f64; 7],
    pub q: [f64; 7],
    pub dq: [f64; 7],
}

impl std::fmt::Debug for Arm {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Arm")
            .field("q", &self.q)
            .field("dq", &self.dq)
            .field("load", &self.load)
            .finish_non_exhaustive()
    }
}

impl Arm {
    pub(crate) fn new(cfg: &SimRobotConfig) -> Arm {
        let mut arm = Arm {
            model: Model::native_fer(),
            f_t_ee: cfg.f_t_ee,
            m_ee: cfg.m_ee,
            f_x_cee: cfg.f_x_cee,
            i_ee: cfg.i_ee,
            load: Load::NONE,
            m_total: 0.0,
            f_x_ctotal: [0.0; 3],
            i_total: [0.0; 9],
            damping: cfg.joint_damping,
            armature: cfg.armature,
            q: clamp_to_limits(cfg.q0),
            dq: [0.0; 7],
        };
        arm.set_load(Load::NONE);
        arm
    }

    pub(crate) fn load(&self) -> Load {
        self.load
    }

    /// Combines the hand and the payload the way the robot (and libfranka's state) does.
    pub(crate) fn set_load(&mut self, load: Load) {
        self.load = load;
        self.m_total = self.m_ee + load.mass;
        self.f_x_ctotal =
            combine_center_of_mass(self.m_ee, &self.f_x_cee, load.mass, &load.f_x_cload);
        self.i_total = combine_inertia_tensor(
            self.m_ee,
            &self.f_x_cee,
            &self.i_ee,
            load.mass,
            &load.f_x_cload,
            &load.inertia,
            self.m_total,
            &self.f_x_ctotal,
        );
    }

    /// The brakes or the robot's own controller hold the joints where they are.
    pub(crate) fn hold(&mut self) {
        self.dq = [0.0; 7];
    }

    /// Advances `dt` seconds under the commanded torque and a force `f_ext` (N, base frame)
    /// pushing on the end effector.
    pub(crate) fn step(&mut self, tau: &[f64; 7], f_ext: &[f64; 3], dt: f64) {
        let h = dt / SUBSTEPS as f64;
        for _ in 0..SUBSTEPS {
            let ddq = self.acceleration(tau, f_ext);
            let (lower, upper) = JOINT_POSITION_LIMITS;
            for i in 0..7 {
                self.dq[i] += ddq[i] * h;
                self.q[i] += self.dq[i] * h;
                if self.q[i] < lower[i] {
                    self.q[i] = lower[i];
                    self.dq[i] = self.dq[i].max(0.0);
                } else if self.q[i] > upper[i] {
                    self.q[i] = upper[i];
                    self.dq[i] = self.dq[i].min(0.0);
                }
            }
        }
    }

    fn acceleration(&self, tau: &[f64; 7], f_ext: &[f64; 3]) -> SVector<f64, 7> {
        let mass = self
            .model
            .mass_q(&self.q, &self.i_total, self.m_total, &self.f_x_ctotal);
        let coriolis = self.model.coriolis_q(
            &self.q,
            &self.dq,
            &self.i_total,
            self.m_total,
            &self.f_x_ctotal,
            &DEFAULT_GRAVITY_EARTH,
        );
        let tau_ext = self.external_torque(f_ext);
        let mut m = SMatrix::<f64, 7, 7>::from_column_slice(&mass);
        let mut rhs = SVector::<f64, 7>::zeros();
        for i in 0..7 {
            m[(i, i)] += self.armature[i];
            rhs[i] = tau[i] + tau_ext[i] - self.damping[i] * self.dq[i] - coriolis[i];
        }
        match m.cholesky() {
            Some(chol) => chol.solve(&rhs),
            None => m.lu().solve(&rhs).unwrap_or_else(SVector::zeros),
        }
    }

    /// `J^T [f; 0]`: the joint torques a force on the end effector produces.
    pub(crate) fn external_torque(&self, f_ext: &[f64; 3]) -> [f64; 7] {
        let j = self.jacobian();
        jacobian_transpose_times(&j, f_ext)
    }

    fn jacobian(&self) -> [f64; 42] {
        self.model.zero_jacobian_q(
            Frame::EndEffector,
            &self.q,
            &self.f_t_ee,
            &IDENTITY_TRANSFORM,
        )
    }

    pub(crate) fn kinematics(&self) -> Kinematics {
        Kinematics {
            pose: self.model.pose_q(
                Frame::EndEffector,
                &self.q,
                &self.f_t_ee,
                &IDENTITY_TRANSFORM,
            ),
            jacobian: self.jacobian(),
            gravity: self.model.gravity_q(
                &self.q,
                self.m_total,
                &self.f_x_ctotal,
                &DEFAULT_GRAVITY_EARTH,
            ),
        }
    }

    /// `0.5 dq^T (M + armature) dq`, for checking that the arm loses energy.
    #[cfg(test)]
    pub(crate) fn kinetic_energy(&self) -> f64 {
        let mass = self
            .model
            .mass_q(&self.q, &self.i_total, self.m_total, &self.f_x_ctotal);
        let mut m = SMatrix::<f64, 7, 7>::from_column_slice(&mass);
        for i in 0..7 {
            m[(i, i)] += self.armature[i];
        }
        let dq = SVector::<f64, 7>::from_column_slice(&self.dq);
        0.5 * dq.dot(&(m * dq))
    }
}

/// The first three rows of a column-major 6x7 Jacobian, transposed, times `f`.
pub(crate) fn jacobian_transpose_times(j: &[f64; 42], f: &[f64; 3]) -> [f64; 7] {
    let mut out = [0.0; 7];
    for (i, o) in out.iter_mut().enumerate() {
        *o = (0..3).map(|r| j[i * 6 + r] * f[r]).sum();
    }
    out
}

fn clamp_to_limits(mut q: [f64; 7]) -> [f64; 7] {
    let (lower, upper) = JOINT_POSITION_LIMITS;
    for i in 0..7 {
        q[i] = q[i].clamp(lower[i], upper[i]);
    }
    q
}

#[cfg(test)]
mod tests;
