//! Poses of policy frames in the robot base frame, and the conversions the generator needs.

use glam::{DQuat, DVec3};

/// A rigid pose: where a frame sits in the robot base frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FramePose {
    pub position: DVec3,
    pub orientation: DQuat,
}

impl Default for FramePose {
    fn default() -> Self {
        Self::IDENTITY
    }
}

impl FramePose {
    pub const IDENTITY: FramePose = FramePose {
        position: DVec3::ZERO,
        orientation: DQuat::IDENTITY,
    };

    /// From LCM arrays (quaternion as w, x, y, z); a non-unit or non-finite quaternion is `None`.
    pub fn from_lcm(position: [f64; 3], wxyz: [f64; 4]) -> Option<Self> {
        let p = DVec3::from_array(position);
        let q = quat_from_wxyz(wxyz)?;
        p.is_finite().then_some(FramePose {
            position: p,
            orientation: q,
        })
    }

    /// A base-frame point expressed in this frame.
    pub fn point_to_local(&self, p: DVec3) -> DVec3 {
        self.orientation.inverse() * (p - self.position)
    }

    /// A point of this frame expressed in the base frame.
    pub fn point_to_base(&self, p: DVec3) -> DVec3 {
        self.position + self.orientation * p
    }

    /// A base-frame direction (e.g. a correction) expressed in this frame.
    pub fn vector_to_local(&self, v: DVec3) -> DVec3 {
        self.orientation.inverse() * v
    }

    pub fn rotation_to_local(&self, q: DQuat) -> DQuat {
        (self.orientation.inverse() * q).normalize()
    }

    pub fn rotation_to_base(&self, q: DQuat) -> DQuat {
        (self.orientation * q).normalize()
    }
}

/// LCM quaternions are (w, x, y, z); glam's are (x, y, z, w). Rejects NaN and near-zero norms.
pub fn quat_from_wxyz(q: [f64; 4]) -> Option<DQuat> {
    let quat = DQuat::from_xyzw(q[1], q[2], q[3], q[0]);
    let norm = quat.length();
    (norm.is_finite() && norm > 1e-6).then(|| quat / norm)
}

pub fn quat_to_wxyz(q: DQuat) -> [f64; 4] {
    [q.w, q.x, q.y, q.z]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn local_and_base_are_inverse() {
        let frame = FramePose {
            position: DVec3::new(0.5, -0.2, 0.1),
            orientation: DQuat::from_rotation_z(0.7),
        };
        let p = DVec3::new(0.3, 0.4, 0.05);
        let back = frame.point_to_base(frame.point_to_local(p));
        assert!((back - p).length() < 1e-12);
        // A frame rotated 90° about z sees the base x axis as its −y axis.
        let rot = FramePose {
            position: DVec3::ZERO,
            orientation: DQuat::from_rotation_z(std::f64::consts::FRAC_PI_2),
        };
        assert!((rot.vector_to_local(DVec3::X) - DVec3::new(0.0, -1.0, 0.0)).length() < 1e-12);
    }

    #[test]
    fn wxyz_round_trip_and_rejects_garbage() {
        let q = DQuat::from_rotation_y(0.3);
        let back = quat_from_wxyz(quat_to_wxyz(q)).unwrap();
        assert!(back.abs_diff_eq(q, 1e-12));
        assert!(quat_from_wxyz([f64::NAN, 0.0, 0.0, 0.0]).is_none());
        assert!(quat_from_wxyz([0.0; 4]).is_none());
        // Not normalised on the wire: normalised here.
        assert!((quat_from_wxyz([2.0, 0.0, 0.0, 0.0]).unwrap().length() - 1.0).abs() < 1e-12);
    }
}
