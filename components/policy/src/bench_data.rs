//! The deterministic benchmark data set, twin of `bench_dataset` in scripts/gp_reference.py:
//! ceil(n/110) passes of a pick-and-place curve of 110 samples, each shifted a little, cut to n.

use crate::kernel::Hyper;
use crate::muds::{MudsConfig, MudsPolicy, col};
use std::f64::consts::PI;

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
