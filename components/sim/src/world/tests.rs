//! Releases judged at the boundaries of the goal region.

use super::*;

/// The grocery world with its bottle held at `base` (the centre of its base), upright.
fn held_at(base: DVec3) -> World {
    let mut w = World::new(&Scenario::default());
    let o = &mut w.objects[0];
    o.position = base;
    o.orientation = DQuat::IDENTITY;
    o.state = ObjectState::Grasped;
    o.grip = Some((DVec3::ZERO, DQuat::IDENTITY));
    w
}

const BOARD: f64 = 0.10;

#[test]
fn a_bottle_set_down_on_the_board_is_placed_whatever_the_rounding() {
    // 0.09999999999999999: where a base clamped to the board's top ends up after rounding.
    let just_under = f64::from_bits(BOARD.to_bits() - 1);
    for z in [just_under, BOARD, BOARD + 0.05] {
        let mut w = held_at(DVec3::new(0.48, 0.29, z));
        w.release(0);
        let o = &w.objects[0];
        assert_eq!(o.state, ObjectState::Placed, "released at z = {z}");
        assert_eq!(o.position.z, BOARD);
    }
}

#[test]
fn a_bottle_released_under_the_board_falls_to_the_table() {
    let mut w = held_at(DVec3::new(0.48, 0.29, BOARD - 0.005));
    w.release(0);
    let o = &w.objects[0];
    assert_eq!(o.state, ObjectState::Dropped);
    assert_eq!(o.position.z, 0.0);
    assert!(o.tilt() > 1.0, "fell 9.5 cm: on its side");
}

#[test]
fn a_bottle_released_beside_the_board_is_dropped_on_the_table() {
    let mut w = held_at(DVec3::new(0.65, 0.29, 0.01));
    w.release(0);
    let o = &w.objects[0];
    assert_eq!(o.state, ObjectState::Dropped);
    assert_eq!(o.position.z, 0.0);
    assert!(o.tilt() < 1e-9, "a 1 cm drop leaves it standing");
}
