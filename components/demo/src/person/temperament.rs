//! The person's temperament: every threshold of their demonstrating, correcting and judging,
//! with its reason.

/// How the person demonstrates and corrects; the defaults are a patient teacher.
#[derive(Debug, Clone, PartialEq)]
pub struct Temperament {
    /// Hand speed during the demonstration's transfers, m/s.
    pub demo_speed: f64,
    /// Pause at the object before closing, and how long to wait for the fingers at most.
    pub pause_s: f64,
    pub grasp_wait_s: f64,
    /// The execution time to reach, s, and the speed-up over the demonstration.
    pub target_time_s: f64,
    pub target_speedup: f64,
    /// Seconds between two γ presses while speeding up.
    pub gamma_press_period_s: f64,
    /// Keep away from the object by this much when pressing γ (m): the approach stays gentle.
    pub gentle_radius: f64,
    /// Below this speed near the object the person pushes the stick forward, m/s.
    pub keep_moving_speed: f64,
    pub push_strength: f64,
    /// The fastest the hand may push the object along before the fingers hold it, m/s: any
    /// faster and the object is far past its place by the time the fingers close (their delay
    /// spreads over a second).
    pub push_speed: f64,
    /// Slower than this (m/s) short of the object, the robot has come to rest on its way there:
    /// the person nudges it on with the stick.
    pub stuck_speed: f64,
    /// γ shown below this on the status line is as low as it goes (the policy's floor is
    /// 0.1): standing against the object then, the person presses γ+ once a round.
    pub lowest_gamma: f64,
    /// The fastest the person lets the hand meet the object, m/s, until they see it knocked
    /// over at a lower speed ...
    pub contact_speed: f64,
    /// ... then this fraction of the speed it fell at, but never below `min_contact_speed`.
    pub topple_margin: f64,
    pub min_contact_speed: f64,
    /// A robot standing still this long (s), away from the goal, has stalled: stop the round.
    pub stall_s: f64,
    /// How long before the object reaches the hand the person presses close, s: a little under
    /// the shortest gripper delay they have seen (the paper measured 0.56-1.54 s), so the
    /// fingers never start before the object is between them. Timing by the time to contact
    /// rather than by distance moves the closing point out as the motion speeds up.
    pub close_lead_s: f64,
    /// The earliest the person will close, s before contact.
    pub max_close_lead_s: f64,
    /// Fingers seen closing more than this long (s) before contact are too early: the person
    /// presses open.
    pub early_close_s: f64,
    /// Presses of "close" per round: one gesture, enough steps to cross the closing
    /// threshold. Every press also lowers the taught width around it, so a person holding the
    /// button down until the fingers move would spread "closed" back to the start.
    pub close_presses: u32,
    /// Fraction of the targets a corrected round must reach before the person tries the policy
    /// hands-off: corrections make a round faster than the policy alone.
    pub aim: f64,
    /// ... and the fraction of the targets the mean of `trials` hands-off trials in a row must
    /// reach to end the teaching (each trial a success).
    pub trial_aim: f64,
    /// How many trials: one trial is one draw of the gripper's delay, and a lucky draw would
    /// end the teaching on a policy slower than it looked.
    pub trials: u32,
    /// A demonstration leg ends once the robot has rested this long (s) at the hand's aim,
    /// even if it hangs lower than aimed (a heavy object on the compliant arm).
    pub sag_rest_s: f64,
    /// Holding the object with its base this close above the shelf (m), the person presses
    /// "open" if the fingers have not opened by themselves.
    pub release_height: f64,
    /// After a round that let the object go off the board (past its edge, or too low or too
    /// high to land on it), the person steers it with the stick near that point, within this
    /// distance (m, horizontally), in the next round ...
    pub steer_radius: f64,
    /// ... so that its base clears the board by this much (m) ...
    pub board_clearance: f64,
    /// ... and it ends at least this far (m) inside the region's edges ...
    pub edge_margin: f64,
    /// ... pushing the stick fully when it is this far (m) off, less when nearer.
    pub steer_full_m: f64,
}

impl Default for Temperament {
    fn default() -> Self {
        Self {
            demo_speed: 0.12,
            pause_s: 0.8,
            grasp_wait_s: 3.0,
            target_time_s: 3.0,
            target_speedup: 4.0,
            gamma_press_period_s: 0.1,
            gentle_radius: 0.08,
            keep_moving_speed: 0.03,
            push_strength: 0.35,
            push_speed: 0.05,
            stuck_speed: 0.02,
            lowest_gamma: 0.12,
            contact_speed: 0.25,
            topple_margin: 0.8,
            min_contact_speed: 0.05,
            stall_s: 1.5,
            close_lead_s: 0.5,
            max_close_lead_s: 0.8,
            early_close_s: 0.2,
            close_presses: 2,
            aim: 0.95,
            trial_aim: 0.95,
            trials: 3,
            sag_rest_s: 0.5,
            release_height: 0.01,
            steer_radius: 0.12,
            board_clearance: 0.015,
            edge_margin: 0.02,
            steer_full_m: 0.05,
        }
    }
}
