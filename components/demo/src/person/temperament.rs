//! The person's temperament, the teacher model: every threshold of their demonstrating,
//! correcting and judging, with its reason. `config/teacher-model.toml` holds the defaults;
//! another file is a different person (`demo --teacher-model FILE`).

use std::path::Path;

use fluentpick_config::ConfigError;
use serde::Deserialize;

/// How the person demonstrates and corrects; the defaults are a patient teacher.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Temperament {
    /// Hand speed during the demonstration's transfers, m/s.
    pub demo_speed: f64,
    /// Pause at the object before closing, and how long to wait for the fingers at most.
    pub pause_s: f64,
    pub grasp_wait_s: f64,
    /// The demonstration stops this far short of touching the object (m), as a careful person
    /// does: the object is then between the fingers already.
    pub grasp_standoff: f64,
    /// It holds the object at half its height, or lower so that the palm comes at least this
    /// far below its top (m): on the move the palm then meets the object and carries it into
    /// the fingers, where a short object would pass under it between the open fingers.
    pub palm_overlap: f64,
    /// It comes down this far before the object (m), then moves in.
    pub approach_distance: f64,
    /// It carries the object's base this far above the shelf board and the grasp (m) ...
    pub carry_clearance: f64,
    /// ... rising while it covers this fraction of the way to the goal, not straight up.
    pub lift_fraction: f64,
    /// It lets go this far above the board (m): the object settles the last bit by itself.
    pub place_height: f64,
    /// Carrying, the hand makes up for a load sagging the compliant arm at this rate (1/s) ...
    pub load_rate: f64,
    /// ... by at most this much (m).
    pub max_load_lift: f64,
    /// Before moving, the person turns the hand where it stands at this speed (deg/s), so the
    /// fingers straddle the object on the way in: an execution then turns early, not late on
    /// its fast approach ...
    pub wrist_speed_deg_s: f64,
    /// ... unless the turn is smaller than this (deg: the fingers' clearance takes it), and
    /// they turn it to within this before moving (or move on once it has had two seconds
    /// more than the turn to follow).
    pub turn_tolerance_deg: f64,
    /// The execution time to reach, s, and the speed-up over the demonstration.
    pub target_time_s: f64,
    pub target_speedup: f64,
    /// Seconds between two γ presses while speeding up ...
    pub gamma_press_period_s: f64,
    /// ... or down to this many times as often, the further the speed is off: the last round
    /// taking that many times the target, the hand meeting the object at that many times the
    /// contact speed.
    pub max_press_rate: f64,
    /// Within this of the taught grasp point (m) no γ+ hurrying the approach (only for a hand
    /// creeping there, or standing at the object): the last of the approach stays gentle ...
    pub gentle_radius: f64,
    /// ... and within this (m, at least `gentle_radius`) a hand coming faster than the contact
    /// speed is slowed. The person hurries the hand in as near as they dare and brakes it from
    /// farther out: the fingers may react before a hand that comes in gently has arrived.
    pub braking_radius: f64,
    /// The hand is at the object within its radius plus this (m).
    pub touch_margin: f64,
    /// Away from the object, γ+ only on a robot moving faster than this (m/s): a robot at rest
    /// is not sped up by γ.
    pub cruise_speed: f64,
    /// Near the object, slower than this fraction of the contact speed is creeping up to it.
    pub creep_fraction: f64,
    /// Below this speed near the object the person pushes the stick forward, m/s.
    pub keep_moving_speed: f64,
    pub push_strength: f64,
    /// On the way in, before the grasp, a nudge is gentler (of full) where γ speeds the
    /// approach too: at the object the hand is a centimetre or two from touching it, and a
    /// firm push there knocks it over. (Where γ does nothing, the stick is all there is.)
    pub nudge_strength: f64,
    /// Where γ does nothing, the stick hurries a motion only while the cosine of the angle
    /// between it and where the hand should go next is above this (0.7: within about 46°):
    /// pushed along a motion headed elsewhere, the field would be taught to run off.
    pub heading_min_cos: f64,
    /// The fastest the hand may push the object along before the fingers hold it, m/s: any
    /// faster and the object is far past its place by the time the fingers close (their delay
    /// spreads over a second).
    pub push_speed: f64,
    /// Slower than this (m/s) short of the object, the robot has come to rest on its way there:
    /// the person nudges it on with the stick.
    pub stuck_speed: f64,
    /// Against the object slower than this (m/s): standing there. With γ at its floor the
    /// person presses γ+ once a round; in a hands-off trial it is no pick on the move.
    pub standing_speed: f64,
    /// γ shown below this on the status line is as low as it goes (the policy's floor is
    /// 0.1): standing against the object then, the person presses γ+ once a round.
    pub lowest_gamma: f64,
    /// The fastest the person lets the hand meet the object, m/s, until they see it knocked
    /// over at a lower speed ...
    pub contact_speed: f64,
    /// ... then this fraction of the speed it fell at, but never below `min_contact_speed`.
    pub topple_margin: f64,
    pub min_contact_speed: f64,
    /// A robot standing still this long (s) before its execution ends has stalled: stop the
    /// round.
    pub stall_s: f64,
    /// Fingertips this near the table (m, above the surface the object stood on) are down on
    /// it; held there for `stall_s`, the round has failed, and the person stops it.
    pub table_margin: f64,
    /// After the grasp, a robot at rest farther than this (m) from where the demonstration
    /// ended (or, still holding the object, from where it was let go) has not finished: the
    /// person pushes it on there with the stick, which takes the rest point the corrections
    /// left in the field out of it. Under the attractor's `goal_tolerance_m`: a robot resting
    /// where its execution does not count as arrived is always pushed on (else it rests there
    /// hands-off until stopped); the demo refuses a model where it is not.
    pub short_of_end: f64,
    /// How long before the object reaches the hand the person presses close, s: a little under
    /// the shortest gripper delay they have seen (the paper measured 0.56-1.54 s), so the
    /// fingers never start before the object is between them. Timing by the time to contact
    /// rather than by distance moves the closing point out as the motion speeds up.
    pub close_lead_s: f64,
    /// The earliest the person will close, s before contact ...
    pub max_close_lead_s: f64,
    /// ... and the latest.
    pub min_close_lead_s: f64,
    /// After a grasp that closed on air with the object still ahead of the fingers the person
    /// closes this much later (s); with it between or past them, or after it slipped away
    /// before the fingers came, this much earlier.
    pub close_lead_step_s: f64,
    /// Approaching the object (or coming down to its top) slower than this (m/s), it is not
    /// coming: no time to contact.
    pub min_closing_speed: f64,
    /// This near the taught grasp point along the table (m), the hand is there: the person
    /// closes whatever the timing, once it is also down at the object's top.
    pub close_distance: f64,
    /// Fingers seen closing more than this long (s) before contact are too early: the person
    /// presses open.
    pub early_close_s: f64,
    /// Presses of "close" per round: one gesture, enough steps to cross the closing
    /// threshold. Every press also lowers the taught width around it, so a person holding the
    /// button down until the fingers move would spread "closed" back to the start.
    pub close_presses: u32,
    /// Fingers narrower than this (m) without having held anything: the grasp closed on air.
    pub closed_width: f64,
    /// A teaching that reaches the round limit is started over with a new demonstration this
    /// many times, each with the limit's rounds again: corrections cannot always undo what
    /// went wrong early (a gripper field closed along the whole way in, a speed field that
    /// crawls), and a person would start afresh rather than give up. What they learned of the
    /// object (how gently to meet it) and of the gripper's timing, they keep.
    pub restarts: u32,
    /// Fraction of the targets a corrected round must reach before the person tries the policy
    /// hands-off: corrections make a round faster than the policy alone.
    pub aim: f64,
    /// ... and the fraction of the targets the mean of `trials` hands-off trials in a row must
    /// reach to end the teaching (each trial a success).
    pub trial_aim: f64,
    /// How many trials: one trial is one draw of the gripper's delay, and a lucky draw would
    /// end the teaching on a policy slower than it looked. Two clean ones in a row satisfy the
    /// person; a third costs a round in every teaching for little more certainty.
    pub trials: u32,
    /// ... or this many in doubt: once a hands-off trial of the teaching has failed (the person
    /// has seen the policy fail alone), or when one of the set missed the targets.
    pub trials_in_doubt: u32,
    /// A hands-off trial slower than the targets by more than this fraction ends the trials
    /// (before the person has settled): the policy is plainly not there yet.
    pub trial_slack: f64,
    /// Hands-off trials that stood still at the object waiting for the fingers (not the pick
    /// on the move being taught) send the person back to correcting this many times a
    /// teaching, unless a trial of the teaching failed or they adapt policies taught before;
    /// after that, it is what the set-up allows. Each costs corrected rounds, and on a field
    /// reshaped to a moved object more corrections can undo what holds.
    pub stood_trials: u32,
    /// After this many successful corrected rounds in a row whose motion (the round less the
    /// time the hand pushed the object waiting for the fingers) was not quicker, by
    /// `plateau_gain_s`, than the best before them, the person takes the speed as what this
    /// set-up allows (a slower gripper sets it, or γ at its ceiling) ...
    pub plateau_rounds: u32,
    pub plateau_gain_s: f64,
    /// ... and ends the teaching on hands-off trials whose mean is within this fraction above
    /// the mean of those rounds, or on a second set of trials no faster than the first: the
    /// corrections in between did not speed the policy up either.
    pub plateau_slack: f64,
    /// A demonstration leg ends once the robot has rested this long (s) at the hand's aim,
    /// even if it hangs lower than aimed (a heavy object on the compliant arm).
    pub sag_rest_s: f64,
    /// Holding the object with its base this close above the shelf (m), the person presses
    /// "open" if the fingers have not opened by themselves.
    pub release_height: f64,
    /// Holding it still this long (s) where the demonstration let it go, within
    /// `short_of_end` of there (nearer, nothing pushes it on), they press open too.
    pub release_still_s: f64,
    /// Fingers at rest within this (m) of the width the hand opens to are open: the person
    /// starts a round or the demonstration's next leg then.
    pub open_seen: f64,
    /// Fingers moving and this far (m) in from the open width are closing.
    pub closing_seen: f64,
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
    /// Fingers that closed with the object this far (m) to their side, across the approach,
    /// closed beside it: the next approach is steered over (fingers 8 cm apart take an object
    /// a little off their centre).
    pub beside_margin: f64,
    /// ... from this far (m, horizontally) from the object on: far enough out for the hand to
    /// come across before the fingers close on it, which it cannot in the last centimetres.
    pub approach_steer_radius: f64,
    /// A grasp that failed with the hand passing the object this far (m) or more above the
    /// height the demonstration held it at came in too high (the palm does not carry the object
    /// into the fingers; it slips through between them): the next approach is
    /// steered down to that height as it comes in.
    pub above_margin: f64,
    /// A grasp beside the object on the other side from the last one: the steering carried
    /// the approach across, and the person steers this much as hard from then on (of full).
    pub overshot_steer: f64,
    /// Guiding a robot that stopped for uncertainty back to where they demonstrated, the hand
    /// leads the end effector by at most this much (m): a firm, steady pull ...
    pub guide_lead: f64,
    /// ... when it stopped for uncertainty, or stood still this long (s) ...
    pub guide_still_s: f64,
    /// ... where the status line shows the policy this unsure (normalised variance).
    pub guide_variance: f64,
    /// How high up the object the fingertips hold it, as a fraction of its height (before the
    /// palm's overlap lowers it) ...
    pub grasp_height_fraction: f64,
    /// ... and never lower than this fraction (the fingertips keep clear of the table).
    pub min_grasp_height_fraction: f64,
    /// The shortest any movement of the hand takes in the demonstration, s (a leg, a turn).
    pub min_move_s: f64,
    /// A demonstration leg has come to rest at its end below this robot speed ...
    pub leg_rest_speed: f64,
    /// ... and has reached its aim within this (m).
    pub leg_reached: f64,
    /// The robot has stopped turning below this angular speed, rad/s ...
    pub turned_rate: f64,
    /// ... and the hand waits at most this long past the turn's own duration for it, s.
    pub turn_settle_s: f64,
    /// Waiting for the fingers, the hand drifts on this far along the approach over
    /// `grasp_wait_s` (nobody holds still), so the closed samples lie just past the open ones.
    pub grasp_drift: f64,
    /// Once the fingers hold, and at least this long (s) after pressing close, the
    /// demonstrating hand moves on.
    pub grasp_hold_s: f64,
    /// The demonstrating person presses open this far through the leg that sets the object down
    /// (a fraction): people let go as it touches down, not after stopping.
    pub open_press_at: f64,
    /// After letting go, the hand draws back this far out of the shelf, m: where the
    /// demonstration ends.
    pub retreat: f64,
    /// The fingers open at the shelf, the hand draws back and holds for this long (s) before the
    /// recording is stopped ...
    pub release_back_s: f64,
    /// ... or it is stopped once the fingers have not opened this long (s).
    pub release_wait_s: f64,
    /// How much the hand shakes the stick while pushing it: the standard deviation per axis, of
    /// full deflection (0: exact) ...
    pub stick_noise: f64,
    /// ... smooth over this long (s), as a hand's tremor is.
    pub stick_tremor_s: f64,
    /// A round under way this long (s) before the person starts correcting it: seeing what it
    /// does, then reacting.
    pub reaction_s: f64,
    /// After a round, this long (s) before the person sends the robot home ...
    pub look_s: f64,
    /// ... and it counts as home no sooner than this after the round ended (s), at rest, the
    /// fingers open and the attractor idle ...
    pub home_s: f64,
    /// ... at rest meaning slower than this (m/s; faster, a round's motion has begun).
    pub rest_speed: f64,
    /// The object put back, this long (s) before the next round starts.
    pub reset_settle_s: f64,
    /// An execution over, the longest (s) the person waits for the object to come to rest before
    /// judging the round.
    pub settle_s: f64,
}

impl Default for Temperament {
    fn default() -> Self {
        Self {
            demo_speed: 0.12,
            wrist_speed_deg_s: 90.0,
            turn_tolerance_deg: 2.0,
            pause_s: 0.8,
            grasp_wait_s: 3.0,
            grasp_standoff: 0.012,
            palm_overlap: 0.03,
            approach_distance: 0.10,
            carry_clearance: 0.05,
            lift_fraction: 0.25,
            place_height: 0.03,
            load_rate: 4.0,
            max_load_lift: 0.05,
            target_time_s: 3.0,
            target_speedup: 4.0,
            gamma_press_period_s: 0.1,
            max_press_rate: 2.0,
            gentle_radius: 0.05,
            braking_radius: 0.08,
            touch_margin: 0.03,
            cruise_speed: 0.02,
            creep_fraction: 0.8,
            keep_moving_speed: 0.03,
            push_strength: 0.35,
            nudge_strength: 0.15,
            heading_min_cos: 0.7,
            push_speed: 0.05,
            stuck_speed: 0.02,
            standing_speed: 0.01,
            lowest_gamma: 0.12,
            contact_speed: 0.25,
            topple_margin: 0.8,
            min_contact_speed: 0.05,
            stall_s: 1.5,
            table_margin: 0.005,
            short_of_end: 0.015,
            close_lead_s: 0.5,
            max_close_lead_s: 0.8,
            min_close_lead_s: 0.1,
            close_lead_step_s: 0.1,
            min_closing_speed: 0.02,
            close_distance: 0.005,
            early_close_s: 0.2,
            close_presses: 2,
            closed_width: 0.01,
            restarts: 1,
            aim: 0.95,
            trial_aim: 1.0,
            trials: 2,
            trials_in_doubt: 3,
            trial_slack: 0.1,
            stood_trials: 3,
            plateau_rounds: 3,
            plateau_gain_s: 0.1,
            plateau_slack: 0.1,
            sag_rest_s: 0.5,
            release_height: 0.01,
            release_still_s: 0.3,
            open_seen: 0.005,
            closing_seen: 0.001,
            steer_radius: 0.12,
            board_clearance: 0.015,
            edge_margin: 0.02,
            steer_full_m: 0.05,
            beside_margin: 0.02,
            approach_steer_radius: 0.24,
            above_margin: 0.02,
            overshot_steer: 0.5,
            guide_lead: 0.05,
            guide_still_s: 0.3,
            guide_variance: 0.9,
            grasp_height_fraction: 0.5,
            min_grasp_height_fraction: 0.25,
            min_move_s: 0.5,
            leg_rest_speed: 0.02,
            leg_reached: 0.01,
            turned_rate: 0.05,
            turn_settle_s: 2.0,
            grasp_drift: 0.01,
            grasp_hold_s: 0.3,
            open_press_at: 0.8,
            retreat: 0.06,
            release_back_s: 2.3,
            release_wait_s: 4.0,
            stick_noise: 0.0,
            stick_tremor_s: 0.1,
            reaction_s: 0.3,
            look_s: 0.2,
            home_s: 1.0,
            rest_speed: 0.01,
            reset_settle_s: 0.3,
            settle_s: 3.0,
        }
    }
}

/// The text of `config/teacher-model.toml` (equal to [`Temperament::default`]).
pub const DEFAULT_TEACHER_MODEL_TOML: &str = include_str!("../../../../config/teacher-model.toml");

impl Temperament {
    /// Reads, parses and checks a teacher model file.
    pub fn from_file(path: &Path) -> Result<Self, ConfigError> {
        fluentpick_config::load(path)
    }

    /// Parses and checks; `origin` names the source in errors.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Self, ConfigError> {
        fluentpick_config::from_toml_str(text, origin)
    }

    /// Every value finite and within what it can mean, naming the key.
    pub fn validate(&self, origin: &str) -> Result<(), ConfigError> {
        let bad = |key: &'static str, why: String| Err(ConfigError::invalid(origin, key, why));
        let positive = [
            ("demo_speed", self.demo_speed),
            ("wrist_speed_deg_s", self.wrist_speed_deg_s),
            ("turn_tolerance_deg", self.turn_tolerance_deg),
            ("target_time_s", self.target_time_s),
            ("target_speedup", self.target_speedup),
            ("gamma_press_period_s", self.gamma_press_period_s),
            ("topple_margin", self.topple_margin),
            ("stall_s", self.stall_s),
            ("table_margin", self.table_margin),
            ("short_of_end", self.short_of_end),
            ("plateau_gain_s", self.plateau_gain_s),
            ("steer_full_m", self.steer_full_m),
            ("guide_lead", self.guide_lead),
            ("beside_margin", self.beside_margin),
            ("above_margin", self.above_margin),
            ("guide_still_s", self.guide_still_s),
            ("load_rate", self.load_rate),
            ("min_move_s", self.min_move_s),
            ("leg_rest_speed", self.leg_rest_speed),
            ("leg_reached", self.leg_reached),
            ("turned_rate", self.turned_rate),
            ("release_back_s", self.release_back_s),
            ("release_wait_s", self.release_wait_s),
            ("rest_speed", self.rest_speed),
            ("settle_s", self.settle_s),
            ("stick_tremor_s", self.stick_tremor_s),
        ];
        for (key, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return bad(key, format!("= {v}: must be positive"));
            }
        }
        let non_negative = [
            ("pause_s", self.pause_s),
            ("grasp_wait_s", self.grasp_wait_s),
            ("grasp_standoff", self.grasp_standoff),
            ("palm_overlap", self.palm_overlap),
            ("approach_distance", self.approach_distance),
            ("carry_clearance", self.carry_clearance),
            ("place_height", self.place_height),
            ("max_load_lift", self.max_load_lift),
            ("gentle_radius", self.gentle_radius),
            ("braking_radius", self.braking_radius),
            ("touch_margin", self.touch_margin),
            ("cruise_speed", self.cruise_speed),
            ("keep_moving_speed", self.keep_moving_speed),
            ("push_strength", self.push_strength),
            ("push_speed", self.push_speed),
            ("stuck_speed", self.stuck_speed),
            ("standing_speed", self.standing_speed),
            ("lowest_gamma", self.lowest_gamma),
            ("contact_speed", self.contact_speed),
            ("min_contact_speed", self.min_contact_speed),
            ("close_lead_step_s", self.close_lead_step_s),
            ("early_close_s", self.early_close_s),
            ("min_closing_speed", self.min_closing_speed),
            ("close_distance", self.close_distance),
            ("closed_width", self.closed_width),
            ("sag_rest_s", self.sag_rest_s),
            ("release_height", self.release_height),
            ("release_still_s", self.release_still_s),
            ("open_seen", self.open_seen),
            ("closing_seen", self.closing_seen),
            ("steer_radius", self.steer_radius),
            ("approach_steer_radius", self.approach_steer_radius),
            ("board_clearance", self.board_clearance),
            ("edge_margin", self.edge_margin),
            ("turn_settle_s", self.turn_settle_s),
            ("grasp_drift", self.grasp_drift),
            ("grasp_hold_s", self.grasp_hold_s),
            ("retreat", self.retreat),
            ("reaction_s", self.reaction_s),
            ("stick_noise", self.stick_noise),
            ("look_s", self.look_s),
            ("home_s", self.home_s),
            ("reset_settle_s", self.reset_settle_s),
        ];
        for (key, v) in non_negative {
            if !(v.is_finite() && v >= 0.0) {
                return bad(key, format!("= {v}: must be finite and not negative"));
            }
        }
        let fractions = [
            ("lift_fraction", self.lift_fraction),
            ("creep_fraction", self.creep_fraction),
            ("guide_variance", self.guide_variance),
            ("topple_margin", self.topple_margin),
            ("aim", self.aim),
            ("trial_aim", self.trial_aim),
            ("push_strength", self.push_strength),
            ("nudge_strength", self.nudge_strength),
            ("overshot_steer", self.overshot_steer),
            ("heading_min_cos", self.heading_min_cos),
            ("plateau_slack", self.plateau_slack),
            ("trial_slack", self.trial_slack),
            ("grasp_height_fraction", self.grasp_height_fraction),
            ("min_grasp_height_fraction", self.min_grasp_height_fraction),
            ("open_press_at", self.open_press_at),
        ];
        for (key, v) in fractions {
            if !(0.0..=1.0).contains(&v) {
                return bad(key, format!("= {v}: must be a fraction in [0, 1]"));
            }
        }
        if !(self.max_press_rate.is_finite() && self.max_press_rate >= 1.0) {
            return bad(
                "max_press_rate",
                format!("= {}: must be at least 1", self.max_press_rate),
            );
        }
        if !(self.min_close_lead_s <= self.close_lead_s
            && self.close_lead_s <= self.max_close_lead_s)
        {
            return bad(
                "close_lead_s",
                "must lie within [min_close_lead_s, max_close_lead_s]".into(),
            );
        }
        if self.braking_radius < self.gentle_radius {
            return bad(
                "braking_radius",
                format!(
                    "= {}: must be at least gentle_radius ({})",
                    self.braking_radius, self.gentle_radius
                ),
            );
        }
        for (key, n) in [
            ("close_presses", self.close_presses),
            ("trials", self.trials),
            ("trials_in_doubt", self.trials_in_doubt),
            ("plateau_rounds", self.plateau_rounds),
        ] {
            if n == 0 {
                return bad(key, "= 0: must be at least 1".into());
            }
        }
        if self.trials_in_doubt < self.trials {
            return bad(
                "trials_in_doubt",
                format!("= {}: must be at least trials", self.trials_in_doubt),
            );
        }
        Ok(())
    }
}

impl fluentpick_config::NodeConfig for Temperament {
    type Error = ConfigError;
    fn validate(&self, origin: &str) -> Result<(), ConfigError> {
        Temperament::validate(self, origin)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shipped_teacher_model_is_the_default() {
        let t = Temperament::from_toml_str(DEFAULT_TEACHER_MODEL_TOML, "teacher-model.toml");
        assert_eq!(t.unwrap(), Temperament::default());
        Temperament::default().validate("<default>").unwrap();
    }

    #[test]
    fn a_bad_teacher_model_is_refused_naming_the_key() {
        let why = Temperament::from_toml_str("demo_sped = 0.1", "me.toml").unwrap_err();
        let why = why.to_string();
        assert!(
            why.contains("me.toml") && why.contains("demo_sped"),
            "{why}"
        );
        let why = Temperament::from_toml_str("close_lead_s = 2.0", "me.toml")
            .unwrap_err()
            .to_string();
        assert!(
            why.contains("close_lead_s") && why.contains("max_close_lead_s"),
            "{why}"
        );
        let why = Temperament::from_toml_str("push_speed = -1.0", "me.toml")
            .unwrap_err()
            .to_string();
        assert!(why.contains("`push_speed`"), "{why}");
        let why = Temperament::from_toml_str("plateau_rounds = 0", "me.toml")
            .unwrap_err()
            .to_string();
        assert!(why.contains("`plateau_rounds`"), "{why}");
        let why = Temperament::from_toml_str("max_press_rate = 0.5", "me.toml")
            .unwrap_err()
            .to_string();
        assert!(why.contains("`max_press_rate`"), "{why}");
        let why = Temperament::from_toml_str("trials = 3\ntrials_in_doubt = 2", "me.toml")
            .unwrap_err()
            .to_string();
        assert!(why.contains("`trials_in_doubt`"), "{why}");
        // A partial file is the default person with those values changed.
        let t = Temperament::from_toml_str("demo_speed = 0.2", "me.toml").unwrap();
        assert_eq!(t.demo_speed, 0.2);
        assert_eq!(t.pause_s, Temperament::default().pause_s);
    }
}
