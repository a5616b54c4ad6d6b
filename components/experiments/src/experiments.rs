//! Which teachings each experiment runs, and what it makes of them.

use crate::runner::{Run, RunResult, run_all};
use crate::scenarios::{self, HeldOutRange, TABLE2};
use crate::stats::Spread;
use crate::teachings::Teachings;
use fluentpick_demo::flow::DemoOptions;
use serde::Serialize;
use std::path::PathBuf;

/// An experiment of Sec. V (E1–E6) or the held-out set (H).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize)]
pub enum ExperimentId {
    E1,
    E1b,
    E2,
    E3,
    E4,
    E5,
    E6,
    H,
}

impl ExperimentId {
    pub const BUILT: [ExperimentId; 8] = [
        ExperimentId::E1,
        ExperimentId::E1b,
        ExperimentId::E2,
        ExperimentId::E3,
        ExperimentId::E4,
        ExperimentId::E5,
        ExperimentId::E6,
        ExperimentId::H,
    ];

    pub fn parse(name: &str) -> Result<ExperimentId, String> {
        match name.trim().to_ascii_uppercase().as_str() {
            "E1" => Ok(ExperimentId::E1),
            "E1B" => Ok(ExperimentId::E1b),
            "E2" => Ok(ExperimentId::E2),
            "E3" => Ok(ExperimentId::E3),
            "E4" => Ok(ExperimentId::E4),
            "E5" => Ok(ExperimentId::E5),
            "E6" => Ok(ExperimentId::E6),
            "H" => Ok(ExperimentId::H),
            n => Err(format!(
                "{n}: no such experiment (E1, E1b, E2, E3, E4, E5, E6, H)"
            )),
        }
    }
}

/// What to run.
#[derive(Debug, Clone)]
pub struct Options {
    pub only: Vec<ExperimentId>,
    /// Teachings per set-up (default 5, as Table I; quick 2).
    pub reps: Option<usize>,
    /// The first seed; teaching k of a set-up uses seed + k.
    pub seed: u64,
    /// A reduced version of every experiment (fewer teachings, executions and set-ups).
    pub quick: bool,
    pub out: PathBuf,
    pub workers: usize,
    pub keep_logs: bool,
    /// The held-out set's seed (default [`HELD_OUT_SEED`]).
    pub held_out_seed: Option<u64>,
    /// The teacher model of every teaching; E5's participants vary it.
    pub teacher: fluentpick_demo::person::Temperament,
}

/// The held-out set reported by default. The teacher's corrections were developed on other
/// sets (seed 1 000 001 among them); this one was drawn after, and is kept out of tuning.
pub const HELD_OUT_SEED: u64 = 2_000_001;

impl Options {
    pub fn new(out: impl Into<PathBuf>) -> Self {
        Options {
            only: ExperimentId::BUILT.to_vec(),
            reps: None,
            seed: 1,
            quick: false,
            out: out.into(),
            workers: std::thread::available_parallelism().map_or(1, |n| n.get()),
            keep_logs: false,
            held_out_seed: None,
            teacher: fluentpick_demo::person::Temperament::default(),
        }
    }

    fn reps(&self) -> usize {
        self.reps.unwrap_or(if self.quick { 2 } else { 5 })
    }

    fn executions(&self) -> usize {
        if self.quick { 3 } else { 10 }
    }

    fn held_out(&self) -> usize {
        if self.quick { 2 } else { 20 }
    }

    fn positions(&self) -> usize {
        if self.quick { 3 } else { 20 }
    }

    /// E5's participants, and the simulated time each may teach for (s; the paper's 10 min).
    fn participants(&self) -> usize {
        if self.quick { 2 } else { 10 }
    }

    fn study_budget_s(&self) -> f64 {
        if self.quick { 120.0 } else { 600.0 }
    }

    /// E1b's executions of each policy, unperturbed and perturbed (the paper's 20).
    fn ablation_executions(&self) -> usize {
        if self.quick { 3 } else { 20 }
    }

    fn demo(&self, scenario: fluentpick_sim::Scenario, seed: u64) -> DemoOptions {
        let mut d = DemoOptions::new(scenario, "");
        d.seed = Some(seed);
        d.autonomous_runs = self.executions();
        d.temperament = self.teacher.clone();
        d
    }
}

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
    pub variants: Vec<(String, Teachings, crate::stats::Spread)>,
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

/// E5's round limit: never reached, the time budget ends the teaching.
const STUDY_MAX_ROUNDS: usize = 1000;

/// The final execution a study trial must reach, s (the paper's success criterion).
pub const STUDY_TARGET_S: f64 = 4.0;

/// One trial of the simulated user study, over its participants.
#[derive(Debug, Clone, Serialize)]
pub struct StudyTrial {
    pub name: String,
    pub teachings: Teachings,
    /// Participants whose final execution put the object in the goal in at most
    /// [`STUDY_TARGET_S`].
    pub successes: usize,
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
    /// Executions from a start moved by [`E1B_PERTURBATION_M`].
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
    fn of(runs: &[&RunResult]) -> Executions {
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

/// How far the perturbed executions of E1b start from the taught start (m), horizontally,
/// in directions spread evenly round it.
pub const E1B_PERTURBATION_M: f64 = 0.05;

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

/// Each experiment's teachings, labelled `<experiment>/<set-up>/seed-<n>`.
fn plan(opts: &Options) -> anyhow::Result<Vec<(ExperimentId, Run)>> {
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
                        demo.temperament = p.temperament.clone();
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
                        add(id, &format!("{}-{}", study_trial(fast), p.name), demo);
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
                let set =
                    scenarios::held_out(opts.held_out(), held_out_seed(opts), held_out_range())?;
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
fn e4_offsets(n: usize, seed: u64) -> Vec<[f64; 3]> {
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
    let scene = fluentpick_demo::flow::scene_of(&taught).expect("the grocery scene");
    fluentpick_demo::person::GuideBack::of_demonstration(&scene, teacher)
}

/// One hands-off execution of the policies in `taught` with the object at each of E4's
/// positions, the person guiding it back where it stops for uncertainty.
fn e4_executions(opts: &Options, taught: &std::path::Path) -> Vec<(ExperimentId, Run)> {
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
fn e3_setup(i: usize) -> String {
    TABLE2[i].0.replace(' ', "-")
}

fn study_trial(fast: bool) -> &'static str {
    if fast { "T2" } else { "T1" }
}

fn ablation_setup(stabilize: bool) -> &'static str {
    if stabilize { "with-um" } else { "without-um" }
}

/// E1b's executions of each taught policy (`taught(stabilize)` gives the teaching's run
/// directory): from the taught start, and from starts moved round it.
fn e1b_executions(
    opts: &Options,
    taught: impl Fn(bool) -> std::path::PathBuf,
) -> Vec<(ExperimentId, Run)> {
    let n = opts.ablation_executions();
    let mut out = Vec::new();
    for stabilize in [true, false] {
        let dir = taught(stabilize);
        let setup = ablation_setup(stabilize);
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
            format!("E1b/{setup}-unperturbed/seed-{}", opts.seed),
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
                format!("E1b/{setup}-perturbed-{k}/seed-{}", opts.seed),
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
fn unique_runs(planned: &[(ExperimentId, Run)]) -> (Vec<Run>, Vec<usize>) {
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

/// The range every held-out set is drawn from.
fn held_out_range() -> HeldOutRange {
    HeldOutRange::default()
}

fn held_out_seed(opts: &Options) -> u64 {
    opts.held_out_seed.unwrap_or(HELD_OUT_SEED)
}

/// Runs the chosen experiments; `progress(done, total, result)` after each teaching.
pub fn run(
    opts: &Options,
    progress: &(dyn Fn(usize, usize, &RunResult) + Sync),
) -> anyhow::Result<Report> {
    let started = std::time::Instant::now();
    let dir = opts.out.join("runs");
    let mut planned = plan(opts)?;
    // E1b's executions read its teachings' demonstrations from their logs.
    for (id, r) in &mut planned {
        r.keep_log |= *id == ExperimentId::E1b;
    }
    let wants_e4 = opts.only.contains(&ExperimentId::E4);
    let wants_e1b = opts.only.contains(&ExperimentId::E1b);
    let done = std::sync::atomic::AtomicUsize::new(0);
    let report = |r: &RunResult, total: usize| {
        let n = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
        progress(n, total, r);
    };
    // Teachings first, then the executions of taught policies (E4), which need them.
    let (mut runs, mut index) = unique_runs(&planned);
    let total = runs.len()
        + if wants_e4 { opts.positions() } else { 0 }
        + if wants_e1b {
            2 * (1 + opts.ablation_executions())
        } else {
            0
        }
        + if opts.only.contains(&ExperimentId::E3) {
            opts.reps() * (TABLE2.len() - 1)
        } else {
            0
        }
        + if opts.only.contains(&ExperimentId::E2) {
            opts.reps() * E2_VARIANTS.len()
        } else {
            0
        };
    let mut unique = run_all(&runs, &dir, opts.workers, opts.keep_logs, &|r| {
        report(r, total)
    });
    // The run directory of the planned teaching `id`/`setup`.
    // The planned teaching `id`/`setup` (its first seed, or `seed`): its run directory and
    // result.
    let teaching = |id: ExperimentId, setup: &str, seed: Option<u64>| {
        let i = planned
            .iter()
            .position(|(e, r)| {
                *e == id
                    && r.label.split('/').nth(1) == Some(setup)
                    && seed.is_none_or(|s| r.opts.seed == Some(s))
            })
            .expect("the experiment plans its teaching");
        (dir.join(&runs[index[i]].label), unique[index[i]].clone())
    };
    let teaching_dir = |id: ExperimentId, setup: &str| teaching(id, setup, None).0;
    let mut later = Vec::new();
    if wants_e4 {
        later.extend(e4_executions(
            opts,
            &teaching_dir(ExperimentId::E4, "grocery").join("policies"),
        ));
    }
    if opts.only.contains(&ExperimentId::E3) {
        for k in 0..opts.reps() as u64 {
            let seed = opts.seed + k;
            let (dir, source) = teaching(ExperimentId::E3, &e3_setup(0), Some(seed));
            for i in 1..TABLE2.len() {
                let mut demo = opts.demo(scenarios::table2(i)?, seed);
                demo.taught = Some(dir.join("policies"));
                demo.adapt_from_demo_s = Some(source.demo_s);
                later.push((
                    ExperimentId::E3,
                    Run::new(format!("E3/{}-adapted/seed-{seed}", e3_setup(i)), demo),
                ));
            }
        }
    }
    if opts.only.contains(&ExperimentId::E2) {
        for (variant, style) in E2_VARIANTS {
            for k in 0..opts.reps() as u64 {
                let seed = opts.seed + k;
                let setup = format!("demonstration-{variant}");
                let (dir, source) = teaching(ExperimentId::E2, &setup, Some(seed));
                // The object moved across the approach; the object frame stays where it was
                // demonstrated, so the motion itself must be reshaped.
                let taught = scenarios::grocery();
                let mut moved = taught.clone();
                moved.objects[0].position[1] += E2_SHIFT_M;
                let mut demo = opts.demo(moved, seed);
                demo.taught = Some(dir.join("policies"));
                demo.adapt_from_demo_s = Some(source.demo_s);
                demo.correction_style = Some(style);
                demo.object_frame_at = Some(glam::DVec3::from_array(taught.objects[0].position));
                later.push((
                    ExperimentId::E2,
                    Run::new(format!("E2/{variant}-moved/seed-{seed}"), demo),
                ));
            }
        }
    }
    if wants_e1b {
        later.extend(e1b_executions(opts, |stabilize| {
            teaching_dir(ExperimentId::E1b, ablation_setup(stabilize))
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
    let results: Vec<RunResult> = planned
        .iter()
        .zip(&index)
        .map(|((_, run), &i)| RunResult {
            label: run.label.clone(),
            ..unique[i].clone()
        })
        .collect();
    let max_rounds = runs.first().map_or(25, |r| r.opts.max_rounds);
    let of = |id: ExperimentId| -> Vec<RunResult> {
        planned
            .iter()
            .zip(&results)
            .filter(|((e, _), _)| *e == id)
            .map(|(_, r)| r.clone())
            .collect()
    };
    let setup = |r: &RunResult| r.label.split('/').nth(1).unwrap_or("").to_string();
    let e1b = wants_e1b.then(|| {
        let runs = of(ExperimentId::E1b);
        let variants = [true, false]
            .into_iter()
            .map(|stabilize| {
                let setup = ablation_setup(stabilize);
                let teaching = runs
                    .iter()
                    .find(|r| r.label.split('/').nth(1) == Some(setup))
                    .cloned()
                    .expect("the teaching");
                let pick = |prefix: String| -> Vec<&RunResult> {
                    runs.iter()
                        .filter(|r| {
                            r.label
                                .split('/')
                                .nth(1)
                                .is_some_and(|s| s.starts_with(&prefix))
                        })
                        .collect()
                };
                Ablated {
                    stabilize,
                    teaching,
                    unperturbed: Executions::of(&pick(format!("{setup}-unperturbed"))),
                    perturbed: Executions::of(&pick(format!("{setup}-perturbed-"))),
                }
            })
            .collect();
        E1b { variants, runs }
    });
    let e4 = wants_e4.then(|| {
        let all = of(ExperimentId::E4);
        let (taught, runs) = all.split_first().expect("E4's teaching");
        let offsets = e4_offsets(opts.positions(), opts.seed);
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
    });
    let groups = |rs: &[RunResult]| -> Vec<(String, Vec<RunResult>)> {
        let mut g: Vec<(String, Vec<RunResult>)> = Vec::new();
        for r in rs {
            match g.iter_mut().find(|(s, _)| *s == setup(r)) {
                Some((_, v)) => v.push(r.clone()),
                None => g.push((setup(r), vec![r.clone()])),
            }
        }
        g
    };
    let teachings = |rs: &[RunResult]| Teachings::of(&rs.iter().collect::<Vec<_>>(), max_rounds);
    let wanted = |id| opts.only.contains(&id);

    let e1 = wanted(ExperimentId::E1).then(|| {
        let runs = of(ExperimentId::E1);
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
            teachings: teachings(&runs),
            feedback_per_round_s,
            feedback_per_round_by_aspect_s,
            runs,
        }
    });
    let e2 = wanted(ExperimentId::E2).then(|| {
        let runs = of(ExperimentId::E2);
        let variants = E2_VARIANTS
            .iter()
            .map(|(variant, _)| {
                let moved = format!("{variant}-moved");
                let rs: Vec<RunResult> = runs
                    .iter()
                    .filter(|r| r.label.split('/').nth(1) == Some(moved.as_str()))
                    .cloned()
                    .collect();
                let speedup = crate::stats::Spread::of(rs.iter().map(|r| r.speedup));
                (variant.to_string(), teachings(&rs), speedup)
            })
            .collect();
        E2 { variants, runs }
    });
    let e3 = wanted(ExperimentId::E3).then(|| {
        let runs = of(ExperimentId::E3);
        let of_setup = |setup: String| -> Vec<RunResult> {
            runs.iter()
                .filter(|r| r.label.split('/').nth(1) == Some(setup.as_str()))
                .cloned()
                .collect()
        };
        let objects = (0..TABLE2.len())
            .map(|i| (TABLE2[i].0.to_string(), teachings(&of_setup(e3_setup(i)))))
            .collect();
        let adapted = (1..TABLE2.len())
            .map(|i| {
                let rs = of_setup(format!("{}-adapted", e3_setup(i)));
                (TABLE2[i].0.to_string(), teachings(&rs))
            })
            .collect();
        E3 {
            objects,
            adapted,
            runs,
        }
    });
    let e5 = wanted(ExperimentId::E5).then(|| {
        let runs = of(ExperimentId::E5);
        let trials = [false, true]
            .into_iter()
            .map(|fast| {
                let name = study_trial(fast);
                let rs: Vec<RunResult> = runs
                    .iter()
                    .filter(|r| {
                        r.label
                            .split('/')
                            .nth(1)
                            .is_some_and(|s| s.starts_with(name))
                    })
                    .cloned()
                    .collect();
                let successes = rs
                    .iter()
                    .filter(|r| r.success >= 1.0 && r.execution_s <= STUDY_TARGET_S)
                    .count();
                StudyTrial {
                    name: name.to_string(),
                    teachings: Teachings::of(&rs.iter().collect::<Vec<_>>(), STUDY_MAX_ROUNDS),
                    successes,
                }
            })
            .collect();
        E5 {
            participants: opts.participants(),
            budget_s: opts.study_budget_s(),
            trials,
            runs,
        }
    });
    let e6 = wanted(ExperimentId::E6).then(|| {
        let runs = of(ExperimentId::E6);
        let names = scenarios::delays();
        let cells = groups(&runs)
            .into_iter()
            .map(|(setup, rs)| {
                // delay-<d>-anticipation-<bool>
                let mut parts = setup.split('-');
                let d: usize = parts.nth(1).and_then(|d| d.parse().ok()).unwrap_or(0);
                let on = setup.ends_with("true");
                (names[d].0.to_string(), on, teachings(&rs))
            })
            .collect();
        E6 { cells, runs }
    });
    let held_out = if wanted(ExperimentId::H) {
        let runs = of(ExperimentId::H);
        let set = scenarios::held_out(opts.held_out(), held_out_seed(opts), held_out_range())?;
        let scenarios: Vec<String> = set.into_iter().map(|(d, _)| d).collect();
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
        Some(HeldOut {
            seed: held_out_seed(opts),
            range: held_out_range(),
            teachings: teachings(&runs),
            scenarios,
            off_target,
            off_target_by_short_delays,
            runs,
        })
    } else {
        None
    };
    Ok(Report {
        seed: opts.seed,
        quick: opts.quick,
        reps: opts.reps(),
        executions: opts.executions(),
        max_rounds,
        wall_s: started.elapsed().as_secs_f64(),
        e1,
        e1b,
        e2,
        e3,
        e4,
        e5,
        e6,
        held_out,
    })
}
