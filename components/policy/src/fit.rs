//! Hyper-parameters by bounded maximum likelihood: the log marginal likelihood summed over
//! outputs and its analytic gradient in log-parameter space, maximised by a projected L-BFGS
//! (see `optimize.rs`) from seeded log-uniform restarts.

use crate::error::{Result, invalid};
use crate::kernel::{self, Bounds, Hyper, JITTER};
use crate::linalg::dense;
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
    /// Likelihood evaluations over all restarts (points visited by several starts count once).
    pub evaluations: usize,
}

/// Log marginal likelihood (summed over outputs) and its gradient w.r.t. the log parameters
/// `theta` = [ln σf², ln l₁.., ln σn²]. `x` is n × d, `y` is n × m. Returns None if K is not
/// positive definite at this point.
pub fn lml_and_grad(x: &DMatrix<f64>, y: &DMatrix<f64>, theta: &[f64]) -> Option<(f64, Vec<f64>)> {
    let mut work = LmlWork::new(x, y);
    let mut g = vec![0.0; x.ncols() + 2];
    work.eval(theta, &mut g).map(|f| (f, g))
}

/// Buffers of one likelihood evaluation, allocated once per fit and reused by every evaluation.
struct LmlWork {
    n: usize,
    d: usize,
    m: usize,
    /// inputs by dimension: d columns of n values
    xc: Vec<f64>,
    /// labels, n × m column-major
    y: Vec<f64>,
    /// noise-free kernel Kf, lower triangle, n × n column-major
    kf: Vec<f64>,
    /// K, then its Cholesky factor L, then K⁻¹ (lower triangles)
    a: Vec<f64>,
    /// K⁻¹y, n × m column-major
    alpha: Vec<f64>,
    /// one column of W = Σ_c α_c α_cᵀ − m K⁻¹
    w: Vec<f64>,
    /// 1/l_a² at the current point
    inv_l2: Vec<f64>,
}

impl LmlWork {
    fn new(x: &DMatrix<f64>, y: &DMatrix<f64>) -> Self {
        let (n, d, m) = (x.nrows(), x.ncols(), y.ncols());
        Self {
            n,
            d,
            m,
            // nalgebra stores column-major already
            xc: x.as_slice().to_vec(),
            y: y.as_slice().to_vec(),
            kf: vec![0.0; n * n],
            a: vec![0.0; n * n],
            alpha: vec![0.0; n * m],
            w: vec![0.0; n],
            inv_l2: vec![0.0; d],
        }
    }

    /// LML at `theta`, its gradient into `g`; None if K is not positive definite there.
    /// O(n³): one Cholesky, one triangular inverse and one LᵀL, all blocked.
    fn eval(&mut self, theta: &[f64], g: &mut [f64]) -> Option<f64> {
        // The parameters as `Hyper::from_log` gives them, without its allocation.
        let (sigma_f2, noise) = (theta[0].exp(), theta[theta.len() - 1].exp());
        let (n, d, m) = (self.n, self.d, self.m);
        for (il, t) in self.inv_l2.iter_mut().zip(&theta[1..theta.len() - 1]) {
            let l = t.exp();
            *il = 1.0 / (l * l);
        }
        let inv_l2 = &self.inv_l2;
        // Kf (lower) and K = Kf + (σn² + jitter) I. Distances column by column, so the
        // inner loops run over contiguous inputs.
        for j in 0..n {
            let col = &mut self.kf[j * n + j..(j + 1) * n];
            col.fill(0.0);
            for a in 0..d {
                let xa = &self.xc[a * n + j..(a + 1) * n];
                let (xj, il) = (xa[0], inv_l2[a]);
                for (c, xi) in col.iter_mut().zip(xa) {
                    let t = xi - xj;
                    *c += t * t * il;
                }
            }
            kernel::kernel_from_sq(col, sigma_f2);
            self.a[j * n + j..(j + 1) * n].copy_from_slice(col);
            self.a[j * n + j] += noise + JITTER;
        }
        if !dense::cholesky(&mut self.a, n) {
            return None;
        }
        self.alpha.copy_from_slice(&self.y);
        dense::solve_lower(&mut self.a, n, &mut self.alpha, m);
        dense::solve_lower_t(&mut self.a, n, &mut self.alpha, m);
        let logdet: f64 = (0..n).map(|i| self.a[i * n + i].ln()).sum();
        let fit: f64 = self.y.iter().zip(&self.alpha).map(|(a, b)| a * b).sum();
        let lml =
            -0.5 * fit - m as f64 * (logdet + 0.5 * n as f64 * (2.0 * std::f64::consts::PI).ln());
        if !lml.is_finite() {
            return None;
        }
        dense::inverse_from_cholesky(&mut self.a, n);
        // dLML/dθ_p = ½ Σ_ij W_ij ∂K_ij/∂θ_p over the lower triangle (off-diagonal twice):
        // ∂K/∂ln σf² = Kf, ∂K/∂ln l_a = Kf ∘ (x_a − x_a')²/l_a², ∂K/∂ln σn² = σn² I.
        g.iter_mut().for_each(|v| *v = 0.0);
        for j in 0..n {
            let w = &mut self.w[j..n];
            for (wi, ki) in w.iter_mut().zip(&self.a[j * n + j..(j + 1) * n]) {
                *wi = -(m as f64) * ki;
            }
            for c in 0..m {
                let ac = &self.alpha[c * n..(c + 1) * n];
                let acj = ac[j];
                for (wi, ai) in w.iter_mut().zip(&ac[j..]) {
                    *wi += ai * acj;
                }
            }
            let wjj = w[0];
            g[0] += wjj * sigma_f2;
            g[d + 1] += wjj * noise;
            // W ∘ Kf below the diagonal, doubled for the upper half.
            let kfc = &self.kf[j * n + j + 1..(j + 1) * n];
            let w = &mut w[1..];
            for (wi, ki) in w.iter_mut().zip(kfc) {
                *wi *= 2.0 * ki;
            }
            g[0] += sum(w);
            for a in 0..d {
                let xa = &self.xc[a * n + j..(a + 1) * n];
                g[1 + a] += inv_l2[a] * sq_weighted(w, &xa[1..], xa[0]);
            }
        }
        for v in g.iter_mut() {
            *v *= 0.5;
        }
        Some(lml)
    }
}

/// Σ v with four partial sums (vectorises; the order is fixed, so results are reproducible).
fn sum(v: &[f64]) -> f64 {
    let mut acc = [0.0f64; 4];
    let chunks = v.chunks_exact(4);
    let tail: f64 = chunks.remainder().iter().sum();
    for c in chunks {
        for k in 0..4 {
            acc[k] += c[k];
        }
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

/// Σ wᵢ (xᵢ − x0)² with four partial sums.
fn sq_weighted(w: &[f64], x: &[f64], x0: f64) -> f64 {
    let n = w.len().min(x.len());
    let (w, x) = (&w[..n], &x[..n]);
    let mut acc = [0.0f64; 4];
    for (wc, xc) in w.chunks_exact(4).zip(x.chunks_exact(4)) {
        for k in 0..4 {
            let t = xc[k] - x0;
            acc[k] += wc[k] * t * t;
        }
    }
    let mut s = (acc[0] + acc[1]) + (acc[2] + acc[3]);
    for k in n - n % 4..n {
        let t = x[k] - x0;
        s += w[k] * t * t;
    }
    s
}

/// An objective value and its gradient, as the optimiser takes them.
type Evaluated = (f64, Vec<f64>);

/// The most random restarts of a fit: each costs a full optimisation, and more than a few
/// dozen find nothing the first twenty do not.
pub const MAX_RESTARTS: usize = 1000;

/// Likelihood evaluations remembered by a fit (for starts that end on the same point).
const SEEN_MAX: usize = 4096;

/// Bounded maximum-likelihood fit with `restarts` seeded log-uniform restarts (at most
/// [`MAX_RESTARTS`]) on at most [`crate::gp::MAX_POINTS`] points.
pub fn fit(x: &DMatrix<f64>, y: &DMatrix<f64>, opts: &FitOptions) -> Result<FitResult> {
    let d = x.ncols();
    if x.nrows() == 0 || x.nrows() != y.nrows() || y.ncols() == 0 {
        return Err(invalid("fit needs matching, non-empty inputs and labels"));
    }
    if !opts.bounds.is_valid() || opts.init.dim() != d {
        return Err(invalid("invalid bounds or initial hyper-parameters"));
    }
    crate::gp::check_points(x.nrows())?;
    if opts.restarts > MAX_RESTARTS {
        return Err(invalid(format!(
            "{} restarts: at most {MAX_RESTARTS}",
            opts.restarts
        )));
    }
    let (lo, hi) = opts.bounds.log_box(d);
    let bx = LogBox {
        lo: lo.clone(),
        hi: hi.clone(),
    };
    let mut rng = ChaCha8Rng::seed_from_u64(opts.seed);
    // Drawn as they are needed, in the same order as a list of them would be.
    let first = opts.init.to_log();
    let random_starts = (0..opts.restarts).map(|_| -> Vec<f64> {
        lo.iter()
            .zip(&hi)
            .map(|(l, h)| rng.gen_range(*l..=*h))
            .collect()
    });
    let starts = std::iter::once(first).chain(random_starts);
    let mut best: Option<(f64, Vec<f64>)> = None;
    let mut evaluations = 0;
    let mut work = LmlWork::new(x, y);
    // Starts often end on the same corner of the box (bit for bit, being clamped to the same
    // bounds): each distinct point is evaluated once. Results are exactly what a new evaluation
    // would return, so this changes the cost only.
    // At most SEEN_MAX points are remembered, so many restarts cannot grow it without bound.
    let mut seen: Vec<(Vec<f64>, Option<Evaluated>)> = Vec::new();
    for s in starts {
        // Minimise −LML.
        let r = optimize::minimize(
            |t| {
                if let Some((_, v)) = seen.iter().find(|(p, _)| p.as_slice() == t) {
                    return v.clone();
                }
                evaluations += 1;
                let mut g = vec![0.0; d + 2];
                let v = work.eval(t, &mut g).map(|f| {
                    g.iter_mut().for_each(|v| *v = -*v);
                    (-f, g)
                });
                if seen.len() < SEEN_MAX {
                    seen.push((t.to_vec(), v.clone()));
                }
                v
            },
            &s,
            &bx,
        );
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

#[cfg(test)]
mod tests {
    use super::*;

    /// A smooth 1-D function with noise well inside wide bounds: the optimum is interior.
    fn data() -> (DMatrix<f64>, DMatrix<f64>) {
        let n = 40;
        let x = DMatrix::from_fn(n, 1, |i, _| i as f64 / n as f64);
        let y = DMatrix::from_fn(n, 1, |i, _| {
            let t = x[(i, 0)];
            0.1 * (6.0 * t).sin() + 0.01 * ((i * 37 % 11) as f64 / 11.0 - 0.5)
        });
        (x, y)
    }

    #[test]
    fn interior_optimum_is_found_with_zero_gradient() {
        let (x, y) = data();
        let bounds = Bounds {
            sigma_f2: (1e-4, 10.0),
            lengthscale: (1e-3, 10.0),
            noise: (1e-8, 1.0),
        };
        let res = fit(
            &x,
            &y,
            &FitOptions {
                bounds,
                restarts: 5,
                seed: 3,
                init: Hyper::authors_init(1),
            },
        )
        .unwrap();
        let theta = res.hyper.to_log();
        let (lo, hi) = bounds.log_box(1);
        let (f, g) = lml_and_grad(&x, &y, &theta).unwrap();
        assert_eq!(f, res.log_marginal_likelihood);
        for p in 0..theta.len() {
            assert!(
                theta[p] > lo[p] + 1e-3 && theta[p] < hi[p] - 1e-3,
                "parameter {p} on a bound: {:?}",
                res.hyper
            );
            assert!(
                g[p].abs() < 1e-6 * f.abs(),
                "gradient {g:?} at {:?}",
                res.hyper
            );
        }
    }

    #[test]
    fn repeated_points_are_evaluated_once() {
        // With the authors' bounds the demo-like optimum is a corner every start reaches.
        let n = 30;
        let x = DMatrix::from_fn(n, 3, |i, j| 0.01 * (i as f64) * (j as f64 + 1.0));
        let y = DMatrix::from_fn(n, 1, |i, _| 0.001 * i as f64);
        let opts = |restarts| FitOptions {
            bounds: Bounds::default(),
            restarts,
            seed: 1,
            init: Hyper::authors_init(3),
        };
        let one = fit(&x, &y, &opts(0)).unwrap();
        let many = fit(&x, &y, &opts(20)).unwrap();
        assert_eq!(one.log_marginal_likelihood, many.log_marginal_likelihood);
        // Every start costs at least its own first evaluation; the shared end point only once.
        assert_eq!(one.evaluations, 2, "start, then straight to the corner");
        assert_eq!(many.evaluations, 21 + 1, "21 starts and one shared corner");
    }
}
