//! `fluentpick bench policy`: the cost of one MUDS control step (all GPs of a policy: Δx mean,
//! variance and gradient, γ, width and orientation by minimum-uncertainty inference) and of the
//! hyper-parameter fit with 20 restarts, on the data set shared with scripts/gp_reference.py.

use fluentpick_policy::bench_data;

#[derive(Debug, clap::Args)]
pub struct BenchPolicyArgs {
    /// Training-set sizes (default 110, 300, 1000, 2000).
    #[arg(long, value_delimiter = ',')]
    points: Vec<usize>,
    /// One JSON line per size: {"points", "step_ns", "fit_ms"}.
    #[arg(long)]
    json: bool,
    /// Skip the fit (it takes seconds at N = 2000).
    #[arg(long)]
    no_fit: bool,
}

pub fn run(args: BenchPolicyArgs) -> anyhow::Result<()> {
    let sizes = if args.points.is_empty() {
        vec![110, 300, 1000, 2000]
    } else {
        args.points.clone()
    };
    for &n in &sizes {
        anyhow::ensure!(n >= 2, "--points must be at least 2");
        let m = bench_data::measure(n, !args.no_fit)?;
        let (step_ns, fit_ms, lml) = (m.step_ns, m.fit_ms, m.lml);
        if args.json {
            println!(
                "{}",
                serde_json::json!({"points": n, "step_ns": step_ns, "fit_ms": fit_ms, "lml": lml})
            );
        } else {
            let fit = fit_ms.map_or("   (skipped)".to_string(), |f| format!("{f:10.1} ms"));
            println!(
                "N={n:5}  step {:9.2} us   fit(20 restarts) {fit}   lml {lml:?}",
                step_ns / 1e3
            );
        }
    }
    Ok(())
}
