//! Same measurement as `fluentpick bench policy`, runnable without the full binary:
//! `cargo run --release -p fluentpick-policy --example bench_policy -- [N ...] [--no-fit]`.
//! Prints one JSON line per N: {"points", "step_ns", "fit_ms", "lml", "evaluations"}.

use fluentpick_policy::glam::{DQuat, DVec3};
use fluentpick_policy::nalgebra::DMatrix;
use fluentpick_policy::{FitOptions, Hyper, bench_data, fit, muds::col};
use std::hint::black_box;
use std::time::Instant;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let no_fit = args.iter().any(|a| a == "--no-fit");
    let mut sizes: Vec<usize> = args.iter().filter_map(|a| a.parse().ok()).collect();
    if sizes.is_empty() {
        sizes = vec![110, 300, 1000, 2000];
    }
    for n in sizes {
        let mut policy = bench_data::policy(n);
        let queries = bench_data::queries();
        let mut batch = || {
            let t0 = Instant::now();
            for q in &queries {
                black_box(policy.query(black_box(DVec3::from_array(*q)), DQuat::IDENTITY));
            }
            t0.elapsed().as_nanos() as f64 / queries.len() as f64
        };
        for _ in 0..3 {
            batch();
        }
        let reps = if n <= 300 {
            200
        } else if n <= 1000 {
            40
        } else {
            15
        };
        let step_ns = median((0..reps).map(|_| batch()).collect());
        let (mut fit_ms, mut lml, mut evals) = (None, None, None);
        if !no_fit {
            let (x, y) = bench_data::dataset(n);
            let xm = DMatrix::from_row_slice(n, 3, &x);
            let ym = DMatrix::from_fn(n, 3, |i, j| y[i * col::COUNT + j]);
            let runs = if n <= 300 { 5 } else { 1 };
            let mut times = Vec::new();
            for r in 0..runs {
                let opts = FitOptions {
                    bounds: Default::default(),
                    restarts: 20,
                    seed: r,
                    init: Hyper::authors_init(3),
                };
                let t0 = Instant::now();
                let res = fit(&xm, &ym, &opts).expect("fit");
                times.push(t0.elapsed().as_secs_f64() * 1e3);
                lml = Some(res.log_marginal_likelihood);
                evals = Some(res.evaluations);
            }
            fit_ms = Some(median(times));
        }
        println!(
            "{{\"points\": {n}, \"step_ns\": {step_ns:.0}, \"fit_ms\": {}, \"lml\": {}, \"evaluations\": {}}}",
            fit_ms.map_or("null".into(), |v| format!("{v:.2}")),
            lml.map_or("null".into(), |v| format!("{v}")),
            evals.map_or("null".into(), |v| format!("{v}"))
        );
    }
}
