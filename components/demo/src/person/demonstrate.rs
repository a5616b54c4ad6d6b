//! Demonstrating: the waypoints the person's hand walks, how it moves, and how it holds up a
//! load the compliant arm sags under.

use super::*;
use fluentpick_attractor::frame::quat_from_wxyz;
use std::f64::consts::{FRAC_PI_2, PI};

/// How the person's wrist holds the end effector while demonstrating.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Wrist {
    /// The orientation the end effector was in when the demonstration began.
    pub start: DQuat,
    /// The orientation the hand grasps and carries in.
    pub grip: DQuat,
}

impl Wrist {
    /// A wrist that turns `start` about the vertical until the closing axis (the hand's y) lies
    /// across `approach`, the direction the hand moves in to the object: the fingers then
    /// straddle the object as it comes between them, from whichever side. The fingers are
    /// symmetric, so the turn is the smaller of the two that do it (at most a quarter turn).
    pub fn turning_for(start: DQuat, approach: DVec3) -> Self {
        let x = start * DVec3::X;
        let turn = approach.y.atan2(approach.x) - x.y.atan2(x.x);
        let turn = (turn + FRAC_PI_2).rem_euclid(PI) - FRAC_PI_2;
        Wrist {
            start,
            grip: DQuat::from_rotation_z(turn) * start,
        }
    }

    /// The orientation a fraction `s` of the way through the turn.
    pub fn along(&self, s: f64) -> DQuat {
        self.start.slerp(self.grip, s)
    }

    /// How far the wrist turns, rad.
    pub fn turn(&self) -> f64 {
        self.start.angle_between(self.grip)
    }
}

impl Person {
    /// Recording starts where the robot stands (`at`). The hand first turns it to the grip
    /// when the turn is worth making; a smaller one the fingers' clearance takes, and the hand
    /// does not turn the robot at all.
    pub(super) fn begin_demonstration(&mut self, now_us: i64, sight: &Sight<'_>, at: DVec3) {
        // What a demonstration keeps of its own progress starts afresh (a second one too,
        // after starting over).
        self.open_pressed = false;
        self.release_seen_us = None;
        self.leg_rest_since_us = None;
        let tolerance = self.temper.turn_tolerance_deg.to_radians();
        self.wrist = sight
            .robot
            .and_then(|r| quat_from_wxyz(r.orientation))
            .map(|q| Wrist::turning_for(q, self.approach_direction()))
            .filter(|w| w.turn() >= tolerance);
        self.press(Teleop::CMD_RECORD_START);
        self.stage = match self.wrist {
            Some(_) => Stage::Turn {
                since_us: now_us.max(1),
                at,
            },
            None => Stage::Demonstrate {
                leg: 0,
                leg_start_us: now_us.max(1),
                from: at,
            },
        };
    }

    /// The hand holding the robot at `at` while it turns it to the grip, at the person's wrist
    /// speed. The first leg begins once the end effector is within the tolerance of the grip
    /// and has stopped turning (or has had its time to follow).
    pub(super) fn turn_the_hand(
        &mut self,
        now_us: i64,
        sight: &Sight<'_>,
        since_us: i64,
        at: DVec3,
    ) -> Option<SimHand> {
        let w = self.wrist?;
        let duration =
            (w.turn().to_degrees() / self.temper.wrist_speed_deg_s).max(self.temper.min_move_s);
        let elapsed = (now_us - since_us) as f64 * 1e-6;
        let s = (elapsed / duration).clamp(0.0, 1.0);
        let tolerance = self.temper.turn_tolerance_deg.to_radians();
        let turned = sight.robot.is_some_and(|r| {
            quat_from_wxyz(r.orientation).is_some_and(|q| q.angle_between(w.grip) < tolerance)
                && DVec3::from_array(r.angular_velocity).length() < self.temper.turned_rate
        });
        if s >= 1.0 && (turned || elapsed >= duration + self.temper.turn_settle_s) {
            self.stage = Stage::Demonstrate {
                leg: 0,
                leg_start_us: now_us,
                from: at,
            };
        }
        Some(self.demonstrating_hand(now_us, at, Some(w.along(min_jerk(s)))))
    }
}

impl Person {
    /// One step of walking demonstration leg `leg` (begun at `leg_start_us` from `from`): the
    /// hand's aim along it, and on arrival what the leg ends in (on, close, open).
    pub(super) fn walk_leg(
        &mut self,
        now_us: i64,
        seen: Seen,
        (leg, leg_start_us, from): (usize, i64, DVec3),
        teleop: &mut Teleop,
    ) -> Option<SimHand> {
        let ee = seen.ee;
        let to = self.legs[leg].to;
        let duration = (to.distance(from) / self.temper.demo_speed).max(self.temper.min_move_s);
        let s = ((now_us - leg_start_us) as f64 * 1e-6 / duration).clamp(0.0, 1.0);
        let hand = Some(self.demonstrating_hand(
            now_us,
            from.lerp(to, min_jerk(s)),
            self.wrist.map(|w| w.grip),
        ));
        // People let go as the object touches down, not after stopping: the open
        // samples then lie at the bottom of the descent, the closed ones above.
        if self.legs[leg].then == Arrival::Open
            && s >= self.temper.open_press_at
            && !self.open_pressed
        {
            teleop.gripper_step = 1;
            self.open_pressed = true;
        }
        // Arrived when the robot is there, or has come to rest under the hand: a heavy
        // object sags the compliant arm below the hand's aim, and a person accepts that.
        let resting = ee.is_some_and(|(_, v)| v.length() < self.temper.leg_rest_speed);
        holding_since(&mut self.leg_rest_since_us, s >= 1.0 && resting, now_us);
        let rested_for = self.leg_rest_since_us.map_or(0, |t| now_us - t);
        let arrived = resting
            && s >= 1.0
            && (ee.is_some_and(|(p, _)| p.distance(to) < self.temper.leg_reached)
                || rested_for >= secs_us(self.temper.sag_rest_s));
        if arrived {
            match self.legs[leg].then {
                Arrival::Continue => self.next_leg(leg, now_us, to),
                Arrival::Close => {
                    if now_us - leg_start_us >= secs_us(duration + self.temper.pause_s) {
                        teleop.gripper_step = -1;
                        self.stage = Stage::WaitGrasp { since_us: now_us };
                    }
                }
                Arrival::Open => self.stage = Stage::WaitRelease { since_us: now_us },
            }
        }
        hand
    }

    /// Holding the hand at the object while the fingers close on it.
    pub(super) fn wait_for_grasp(
        &mut self,
        now_us: i64,
        sight: &Sight<'_>,
        since_us: i64,
    ) -> SimHand {
        // Nobody holds perfectly still: the hand drifts on a little while the fingers
        // close, so the closed samples lie just past the open ones.
        let drift = ((now_us - since_us) as f64 * 1e-6 / self.temper.grasp_wait_s).min(1.0)
            * self.temper.grasp_drift;
        let touch = self.grasp_point();
        let hand = self.demonstrating_hand(
            now_us,
            touch + self.approach_direction() * drift,
            self.wrist.map(|w| w.grip),
        );
        let held = sight.gripper.is_some_and(|g| g.is_grasped);
        if (held && now_us - since_us > secs_us(self.temper.grasp_hold_s))
            || now_us - since_us > secs_us(self.temper.grasp_wait_s)
        {
            let leg = self.leg_of(Arrival::Close);
            self.next_leg(leg, now_us, self.legs[leg].to);
        }
        hand
    }

    /// At the goal: waiting for the fingers to open, drawing the hand back, then stopping the
    /// recording.
    pub(super) fn wait_for_release(
        &mut self,
        now_us: i64,
        sight: &Sight<'_>,
        since_us: i64,
        teleop: &mut Teleop,
    ) -> SimHand {
        // Once the fingers have opened, draw the hand back out of the shelf, the way the
        // object came in (lifting would retrace the descent, where it was still closed).
        let place = self.place();
        let open = sight.gripper.is_some_and(|g| self.fingers_open(g));
        let opened_for = if open { now_us - since_us } else { 0 };
        if open && self.release_seen_us.is_none() {
            self.release_seen_us = Some(now_us);
        }
        let back = self
            .release_seen_us
            .map_or(0.0, |t| min_jerk((now_us - t) as f64 * 1e-6));
        let mut hand = self.demonstrating_hand(
            now_us,
            place.lerp(self.demonstration_end(), back),
            self.wrist.map(|w| w.grip),
        );
        // Then hold still a moment before stopping: the motion is taught to end here.
        let lifted = self
            .release_seen_us
            .is_some_and(|t| now_us - t > secs_us(self.temper.release_back_s));
        if lifted || (opened_for == 0 && now_us - since_us > secs_us(self.temper.release_wait_s)) {
            self.press(Teleop::CMD_RECORD_STOP);
            *teleop = self.teleop(now_us, true);
            hand = self.hand(now_us, None);
            self.stage = Stage::AwaitTraining;
        }
        hand
    }

    /// Where the demonstration's hand stopped at the object for the fingers to close: the
    /// grasp point.
    pub(super) fn grasp_point(&self) -> DVec3 {
        self.legs[self.leg_of(Arrival::Close)].to
    }

    pub(super) fn leg_of(&self, arrival: Arrival) -> usize {
        self.legs
            .iter()
            .position(|l| l.then == arrival)
            .unwrap_or(0)
    }

    pub(super) fn next_leg(&mut self, leg: usize, now_us: i64, from: DVec3) {
        if leg + 1 < self.legs.len() {
            self.stage = Stage::Demonstrate {
                leg: leg + 1,
                leg_start_us: now_us,
                from,
            };
        }
    }
}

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
        place + back * self.temper.retreat
    }
}

/// How high above its base the fingertips hold the object: at `grasp_height_fraction` of its
/// height, or lower so the palm comes `palm_overlap` below its top, but never below
/// `min_grasp_height_fraction` (the fingertips keep clear of the table).
pub(super) fn grasp_height(scene: &Scene, t: &Temperament) -> f64 {
    let h = scene.object_height;
    (t.grasp_height_fraction * h)
        .min(h - scene.finger_length - t.palm_overlap)
        .max(t.min_grasp_height_fraction * h)
}

/// The demonstration's waypoints: over the object, down beside it, in to touch it (close),
/// up, over the goal, down onto it (open).
pub(super) fn demonstration_legs(scene: &Scene, t: &Temperament) -> Vec<Leg> {
    let grasp_z = scene.object.z + grasp_height(scene, t);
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
