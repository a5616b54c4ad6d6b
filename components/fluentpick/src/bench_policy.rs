//! `fluentpick bench policy`: the cost of one MUDS control step (all GPs of a policy: Δx mean,
//! variance and gradient, γ, width and orientation by minimum-uncertainty inference) and of the
//! hyper-parameter fit with 20 restarts, on the data set shared with scripts/gp_reference.py.

use fluentpick_policy::glam::{DQuat, DVec3};
use fluentpick_policy::nalgebra::DMatrix;
use fluentpick_policy::{FitOptions, Hyper, bench_data, fit};
use std::hint::black_box;
use std::time::Instant;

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

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

pub fn run(args: BenchPolicyArgs) -> anyhow::Result<()> {
    let sizes = if args.points.is_empty() {
        vec![110, 300, 1000, 2000]
    } else {
        args.points.clone()
    };
    for &n in &sizes {
        anyhow::ensure!(n >= 2, "--points must be at least 2");
        let mut policy = bench_data::policy(n);
        let queries = bench_data::queries();
        // Warm up, then time batches over the query points; median of batches.
        let batch = |p: &mut fluentpick_policy::MudsPolicy| {
            let t0 = Instant::now();
            for q in &queries {
                black_box(p.query(black_box(DVec3::from_array(*q)), DQuat::IDENTITY));
            }
            t0.elapsed().as_nanos() as f64 / queries.len() as f64
        };
        for _ in 0..3 {
            batch(&mut policy);
        }
        let reps = if n <= 300 {
            200
        } else if n <= 1000 {
            40
        } else {
            15
        };
        let step_ns = median((0..reps).map(|_| batch(&mut policy)).collect());

        let (fit_ms, lml) = if args.no_fit {
            (None, None)
        } else {
            let (x, y) = bench_data::dataset(n);
            let xm = DMatrix::from_row_slice(n, 3, &x);
            let ym = DMatrix::from_fn(n, 3, |i, j| y[i * fluentpick_policy::muds::col::COUNT + j]);
            let runs = if n <= 300 { 5 } else { 1 };
            let mut times = Vec::new();
            let mut lml = 0.0;
            for r in 0..runs {
                let opts = FitOptions {
                    bounds: Default::default(),
                    restarts: 20,
                    seed: r,
                    init: Hyper::authors_init(3),
                };
                let t0 = Instant::now();
                let res = fit(&xm, &ym, &opts)?;
                times.push(t0.elapsed().as_secs_f64() * 1e3);
                lml = res.log_marginal_likelihood;
            }
            (Some(median(times)), Some(lml))
        };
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
