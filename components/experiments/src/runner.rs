//! Runs many teachings (each a whole `fluentpick demo` flow in lockstep) on every core: each
//! run is deterministic for its options, so the order they run in changes nothing.

use fluentpick_demo::flow::{DemoOptions, run_demo};
use fluentpick_demo::picks::{MissedClosings, PickTiming};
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
    /// The last demonstration's duration, and how many were given (the teacher starts over
    /// at the round limit, `restarts` in the teacher model).
    pub demo_s: f64,
    pub demonstrations: usize,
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
    /// The teaching rounds by kind and outcome: "corrected success", "hands-off missed", ...
    /// (where the rounds went).
    pub teaching_rounds: BTreeMap<String, usize>,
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
    pub timing: PickTiming,
    /// Where the object was when the fingers of the executions that closed on air started.
    pub missed: MissedClosings,
}

impl RunResult {
    fn failed(run: &Run, seed: u64, error: String) -> Self {
        RunResult {
            label: run.label.clone(),
            seed,
            demo_s: f64::NAN,
            demonstrations: 0,
            rounds: run.opts.max_rounds,
            feedback_s: f64::NAN,
            training_s: f64::NAN,
            execution_s: f64::NAN,
            speedup: f64::NAN,
            success: 0.0,
            executions: 0,
            outcomes: BTreeMap::new(),
            on_the_move: 0,
            teaching_rounds: BTreeMap::new(),
            round_feedback_s: Vec::new(),
            round_feedback_by_aspect_s: Vec::new(),
            guided: 0,
            error: Some(error),
            ade_m: None,
            timing: PickTiming::UNKNOWN,
            missed: MissedClosings::NONE,
        }
    }

    /// Every execution it lost closed on air sooner than any closing that held: the gripper's
    /// delay drawn shorter than the hand takes to reach the object (false when none was lost).
    pub fn lost_only_to_short_delays(&self) -> bool {
        let succeeded = self.outcomes.get("success").copied().unwrap_or(0);
        let lost = self.executions.saturating_sub(succeeded);
        lost > 0
            && self.outcomes.get("missed").copied() == Some(lost)
            && self.missed.count == lost
            && self.missed.all_sooner_than_held()
    }

    /// Whether teaching gave up at the round limit: the last demonstration's rounds reached
    /// it (each demonstration has `max_rounds`).
    pub fn hit_round_limit(&self, max_rounds: usize) -> bool {
        self.rounds >= max_rounds * self.demonstrations.max(1)
    }

    /// Whether the teacher started over with a new demonstration.
    pub fn started_over(&self) -> bool {
        self.demonstrations > 1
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
    let mut teaching_rounds = BTreeMap::new();
    for r in &report.records {
        let outcome = r.outcome.name();
        if r.autonomous {
            *outcomes.entry(outcome.to_string()).or_insert(0) += 1;
        } else {
            let kind = if r.trial { "hands-off" } else { "corrected" };
            *teaching_rounds
                .entry(format!("{kind} {outcome}"))
                .or_insert(0) += 1;
        }
    }
    RunResult {
        label: run.label.clone(),
        seed,
        demo_s: s.demo_time_s,
        demonstrations: s.demonstrations,
        rounds: s.rounds,
        feedback_s: s.feedback_time_s,
        training_s: s.training_time_s,
        execution_s: s.exec_time_s,
        speedup: s.speedup,
        success: s.success_rate,
        executions: report.picks.executions,
        outcomes,
        on_the_move: report.picks.on_the_move,
        teaching_rounds,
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
        timing: report.picks.timing,
        missed: report.picks.missed,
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
