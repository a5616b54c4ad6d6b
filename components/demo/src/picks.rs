//! Was the pick made at non-zero velocity? For every correction round and execution: the hand's
//! speed at the moment the fingers took hold of the object, and its slowest speed while they
//! were closing. Read only from what the robot and the hand report (FRANKA_STATE,
//! FRANKA_GRIPPER_STATE) and from the EPISODE records, so a lab log reads like a simulated one.
//!
//! [`PickAnalyzer`] is the pure core, fed message by message in log order; [`picks_in_log`]
//! feeds it a log file.

use anyhow::Context;
use fluentpick_lcm::Message;
use fluentpick_lcm::log::{LogReader, LogRecord};
use fluentpick_msgs::fluentpick::{Episode, FrankaState, GripperState};
use std::path::Path;

/// Slower than this (m/s) the hand has stopped: the teacher's own test for a stalled robot.
pub const STILL_SPEED: f64 = 0.01;

/// One episode's pick, times from the episode's start.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Pick {
    pub round: i32,
    /// `Episode::KIND_*`.
    pub kind: i8,
    /// `Episode::OUTCOME_*`.
    pub outcome: i8,
    pub duration_s: f64,
    /// When the fingers started the motion that took hold, s.
    pub closing_start_s: f64,
    /// When the hand reported holding the object, s.
    pub grasp_s: f64,
    /// The end effector's speed then, m/s.
    pub speed_at_grasp: f64,
    /// Its slowest speed while the fingers were closing, m/s.
    pub min_speed_while_closing: f64,
}

impl Pick {
    /// The hand never stopped while the fingers closed: the paper's non-zero-velocity pick.
    pub fn on_the_move(&self) -> bool {
        self.min_speed_while_closing >= STILL_SPEED
    }
}

/// Where an episode's pick was not seen, why.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct NoGrasp {
    pub round: i32,
    pub kind: i8,
    pub outcome: i8,
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Grasp {
    utime: i64,
    closing_start: i64,
    speed: f64,
    min_speed: f64,
}

/// Follows the robot's speed and the fingers, and assigns each grasp to the episode around it.
#[derive(Debug, Default)]
pub struct PickAnalyzer {
    speed: Option<f64>,
    fingers_moving: bool,
    holding: bool,
    /// The current finger motion: when it started and the slowest hand speed since.
    closing: Option<(i64, f64)>,
    /// Grasps not yet claimed by an episode (episodes are reported when they end).
    grasps: Vec<Grasp>,
    picks: Vec<Pick>,
    without: Vec<NoGrasp>,
}

impl PickAnalyzer {
    pub fn new() -> Self {
        Self::default()
    }

    pub fn robot(&mut self, state: &FrankaState) {
        let v = state.linear_velocity;
        let speed = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        if !speed.is_finite() {
            return;
        }
        self.speed = Some(speed);
        if let Some((_, min)) = self.closing.as_mut() {
            *min = min.min(speed);
        }
    }

    pub fn gripper(&mut self, state: &GripperState) {
        let speed = self.speed.unwrap_or(0.0);
        if state.moving && !self.fingers_moving && !self.holding {
            self.closing = Some((state.utime, speed));
        }
        if state.is_grasped && !self.holding {
            let (closing_start, min_speed) = self.closing.unwrap_or((state.utime, speed));
            self.grasps.push(Grasp {
                utime: state.utime,
                closing_start,
                speed,
                min_speed: min_speed.min(speed),
            });
        }
        if !state.moving || state.is_grasped {
            self.closing = None;
        }
        self.fingers_moving = state.moving;
        self.holding = state.is_grasped;
    }

    pub fn episode(&mut self, e: &Episode) {
        let inside = |g: &Grasp| (e.start_utime..=e.end_utime).contains(&g.utime);
        match self.grasps.iter().find(|g| inside(g)) {
            Some(g) => self.picks.push(Pick {
                round: e.round,
                kind: e.kind,
                outcome: e.outcome,
                duration_s: e.duration_s,
                closing_start_s: (g.closing_start - e.start_utime) as f64 * 1e-6,
                grasp_s: (g.utime - e.start_utime) as f64 * 1e-6,
                speed_at_grasp: g.speed,
                min_speed_while_closing: g.min_speed,
            }),
            None => self.without.push(NoGrasp {
                round: e.round,
                kind: e.kind,
                outcome: e.outcome,
            }),
        }
        self.grasps.retain(|g| g.utime > e.end_utime);
    }

    pub fn picks(&self) -> &[Pick] {
        &self.picks
    }

    /// Episodes in which the hand never reported holding the object.
    pub fn without_grasp(&self) -> &[NoGrasp] {
        &self.without
    }

    /// The picks of the executions after the last correction round (the hands-off trials
    /// between rounds are the teaching's), summed up.
    pub fn executions(&self) -> PickSummary {
        let last_round = self
            .picks
            .iter()
            .map(|p| (p.kind, p.round))
            .chain(self.without.iter().map(|n| (n.kind, n.round)))
            .filter(|&(kind, _)| kind == Episode::KIND_CORRECTION_ROUND)
            .map(|(_, round)| round)
            .max()
            .unwrap_or(i32::MIN);
        self.summary(|kind, round| kind == Episode::KIND_EXECUTION && round > last_round)
    }

    /// The picks of the episodes `include(kind, round)` selects, summed up.
    pub fn summary(&self, include: impl Fn(i8, i32) -> bool) -> PickSummary {
        let is_exec = |kind: i8, round: i32| include(kind, round);
        let picks: Vec<&Pick> = self
            .picks
            .iter()
            .filter(|p| is_exec(p.kind, p.round))
            .collect();
        let missing = self
            .without
            .iter()
            .filter(|n| is_exec(n.kind, n.round))
            .count();
        PickSummary {
            executions: picks.len() + missing,
            grasped: picks.len(),
            on_the_move: picks.iter().filter(|p| p.on_the_move()).count(),
            mean_speed_at_grasp: if picks.is_empty() {
                f64::NAN
            } else {
                picks.iter().map(|p| p.speed_at_grasp).sum::<f64>() / picks.len() as f64
            },
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct PickSummary {
    pub executions: usize,
    /// Executions in which the hand took hold of the object.
    pub grasped: usize,
    /// ... and never stopped while the fingers closed.
    pub on_the_move: usize,
    pub mean_speed_at_grasp: f64,
}

/// Channel names the analysis reads.
#[derive(Debug, Clone, Copy)]
pub struct PickChannels<'a> {
    pub robot: &'a str,
    pub gripper: &'a str,
    pub episode: &'a str,
}

impl Default for PickChannels<'_> {
    fn default() -> Self {
        Self {
            robot: "FRANKA_STATE",
            gripper: "FRANKA_GRIPPER_STATE",
            episode: "EPISODE",
        }
    }
}

/// Runs the analysis over a log file. Damaged stretches are skipped (and logged by the reader's
/// caller); a message that does not decode is counted in the second value and skipped.
pub fn picks_in_log(
    path: &Path,
    channels: PickChannels<'_>,
) -> anyhow::Result<(PickAnalyzer, u64)> {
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
        } else {
            Ok(())
        };
        if let Err(err) = ok {
            undecodable += 1;
            tracing::warn!(log = %path.display(), event = e.event_number, channel = %e.channel, "skipping a message that does not decode: {err}");
        }
    }
    Ok((analyzer, undecodable))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn robot(speed: f64) -> FrankaState {
        FrankaState {
            linear_velocity: [speed * 0.6, speed * 0.8, 0.0],
            ..Default::default()
        }
    }

    fn hand(utime: i64, moving: bool, is_grasped: bool) -> GripperState {
        GripperState {
            utime,
            moving,
            is_grasped,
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

    /// The hand approaches at `speeds[i]` for 10 ms steps from t = 0; the fingers start closing
    /// at `close_ms` and hold at `hold_ms`; one execution spans the whole.
    fn run(speeds: &[f64], close_ms: usize, hold_ms: usize) -> PickAnalyzer {
        let mut a = PickAnalyzer::new();
        for (i, &s) in speeds.iter().enumerate() {
            let t = i as i64 * 10_000;
            a.robot(&robot(s));
            a.gripper(&hand(t, i >= close_ms / 10, i >= hold_ms / 10));
        }
        a.episode(&episode(
            7,
            Episode::KIND_EXECUTION,
            0,
            speeds.len() as i64 * 10_000,
        ));
        a
    }

    #[test]
    fn a_hand_that_keeps_pushing_picks_on_the_move() {
        let speeds = vec![0.2; 100];
        let a = run(&speeds, 400, 600);
        let p = &a.picks()[0];
        assert_eq!(p.round, 7);
        assert!((p.closing_start_s - 0.4).abs() < 1e-9);
        assert!((p.grasp_s - 0.6).abs() < 1e-9);
        assert!((p.speed_at_grasp - 0.2).abs() < 1e-12);
        assert!(p.on_the_move());
        let s = a.executions();
        assert_eq!((s.executions, s.grasped, s.on_the_move), (1, 1, 1));
    }

    #[test]
    fn a_hand_that_rests_while_the_fingers_close_is_not_on_the_move() {
        // It stops for 50 ms in the middle of the closing, then sets off again before the grasp.
        let mut speeds = vec![0.2; 100];
        speeds[45..50].fill(0.0);
        let a = run(&speeds, 400, 600);
        let p = &a.picks()[0];
        assert_eq!(p.min_speed_while_closing, 0.0);
        assert!((p.speed_at_grasp - 0.2).abs() < 1e-12);
        assert!(!p.on_the_move());
        assert_eq!(a.executions().on_the_move, 0);
        // A stop before the fingers start does not count against the pick.
        let mut speeds = vec![0.2; 100];
        speeds[20..30].fill(0.0);
        assert!(run(&speeds, 400, 600).picks()[0].on_the_move());
    }

    #[test]
    fn an_episode_without_a_grasp_is_reported_as_such() {
        let a = run(&[0.1; 50], 200, 10_000);
        assert!(a.picks().is_empty());
        assert_eq!(a.without_grasp()[0].round, 7);
        let s = a.executions();
        assert_eq!((s.executions, s.grasped), (1, 0));
        assert!(s.mean_speed_at_grasp.is_nan());
    }

    #[test]
    fn grasps_belong_to_the_episode_they_happen_in() {
        let mut a = PickAnalyzer::new();
        // A grasp during the demonstration (0-1 s), then one during an execution (2-3 s).
        for (t, moving, held) in [
            (100_000, true, false),
            (300_000, false, true),
            (1_500_000, true, false),
            (1_600_000, false, false),
            (2_200_000, true, false),
            (2_400_000, false, true),
        ] {
            a.robot(&robot(0.05));
            a.gripper(&hand(t, moving, held));
        }
        a.episode(&episode(0, Episode::KIND_DEMONSTRATION, 0, 1_000_000));
        a.episode(&episode(1, Episode::KIND_EXECUTION, 2_000_000, 3_000_000));
        let kinds: Vec<i8> = a.picks().iter().map(|p| p.kind).collect();
        assert_eq!(
            kinds,
            [Episode::KIND_DEMONSTRATION, Episode::KIND_EXECUTION]
        );
        // The execution's closing started with the motion at 2.2 s, not the opening at 1.5 s.
        assert!((a.picks()[1].closing_start_s - 0.2).abs() < 1e-9);
        assert_eq!(a.executions().executions, 1);
    }

    #[test]
    fn trials_between_rounds_are_not_counted_as_executions() {
        let mut a = PickAnalyzer::new();
        let mut t = 0;
        for (round, kind) in [
            (1, Episode::KIND_CORRECTION_ROUND),
            (2, Episode::KIND_EXECUTION),
            (3, Episode::KIND_CORRECTION_ROUND),
            (4, Episode::KIND_EXECUTION),
            (5, Episode::KIND_EXECUTION),
        ] {
            a.robot(&robot(0.1));
            a.gripper(&hand(t + 100_000, true, false));
            a.gripper(&hand(t + 200_000, false, true));
            a.gripper(&hand(t + 500_000, false, false));
            a.episode(&episode(round, kind, t, t + 900_000));
            t += 1_000_000;
        }
        assert_eq!(a.picks().len(), 5);
        assert_eq!(a.executions().executions, 2);
    }

    #[test]
    fn a_non_finite_velocity_is_ignored() {
        let mut a = PickAnalyzer::new();
        a.robot(&robot(0.1));
        a.robot(&FrankaState {
            linear_velocity: [f64::NAN, 0.0, 0.0],
            ..Default::default()
        });
        a.gripper(&hand(0, true, false));
        a.gripper(&hand(10_000, false, true));
        a.episode(&episode(1, Episode::KIND_EXECUTION, 0, 20_000));
        assert!((a.picks()[0].speed_at_grasp - 0.1).abs() < 1e-12);
    }

    /// A log of one execution in which the hand closes on the move at 0.1 m/s, with one
    /// FRANKA_STATE that does not decode.
    fn write_sample_log(path: &Path) {
        use fluentpick_lcm::log::LogWriter;
        let mut w = LogWriter::create(path).unwrap();
        for i in 0..50i64 {
            let t = i * 10_000;
            w.write(t, "FRANKA_STATE", &robot(0.1).encode().unwrap())
                .unwrap();
            let g = hand(t, (10..20).contains(&i), i >= 20);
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
        let (a, undecodable) = picks_in_log(&path, PickChannels::default()).unwrap();
        assert_eq!(undecodable, 1);
        let p = &a.picks()[0];
        assert_eq!(p.round, 3);
        assert!((p.closing_start_s - 0.1).abs() < 1e-9 && (p.grasp_s - 0.2).abs() < 1e-9);
        assert!(p.on_the_move());
        assert!(picks_in_log(&dir.path().join("missing"), PickChannels::default()).is_err());
    }
}
