//! Which teachings each experiment runs, and which executions of taught policies follow them.

use crate::options::{ExperimentId, HELD_OUT_SEED, Options};
use crate::runner::Run;
use crate::scenarios::{self, HeldOutRange, TABLE2};
use fluentpick_demo::flow::DemoOptions;
use std::path::{Path, PathBuf};

/// E5's round limit: never reached, the time budget ends the teaching.
pub(crate) const STUDY_MAX_ROUNDS: usize = 1000;

/// How far the perturbed executions of E1b start from the taught start (m), horizontally,
/// in directions spread evenly round it.
pub const E1B_PERTURBATION_M: f64 = 0.05;

/// The set-up of a run's label `<experiment>/<set-up>/seed-<n>` (as `plan` makes them).
pub(crate) fn setup_of(label: &str) -> &str {
    label.split('/').nth(1).unwrap_or("")
}

/// Each experiment's teachings, labelled `<experiment>/<set-up>/seed-<n>`.
pub(crate) fn plan(opts: &Options) -> anyhow::Result<Vec<(ExperimentId, Run)>> {
    let mut runs = Vec::new();
    let seeds = || (0..opts.reps() as u64).map(|k| opts.seed + k);
    let mut add = |id: ExperimentId, setup: &str, demo: DemoOptions| {
        let seed = demo.seed.unwrap_or(0);
        runs.push((id, Run::new(format!("{id:?}/{setup}/seed-{seed}"), demo)));
    };
    for &id in &opts.only {
        match id {
            ExperimentId::E1 => {
                for s in seeds() {
                    add(id, "grocery", opts.demo(scenarios::grocery(), s));
                }
            }
            ExperimentId::E1b => {
                // The two teachings; their executions come after them (`e1b_executions`).
                for stabilize in [true, false] {
                    let mut demo = opts.demo(scenarios::grocery(), opts.seed);
                    demo.stabilize = stabilize;
                    add(id, ablation_setup(stabilize), demo);
                }
            }
            ExperimentId::E5 => {
                let people =
                    crate::teachers::participants(opts.participants(), opts.seed, &opts.teacher);
                for (i, p) in people.into_iter().enumerate() {
                    for fast in [false, true] {
                        let mut demo = opts.demo(scenarios::grocery(), opts.seed + i as u64);
                        demo.temperament = p.in_trial(study_trial(fast));
                        demo.autonomous_runs = 1;
                        demo.max_rounds = STUDY_MAX_ROUNDS;
                        demo.teaching_budget_s = Some(opts.study_budget_s());
                        demo.time_limit_s = opts.study_budget_s() + 120.0;
                        if fast {
                            // T2: a fast demonstration, the attractor unbounded, no γ.
                            demo.temperament.demo_speed *= crate::teachers::FAST_DEMO;
                            demo.correction_style =
                                Some(fluentpick_attractor::CorrectionStyle::AttractorOnly);
                        }
                        add(id, &study_setup(study_trial(fast), &p.name), demo);
                    }
                }
            }
            ExperimentId::E2 => {
                // One demonstration each, no teaching; the corrections for the moved object
                // come after them (`e2_adaptations`).
                for (variant, style) in E2_VARIANTS {
                    for s in seeds() {
                        let mut demo = opts.demo(scenarios::grocery(), s);
                        demo.correction_style = Some(style);
                        demo.teaching_budget_s = Some(0.0);
                        demo.autonomous_runs = 0;
                        add(id, &format!("demonstration-{variant}"), demo);
                    }
                }
            }
            ExperimentId::E4 => {
                // The teaching; its executions elsewhere come after it (`e4_executions`).
                add(id, "grocery", opts.demo(scenarios::grocery(), opts.seed));
            }
            ExperimentId::E3 => {
                for i in 0..TABLE2.len() {
                    for s in seeds() {
                        add(id, &e3_setup(i), opts.demo(scenarios::table2(i)?, s));
                    }
                }
            }
            ExperimentId::E6 => {
                // Quick: the paper's delay and the slower one.
                let chosen: &[usize] = if opts.quick { &[0, 2] } else { &[0, 1, 2] };
                let delays = scenarios::delays();
                for &d in chosen {
                    let delay = &delays[d].1;
                    for anticipation in [false, true] {
                        for s in seeds() {
                            let mut scenario = scenarios::grocery();
                            scenario.gripper_delay = delay.clone();
                            let mut demo = opts.demo(scenario, s);
                            demo.anticipation = anticipation;
                            let setup = format!("delay-{d}-anticipation-{anticipation}");
                            add(id, &setup, demo);
                        }
                    }
                }
            }
            ExperimentId::H => {
                let set = scenarios::held_out(
                    opts.held_out(),
                    held_out_seed(opts),
                    held_out_range(opts),
                )?;
                for (i, (_, scenario)) in set.into_iter().enumerate() {
                    // One teaching per scenario: the set is the repetition.
                    let seed = opts.seed + i as u64;
                    add(id, &format!("scenario-{i}"), opts.demo(scenario, seed));
                }
            }
        }
    }
    Ok(runs)
}

/// The paper's ranges of the object's new positions, from where it was taught (m): x, y, z.
/// z is not varied here (0): the simulated table has nothing to stand the object on.
pub const E4_RANGES: [(f64, f64); 3] = [(-0.26, 0.02), (-0.30, 0.28), (0.0, 0.0)];

/// E4's positions, drawn from `seed` in [`E4_RANGES`], kept on the table.
pub(crate) fn e4_offsets(n: usize, seed: u64) -> Vec<[f64; 3]> {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let taught = scenarios::grocery();
    let (table, at) = (&taught.table, taught.objects[0].position);
    let mut out = Vec::with_capacity(n);
    while out.len() < n {
        let d: [f64; 3] =
            E4_RANGES.map(|(lo, hi)| if hi > lo { rng.gen_range(lo..=hi) } else { lo });
        let (x, y) = (at[0] + d[0], at[1] + d[1]);
        if (table.x[0] + 0.05..=table.x[1] - 0.05).contains(&x)
            && (table.y[0] + 0.05..=table.y[1] - 0.05).contains(&y)
        {
            out.push(d);
        }
    }
    out
}

/// Where the grocery demonstration passed, relative to the object and the goal: where the
/// person guides a robot the policies are unsure about.
fn e4_guide_back(
    teacher: &fluentpick_demo::person::Temperament,
) -> fluentpick_demo::person::GuideBack {
    let taught = scenarios::grocery();
    let scene =
        fluentpick_demo::flow::scene_of(&taught, &Default::default()).expect("the grocery scene");
    fluentpick_demo::person::GuideBack::of_demonstration(&scene, teacher)
}

/// One hands-off execution of the policies in `taught` with the object at each of E4's
/// positions, the person guiding it back where it stops for uncertainty.
pub(crate) fn e4_executions(opts: &Options, taught: &Path) -> Vec<(ExperimentId, Run)> {
    e4_offsets(opts.positions(), opts.seed)
        .into_iter()
        .enumerate()
        .map(|(i, d)| {
            let mut scenario = scenarios::grocery();
            for (p, d) in scenario.objects[0].position.iter_mut().zip(d) {
                *p += d;
            }
            let mut demo = opts.demo(scenario, opts.seed);
            demo.autonomous_runs = 1;
            demo.taught = Some(taught.to_path_buf());
            demo.guide_back = Some(e4_guide_back(&opts.teacher));
            (
                ExperimentId::E4,
                Run::new(format!("E4/position-{i}/seed-{}", opts.seed), demo),
            )
        })
        .collect()
}

/// E2's variants: the DMP baseline with τ adaptation, and MUDS with γ (V1) and with the
/// attractor alone (V2).
pub const E2_VARIANTS: [(&str, fluentpick_attractor::CorrectionStyle); 3] = [
    ("DMP", fluentpick_attractor::CorrectionStyle::Dmp),
    ("V1", fluentpick_attractor::CorrectionStyle::GammaBounded),
    ("V2", fluentpick_attractor::CorrectionStyle::AttractorOnly),
];

/// How far E2 moves the object across the demonstrated approach (m): the paper's 7 cm.
pub const E2_SHIFT_M: f64 = 0.07;

/// E3's set-up name of Table II's object `i`.
pub(crate) fn e3_setup(i: usize) -> String {
    TABLE2[i].0.replace(' ', "-")
}

/// E3's set-up of Table II's object `i` corrected from the source object's policies.
pub(crate) fn e3_adapted_setup(i: usize) -> String {
    format!("{}-adapted", e3_setup(i))
}

/// E2's set-up of `variant` corrected for the moved object.
pub(crate) fn e2_moved_setup(variant: &str) -> String {
    format!("{variant}-moved")
}

pub(crate) fn study_trial(fast: bool) -> &'static str {
    if fast { "T2" } else { "T1" }
}

/// E5's set-up of participant `who` in `trial`.
pub(crate) fn study_setup(trial: &str, who: &str) -> String {
    format!("{trial}-{who}")
}

pub(crate) fn ablation_setup(stabilize: bool) -> &'static str {
    if stabilize { "with-um" } else { "without-um" }
}

/// E1b's executions of a policy from the taught start, and (followed by their number) from
/// the perturbed ones.
pub(crate) fn unperturbed_setup(stabilize: bool) -> String {
    format!("{}-unperturbed", ablation_setup(stabilize))
}

pub(crate) fn perturbed_setup_prefix(stabilize: bool) -> String {
    format!("{}-perturbed-", ablation_setup(stabilize))
}

/// E1b's executions of each taught policy (`taught(stabilize)` gives the teaching's run
/// directory): from the taught start, and from starts moved round it.
pub(crate) fn e1b_executions(
    opts: &Options,
    taught: impl Fn(bool) -> PathBuf,
) -> Vec<(ExperimentId, Run)> {
    let n = opts.ablation_executions();
    let mut out = Vec::new();
    for stabilize in [true, false] {
        let dir = taught(stabilize);
        let run = |label: String, scenario, runs, stay_put| {
            let mut demo = opts.demo(scenario, opts.seed);
            demo.stabilize = stabilize;
            demo.autonomous_runs = runs;
            demo.taught = Some(dir.join("policies"));
            demo.stay_put = stay_put;
            let mut r = Run::new(label, demo);
            r.reference = Some(dir.join("demo.lcmlog"));
            (ExperimentId::E1b, r)
        };
        out.push(run(
            format!("E1b/{}/seed-{}", unperturbed_setup(stabilize), opts.seed),
            scenarios::grocery(),
            n,
            false,
        ));
        for k in 0..n {
            let angle = std::f64::consts::TAU * k as f64 / n as f64;
            let mut scenario = scenarios::grocery();
            scenario.robot.start_position[0] += E1B_PERTURBATION_M * angle.cos();
            scenario.robot.start_position[1] += E1B_PERTURBATION_M * angle.sin();
            out.push(run(
                format!(
                    "E1b/{}{k}/seed-{}",
                    perturbed_setup_prefix(stabilize),
                    opts.seed
                ),
                scenario,
                1,
                true,
            ));
        }
    }
    out
}

/// The distinct runs of `planned` (a teaching two experiments share, such as E1's grocery,
/// E3's source object and E6's paper delay without anticipation, runs once: a run is a
/// function of its options), and for each planned run the index of its distinct one.
pub(crate) fn unique_runs(planned: &[(ExperimentId, Run)]) -> (Vec<Run>, Vec<usize>) {
    let mut runs: Vec<Run> = Vec::new();
    let mut index = Vec::with_capacity(planned.len());
    for (_, r) in planned {
        match runs.iter().position(|u| same_teaching(&u.opts, &r.opts)) {
            Some(i) => {
                runs[i].keep_log |= r.keep_log;
                index.push(i);
            }
            None => {
                index.push(runs.len());
                runs.push(r.clone());
            }
        }
    }
    (runs, index)
}

/// Whether two teachings are the same run (every option that reaches the flow).
fn same_teaching(a: &DemoOptions, b: &DemoOptions) -> bool {
    a.scenario == b.scenario
        && a.seed == b.seed
        && a.max_rounds == b.max_rounds
        && a.autonomous_runs == b.autonomous_runs
        && a.time_limit_s == b.time_limit_s
        && a.anticipation == b.anticipation
        && a.bus_faults == b.bus_faults
        && a.temperament == b.temperament
        && a.taught == b.taught
        && a.stay_put == b.stay_put
        && a.stabilize == b.stabilize
        && a.adapt_from_demo_s == b.adapt_from_demo_s
        && a.correction_style == b.correction_style
        && a.teaching_budget_s == b.teaching_budget_s
        && a.guide_back == b.guide_back
        && a.object_frame_at == b.object_frame_at
}

/// The range the held-out set is drawn from.
pub(crate) fn held_out_range(opts: &Options) -> HeldOutRange {
    if opts.held_out_wide_starts {
        HeldOutRange::wide_starts()
    } else {
        HeldOutRange::default()
    }
}

pub(crate) fn held_out_seed(opts: &Options) -> u64 {
    opts.held_out_seed.unwrap_or(HELD_OUT_SEED)
}

/// Table II's other objects, each corrected from the policies the source object's teaching
/// of the same seed left (`taught(setup, seed)`: that teaching's run directory and demo time),
/// without a new demonstration.
pub(crate) fn e3_adaptations(
    opts: &Options,
    taught: impl Fn(&str, u64) -> (PathBuf, f64),
) -> anyhow::Result<Vec<(ExperimentId, Run)>> {
    let mut out = Vec::new();
    for k in 0..opts.reps() as u64 {
        let seed = opts.seed + k;
        let (dir, demo_s) = taught(&e3_setup(0), seed);
        for i in 1..TABLE2.len() {
            let mut demo = opts.demo(scenarios::table2(i)?, seed);
            demo.taught = Some(dir.join("policies"));
            demo.adapt_from_demo_s = Some(demo_s);
            out.push((
                ExperimentId::E3,
                Run::new(format!("E3/{}/seed-{seed}", e3_adapted_setup(i)), demo),
            ));
        }
    }
    Ok(out)
}

/// E2's teachings: each variant's demonstration (`taught(setup, seed)`: its run directory and
/// demo time) corrected for the object moved across its approach.
pub(crate) fn e2_adaptations(
    opts: &Options,
    taught: impl Fn(&str, u64) -> (PathBuf, f64),
) -> Vec<(ExperimentId, Run)> {
    let mut out = Vec::new();
    for (variant, style) in E2_VARIANTS {
        for k in 0..opts.reps() as u64 {
            let seed = opts.seed + k;
            let (dir, demo_s) = taught(&format!("demonstration-{variant}"), seed);
            // The object frame stays where it was demonstrated, so the motion itself must be
            // reshaped.
            let demonstrated = scenarios::grocery();
            let mut moved = demonstrated.clone();
            moved.objects[0].position[1] += E2_SHIFT_M;
            let mut demo = opts.demo(moved, seed);
            demo.taught = Some(dir.join("policies"));
            demo.adapt_from_demo_s = Some(demo_s);
            demo.correction_style = Some(style);
            demo.object_frame_at = Some(glam::DVec3::from_array(demonstrated.objects[0].position));
            out.push((
                ExperimentId::E2,
                Run::new(format!("E2/{}/seed-{seed}", e2_moved_setup(variant)), demo),
            ));
        }
    }
    out
}
