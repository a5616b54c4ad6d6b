//! The run: the teachings of every chosen experiment, then the runs that start from the
//! policies they taught, then each experiment's table.

use crate::options::{ExperimentId, Options};
use crate::plan::{self, E2_VARIANTS, ablation_setup, held_out_range, held_out_seed};
use crate::runner::{RunResult, run_all};
use crate::scenarios::{self, TABLE2};
use crate::tables::{E1, E1b, E2, E3, E4, E5, E6, HeldOut, Report};

/// Runs the chosen experiments; `progress(done, total, result)` after each teaching.
pub fn run(
    opts: &Options,
    progress: &(dyn Fn(usize, usize, &RunResult) + Sync),
) -> anyhow::Result<Report> {
    let started = std::time::Instant::now();
    let dir = opts.out.join("runs");
    let wanted = |id| opts.only.contains(&id);
    let mut planned = plan::plan(opts)?;
    // E1b's executions read its teachings' demonstrations from their logs.
    for (id, r) in &mut planned {
        r.keep_log |= *id == ExperimentId::E1b;
    }
    let done = std::sync::atomic::AtomicUsize::new(0);
    let report = |r: &RunResult, total: usize| {
        let n = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
        progress(n, total, r);
    };
    // Teachings first, then the executions of taught policies, which need them.
    let (mut runs, mut index) = plan::unique_runs(&planned);
    let total = runs.len()
        + if wanted(ExperimentId::E4) {
            opts.positions()
        } else {
            0
        }
        + if wanted(ExperimentId::E1b) {
            2 * (1 + opts.ablation_executions())
        } else {
            0
        }
        + if wanted(ExperimentId::E3) {
            opts.reps() * (TABLE2.len() - 1)
        } else {
            0
        }
        + if wanted(ExperimentId::E2) {
            opts.reps() * E2_VARIANTS.len()
        } else {
            0
        };
    let mut unique = run_all(&runs, &dir, opts.workers, opts.keep_logs, &|r| {
        report(r, total)
    });
    // The planned teaching `id`/`setup` (its first seed, or `seed`): its run directory and
    // result.
    let teaching = |id: ExperimentId, setup: &str, seed: Option<u64>| {
        let i = planned
            .iter()
            .position(|(e, r)| {
                *e == id
                    && plan::setup_of(&r.label) == setup
                    && seed.is_none_or(|s| r.opts.seed == Some(s))
            })
            .expect("the experiment plans its teaching");
        (dir.join(&runs[index[i]].label), unique[index[i]].clone())
    };
    let taught_by = |id: ExperimentId| {
        move |setup: &str, seed: u64| {
            let (dir, source) = teaching(id, setup, Some(seed));
            (dir, source.demo_s)
        }
    };
    let mut later = Vec::new();
    if wanted(ExperimentId::E4) {
        let (taught, _) = teaching(ExperimentId::E4, "grocery", None);
        later.extend(plan::e4_executions(opts, &taught.join("policies")));
    }
    if wanted(ExperimentId::E3) {
        later.extend(plan::e3_adaptations(opts, taught_by(ExperimentId::E3))?);
    }
    if wanted(ExperimentId::E2) {
        later.extend(plan::e2_adaptations(opts, taught_by(ExperimentId::E2)));
    }
    if wanted(ExperimentId::E1b) {
        later.extend(plan::e1b_executions(opts, |stabilize| {
            teaching(ExperimentId::E1b, ablation_setup(stabilize), None).0
        }));
    }
    if !later.is_empty() {
        let first = runs.len();
        runs.extend(later.iter().map(|(_, r)| r.clone()));
        index.extend(first..runs.len());
        unique.extend(run_all(
            &runs[first..],
            &dir,
            opts.workers,
            opts.keep_logs,
            &|r| report(r, total),
        ));
        planned.extend(later);
    }
    let max_rounds = runs.first().map_or(25, |r| r.opts.max_rounds);
    // Each planned run's result under its own label (a shared teaching ran once).
    let results: Vec<RunResult> = planned
        .iter()
        .zip(&index)
        .map(|((_, run), &i)| RunResult {
            label: run.label.clone(),
            ..unique[i].clone()
        })
        .collect();
    let of = |id: ExperimentId| -> Option<Vec<RunResult>> {
        wanted(id).then(|| {
            planned
                .iter()
                .zip(&results)
                .filter(|((e, _), _)| *e == id)
                .map(|(_, r)| r.clone())
                .collect()
        })
    };
    let held_out = match of(ExperimentId::H) {
        Some(runs) => {
            let set =
                scenarios::held_out(opts.held_out(), held_out_seed(opts), held_out_range(opts))?;
            let described = set.into_iter().map(|(d, _)| d).collect();
            Some(HeldOut::of(
                runs,
                held_out_seed(opts),
                held_out_range(opts),
                described,
                max_rounds,
            ))
        }
        None => None,
    };
    Ok(Report {
        seed: opts.seed,
        quick: opts.quick,
        reps: opts.reps(),
        executions: opts.executions(),
        max_rounds,
        wall_s: started.elapsed().as_secs_f64(),
        e1: of(ExperimentId::E1).map(|r| E1::of(r, max_rounds)),
        e1b: of(ExperimentId::E1b).map(E1b::of),
        e2: of(ExperimentId::E2).map(|r| E2::of(r, max_rounds)),
        e3: of(ExperimentId::E3).map(|r| E3::of(r, max_rounds)),
        e4: of(ExperimentId::E4).map(|r| E4::of(r, plan::e4_offsets(opts.positions(), opts.seed))),
        e5: of(ExperimentId::E5).map(|r| {
            let people: Vec<(String, &str)> =
                crate::teachers::participants(opts.participants(), opts.seed, &opts.teacher)
                    .into_iter()
                    .map(|p| (p.name, p.prefers))
                    .collect();
            E5::of(r, &people, opts.study_budget_s())
        }),
        e6: of(ExperimentId::E6).map(|r| E6::of(r, max_rounds)),
        held_out,
    })
}
