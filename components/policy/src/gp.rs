//! A multi-output Gaussian process with one shared kernel and zero prior mean.
//!
//! Queries (mean, predictive variance including noise, its gradient, the most correlated sample)
//! run in a caller-owned [`GpWorkspace`] and allocate nothing.

use crate::error::{PolicyError, Result, invalid};
use crate::kernel::{self, Hyper, JITTER};
use crate::linalg;
use nalgebra::DMatrix;

/// How many times the jitter is raised tenfold before giving up on a factorisation.
const JITTER_RETRIES: usize = 6;

#[derive(Debug, Clone)]
pub struct Gp {
    hyper: Hyper,
    inv_l2: Vec<f64>,
    dim: usize,
    outputs: usize,
    /// inputs, n × dim row-major
    x: Vec<f64>,
    /// labels, n × outputs row-major
    y: Vec<f64>,
    /// packed Cholesky factor of K = Kf + (σn² + jitter) I
    chol: Vec<f64>,
    /// K⁻¹ y, column-major (outputs columns of n): each output's mean is one contiguous dot
    alpha: Vec<f64>,
    jitter: f64,
}

/// Preallocated buffers for queries. Create with [`Gp::workspace`]; it resizes itself (and only
/// then allocates) when the GP has grown since.
#[derive(Debug, Clone, Default)]
pub struct GpWorkspace {
    k: Vec<f64>,
    w4: Vec<[f64; 4]>,
    wdyn: Vec<f64>,
    mean: Vec<f64>,
    grad: Vec<f64>,
}

impl GpWorkspace {
    /// Predictive mean of every output at the last query point.
    pub fn mean(&self) -> &[f64] {
        &self.mean
    }
    /// ∇σ² at the last query point.
    pub fn grad_variance(&self) -> &[f64] {
        &self.grad
    }
    /// k(xᵢ, x) for every training point at the last query point.
    pub fn kstar(&self) -> &[f64] {
        &self.k
    }
    fn ensure(&mut self, n: usize, dim: usize, outputs: usize) {
        if self.k.len() != n {
            self.k.resize(n, 0.0);
            if dim == 3 {
                self.w4.resize(n, [0.0; 4]);
            } else {
                self.wdyn.resize(n * (dim + 1), 0.0);
            }
        }
        if self.mean.len() != outputs {
            self.mean.resize(outputs, 0.0);
        }
        if self.grad.len() != dim {
            self.grad.resize(dim, 0.0);
        }
    }
}

/// The scalar results of one query; vectors stay in the workspace.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QueryStats {
    /// Predictive variance σ² = σf² + σn² − k*ᵀK⁻¹k* (with noise, as scikit-learn's).
    pub variance: f64,
    /// σ² / (σf² + σn²) ∈ [0, 1]: the arrest criterion.
    pub normalized_variance: f64,
    /// (σ² − σn²)/σf²: the epistemic part, ~0 on data and 1 far away.
    pub epistemic: f64,
    /// Index of the training sample with the largest k(xᵢ, x).
    pub most_correlated: usize,
}

/// The most training points a GP takes. Memory grows as N²: the packed factor holds N²/2
/// doubles (64 MB at the bound) and a fit two N × N matrices (256 MB); the policies of a
/// teaching session hold hundreds.
pub const MAX_POINTS: usize = 4000;

/// Refuses a training set larger than [`MAX_POINTS`] before anything is allocated for it.
pub(crate) fn check_points(n: usize) -> Result<()> {
    if n > MAX_POINTS {
        return Err(invalid(format!(
            "{n} training points: a GP takes at most {MAX_POINTS} (memory grows as N², \
             {} MB to fit at the bound)",
            16 * MAX_POINTS * MAX_POINTS / 1_000_000
        )));
    }
    Ok(())
}

impl Gp {
    /// Builds and factorises a GP from inputs (n × dim) and labels (n × outputs).
    pub fn new(x: &DMatrix<f64>, y: &DMatrix<f64>, hyper: Hyper) -> Result<Self> {
        if x.nrows() != y.nrows() {
            return Err(invalid(format!(
                "{} inputs but {} labels",
                x.nrows(),
                y.nrows()
            )));
        }
        let xr: Vec<f64> = x
            .row_iter()
            .flat_map(|r| r.iter().copied().collect::<Vec<_>>())
            .collect();
        let yr: Vec<f64> = y
            .row_iter()
            .flat_map(|r| r.iter().copied().collect::<Vec<_>>())
            .collect();
        Self::from_rows(xr, yr, x.ncols(), y.ncols(), hyper)
    }

    /// Builds from row-major inputs (n·dim) and labels (n·outputs).
    pub fn from_rows(
        x: Vec<f64>,
        y: Vec<f64>,
        dim: usize,
        outputs: usize,
        hyper: Hyper,
    ) -> Result<Self> {
        if dim == 0 || outputs == 0 || x.is_empty() {
            return Err(invalid(
                "a GP needs at least one input column, one output and one point",
            ));
        }
        if x.len() % dim != 0 || y.len() != x.len() / dim * outputs {
            return Err(invalid("input and label arrays have inconsistent sizes"));
        }
        check_points(x.len() / dim)?;
        if hyper.dim() != dim || !hyper.is_valid() {
            return Err(invalid(format!(
                "hyper-parameters {hyper:?} do not fit {dim} inputs"
            )));
        }
        if x.iter().chain(&y).any(|v| !v.is_finite()) {
            return Err(invalid("inputs and labels must be finite"));
        }
        let inv_l2 = hyper.lengthscales.iter().map(|l| 1.0 / (l * l)).collect();
        let mut gp = Self {
            hyper,
            inv_l2,
            dim,
            outputs,
            x,
            y,
            chol: Vec::new(),
            alpha: Vec::new(),
            jitter: JITTER,
        };
        gp.factorize()?;
        Ok(gp)
    }

    pub fn n(&self) -> usize {
        self.x.len() / self.dim
    }
    pub fn dim(&self) -> usize {
        self.dim
    }
    pub fn outputs(&self) -> usize {
        self.outputs
    }
    pub fn hyper(&self) -> &Hyper {
        &self.hyper
    }
    /// The diagonal jitter actually used (1e-10 unless factorising needed more).
    pub fn jitter(&self) -> f64 {
        self.jitter
    }
    pub fn input(&self, i: usize) -> &[f64] {
        &self.x[i * self.dim..(i + 1) * self.dim]
    }
    pub fn label(&self, i: usize) -> &[f64] {
        &self.y[i * self.outputs..(i + 1) * self.outputs]
    }
    pub fn inputs(&self) -> &[f64] {
        &self.x
    }
    pub fn labels(&self) -> &[f64] {
        &self.y
    }
    /// The packed Cholesky factor (row-major lower triangle).
    pub fn cholesky_packed(&self) -> &[f64] {
        &self.chol
    }

    fn kernel_row(&self, i: usize, out: &mut Vec<f64>) {
        out.clear();
        let xi = self.input(i);
        for j in 0..i {
            out.push(self.hyper.k(xi, self.input(j)));
        }
        out.push(self.hyper.sigma_f2 + self.hyper.noise + self.jitter);
    }

    /// Full factorisation, raising the jitter tenfold on failure.
    fn factorize(&mut self) -> Result<()> {
        let n = self.n();
        let mut row = Vec::with_capacity(n);
        'retry: for _ in 0..=JITTER_RETRIES {
            self.chol.clear();
            self.chol.reserve(linalg::row_start(n));
            for i in 0..n {
                self.kernel_row(i, &mut row);
                if !linalg::append_row(&mut self.chol, i, &row) {
                    self.jitter *= 10.0;
                    continue 'retry;
                }
            }
            self.recompute_alpha_all();
            return Ok(());
        }
        Err(PolicyError::NotPositiveDefinite {
            jitter: self.jitter,
        })
    }

    fn recompute_alpha_all(&mut self) {
        self.alpha.clear();
        self.alpha.resize(self.y.len(), 0.0);
        for c in 0..self.outputs {
            self.recompute_alpha(c);
        }
    }

    /// α[:, c] = K⁻¹ y[:, c] by two triangular solves: O(N²).
    fn recompute_alpha(&mut self, c: usize) {
        let (n, m) = (self.n(), self.outputs);
        let b = &mut self.alpha[c * n..(c + 1) * n];
        for (i, v) in b.iter_mut().enumerate() {
            *v = self.y[i * m + c];
        }
        linalg::solve_lower(&self.chol, b);
        linalg::solve_upper_t(&self.chol, b);
    }

    /// α of output `c`.
    fn alpha_col(&self, c: usize) -> &[f64] {
        let n = self.n();
        &self.alpha[c * n..(c + 1) * n]
    }

    /// Log marginal likelihood summed over outputs.
    pub fn log_marginal_likelihood(&self) -> f64 {
        let n = self.n();
        let logdet: f64 = (0..n)
            .map(|i| self.chol[linalg::row_start(i) + i].ln())
            .sum();
        let m = self.outputs;
        let fit: f64 = (0..m)
            .map(|c| {
                let a = self.alpha_col(c);
                (0..n).map(|i| self.y[i * m + c] * a[i]).sum::<f64>()
            })
            .sum();
        -0.5 * fit
            - self.outputs as f64 * (logdet + 0.5 * n as f64 * (2.0 * std::f64::consts::PI).ln())
    }

    /// A workspace sized for this GP.
    pub fn workspace(&self) -> GpWorkspace {
        let mut ws = GpWorkspace::default();
        ws.ensure(self.n(), self.dim, self.outputs);
        ws
    }

    /// Mean (all outputs), variance, its gradient and the most correlated sample at `x`.
    /// Allocation-free once `ws` matches the GP's size.
    pub fn query(&self, x: &[f64], ws: &mut GpWorkspace) -> QueryStats {
        let (n, d, m) = (self.n(), self.dim, self.outputs);
        ws.ensure(n, d, m);
        // Squared scaled distances first (a loop without calls), then the exponentials.
        if d == 3 {
            let (x0, x1, x2) = (x[0], x[1], x[2]);
            let (l0, l1, l2) = (self.inv_l2[0], self.inv_l2[1], self.inv_l2[2]);
            for (k, xi) in ws.k.iter_mut().zip(self.x.chunks_exact(3)) {
                let (t0, t1, t2) = (x0 - xi[0], x1 - xi[1], x2 - xi[2]);
                *k = t0 * t0 * l0 + t1 * t1 * l1 + t2 * t2 * l2;
            }
        } else {
            for (k, xi) in ws.k.iter_mut().zip(self.x.chunks_exact(d)) {
                let mut r2 = 0.0;
                for a in 0..d {
                    let t = x[a] - xi[a];
                    r2 += t * t * self.inv_l2[a];
                }
                *k = r2;
            }
        }
        kernel::kernel_from_sq(&mut ws.k, self.hyper.sigma_f2);
        let mut best = (f64::NEG_INFINITY, 0usize);
        for (i, &k) in ws.k.iter().enumerate() {
            if k > best.0 {
                best = (k, i);
            }
        }
        for c in 0..m {
            ws.mean[c] = linalg::dense::dot(&ws.k, self.alpha_col(c));
        }
        // Columns: k*, then ∂k*/∂x_a = k (xᵢ − x)_a / l_a². One forward pass: w = L⁻¹[k*, J].
        let (quad, grad) = (&mut 0.0f64, &mut ws.grad);
        if d == 3 {
            for i in 0..n {
                let xi = &self.x[i * 3..i * 3 + 3];
                let k = ws.k[i];
                ws.w4[i] = [
                    k,
                    k * (xi[0] - x[0]) * self.inv_l2[0],
                    k * (xi[1] - x[1]) * self.inv_l2[1],
                    k * (xi[2] - x[2]) * self.inv_l2[2],
                ];
            }
            linalg::solve_lower4(&self.chol, &mut ws.w4);
            let mut acc = [0.0f64; 4];
            for w in &ws.w4 {
                for c in 0..4 {
                    acc[c] += w[0] * w[c];
                }
            }
            *quad = acc[0];
            for a in 0..3 {
                grad[a] = -2.0 * acc[a + 1];
            }
        } else {
            let r = d + 1;
            for i in 0..n {
                let xi = &self.x[i * d..(i + 1) * d];
                let k = ws.k[i];
                ws.wdyn[i * r] = k;
                for a in 0..d {
                    ws.wdyn[i * r + 1 + a] = k * (xi[a] - x[a]) * self.inv_l2[a];
                }
            }
            linalg::solve_lower_dyn(&self.chol, &mut ws.wdyn, r);
            *quad = (0..n).map(|i| ws.wdyn[i * r] * ws.wdyn[i * r]).sum();
            for a in 0..d {
                grad[a] = -2.0
                    * (0..n)
                        .map(|i| ws.wdyn[i * r] * ws.wdyn[i * r + 1 + a])
                        .sum::<f64>();
            }
        }
        let maxv = self.hyper.max_variance();
        let variance = (maxv - *quad).max(0.0);
        QueryStats {
            variance,
            normalized_variance: (variance / maxv).clamp(0.0, 1.0),
            epistemic: ((variance - self.hyper.noise) / self.hyper.sigma_f2).clamp(0.0, 1.0),
            most_correlated: best.1,
        }
    }

    /// Only the mean of output `c` at `x` (the kernel vector must be in `ws` from a query at x).
    pub fn mean_from_kstar(&self, ws: &GpWorkspace, c: usize) -> f64 {
        linalg::dense::dot(&ws.k, self.alpha_col(c))
    }

    /// Prediction of output `c` at training sample `j` (minimum-uncertainty inference):
    /// k(ξⱼ, X)ᵀα = y − (σn² + jitter)·α, exact, O(1).
    pub fn mean_at_sample(&self, j: usize, c: usize) -> f64 {
        self.y[j * self.outputs + c]
            - (self.hyper.noise + self.jitter) * self.alpha[c * self.n() + j]
    }

    /// Spreads a correction `eps` on output `c` at `x`: yᵢ += eps·k(xᵢ,x)/(σf²+σn²), clipped to
    /// `clip`, then refreshes α for that output (O(N²)).
    pub fn spread(&mut self, x: &[f64], c: usize, eps: f64, clip: (f64, f64)) {
        let norm = 1.0 / self.hyper.max_variance();
        for i in 0..self.n() {
            let k = self.hyper.k(self.input(i), x) * norm;
            let v = &mut self.y[i * self.outputs + c];
            *v = (*v + eps * k).clamp(clip.0, clip.1);
        }
        self.recompute_alpha(c);
    }

    /// Replaces output `c`'s labels.
    pub fn set_output(&mut self, c: usize, values: &[f64]) -> Result<()> {
        if values.len() != self.n() || values.iter().any(|v| !v.is_finite()) {
            return Err(invalid("label column must have one finite value per point"));
        }
        for (i, v) in values.iter().enumerate() {
            self.y[i * self.outputs + c] = *v;
        }
        self.recompute_alpha(c);
        Ok(())
    }

    /// Appends a training point: one new factor row (O(N²)) instead of refactorising.
    pub fn insert(&mut self, x: &[f64], labels: &[f64]) -> Result<()> {
        if x.len() != self.dim || labels.len() != self.outputs {
            return Err(invalid("inserted point has the wrong dimensions"));
        }
        if x.iter().chain(labels).any(|v| !v.is_finite()) {
            return Err(invalid("inserted point must be finite"));
        }
        let n = self.n();
        let mut row: Vec<f64> = (0..n).map(|j| self.hyper.k(x, self.input(j))).collect();
        row.push(self.hyper.max_variance() + self.jitter);
        self.x.extend_from_slice(x);
        self.y.extend_from_slice(labels);
        if !linalg::append_row(&mut self.chol, n, &row) {
            // Numerically a duplicate point: fall back to a full (jitter-raising) factorisation.
            return self.factorize();
        }
        self.recompute_alpha_all();
        Ok(())
    }

    /// Refactorises from scratch (used by tests to check the incremental update).
    pub fn refactorized(&self) -> Result<Self> {
        Self::from_rows(
            self.x.clone(),
            self.y.clone(),
            self.dim,
            self.outputs,
            self.hyper.clone(),
        )
    }
}
