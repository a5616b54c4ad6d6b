//! Hyper-parameters by bounded maximum likelihood: the log marginal likelihood summed over
//! outputs and its analytic gradient in log-parameter space, maximised by a projected L-BFGS
//! (see `optimize.rs`) from seeded log-uniform restarts.

use crate::error::{Result, invalid};
use crate::kernel::{Bounds, Hyper, JITTER};
use crate::optimize::{self, Box as LogBox};
use nalgebra::DMatrix;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Options of [`fit`].
#[derive(Debug, Clone, PartialEq)]
pub struct FitOptions {
    pub bounds: Bounds,
    /// Random restarts after the first start at `init` (scikit-learn's `n_restarts_optimizer`).
    pub restarts: usize,
    pub seed: u64,
    /// Starting point of the first optimisation (clamped into the bounds).
    pub init: Hyper,
}

/// The result of [`fit`].
#[derive(Debug, Clone, PartialEq)]
pub struct FitResult {
    pub hyper: Hyper,
    pub log_marginal_likelihood: f64,
    /// Likelihood evaluations over all restarts.
    pub evaluations: usize,
}

/// Log marginal likelihood (summed over outputs) and its gradient w.r.t. the log parameters
/// `theta` = [ln σf², ln l₁.., ln σn²]. `x` is n × d, `y` is n × m. Returns None if K is not
/// positive definite at this point.
pub fn lml_and_grad(x: &DMatrix<f64>, y: &DMatrix<f64>, theta: &[f64]) -> Option<(f64, Vec<f64>)> {
    let h = Hyper::from_log(theta);
    let (n, d, m) = (x.nrows(), x.ncols(), y.ncols());
    let inv_l2: Vec<f64> = h.lengthscales.iter().map(|l| 1.0 / (l * l)).collect();
    // Noise-free kernel Kf (symmetric).
    let mut kf = DMatrix::<f64>::zeros(n, n);
    for j in 0..n {
        for i in j..n {
            let mut r2 = 0.0;
            for a in 0..d {
                let t = x[(i, a)] - x[(j, a)];
                r2 += t * t * inv_l2[a];
            }
            let v = h.sigma_f2 * (-0.5 * r2).exp();
            kf[(i, j)] = v;
            kf[(j, i)] = v;
        }
    }
    let mut k = kf.clone();
    for i in 0..n {
        k[(i, i)] += h.noise + JITTER;
    }
    let chol = k.cholesky()?;
    let alpha = chol.solve(y);
    let logdet: f64 = chol.l_dirty().diagonal().iter().map(|v| v.ln()).sum();
    let fit: f64 = y.iter().zip(alpha.iter()).map(|(a, b)| a * b).sum();
    let lml = -0.5 * fit - m as f64 * (logdet + 0.5 * n as f64 * (2.0 * std::f64::consts::PI).ln());
    if !lml.is_finite() {
        return None;
    }
    // W = Σ_m α_m α_mᵀ − m K⁻¹; dLML/dθ_p = ½ Σ_ij W_ij ∂K_ij/∂θ_p.
    let kinv = chol.inverse();
    let mut w = &alpha * alpha.transpose();
    w -= kinv * m as f64;
    let mut g = vec![0.0; d + 2];
    for j in 0..n {
        for i in 0..n {
            let wk = w[(i, j)] * kf[(i, j)];
            g[0] += wk;
            for a in 0..d {
                let t = x[(i, a)] - x[(j, a)];
                g[1 + a] += wk * t * t * inv_l2[a];
            }
        }
        g[d + 1] += w[(j, j)] * h.noise;
    }
    for v in &mut g {
        *v *= 0.5;
    }
    Some((lml, g))
}

/// Bounded maximum-likelihood fit with `restarts` seeded log-uniform restarts.
pub fn fit(x: &DMatrix<f64>, y: &DMatrix<f64>, opts: &FitOptions) -> Result<FitResult> {
    let d = x.ncols();
    if x.nrows() == 0 || x.nrows() != y.nrows() || y.ncols() == 0 {
        return Err(invalid("fit needs matching, non-empty inputs and labels"));
    }
    if !opts.bounds.is_valid() || opts.init.dim() != d {
        return Err(invalid("invalid bounds or initial hyper-parameters"));
    }
    let (lo, hi) = opts.bounds.log_box(d);
    let bx = LogBox {
        lo: lo.clone(),
        hi: hi.clone(),
    };
    let mut rng = ChaCha8Rng::seed_from_u64(opts.seed);
    let mut starts = vec![opts.init.to_log()];
    for _ in 0..opts.restarts {
        starts.push(
            lo.iter()
                .zip(&hi)
                .map(|(l, h)| rng.gen_range(*l..=*h))
                .collect(),
        );
    }
    let mut best: Option<(f64, Vec<f64>)> = None;
    let mut evaluations = 0;
    for s in starts {
        // Minimise −LML.
        let r = optimize::minimize(
            |t| lml_and_grad(x, y, t).map(|(f, g)| (-f, g.into_iter().map(|v| -v).collect())),
            &s,
            &bx,
        );
        evaluations += r.evaluations;
        if let Some((f, t)) = r.best
            && best.as_ref().is_none_or(|b| -f > b.0)
        {
            best = Some((-f, t));
        }
    }
    let (lml, theta) =
        best.ok_or_else(|| invalid("the kernel matrix was singular at every start"))?;
    Ok(FitResult {
        hyper: Hyper::from_log(&theta),
        log_marginal_likelihood: lml,
        evaluations,
    })
}
