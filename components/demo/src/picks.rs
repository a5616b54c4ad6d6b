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
mod tests;
