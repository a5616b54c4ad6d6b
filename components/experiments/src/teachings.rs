//! A set of teachings summarised as the paper's tables do: max / mean / min per column.

use crate::runner::RunResult;
use crate::stats::Spread;
use serde::Serialize;
use std::collections::BTreeMap;

/// The success share every teaching of a set must reach (the targets of docs/RESULTS.md).
pub const SUCCESS_TARGET: f64 = 0.95;

/// Teachings of one set-up.
#[derive(Debug, Clone, Serialize)]
pub struct Teachings {
    pub teachings: usize,
    pub demo_s: Spread,
    pub feedback_s: Spread,
    pub training_s: Spread,
    pub rounds: Spread,
    pub execution_s: Spread,
    /// Per teaching, over its autonomous executions.
    pub success: Spread,
    pub executions: usize,
    pub successes: usize,
    pub on_the_move: usize,
    /// Teachings that started over with a new demonstration at the round limit ...
    pub started_over: usize,
    /// ... and that gave up at it.
    pub round_limit: usize,
    /// Teachings that did not finish in their simulated time (no executions).
    pub unfinished: usize,
    /// Every teaching's executions at least [`SUCCESS_TARGET`] successful.
    pub every_teaching_on_target: bool,
    /// Teaching rounds per teaching, mean, by kind and outcome ("corrected success", ...).
    pub rounds_by_kind: BTreeMap<String, f64>,
}

impl Teachings {
    pub fn of(results: &[&RunResult], max_rounds: usize) -> Teachings {
        let f = |g: fn(&RunResult) -> f64| Spread::of(results.iter().map(|r| g(r)));
        let successes = results
            .iter()
            .map(|r| r.outcomes.get("success").copied().unwrap_or(0))
            .sum();
        let mut rounds_by_kind = BTreeMap::new();
        for r in results {
            for (kind, n) in &r.teaching_rounds {
                *rounds_by_kind.entry(kind.clone()).or_insert(0.0) +=
                    *n as f64 / results.len() as f64;
            }
        }
        Teachings {
            teachings: results.len(),
            demo_s: f(|r| r.demo_s),
            feedback_s: f(|r| r.feedback_s),
            training_s: f(|r| r.training_s),
            rounds: f(|r| r.rounds as f64),
            execution_s: f(|r| r.execution_s),
            success: f(|r| r.success),
            executions: results.iter().map(|r| r.executions).sum(),
            successes,
            on_the_move: results.iter().map(|r| r.on_the_move).sum(),
            started_over: results.iter().filter(|r| r.started_over()).count(),
            round_limit: results
                .iter()
                .filter(|r| r.error.is_none() && r.hit_round_limit(max_rounds))
                .count(),
            unfinished: results.iter().filter(|r| r.error.is_some()).count(),
            every_teaching_on_target: !results.is_empty()
                && results.iter().all(|r| r.success >= SUCCESS_TARGET),
            rounds_by_kind,
        }
    }

    /// Where the teaching rounds went, most first: `7.2 corrected success, 4.1 hands-off
    /// success, ...` (means per teaching).
    pub fn rounds_by_kind_text(&self) -> String {
        let mut kinds: Vec<_> = self.rounds_by_kind.iter().collect();
        kinds.sort_by(|a, b| b.1.total_cmp(a.1).then(a.0.cmp(b.0)));
        kinds
            .iter()
            .map(|(kind, n)| format!("{n:.1} {kind}"))
            .collect::<Vec<_>>()
            .join(", ")
    }

    /// `successes of executions (share)`.
    pub fn success_text(&self) -> String {
        if self.executions == 0 {
            return "–".into();
        }
        format!(
            "{} of {} ({:.0} %)",
            self.successes,
            self.executions,
            100.0 * self.successes as f64 / self.executions as f64
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeMap;

    fn result(rounds: usize, success: f64, error: bool) -> RunResult {
        RunResult {
            label: "r".into(),
            seed: 1,
            demo_s: 10.0,
            demonstrations: 1,
            rounds,
            feedback_s: 2.0,
            training_s: 100.0,
            execution_s: 2.5,
            speedup: 4.0,
            success,
            executions: 10,
            outcomes: BTreeMap::from([("success".to_string(), (success * 10.0) as usize)]),
            on_the_move: 10,
            teaching_rounds: BTreeMap::from([
                ("corrected success".to_string(), rounds - 3),
                ("hands-off success".to_string(), 3),
            ]),
            round_feedback_s: vec![],
            round_feedback_by_aspect_s: vec![],
            guided: 0,
            error: error.then(|| "did not finish".to_string()),
            ade_m: None,
            timing: fluentpick_demo::picks::PickTiming::UNKNOWN,
            missed: fluentpick_demo::picks::MissedClosings::NONE,
        }
    }

    #[test]
    fn counts_round_limits_unfinished_runs_and_the_target() {
        let a = result(5, 1.0, false);
        let b = result(25, 0.9, false);
        let t = Teachings::of(&[&a, &b], 25);
        assert_eq!((t.teachings, t.round_limit, t.unfinished), (2, 1, 0));
        assert_eq!(t.successes, 19);
        assert_eq!(t.success_text(), "19 of 20 (95 %)");
        assert!(!t.every_teaching_on_target);
        assert_eq!(t.rounds.mean, 15.0);
        // Rounds 2 and 22 corrected, 3 and 3 hands-off: means per teaching, most first.
        assert_eq!(
            t.rounds_by_kind_text(),
            "12.0 corrected success, 3.0 hands-off success"
        );
        let c = result(25, 0.0, true);
        let t = Teachings::of(&[&a, &c], 25);
        assert_eq!((t.round_limit, t.unfinished), (0, 1));
        assert!(Teachings::of(&[&a], 25).every_teaching_on_target);
    }

    #[test]
    fn a_teaching_that_started_over_reaches_the_round_limit_only_at_its_last_demonstration() {
        let over = |rounds| RunResult {
            demonstrations: 2,
            ..result(rounds, 1.0, false)
        };
        let (done, gave_up) = (over(38), over(50));
        let t = Teachings::of(&[&done, &gave_up, &result(25, 0.5, false)], 25);
        assert_eq!((t.started_over, t.round_limit), (2, 2));
        assert!(!done.hit_round_limit(25) && gave_up.hit_round_limit(25));
    }

    #[test]
    fn a_teaching_lost_only_to_short_delays_is_told_apart() {
        use fluentpick_demo::picks::MissedClosings;
        // One of ten lost to a grasp on air that started at 0.58 s, the earliest that held
        // having started at 0.67 s.
        let missed = |latest_start_s: f64| RunResult {
            outcomes: BTreeMap::from([("success".to_string(), 9), ("missed".to_string(), 1)]),
            missed: MissedClosings {
                count: 1,
                ahead_min_m: 0.064,
                ahead_max_m: 0.064,
                beside_max_m: 0.007,
                latest_start_s,
                earliest_held_start_s: 0.67,
            },
            ..result(9, 0.9, false)
        };
        assert!(missed(0.58).lost_only_to_short_delays());
        assert!(
            !missed(0.8).lost_only_to_short_delays(),
            "a later start than one that held"
        );
        let dropped_too = RunResult {
            outcomes: BTreeMap::from([
                ("success".to_string(), 8),
                ("missed".to_string(), 1),
                ("dropped".to_string(), 1),
            ]),
            ..missed(0.58)
        };
        assert!(
            !dropped_too.lost_only_to_short_delays(),
            "a drop is not the delay"
        );
        assert!(
            !result(9, 1.0, false).lost_only_to_short_delays(),
            "nothing lost"
        );
    }
}
