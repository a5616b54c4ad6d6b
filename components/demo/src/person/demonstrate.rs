//! Demonstrating: the waypoints the person's hand walks, how it moves, and how it holds up a
//! load the compliant arm sags under.

use super::*;

impl Person {
    /// Carrying, a person holds the object where they aim it: a 900 g bottle would hang the
    /// compliant arm 2 cm below their hand. They lift by what they see missing (integral
    /// action, 1/`load_rate` s), and relax again once the weight has left the hand.
    pub(super) fn hold_up_the_load(&mut self, now_us: i64, ee: Option<DVec3>, acts: &mut Acts) {
        let dt = self
            .last_step_us
            .map_or(0.0, |t| (now_us - t).clamp(0, 50_000) as f64 * 1e-6);
        self.last_step_us = Some(now_us);
        let Some(hand) = acts.hand.as_mut().filter(|h| h.active) else {
            self.load_lift = 0.0;
            return;
        };
        if self.holding {
            if let Some(p) = ee {
                let missing = hand.target_position[2] - p.z;
                self.load_lift = (self.load_lift + self.temper.load_rate * missing * dt)
                    .clamp(0.0, self.temper.max_load_lift);
            }
        } else {
            self.load_lift -= (self.temper.load_rate * dt).min(1.0) * self.load_lift;
        }
        hand.target_position[2] += self.load_lift;
    }

    /// Where the hand let the object go in the demonstration.
    pub(super) fn place(&self) -> DVec3 {
        self.legs[self.legs.len() - 1].to
    }

    /// Where the demonstration carried the object to, over the goal, before coming down.
    pub(super) fn over_goal(&self) -> DVec3 {
        self.legs[self.legs.len() - 2].to
    }

    /// Where the demonstration ended: drawn back from the place, out of the shelf the way the
    /// object came in.
    pub(super) fn demonstration_end(&self) -> DVec3 {
        let place = self.place();
        let back = DVec3::new(self.scene.start.x - place.x, 0.0, 0.0).normalize_or(DVec3::NEG_X);
        place + back * RETREAT_M
    }
}

/// How far the hand draws back out of the shelf after letting go, m.
const RETREAT_M: f64 = 0.06;

/// The demonstration's waypoints: over the object, down beside it, in to touch it (close),
/// up, over the goal, down onto it (open).
pub(super) fn demonstration_legs(scene: &Scene, t: &Temperament) -> Vec<Leg> {
    let grasp_z = scene.object.z + scene.object_height * 0.5;
    let approach = DVec3::new(
        scene.start.x - scene.object.x,
        scene.start.y - scene.object.y,
        0.0,
    )
    .normalize_or(DVec3::NEG_X);
    // Stop just short of touching it, as a careful person does (the object is then between the
    // fingers already).
    let touch = DVec3::new(scene.object.x, scene.object.y, grasp_z)
        + approach * (scene.object_radius + t.grasp_standoff);
    let before = touch + approach * t.approach_distance;
    // Carry the object clear of the shelf board, rising on the way rather than straight up.
    let shelf = scene.shelf_height();
    let carry_z =
        (shelf + scene.object_height * 0.5 + t.carry_clearance).max(grasp_z + t.carry_clearance);
    let lift = touch
        .lerp(
            DVec3::new(scene.goal.x, scene.goal.y, touch.z),
            t.lift_fraction,
        )
        .with_z(carry_z);
    let over_goal = DVec3::new(scene.goal.x, scene.goal.y, carry_z);
    // Let go a little above the shelf: the object settles the last centimetres by itself.
    let place = DVec3::new(
        scene.goal.x,
        scene.goal.y,
        shelf + scene.object_height * 0.5 + t.place_height,
    );
    vec![
        Leg {
            to: before,
            then: Arrival::Continue,
        },
        Leg {
            to: touch,
            then: Arrival::Close,
        },
        Leg {
            to: lift,
            then: Arrival::Continue,
        },
        Leg {
            to: over_goal,
            then: Arrival::Continue,
        },
        Leg {
            to: place,
            then: Arrival::Open,
        },
    ]
}

/// Minimum-jerk progress: how people move their hand from rest to rest.
pub(super) fn min_jerk(s: f64) -> f64 {
    let s = s.clamp(0.0, 1.0);
    s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)
}
