//! `fluentpick demo`: the whole teaching flow of the paper in lockstep simulation, with a
//! scripted teacher; prints the Table I summary and writes the log, the policies and pictures.

use anyhow::{Context, Result};
use fluentpick_demo::flow::{DemoOptions, Summary, run_demo};
use fluentpick_demo::person::RoundRecord;
use std::io::Write;
use std::path::PathBuf;

#[derive(Debug, clap::Args)]
pub struct DemoArgs {
    /// Scenario TOML (default: the built-in grocery re-shelving scenario).
    #[arg(long)]
    pub scenario: Option<PathBuf>,
    /// Seed of the run (gripper delays, policy fit); default: the scenario's.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Where the log, the policies and the pictures go.
    #[arg(long, default_value = "out/demo")]
    pub out: PathBuf,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Also publish every message on this LCM URL (e.g. udpm://239.255.76.67:7667?ttl=0 for lcm-spy).
    #[arg(long)]
    pub lcm_url: Option<String>,
    /// Teaching rounds per demonstration before giving up on the targets (the teacher model's
    /// `restarts` then starts over with a new demonstration).
    #[arg(long, default_value_t = 25)]
    pub max_rounds: usize,
    /// Autonomous executions after the teaching.
    #[arg(long, default_value_t = 10)]
    pub executions: usize,
    /// Send the close command early by the measured gripper delay (fluentpick's addition;
    /// off by default to reproduce the paper).
    #[arg(long)]
    pub anticipate: bool,
    /// Delivery faults on the demo's bus, e.g. `drop=0.05,dup=0.01,reorder=0.01` (each a
    /// probability per received copy; the seed is the run's).
    #[arg(long, value_parser = parse_faults)]
    pub bus_faults: Option<fluentpick_lcm::Faults>,
    /// Execute policies taught before (a policy directory, e.g. out/demo/policies) on the
    /// scenario, with no demonstration and no teaching (unless `--adapt`): only the autonomous
    /// executions.
    #[arg(long, value_name = "DIR")]
    pub taught: Option<PathBuf>,
    /// With `--taught`: first correct the taught policies on this scenario in teaching rounds,
    /// as Table II's adapted rows do (no new demonstration; the targets are the
    /// demonstration's, from the policies' taught times), then the executions.
    #[arg(long, requires = "taught")]
    pub adapt: bool,
    /// The simulated teacher: a teacher model file (default: config/teacher-model.toml's
    /// patient teacher); every key is optional.
    #[arg(long, value_name = "FILE")]
    pub teacher_model: Option<PathBuf>,
}

/// `drop=P,dup=P,reorder=P` as the bus URL's `fault_*` options take them.
fn parse_faults(spec: &str) -> std::result::Result<fluentpick_lcm::Faults, String> {
    let mut query = Vec::new();
    for item in spec.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        let (k, v) = item
            .split_once('=')
            .ok_or_else(|| format!("`{item}`: expected KEY=P"))?;
        if !matches!(k, "drop" | "dup" | "reorder") {
            return Err(format!("`{k}`: expected drop, dup or reorder"));
        }
        query.push(format!("fault_{k}={v}"));
    }
    fluentpick_lcm::Url::parse_with_faults(&format!("memq://?{}", query.join("&")))
        .map(|(_, f)| f)
        .map_err(|e| e.to_string())
}

pub fn run(args: DemoArgs) -> Result<()> {
    let scenario = match &args.scenario {
        Some(path) => fluentpick_sim::Scenario::from_file(path)?,
        None => fluentpick_sim::Scenario::grocery(),
    };
    let mut opts = DemoOptions::new(scenario, &args.out);
    opts.seed = args.seed;
    opts.max_rounds = args.max_rounds;
    opts.autonomous_runs = args.executions;
    opts.anticipation = args.anticipate;
    opts.mirror_url = args.lcm_url.clone();
    opts.taught = args.taught.clone();
    if let (true, Some(dir)) = (args.adapt, &args.taught) {
        opts.adapt_from_demo_s = Some(fluentpick_demo::flow::taught_demo_s(dir)?);
    }
    if let Some(path) = &args.teacher_model {
        opts.temperament = fluentpick_demo::person::Temperament::from_file(path)?;
        fluentpick_demo::flow::teacher_fits_the_attractor(&opts.temperament, &Default::default())
            .with_context(|| path.display().to_string())?;
    }
    if let Some(mut f) = args.bus_faults {
        f.seed = args.seed.unwrap_or(opts.scenario.seed);
        opts.bus_faults = f;
    }
    // Every check of the set-up against the nodes, before anything is said to run.
    let origin = match &args.scenario {
        Some(path) => path.display().to_string(),
        None => format!("scenario {}", opts.scenario.name),
    };
    fluentpick_demo::flow::demo_configs(&opts).with_context(|| origin)?;
    let wall = std::time::Instant::now();
    eprintln!(
        "fluentpick demo: scenario {}, teaching in simulation...",
        opts.scenario.name
    );
    let report = run_demo(&opts, |r: &RoundRecord| {
        let kind = if r.autonomous { "execution" } else { "round" };
        eprintln!(
            "  {kind:>9} {:>2}: {:>5.2} s  feedback {:>4.2} s  {}",
            r.round,
            r.exec_time_s,
            r.feedback_s,
            r.outcome.name()
        );
    })?;
    let wall_s = wall.elapsed().as_secs_f64();
    let s = &report.summary;
    let mut out = std::io::stdout().lock();
    if args.json {
        writeln!(out, "{}", serde_json::to_string(s)?)?;
    } else {
        print_table(&mut out, s)?;
        if s.demonstrations > 1 {
            writeln!(
                out,
                "teacher:  started over at the round limit: {} demonstrations (the demo time is \
                 the last one's; the rounds count every one's)",
                s.demonstrations
            )?;
        }
        let k = &report.picks;
        writeln!(
            out,
            "picks:    the hand kept moving while the fingers closed in {} of {} executions \
             ({}; `fluentpick log picks LOG` tells each)",
            k.on_the_move,
            k.executions,
            k.mean_speed_text()
        )?;
        writeln!(out)?;
        writeln!(
            out,
            "log:      {} ({} events)",
            report.log_path.display(),
            report.log_events
        )?;
        writeln!(out, "policies: {}", report.policy_dir.display())?;
        for p in &report.pictures {
            writeln!(out, "picture:  {}", p.display())?;
        }
        writeln!(
            out,
            "{:.0} s simulated in {:.1} s of wall time ({:.0}x real time; the lockstep loop alone {:.0}x)",
            report.simulated_s,
            wall_s,
            report.simulated_s / wall_s,
            report.simulated_s / report.loop_wall_s
        )?;
    }
    Ok(())
}

fn print_table(out: &mut impl Write, s: &Summary) -> std::io::Result<()> {
    writeln!(
        out,
        "| demo [s] | rounds | feedback [s] | training [s] | execution [s] | speed-up | success |"
    )?;
    writeln!(
        out,
        "|---------:|-------:|-------------:|-------------:|--------------:|---------:|--------:|"
    )?;
    writeln!(
        out,
        "| {:>8.2} | {:>6} | {:>12.2} | {:>12.1} | {:>13.2} | {:>7.2}x | {:>6.0}% |",
        s.demo_time_s,
        s.rounds,
        s.feedback_time_s,
        s.training_time_s,
        s.exec_time_s,
        s.speedup,
        s.success_rate * 100.0
    )
}

#[cfg(test)]
mod tests {
    use super::parse_faults;

    #[test]
    fn bus_faults_parse_as_the_url_options_and_refuse_the_rest() {
        let f = parse_faults("drop=0.05, dup=0.02,reorder=0.01").unwrap();
        assert_eq!((f.drop, f.duplicate, f.reorder), (0.05, 0.02, 0.01));
        assert!(!parse_faults("").unwrap().any());
        for bad in [
            "drop=2",
            "dup=-0.1",
            "drop",
            "loss=0.1",
            "delay=0.1",
            "drop=0.6,dup=0.6",
        ] {
            assert!(parse_faults(bad).is_err(), "{bad}");
        }
    }
}
