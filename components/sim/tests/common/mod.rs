//! Minimal scenarios and a driver for the physics tests.
#![allow(dead_code)]

use fluentpick_sim::{Actuation, DelayDistribution, Scenario, World};
use glam::{DQuat, DVec3};

pub const DT: f64 = 0.001;

/// The grocery scenario with its one object, a fixed 0.1 s gripper delay, the start pose given.
pub fn minimal(start: [f64; 3]) -> Scenario {
    let mut s = Scenario::grocery();
    s.robot.start_position = start;
    s.gripper_delay = DelayDistribution::Fixed { delay_s: 0.1 };
    s
}

/// No objects, far above the table.
pub fn empty() -> Scenario {
    let mut s = Scenario::grocery();
    s.objects.clear();
    s.robot.start_position = [0.5, 0.0, 0.5];
    s
}

pub fn down() -> DQuat {
    DQuat::from_xyzw(1.0, 0.0, 0.0, 0.0)
}

pub fn act(p: DVec3, k: f64) -> Actuation {
    Actuation {
        attractor_position: p,
        attractor_orientation: down(),
        stiffness_translational: DVec3::splat(k),
        stiffness_rotational: DVec3::splat(30.0),
    }
}

/// Moves the attractor from the current EE position along `dir` at `speed` for `seconds`.
pub fn sweep(w: &mut World, dir: DVec3, speed: f64, seconds: f64, k: f64) {
    let start = w.ee().position;
    let n = (seconds / DT).round() as usize;
    for i in 0..n {
        let t = (i + 1) as f64 * DT;
        w.step(DT, &act(start + dir * speed * t, k));
    }
}

/// Holds the attractor at `p` for `seconds`.
pub fn hold(w: &mut World, p: DVec3, seconds: f64, k: f64) {
    for _ in 0..(seconds / DT).round() as usize {
        w.step(DT, &act(p, k));
    }
}
