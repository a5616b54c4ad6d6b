//! Reference frames. Poses are glam f64 types (DVec3, DQuat, DAffine3); the linear algebra is
//! nalgebra; [`convert`] is the one place that translates between them.
//!
//! A [`FramedPolicy`] is trained and queried in a named frame (an object or a goal pose given in
//! the world): world inputs are mapped into the frame, the policy runs there, and its command is
//! mapped back.

use crate::demo::{DemoSample, Demonstration};
use crate::error::Result;
use crate::muds::{Correction, MudsCommand, MudsConfig, MudsPolicy};
use glam::{DAffine3, DMat3, DQuat, DVec3};

/// glam ↔ nalgebra conversions.
pub mod convert {
    use glam::{DAffine3, DMat3, DQuat, DVec3};
    use nalgebra::{Isometry3, Matrix3, Quaternion, Translation3, UnitQuaternion, Vector3};

    pub fn vec_to_na(v: DVec3) -> Vector3<f64> {
        Vector3::new(v.x, v.y, v.z)
    }
    pub fn vec_from_na(v: &Vector3<f64>) -> DVec3 {
        DVec3::new(v.x, v.y, v.z)
    }
    pub fn quat_to_na(q: DQuat) -> UnitQuaternion<f64> {
        UnitQuaternion::from_quaternion(Quaternion::new(q.w, q.x, q.y, q.z))
    }
    pub fn quat_from_na(q: &UnitQuaternion<f64>) -> DQuat {
        DQuat::from_xyzw(q.i, q.j, q.k, q.w)
    }
    pub fn mat_to_na(m: DMat3) -> Matrix3<f64> {
        Matrix3::from_fn(|r, c| m.col(c)[r])
    }
    pub fn mat_from_na(m: &Matrix3<f64>) -> DMat3 {
        DMat3::from_cols_array(&[
            m[(0, 0)],
            m[(1, 0)],
            m[(2, 0)],
            m[(0, 1)],
            m[(1, 1)],
            m[(2, 1)],
            m[(0, 2)],
            m[(1, 2)],
            m[(2, 2)],
        ])
    }
    /// A rigid pose (the rotation part of `a` must be orthonormal).
    pub fn pose_to_na(a: DAffine3) -> Isometry3<f64> {
        let q = DQuat::from_mat3(&a.matrix3);
        Isometry3::from_parts(Translation3::from(vec_to_na(a.translation)), quat_to_na(q))
    }
    pub fn pose_from_na(i: &Isometry3<f64>) -> DAffine3 {
        DAffine3::from_rotation_translation(
            quat_from_na(&i.rotation),
            vec_from_na(&i.translation.vector),
        )
    }
}

/// Rotation of a rigid pose.
fn rotation(frame: &DAffine3) -> DQuat {
    DQuat::from_mat3(&frame.matrix3).normalize()
}

/// A world-frame command of a [`FramedPolicy`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WorldCommand {
    /// the command in the policy's frame
    pub local: MudsCommand,
    pub position: DVec3,
    pub orientation: DQuat,
    /// translational stiffness as a world matrix R·diag(k)·Rᵀ
    pub stiffness: DMat3,
}

/// A MUDS policy living in a named frame.
#[derive(Debug, Clone)]
pub struct FramedPolicy {
    pub frame: String,
    pub policy: MudsPolicy,
}

/// Expresses world samples in `frame` (given as frame-to-world pose).
pub fn samples_in_frame(frame: DAffine3, samples: &[DemoSample]) -> Vec<DemoSample> {
    let inv = frame.inverse();
    let r_inv = rotation(&frame).inverse();
    samples
        .iter()
        .map(|s| DemoSample {
            position: inv.transform_point3(s.position),
            orientation: (r_inv * s.orientation).normalize(),
            ..*s
        })
        .collect()
}

impl FramedPolicy {
    /// Trains from world-frame sample streams expressed in `frame_pose` (frame to world).
    pub fn train(
        frame: impl Into<String>,
        frame_pose: DAffine3,
        demos_world: &[Vec<DemoSample>],
        config: &MudsConfig,
        seed: u64,
    ) -> Result<Self> {
        let demos = demos_world
            .iter()
            .map(|d| Demonstration::from_samples(&samples_in_frame(frame_pose, d)))
            .collect::<Result<Vec<_>>>()?;
        Ok(Self {
            frame: frame.into(),
            policy: MudsPolicy::train_many(&demos, config, seed)?,
        })
    }

    /// One control step from a world pose, with the frame's current world pose.
    pub fn query_world(
        &mut self,
        frame_pose: DAffine3,
        position: DVec3,
        orientation: DQuat,
    ) -> WorldCommand {
        let r = rotation(&frame_pose);
        let local_pos = frame_pose.inverse().transform_point3(position);
        let local = self
            .policy
            .query(local_pos, (r.inverse() * orientation).normalize());
        let rm = DMat3::from_quat(r);
        WorldCommand {
            local,
            position: frame_pose.transform_point3(local.position),
            orientation: (r * local.orientation).normalize(),
            stiffness: rm * DMat3::from_diagonal(local.stiffness) * rm.transpose(),
        }
    }

    /// Attractor correction given in world axes (the operator's view).
    pub fn correct_attractor_world(
        &mut self,
        frame_pose: DAffine3,
        position: DVec3,
        u_world: DVec3,
    ) -> Result<Correction> {
        let local_pos = frame_pose.inverse().transform_point3(position);
        let u = rotation(&frame_pose).inverse() * u_world;
        self.policy.correct_attractor(local_pos, u)
    }

    pub fn correct_gamma_world(
        &mut self,
        frame_pose: DAffine3,
        position: DVec3,
        step: i8,
    ) -> Result<Correction> {
        self.policy
            .correct_gamma(frame_pose.inverse().transform_point3(position), step)
    }

    pub fn correct_gripper_world(
        &mut self,
        frame_pose: DAffine3,
        position: DVec3,
        step: i8,
    ) -> Result<Correction> {
        self.policy
            .correct_gripper(frame_pose.inverse().transform_point3(position), step)
    }
}

#[cfg(test)]
mod tests {
    use super::convert::*;
    use super::*;

    #[test]
    fn conversions_round_trip_and_agree() {
        let q = DQuat::from_euler(glam::EulerRot::ZYX, 0.3, -1.1, 2.0);
        let t = DVec3::new(0.4, -0.2, 0.9);
        let a = DAffine3::from_rotation_translation(q, t);
        let iso = pose_to_na(a);
        let p = DVec3::new(0.1, 0.2, -0.3);
        let via_na = vec_from_na(&(iso * nalgebra::Point3::from(vec_to_na(p))).coords);
        assert!((via_na - a.transform_point3(p)).length() < 1e-12);
        assert!(quat_from_na(&quat_to_na(q)).abs_diff_eq(q, 1e-12));
        let back = pose_from_na(&iso);
        assert!(back.abs_diff_eq(a, 1e-12));
        let m = DMat3::from_quat(q);
        assert!(mat_from_na(&mat_to_na(m)).abs_diff_eq(m, 0.0));
        assert!((mat_to_na(m) * vec_to_na(p) - vec_to_na(m * p)).norm() < 1e-12);
        let rn = quat_to_na(q).to_rotation_matrix();
        assert!(mat_from_na(rn.matrix()).abs_diff_eq(m, 1e-12));
    }

    #[test]
    fn samples_map_into_the_frame() {
        let frame = DAffine3::from_rotation_translation(
            DQuat::from_rotation_z(0.5),
            DVec3::new(1.0, 2.0, 0.0),
        );
        let s = DemoSample {
            t_s: 0.0,
            position: frame.transform_point3(DVec3::X),
            orientation: DQuat::from_rotation_z(0.7),
            gripper_width: 0.05,
        };
        let l = samples_in_frame(frame, &[s])[0];
        assert!((l.position - DVec3::X).length() < 1e-12);
        assert!(l.orientation.angle_between(DQuat::from_rotation_z(0.2)) < 1e-7);
    }
}
