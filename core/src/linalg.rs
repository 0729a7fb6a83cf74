//! Small dense helpers over faer used by every solver: sequential matmul and an in-place
//! Cholesky for the tiny SPD blocks (Quu, nu ≤ ~20) that appear once per knot.

use faer::linalg::matmul::matmul;
use faer::{Accum, ColMut, ColRef, MatMut, MatRef, Par};

/// Below this many multiply-adds a plain loop beats faer's general kernel, whose per-call
/// overhead dominates for the 2×2 … 8×8 blocks of small systems (measured on the cart-pole).
const SMALL_PRODUCT: usize = 512;

/// `dst = beta·dst + alpha·a·b`, where `add` selects `beta = 1` (otherwise `beta = 0`). Sequential.
#[inline]
pub fn gemm(dst: MatMut<'_, f64>, add: bool, a: MatRef<'_, f64>, b: MatRef<'_, f64>, alpha: f64) {
    if a.nrows() * a.ncols() * b.ncols() <= SMALL_PRODUCT {
        small_gemm(dst, add, a, b, alpha);
        return;
    }
    let accum = if add { Accum::Add } else { Accum::Replace };
    matmul(dst, accum, a, b, alpha, Par::Seq);
}

fn small_gemm(
    mut dst: MatMut<'_, f64>,
    add: bool,
    a: MatRef<'_, f64>,
    b: MatRef<'_, f64>,
    alpha: f64,
) {
    let (m, k, n) = (a.nrows(), a.ncols(), b.ncols());
    for j in 0..n {
        for i in 0..m {
            let mut s = 0.0;
            for l in 0..k {
                s += a[(i, l)] * b[(l, j)];
            }
            let s = alpha * s;
            if add {
                dst[(i, j)] += s;
            } else {
                dst[(i, j)] = s;
            }
        }
    }
}

/// `dst = beta·dst + alpha·a·x` for a column `x`.
#[inline]
pub fn gemv(dst: ColMut<'_, f64>, add: bool, a: MatRef<'_, f64>, x: ColRef<'_, f64>, alpha: f64) {
    gemm(dst.as_mat_mut(), add, a, x.as_mat(), alpha);
}

/// Dot product of two equally long slices.
#[inline]
pub fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Largest absolute entry of a slice (0 for an empty slice).
#[inline]
pub fn norm_inf(a: &[f64]) -> f64 {
    a.iter().fold(0.0, |m, v| m.max(v.abs()))
}

/// True if every entry of the matrix is finite.
pub fn mat_is_finite(m: MatRef<'_, f64>) -> bool {
    // x·0 is 0 for finite x and NaN for ±∞ and NaN: one branch-free sum per column
    (0..m.ncols()).all(|j| {
        let c = m.col(j);
        let s: f64 = match c.try_as_col_major() {
            Some(c) => c.as_slice().iter().map(|v| v * 0.0).sum(),
            None => (0..m.nrows()).map(|i| c[i] * 0.0).sum(),
        };
        s == 0.0
    })
}

/// Replaces the lower triangle of the symmetric matrix `a` by its Cholesky factor `L` (a = L·Lᵀ).
/// The strict upper triangle is left untouched. Returns `false` if `a` is not positive definite.
pub fn cholesky_in_place(mut a: MatMut<'_, f64>) -> bool {
    let n = a.nrows();
    for j in 0..n {
        let mut d = a[(j, j)];
        for k in 0..j {
            d -= a[(j, k)] * a[(j, k)];
        }
        if !(d > 0.0) || !d.is_finite() {
            return false;
        }
        let d = d.sqrt();
        a[(j, j)] = d;
        for i in j + 1..n {
            let mut s = a[(i, j)];
            for k in 0..j {
                s -= a[(i, k)] * a[(j, k)];
            }
            a[(i, j)] = s / d;
        }
    }
    true
}

/// Solves `L·Lᵀ·X = B` in place (B overwritten by X), with `l` from [`cholesky_in_place`].
pub fn cholesky_solve_in_place(l: MatRef<'_, f64>, mut b: MatMut<'_, f64>) {
    let n = l.nrows();
    for c in 0..b.ncols() {
        for i in 0..n {
            let mut s = b[(i, c)];
            for k in 0..i {
                s -= l[(i, k)] * b[(k, c)];
            }
            b[(i, c)] = s / l[(i, i)];
        }
        for i in (0..n).rev() {
            let mut s = b[(i, c)];
            for k in i + 1..n {
                s -= l[(k, i)] * b[(k, c)];
            }
            b[(i, c)] = s / l[(i, i)];
        }
    }
}

/// Copies the lower triangle onto the upper one, making `a` exactly symmetric.
pub fn symmetrize_from_lower(mut a: MatMut<'_, f64>) {
    let n = a.nrows();
    for j in 0..n {
        for i in j + 1..n {
            let v = 0.5 * (a[(i, j)] + a[(j, i)]);
            a[(i, j)] = v;
            a[(j, i)] = v;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use faer::Mat;

    #[test]
    fn cholesky_solves_spd_system() {
        let a = Mat::from_fn(3, 3, |i, j| {
            if i == j {
                4.0
            } else {
                1.0 / (1.0 + (i + j) as f64)
            }
        });
        let b = Mat::from_fn(3, 2, |i, j| (i + 2 * j) as f64 - 1.0);
        let mut l = a.clone();
        assert!(cholesky_in_place(l.as_mut()));
        let mut x = b.clone();
        cholesky_solve_in_place(l.as_ref(), x.as_mut());
        let r = &a * &x - &b;
        assert!(r.norm_max() < 1e-12);
    }

    #[test]
    fn small_and_large_products_agree_with_faer() {
        for (m, k, n) in [(3, 4, 2), (14, 14, 14), (7, 14, 1), (20, 30, 10)] {
            let a = Mat::from_fn(m, k, |i, j| ((i * 7 + j * 3) % 11) as f64 - 5.0);
            let b = Mat::from_fn(k, n, |i, j| ((i * 5 + j * 2) % 13) as f64 * 0.5 - 3.0);
            let mut dst = Mat::from_fn(m, n, |i, j| (i + j) as f64);
            let expected = &dst + (&a * &b) * 2.0;
            gemm(dst.as_mut(), true, a.as_ref(), b.as_ref(), 2.0);
            assert!((&dst - &expected).norm_max() < 1e-12, "{m}x{k}x{n}");
            let mut fresh = Mat::zeros(m, n);
            gemm(fresh.as_mut(), false, a.as_ref(), b.as_ref(), 1.0);
            assert!((&fresh - &a * &b).norm_max() < 1e-12, "{m}x{k}x{n} replace");
        }
    }

    #[test]
    fn cholesky_rejects_indefinite() {
        let mut a = Mat::from_fn(2, 2, |i, j| if i == j { 1.0 } else { 2.0 });
        assert!(!cholesky_in_place(a.as_mut()));
    }
}
