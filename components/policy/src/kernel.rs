//! The kernel σf²·exp(−½ Σ (xᵢ−x'ᵢ)²/lᵢ²) + σn²·δ and its hyper-parameter bounds.

#[cfg(target_arch = "x86_64")]
use crate::linalg::Fused;
use crate::linalg::{MulAdd, Plain};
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
    /// The authors' initial values (their ILoSA code; docs/POLICY.md) for `dim` inputs.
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
    /// The authors' bounds (their ILoSA code; docs/POLICY.md).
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

/// v ← σf²·exp(−v/2) for squared scaled distances v ≥ 0: the kernel values from the distances.
///
/// A call-free exponential the compiler vectorises (Cody–Waite reduction by ln 2, degree-13
/// Taylor polynomial, 2ⁿ built from bits; within 2 ulp of libm's), with fused multiply-add where
/// the CPU has it. Exponents below −708 (results near the subnormal range) take libm's `exp`.
pub fn kernel_from_sq(v: &mut [f64], sigma_f2: f64) {
    let largest = v.iter().fold(0.0f64, |m, &x| m.max(x));
    let fast = largest <= 2.0 * 708.0; // false for NaN too
    if !fast {
        // Some point is ~37 length-scales away (or NaN): the exact scalar route for all.
        for x in v.iter_mut() {
            *x = sigma_f2 * (-0.5 * *x).exp();
        }
        return;
    }
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
        // SAFETY: the CPU supports the features this function is compiled for.
        unsafe { kernel_from_sq_fma(v, sigma_f2) };
        return;
    }
    kernel_from_sq_impl::<Plain>(v, sigma_f2);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn kernel_from_sq_fma(v: &mut [f64], sigma_f2: f64) {
    kernel_from_sq_impl::<Fused>(v, sigma_f2);
}

#[inline(always)]
fn kernel_from_sq_impl<M: MulAdd>(v: &mut [f64], sigma_f2: f64) {
    for x in v.iter_mut() {
        *x = sigma_f2 * exp_fast::<M>(-0.5 * *x);
    }
}

/// exp(x) for −708 ≤ x ≤ 0 without calls or branches.
#[inline(always)]
fn exp_fast<M: MulAdd>(x: f64) -> f64 {
    const LOG2E: f64 = std::f64::consts::LOG2_E;
    // ln 2 split so that n·LN2_HI is exact for |n| < 2¹¹ (fdlibm's constants)
    const LN2_HI: f64 = 6.931_471_803_691_238e-1;
    const LN2_LO: f64 = 1.908_214_929_270_587_7e-10;
    // 1.5·2⁵²: adding it rounds to an integer that lands in the low mantissa bits
    const SHIFT: f64 = 6_755_399_441_055_744.0;
    const C: [f64; 14] = [
        1.0,
        1.0,
        1.0 / 2.0,
        1.0 / 6.0,
        1.0 / 24.0,
        1.0 / 120.0,
        1.0 / 720.0,
        1.0 / 5040.0,
        1.0 / 40320.0,
        1.0 / 362880.0,
        1.0 / 3628800.0,
        1.0 / 39916800.0,
        1.0 / 479001600.0,
        1.0 / 6227020800.0,
    ];
    let t = M::madd(x, LOG2E, SHIFT);
    let n = t - SHIFT;
    let r = M::madd(-n, LN2_LO, M::madd(-n, LN2_HI, x));
    let mut p = C[13];
    for k in (0..13).rev() {
        p = M::madd(p, r, C[k]);
    }
    let e = t.to_bits().wrapping_sub(SHIFT.to_bits());
    p * f64::from_bits(e.wrapping_add(1023) << 52)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check(v: &[f64], got: &[f64], sf2: f64) {
        for (x, g) in v.iter().zip(got) {
            let want = sf2 * (-0.5 * x).exp();
            // 2 ulp, or a few subnormal steps where σf² scales the result below 2⁻¹⁰²²
            assert!(
                (g - want).abs() <= 4.5e-16 * want.abs() + 1e-322,
                "r²={x}: {g} vs {want}"
            );
        }
    }

    #[test]
    fn fast_kernel_exponential_matches_libm() {
        // Dense over the whole fast range, around the reduction's rounding edges, and zero.
        let mut v: Vec<f64> = (0..20000).map(|i| i as f64 * 0.0708).collect();
        v.extend((1..2000).map(|k| 2.0 * k as f64 * std::f64::consts::LN_2 * 0.5));
        v.extend([0.0, 1e-300, 1e-17, 1415.9, 1416.0]);
        for sf2 in [1.0, 0.013] {
            let mut plain = v.clone();
            kernel_from_sq_impl::<Plain>(&mut plain, sf2);
            check(&v, &plain, sf2);
            let mut got = v.clone();
            kernel_from_sq(&mut got, sf2);
            check(&v, &got, sf2);
        }
    }

    #[test]
    fn far_points_take_the_exact_route() {
        let v = vec![0.3, 1500.0, 2000.0, 1e6];
        let mut got = v.clone();
        kernel_from_sq(&mut got, 0.5);
        for (x, g) in v.iter().zip(&got) {
            assert_eq!(*g, 0.5 * (-0.5 * x).exp());
        }
    }
}
