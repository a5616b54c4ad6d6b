//! The deterministic benchmark data set, twin of `bench_dataset` in scripts/gp_reference.py:
//! ceil(n/110) passes of a pick-and-place curve of 110 samples, each shifted a little, cut to n.

use crate::fit::{FitOptions, fit};
use crate::kernel::Hyper;
use crate::muds::{MudsConfig, MudsPolicy, col};
use glam::{DQuat, DVec3};
use nalgebra::DMatrix;
use std::f64::consts::PI;
use std::hint::black_box;
use std::time::Instant;

/// Inputs (n × 3, row-major) and the policy's label columns (n × 11) of the benchmark.
pub fn dataset(n: usize) -> (Vec<f64>, Vec<f64>) {
    let per = 110;
    let (mut x, mut y) = (
        Vec::with_capacity(3 * n),
        Vec::with_capacity(col::COUNT * n),
    );
    let mut demo = 0usize;
    while x.len() < 3 * n {
        let d = demo as f64;
        let off = [
            0.01 * (1.3 * d).sin(),
            0.01 * (0.7 * d).cos(),
            0.01 * (0.4 * d).sin(),
        ];
        let p = |k: usize| {
            let s = k as f64 / (per - 1) as f64;
            [
                0.4 + 0.3 * s + off[0],
                -0.2 + 0.5 * s + 0.05 * (2.0 * PI * s).sin() + off[1],
                0.3 - 0.25 * (PI * s).sin() + off[2],
            ]
        };
        for k in 0..per {
            if x.len() >= 3 * n {
                break;
            }
            let s = k as f64 / (per - 1) as f64;
            let (a, b) = (p(k), p((k + 2).min(per - 1)));
            x.extend_from_slice(&a);
            y.extend_from_slice(&[b[0] - a[0], b[1] - a[1], b[2] - a[2], 0.0]);
            y.push(if s > 0.45 && s < 0.9 { 0.0 } else { 0.08 });
            let ang = [PI, 0.0, 0.8 * s - 0.4];
            y.extend(ang.iter().map(|v| v.sin()));
            y.extend(ang.iter().map(|v| v.cos()));
        }
        demo += 1;
    }
    (x, y)
}

/// 64 query points along (and a little off) the curve.
pub fn queries() -> Vec<[f64; 3]> {
    (0..64)
        .map(|i| {
            let s = i as f64 / 63.0;
            [
                0.4 + 0.3 * s + 0.01 * (11.0 * s).sin(),
                -0.2 + 0.5 * s + 0.05 * (2.0 * PI * s).sin(),
                0.3 - 0.25 * (PI * s).sin() + 0.01 * (7.0 * s).cos(),
            ]
        })
        .collect()
}

/// The benchmark policy: the data set with the authors' initial hyper-parameters.
pub fn policy(n: usize) -> MudsPolicy {
    let (x, y) = dataset(n);
    MudsPolicy::from_parts(MudsConfig::default(), Hyper::authors_init(3), x, y, 1.0)
        .expect("benchmark policy builds")
}

/// What [`measure`] found for one training-set size.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measurement {
    pub points: usize,
    /// One full control step (median over batches of the 64 queries), ns.
    pub step_ns: f64,
    /// The fit with 20 restarts (median of 5 runs, or one run above N = 300), ms; `None`: skipped.
    pub fit_ms: Option<f64>,
    pub lml: Option<f64>,
    pub evaluations: Option<usize>,
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Times the control step and (unless `with_fit` is false) the fit on the benchmark data of
/// size `n`: the measurement behind `fluentpick bench policy` and the `bench_policy` example.
pub fn measure(n: usize, with_fit: bool) -> crate::Result<Measurement> {
    let mut policy = policy(n);
    let queries = queries();
    // Warm up, then time batches over the query points; median of batches.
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
    let mut m = Measurement {
        points: n,
        step_ns,
        fit_ms: None,
        lml: None,
        evaluations: None,
    };
    if with_fit {
        let (x, y) = dataset(n);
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
            let res = fit(&xm, &ym, &opts)?;
            times.push(t0.elapsed().as_secs_f64() * 1e3);
            m.lml = Some(res.log_marginal_likelihood);
            m.evaluations = Some(res.evaluations);
        }
        m.fit_ms = Some(median(times));
    }
    Ok(m)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn measure_times_the_step_and_optionally_the_fit() {
        let m = measure(20, true).unwrap();
        assert!(
            m.step_ns > 0.0 && m.fit_ms.is_some_and(|t| t > 0.0),
            "{m:?}"
        );
        assert!(m.lml.is_some_and(f64::is_finite) && m.evaluations.is_some_and(|e| e > 0));
        let quick = measure(20, false).unwrap();
        assert_eq!(
            (quick.fit_ms, quick.lml, quick.evaluations),
            (None, None, None)
        );
        assert_eq!(quick.points, 20);
    }
}
