//! What the person carries from round to round (the plan) and what they see within one.

use super::*;

/// What the person learned from the last round, and how they will correct the next.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Plan {
    /// Press γ+ along the transfers this round: the last successful round (or set of
    /// trials) was not fast enough, and, where γ does nothing, no topple came since.
    pub(super) speed_up: bool,
    /// How many times as often as usual γ+ is pressed: the last successful round took this
    /// many times the target.
    pub(super) hurry: f64,
    /// Press γ− near the object (the object fell over).
    pub(super) slow_down_near_object: bool,
    /// Press "close" this long before reaching the object, s.
    pub(super) close_lead_s: f64,
    /// The fastest the hand may meet the object, m/s: what the person has learned of it.
    pub(super) contact_speed: f64,
    /// Hands off this round: see what the policy does alone.
    pub(super) trial: bool,
    /// The execution times of the hands-off trials so far in a row.
    pub(super) trial_times_s: Vec<f64>,
    /// A hands-off trial of this teaching failed.
    pub(super) trial_failed: bool,
    /// Where the last round let the object go where it could not stand: the person steers
    /// it near there this round.
    pub(super) steer_near: Option<DVec3>,
    /// How far to the side of the fingers the object was when the last round's grasp closed
    /// beside it (horizontal, across the approach): the person steers the approach over by it.
    pub(super) steer_approach: Option<DVec3>,
    /// How hard the person steers the approach (of the usual): times `overshot_steer` each
    /// time a grasp closed beside the object on the other side from the last one (the
    /// steering overshot).
    pub(super) steer_gain: f64,
    /// A round's grasp failed with the hand coming in too high over or beside the object: the
    /// person steers the approach down, until a grasp holds.
    pub(super) steer_down: bool,
    /// The side the last grasp beside the object closed on.
    pub(super) last_beside: Option<DVec3>,
    /// The quickest motion of a successful corrected round so far, s (its time less the
    /// time the hand pushed the object waiting for the fingers, which the gripper's delay
    /// sets), and the execution times of the successful corrected rounds since whose motion
    /// was not quicker than it by `plateau_gain_s`.
    pub(super) best_motion_s: Option<f64>,
    pub(super) plateau_s: Vec<f64>,
    /// The person takes this (the mean of a plateau's rounds, s) as the speed the set-up allows.
    pub(super) settled_s: Option<f64>,
    /// The mean of the last successful set of hands-off trials since settling, s.
    pub(super) last_set_mean_s: Option<f64>,
    /// Hands-off trials of this teaching that stood still at the object waiting for the
    /// fingers: after `stood_trials` of them the person takes it as the set-up allows.
    pub(super) trials_stood: u32,
}

impl Plan {
    /// The plan for the first round of a teaching, with what the person knows of the
    /// gripper's timing and of how gently the object wants meeting.
    pub(super) fn first(close_lead_s: f64, contact_speed: f64) -> Self {
        Plan {
            speed_up: true,
            hurry: 1.0,
            slow_down_near_object: false,
            close_lead_s,
            contact_speed,
            trial: false,
            trial_times_s: Vec::new(),
            trial_failed: false,
            steer_near: None,
            steer_approach: None,
            steer_down: false,
            steer_gain: 1.0,
            last_beside: None,
            best_motion_s: None,
            plateau_s: Vec::new(),
            settled_s: None,
            last_set_mean_s: None,
            trials_stood: 0,
        }
    }

    /// A successful corrected round of `t` s whose motion took `motion_s`: is the policy
    /// still getting faster? The motion, not the time, tells: one draw of the gripper's delay
    /// moves the time by more than a round of corrections does.
    pub(super) fn note_speed(&mut self, t: f64, motion_s: f64, temper: &Temperament) {
        match self.best_motion_s {
            Some(best) if motion_s > best - temper.plateau_gain_s => {
                self.best_motion_s = Some(best.min(motion_s));
                self.plateau_s.push(t);
            }
            _ => {
                self.best_motion_s = Some(motion_s);
                self.plateau_s.clear();
            }
        }
        if self.plateau_s.len() >= temper.plateau_rounds as usize {
            let n = self.plateau_s.len() as f64;
            self.settled_s = Some(self.plateau_s.iter().sum::<f64>() / n);
        }
    }
}

/// What the person has seen and done in one round: all of it starts afresh at each execute.
#[derive(Debug, Default, Clone, PartialEq)]
pub(super) struct ThisRound {
    /// Gripper presses given: close, and open against an early closing.
    pub(super) gripper_presses: u32,
    pub(super) open_presses: u32,
    /// The fingers were seen moving closed.
    pub(super) fingers_seen_closing: bool,
    /// When they shut past the object's width without holding it, the object was this far
    /// ahead of the hand along the approach, m, and this far to its side (horizontal, across
    /// the approach).
    pub(super) object_ahead_at_closing: Option<f64>,
    pub(super) object_beside_at_closing: Option<DVec3>,
    /// ... and the fingertips were then above its top (they shut over it).
    pub(super) closed_over_object: bool,
    /// The lowest the fingertips came (m, above the table) while over the object, horizontally
    /// within its radius and the touch margin, before the grasp.
    pub(super) lowest_over_object: Option<f64>,
    pub(super) grasped_seen: bool,
    /// When the hand began pushing the object along, and when the fingers took hold of it.
    pub(super) pushed_since_us: Option<i64>,
    pub(super) held_since_us: Option<i64>,
    /// Where the hand let the object go.
    pub(super) released_at: Option<DVec3>,
    /// The one γ+ against standing at the object has been given.
    pub(super) unstuck_pressed: bool,
    pub(super) toppled_seen: bool,
    /// The hand stood still at the object (slower than `standing_speed`) before the fingers
    /// held it: not a pick on the move.
    pub(super) stood_at_object: bool,
    pub(super) stop_pressed: bool,
    /// Since when the fingertips have been down on the table, this time.
    pub(super) on_the_table_since_us: Option<i64>,
    pub(super) still_since_us: Option<i64>,
    /// Time spent correcting, per aspect: the attractor (the stick), γ, the gripper, µs.
    pub(super) feedback_us: [i64; 3],
    /// The hand guided the robot back this round, and is guiding it now ...
    pub(super) guided: bool,
    pub(super) guiding: bool,
    /// ... leading it on over the goal, from where it stood still with the object.
    pub(super) leading_on: bool,
    pub(super) last_correction_us: Option<i64>,
}

impl ThisRound {
    /// How long the hand pushed the object along before the fingers held it, s: the time
    /// the gripper's delay set (0 when it did not push it, or nothing held it).
    pub(super) fn pushed_s(&self) -> f64 {
        match (self.pushed_since_us, self.held_since_us) {
            (Some(from), Some(to)) => (to - from).max(0) as f64 * 1e-6,
            _ => 0.0,
        }
    }
}
