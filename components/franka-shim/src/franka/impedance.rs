//! The Cartesian impedance law of the authors' controllers, evaluated in the robot's 1 kHz
//! torque callback: τ = Jᵀ(−K e − D J q̇) + nullspace + coriolis, with per-axis translational
//! and rotational K, D = 2ζ√K, a quaternion orientation error and a nullspace pull toward the
//! start's joint angles. Pure: arrays in (franka-rs's layouts), torques out.

use nalgebra::{Matrix3, Matrix6, Rotation3, SMatrix, SVector, UnitQuaternion, Vector3, Vector6};

type Jacobian = SMatrix<f64, 6, 7>;
type Joints = SVector<f64, 7>;

/// The Panda's joint torque limits, N m: a command beyond them is a reflex on the robot.
pub const MAX_JOINT_TORQUE: [f64; 7] = [87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0];

/// Damping of the pseudo-inverse that projects the nullspace term: keeps it bounded near
/// singular poses (franka_ros's `pseudoInverse(.., damped)` uses the same λ).
const PINV_DAMPING: f64 = 0.2;

/// The equilibrium and stiffness the shim plans, as the callback receives it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Equilibrium {
    /// m, base frame.
    pub position: [f64; 3],
    /// Unit quaternion `[x, y, z, w]`.
    pub orientation_xyzw: [f64; 4],
    /// N/m per base axis.
    pub stiffness_translational: [f64; 3],
    /// N m/rad per base axis.
    pub stiffness_rotational: [f64; 3],
    /// The robot time (ms) of the state it was planned from: after a restart the callback
    /// takes none planned before it.
    pub based_on_ms: u64,
}

/// What one robot state contributes to the law.
#[derive(Debug, Clone, Copy)]
pub struct Arm<'a> {
    /// End-effector pose, column-major 4×4 (O_T_EE).
    pub o_t_ee: &'a [f64; 16],
    /// Zero Jacobian of the end effector, column-major 6×7 (linear rows first).
    pub jacobian: &'a [f64; 42],
    pub q: &'a [f64; 7],
    pub dq: &'a [f64; 7],
    /// C(q, q̇) q̇, N m.
    pub coriolis: &'a [f64; 7],
}

/// The law's own parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gains {
    pub damping_ratio: f64,
    pub nullspace_stiffness: f64,
    /// The joint angles the nullspace term pulls toward.
    pub q_nullspace: [f64; 7],
}

/// The end effector's twist J q̇ (m/s, rad/s, base frame): its velocity from the robot's own
/// measurement, not from differences of poses.
pub fn twist(jacobian: &[f64; 42], dq: &[f64; 7]) -> [f64; 6] {
    let v = Jacobian::from_column_slice(jacobian) * Joints::from_column_slice(dq);
    [v[0], v[1], v[2], v[3], v[4], v[5]]
}

/// The pose error e = (x − x_d, orientation error) of franka_ros's impedance controllers: the
/// vector part of q⁻¹ q_d, rotated into the base frame and negated.
fn pose_error(o_t_ee: &[f64; 16], eq: &Equilibrium) -> Vector6<f64> {
    let t = o_t_ee;
    let r = Matrix3::new(t[0], t[4], t[8], t[1], t[5], t[9], t[2], t[6], t[10]);
    let position = Vector3::new(t[12], t[13], t[14]);
    // The direct conversion (as Eigen's): bounded time in the 1 kHz callback.
    let q = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r));
    let [x, y, z, w] = eq.orientation_xyzw;
    let q_d = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z));
    // The shorter way round.
    let q = if q.coords.dot(&q_d.coords) < 0.0 {
        UnitQuaternion::new_unchecked(-q.into_inner())
    } else {
        q
    };
    let e_q = q.inverse() * q_d;
    let rot = -(r * e_q.imag());
    let p = position - Vector3::from(eq.position);
    Vector6::new(p.x, p.y, p.z, rot.x, rot.y, rot.z)
}

/// The joint torques (without gravity: the robot adds it) that make the end effector a
/// spring-damper about `eq`, saturated at the joints' limits.
pub fn torques(arm: &Arm<'_>, eq: &Equilibrium, gains: &Gains) -> [f64; 7] {
    let j = Jacobian::from_column_slice(arm.jacobian);
    let q = Joints::from_column_slice(arm.q);
    let dq = Joints::from_column_slice(arm.dq);
    let k = Vector6::new(
        eq.stiffness_translational[0],
        eq.stiffness_translational[1],
        eq.stiffness_translational[2],
        eq.stiffness_rotational[0],
        eq.stiffness_rotational[1],
        eq.stiffness_rotational[2],
    )
    .map(|v| v.max(0.0));
    let d = k.map(|v| 2.0 * gains.damping_ratio * v.sqrt());
    let e = pose_error(arm.o_t_ee, eq);
    let wrench = -k.component_mul(&e) - d.component_mul(&(j * dq));
    let tau_task = j.transpose() * wrench;

    // (I − Jᵀ J^T#) projects the elbow's pull onto motions that leave the end effector alone.
    let jt_pinv = (j * j.transpose() + Matrix6::identity() * PINV_DAMPING.powi(2))
        .try_inverse()
        .map(|m| m * j)
        .unwrap_or_else(Jacobian::zeros);
    let projector = SMatrix::<f64, 7, 7>::identity() - j.transpose() * jt_pinv;
    let ns = gains.nullspace_stiffness.max(0.0);
    let pull = (Joints::from(gains.q_nullspace) - q) * ns - dq * (2.0 * ns.sqrt());
    let tau = tau_task + projector * pull + Joints::from_column_slice(arm.coriolis);

    let mut out = [0.0; 7];
    for (i, o) in out.iter_mut().enumerate() {
        let t = if tau[i].is_finite() { tau[i] } else { 0.0 };
        *o = t.clamp(-MAX_JOINT_TORQUE[i], MAX_JOINT_TORQUE[i]);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A Jacobian whose first three joints move the end effector along x, y, z and the next
    /// three turn it about x, y, z; the seventh is redundant with the first.
    fn unit_jacobian() -> [f64; 42] {
        let mut j = [0.0; 42];
        for i in 0..6 {
            j[i * 6 + i] = 1.0;
        }
        j[6 * 6] = 1.0;
        j
    }

    fn pose(p: [f64; 3], yaw: f64) -> [f64; 16] {
        let (s, c) = yaw.sin_cos();
        [
            c, s, 0.0, 0.0, -s, c, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, p[0], p[1], p[2], 1.0,
        ]
    }

    fn eq(p: [f64; 3], yaw: f64, k: f64, kr: f64) -> Equilibrium {
        let (s, c) = (yaw / 2.0).sin_cos();
        Equilibrium {
            position: p,
            orientation_xyzw: [0.0, 0.0, s, c],
            stiffness_translational: [k; 3],
            stiffness_rotational: [kr; 3],
            based_on_ms: 0,
        }
    }

    const NO_NULLSPACE: Gains = Gains {
        damping_ratio: 1.0,
        nullspace_stiffness: 0.0,
        q_nullspace: [0.0; 7],
    };

    fn run(o_t_ee: &[f64; 16], dq: [f64; 7], e: &Equilibrium, g: &Gains) -> [f64; 7] {
        let j = unit_jacobian();
        let arm = Arm {
            o_t_ee,
            jacobian: &j,
            q: &[0.0; 7],
            dq: &dq,
            coriolis: &[0.0; 7],
        };
        torques(&arm, e, g)
    }

    #[test]
    fn the_spring_pulls_toward_the_equilibrium_per_axis() {
        let t = run(
            &pose([0.5, 0.0, 0.3], 0.0),
            [0.0; 7],
            &Equilibrium {
                stiffness_translational: [100.0, 200.0, 300.0],
                ..eq([0.51, 0.02, 0.27], 0.0, 0.0, 10.0)
            },
            &NO_NULLSPACE,
        );
        // F = K (x_d − x): +1 N along x, +4 N along y, −9 N along z; Jᵀ F puts x on joints 1, 7.
        assert!(
            (t[0] - 1.0).abs() < 1e-9 && (t[6] - 1.0).abs() < 1e-9,
            "{t:?}"
        );
        assert!((t[1] - 4.0).abs() < 1e-9, "{t:?}");
        assert!((t[2] + 9.0).abs() < 1e-9, "{t:?}");
        assert!(t[3..6].iter().all(|v| v.abs() < 1e-9), "{t:?}");
    }

    #[test]
    fn the_orientation_error_turns_the_short_way_toward_the_equilibrium() {
        for (yaw_d, sign) in [(0.2, 1.0), (-0.2, -1.0)] {
            let t = run(
                &pose([0.5, 0.0, 0.3], 0.0),
                [0.0; 7],
                &eq([0.5, 0.0, 0.3], yaw_d, 0.0, 10.0),
                &NO_NULLSPACE,
            );
            // The authors' error is the quaternion's vector part: K sin(θ/2) toward the
            // equilibrium (K θ/2 for small θ).
            let expected = 10.0 * 0.1f64.sin();
            assert!((t[5] * sign - expected).abs() < 1e-9, "{yaw_d}: {t:?}");
        }
        // The quaternion's sign does not matter (q and −q are one orientation).
        let mut flipped = eq([0.5, 0.0, 0.3], 0.2, 0.0, 10.0);
        flipped.orientation_xyzw = flipped.orientation_xyzw.map(|v| -v);
        let a = run(
            &pose([0.5, 0.0, 0.3], 0.0),
            [0.0; 7],
            &flipped,
            &NO_NULLSPACE,
        );
        assert!((a[5] - 10.0 * 0.1f64.sin()).abs() < 1e-9, "{a:?}");
    }

    #[test]
    fn damping_is_twice_the_root_of_the_stiffness() {
        let mut dq = [0.0; 7];
        dq[0] = 0.1; // 0.1 m/s along x
        let t = run(
            &pose([0.5, 0.0, 0.3], 0.0),
            dq,
            &eq([0.5, 0.0, 0.3], 0.0, 400.0, 0.0),
            &NO_NULLSPACE,
        );
        // D = 2√400 = 40 N s/m: −4 N along x.
        assert!((t[0] + 4.0).abs() < 1e-9, "{t:?}");
    }

    #[test]
    fn the_nullspace_pull_leaves_the_end_effector_alone() {
        let g = Gains {
            nullspace_stiffness: 10.0,
            q_nullspace: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.5],
            ..NO_NULLSPACE
        };
        let t = run(
            &pose([0.5, 0.0, 0.3], 0.0),
            [0.0; 7],
            &eq([0.5, 0.0, 0.3], 0.0, 0.0, 0.0),
            &g,
        );
        // The wrench the torques make at the end effector (J^T# τ) is nearly zero, yet the
        // redundant joint is pulled.
        let j = Jacobian::from_column_slice(&unit_jacobian());
        let jt_pinv = (j * j.transpose()).try_inverse().unwrap() * j;
        let w = jt_pinv * Joints::from(t);
        assert!(w.norm() < 0.05 * Joints::from(t).norm(), "{w} from {t:?}");
        assert!(t[6].abs() > 1.0, "{t:?}");
    }

    #[test]
    fn zero_stiffness_is_free_and_torques_stay_within_the_joint_limits() {
        let free = run(
            &pose([0.5, 0.0, 0.3], 0.0),
            [0.3; 7],
            &eq([0.9, 0.0, 0.3], 0.0, 0.0, 0.0),
            &NO_NULLSPACE,
        );
        assert!(free.iter().all(|v| v.abs() < 1e-12), "{free:?}");
        let hard = run(
            &pose([0.5, 0.0, 0.3], 0.0),
            [0.0; 7],
            &eq([1.5, 0.0, 0.3], 0.0, 4000.0, 0.0),
            &NO_NULLSPACE,
        );
        assert_eq!(hard[0], 87.0);
        let nan = run(
            &pose([0.5, 0.0, 0.3], 0.0),
            [f64::NAN; 7],
            &eq([0.5, 0.0, 0.3], 0.0, 100.0, 1.0),
            &NO_NULLSPACE,
        );
        assert!(nan.iter().all(|v| *v == 0.0), "{nan:?}");
    }

    #[test]
    fn the_twist_is_the_jacobian_times_the_joint_velocities() {
        let mut dq = [0.0; 7];
        dq[0] = 0.2;
        dq[6] = 0.1;
        dq[5] = -0.5;
        let v = twist(&unit_jacobian(), &dq);
        assert!(
            (v[0] - 0.3).abs() < 1e-12 && (v[5] + 0.5).abs() < 1e-12,
            "{v:?}"
        );
    }
}
