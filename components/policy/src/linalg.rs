//! Packed lower-triangular Cholesky factor, row-major: row i holds L[i][0..=i] at offset i(i+1)/2.
//!
//! Row-wise (Cholesky–Banachiewicz) order means appending a point appends one row computed with
//! exactly the arithmetic a full refactorisation would do, and the query's forward substitution
//! streams the factor once, front to back, with contiguous dot products.

pub mod dense;

#[inline]
pub fn row_start(i: usize) -> usize {
    i * (i + 1) / 2
}

#[inline]
fn dot(a: &[f64], b: &[f64]) -> f64 {
    // Four partial sums: breaks the add dependency chain and lets the compiler vectorise.
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut acc = [0.0f64; 4];
    let chunks = n / 4;
    for c in 0..chunks {
        let i = 4 * c;
        acc[0] += a[i] * b[i];
        acc[1] += a[i + 1] * b[i + 1];
        acc[2] += a[i + 2] * b[i + 2];
        acc[3] += a[i + 3] * b[i + 3];
    }
    let mut s = (acc[0] + acc[1]) + (acc[2] + acc[3]);
    for i in 4 * chunks..n {
        s += a[i] * b[i];
    }
    s
}

/// Computes one new factor row from the new kernel row `k` (length n+1, last entry the diagonal)
/// given the first `n` rows in `l`, appending it. Returns false if the pivot is not positive.
pub fn append_row(l: &mut Vec<f64>, n: usize, k: &[f64]) -> bool {
    debug_assert_eq!(l.len(), row_start(n));
    let start = l.len();
    l.reserve(n + 1);
    for j in 0..n {
        let rj = row_start(j);
        let s = k[j] - dot(&l[start..start + j], &l[rj..rj + j]);
        let v = s / l[rj + j];
        l.push(v);
    }
    let d = k[n] - dot(&l[start..start + n], &l[start..start + n]);
    if !(d > 0.0 && d.is_finite()) {
        l.truncate(start);
        return false;
    }
    l.push(d.sqrt());
    true
}

/// Solves L z = b in place (b: n values).
pub fn solve_lower(l: &[f64], b: &mut [f64]) {
    for i in 0..b.len() {
        let r = row_start(i);
        let s = b[i] - dot(&l[r..r + i], &b[..i]);
        b[i] = s / l[r + i];
    }
}

/// Solves Lᵀ z = b in place.
pub fn solve_upper_t(l: &[f64], b: &mut [f64]) {
    for i in (0..b.len()).rev() {
        let r = row_start(i);
        let zi = b[i] / l[r + i];
        b[i] = zi;
        for (bj, lij) in b[..i].iter_mut().zip(&l[r..r + i]) {
            *bj -= lij * zi;
        }
    }
}

/// Forward substitution with four right-hand sides interleaved row-major in `w` (n × 4):
/// overwrites w with L⁻¹w. One pass over the factor serves all four columns; the factor is
/// the bulk of the memory traffic, so rows go in groups of four sharing each load of w[j], each
/// row with its own accumulator (independent add chains the compiler keeps in SIMD registers).
/// Uses fused multiply-add where the CPU has it (detected at run time, not assumed at build).
pub fn solve_lower4(l: &[f64], w: &mut [[f64; 4]]) {
    assert!(
        l.len() >= row_start(w.len()),
        "factor smaller than the system"
    );
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
        // SAFETY: the CPU supports the features this function is compiled for.
        unsafe { solve_lower4_fma(l, w) };
        return;
    }
    solve_lower4_impl::<Plain>(l, w);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn solve_lower4_fma(l: &[f64], w: &mut [[f64; 4]]) {
    solve_lower4_impl::<Fused>(l, w);
}

/// a·b + c, rounded once (Fused, only inside `target_feature(fma)` code) or twice (Plain).
pub(crate) trait MulAdd {
    fn madd(a: f64, b: f64, c: f64) -> f64;
}
pub(crate) struct Plain;
pub(crate) struct Fused;
impl MulAdd for Plain {
    #[inline(always)]
    fn madd(a: f64, b: f64, c: f64) -> f64 {
        a * b + c
    }
}
impl MulAdd for Fused {
    #[inline(always)]
    fn madd(a: f64, b: f64, c: f64) -> f64 {
        a.mul_add(b, c)
    }
}

#[inline(always)]
fn axpy4<M: MulAdd>(acc: &mut [f64; 4], a: f64, x: &[f64; 4]) {
    for c in 0..4 {
        acc[c] = M::madd(a, x[c], acc[c]);
    }
}

#[inline(always)]
fn solve_lower4_impl<M: MulAdd>(l: &[f64], w: &mut [[f64; 4]]) {
    const G: usize = 4;
    let n = w.len();
    let mut i0 = 0;
    while i0 < n {
        let g = G.min(n - i0);
        let (done, rest) = w.split_at_mut(i0);
        let mut acc = [[0.0f64; 4]; G];
        if g == G {
            let r = |k: usize| {
                let s = row_start(i0 + k);
                &l[s..s + i0]
            };
            // Two accumulators per row (even and odd j): eight independent chains hide the
            // multiply-add latency.
            let mut odd = [[0.0f64; 4]; G];
            let pairs = i0 / 2;
            let (r0, r1, r2, r3) = (r(0), r(1), r(2), r(3));
            let rows = r0.chunks_exact(2).zip(r1.chunks_exact(2));
            let rows = rows.zip(r2.chunks_exact(2)).zip(r3.chunks_exact(2));
            for (wj, (((a, b), c), d)) in done.chunks_exact(2).zip(rows) {
                axpy4::<M>(&mut acc[0], a[0], &wj[0]);
                axpy4::<M>(&mut acc[1], b[0], &wj[0]);
                axpy4::<M>(&mut acc[2], c[0], &wj[0]);
                axpy4::<M>(&mut acc[3], d[0], &wj[0]);
                axpy4::<M>(&mut odd[0], a[1], &wj[1]);
                axpy4::<M>(&mut odd[1], b[1], &wj[1]);
                axpy4::<M>(&mut odd[2], c[1], &wj[1]);
                axpy4::<M>(&mut odd[3], d[1], &wj[1]);
            }
            if i0 % 2 == 1 {
                let j = 2 * pairs;
                for (k, row) in [r0, r1, r2, r3].iter().enumerate() {
                    axpy4::<M>(&mut acc[k], row[j], &done[j]);
                }
            }
            for k in 0..G {
                for c in 0..4 {
                    acc[k][c] += odd[k][c];
                }
            }
        } else {
            for k in 0..g {
                let s = row_start(i0 + k);
                for (lij, wj) in l[s..s + i0].iter().zip(done.iter()) {
                    axpy4::<M>(&mut acc[k], *lij, wj);
                }
            }
        }
        // The small triangle inside the group, row by row.
        for k in 0..g {
            let s = row_start(i0 + k);
            for q in 0..k {
                let wq = rest[q];
                axpy4::<M>(&mut acc[k], l[s + i0 + q], &wq);
            }
            let d = l[s + i0 + k];
            let wi = &mut rest[k];
            for c in 0..4 {
                wi[c] = (wi[c] - acc[k][c]) / d;
            }
        }
        i0 += g;
    }
}

/// Forward substitution with `r` right-hand sides interleaved in `w` (n·r values), any r.
pub fn solve_lower_dyn(l: &[f64], w: &mut [f64], r: usize) {
    let n = w.len() / r;
    for i in 0..n {
        let rs = row_start(i);
        for c in 0..r {
            let mut s = w[i * r + c];
            for j in 0..i {
                s -= l[rs + j] * w[j * r + c];
            }
            w[i * r + c] = s / l[rs + i];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A packed factor of a well-conditioned SPD matrix, built with `append_row`.
    fn factor(n: usize) -> Vec<f64> {
        let mut l = Vec::new();
        for i in 0..n {
            let row: Vec<f64> = (0..=i)
                .map(|j| {
                    if i == j {
                        2.0 + 0.1 * i as f64
                    } else {
                        0.3 * (-(((i - j) as f64) / 5.0).powi(2)).exp()
                    }
                })
                .collect();
            assert!(append_row(&mut l, i, &row));
        }
        l
    }

    #[test]
    fn four_column_solve_matches_the_scalar_one_on_both_paths() {
        // Sizes around the four-row groups and the even/odd split of the shared part.
        for n in [1usize, 2, 3, 4, 5, 8, 9, 10, 11, 31, 64, 67] {
            let l = factor(n);
            let b: Vec<[f64; 4]> = (0..n)
                .map(|i| std::array::from_fn(|c| ((i * 7 + c * 3) as f64 * 0.37).sin()))
                .collect();
            let mut want = b.clone();
            for c in 0..4 {
                let mut col: Vec<f64> = b.iter().map(|r| r[c]).collect();
                solve_lower(&l, &mut col);
                for (w, v) in want.iter_mut().zip(col) {
                    w[c] = v;
                }
            }
            let mut plain = b.clone();
            solve_lower4_impl::<Plain>(&l, &mut plain);
            let mut dispatched = b.clone();
            solve_lower4(&l, &mut dispatched);
            for i in 0..n {
                for c in 0..4 {
                    let e = want[i][c];
                    assert!((plain[i][c] - e).abs() <= 1e-14 * e.abs().max(1.0), "n={n}");
                    assert!(
                        (dispatched[i][c] - e).abs() <= 1e-14 * e.abs().max(1.0),
                        "n={n}"
                    );
                }
            }
        }
    }
}
