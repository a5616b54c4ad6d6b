//! The teacher's rules one at a time, on hand-made sights.

mod correcting;
mod demonstrating;
mod executing;
mod judging;

use super::*;
use fluentpick_sim::scenario::quat_wxyz;

fn scene() -> Scene {
    Scene {
        object: DVec3::new(0.55, -0.30, 0.0),
        object_radius: 0.0325,
        object_height: 0.20,
        finger_length: 0.054,
        open_width: 0.08,
        goal: DVec3::new(0.50, 0.30, 0.16),
        goal_half_extent: DVec3::new(0.10, 0.08, 0.06),
        start: DVec3::new(0.35, -0.30, 0.25),
    }
}

/// The default teacher, but judging sets of three hands-off trials: the trial rules are the
/// same for any count, and three show what a set's mean does.
fn person() -> Person {
    person_with(Temperament {
        trials: 3,
        ..Temperament::default()
    })
}

fn person_with(temper: Temperament) -> Person {
    let mut p = Person::new(scene(), temper, 25, 10);
    p.demo_time_s = 13.0;
    p
}

fn robot(p: DVec3, v: DVec3) -> FrankaState {
    FrankaState {
        position: p.to_array(),
        linear_velocity: v.to_array(),
        ..Default::default()
    }
}

fn world(state: i8) -> SimWorld {
    SimWorld {
        num_objects: 1,
        names: vec!["bottle".into()],
        positions: vec![scene().object.to_array()],
        orientations: vec![[1.0, 0.0, 0.0, 0.0]],
        states: vec![state],
        ..Default::default()
    }
}

/// Fingers shut on nothing.
fn closed_hand() -> GripperState {
    GripperState {
        width: 0.0,
        max_width: 0.08,
        ..Default::default()
    }
}

fn open_hand() -> GripperState {
    GripperState {
        width: 0.08,
        max_width: 0.08,
        ..Default::default()
    }
}

fn idle() -> MudsStatus {
    MudsStatus {
        phase: MudsStatus::PHASE_IDLE,
        ..Default::default()
    }
}

/// One step of the person seeing the robot, the world and the hand (no status).
fn step_seeing(
    p: &mut Person,
    now_us: i64,
    robot: &FrankaState,
    world: &SimWorld,
    gripper: &GripperState,
) -> Acts {
    p.step(
        now_us,
        &Sight {
            robot: Some(robot),
            world: Some(world),
            gripper: Some(gripper),
            status: None,
            episodes: &[],
        },
    )
}

fn press(acts: &Acts) -> i8 {
    acts.teleop.as_ref().map_or(Teleop::CMD_NONE, |t| t.command)
}

/// Drives the approach along +x at `speed` through `x0..` and returns (time, x, teleop) of
/// every step of an execution round.
fn approach(p: &mut Person, speed: f64) -> Vec<(i64, f64, Teleop)> {
    let (w, hand) = (world(SimWorld::STATE_UPRIGHT), open_hand());
    p.stage = Stage::Execute { since_us: 0 };
    let mut out = Vec::new();
    for k in 0..100 {
        let t_us = 400_000 + k * 10_000;
        let x = 0.30 + speed * (t_us - 400_000) as f64 * 1e-6;
        let r = robot(DVec3::new(x, -0.30, 0.10), DVec3::new(speed, 0.0, 0.0));
        let acts = step_seeing(p, t_us, &r, &w, &hand);
        out.push((t_us, x, acts.teleop.unwrap()));
    }
    out
}
