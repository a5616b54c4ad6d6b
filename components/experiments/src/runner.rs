//! Runs many teachings (each a whole `fluentpick demo` flow in lockstep) on every core: each
//! run is deterministic for its options, so the order they run in changes nothing.

use fluentpick_demo::flow::{DemoOptions, run_demo};
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::Path;
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

/// One teaching to run.
#[derive(Debug, Clone)]
pub struct Run {
    /// Unique within an experiment; names the run's directory.
    pub label: String,
    pub opts: DemoOptions,
    /// Keep this run's log (another run reads its demonstration).
    pub keep_log: bool,
    /// A teaching's log: the executions' average distance error to its demonstration.
    pub reference: Option<std::path::PathBuf>,
}

impl Run {
    pub fn new(label: String, opts: DemoOptions) -> Self {
        Run {
            label,
            opts,
            keep_log: false,
            reference: None,
        }
    }
}

/// What one teaching gave: the paper's Table I columns and the autonomous executions.
#[derive(Debug, Clone, Serialize)]
pub struct RunResult {
    pub label: String,
    pub seed: u64,
    pub demo_s: f64,
    pub rounds: usize,
    pub feedback_s: f64,
    /// From the start of the demonstration to the end of the last teaching round.
    pub training_s: f64,
    /// Mean over the autonomous executions.
    pub execution_s: f64,
    pub speedup: f64,
    /// Share of the autonomous executions that put the object upright in the goal.
    pub success: f64,
    pub executions: usize,
    /// Autonomous executions by outcome (success, toppled, dropped, missed, stopped).
    pub outcomes: BTreeMap<String, usize>,
    /// Executions whose pick was made without the hand stopping (from the run's log).
    pub on_the_move: usize,
    /// Autonomous executions in which the person guided the robot back into the certain
    /// region.
    pub guided: usize,
    /// The teacher's correction time in each teaching round (Fig. 2).
    pub round_feedback_s: Vec<f64>,
    /// ... split by aspect as the teacher counted it: the attractor, γ, the gripper.
    pub round_feedback_by_aspect_s: Vec<[f64; 3]>,
    /// Why the run did not finish, if it did not (counted as no success).
    pub error: Option<String>,
    /// Mean over the autonomous executions of their average distance to the reference
    /// demonstration (m), when the run has one.
    pub ade_m: Option<f64>,
    /// Where the autonomous executions' time went, from the run's log.
    pub timing: Timing,
}

/// Means over the autonomous executions that grasped, s from each one's start (NaN without
/// any): when the close command went, the gripper's delay, when the fingers held, and how long
/// the execution took after that.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Timing {
    pub close_command_s: f64,
    pub delay_s: f64,
    pub grasp_s: f64,
    pub after_grasp_s: f64,
}

impl Timing {
    /// Where the time of executions slower than `target_s` went, from the log: when the close
    /// went out, when the fingers started (the gripper's delay after it) and held, and how long
    /// the carry and retreat took after the grasp. When the close went out within `prompt_s`
    /// of the start and the fingers held within `travel_s` of starting, the grasp waited for
    /// nothing but the gripper, and the note says so. `None` for executions fast enough, or
    /// when the log cannot say.
    pub fn over_target(
        &self,
        execution_s: f64,
        target_s: f64,
        prompt_s: f64,
        travel_s: f64,
    ) -> Option<String> {
        let known = [
            self.close_command_s,
            self.delay_s,
            self.grasp_s,
            self.after_grasp_s,
        ]
        .iter()
        .all(|t| t.is_finite());
        if !(known && execution_s > target_s) {
            return None;
        }
        let started = self.close_command_s + self.delay_s;
        let times = format!(
            "close sent at {:.2} s, the fingers started at {started:.2} s and held at {:.2} s, \
             then {:.2} s of carrying and retreat",
            self.close_command_s, self.grasp_s, self.after_grasp_s
        );
        let waited_for_the_gripper =
            self.close_command_s <= prompt_s && self.grasp_s - started <= travel_s;
        Some(if waited_for_the_gripper {
            format!(
                "the grasp waited only for the gripper's {:.2} s delay: {times}",
                self.delay_s
            )
        } else {
            times
        })
    }

    pub const UNKNOWN: Timing = Timing {
        close_command_s: f64::NAN,
        delay_s: f64::NAN,
        grasp_s: f64::NAN,
        after_grasp_s: f64::NAN,
    };

    fn of(p: &fluentpick_demo::picks::PickSummary) -> Self {
        Timing {
            close_command_s: p.mean_close_command_s,
            delay_s: p.mean_delay_s,
            grasp_s: p.mean_grasp_s,
            after_grasp_s: p.mean_after_grasp_s,
        }
    }
}

impl RunResult {
    fn failed(run: &Run, seed: u64, error: String) -> Self {
        RunResult {
            label: run.label.clone(),
            seed,
            demo_s: f64::NAN,
            rounds: run.opts.max_rounds,
            feedback_s: f64::NAN,
            training_s: f64::NAN,
            execution_s: f64::NAN,
            speedup: f64::NAN,
            success: 0.0,
            executions: 0,
            outcomes: BTreeMap::new(),
            on_the_move: 0,
            round_feedback_s: Vec::new(),
            round_feedback_by_aspect_s: Vec::new(),
            guided: 0,
            error: Some(error),
            ade_m: None,
            timing: Timing::UNKNOWN,
        }
    }

    /// Whether teaching gave up at the round limit.
    pub fn hit_round_limit(&self, max_rounds: usize) -> bool {
        self.rounds >= max_rounds
    }
}

/// Runs one teaching in `dir` (its log is removed afterwards unless `keep_log`: a demo log is
/// tens of MB).
pub fn run_one(run: &Run, dir: &Path, keep_log: bool) -> RunResult {
    let mut opts = run.opts.clone();
    opts.out_dir = dir.join(&run.label);
    let seed = opts.seed.unwrap_or(opts.scenario.seed);
    let report = match run_demo(&opts, |_| {}) {
        Ok(r) => r,
        Err(e) => return RunResult::failed(run, seed, format!("{e:#}")),
    };
    let ade_m = run.reference.as_deref().map(|reference| {
        distance_to_demonstration(&report.log_path, reference).unwrap_or(f64::NAN)
    });
    if !(keep_log || run.keep_log) {
        let _ = std::fs::remove_file(&report.log_path);
    }
    let s = &report.summary;
    let mut outcomes = BTreeMap::new();
    for r in report.records.iter().filter(|r| r.autonomous) {
        *outcomes.entry(r.outcome.name().to_string()).or_insert(0) += 1;
    }
    RunResult {
        label: run.label.clone(),
        seed,
        demo_s: s.demo_time_s,
        rounds: s.rounds,
        feedback_s: s.feedback_time_s,
        training_s: s.training_time_s,
        execution_s: s.exec_time_s,
        speedup: s.speedup,
        success: s.success_rate,
        executions: report.picks.executions,
        outcomes,
        on_the_move: report.picks.on_the_move,
        guided: report
            .records
            .iter()
            .filter(|r| r.autonomous && r.guided)
            .count(),
        round_feedback_s: report
            .records
            .iter()
            .filter(|r| !r.autonomous)
            .map(|r| r.feedback_s)
            .collect(),
        round_feedback_by_aspect_s: report
            .records
            .iter()
            .filter(|r| !r.autonomous)
            .map(|r| r.feedback_by_aspect_s)
            .collect(),
        error: None,
        ade_m,
        timing: Timing::of(&report.picks),
    }
}

/// The mean average distance error of `log`'s executions to `reference`'s demonstration.
fn distance_to_demonstration(log: &Path, reference: &Path) -> std::io::Result<f64> {
    use crate::paths::{average_distance_error, episode_paths};
    use fluentpick_msgs::fluentpick::Episode;
    let demo = episode_paths(reference, Episode::KIND_DEMONSTRATION)?;
    let Some(demo) = demo.first() else {
        return Ok(f64::NAN);
    };
    let executions = episode_paths(log, Episode::KIND_EXECUTION)?;
    Ok(crate::stats::Spread::of(executions.iter().map(|p| average_distance_error(p, demo))).mean)
}

/// Runs every run on `workers` threads; `done` sees each result as it comes. The results are
/// in the order of `runs`.
pub fn run_all(
    runs: &[Run],
    dir: &Path,
    workers: usize,
    keep_logs: bool,
    done: &(dyn Fn(&RunResult) + Sync),
) -> Vec<RunResult> {
    let next = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<RunResult>>> = Mutex::new(vec![None; runs.len()]);
    std::thread::scope(|scope| {
        for _ in 0..workers.clamp(1, runs.len().max(1)) {
            scope.spawn(|| {
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    let Some(run) = runs.get(i) else { break };
                    let r = run_one(run, dir, keep_logs);
                    done(&r);
                    results.lock().unwrap_or_else(|e| e.into_inner())[i] = Some(r);
                }
            });
        }
    });
    results
        .into_inner()
        .unwrap_or_else(|e| e.into_inner())
        .into_iter()
        .zip(runs)
        .map(|(r, run)| {
            r.unwrap_or_else(|| RunResult::failed(run, 0, "the run did not report".into()))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::Timing;

    const SLOW_GRIPPER: Timing = Timing {
        close_command_s: 0.02,
        delay_s: 1.7,
        grasp_s: 1.9,
        after_grasp_s: 1.5,
    };

    #[test]
    fn a_prompt_close_held_as_the_fingers_came_waited_only_for_the_gripper() {
        let why = SLOW_GRIPPER
            .over_target(3.4, 3.0, 0.1, 0.3)
            .expect("a note");
        assert!(
            why.starts_with("the grasp waited only for the gripper's 1.70 s delay"),
            "{why}"
        );
        assert!(
            why.contains("held at 1.90 s") && why.contains("1.50 s of carrying"),
            "{why}"
        );
    }

    #[test]
    fn a_late_close_is_told_without_blaming_the_gripper_and_fast_runs_get_no_note() {
        let late = Timing {
            close_command_s: 0.6,
            grasp_s: 2.5,
            ..SLOW_GRIPPER
        };
        let why = late.over_target(4.0, 3.0, 0.1, 0.3).expect("a note");
        assert!(why.starts_with("close sent at 0.60 s"), "{why}");
        assert_eq!(SLOW_GRIPPER.over_target(2.9, 3.0, 0.1, 0.3), None);
        assert_eq!(Timing::UNKNOWN.over_target(3.4, 3.0, 0.1, 0.3), None);
    }
}
