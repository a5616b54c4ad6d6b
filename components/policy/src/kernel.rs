//! The kernel σf²·exp(−½ Σ (xᵢ−x'ᵢ)²/lᵢ²) + σn²·δ and its hyper-parameter bounds.

use serde::{Deserialize, Serialize};

/// Diagonal jitter added to K (scikit-learn's `alpha` default), raised only if factorising fails.
pub const JITTER: f64 = 1e-10;

/// Kernel hyper-parameters: signal variance σf², one length-scale per input, noise variance σn².
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Hyper {
    pub sigma_f2: f64,
    pub lengthscales: Vec<f64>,
    pub noise: f64,
}

impl Hyper {
    /// The authors' initial values (REFERENCE.md sec. 1) for `dim` inputs.
    pub fn authors_init(dim: usize) -> Self {
        Self {
            sigma_f2: 0.01,
            lengthscales: vec![0.1; dim],
            noise: 2.5e-4,
        }
    }

    pub fn dim(&self) -> usize {
        self.lengthscales.len()
    }

    /// Prior variance of an observation: σf² + σn² (the "max variance").
    pub fn max_variance(&self) -> f64 {
        self.sigma_f2 + self.noise
    }

    /// Noise-free kernel between two points.
    pub fn k(&self, a: &[f64], b: &[f64]) -> f64 {
        let mut r2 = 0.0;
        for ((ai, bi), l) in a.iter().zip(b).zip(&self.lengthscales) {
            let d = (ai - bi) / l;
            r2 += d * d;
        }
        self.sigma_f2 * (-0.5 * r2).exp()
    }

    /// Parameters in log space: [ln σf², ln l₁.., ln σn²] (the optimiser's coordinates).
    pub fn to_log(&self) -> Vec<f64> {
        let mut v = Vec::with_capacity(self.dim() + 2);
        v.push(self.sigma_f2.ln());
        v.extend(self.lengthscales.iter().map(|l| l.ln()));
        v.push(self.noise.ln());
        v
    }

    pub fn from_log(theta: &[f64]) -> Self {
        let n = theta.len();
        Self {
            sigma_f2: theta[0].exp(),
            lengthscales: theta[1..n - 1].iter().map(|t| t.exp()).collect(),
            noise: theta[n - 1].exp(),
        }
    }

    pub fn is_valid(&self) -> bool {
        let pos = |v: f64| v.is_finite() && v > 0.0;
        pos(self.sigma_f2)
            && pos(self.noise)
            && !self.lengthscales.is_empty()
            && self.lengthscales.iter().all(|&l| pos(l))
    }
}

/// Box bounds for bounded maximum likelihood (the same length-scale bounds for every input).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Bounds {
    pub sigma_f2: (f64, f64),
    pub lengthscale: (f64, f64),
    pub noise: (f64, f64),
}

impl Default for Bounds {
    /// The authors' bounds (REFERENCE.md sec. 1).
    fn default() -> Self {
        Self {
            sigma_f2: (5e-4, 0.04),
            lengthscale: (0.025, 0.1),
            noise: (1e-4, 5e-4),
        }
    }
}

impl Bounds {
    /// Lower and upper bounds in log space for `dim` inputs.
    pub fn log_box(&self, dim: usize) -> (Vec<f64>, Vec<f64>) {
        let mut lo = vec![self.sigma_f2.0.ln()];
        let mut hi = vec![self.sigma_f2.1.ln()];
        for _ in 0..dim {
            lo.push(self.lengthscale.0.ln());
            hi.push(self.lengthscale.1.ln());
        }
        lo.push(self.noise.0.ln());
        hi.push(self.noise.1.ln());
        (lo, hi)
    }

    pub fn is_valid(&self) -> bool {
        [self.sigma_f2, self.lengthscale, self.noise]
            .iter()
            .all(|&(lo, hi)| lo.is_finite() && hi.is_finite() && lo > 0.0 && lo <= hi)
    }
}
