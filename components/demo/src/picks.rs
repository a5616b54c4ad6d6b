//! Was the pick made at non-zero velocity? For every correction round and execution: the hand's
//! speed at the moment the fingers took hold of the object, and its slowest speed while they
//! were closing. Read only from what the robot and the hand report (FRANKA_STATE,
//! FRANKA_GRIPPER_STATE) and from the EPISODE records, so it reads any fluentpick log; on the
//! franka backend the fingers' start is seen in the polled width, one poll (20 ms) late at most.
//! Where the object is tracked (OBJECT_FRAME, a camera or the simulator), it also tells where
//! the object was from the fingers when they started closing: why a grasp closed on air.
//!
//! [`PickAnalyzer`] is the pure core, fed message by message in log order; [`picks_in_log`]
//! feeds it a log file.

use anyhow::Context;
use fluentpick_attractor::frame::quat_from_wxyz;
use fluentpick_lcm::Message;
use fluentpick_lcm::log::{LogReader, LogRecord};
use fluentpick_msgs::fluentpick::{Episode, FrankaState, GripperState, NamedPose};
use glam::{DQuat, DVec3};
use std::collections::VecDeque;
use std::path::Path;

/// Slower than this (m/s) the hand has stopped: the teacher's own test for a stalled robot.
pub const STILL_SPEED: f64 = 0.01;
/// The hand's state is reported at 50 Hz: a grasp may be stamped this much after the episode
/// that made it ended (an episode stopped by the grasp itself).
const GRASP_LATENESS_US: i64 = 50_000;
/// How much of the robot's speed history is kept: longer than any finger motion.
const HISTORY_US: i64 = 5_000_000;

/// When and how the fingers took hold, times from the episode's start.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Grasped {
    /// When the fingers started the motion that took hold, s.
    pub closing_start_s: f64,
    /// When the hand reported holding the object, s.
    pub grasp_s: f64,
    /// The end effector's speed then, m/s.
    pub speed_at_grasp: f64,
    /// Its slowest speed from the fingers' start to the grasp, m/s.
    pub min_speed_while_closing: f64,
    /// When the command that moved the fingers was sent, s (NaN when the hand does not say):
    /// from it to `closing_start_s` is the gripper's delay.
    pub close_command_s: f64,
}

impl Grasped {
    /// The hand never stopped while the fingers closed: the paper's non-zero-velocity pick.
    pub fn on_the_move(&self) -> bool {
        self.min_speed_while_closing >= STILL_SPEED
    }
}

/// Where the tracked object was when the fingers started closing: its centre from the
/// fingertips' centre, horizontally.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct ClosingAt {
    /// When the fingers started closing, s from the episode's start.
    pub closing_s: f64,
    /// Ahead along the hand's travel (negative: already past; for a hand at rest, along its
    /// x axis either way), m ...
    pub object_ahead_m: f64,
    /// ... and to the side of that, m.
    pub object_beside_m: f64,
}

/// One episode (EPISODE record) and its pick, if the hand took hold during it.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct EpisodePick {
    pub round: i32,
    /// `Episode::KIND_*`.
    pub kind: i8,
    /// `Episode::OUTCOME_*`.
    pub outcome: i8,
    pub duration_s: f64,
    #[serde(flatten)]
    pub grasp: Option<Grasped>,
    /// The first closing of the fingers in the episode, where the object was tracked.
    #[serde(flatten)]
    pub closing: Option<ClosingAt>,
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Grasp {
    utime: i64,
    closing_start: i64,
    /// When the hand's last command was sent (0: not said).
    command: i64,
    speed: f64,
    min_speed: f64,
}

/// Follows the robot's speed and the fingers, and assigns each grasp to the episode around it.
#[derive(Debug, Default)]
pub struct PickAnalyzer {
    /// (utime, speed) of the recent robot states, oldest first.
    speeds: VecDeque<(i64, f64)>,
    fingers_moving: bool,
    holding: bool,
    /// When the current finger motion started, as the moving flag rose (the fallback when a
    /// state carries no motion start).
    motion_rose: Option<i64>,
    /// Every grasp and every episode seen. They are matched by time when asked, not as they
    /// arrive: over udpm an EPISODE may be logged before a gripper state stamped inside it.
    grasps: Vec<Grasp>,
    episodes: Vec<Episode>,
    /// The end effector's last pose and velocity, and the tracked object's last position.
    hand: Option<(DVec3, DQuat, DVec3)>,
    object: Option<DVec3>,
    /// A finger motion that has just started; it counts as a closing once the width falls.
    motion: Option<FingerMotion>,
    /// (utime, ahead, beside) of every closing seen.
    closings: Vec<(i64, f64, f64)>,
}

/// A finger motion as it started: when, from what width, and where the object was from the
/// hand then (ahead, beside; m).
#[derive(Debug, Clone, Copy)]
struct FingerMotion {
    utime: i64,
    from_width: f64,
    object: Option<(f64, f64)>,
}

/// The width has fallen by this much (m) once a finger motion is a closing.
const CLOSING_WIDTH: f64 = 0.001;

impl PickAnalyzer {
    pub fn new() -> Self {
        Self::default()
    }

    pub fn robot(&mut self, state: &FrankaState) {
        let v = DVec3::from_array(state.linear_velocity);
        let speed = v.length();
        if !speed.is_finite() {
            return;
        }
        let p = DVec3::from_array(state.position);
        if let Some(q) = quat_from_wxyz(state.orientation).filter(|_| p.is_finite()) {
            self.hand = Some((p, q, v));
        }
        self.speeds.push_back((state.utime, speed));
        while self
            .speeds
            .front()
            .is_some_and(|&(t, _)| t < state.utime - HISTORY_US)
        {
            self.speeds.pop_front();
        }
    }

    /// A tracked object's pose (OBJECT_FRAME); an invalid one says nothing.
    pub fn object(&mut self, pose: &NamedPose) {
        let p = DVec3::from_array(pose.position);
        if pose.valid && p.is_finite() {
            self.object = Some(p);
        }
    }

    /// The object from the fingertips: ahead along the travel and to the side, m.
    fn object_from_hand(&self) -> Option<(f64, f64)> {
        let ((p, q, v), o) = (self.hand?, self.object?);
        let d = (o - p).with_z(0.0);
        let travel = v.with_z(0.0);
        let moving = travel.length() >= STILL_SPEED;
        let along = if moving {
            travel.normalize()
        } else {
            (q * DVec3::X).with_z(0.0).try_normalize()?
        };
        let ahead = d.dot(along);
        let beside = (d - along * ahead).length();
        Some((if moving { ahead } else { ahead.abs() }, beside))
    }

    pub fn gripper(&mut self, state: &GripperState) {
        if state.moving && !self.fingers_moving {
            self.motion_rose = Some(state.utime);
            self.motion = Some(FingerMotion {
                utime: state.utime,
                from_width: state.width,
                object: self.object_from_hand(),
            });
        }
        if let Some(m) = self.motion {
            if state.width < m.from_width - CLOSING_WIDTH {
                if let Some((ahead, beside)) = m.object {
                    self.closings.push((m.utime, ahead, beside));
                }
                self.motion = None;
            } else if !state.moving {
                self.motion = None;
            }
        }
        if state.is_grasped && !self.holding {
            if let Some(&(_, speed)) = self.speeds.back() {
                // The hand says when the fingers of this command started; older logs may not.
                let start = if (1..=state.utime).contains(&state.motion_start_utime) {
                    state.motion_start_utime
                } else {
                    self.motion_rose.unwrap_or(state.utime)
                };
                let min_speed = self
                    .speeds
                    .iter()
                    .filter(|&&(t, _)| (start..=state.utime).contains(&t))
                    .map(|&(_, s)| s)
                    .fold(speed, f64::min);
                self.grasps.push(Grasp {
                    utime: state.utime,
                    closing_start: start,
                    command: state.last_command_utime,
                    speed,
                    min_speed,
                });
            }
        }
        self.fingers_moving = state.moving;
        self.holding = state.is_grasped;
    }

    pub fn episode(&mut self, e: &Episode) {
        self.episodes.push(e.clone());
    }

    /// Every episode so far, in the order they ended, each with the first grasp stamped inside
    /// it (up to 50 ms after its end: the hand's state comes at 50 Hz).
    pub fn episodes(&self) -> Vec<EpisodePick> {
        self.episodes
            .iter()
            .map(|e| {
                let inside = |g: &&Grasp| {
                    (e.start_utime..=e.end_utime + GRASP_LATENESS_US).contains(&g.utime)
                };
                let grasp = self.grasps.iter().find(inside).map(|g| Grasped {
                    closing_start_s: (g.closing_start - e.start_utime) as f64 * 1e-6,
                    grasp_s: (g.utime - e.start_utime) as f64 * 1e-6,
                    speed_at_grasp: g.speed,
                    min_speed_while_closing: g.min_speed,
                    close_command_s: if g.command > 0 {
                        (g.command - e.start_utime) as f64 * 1e-6
                    } else {
                        f64::NAN
                    },
                });
                let closing = self
                    .closings
                    .iter()
                    .find(|(t, ..)| (e.start_utime..=e.end_utime).contains(t))
                    .map(|&(t, ahead, beside)| ClosingAt {
                        closing_s: (t - e.start_utime) as f64 * 1e-6,
                        object_ahead_m: ahead,
                        object_beside_m: beside,
                    });
                EpisodePick {
                    round: e.round,
                    kind: e.kind,
                    outcome: e.outcome,
                    duration_s: e.duration_s,
                    grasp,
                    closing,
                }
            })
            .collect()
    }

    /// The hands-off executions after the last corrected round of the last teaching in the log
    /// (the trial that ended the teaching is one of them), summed up.
    pub fn executions(&self) -> PickSummary {
        let episodes = self.episodes();
        let after = episodes
            .iter()
            .rposition(|e| {
                e.kind == Episode::KIND_CORRECTION_ROUND || e.kind == Episode::KIND_DEMONSTRATION
            })
            .map_or(0, |i| i + 1);
        Self::sum(
            episodes[after..]
                .iter()
                .filter(|e| e.kind == Episode::KIND_EXECUTION),
        )
    }

    /// The last `n` executions in the log, summed up: a run's autonomous ones, which end it
    /// (the episodes' round numbers start again at a new demonstration).
    pub fn last_executions(&self, n: usize) -> PickSummary {
        let episodes = self.episodes();
        let executions: Vec<&EpisodePick> = episodes
            .iter()
            .filter(|e| e.kind == Episode::KIND_EXECUTION)
            .collect();
        Self::sum(
            executions[executions.len().saturating_sub(n)..]
                .iter()
                .copied(),
        )
    }

    /// The episodes `include` selects, summed up.
    #[cfg(test)]
    fn summary(&self, include: impl Fn(&EpisodePick) -> bool) -> PickSummary {
        Self::sum(self.episodes().iter().filter(|e| include(e)))
    }

    fn sum<'a>(episodes: impl Iterator<Item = &'a EpisodePick>) -> PickSummary {
        let mut s = PickSummary {
            executions: 0,
            grasped: 0,
            on_the_move: 0,
            mean_speed_at_grasp: f64::NAN,
            timing: PickTiming::UNKNOWN,
            missed: MissedClosings::NONE,
        };
        // Sums of speed, grasp time, time after it; and of the close command and the delay
        // over the grasps whose hand said when its command was sent.
        let (mut speed, mut grasp, mut after) = (0.0, 0.0, 0.0);
        let (mut command, mut delay, mut commanded) = (0.0, 0.0, 0usize);
        for e in episodes {
            s.executions += 1;
            if let (None, Some(c)) = (e.grasp, e.closing) {
                s.missed.add(c);
            }
            if let Some(g) = e.grasp {
                s.missed.earliest_held_start_s = if s.grasped == 0 {
                    g.closing_start_s
                } else {
                    s.missed.earliest_held_start_s.min(g.closing_start_s)
                };
                s.grasped += 1;
                s.on_the_move += usize::from(g.on_the_move());
                speed += g.speed_at_grasp;
                grasp += g.grasp_s;
                after += e.duration_s - g.grasp_s;
                if g.close_command_s.is_finite() {
                    commanded += 1;
                    command += g.close_command_s;
                    delay += g.closing_start_s - g.close_command_s;
                }
            }
        }
        if s.grasped > 0 {
            let n = s.grasped as f64;
            s.mean_speed_at_grasp = speed / n;
            s.timing.grasp_s = grasp / n;
            s.timing.after_grasp_s = after / n;
        }
        if commanded > 0 {
            s.timing.close_command_s = command / commanded as f64;
            s.timing.delay_s = delay / commanded as f64;
        }
        s
    }
}

#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct PickSummary {
    pub executions: usize,
    /// Executions in which the hand took hold of the object.
    pub grasped: usize,
    /// ... and never stopped while the fingers closed.
    pub on_the_move: usize,
    /// NaN when nothing was grasped (and the times too).
    pub mean_speed_at_grasp: f64,
    #[serde(flatten)]
    pub timing: PickTiming,
    pub missed: MissedClosings,
}

/// The episodes whose fingers closed without taking hold, where the object was tracked: how
/// many, and where the object was from the fingers as they started closing, m (NaN when none).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct MissedClosings {
    pub count: usize,
    pub ahead_min_m: f64,
    pub ahead_max_m: f64,
    pub beside_max_m: f64,
    /// The latest they started closing, s from the episode's start, and the earliest the
    /// fingers started in an episode whose grasp held (NaN when none held). Misses that all
    /// started sooner than any grasp that held, with the object ahead, are the gripper's delay
    /// drawn shorter than the hand takes to reach the object (the policy closes as the motion
    /// starts).
    pub latest_start_s: f64,
    pub earliest_held_start_s: f64,
}

impl MissedClosings {
    pub const NONE: MissedClosings = MissedClosings {
        count: 0,
        ahead_min_m: f64::NAN,
        ahead_max_m: f64::NAN,
        beside_max_m: f64::NAN,
        latest_start_s: f64::NAN,
        earliest_held_start_s: f64::NAN,
    };

    fn add(&mut self, c: ClosingAt) {
        let first = self.count == 0;
        let pick =
            |old: f64, new: f64, f: fn(f64, f64) -> f64| if first { new } else { f(old, new) };
        self.ahead_min_m = pick(self.ahead_min_m, c.object_ahead_m, f64::min);
        self.ahead_max_m = pick(self.ahead_max_m, c.object_ahead_m, f64::max);
        self.beside_max_m = pick(self.beside_max_m, c.object_beside_m, f64::max);
        self.latest_start_s = pick(self.latest_start_s, c.closing_s, f64::max);
        self.count += 1;
    }

    /// Every miss started closing sooner than any closing that held (false when nothing
    /// held, or nothing missed).
    pub fn all_sooner_than_held(&self) -> bool {
        self.count > 0 && self.latest_start_s < self.earliest_held_start_s
    }

    /// In words, for a report: where the object was as the fingers started on air.
    pub fn text(&self) -> Option<String> {
        (self.count > 0).then(|| {
            let cm = |m: f64| m * 100.0;
            let ahead = if (self.ahead_max_m - self.ahead_min_m).abs() < 0.0005 {
                format!("{:.1} cm", cm(self.ahead_min_m))
            } else {
                format!("{:.1}–{:.1} cm", cm(self.ahead_min_m), cm(self.ahead_max_m))
            };
            let sooner = if self.all_sooner_than_held() {
                format!(
                    ", by {:.2} s into the motion: sooner than any closing that held ({:.2} s)",
                    self.latest_start_s, self.earliest_held_start_s
                )
            } else {
                String::new()
            };
            format!(
                "the fingers started closing on air with the object {ahead} ahead of them and up to {:.1} cm to the side{sooner}",
                cm(self.beside_max_m)
            )
        })
    }
}

/// Where the time of the executions that grasped went: means, s from each one's start.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct PickTiming {
    /// When the close command went out, and the gripper's delay after it (NaN when no hand
    /// said when its command was sent).
    pub close_command_s: f64,
    pub delay_s: f64,
    /// When the fingers held, and how long the execution took after that.
    pub grasp_s: f64,
    pub after_grasp_s: f64,
}

impl PickTiming {
    pub const UNKNOWN: PickTiming = PickTiming {
        close_command_s: f64::NAN,
        delay_s: f64::NAN,
        grasp_s: f64::NAN,
        after_grasp_s: f64::NAN,
    };
}

impl PickSummary {
    /// The mean speed at grasp in words, for the terminal.
    pub fn mean_speed_text(&self) -> String {
        if self.grasped > 0 {
            format!("mean speed at grasp {:.3} m/s", self.mean_speed_at_grasp)
        } else {
            "nothing grasped".to_string()
        }
    }
}

/// Channel names the analysis reads.
#[derive(Debug, Clone, Copy)]
pub struct PickChannels<'a> {
    pub robot: &'a str,
    pub gripper: &'a str,
    pub episode: &'a str,
    pub object: &'a str,
}

impl Default for PickChannels<'_> {
    fn default() -> Self {
        use fluentpick_msgs::channels as ch;
        Self {
            robot: ch::FRANKA_STATE.name,
            gripper: ch::FRANKA_GRIPPER_STATE.name,
            episode: ch::EPISODE.name,
            object: ch::OBJECT_FRAME.name,
        }
    }
}

/// The analysis of a log and what it could not read.
#[derive(Debug)]
pub struct LogPicks {
    pub analysis: PickAnalyzer,
    /// Messages on the analysed channels that did not decode (logged and skipped).
    pub undecodable: u64,
    /// Damaged stretches the reader skipped, and their bytes: episodes in them are missing.
    pub damaged_stretches: usize,
    pub damaged_bytes: u64,
}

impl LogPicks {
    /// Whether every byte of the log was read and every message decoded.
    pub fn whole(&self) -> bool {
        self.undecodable == 0 && self.damaged_stretches == 0
    }

    /// What was lost, for a warning: `None` when the log was whole.
    pub fn loss_text(&self) -> Option<String> {
        (!self.whole()).then(|| {
            format!(
                "the log is damaged ({} stretches, {} bytes skipped; {} messages did not \
                 decode): episodes in those parts are missing from the analysis",
                self.damaged_stretches, self.damaged_bytes, self.undecodable
            )
        })
    }
}

/// Runs the analysis over a log file. Damaged stretches are skipped by the reader and counted;
/// a message that does not decode is logged, skipped and counted.
pub fn picks_in_log(path: &Path, channels: PickChannels<'_>) -> anyhow::Result<LogPicks> {
    let mut reader =
        LogReader::open(path).with_context(|| format!("opening {}", path.display()))?;
    let mut analyzer = PickAnalyzer::new();
    let mut undecodable = 0u64;
    while let Some(rec) = reader
        .next_record()
        .with_context(|| format!("reading {}", path.display()))?
    {
        let LogRecord::Event(e) = rec else { continue };
        let ok = if e.channel == channels.robot {
            FrankaState::decode(&e.data).map(|m| analyzer.robot(&m))
        } else if e.channel == channels.gripper {
            GripperState::decode(&e.data).map(|m| analyzer.gripper(&m))
        } else if e.channel == channels.episode {
            Episode::decode(&e.data).map(|m| analyzer.episode(&m))
        } else if e.channel == channels.object {
            NamedPose::decode(&e.data).map(|m| analyzer.object(&m))
        } else {
            Ok(())
        };
        if let Err(err) = ok {
            undecodable += 1;
            tracing::warn!(log = %path.display(), event = e.event_number, channel = %e.channel, "skipping a message that does not decode: {err}");
        }
    }
    Ok(LogPicks {
        analysis: analyzer,
        undecodable,
        damaged_stretches: reader.damage().len(),
        damaged_bytes: reader.damage().iter().map(|d| d.skipped).sum(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn robot(utime: i64, speed: f64) -> FrankaState {
        FrankaState {
            utime,
            linear_velocity: [speed * 0.6, speed * 0.8, 0.0],
            ..Default::default()
        }
    }

    fn hand(utime: i64, moving: bool, is_grasped: bool, motion_start_utime: i64) -> GripperState {
        GripperState {
            utime,
            moving,
            is_grasped,
            motion_start_utime,
            ..Default::default()
        }
    }

    fn episode(round: i32, kind: i8, start_utime: i64, end_utime: i64) -> Episode {
        Episode {
            round,
            kind,
            outcome: Episode::OUTCOME_SUCCESS,
            start_utime,
            end_utime,
            ..Default::default()
        }
    }

    /// The hand moves at `speeds[i]` in 10 ms steps from t = 0; the fingers move from
    /// `close_ms` and hold from `hold_ms` (the hand reports that motion's start); one execution
    /// spans the whole.
    fn run(speeds: &[f64], close_ms: i64, hold_ms: i64) -> PickAnalyzer {
        let mut a = PickAnalyzer::new();
        for (i, &s) in speeds.iter().enumerate() {
            let t = i as i64 * 10_000;
            a.robot(&robot(t, s));
            let moving = t >= close_ms * 1000 && t < hold_ms * 1000;
            let start = if t >= close_ms * 1000 {
                close_ms * 1000
            } else {
                0
            };
            a.gripper(&hand(t, moving, t >= hold_ms * 1000, start));
        }
        a.episode(&episode(
            7,
            Episode::KIND_EXECUTION,
            0,
            speeds.len() as i64 * 10_000,
        ));
        a
    }

    fn grasp(a: &PickAnalyzer, i: usize) -> Grasped {
        a.episodes()[i].grasp.expect("a grasp")
    }

    #[test]
    fn misses_that_started_sooner_than_any_grasp_that_held_say_so() {
        let episode = |grasp_start: Option<f64>, miss_start: Option<f64>| EpisodePick {
            round: 1,
            kind: Episode::KIND_EXECUTION,
            outcome: 0,
            duration_s: 3.0,
            grasp: grasp_start.map(|t| Grasped {
                closing_start_s: t,
                grasp_s: t + 0.1,
                speed_at_grasp: 0.05,
                min_speed_while_closing: 0.04,
                close_command_s: 0.0,
            }),
            closing: miss_start.map(|t| ClosingAt {
                closing_s: t,
                object_ahead_m: 0.064,
                object_beside_m: 0.007,
            }),
        };
        let text =
            |episodes: &[EpisodePick]| PickAnalyzer::sum(episodes.iter()).missed.text().unwrap();
        // Fingers that held started at 0.74 s and later; the miss started at 0.58 s.
        let sooner = text(&[
            episode(Some(0.9), None),
            episode(None, Some(0.58)),
            episode(Some(0.74), None),
        ]);
        assert!(
            sooner
                .contains("by 0.58 s into the motion: sooner than any closing that held (0.74 s)"),
            "{sooner}"
        );
        // A miss later than a grasp that held is not the delay's doing: nothing more is said.
        let later = text(&[episode(Some(0.5), None), episode(None, Some(0.58))]);
        assert!(!later.contains("sooner"), "{later}");
        // Nothing held: no comparison.
        assert!(!text(&[episode(None, Some(0.58))]).contains("sooner"));
    }

    #[test]
    fn a_closing_on_air_says_where_the_object_was_from_the_fingers() {
        // The hand at the origin moving along +x at 5 cm/s, the object 7 cm ahead and 1 cm to
        // the side; the fingers open and start closing at 0.1 s, never holding.
        let mut a = PickAnalyzer::new();
        a.object(&NamedPose {
            valid: true,
            position: [0.07, 0.01, 0.0],
            ..Default::default()
        });
        let state = |t: i64| FrankaState {
            utime: t,
            position: [0.0, 0.0, 0.1],
            orientation: [0.0, 1.0, 0.0, 0.0],
            linear_velocity: [0.05, 0.0, 0.0],
            ..Default::default()
        };
        let fingers = |t: i64, moving: bool, width: f64| GripperState {
            utime: t,
            moving,
            width,
            ..Default::default()
        };
        for (t, moving, width) in [
            (0, false, 0.08),
            (100_000, true, 0.08),
            (120_000, true, 0.075),
            (300_000, false, 0.0),
            // Opening again: not a closing.
            (400_000, true, 0.0),
            (420_000, true, 0.01),
            (600_000, false, 0.08),
        ] {
            a.robot(&state(t));
            a.gripper(&fingers(t, moving, width));
        }
        a.episode(&Episode {
            kind: Episode::KIND_EXECUTION,
            start_utime: 0,
            end_utime: 700_000,
            ..Default::default()
        });
        let e = &a.episodes()[0];
        assert!(e.grasp.is_none());
        let c = e.closing.expect("the closing is seen");
        assert!((c.closing_s - 0.1).abs() < 1e-9);
        assert!((c.object_ahead_m - 0.07).abs() < 1e-9, "{c:?}");
        assert!((c.object_beside_m - 0.01).abs() < 1e-9, "{c:?}");
        let missed = a.executions().missed;
        assert_eq!(missed.count, 1);
        let text = missed.text().unwrap();
        assert!(
            text.contains("7.0 cm ahead") && text.contains("1.0 cm to the side"),
            "{text}"
        );
        // Without a tracked object, nothing is said.
        let mut b = PickAnalyzer::new();
        b.robot(&state(0));
        b.gripper(&fingers(100_000, true, 0.08));
        b.gripper(&fingers(120_000, true, 0.07));
        assert!(b.closings.is_empty());
        assert_eq!(MissedClosings::NONE.text(), None);
    }

    #[test]
    fn a_hand_that_keeps_pushing_picks_on_the_move() {
        let mut speeds = vec![0.2; 100];
        speeds[60..].fill(0.3);
        let a = run(&speeds, 400, 600);
        assert_eq!(a.episodes()[0].round, 7);
        let g = grasp(&a, 0);
        assert!((g.closing_start_s - 0.4).abs() < 1e-9);
        assert!((g.grasp_s - 0.6).abs() < 1e-9);
        assert!((g.speed_at_grasp - 0.3).abs() < 1e-12);
        assert!((g.min_speed_while_closing - 0.2).abs() < 1e-12);
        assert!(g.on_the_move());
        let s = a.executions();
        assert_eq!((s.executions, s.grasped, s.on_the_move), (1, 1, 1));
        assert_eq!(s.mean_speed_text(), "mean speed at grasp 0.300 m/s");
    }

    #[test]
    fn the_close_command_the_delay_and_the_time_after_the_grasp_are_summed_up() {
        // Two executions of 1 s: close sent at 0.1 s, fingers from 0.4 s (a 0.3 s delay), held
        // at 0.6 s; then one whose hand does not say when its command went.
        let mut a = PickAnalyzer::new();
        for (k, command) in [100_000, 0].into_iter().enumerate() {
            let t0 = k as i64 * 1_000_000;
            for i in 0..100i64 {
                let t = t0 + i * 10_000;
                a.robot(&robot(t, 0.2));
                let mut h = hand(t, (40..60).contains(&i), i >= 60, t0 + 400_000);
                h.last_command_utime = if command > 0 { t0 + command } else { 0 };
                a.gripper(&h);
            }
            a.gripper(&hand(t0 + 999_000, false, false, 0));
            let mut e = episode(k as i32, Episode::KIND_EXECUTION, t0, t0 + 1_000_000);
            e.duration_s = 1.0;
            a.episode(&e);
        }
        let g = grasp(&a, 0);
        assert!((g.close_command_s - 0.1).abs() < 1e-9, "{g:?}");
        assert!(grasp(&a, 1).close_command_s.is_nan());
        let s = a.summary(|_| true);
        assert_eq!(s.grasped, 2);
        assert!((s.timing.close_command_s - 0.1).abs() < 1e-9, "{s:?}");
        assert!((s.timing.delay_s - 0.3).abs() < 1e-9, "{s:?}");
        assert!((s.timing.grasp_s - 0.6).abs() < 1e-9, "{s:?}");
        assert!((s.timing.after_grasp_s - 0.4).abs() < 1e-9, "{s:?}");
    }

    #[test]
    fn a_hand_that_rests_while_the_fingers_close_is_not_on_the_move() {
        // It stops for 50 ms in the middle of the closing, then sets off again before the grasp.
        let mut speeds = vec![0.2; 100];
        speeds[45..50].fill(0.0);
        let a = run(&speeds, 400, 600);
        let g = grasp(&a, 0);
        assert_eq!(g.min_speed_while_closing, 0.0);
        assert!((g.speed_at_grasp - 0.2).abs() < 1e-12);
        assert!(!g.on_the_move());
        assert_eq!(a.executions().on_the_move, 0);
        // A stop before the fingers start does not count against the pick.
        let mut speeds = vec![0.2; 100];
        speeds[20..30].fill(0.0);
        assert!(grasp(&run(&speeds, 400, 600), 0).on_the_move());
    }

    #[test]
    fn the_window_starts_when_the_fingers_of_the_grasp_started() {
        // The hand reports the moving flag from the command (franka backend: `busy`), but the
        // fingers' start from the width: the stop before they started does not count.
        let mut a = PickAnalyzer::new();
        for i in 0..100i64 {
            let t = i * 10_000;
            a.robot(&robot(t, if (30..35).contains(&i) { 0.0 } else { 0.1 }));
            let start = if i >= 50 { 500_000 } else { 0 };
            a.gripper(&hand(t, (20..60).contains(&i), i >= 60, start));
        }
        a.episode(&episode(1, Episode::KIND_EXECUTION, 0, 1_000_000));
        let g = grasp(&a, 0);
        assert!((g.closing_start_s - 0.5).abs() < 1e-9, "{g:?}");
        assert!(g.on_the_move());
        // Without a reported start, the window opens as the moving flag rose, at 0.2 s.
        let mut a = PickAnalyzer::new();
        for i in 0..100i64 {
            let t = i * 10_000;
            a.robot(&robot(t, if (30..35).contains(&i) { 0.0 } else { 0.1 }));
            a.gripper(&hand(t, (20..60).contains(&i), i >= 60, 0));
        }
        a.episode(&episode(1, Episode::KIND_EXECUTION, 0, 1_000_000));
        let g = grasp(&a, 0);
        assert!((g.closing_start_s - 0.2).abs() < 1e-9, "{g:?}");
        assert!(!g.on_the_move());
    }

    #[test]
    fn an_episode_without_a_grasp_is_reported_as_such() {
        let a = run(&[0.1; 50], 200, 10_000);
        assert_eq!(a.episodes()[0].round, 7);
        assert!(a.episodes()[0].grasp.is_none());
        let s = a.executions();
        assert_eq!((s.executions, s.grasped), (1, 0));
        assert!(s.mean_speed_at_grasp.is_nan());
        assert_eq!(s.mean_speed_text(), "nothing grasped");
    }

    #[test]
    fn a_grasp_stamped_just_after_its_episode_ended_still_belongs_to_it() {
        let mut a = PickAnalyzer::new();
        a.robot(&robot(0, 0.1));
        a.gripper(&hand(0, true, false, 0));
        a.gripper(&hand(1_020_000, false, true, 100));
        a.episode(&episode(1, Episode::KIND_EXECUTION, 0, 1_000_000));
        a.gripper(&hand(1_500_000, false, false, 0));
        a.gripper(&hand(3_000_000, false, true, 2_900_000));
        a.episode(&episode(2, Episode::KIND_EXECUTION, 2_000_000, 2_800_000));
        assert!(a.episodes()[0].grasp.is_some());
        // 200 ms after the end, it is not the episode's.
        assert!(a.episodes()[1].grasp.is_none());
    }

    #[test]
    fn an_episode_logged_before_its_grasp_still_gets_it() {
        let mut a = PickAnalyzer::new();
        a.robot(&robot(0, 0.1));
        a.gripper(&hand(0, true, false, 0));
        // Over udpm the EPISODE of another process may arrive before the hand's last state.
        a.episode(&episode(1, Episode::KIND_EXECUTION, 0, 1_000_000));
        a.gripper(&hand(990_000, false, true, 10));
        assert!((grasp(&a, 0).grasp_s - 0.99).abs() < 1e-9);
    }

    #[test]
    fn grasps_belong_to_the_episode_they_happen_in() {
        let mut a = PickAnalyzer::new();
        // The demonstration grasps (0-1 s) and opens; an execution grasps again (2-3 s).
        for (t, moving, held, start) in [
            (100_000, true, false, 100_000),
            (300_000, false, true, 100_000),
            (1_500_000, true, false, 1_500_000),
            (1_600_000, false, false, 1_500_000),
            (2_200_000, true, false, 2_200_000),
            (2_400_000, false, true, 2_200_000),
        ] {
            a.robot(&robot(t, 0.05));
            a.gripper(&hand(t, moving, held, start));
        }
        a.episode(&episode(0, Episode::KIND_DEMONSTRATION, 0, 1_000_000));
        a.episode(&episode(1, Episode::KIND_EXECUTION, 2_000_000, 3_000_000));
        let kinds: Vec<i8> = a.episodes().iter().map(|e| e.kind).collect();
        assert_eq!(
            kinds,
            [Episode::KIND_DEMONSTRATION, Episode::KIND_EXECUTION]
        );
        assert!((grasp(&a, 0).grasp_s - 0.3).abs() < 1e-9);
        // The execution's closing started with its own motion at 2.2 s, not the opening.
        assert!((grasp(&a, 1).closing_start_s - 0.2).abs() < 1e-9);
        assert_eq!(a.executions().executions, 1);
    }

    #[test]
    fn executions_are_those_after_the_last_corrected_round_of_the_last_teaching() {
        let mut a = PickAnalyzer::new();
        // A teaching, then a second one whose rounds are numbered from 1 again.
        let plan = [
            (0, Episode::KIND_DEMONSTRATION),
            (1, Episode::KIND_CORRECTION_ROUND),
            (2, Episode::KIND_EXECUTION),
            (3, Episode::KIND_CORRECTION_ROUND),
            (4, Episode::KIND_EXECUTION),
            (5, Episode::KIND_EXECUTION),
            (0, Episode::KIND_DEMONSTRATION),
            (1, Episode::KIND_CORRECTION_ROUND),
            (2, Episode::KIND_EXECUTION),
            (3, Episode::KIND_EXECUTION),
            (4, Episode::KIND_EXECUTION),
        ];
        for (i, &(round, kind)) in plan.iter().enumerate() {
            let t = i as i64 * 1_000_000;
            a.robot(&robot(t, 0.1));
            a.gripper(&hand(t + 100_000, true, false, t + 100_000));
            a.gripper(&hand(t + 200_000, false, true, t + 100_000));
            a.gripper(&hand(t + 500_000, false, false, t + 100_000));
            a.episode(&episode(round, kind, t, t + 900_000));
        }
        assert_eq!(a.episodes().len(), plan.len());
        assert_eq!(a.executions().executions, 3);
        // A run's own autonomous executions are its last ones, whatever their numbers; never
        // more than the log has.
        assert_eq!(a.last_executions(2).executions, 2);
        assert_eq!(a.last_executions(9).executions, 6);
        assert_eq!(a.last_executions(0).executions, 0);
        let firsts = a.summary(|e| e.kind == Episode::KIND_DEMONSTRATION);
        assert_eq!((firsts.executions, firsts.grasped), (2, 2));
    }

    #[test]
    fn a_non_finite_velocity_is_ignored() {
        let mut a = PickAnalyzer::new();
        a.robot(&robot(0, 0.1));
        a.robot(&FrankaState {
            utime: 5_000,
            linear_velocity: [f64::NAN, 0.0, 0.0],
            ..Default::default()
        });
        a.gripper(&hand(0, true, false, 0));
        a.gripper(&hand(10_000, false, true, 1));
        a.episode(&episode(1, Episode::KIND_EXECUTION, 0, 20_000));
        assert!((grasp(&a, 0).speed_at_grasp - 0.1).abs() < 1e-12);
    }

    /// A log of one execution in which the hand closes on the move at 0.1 m/s, with one
    /// FRANKA_STATE that does not decode.
    fn write_sample_log(path: &Path) {
        use fluentpick_lcm::log::LogWriter;
        let mut w = LogWriter::create(path).unwrap();
        for i in 0..50i64 {
            let t = i * 10_000;
            w.write(t, "FRANKA_STATE", &robot(t, 0.1).encode().unwrap())
                .unwrap();
            let start = if i >= 10 { 100_000 } else { 0 };
            let g = hand(t, (10..20).contains(&i), i >= 20, start);
            w.write(t, "FRANKA_GRIPPER_STATE", &g.encode().unwrap())
                .unwrap();
        }
        w.write(500_000, "FRANKA_STATE", b"not a state").unwrap();
        let e = episode(3, Episode::KIND_EXECUTION, 0, 490_000);
        w.write(500_000, "EPISODE", &e.encode().unwrap()).unwrap();
        w.sync().unwrap();
    }

    #[test]
    fn a_log_is_read_and_what_does_not_decode_is_counted() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("picks.lcmlog");
        write_sample_log(&path);
        let picks = picks_in_log(&path, PickChannels::default()).unwrap();
        let a = &picks.analysis;
        assert_eq!(picks.undecodable, 1);
        assert_eq!(picks.damaged_stretches, 0);
        assert!(
            picks
                .loss_text()
                .unwrap()
                .contains("1 messages did not decode")
        );
        assert_eq!(a.episodes()[0].round, 3);
        let g = grasp(a, 0);
        assert!((g.closing_start_s - 0.1).abs() < 1e-9 && (g.grasp_s - 0.2).abs() < 1e-9);
        assert!(g.on_the_move());
        assert!(picks_in_log(&dir.path().join("missing"), PickChannels::default()).is_err());
    }

    #[test]
    fn a_damaged_log_says_what_it_lost() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("picks.lcmlog");
        write_sample_log(&path);
        // An event header in the middle broken (its sync word): the reader resynchronises at
        // the next event and reports the stretch it skipped.
        let mut bytes = std::fs::read(&path).unwrap();
        let sync = 0xEDA1_DA01u32.to_be_bytes();
        let headers: Vec<usize> = (0..bytes.len() - 4)
            .filter(|&i| bytes[i..i + 4] == sync)
            .collect();
        let mid = headers[headers.len() / 2];
        bytes[mid] ^= 0xFF;
        std::fs::write(&path, &bytes).unwrap();
        let picks = picks_in_log(&path, PickChannels::default()).unwrap();
        assert!(
            picks.damaged_stretches >= 1 && picks.damaged_bytes > 0,
            "{picks:?}"
        );
        assert!(!picks.whole());
        assert!(picks.loss_text().unwrap().contains("damaged"));
    }
}
