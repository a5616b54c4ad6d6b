//! The scripted teacher: a simulated person who sees what a person in the lab sees (the robot,
//! the object, the outcome, the clock) and acts only through what a person has: their hand on
//! the robot during the demonstration (SIM_HAND), the gamepad (TELEOP), and putting the object
//! back between rounds (SIM_RESET). It never touches a policy.
//!
//! Its strategy follows the paper's account of the teaching (Sec. V-A): demonstrate slowly and
//! stop at the object; then, round by round, speed the motion up with γ, keep it from stopping at
//! the object with small attractor pushes, and close the gripper earlier as the speed grows.

use fluentpick_msgs::fluentpick::{
    Episode, FrankaState, GripperState, MudsStatus, SimHand, SimReset, SimWorld, Teleop,
};
use glam::{DQuat, DVec3};

mod correct;
mod demonstrate;
mod execute;
mod judge;
mod round;
mod temperament;
mod tremor;
use demonstrate::{Wrist, demonstration_legs};
use round::{Plan, ThisRound};
pub use temperament::{DEFAULT_TEACHER_MODEL_TOML, Temperament};
use tremor::Tremor;

/// What the person knows of the scene before starting (they can see the table).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Scene {
    /// Centre of the object's base.
    pub object: DVec3,
    pub object_radius: f64,
    pub object_height: f64,
    /// The hand's fingers, from their tips up to the palm, m (the person knows the robot's
    /// hand).
    pub finger_length: f64,
    /// How wide the hand opens, m: what the person sees as open.
    pub open_width: f64,
    /// Centre of the goal region; the object's base must end inside it.
    pub goal: DVec3,
    pub goal_half_extent: DVec3,
    /// Where the end effector starts.
    pub start: DVec3,
}

impl Scene {
    /// The height of the goal region's floor: the shelf board's top.
    pub fn shelf_height(&self) -> f64 {
        self.goal.z - self.goal_half_extent.z
    }
}

/// What the person saw since the last step.
#[derive(Debug, Default)]
pub struct Sight<'a> {
    pub robot: Option<&'a FrankaState>,
    pub world: Option<&'a SimWorld>,
    pub gripper: Option<&'a GripperState>,
    pub status: Option<&'a MudsStatus>,
    pub episodes: &'a [Episode],
}

#[derive(Debug, Default, Clone, PartialEq)]
pub struct Acts {
    pub teleop: Option<Teleop>,
    pub hand: Option<SimHand>,
    pub reset: Option<SimReset>,
}

/// One judged round or execution, as the person would write it down.
#[derive(Debug, Clone, PartialEq)]
pub struct RoundRecord {
    pub round: i32,
    pub autonomous: bool,
    /// A teaching round the person left hands-off, to see what the policy does alone.
    pub trial: bool,
    pub exec_time_s: f64,
    pub feedback_s: f64,
    /// The person's own count of the time they corrected each aspect: the attractor (the
    /// stick), γ and the gripper, s (10 ms steps with that correction in the pad's message).
    pub feedback_by_aspect_s: [f64; 3],
    /// The person guided the robot back into the region the policy is certain in (after it
    /// stopped for uncertainty) during this round.
    pub guided: bool,
    pub outcome: Outcome,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    Success,
    Toppled,
    Dropped,
    /// The fingers closed without the object.
    Missed,
    /// The robot never got there (stopped, arrested, timed out).
    Stopped,
}

impl Outcome {
    pub fn name(self) -> &'static str {
        match self {
            Outcome::Success => "success",
            Outcome::Toppled => "toppled",
            Outcome::Dropped => "dropped",
            Outcome::Missed => "missed",
            Outcome::Stopped => "stopped",
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Stage {
    /// Hand on the robot where it stands (`at`), turning it to the grip before the first leg.
    Turn {
        since_us: i64,
        at: DVec3,
    },
    /// Hand on the robot, walking the waypoints; `leg` indexes them.
    Demonstrate {
        leg: usize,
        leg_start_us: i64,
        from: DVec3,
    },
    /// Waiting at the object for the fingers.
    WaitGrasp {
        since_us: i64,
    },
    /// Waiting at the goal for the fingers to open.
    WaitRelease {
        since_us: i64,
    },
    AwaitTraining,
    /// Bring the robot to the start, then put the object back (not before: a robot still
    /// coming to rest near the object would knock it over again).
    Prepare {
        since_us: i64,
        sent_home: bool,
        /// When the object was put back.
        reset_us: Option<i64>,
    },
    Execute {
        since_us: i64,
    },
    /// The robot stopped; watch the object settle before judging.
    Settle {
        since_us: i64,
        episode: (f64, f64),
    },
    Finished,
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Leg {
    to: DVec3,
    /// What to do on arrival.
    then: Arrival,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Arrival {
    Continue,
    Close,
    Open,
}

/// What the person makes of one step's sight: the end effector (position, velocity) and the
/// object (state, position).
#[derive(Debug, Clone, Copy)]
struct Seen {
    ee: Option<(DVec3, DVec3)>,
    object_state: Option<i8>,
    object_pos: Option<DVec3>,
}

pub struct Person {
    scene: Scene,
    temper: Temperament,
    stage: Stage,
    legs: Vec<Leg>,
    seq: i32,
    command: i8,
    /// Since when the current press is repeated (same sequence), so a lost message does not
    /// lose it; `None` right after the press.
    command_since_us: Option<i64>,
    /// Since when the hand's letting go is repeated: a lost release would leave the hand
    /// pulling on the robot for good.
    release_since_us: Option<i64>,
    resets: i32,
    demo_time_s: f64,
    plan: Plan,
    /// Teaching rounds allowed per demonstration before giving up on the targets ...
    max_rounds: usize,
    /// ... the teaching round the current attempt ends at, and the fresh starts left.
    round_limit: usize,
    restarts_left: u32,
    /// Adapting policies taught before (to another object, or one that moved), not teaching
    /// from a demonstration of its own.
    adapting: bool,
    /// Demonstrations given, and whether the next round is a new one.
    demonstrations: usize,
    demonstrate_next: bool,
    autonomous_runs: usize,
    /// `None` while teaching; then how many autonomous executions are left.
    autonomous_left: Option<usize>,
    records: Vec<RoundRecord>,
    last_gamma_press_us: i64,
    last_gripper_press_us: i64,
    round: i32,
    /// What the person has seen and done in the current round, replaced at each execute.
    this_round: ThisRound,
    /// The object is in the hand now.
    holding: bool,
    /// The next execution starts where the robot stands, without going to the taught start.
    stay_put: bool,
    /// Where the demonstration passed: a robot the status line shows uncertain is guided there
    /// by hand.
    guide_back: Option<GuideBack>,
    /// Simulated time (µs) after which no teaching round starts.
    budget_us: Option<i64>,
    /// Where the object last was in the hand.
    held_at: Option<DVec3>,
    /// The object has been pushed from where it stood (and not yet held, fallen or put back).
    sliding: bool,
    /// γ as the status line shows it, and whether γ presses change anything (not with the
    /// unbounded attractor alone).
    gamma_shown: f64,
    gamma_works: bool,
    release_seen_us: Option<i64>,
    open_pressed: bool,
    /// When the robot came to rest at the end of the current demonstration leg.
    leg_rest_since_us: Option<i64>,
    /// How much higher than their aim the person holds the hand to carry the object's weight.
    load_lift: f64,
    /// How the wrist turns the end effector while demonstrating, from the orientation it was
    /// seen in when the demonstration began.
    wrist: Option<Wrist>,
    last_step_us: Option<i64>,
    /// The hand's shake on the stick (`stick_noise`).
    tremor: Tremor,
}

impl std::fmt::Debug for Person {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Person")
            .field("stage", &self.stage)
            .field("rounds", &self.records.len())
            .finish_non_exhaustive()
    }
}

/// A time of the teacher model (s) in the flow's µs.
fn secs_us(s: f64) -> i64 {
    (s * 1e6) as i64
}

/// Keeps `since` as when a condition began to hold without a break: set at the first step it
/// `holds`, cleared at the first it does not.
fn holding_since(since: &mut Option<i64>, holds: bool, now_us: i64) {
    if holds {
        since.get_or_insert(now_us);
    } else {
        *since = None;
    }
}

/// How long the person waits to see the world reset before asking again, µs.
const RESET_REPEAT_US: i64 = 200_000;
/// How long a press, or letting go with the hand, is repeated, µs: as the pad teacher's
/// default hold.
const REPEAT_US: i64 = 200_000;
const HAND_STIFFNESS: f64 = 400.0;
/// The pad's message period, µs (the teacher's 100 Hz).
const TELEOP_PERIOD_US: i64 = 10_000;
const HAND_MAX_FORCE: f64 = 40.0;
/// The wrist's rotational spring (N·m/rad) and the most it twists with (N·m): a firm grip on
/// the flange turns the compliant arm within a fraction of a second.
const WRIST_STIFFNESS: f64 = 20.0;
const WRIST_MAX_TORQUE: f64 = 10.0;
/// Where a demonstration passed, relative to the object and to the goal: points of the
/// regions the object and goal policies are certain in.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GuideBack {
    /// Where it came down before moving in to the object, from the object.
    pub from_object: DVec3,
    /// Where it rose with the object on the way to the goal, from the goal.
    pub from_goal: DVec3,
}

impl GuideBack {
    /// The points of the demonstration this person would give in `scene`.
    pub fn of_demonstration(scene: &Scene, t: &Temperament) -> Self {
        let legs = demonstration_legs(scene, t);
        let after = |arrival: Arrival| {
            let i = legs.iter().position(|l| l.then == arrival).unwrap_or(0);
            legs[(i + 1).min(legs.len() - 1)].to
        };
        GuideBack {
            from_object: legs[0].to - scene.object,
            from_goal: after(Arrival::Close) - scene.goal,
        }
    }
}

impl Person {
    pub fn new(scene: Scene, temper: Temperament, max_rounds: usize, autonomous: usize) -> Self {
        let legs = demonstration_legs(&scene, &temper);
        let close_lead_s = temper.close_lead_s;
        let contact_speed = temper.contact_speed;
        let restarts = temper.restarts;
        Self {
            scene,
            temper,
            stage: Stage::Demonstrate {
                leg: 0,
                leg_start_us: 0,
                from: scene.start,
            },
            legs,
            seq: 0,
            command: Teleop::CMD_NONE,
            command_since_us: None,
            release_since_us: None,
            resets: 0,
            demo_time_s: 0.0,
            plan: Plan::first(close_lead_s, contact_speed),
            max_rounds,
            round_limit: max_rounds,
            restarts_left: restarts,
            adapting: false,
            demonstrations: 1,
            demonstrate_next: false,
            autonomous_runs: autonomous,
            autonomous_left: None,
            records: Vec::new(),
            last_gamma_press_us: i64::MIN / 2,
            last_gripper_press_us: i64::MIN / 2,
            round: 0,
            this_round: ThisRound::default(),
            holding: false,
            stay_put: false,
            guide_back: None,
            budget_us: None,
            held_at: None,
            sliding: false,
            gamma_shown: 1.0,
            gamma_works: true,
            release_seen_us: None,
            open_pressed: false,
            leg_rest_since_us: None,
            load_lift: 0.0,
            wrist: None,
            last_step_us: None,
            tremor: Tremor::new(0),
        }
    }

    /// A person who runs `autonomous` executions of policies taught before: no demonstration,
    /// no corrections. The robot goes to the taught start before each, except before the first
    /// when `stay_put` (it starts where it stands).
    pub fn executing_taught(
        scene: Scene,
        temper: Temperament,
        autonomous: usize,
        stay_put: bool,
    ) -> Self {
        let mut p = Person::new(scene, temper, 0, autonomous);
        p.demo_time_s = f64::NAN;
        p.stay_put = stay_put;
        p.start_round(0);
        p.begin_autonomous();
        p
    }

    /// A person who adapts policies taught before (from a demonstration of `demo_time_s`) to
    /// this scene: no demonstration, teaching rounds from the first execution on, then the
    /// `autonomous` executions.
    pub fn adapting_taught(
        scene: Scene,
        temper: Temperament,
        max_rounds: usize,
        autonomous: usize,
        demo_time_s: f64,
    ) -> Self {
        let mut p = Person::new(scene, temper, max_rounds, autonomous);
        p.demo_time_s = demo_time_s;
        // Adapting is the point: no fresh demonstration at the round limit.
        p.restarts_left = 0;
        p.adapting = true;
        p.start_round(0);
        p
    }

    /// Guides a robot the status line shows uncertain back to where the demonstration passed
    /// (the paper's E4: the teacher guided the arm back into the certain region).
    pub fn guiding_back_to(mut self, to: Option<GuideBack>) -> Self {
        self.guide_back = to;
        self
    }

    /// The draws of the hand's shake on the stick come from `seed` (the run's).
    pub fn shaking_from(mut self, seed: u64) -> Self {
        self.tremor = Tremor::new(seed);
        self
    }

    /// Teaching for at most `budget_s` of simulated time (from the start of the run).
    pub fn with_teaching_budget(mut self, budget_s: Option<f64>) -> Self {
        self.budget_us = budget_s.map(secs_us);
        self
    }

    pub fn finished(&self) -> bool {
        self.stage == Stage::Finished
    }

    pub fn demo_time_s(&self) -> f64 {
        self.demo_time_s
    }

    /// Demonstrations given: the first, and one for each fresh start.
    pub fn demonstrations(&self) -> usize {
        self.demonstrations
    }

    /// Starts over after the round limit: the next round is a new demonstration, with the
    /// round limit's rounds after it. What was learned of the object and the gripper stays.
    fn start_over(&mut self) {
        self.restarts_left -= 1;
        self.round_limit = self.teaching_rounds() + self.max_rounds;
        self.demonstrations += 1;
        self.demonstrate_next = true;
        self.plan = Plan::first(self.plan.close_lead_s, self.plan.contact_speed);
        tracing::info!(
            demonstration = self.demonstrations,
            "teacher: round limit reached; starting over with a new demonstration"
        );
    }

    pub fn records(&self) -> &[RoundRecord] {
        &self.records
    }

    pub fn teaching_rounds(&self) -> usize {
        self.records.iter().filter(|r| !r.autonomous).count()
    }

    fn press(&mut self, command: i8) {
        self.seq += 1;
        self.command = command;
        self.command_since_us = None;
    }

    fn teleop(&self, now_us: i64, deadman: bool) -> Teleop {
        Teleop {
            utime: now_us,
            connected: true,
            deadman,
            command: self.command,
            command_sequence: self.seq,
            ..Default::default()
        }
    }

    fn hand(&self, now_us: i64, target: Option<DVec3>) -> SimHand {
        SimHand {
            utime: now_us,
            active: target.is_some(),
            target_position: target.unwrap_or(DVec3::ZERO).to_array(),
            stiffness: HAND_STIFFNESS,
            max_force: HAND_MAX_FORCE,
            ..Default::default()
        }
    }

    /// The hand while demonstrating: it moves the end effector toward `target` and, once the
    /// wrist's turn is known, turns it toward `orientation` of that turn.
    fn demonstrating_hand(
        &self,
        now_us: i64,
        target: DVec3,
        orientation: Option<DQuat>,
    ) -> SimHand {
        let hand = self.hand(now_us, Some(target));
        match orientation {
            Some(q) => SimHand {
                target_orientation: fluentpick_attractor::frame::quat_to_wxyz(q),
                rotational_stiffness: WRIST_STIFFNESS,
                max_torque: WRIST_MAX_TORQUE,
                ..hand
            },
            None => hand,
        }
    }

    /// The fingers at rest and as wide as the hand opens: open.
    fn fingers_open(&self, g: &GripperState) -> bool {
        !g.busy && g.width > self.scene.open_width - self.temper.open_seen
    }

    /// One step of the person, at any rate (the demo calls it every 10 ms).
    pub fn step(&mut self, now_us: i64, sight: &Sight<'_>) -> Acts {
        let mut acts = Acts::default();
        let ee = sight.robot.map(|r| {
            (
                DVec3::from_array(r.position),
                DVec3::from_array(r.linear_velocity),
            )
        });
        let object_state = sight.world.and_then(|w| w.states.first().copied());
        let object_pos = sight
            .world
            .and_then(|w| w.positions.first())
            .map(|p| DVec3::from_array(*p));
        let was_holding = self.holding;
        self.holding = object_state == Some(SimWorld::STATE_GRASPED);
        if self.holding {
            self.held_at = object_pos;
        } else if was_holding && matches!(self.stage, Stage::Execute { .. } | Stage::Settle { .. })
        {
            // Where it was in the hand, not where it came to rest; a slow gripper lets go after
            // the motion has ended.
            self.this_round.released_at = self.held_at;
        }
        self.sliding = object_state == Some(SimWorld::STATE_PUSHED);
        if let Some(st) = sight.status {
            self.gamma_shown = st.gamma;
            // γ scales the motion only where the status says the attractor is γ-bounded.
            self.gamma_works = st.correction_style == MudsStatus::STYLE_GAMMA_BOUNDED;
        }
        let executing = matches!(self.stage, Stage::Execute { .. });
        let standing_at_it = matches!((ee, object_pos), (Some((p, v)), Some(o))
            if self.at_the_object(p, o) && v.length() < self.temper.standing_speed);
        // How low the hand came over the object, before the grasp.
        let over_it_at = match (ee, object_pos) {
            (Some((p, _)), Some(o)) if self.over_or_beside(p, o) => Some(p.z),
            _ => None,
        };
        let r = &mut self.this_round;
        if executing && standing_at_it && !r.grasped_seen {
            r.stood_at_object = true;
        }
        if let (true, false, Some(z)) = (executing, r.grasped_seen, over_it_at) {
            r.lowest_over_object = Some(r.lowest_over_object.map_or(z, |low| low.min(z)));
        }
        if executing && self.sliding && !r.grasped_seen {
            r.pushed_since_us.get_or_insert(now_us);
        }
        if self.holding {
            if executing {
                r.held_since_us.get_or_insert(now_us);
            }
            r.grasped_seen = true;
        }
        if object_state == Some(SimWorld::STATE_TOPPLED) {
            if !self.this_round.toppled_seen
                && !self.this_round.grasped_seen
                && matches!(self.stage, Stage::Execute { .. })
            {
                // Knocked over on the way in: this object wants a gentler approach.
                // The speed the hand met it at, along the table (as objects are pushed).
                if let Some((_, v)) = ee {
                    self.learn_topple_speed(v.truncate().length());
                }
            }
            self.this_round.toppled_seen = true;
        }
        if sight
            .gripper
            .is_some_and(|g| g.moving && g.width < self.scene.open_width - self.temper.closing_seen)
        {
            self.this_round.fingers_seen_closing = true;
        }
        // Where the object was when the fingers shut past its width without holding it:
        // still ahead of them (they closed early), or at or past them, or to their side.
        if executing
            && self.this_round.fingers_seen_closing
            && sight
                .gripper
                .is_some_and(|g| g.width < 2.0 * self.scene.object_radius)
            && !self.this_round.grasped_seen
            && self.this_round.object_ahead_at_closing.is_none()
            && let (Some((p, _)), Some(o)) = (ee, object_pos)
        {
            let (ahead, beside) = self.ahead_and_beside(p, o);
            self.this_round.object_ahead_at_closing = Some(ahead);
            self.this_round.object_beside_at_closing = Some(beside);
            self.this_round.closed_over_object = self.above_its_top(p, o) >= 0.0;
        }
        let seen = Seen {
            ee,
            object_state,
            object_pos,
        };
        let mut teleop = self.teleop(now_us, true);
        if let Stage::Demonstrate {
            leg: 0,
            leg_start_us: 0,
            from,
        } = self.stage
            && self.seq == 0
        {
            self.begin_demonstration(now_us, sight, ee.map_or(from, |e| e.0));
            teleop = self.teleop(now_us, true);
        }
        match self.stage {
            Stage::Turn { since_us, at } => {
                acts.hand = self.turn_the_hand(now_us, sight, since_us, at);
            }
            Stage::Demonstrate {
                leg,
                leg_start_us,
                from,
            } => acts.hand = self.walk_leg(now_us, seen, (leg, leg_start_us, from), &mut teleop),
            Stage::WaitGrasp { since_us } => {
                acts.hand = Some(self.wait_for_grasp(now_us, sight, since_us));
            }
            Stage::WaitRelease { since_us } => {
                acts.hand = Some(self.wait_for_release(now_us, sight, since_us, &mut teleop));
            }
            Stage::AwaitTraining => {
                if let Some(e) = sight
                    .episodes
                    .iter()
                    .find(|e| e.kind == Episode::KIND_DEMONSTRATION)
                {
                    self.demo_time_s = e.duration_s;
                    self.start_round(now_us);
                }
            }
            Stage::Prepare {
                since_us,
                sent_home,
                reset_us,
            } => {
                acts.reset = self.prepare(now_us, sight, seen, (since_us, sent_home, reset_us));
                teleop = self.teleop(now_us, true);
            }
            Stage::Execute { since_us } => {
                acts.hand = self.watch_execution(now_us, sight, seen, since_us, &mut teleop);
            }
            Stage::Settle { since_us, episode } => {
                let settled = object_state.is_some_and(|s| {
                    matches!(
                        s,
                        SimWorld::STATE_PLACED | SimWorld::STATE_DROPPED | SimWorld::STATE_TOPPLED
                    )
                });
                if settled || now_us - since_us > secs_us(self.temper.settle_s) {
                    self.judge(object_state, episode, sight.gripper);
                    if self.stage != Stage::Finished {
                        self.start_round(now_us);
                    }
                }
            }
            Stage::Finished => {}
        }
        self.hold_up_the_load(now_us, ee.map(|e| e.0), &mut acts);
        acts.teleop = Some(teleop);
        // Letting go is repeated for a while too (it is sent once, not streamed).
        match &acts.hand {
            Some(h) if !h.active => self.release_since_us = Some(now_us),
            Some(_) => self.release_since_us = None,
            None => {
                if self
                    .release_since_us
                    .is_some_and(|t| now_us - t < REPEAT_US)
                {
                    acts.hand = Some(self.hand(now_us, None));
                }
            }
        }
        // A press is repeated for a while; the sequence number says it was one press.
        let since = *self.command_since_us.get_or_insert(now_us);
        if now_us - since >= REPEAT_US {
            self.command = Teleop::CMD_NONE;
        }
        acts
    }

    fn teaching(&self) -> bool {
        self.autonomous_left.is_none()
    }
}

#[cfg(test)]
mod tests;
