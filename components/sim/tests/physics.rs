//! Success physics, each outcome from a minimal scenario: push, topple, grasp (and carry),
//! place, drop, a grasp that closes on nothing, and a held object set down on a surface.
mod common;

use common::{DT, act, hold, minimal, sweep};
use fluentpick_sim::{GripperCommand, ObjectState, World, WorldEvent};
use glam::DVec3;

const START: [f64; 3] = [0.40, -0.30, 0.10];
const K: f64 = 2000.0;

fn state(w: &World) -> ObjectState {
    w.objects()[0].state
}

/// Smooth (min-jerk) move of the attractor from the current EE position to `to`.
fn move_to(w: &mut World, to: DVec3, seconds: f64) {
    let from = w.ee().position;
    let n = (seconds / DT).round() as usize;
    for i in 1..=n {
        let s = i as f64 / n as f64;
        let b = s * s * s * (10.0 - 15.0 * s + 6.0 * s * s);
        w.step(DT, &act(from.lerp(to, b), K));
    }
    hold(w, to, 0.5, K);
}

/// Sweeps into the bottle at 0.2 m/s and closes the fingers on it while pushing it.
fn grasp_on_the_move(w: &mut World) {
    sweep(w, DVec3::X, 0.2, 0.8, K);
    assert_eq!(
        state(w),
        ObjectState::Pushed,
        "the palm pushes the bottle first"
    );
    w.gripper_command(1, GripperCommand::grasp(0.0, 0.1, 5.0));
    let start = w.ee().position;
    let n = (0.5 / DT) as usize;
    for i in 1..=n {
        w.step(DT, &act(start + DVec3::X * 0.2 * (i as f64 * DT), K));
    }
}

#[test]
fn struck_gently_is_pushed_along() {
    let mut w = World::new(&minimal(START));
    let x0 = w.objects()[0].position.x;
    sweep(&mut w, DVec3::X, 0.1, 2.0, K);
    assert_eq!(state(&w), ObjectState::Pushed);
    let o = &w.objects()[0];
    assert!(o.position.x > x0 + 0.05, "pushed only to {}", o.position.x);
    assert!((o.position.y - (-0.30)).abs() < 1e-9 && o.tilt() < 1e-9);
    // It rests against the palm: its drag acts on the hand, against the motion.
    assert!(w.ee().external_force.x < 0.0);
    let ev = w.drain_events();
    assert!(
        ev.iter()
            .any(|(_, e)| matches!(e, WorldEvent::Pushed { object: 0 }))
    );
}

#[test]
fn struck_fast_topples() {
    let mut w = World::new(&minimal(START));
    sweep(&mut w, DVec3::X, 0.8, 0.5, K);
    assert_eq!(state(&w), ObjectState::Toppled);
    assert!(w.objects()[0].tilt() > 1.5);
    let ev = w.drain_events();
    let speed = ev.iter().find_map(|(_, e)| match e {
        WorldEvent::Toppled { impact_speed, .. } => Some(*impact_speed),
        _ => None,
    });
    assert!(speed.is_some_and(|v| v > 0.35), "{ev:?}");
}

#[test]
fn the_same_object_survives_a_speed_below_its_topple_speed() {
    let mut w = World::new(&minimal(START));
    sweep(&mut w, DVec3::X, 0.3, 0.6, K);
    assert_eq!(state(&w), ObjectState::Pushed);
}

#[test]
fn grasped_when_the_fingers_close_on_it_and_carried() {
    let mut w = World::new(&minimal(START));
    grasp_on_the_move(&mut w);
    assert_eq!(state(&w), ObjectState::Grasped);
    let g = w.gripper();
    assert!(g.is_grasped && (g.width - 0.065).abs() < 1e-6, "{g:?}");
    // Lift: the bottle comes along, and its weight pulls on the hand.
    let p = w.ee().position;
    move_to(&mut w, p + DVec3::new(0.0, 0.0, 0.15), 1.0);
    let o = &w.objects()[0];
    assert!(o.position.z > 0.14, "bottle at {}", o.position.z);
    assert!((w.ee().external_force.z + 0.25 * 9.81).abs() < 1e-6);
}

#[test]
fn fingers_closing_before_contact_miss_a_short_object() {
    // A grasp that closes before the bottle is between the fingers closes on nothing.
    let mut w = World::new(&minimal(START));
    w.gripper_command(1, GripperCommand::grasp(0.0, 0.1, 5.0));
    hold(&mut w, DVec3::from_array(START), 1.5, K);
    assert_eq!(state(&w), ObjectState::Upright);
    assert!(w.gripper().width < 1e-9 && !w.gripper().is_grasped);
    assert!(
        w.drain_events()
            .iter()
            .any(|(_, e)| *e == WorldEvent::GraspMissed)
    );
}

#[test]
fn released_upright_in_the_goal_is_placed() {
    let mut w = World::new(&minimal(START));
    grasp_on_the_move(&mut w);
    assert_eq!(state(&w), ObjectState::Grasped);
    let p = w.ee().position;
    move_to(&mut w, p + DVec3::new(0.0, 0.0, 0.15), 1.0);
    move_to(&mut w, DVec3::new(0.46, 0.30, 0.25), 2.0);
    w.gripper_command(2, GripperCommand::move_to(0.08, 0.1));
    hold(&mut w, DVec3::new(0.46, 0.30, 0.25), 0.5, K);
    assert_eq!(state(&w), ObjectState::Placed);
    let o = &w.objects()[0];
    assert!(
        (o.position.z - 0.10).abs() < 1e-12,
        "rests on the shelf board"
    );
    assert!(
        w.drain_events()
            .iter()
            .any(|(_, e)| matches!(e, WorldEvent::Placed { object: 0 }))
    );
}

#[test]
fn released_outside_the_goal_is_dropped() {
    let mut w = World::new(&minimal(START));
    grasp_on_the_move(&mut w);
    let p = w.ee().position;
    move_to(&mut w, p + DVec3::new(0.0, 0.0, 0.15), 1.0);
    move_to(&mut w, DVec3::new(0.6, 0.0, 0.30), 1.5);
    w.gripper_command(2, GripperCommand::move_to(0.08, 0.1));
    hold(&mut w, DVec3::new(0.6, 0.0, 0.30), 0.5, K);
    assert_eq!(state(&w), ObjectState::Dropped);
    let o = &w.objects()[0];
    assert!(o.position.z.abs() < 1e-12, "fell onto the table");
    assert!(o.tilt() > 1.5, "from 20 cm it lands on its side");
}

#[test]
fn a_weak_grasp_does_not_hold_a_heavy_object() {
    // 900 g with 2 N and finger friction 1: 2*1*2 = 4 N < 8.8 N, the bottle is not held.
    let mut s = minimal(START);
    s.objects[0].mass = 0.9;
    let mut w = World::new(&s);
    sweep(&mut w, DVec3::X, 0.2, 0.8, K);
    w.gripper_command(1, GripperCommand::grasp(0.0, 0.1, 2.0));
    let start = w.ee().position;
    for i in 1..=500 {
        w.step(DT, &act(start + DVec3::X * 0.2 * (i as f64 * DT), K));
    }
    assert_ne!(state(&w), ObjectState::Grasped);
    assert!(!w.gripper().is_grasped);
}

#[test]
fn pushed_off_the_table_edge_falls_to_the_floor() {
    let mut s = minimal(START);
    s.objects[0].position = [0.85, -0.30, 0.0];
    s.robot.start_position = [0.70, -0.30, 0.10];
    let mut w = World::new(&s);
    sweep(&mut w, DVec3::X, 0.1, 2.5, K);
    assert_eq!(state(&w), ObjectState::Dropped);
    assert!((w.objects()[0].position.z - s.table.floor_height).abs() < 1e-12);
}

#[test]
fn deformable_object_is_squeezed_narrower() {
    let mut s = minimal(START);
    s.objects[0].squeeze = 0.2;
    let mut w = World::new(&s);
    grasp_on_the_move(&mut w);
    assert_eq!(state(&w), ObjectState::Grasped);
    assert!((w.gripper().width - 0.065 * 0.8).abs() < 1e-6);
}

#[test]
fn a_held_object_lowered_onto_the_shelf_or_table_rests_on_it() {
    let mut w = World::new(&minimal(START));
    grasp_on_the_move(&mut w);
    assert_eq!(state(&w), ObjectState::Grasped);
    // Just after the grasp the bottle still stands on the table: the table carries it.
    assert!(
        w.ee().external_force.z.abs() < 1e-6,
        "{:?}",
        w.ee().external_force
    );
    let p = w.ee().position;
    move_to(&mut w, p + DVec3::new(0.0, 0.0, 0.15), 1.0);
    assert!(
        (w.ee().external_force.z + 0.25 * 9.81).abs() < 1e-6,
        "lifted: the arm carries it"
    );
    // Over the shelf, the attractor 5 cm below where the bottle would touch the board (its base
    // is 0.10 m under the hand): the board stops it and takes its weight.
    move_to(&mut w, DVec3::new(0.46, 0.30, 0.25), 2.0);
    let board = 0.10;
    move_to(&mut w, DVec3::new(0.46, 0.30, board + 0.10 - 0.05), 1.0);
    let base = w.objects()[0].position.z;
    assert!((base - board).abs() < 1e-9, "base at {base}");
    assert_eq!(state(&w), ObjectState::Grasped);
    let f = w.ee().external_force.z;
    assert!(f > 0.0, "the board pushes the hand up: {f}");
    // Let go: it stands where it was set down.
    w.gripper_command(2, GripperCommand::move_to(0.08, 0.1));
    let here = w.ee().position;
    hold(&mut w, here, 0.5, K);
    assert_eq!(state(&w), ObjectState::Placed);
}

#[test]
fn a_held_object_below_the_shelf_board_passes_under_it() {
    // Only the board's top is modelled: carried in low, the bottle goes under it to the table.
    let mut w = World::new(&minimal(START));
    grasp_on_the_move(&mut w);
    let p = w.ee().position;
    move_to(&mut w, p + DVec3::new(0.0, 0.0, 0.02), 0.5);
    move_to(&mut w, DVec3::new(0.46, 0.30, p.z - 0.05), 2.0);
    let o = &w.objects()[0];
    assert!(
        o.position.z.abs() < 1e-9,
        "on the table, under the board: {}",
        o.position.z
    );
    assert_eq!(o.state, ObjectState::Grasped);
}
