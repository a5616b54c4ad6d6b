//! Dense column-major lower-triangular kernels for the likelihood fit: Cholesky, triangular
//! solves, triangular inverse and LᵀL (LAPACK's potrf, trsm, trtri and lauum).
//!
//! Every routine splits its matrix in halves recursively, so nearly all of the O(n³) work lands
//! in matrix products (matrixmultiply's gemm, which picks its SIMD kernel at run time) and the
//! scalar base cases only ever touch blocks of at most `BASE` columns that stay in cache.
//! Only the lower triangle is read or written; the strict upper triangle is left as it was.

mod base;

pub(crate) use base::dot;
use base::*;
use matrixmultiply::dgemm;

/// Largest block handled by the scalar base cases.
const BASE: usize = 32;

/// A column-major view into a matrix owned by one of the public entry points. Views derived from
/// one entry point's `&mut [f64]` never outlive the call, and the algorithms below only ever hold
/// views of disjoint regions at once (noted where it is not obvious).
#[derive(Clone, Copy)]
struct M {
    p: *mut f64,
    r: usize,
    c: usize,
    ld: usize,
}

impl M {
    fn new(a: &mut [f64], r: usize, c: usize) -> Self {
        assert!(a.len() >= r * c, "matrix buffer too small");
        M {
            p: a.as_mut_ptr(),
            r,
            c,
            ld: r.max(1),
        }
    }

    fn sub(self, i: usize, j: usize, r: usize, c: usize) -> M {
        assert!(i + r <= self.r && j + c <= self.c);
        M {
            // SAFETY: (i, j) lies inside this view, hence inside the owning buffer (or one past
            // it for an empty view).
            p: unsafe { self.p.add(i + j * self.ld) },
            r,
            c,
            ld: self.ld,
        }
    }

    /// Rows `i..` of column j. Distinct columns never overlap (r ≤ ld).
    #[allow(clippy::mut_from_ref)]
    fn col<'a>(self, j: usize, i: usize) -> &'a mut [f64] {
        assert!(j < self.c && i <= self.r);
        // SAFETY: in bounds; callers hold at most one mutable slice of any column at a time.
        unsafe { std::slice::from_raw_parts_mut(self.p.add(i + j * self.ld), self.r - i) }
    }

    fn get(self, i: usize, j: usize) -> f64 {
        assert!(i < self.r && j < self.c);
        // SAFETY: in bounds.
        unsafe { *self.p.add(i + j * self.ld) }
    }

    fn set(self, i: usize, j: usize, v: f64) {
        assert!(i < self.r && j < self.c);
        // SAFETY: in bounds.
        unsafe { *self.p.add(i + j * self.ld) = v }
    }
}

/// C ← α·op(A)·op(B) + C, op = transpose where the flag says so.
fn gemm(alpha: f64, a: M, ta: bool, b: M, tb: bool, c: M) {
    let (m, k) = if ta { (a.c, a.r) } else { (a.r, a.c) };
    let n = if tb { b.r } else { b.c };
    assert!(c.r == m && c.c == n && (if tb { b.c } else { b.r }) == k);
    if m == 0 || n == 0 || k == 0 {
        return;
    }
    let st = |v: M, t: bool| {
        if t {
            (v.ld as isize, 1)
        } else {
            (1, v.ld as isize)
        }
    };
    let ((rsa, csa), (rsb, csb)) = (st(a, ta), st(b, tb));
    // SAFETY: the views are in bounds of live buffers and C does not overlap A or B (every call
    // site multiplies blocks of disjoint regions).
    unsafe {
        dgemm(
            m,
            k,
            n,
            alpha,
            a.p,
            rsa,
            csa,
            b.p,
            rsb,
            csb,
            1.0,
            c.p,
            1,
            c.ld as isize,
        )
    }
}

fn half(n: usize) -> usize {
    // Multiples of 8 keep gemm's blocks aligned with its micro-kernel.
    let h = n / 2;
    if h > 16 { h & !7 } else { h }
}

/// The recursion's split of a square matrix: [A11 ·; A21 A22] at [`half`] of its order.
fn lower_blocks(a: M) -> (M, M, M) {
    let n1 = half(a.r);
    let n2 = a.r - n1;
    (
        a.sub(0, 0, n1, n1),
        a.sub(n1, 0, n2, n1),
        a.sub(n1, n1, n2, n2),
    )
}

// ------------------------------------------------------------------------------ Cholesky

fn potrf(a: M) -> bool {
    if a.r <= BASE {
        return potrf_base(a);
    }
    let (a11, a21, a22) = lower_blocks(a);
    if !potrf(a11) {
        return false;
    }
    trsm_rlt(a21, a11);
    syrk_ln(a22, a21, -1.0);
    potrf(a22)
}

/// B ← B·L⁻ᵀ (B m×k, L k×k lower).
fn trsm_rlt(b: M, l: M) {
    let k = l.r;
    if k <= BASE {
        trsm_rlt_base(b, l);
        return;
    }
    let k1 = half(k);
    let k2 = k - k1;
    let (b1, b2) = (b.sub(0, 0, b.r, k1), b.sub(0, k1, b.r, k2));
    trsm_rlt(b1, l.sub(0, 0, k1, k1));
    gemm(-1.0, b1, false, l.sub(k1, 0, k2, k1), true, b2);
    trsm_rlt(b2, l.sub(k1, k1, k2, k2));
}

/// lower(C) += α·A·Aᵀ (C n×n, A n×k).
fn syrk_ln(c: M, a: M, alpha: f64) {
    let n = c.r;
    if n <= BASE {
        syrk_ln_base(c, a, alpha);
        return;
    }
    let n1 = half(n);
    let n2 = n - n1;
    let (a1, a2) = (a.sub(0, 0, n1, a.c), a.sub(n1, 0, n2, a.c));
    syrk_ln(c.sub(0, 0, n1, n1), a1, alpha);
    gemm(alpha, a2, false, a1, true, c.sub(n1, 0, n2, n1));
    syrk_ln(c.sub(n1, n1, n2, n2), a2, alpha);
}

/// lower(C) += α·Aᵀ·A (C k×k, A m×k).
fn syrk_lt(c: M, a: M, alpha: f64) {
    let k = c.r;
    if k <= BASE {
        syrk_lt_base(c, a, alpha);
        return;
    }
    let k1 = half(k);
    let k2 = k - k1;
    let (a1, a2) = (a.sub(0, 0, a.r, k1), a.sub(0, k1, a.r, k2));
    syrk_lt(c.sub(0, 0, k1, k1), a1, alpha);
    gemm(alpha, a2, true, a1, false, c.sub(k1, 0, k2, k1));
    syrk_lt(c.sub(k1, k1, k2, k2), a2, alpha);
}

// ------------------------------------------------------------------------------ solves

/// B ← L⁻¹·B (L m×m lower, B m×k).
fn trsm_ll(b: M, l: M) {
    let m = l.r;
    if m <= BASE {
        trsm_ll_base(b, l);
        return;
    }
    let m1 = half(m);
    let m2 = m - m1;
    let (b1, b2) = (b.sub(0, 0, m1, b.c), b.sub(m1, 0, m2, b.c));
    trsm_ll(b1, l.sub(0, 0, m1, m1));
    gemm(-1.0, l.sub(m1, 0, m2, m1), false, b1, false, b2);
    trsm_ll(b2, l.sub(m1, m1, m2, m2));
}

/// B ← L⁻ᵀ·B (L m×m lower, B m×k).
fn trsm_llt(b: M, l: M) {
    let m = l.r;
    if m <= BASE {
        trsm_llt_base(b, l);
        return;
    }
    let m1 = half(m);
    let m2 = m - m1;
    let (b1, b2) = (b.sub(0, 0, m1, b.c), b.sub(m1, 0, m2, b.c));
    trsm_llt(b2, l.sub(m1, m1, m2, m2));
    gemm(-1.0, l.sub(m1, 0, m2, m1), true, b2, false, b1);
    trsm_llt(b1, l.sub(0, 0, m1, m1));
}

// ------------------------------------------------------------------------------ inverse

/// B ← B·T (B m×k, T k×k lower).
fn trmm_rl(b: M, t: M) {
    let k = t.r;
    if k <= BASE {
        trmm_rl_base(b, t);
        return;
    }
    let k1 = half(k);
    let k2 = k - k1;
    let (b1, b2) = (b.sub(0, 0, b.r, k1), b.sub(0, k1, b.r, k2));
    trmm_rl(b1, t.sub(0, 0, k1, k1));
    gemm(1.0, b2, false, t.sub(k1, 0, k2, k1), false, b1);
    trmm_rl(b2, t.sub(k1, k1, k2, k2));
}

/// B ← Lᵀ·B (L m×m lower, B m×k).
fn trmm_llt(b: M, l: M) {
    let m = l.r;
    if m <= BASE {
        trmm_llt_base(b, l);
        return;
    }
    let m1 = half(m);
    let m2 = m - m1;
    let (b1, b2) = (b.sub(0, 0, m1, b.c), b.sub(m1, 0, m2, b.c));
    trmm_llt(b1, l.sub(0, 0, m1, m1));
    gemm(1.0, l.sub(m1, 0, m2, m1), true, b2, false, b1);
    trmm_llt(b2, l.sub(m1, m1, m2, m2));
}

/// In place L ← L⁻¹ (lower).
fn trtri(a: M) {
    if a.r <= BASE {
        trtri_base(a);
        return;
    }
    let (a11, a21, a22) = lower_blocks(a);
    // [L11 0; L21 L22]⁻¹ = [L11⁻¹ 0; −L22⁻¹·L21·L11⁻¹ L22⁻¹]
    trtri(a11);
    trmm_rl(a21, a11);
    trsm_ll(a21, a22);
    for j in 0..a11.c {
        for v in a21.col(j, 0) {
            *v = -*v;
        }
    }
    trtri(a22);
}

/// In place lower(A) ← Lᵀ·L for the lower-triangular L in A.
fn lauum(a: M) {
    if a.r <= BASE {
        lauum_base(a);
        return;
    }
    let (a11, a21, a22) = lower_blocks(a);
    // LᵀL = [L11ᵀL11 + L21ᵀL21, ·; L22ᵀL21, L22ᵀL22]
    lauum(a11);
    syrk_lt(a11, a21, 1.0);
    trmm_llt(a21, a22);
    lauum(a22);
}

// ------------------------------------------------------------------------------ entry points

/// Cholesky factor in place: the lower triangle of the n×n column-major `a` (symmetric A, read
/// from its lower triangle) becomes L with A = LLᵀ. False if A is not positive definite.
pub fn cholesky(a: &mut [f64], n: usize) -> bool {
    potrf(M::new(a, n, n))
}

/// B ← L⁻¹B for the n×n factor `l` and the n×k column-major `b`.
pub fn solve_lower(l: &mut [f64], n: usize, b: &mut [f64], k: usize) {
    trsm_ll(M::new(b, n, k), M::new(l, n, n));
}

/// B ← L⁻ᵀB.
pub fn solve_lower_t(l: &mut [f64], n: usize, b: &mut [f64], k: usize) {
    trsm_llt(M::new(b, n, k), M::new(l, n, n));
}

/// The lower triangle of (LLᵀ)⁻¹ in place of the factor L.
pub fn inverse_from_cholesky(a: &mut [f64], n: usize) {
    let m = M::new(a, n, n);
    trtri(m);
    lauum(m);
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DMatrix;

    fn spd(n: usize) -> DMatrix<f64> {
        let b = DMatrix::from_fn(n, n, |i, j| ((i * 31 + j * 17) % 23) as f64 / 23.0 - 0.4);
        &b * b.transpose() + DMatrix::identity(n, n) * n as f64 * 0.1
    }

    fn lower(a: &[f64], n: usize) -> DMatrix<f64> {
        DMatrix::from_fn(n, n, |i, j| if i >= j { a[i + j * n] } else { 0.0 })
    }

    thread_local! {
        /// Runs the base cases without fused multiply-add in this test thread.
        pub(super) static PLAIN_ONLY: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
    }

    #[test]
    fn factor_solves_and_inverse_match_nalgebra() {
        for plain in [false, true] {
            PLAIN_ONLY.set(plain);
            factor_solves_and_inverse(plain);
        }
    }

    fn factor_solves_and_inverse(plain: bool) {
        // Sizes below, at and well above the base block, odd and even splits.
        for n in [1usize, 7, 32, 33, 70, 150] {
            let a = spd(n);
            let mut buf: Vec<f64> = a.as_slice().to_vec();
            // Junk in the strict upper triangle must be neither read nor changed.
            for j in 0..n {
                for i in 0..j {
                    buf[i + j * n] = f64::NAN;
                }
            }
            assert!(cholesky(&mut buf, n));
            let l = lower(&buf, n);
            let l_ref = a.clone().cholesky().unwrap().l();
            assert!(
                (&l - &l_ref).amax() < 1e-12 * l_ref.amax(),
                "n={n} plain={plain}"
            );
            let b0 = DMatrix::from_fn(n, 3, |i, j| (i as f64 * 0.3 + j as f64).sin());
            let mut b = b0.as_slice().to_vec();
            solve_lower(&mut buf, n, &mut b, 3);
            solve_lower_t(&mut buf, n, &mut b, 3);
            let x = DMatrix::from_column_slice(n, 3, &b);
            assert!((&a * &x - &b0).amax() < 1e-10, "n={n} solve");
            inverse_from_cholesky(&mut buf, n);
            let inv = a.clone().cholesky().unwrap().inverse();
            for j in 0..n {
                for i in 0..n {
                    if i >= j {
                        let e = (buf[i + j * n] - inv[(i, j)]).abs();
                        assert!(e < 1e-11 * inv.amax(), "n={n} inverse ({i},{j})");
                    } else {
                        assert!(buf[i + j * n].is_nan(), "n={n} upper touched");
                    }
                }
            }
        }
    }

    #[test]
    fn indefinite_is_reported() {
        for n in [3usize, 40] {
            let mut a = spd(n);
            a[(n - 1, n - 1)] = -1.0;
            let mut buf = a.as_slice().to_vec();
            assert!(!cholesky(&mut buf, n), "n={n}");
        }
    }
}
