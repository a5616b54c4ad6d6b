//! What each experiment makes of its runs: the tables of the report and of `--json`.

use crate::plan::{
    E2_VARIANTS, STUDY_MAX_ROUNDS, ablation_setup, e2_moved_setup, e3_adapted_setup, e3_setup,
    perturbed_setup_prefix, setup_of, study_setup, study_trial, unperturbed_setup,
};
use crate::runner::RunResult;
use crate::scenarios::{self, HeldOutRange, TABLE2};
use crate::stats::Spread;
use crate::teachings::Teachings;
use serde::Serialize;

/// Table I: teachings of the grocery set-up.
#[derive(Debug, Clone, Serialize)]
pub struct E1 {
    pub teachings: Teachings,
    /// Fig. 2: the mean correction time in teaching round k (over the teachings that had one).
    pub feedback_per_round_s: Vec<f64>,
    /// ... and by aspect (the attractor, γ, the gripper), as the teacher counted it.
    pub feedback_per_round_by_aspect_s: Vec<[f64; 3]>,
    pub runs: Vec<RunResult>,
}

/// E2: one demonstration, then the object moved across it; the policy reshaped and sped up
/// with corrections, per variant (the DMP baseline, MUDS V1 and V2).
#[derive(Debug, Clone, Serialize)]
pub struct E2 {
    /// (variant, the teachings after the move, their speed-up over the demonstration)
    pub variants: Vec<(String, Teachings, Spread)>,
    pub runs: Vec<RunResult>,
}

/// Table II: a new demonstration of each object.
#[derive(Debug, Clone, Serialize)]
pub struct E3 {
    pub objects: Vec<(String, Teachings)>,
    /// The source object's policies (the 250 g bottle's teaching of the same seed) corrected
    /// for each other object, without a new demonstration (Table II's "adp").
    pub adapted: Vec<(String, Teachings)>,
    pub runs: Vec<RunResult>,
}

/// The final execution a study trial must reach, s (the paper's success criterion).
pub const STUDY_TARGET_S: f64 = 4.0;

/// One trial of the simulated user study, over its participants.
#[derive(Debug, Clone, Serialize)]
pub struct StudyTrial {
    pub name: String,
    pub teachings: Teachings,
    /// Participants whose final execution put the object in the goal in at most
    /// [`STUDY_TARGET_S`] ...
    pub successes: usize,
    /// ... how many prefer this trial's way of correcting, and of them how many succeeded.
    pub preferred_by: usize,
    pub successes_preferring: usize,
}

/// E5: the simulated user study (Table III).
#[derive(Debug, Clone, Serialize)]
pub struct E5 {
    pub participants: usize,
    pub budget_s: f64,
    pub trials: Vec<StudyTrial>,
    pub runs: Vec<RunResult>,
}

/// One policy of the ablation: taught with or without the uncertainty minimisation.
#[derive(Debug, Clone, Serialize)]
pub struct Ablated {
    pub stabilize: bool,
    pub teaching: RunResult,
    /// Executions from the taught start.
    pub unperturbed: Executions,
    /// Executions from a start moved by [`crate::plan::E1B_PERTURBATION_M`].
    pub perturbed: Executions,
}

/// Hands-off executions of a taught policy.
#[derive(Debug, Clone, Serialize)]
pub struct Executions {
    pub executions: usize,
    pub successes: usize,
    /// Average distance error to the demonstration (m), the mean over the executions.
    pub ade_m: f64,
}

impl Executions {
    pub(crate) fn of(runs: &[&RunResult]) -> Executions {
        let executions = runs.iter().map(|r| r.executions).sum();
        let successes = runs
            .iter()
            .map(|r| r.outcomes.get("success").copied().unwrap_or(0))
            .sum();
        // Weighted by executions: one run may hold many.
        let (sum, n) = runs.iter().fold((0.0, 0usize), |(s, n), r| match r.ade_m {
            Some(a) if a.is_finite() => (s + a * r.executions as f64, n + r.executions),
            _ => (s, n),
        });
        Executions {
            executions,
            successes,
            ade_m: if n > 0 { sum / n as f64 } else { f64::NAN },
        }
    }
}

/// E1b: the policy with and without the uncertainty-minimising term.
#[derive(Debug, Clone, Serialize)]
pub struct E1b {
    pub variants: Vec<Ablated>,
    pub runs: Vec<RunResult>,
}

/// New positions: the grocery policies taught once, the object elsewhere, one hands-off
/// execution at each position.
#[derive(Debug, Clone, Serialize)]
pub struct E4 {
    /// The teaching whose policies are executed.
    pub taught: RunResult,
    /// (offset of the object from where it was taught (m), outcome)
    pub positions: Vec<([f64; 3], String)>,
    /// Successes without help ...
    pub successes: usize,
    /// ... and after the person guided the robot back to where they demonstrated, when it
    /// had stopped for uncertainty.
    pub after_guidance: usize,
    pub failures: usize,
    pub runs: Vec<RunResult>,
}

/// The anticipation off and on, under each delay distribution.
#[derive(Debug, Clone, Serialize)]
pub struct E6 {
    /// (delay, anticipation, teachings)
    pub cells: Vec<(String, bool, Teachings)>,
    pub runs: Vec<RunResult>,
}

/// Scenarios the teacher was never tuned on.
#[derive(Debug, Clone, Serialize)]
pub struct HeldOut {
    pub seed: u64,
    /// Where the set puts things: what the report describes.
    pub range: HeldOutRange,
    pub scenarios: Vec<String>,
    pub teachings: Teachings,
    /// Scenarios with at least one teaching short of the success target ...
    pub off_target: Vec<String>,
    /// ... and how many of those lost only grasps that closed on air sooner than any that
    /// held (`RunResult::lost_only_to_short_delays`).
    pub off_target_by_short_delays: usize,
    pub runs: Vec<RunResult>,
}

/// Everything one `fluentpick experiments` run measured.
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    pub seed: u64,
    pub quick: bool,
    pub reps: usize,
    pub executions: usize,
    pub max_rounds: usize,
    pub wall_s: f64,
    #[serde(rename = "E1", skip_serializing_if = "Option::is_none")]
    pub e1: Option<E1>,
    #[serde(rename = "E1b", skip_serializing_if = "Option::is_none")]
    pub e1b: Option<E1b>,
    #[serde(rename = "E2", skip_serializing_if = "Option::is_none")]
    pub e2: Option<E2>,
    #[serde(rename = "E3", skip_serializing_if = "Option::is_none")]
    pub e3: Option<E3>,
    #[serde(rename = "E4", skip_serializing_if = "Option::is_none")]
    pub e4: Option<E4>,
    #[serde(rename = "E5", skip_serializing_if = "Option::is_none")]
    pub e5: Option<E5>,
    #[serde(rename = "E6", skip_serializing_if = "Option::is_none")]
    pub e6: Option<E6>,
    #[serde(rename = "H", skip_serializing_if = "Option::is_none")]
    pub held_out: Option<HeldOut>,
}

/// The set-up of a run (`plan::setup_of` its label).
fn setup(r: &RunResult) -> &str {
    setup_of(&r.label)
}

/// The runs of one set-up, or of the set-ups starting with `prefix`.
fn of_setup<'a>(runs: &'a [RunResult], name: &str) -> Vec<&'a RunResult> {
    runs.iter().filter(|r| setup(r) == name).collect()
}

fn of_setups_starting<'a>(runs: &'a [RunResult], prefix: &str) -> Vec<&'a RunResult> {
    runs.iter()
        .filter(|r| setup(r).starts_with(prefix))
        .collect()
}

/// The runs grouped by set-up, in the order the set-ups first come.
fn groups(runs: &[RunResult]) -> Vec<(String, Vec<&RunResult>)> {
    let mut g: Vec<(String, Vec<&RunResult>)> = Vec::new();
    for r in runs {
        match g.iter_mut().find(|(s, _)| s == setup(r)) {
            Some((_, v)) => v.push(r),
            None => g.push((setup(r).to_string(), vec![r])),
        }
    }
    g
}

impl E1 {
    pub(crate) fn of(runs: Vec<RunResult>, max_rounds: usize) -> E1 {
        let longest = runs
            .iter()
            .map(|r| r.round_feedback_s.len())
            .max()
            .unwrap_or(0);
        let feedback_per_round_s = (0..longest)
            .map(|k| {
                Spread::of(
                    runs.iter()
                        .filter_map(|r| r.round_feedback_s.get(k).copied()),
                )
                .mean
            })
            .collect();
        let feedback_per_round_by_aspect_s = (0..longest)
            .map(|k| {
                std::array::from_fn(|a| {
                    Spread::of(
                        runs.iter()
                            .filter_map(|r| r.round_feedback_by_aspect_s.get(k).map(|s| s[a])),
                    )
                    .mean
                })
            })
            .collect();
        E1 {
            teachings: Teachings::of(&runs.iter().collect::<Vec<_>>(), max_rounds),
            feedback_per_round_s,
            feedback_per_round_by_aspect_s,
            runs,
        }
    }
}

impl E1b {
    pub(crate) fn of(runs: Vec<RunResult>) -> E1b {
        let variants = [true, false]
            .into_iter()
            .map(|stabilize| {
                let setup = ablation_setup(stabilize);
                let teaching = of_setup(&runs, setup)
                    .first()
                    .map(|r| (*r).clone())
                    .expect("the teaching");
                Ablated {
                    stabilize,
                    teaching,
                    unperturbed: Executions::of(&of_setups_starting(
                        &runs,
                        &unperturbed_setup(stabilize),
                    )),
                    perturbed: Executions::of(&of_setups_starting(
                        &runs,
                        &perturbed_setup_prefix(stabilize),
                    )),
                }
            })
            .collect();
        E1b { variants, runs }
    }
}

impl E2 {
    pub(crate) fn of(runs: Vec<RunResult>, max_rounds: usize) -> E2 {
        let variants = E2_VARIANTS
            .iter()
            .map(|(variant, _)| {
                let rs = of_setup(&runs, &e2_moved_setup(variant));
                let speedup = Spread::of(rs.iter().map(|r| r.speedup));
                (variant.to_string(), Teachings::of(&rs, max_rounds), speedup)
            })
            .collect();
        E2 { variants, runs }
    }
}

impl E3 {
    pub(crate) fn of(runs: Vec<RunResult>, max_rounds: usize) -> E3 {
        let teachings = |setup: String| Teachings::of(&of_setup(&runs, &setup), max_rounds);
        let objects = (0..TABLE2.len())
            .map(|i| (TABLE2[i].0.to_string(), teachings(e3_setup(i))))
            .collect();
        let adapted = (1..TABLE2.len())
            .map(|i| {
                let rs = teachings(e3_adapted_setup(i));
                (TABLE2[i].0.to_string(), rs)
            })
            .collect();
        E3 {
            objects,
            adapted,
            runs,
        }
    }
}

impl E4 {
    /// `all`: the teaching, then one execution at each of `offsets`.
    pub(crate) fn of(all: Vec<RunResult>, offsets: Vec<[f64; 3]>) -> E4 {
        let (taught, runs) = all.split_first().expect("E4's teaching");
        let outcome = |r: &RunResult| match &r.error {
            Some(_) => "unfinished".to_string(),
            None => {
                let o = r.outcomes.keys().next().cloned();
                let o = o.unwrap_or_else(|| "none".into());
                if r.guided > 0 {
                    format!("{o} after guidance")
                } else {
                    o
                }
            }
        };
        let success = |r: &&RunResult| r.success >= 1.0;
        let successes = runs
            .iter()
            .filter(success)
            .filter(|r| r.guided == 0)
            .count();
        let after_guidance = runs.iter().filter(success).filter(|r| r.guided > 0).count();
        E4 {
            taught: taught.clone(),
            positions: offsets.into_iter().zip(runs.iter().map(outcome)).collect(),
            successes,
            after_guidance,
            failures: runs.len() - successes - after_guidance,
            runs: runs.to_vec(),
        }
    }
}

impl E5 {
    /// `people`: each participant's name and the trial they prefer.
    pub(crate) fn of(runs: Vec<RunResult>, people: &[(String, &str)], budget_s: f64) -> E5 {
        let trials = [false, true]
            .into_iter()
            .map(|fast| {
                let name = study_trial(fast);
                let rs = of_setups_starting(&runs, name);
                let succeeded =
                    |r: &&&RunResult| r.success >= 1.0 && r.execution_s <= STUDY_TARGET_S;
                // The run of participant P in trial T is set-up `T-P`.
                let prefers_it = |r: &&&RunResult| {
                    people
                        .iter()
                        .any(|(who, p)| *p == name && setup(r) == study_setup(name, who))
                };
                StudyTrial {
                    name: name.to_string(),
                    teachings: Teachings::of(&rs, STUDY_MAX_ROUNDS),
                    successes: rs.iter().filter(succeeded).count(),
                    preferred_by: people.iter().filter(|(_, p)| *p == name).count(),
                    successes_preferring: rs.iter().filter(prefers_it).filter(succeeded).count(),
                }
            })
            .collect();
        E5 {
            participants: people.len(),
            budget_s,
            trials,
            runs,
        }
    }
}

impl E6 {
    pub(crate) fn of(runs: Vec<RunResult>, max_rounds: usize) -> E6 {
        let names = scenarios::delays();
        let cells = groups(&runs)
            .into_iter()
            .map(|(setup, rs)| {
                // delay-<d>-anticipation-<bool>
                let mut parts = setup.split('-');
                let d: usize = parts.nth(1).and_then(|d| d.parse().ok()).unwrap_or(0);
                let on = setup.ends_with("true");
                (names[d].0.to_string(), on, Teachings::of(&rs, max_rounds))
            })
            .collect();
        E6 { cells, runs }
    }
}

impl HeldOut {
    /// `runs`: one teaching of each of `scenarios` (their descriptions), in order.
    pub(crate) fn of(
        runs: Vec<RunResult>,
        seed: u64,
        range: HeldOutRange,
        scenarios: Vec<String>,
        max_rounds: usize,
    ) -> HeldOut {
        let short = |r: &RunResult| r.success < crate::teachings::SUCCESS_TARGET;
        let off_target = runs
            .iter()
            .zip(&scenarios)
            .filter(|(r, _)| short(r))
            .map(|(_, d)| d.clone())
            .collect();
        let off_target_by_short_delays = runs
            .iter()
            .filter(|r| short(r) && r.lost_only_to_short_delays())
            .count();
        HeldOut {
            seed,
            range,
            teachings: Teachings::of(&runs.iter().collect::<Vec<_>>(), max_rounds),
            scenarios,
            off_target,
            off_target_by_short_delays,
            runs,
        }
    }
}
