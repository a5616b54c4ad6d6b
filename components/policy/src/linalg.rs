//! Packed lower-triangular Cholesky factor, row-major: row i holds L[i][0..=i] at offset i(i+1)/2.
//!
//! Row-wise (Cholesky–Banachiewicz) order means appending a point appends one row computed with
//! exactly the arithmetic a full refactorisation would do, and the query's forward substitution
//! streams the factor once, front to back, with contiguous dot products.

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

/// Forward substitution with R right-hand sides interleaved row-major in `w` (n × R):
/// overwrites w with L⁻¹w. One pass over the factor serves all R columns.
pub fn solve_lower_multi<const R: usize>(l: &[f64], w: &mut [[f64; R]]) {
    for i in 0..w.len() {
        let r = row_start(i);
        let row = &l[r..r + i];
        let (done, rest) = w.split_at_mut(i);
        let mut a0 = [0.0f64; R];
        let mut a1 = [0.0f64; R];
        let pairs = i / 2;
        for p in 0..pairs {
            let j = 2 * p;
            let (l0, l1) = (row[j], row[j + 1]);
            let (w0, w1) = (&done[j], &done[j + 1]);
            for c in 0..R {
                a0[c] += l0 * w0[c];
                a1[c] += l1 * w1[c];
            }
        }
        if i % 2 == 1 {
            let j = i - 1;
            for c in 0..R {
                a0[c] += row[j] * done[j][c];
            }
        }
        let d = l[r + i];
        let wi = &mut rest[0];
        for c in 0..R {
            wi[c] = (wi[c] - (a0[c] + a1[c])) / d;
        }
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
