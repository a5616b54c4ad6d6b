//! Agreement with scikit-learn on fixtures written by scripts/gp_reference.py, plus gradient and
//! online-edit checks of the GP.

#![allow(clippy::needless_range_loop)]

mod common;

use fluentpick_policy::table::Table;
use fluentpick_policy::{Bounds, FitOptions, Gp, Hyper, fit, lml_and_grad};
use nalgebra::DMatrix;
use serde_json::Value;

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1e-300)
}

fn load(dir: &std::path::Path, name: &str) -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>, Value) {
    let read = |f: String| std::fs::read_to_string(dir.join(&f)).unwrap();
    let train = Table::parse("train", &read(format!("{name}_train.csv"))).unwrap();
    let query = Table::parse("query", &read(format!("{name}_query.csv"))).unwrap();
    let x = train.matrix(&train.columns_with_prefix("x"));
    let y = train.matrix(&train.columns_with_prefix("y"));
    let q = query.matrix(&query.columns_with_prefix("x"));
    let exp: Value = serde_json::from_str(&read(format!("{name}_expected.json"))).unwrap();
    (x, y, q, exp)
}

fn hyper_of(v: &Value) -> Hyper {
    Hyper {
        sigma_f2: v["sigma_f2"].as_f64().unwrap(),
        lengthscales: v["lengthscales"]
            .as_array()
            .unwrap()
            .iter()
            .map(|l| l.as_f64().unwrap())
            .collect(),
        noise: v["noise"].as_f64().unwrap(),
    }
}

#[test]
fn agrees_with_scikit_learn() {
    let Some(dir) = common::fixtures() else {
        return;
    };
    let names: Vec<String> =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("index.json")).unwrap())
            .unwrap();
    assert!(names.len() >= 3);
    for name in names {
        let (x, y, q, exp) = load(dir.path(), &name);
        // Fixed hyper-parameters: LML, mean, variance to 1e-8 relative.
        let fixed = &exp["fixed"];
        let gp = Gp::new(&x, &y, hyper_of(fixed)).unwrap();
        let lml = fixed["log_marginal_likelihood"].as_f64().unwrap();
        assert!(
            rel(gp.log_marginal_likelihood(), lml) < 1e-8,
            "{name}: lml {} vs {lml}",
            gp.log_marginal_likelihood()
        );
        let mut ws = gp.workspace();
        for (r, row) in q.row_iter().enumerate() {
            let xq: Vec<f64> = row.iter().copied().collect();
            let s = gp.query(&xq, &mut ws);
            let var = fixed["variance"][r].as_f64().unwrap();
            assert!(
                rel(s.variance, var) < 1e-8,
                "{name} row {r}: var {} vs {var}",
                s.variance
            );
            for (c, m) in ws.mean().iter().enumerate() {
                let e = fixed["mean"][r][c].as_f64().unwrap();
                // Far from data the mean is ~1e-200: compare absolutely against the label scale.
                assert!(
                    (m - e).abs() <= 1e-8 * e.abs().max(1e-6),
                    "{name} row {r} out {c}: {m} vs {e}"
                );
            }
        }
        // Optimised: at least as good as scikit-learn's, with the same bounds and 20 restarts.
        let opt = &exp["optimized"];
        let b = &exp["bounds"];
        let pair = |v: &Value| (v[0].as_f64().unwrap(), v[1].as_f64().unwrap());
        let bounds = Bounds {
            sigma_f2: pair(&b["sigma_f2"]),
            lengthscale: pair(&b["lengthscale"]),
            noise: pair(&b["noise"]),
        };
        let res = fit(
            &x,
            &y,
            &FitOptions {
                bounds,
                restarts: 20,
                seed: 1,
                init: hyper_of(fixed),
            },
        )
        .unwrap();
        let sk = opt["log_marginal_likelihood"].as_f64().unwrap();
        assert!(
            res.log_marginal_likelihood >= sk - 1e-6,
            "{name}: ours {} < sklearn {sk}",
            res.log_marginal_likelihood
        );
        // The reported LML is the refactorised GP's.
        let refit = Gp::new(&x, &y, res.hyper.clone()).unwrap();
        assert!(rel(refit.log_marginal_likelihood(), res.log_marginal_likelihood) < 1e-10);
    }
}

fn demo_data(n: usize) -> (DMatrix<f64>, DMatrix<f64>) {
    let x = DMatrix::from_fn(n, 3, |i, j| {
        let s = i as f64 / (n - 1) as f64;
        [
            0.4 + 0.3 * s,
            -0.2 + 0.5 * s + 0.01 * (7.0 * s).sin(),
            0.3 - 0.25 * (3.1 * s).sin(),
        ][j] + 0.003 * ((i * 7 + j * 13) as f64).sin()
    });
    let y = DMatrix::from_fn(n, 2, |i, j| {
        if j == 0 {
            0.02 * (5.0 * x[(i, 0)]).sin()
        } else {
            0.01 * x[(i, 2)]
        }
    });
    (x, y)
}

#[test]
fn lml_gradient_matches_finite_differences() {
    let (x, y) = demo_data(40);
    let theta = Hyper {
        sigma_f2: 0.006,
        lengthscales: vec![0.05, 0.08, 0.12],
        noise: 3e-4,
    }
    .to_log();
    let (f0, g) = lml_and_grad(&x, &y, &theta).unwrap();
    let gp = Gp::new(&x, &y, Hyper::from_log(&theta)).unwrap();
    assert!(rel(gp.log_marginal_likelihood(), f0) < 1e-10);
    for p in 0..theta.len() {
        let h = 1e-5;
        let mut a = theta.clone();
        let mut b = theta.clone();
        a[p] += h;
        b[p] -= h;
        let fd =
            (lml_and_grad(&x, &y, &a).unwrap().0 - lml_and_grad(&x, &y, &b).unwrap().0) / (2.0 * h);
        assert!(
            (fd - g[p]).abs() < 1e-5 * fd.abs().max(1.0),
            "param {p}: analytic {} vs fd {fd}",
            g[p]
        );
    }
}

#[test]
fn variance_gradient_matches_finite_differences() {
    for dim in [3usize, 2] {
        let (x3, y) = demo_data(30);
        let x = x3.columns(0, dim).into_owned();
        let gp = Gp::new(
            &x,
            &y,
            Hyper {
                sigma_f2: 0.01,
                lengthscales: vec![0.07; dim],
                noise: 2.5e-4,
            },
        )
        .unwrap();
        let mut ws = gp.workspace();
        for p in [[0.5, -0.05, 0.2], [0.45, 0.0, 0.12], [0.62, 0.2, 0.1]] {
            let p = &p[..dim];
            gp.query(p, &mut ws);
            let g = ws.grad_variance().to_vec();
            for a in 0..dim {
                let h = 1e-6;
                let mut pa = p.to_vec();
                let mut pb = p.to_vec();
                pa[a] += h;
                pb[a] -= h;
                let fd =
                    (gp.query(&pa, &mut ws).variance - gp.query(&pb, &mut ws).variance) / (2.0 * h);
                assert!(
                    (fd - g[a]).abs() < 1e-6 * g.iter().map(|v| v.abs()).fold(1e-3, f64::max),
                    "dim {dim} axis {a}: {} vs {fd}",
                    g[a]
                );
            }
        }
    }
}

#[test]
fn insertion_equals_full_refactorisation() {
    let (x, y) = demo_data(50);
    let mut gp = Gp::new(
        &x,
        &y,
        Hyper {
            sigma_f2: 0.01,
            lengthscales: vec![0.05; 3],
            noise: 2.5e-4,
        },
    )
    .unwrap();
    for k in 0..5 {
        let p = [0.5 + 0.03 * k as f64, 0.4, 0.3 - 0.02 * k as f64];
        gp.insert(&p, &[0.01 * k as f64, -0.002]).unwrap();
    }
    let full = gp.refactorized().unwrap();
    assert_eq!(gp.n(), 55);
    let max_diff = gp
        .cholesky_packed()
        .iter()
        .zip(full.cholesky_packed())
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(max_diff < 1e-9, "factor differs by {max_diff}");
    let (mut w1, mut w2) = (gp.workspace(), full.workspace());
    for p in [[0.55, 0.4, 0.27], [0.5, 0.0, 0.2]] {
        let (a, b) = (gp.query(&p, &mut w1), full.query(&p, &mut w2));
        assert!((a.variance - b.variance).abs() < 1e-9);
        for (m1, m2) in w1.mean().iter().zip(w2.mean()) {
            assert!((m1 - m2).abs() < 1e-9);
        }
    }
    assert!(rel(gp.log_marginal_likelihood(), full.log_marginal_likelihood()) < 1e-9);
}

#[test]
fn spreading_follows_the_kernel_and_clips() {
    let (x, y) = demo_data(40);
    let h = Hyper {
        sigma_f2: 0.01,
        lengthscales: vec![0.05; 3],
        noise: 2.5e-4,
    };
    let mut gp = Gp::new(&x, &y, h.clone()).unwrap();
    let before: Vec<f64> = (0..gp.n()).map(|i| gp.label(i)[0]).collect();
    let p: Vec<f64> = gp.input(20).to_vec();
    gp.spread(&p, 0, 0.004, (-0.04, 0.04));
    for i in 0..gp.n() {
        let expect =
            (before[i] + 0.004 * h.k(gp.input(i), &p) / h.max_variance()).clamp(-0.04, 0.04);
        assert!((gp.label(i)[0] - expect).abs() < 1e-15);
    }
    // Output 1 untouched; the nearest point got nearly the full correction.
    assert!((gp.label(20)[0] - before[20] - 0.004 * 0.01 / h.max_variance()).abs() < 1e-12);
    for _ in 0..100 {
        gp.spread(&p, 0, 0.004, (-0.04, 0.04));
    }
    assert!(
        (gp.label(20)[0] - 0.04).abs() < 1e-15,
        "clipped at the bound"
    );
    let fresh = gp.refactorized().unwrap();
    let (mut a, mut b) = (gp.workspace(), fresh.workspace());
    gp.query(&p, &mut a);
    fresh.query(&p, &mut b);
    assert!(
        (a.mean()[0] - b.mean()[0]).abs() < 1e-12,
        "alpha refreshed after spreading"
    );
}

#[test]
fn mean_at_sample_is_the_prediction_there() {
    let (x, y) = demo_data(30);
    let gp = Gp::new(
        &x,
        &y,
        Hyper {
            sigma_f2: 0.01,
            lengthscales: vec![0.06; 3],
            noise: 2.5e-4,
        },
    )
    .unwrap();
    let mut ws = gp.workspace();
    for j in [0, 7, 29] {
        let p = gp.input(j).to_vec();
        let s = gp.query(&p, &mut ws);
        assert_eq!(s.most_correlated, j);
        for c in 0..2 {
            assert!((gp.mean_at_sample(j, c) - ws.mean()[c]).abs() < 1e-12);
        }
    }
}
