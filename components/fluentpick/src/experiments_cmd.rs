//! `fluentpick experiments`: the paper's experiments in lockstep simulation, side by side with
//! its figures (`fluentpick_experiments`); writes REPORT.md and report.json to `--out`.

use anyhow::{Context, Result};
use fluentpick_experiments::{ExperimentId, Options, report, run};
use std::path::PathBuf;

/// Runs the paper's experiments (Sec. V) in simulation: E1 (Table I), E1b (the ablation), E2
/// (the object moved across one demonstration, MUDS V1 and V2), E3
/// (Table II), E4 (new object positions), E5 (a simulated user study), E6 (the gripper
/// anticipation) and H (scenarios held out from tuning).
/// Deterministic for a seed.
#[derive(Debug, clap::Args)]
pub struct ExperimentsArgs {
    /// Comma-separated: E1, E1b, E2, E3, E4, E5, E6, H (default all).
    #[arg(long, value_delimiter = ',', value_parser = ExperimentId::parse)]
    pub only: Option<Vec<ExperimentId>>,
    /// Teachings per set-up (default 5, as Table I; 2 with --quick).
    #[arg(long)]
    pub reps: Option<usize>,
    /// The first seed; teaching k of a set-up uses seed + k.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// A reduced version of every experiment (fewer teachings, executions and set-ups).
    #[arg(long)]
    pub quick: bool,
    /// Where REPORT.md, report.json and the runs' pictures go.
    #[arg(long, default_value = "out/experiments")]
    pub out: PathBuf,
    /// Print the report as one JSON object keyed E1, E1b, E2, E3, E4, E5, E6, H.
    #[arg(long)]
    pub json: bool,
    /// Teachings run at once (default: one per core).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Keep every run's LCM log (tens of MB each) beside its pictures.
    #[arg(long)]
    pub keep_logs: bool,
    /// Draw the held-out scenarios from this seed instead of the reported set's.
    #[arg(long)]
    pub held_out_seed: Option<u64>,
    /// Draw the held-out starts anywhere around the object (from right above it to 60 cm
    /// away, 20-45 cm above the table) instead of 20 cm from it.
    #[arg(long)]
    pub held_out_wide_starts: bool,
    /// The simulated teacher of every teaching (E5's participants vary it): a teacher model
    /// file (default: config/teacher-model.toml).
    #[arg(long, value_name = "FILE")]
    pub teacher_model: Option<PathBuf>,
}

pub fn run_experiments(args: ExperimentsArgs, command: &str) -> Result<()> {
    let mut opts = Options::new(&args.out);
    if let Some(only) = args.only {
        opts.only = only;
    }
    opts.reps = args.reps;
    opts.seed = args.seed;
    opts.quick = args.quick;
    opts.keep_logs = args.keep_logs;
    opts.held_out_seed = args.held_out_seed;
    opts.held_out_wide_starts = args.held_out_wide_starts;
    if let Some(path) = &args.teacher_model {
        opts.teacher = fluentpick_demo::person::Temperament::from_file(path)?;
        fluentpick_demo::flow::teacher_fits_the_attractor(&opts.teacher, &Default::default())
            .with_context(|| path.display().to_string())?;
    }
    if let Some(j) = args.jobs {
        opts.workers = j.max(1);
    }
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    // A bar at a terminal; a line per run for logs and pipes.
    let tty = std::io::IsTerminal::is_terminal(&std::io::stderr());
    let bar = indicatif::ProgressBar::new(0);
    if tty {
        bar.set_style(
            indicatif::ProgressStyle::with_template(
                "{bar:40} {pos}/{len} teachings, {elapsed} {msg}",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
    }
    let report = run(&opts, &|done, total, r| {
        let what = match &r.error {
            Some(e) => format!("did not finish: {e}"),
            None => format!(
                "{} rounds, execution {:.2} s, {:.0} % success",
                r.rounds,
                r.execution_s,
                100.0 * r.success
            ),
        };
        if tty {
            bar.set_length(total as u64);
            bar.set_position(done as u64);
            bar.set_message(r.label.clone());
        } else {
            eprintln!("experiments: [{done}/{total}] {}: {what}", r.label);
        }
    })?;
    bar.finish_and_clear();
    let md = report::markdown(&report, command);
    let md_path = args.out.join("REPORT.md");
    std::fs::write(&md_path, &md).with_context(|| format!("writing {}", md_path.display()))?;
    let json = serde_json::to_string_pretty(&report)?;
    let json_path = args.out.join("report.json");
    std::fs::write(&json_path, &json)
        .with_context(|| format!("writing {}", json_path.display()))?;
    fluentpick_experiments::pictures::write(&report, &args.out)
        .with_context(|| format!("writing the pictures into {}", args.out.display()))?;
    if args.json {
        println!("{}", serde_json::to_string(&report)?);
    } else {
        println!("{md}");
        eprintln!(
            "experiments: {} and {} written ({:.0} s)",
            md_path.display(),
            json_path.display(),
            report.wall_s
        );
    }
    Ok(())
}
