//! The scalar base cases of the recursive kernels in `dense.rs`: blocks of at most `BASE`
//! columns, each kernel compiled twice (baseline, and AVX2 with fused multiply-add for CPUs that
//! have it, chosen at run time).

#[cfg(target_arch = "x86_64")]
use crate::linalg::Fused;
use crate::linalg::{MulAdd, Plain};

use super::M;

#[inline(always)]
pub(super) fn axpy<A: MulAdd>(y: &mut [f64], a: f64, x: &[f64]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi = A::madd(a, *xi, *yi);
    }
}

#[inline(always)]
pub(super) fn dot_with<A: MulAdd>(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut acc = [0.0f64; 8];
    for (x, y) in a.chunks_exact(8).zip(b.chunks_exact(8)) {
        for k in 0..8 {
            acc[k] = A::madd(x[k], y[k], acc[k]);
        }
    }
    let mut s = ((acc[0] + acc[4]) + (acc[1] + acc[5])) + ((acc[2] + acc[6]) + (acc[3] + acc[7]));
    for k in n - n % 8..n {
        s = A::madd(a[k], b[k], s);
    }
    s
}

/// Σ aᵢbᵢ with eight partial sums (vectorises; fixed order, so reproducible).
pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    dot_with::<Plain>(a, b)
}

/// Defines a base-case kernel once, generic over the multiply-add, and runs it compiled for
/// AVX2 with fused multiply-add where the CPU has that (detected at run time).
macro_rules! base_kernel {
    ($(#[$doc:meta])* $vis:vis fn $name:ident<$A:ident>($($arg:ident: $ty:ty),*) $(-> $ret:ty)? $body:block) => {
        $(#[$doc])*
        $vis fn $name($($arg: $ty),*) $(-> $ret)? {
            #[inline(always)]
            fn imp<$A: MulAdd>($($arg: $ty),*) $(-> $ret)? $body
            #[cfg(target_arch = "x86_64")]
            #[target_feature(enable = "avx2,fma")]
            unsafe fn fused($($arg: $ty),*) $(-> $ret)? {
                imp::<Fused>($($arg),*)
            }
            #[cfg(test)]
            if super::tests::PLAIN_ONLY.get() {
                return imp::<Plain>($($arg),*);
            }
            #[cfg(target_arch = "x86_64")]
            if std::arch::is_x86_feature_detected!("avx2")
                && std::arch::is_x86_feature_detected!("fma")
            {
                // SAFETY: the CPU supports the features `fused` is compiled for.
                return unsafe { fused($($arg),*) };
            }
            imp::<Plain>($($arg),*)
        }
    };
}

base_kernel! {
    /// Base case of `potrf`.
    pub(super) fn potrf_base<A>(a: M) -> bool {
        let n = a.r;
        for j in 0..n {
            let d = a.get(j, j);
            if !(d > 0.0 && d.is_finite()) {
                return false;
            }
            let d = d.sqrt();
            a.set(j, j, d);
            let cj = a.col(j, j + 1);
            for v in cj.iter_mut() {
                *v /= d;
            }
            for k in j + 1..n {
                let f = cj[k - j - 1];
                axpy::<A>(a.col(k, k), -f, &cj[k - j - 1..]);
            }
        }
        true
    }
}

base_kernel! {
    /// Base case of `trsm_rlt`.
    pub(super) fn trsm_rlt_base<A>(b: M, l: M) {
        let k = l.r;
        for j in 0..k {
            let bj = b.col(j, 0);
            for p in 0..j {
                axpy::<A>(bj, -l.get(j, p), b.col(p, 0));
            }
            let d = l.get(j, j);
            for v in bj.iter_mut() {
                *v /= d;
            }
        }
    }
}

base_kernel! {
    /// Base case of `syrk_ln`.
    pub(super) fn syrk_ln_base<A>(c: M, a: M, alpha: f64) {
        let n = c.r;
        for j in 0..n {
            let cj = c.col(j, j);
            for p in 0..a.c {
                axpy::<A>(cj, alpha * a.get(j, p), a.col(p, j));
            }
        }
    }
}

base_kernel! {
    /// Base case of `syrk_lt`.
    pub(super) fn syrk_lt_base<A>(c: M, a: M, alpha: f64) {
        let k = c.r;
        for j in 0..k {
            let aj = a.col(j, 0);
            for i in j..k {
                c.set(i, j, c.get(i, j) + alpha * dot_with::<A>(a.col(i, 0), aj));
            }
        }
    }
}

base_kernel! {
    /// Base case of `trsm_ll`.
    pub(super) fn trsm_ll_base<A>(b: M, l: M) {
        let m = l.r;
        for c in 0..b.c {
            let bc = b.col(c, 0);
            for p in 0..m {
                let v = bc[p] / l.get(p, p);
                bc[p] = v;
                axpy::<A>(&mut bc[p + 1..], -v, l.col(p, p + 1));
            }
        }
    }
}

base_kernel! {
    /// Base case of `trsm_llt`.
    pub(super) fn trsm_llt_base<A>(b: M, l: M) {
        let m = l.r;
        for c in 0..b.c {
            let bc = b.col(c, 0);
            for p in (0..m).rev() {
                let s = bc[p] - dot_with::<A>(l.col(p, p + 1), &bc[p + 1..]);
                bc[p] = s / l.get(p, p);
            }
        }
    }
}

base_kernel! {
    /// Base case of `trmm_rl`.
    pub(super) fn trmm_rl_base<A>(b: M, t: M) {
        let k = t.r;
        for j in 0..k {
            let bj = b.col(j, 0);
            let d = t.get(j, j);
            for v in bj.iter_mut() {
                *v *= d;
            }
            for p in j + 1..k {
                axpy::<A>(bj, t.get(p, j), b.col(p, 0));
            }
        }
    }
}

base_kernel! {
    /// Base case of `trmm_llt`.
    pub(super) fn trmm_llt_base<A>(b: M, l: M) {
        let m = l.r;
        for c in 0..b.c {
            let bc = b.col(c, 0);
            for i in 0..m {
                bc[i] = dot_with::<A>(l.col(i, i), &bc[i..]);
            }
        }
    }
}

base_kernel! {
    /// Base case of `trtri`.
    pub(super) fn trtri_base<A>(a: M) {
        let n = a.r;
        for j in (0..n).rev() {
            let ajj = 1.0 / a.get(j, j);
            a.set(j, j, ajj);
            // x ← −ajj · T·x with T = the already inverted trailing block.
            let x = a.col(j, j + 1);
            for p in (0..x.len()).rev() {
                let xp = x[p];
                axpy::<A>(&mut x[p + 1..], xp, a.col(j + 1 + p, j + 2 + p));
                x[p] = a.get(j + 1 + p, j + 1 + p) * xp;
            }
            for v in x.iter_mut() {
                *v *= -ajj;
            }
        }
    }
}

base_kernel! {
    /// Base case of `lauum`.
    pub(super) fn lauum_base<A>(a: M) {
        let n = a.r;
        for i in 0..n {
            // Row i of LᵀL: Σ_{p ≥ i} L[p,i]·L[p,j]; rows below i are still L's.
            for j in 0..i {
                a.set(i, j, dot_with::<A>(a.col(i, i), a.col(j, i)));
            }
            let ci = a.col(i, i);
            a.set(i, i, dot_with::<A>(ci, ci));
        }
    }
}
