//! Correcting: what the person does with the pad while a teaching round runs, from what
//! they see and their plan for the round.

use super::*;

impl Person {
    /// The corrections of one 10 ms step of a teaching round.
    pub(super) fn correct(
        &mut self,
        now_us: i64,
        p: DVec3,
        v: DVec3,
        object: Option<DVec3>,
        teleop: &mut Teleop,
    ) {
        let object = object.unwrap_or(self.scene.object);
        let grasp_point = self.grasp_point();
        // How near the object is, along the table (braking, hurrying).
        let to_object = (grasp_point - p).with_z(0.0);
        let touching = self.at_the_object(p, object);
        // Near the object: by where it was taught, or by where it is now (pushed along, it is
        // still the object, not the transfer, however far it went). Near enough to brake a
        // rushing hand reaches farther out than near enough to stop hurrying it (near, only a
        // creeping hand gets γ+, and after a topple γ− comes there at the usual rate); adapting
        // policies taught before to a moved object, the person keeps the whole braking radius
        // gentle (γ+ there spreads into a field being reshaped to the object's new place).
        let within = |radius: f64| {
            (to_object.length() < radius || touching) && !self.this_round.grasped_seen
        };
        let gentle_radius = if self.adapting {
            self.temper.braking_radius
        } else {
            self.temper.gentle_radius
        };
        let near = within(gentle_radius);
        // Presses come at the usual rate, or faster the further off the speed is (the last
        // round this much too slow; meeting the object this much too fast).
        let since_press_us = now_us - self.last_gamma_press_us;
        let due = |rate: f64| since_press_us >= secs_us(self.temper.gamma_press_period_s / rate);
        let speed = v.length();
        // Coming at the object too fast knocks it over: slow the approach down.
        let rushing = within(self.temper.braking_radius) && speed > self.plan.contact_speed;
        // Pushing it along (touching an object already pushed from its place) faster than
        // the fingers can follow: it goes off past its place.
        let pushing = touching && self.sliding && !self.this_round.grasped_seen;
        // (No γ+ while pushing, but for the one below: it spreads back along the approach,
        // and the next hands-off approach knocks a light object over.)
        let shoving = pushing && speed > self.temper.push_speed;
        // Creeping up to it wastes the time the fingers have to close on it.
        let creeping = near
            && !touching
            && self.plan.speed_up
            && !self.plan.slow_down_near_object
            && speed < self.temper.creep_fraction * self.plan.contact_speed;
        let cruising = !near && self.plan.speed_up && speed > self.temper.cruise_speed;
        // Standing against the object with γ as low as it goes: the stick cannot push
        // harder, so one γ+ a round (more would spread back along the approach).
        let standing = pushing
            && speed < self.temper.standing_speed
            && !self.this_round.fingers_seen_closing
            && !self.this_round.unstuck_pressed
            && self.gamma_shown < self.temper.lowest_gamma;
        // (Where γ does nothing the presses become stick pushes: those keep the usual rate,
        // as held longer they teach the field to run off.)
        let max_rate = if self.gamma_works {
            self.temper.max_press_rate
        } else {
            1.0
        };
        let rush_rate = (speed / self.plan.contact_speed).max(1.0).min(max_rate);
        let slowing = (rushing && due(rush_rate))
            || ((shoving || (near && self.plan.slow_down_near_object)) && due(1.0));
        let step = if slowing {
            -1
        } else if cruising && due(self.plan.hurry.min(max_rate)) {
            1
        } else if (creeping || standing) && due(1.0) {
            self.this_round.unstuck_pressed |= standing && !creeping;
            1
        } else {
            0
        };
        if step != 0 {
            teleop.gamma_step = step;
            self.last_gamma_press_us = now_us;
        }
        // Where γ does nothing (the attractor alone, unbounded), speed is corrected with the
        // stick instead: against the motion to slow it, and toward where the hand should go
        // next to hurry it, only while it is heading there (pushed along a motion that heads
        // elsewhere, the field would be taught to run off).
        if !self.gamma_works && teleop.gamma_step != 0 {
            let push = if teleop.gamma_step < 0 {
                -v.normalize_or_zero()
            } else {
                let to = if self.this_round.grasped_seen && self.holding {
                    self.over_goal()
                } else if self.this_round.grasped_seen {
                    self.demonstration_end()
                } else {
                    grasp_point
                };
                let heading = (to - p).normalize_or_zero();
                let on_course = v.normalize_or_zero().dot(heading) > self.temper.heading_min_cos;
                if on_course { heading } else { DVec3::ZERO }
            };
            teleop.attractor_correction = (push * self.temper.push_strength).to_array();
            teleop.gamma_step = 0;
        }
        // Keep moving through the object rather than stopping at it (the demonstration stopped),
        // and nudge on a robot that came to rest on its way there, however near (a field
        // reshaped to a moved object can rest just short of it).
        // Gently where γ speeds the approach too; where it does nothing, the stick is all the
        // person has to move the robot on.
        let nudge = if self.gamma_works {
            self.temper.nudge_strength
        } else {
            self.temper.push_strength
        };
        if touching && !self.this_round.grasped_seen && v.length() < self.temper.keep_moving_speed {
            let dir = self.approach_direction();
            teleop.attractor_correction = (dir * nudge).to_array();
        } else if !touching
            && !self.this_round.grasped_seen
            && v.length() < self.temper.stuck_speed
            && (grasp_point - p).dot(self.approach_direction()) > 0.0
        {
            let dir = (grasp_point - p).normalize_or_zero();
            teleop.attractor_correction = (dir * nudge).to_array();
        }
        // After the grasp, come to rest short of where it should go on to (where the
        // demonstration ended; still holding the object away from the shelf, where it was let
        // go): push it on there. The push takes the rest point out of the field.
        if self.this_round.grasped_seen && v.length() < self.temper.stuck_speed {
            let to = if self.holding {
                (!self.at_the_shelf(object)).then(|| self.place())
            } else {
                Some(self.demonstration_end())
            };
            if let Some(to) = to.filter(|to| to.distance(p) > self.temper.short_of_end) {
                teleop.attractor_correction =
                    ((to - p).normalize_or_zero() * self.temper.push_strength).to_array();
            }
        }
        // Coming in after a grasp closed beside the object: steer the approach over by what
        // the person sees is still off to the side, before the fingers close (full strength
        // from `steer_full_m` off).
        if self.plan.steer_approach.is_some()
            && !self.this_round.grasped_seen
            && !self.this_round.fingers_seen_closing
            && (object - p).truncate().length() < self.temper.approach_steer_radius
        {
            let (_, side) = self.ahead_and_beside(p, object);
            if side.length() > 1e-3 {
                let push = self.steer_push(side.normalize(), side.length()) * self.plan.steer_gain;
                add_to_stick(teleop, push);
            }
        }
        // Coming in after a round that passed high over the object: steer the hand down to
        // the height the demonstration held it at, while it heads in (full strength from
        // `steer_full_m` too high).
        let heading_in = || {
            v.truncate()
                .dot((object - p).truncate().normalize_or_zero())
                > self.temper.min_closing_speed
        };
        if self.plan.steer_down
            && !self.this_round.grasped_seen
            && (object - p).truncate().length() < self.temper.approach_steer_radius
            && heading_in()
        {
            let high = p.z - grasp_point.z;
            if high > 1e-3 {
                add_to_stick(teleop, self.steer_push(DVec3::NEG_Z, high));
            }
        }
        // Carrying it in where the last round let it go off the board: steer it over, by what
        // is still missing (full strength from `steer_full_m` off).
        if let Some(near) = self.plan.steer_near.filter(|_| self.holding) {
            let miss = self.miss(object);
            if (object - near).truncate().length() < self.temper.steer_radius
                && miss.length() > 1e-3
            {
                teleop.attractor_correction =
                    self.steer_push(miss.normalize(), miss.length()).to_array();
            }
        }
        // Still holding the object when it is down at the shelf: let go there. (Heavy objects
        // need this: the arm springs up as the weight leaves the hand, so the demonstration's
        // open samples lie above the closed ones at the bottom of the descent.) Held still
        // over the shelf where the demonstration let it go, it is let go there too.
        let gripper_due =
            now_us - self.last_gripper_press_us >= secs_us(self.temper.gamma_press_period_s);
        let still_s = self
            .this_round
            .still_since_us
            .map_or(0.0, |t| (now_us - t) as f64 * 1e-6);
        let still_at_the_place = still_s >= self.temper.release_still_s
            && p.distance(self.place()) <= self.temper.short_of_end
            && self.over_the_board(object, f64::INFINITY);
        if self.holding && gripper_due && (self.at_the_shelf(object) || still_at_the_place) {
            teleop.gripper_step = 1;
            self.last_gripper_press_us = now_us;
            return;
        }
        // Close a fixed time before contact, which moves the closing point out as the motion
        // gets faster: one gesture of `close_presses` steps, once per round. A hand coming
        // faster than the contact speed will be slowed to it, so the time is taken at that
        // speed (timed at the rushing speed, the press lands far out, where the hand then
        // brakes, and the fingers close short of the object).
        let time_to_contact = self.time_to_take(p, v, grasp_point, object);
        // The fingers already closing while the object is still well off: they will be
        // narrower than it by the time it comes. Press open (one gesture per round), which
        // moves the closing towards the object in the rounds after this one.
        if self.this_round.fingers_seen_closing
            && !self.this_round.grasped_seen
            && !touching
            && gripper_due
            && self.this_round.open_presses < self.temper.close_presses
            && time_to_contact > self.temper.early_close_s
        {
            teleop.gripper_step = 1;
            self.last_gripper_press_us = now_us;
            self.this_round.open_presses += 1;
            return;
        }
        if self.this_round.grasped_seen
            || self.this_round.fingers_seen_closing
            || !gripper_due
            || self.this_round.gripper_presses >= self.temper.close_presses
        {
            return;
        }
        if time_to_contact < self.plan.close_lead_s {
            teleop.gripper_step = -1;
            self.last_gripper_press_us = now_us;
            self.this_round.gripper_presses += 1;
        }
    }

    /// The object's base over the goal region, standing on the shelf board or at most
    /// `release_height` above it. (Carried in under the board, it is not at the shelf:
    /// letting go there drops it on the table.)
    pub(super) fn at_the_shelf(&self, object: DVec3) -> bool {
        self.over_the_board(object, self.temper.release_height)
    }

    /// The object's base over the goal region, on the shelf board or at most `above` over it.
    fn over_the_board(&self, object: DVec3, above: f64) -> bool {
        let (g, h) = (self.scene.goal, self.scene.goal_half_extent);
        let board = self.scene.shelf_height();
        (object.x - g.x).abs() <= h.x
            && (object.y - g.y).abs() <= h.y
            && object.z >= board - 0.001
            && object.z <= board + above
    }

    /// How far (m) and which way a carried object at `p` is from where it can be let down on
    /// the board: toward the region shrunk by `edge_margin` horizontally; up while, still
    /// outside the region, its base is lower than the board plus `board_clearance` (one already
    /// under the board is not lifted into it); and, over the region, down while it is above
    /// the region's top (less `edge_margin`). Zero there.
    pub(super) fn miss(&self, p: DVec3) -> DVec3 {
        let (g, h) = (self.scene.goal, self.scene.goal_half_extent);
        let t = &self.temper;
        // How far outside the shrunk region, per axis (signed: + beyond the far edge).
        let outside =
            |d: f64, half: f64| d.signum() * (d.abs() - (half - t.edge_margin).max(0.0)).max(0.0);
        let (ox, oy) = (outside(p.x - g.x, h.x), outside(p.y - g.y, h.y));
        let board = self.scene.shelf_height();
        let over = ox == 0.0 && oy == 0.0;
        let floor = board + t.board_clearance;
        let dz = if !over && p.z < floor - 0.001 {
            floor - p.z
        } else if over && p.z > g.z + h.z - t.edge_margin {
            g.z + h.z - t.edge_margin - p.z
        } else {
            0.0
        };
        DVec3::new(-ox, -oy, dz)
    }

    /// The stick push that steers along `dir` (a unit vector) by what is `off_m` off: full
    /// `push_strength` from `steer_full_m` off, less when nearer (every steering correction).
    fn steer_push(&self, dir: DVec3, off_m: f64) -> DVec3 {
        dir * (off_m / self.temper.steer_full_m).min(1.0) * self.temper.push_strength
    }

    /// How long (s) before the hand at `p`, moving at `v`, takes the object (base at
    /// `object`): the later of coming along the table to `grasp_point` (there once within
    /// `close_distance`, whichever way it moves; at the contact speed at most, to which a
    /// faster hand will be slowed) and coming down to the height of the object's top while the
    /// fingertips are above it. Short of the grasp point and moving away from it along the
    /// table, or above the top's height and not coming down, the hand is not about to.
    pub(super) fn time_to_take(
        &self,
        p: DVec3,
        v: DVec3,
        grasp_point: DVec3,
        object: DVec3,
    ) -> f64 {
        let t = &self.temper;
        let along = (grasp_point - p).with_z(0.0);
        let closing = v.dot(along.normalize_or_zero());
        let t_along = if along.length() < t.close_distance {
            0.0
        } else if closing > t.min_closing_speed {
            along.length() / closing.min(self.plan.contact_speed)
        } else {
            f64::INFINITY
        };
        let high = self.above_its_top(p, object);
        let t_down = if high <= 0.0 {
            0.0
        } else if -v.z > t.min_closing_speed {
            high / -v.z
        } else {
            f64::INFINITY
        };
        t_along.max(t_down)
    }

    /// The hand at `p` is at `object` (its base): over or beside it, with the fingertips below
    /// its top (higher, the hand passes over it).
    pub(super) fn at_the_object(&self, p: DVec3, object: DVec3) -> bool {
        self.over_or_beside(p, object) && self.above_its_top(p, object) < 0.0
    }

    /// The hand at `p` is over or beside `object`: horizontally within its radius plus
    /// `touch_margin`, at any height.
    pub(super) fn over_or_beside(&self, p: DVec3, object: DVec3) -> bool {
        (p - object).truncate().length() < self.scene.object_radius + self.temper.touch_margin
    }

    /// How far (m) the fingertips at `p` are above the top of `object` (its base); below it,
    /// less than zero.
    pub(super) fn above_its_top(&self, p: DVec3, object: DVec3) -> f64 {
        p.z - object.z - self.scene.object_height
    }

    /// Where `object` is from the hand at `p`, horizontally: how far ahead along the
    /// approach (m), and how far and which way to its side, across the approach.
    pub(super) fn ahead_and_beside(&self, p: DVec3, object: DVec3) -> (f64, DVec3) {
        let along = self.approach_direction().with_z(0.0).normalize_or_zero();
        let off = (object - p).with_z(0.0);
        let ahead = off.dot(along);
        (ahead, off - along * ahead)
    }

    pub(super) fn approach_direction(&self) -> DVec3 {
        let close = self.leg_of(Arrival::Close);
        let from = if close > 0 {
            self.legs[close - 1].to
        } else {
            self.scene.start
        };
        (self.legs[close].to - from).normalize_or_zero()
    }
}

/// Adds `push` to what the stick is already pushed with this step (steering on top of it).
fn add_to_stick(teleop: &mut Teleop, push: DVec3) {
    let c = DVec3::from_array(teleop.attractor_correction) + push;
    teleop.attractor_correction = c.to_array();
}
