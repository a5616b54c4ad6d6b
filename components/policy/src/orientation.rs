//! Orientation as sin and cos of Euler angles (the paper's continuous representation), back by
//! arctan2, and the per-command rotation step limit.

use glam::{DQuat, EulerRot};

/// The Euler convention: intrinsic rotations about x, then y, then z (glam's `EulerRot::XYZ`).
pub const EULER: EulerRot = EulerRot::XYZ;

/// [sin a, sin b, sin c, cos a, cos b, cos c] of the Euler angles of `q`.
pub fn to_sincos(q: DQuat) -> [f64; 6] {
    let (a, b, c) = q.normalize().to_euler(EULER);
    [a.sin(), b.sin(), c.sin(), a.cos(), b.cos(), c.cos()]
}

/// Back to a quaternion: θ = arctan2(sin, cos) per angle (need not be unit pairs).
pub fn from_sincos(v: &[f64; 6]) -> DQuat {
    let a = v[0].atan2(v[3]);
    let b = v[1].atan2(v[4]);
    let c = v[2].atan2(v[5]);
    DQuat::from_euler(EULER, a, b, c)
}

/// Rotates from `current` towards `target` by at most `max_step` radians (shortest way).
pub fn step_limited(current: DQuat, target: DQuat, max_step: f64) -> DQuat {
    let current = current.normalize();
    let mut target = target.normalize();
    if current.dot(target) < 0.0 {
        target = -target;
    }
    let angle = current.angle_between(target);
    if angle <= max_step || angle < 1e-12 {
        target
    } else {
        current.slerp(target, max_step / angle).normalize()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_wrap_around() {
        for (a, b, c) in [
            (3.1, 0.2, -0.5),
            (-3.1, -0.3, 2.9),
            (0.0, 0.0, 0.0),
            (1.0, -1.2, 3.0),
        ] {
            let q = DQuat::from_euler(EULER, a, b, c);
            let back = from_sincos(&to_sincos(q));
            assert!(q.angle_between(back) < 1e-7, "({a},{b},{c})");
        }
        // Averaging roll +179° and −179° in sin/cos gives 180°, not 0° (the wrap-around problem).
        let p = to_sincos(DQuat::from_euler(EULER, 179f64.to_radians(), 0.0, 0.0));
        let m = to_sincos(DQuat::from_euler(EULER, -179f64.to_radians(), 0.0, 0.0));
        let avg: Vec<f64> = p.iter().zip(&m).map(|(x, y)| 0.5 * (x + y)).collect();
        let q = from_sincos(&avg.try_into().unwrap());
        let flip = DQuat::from_euler(EULER, std::f64::consts::PI, 0.0, 0.0);
        assert!(q.angle_between(flip) < 1e-7);
    }

    #[test]
    fn step_limit_caps_each_command() {
        let cur = DQuat::IDENTITY;
        let target = DQuat::from_rotation_z(1.0);
        let max = 18f64.to_radians();
        let s = step_limited(cur, target, max);
        assert!((cur.angle_between(s) - max).abs() < 1e-9);
        assert!(
            step_limited(cur, DQuat::from_rotation_z(0.1), max)
                .angle_between(DQuat::from_rotation_z(0.1))
                < 1e-12
        );
        // Sign of the quaternion does not matter.
        let s2 = step_limited(cur, -target, max);
        assert!(s.angle_between(s2) < 1e-7);
    }
}
