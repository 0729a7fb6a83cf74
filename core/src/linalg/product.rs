//! Matrix products: sequential gemm with a plain loop for tiny blocks, and gemv.

use super::{col_slice, row_slice};
use faer::linalg::matmul::matmul;
use faer::reborrow::ReborrowMut;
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
    if m == 0 || n == 0 {
        return;
    }
    // Every entry is `alpha · Σ_l a[i, l] b[l, j]`, the sum taken from 0 in increasing l, in
    // all three branches (same result to the bit); the first two read contiguous slices.
    let put = |dst: &mut MatMut<'_, f64>, i: usize, j: usize, s: f64| {
        let s = alpha * s;
        if add {
            dst[(i, j)] += s;
        } else {
            dst[(i, j)] = s;
        }
    };
    if k > 0 && row_slice(a, 0).is_some() && col_slice(b, 0).is_some() {
        // rows of a and columns of b contiguous (a is a transposed view): dot products
        for j in 0..n {
            let bj = col_slice(b, j).unwrap_or_default();
            for i in 0..m {
                let ai = row_slice(a, i).unwrap_or_default();
                let s = ai.iter().zip(bj).fold(0.0, |s, (x, y)| s + x * y);
                put(&mut dst, i, j, s);
            }
        }
        return;
    }
    if k > 0 && col_slice(a, 0).is_some() {
        // columns of a contiguous: accumulate a block of rows of dst's column at once
        const BLOCK: usize = 16;
        let mut acc = [0.0; BLOCK];
        for j in 0..n {
            for i0 in (0..m).step_by(BLOCK) {
                let rows = BLOCK.min(m - i0);
                let acc = &mut acc[..rows];
                acc.fill(0.0);
                for l in 0..k {
                    let blj = b[(l, j)];
                    let al = &col_slice(a, l).unwrap_or_default()[i0..i0 + rows];
                    for (s, x) in acc.iter_mut().zip(al) {
                        *s += x * blj;
                    }
                }
                for (r, s) in acc.iter().enumerate() {
                    put(&mut dst, i0 + r, j, *s);
                }
            }
        }
        return;
    }
    for j in 0..n {
        for i in 0..m {
            let mut s = 0.0;
            for l in 0..k {
                s += a[(i, l)] * b[(l, j)];
            }
            put(&mut dst, i, j, s);
        }
    }
}

/// `dst = beta·dst + alpha·a·x` for a column `x`. A column-major `a` of 64 entries or more (the
/// 14×14, 14×7 and 7×14 blocks of a 7-DoF robot) goes to faer's runtime-dispatched SIMD kernel:
/// measured on the Panda FDDP solve it beats [`gemm`]'s plain loop there. Smaller shapes and
/// row-major (transposed) views keep the loop (faer's row-major kernel copies the vector first).
#[inline]
pub fn gemv(
    mut dst: ColMut<'_, f64>,
    add: bool,
    a: MatRef<'_, f64>,
    x: ColRef<'_, f64>,
    alpha: f64,
) {
    if a.nrows() * a.ncols() >= 64 && a.row_stride() == 1 {
        if super::fma::fma_path() {
            // faer's kernel without its dispatch (the same FMAs in the same order)
            if let Some(y) = dst.rb_mut().try_as_col_major_mut() {
                super::fma::matvec(y.as_slice_mut(), add, a, x, alpha);
                return;
            }
        }
        let accum = if add { Accum::Add } else { Accum::Replace };
        matmul(dst.as_mat_mut(), accum, a, x.as_mat(), alpha, Par::Seq);
        return;
    }
    gemm(dst.as_mat_mut(), add, a, x.as_mat(), alpha);
}

/// `y = A x + B u + c`, each entry summed from `c_i` over x then u in increasing index: the
/// map of affine residuals and linear dynamics (one loop, so both give the same bits).
pub fn affine(
    a: MatRef<'_, f64>,
    b: MatRef<'_, f64>,
    c: &[f64],
    x: &[f64],
    u: &[f64],
    y: &mut [f64],
) {
    for (i, yi) in y.iter_mut().enumerate() {
        let mut v = c[i];
        for (j, xj) in x.iter().enumerate() {
            v += a[(i, j)] * xj;
        }
        for (j, uj) in u.iter().enumerate() {
            v += b[(i, j)] * uj;
        }
        *yi = v;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linalg::cholesky_solve_in_place;
    use faer::Mat;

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
    fn small_products_of_views_and_empty_shapes() {
        // a transposed lhs (contiguous rows), a strided lhs and empty shapes
        let base = Mat::from_fn(6, 5, |i, j| ((i * 3 + j * 7) % 9) as f64 - 4.0);
        let b = Mat::from_fn(6, 3, |i, j| (i + 2 * j) as f64 * 0.25 - 1.0);
        let expected = base.transpose() * &b;
        let mut dst = Mat::zeros(5, 3);
        gemm(dst.as_mut(), false, base.transpose(), b.as_ref(), 1.0);
        assert!((&dst - &expected).norm_max() < 1e-12);
        let strided = base.as_ref().subrows(0, 3).transpose(); // 5×3, neither layout plain
        let b3 = Mat::from_fn(3, 2, |i, j| (i * 2 + j) as f64 - 1.5);
        let mut dst = Mat::zeros(5, 2);
        gemm(dst.as_mut(), false, strided, b3.as_ref(), 1.0);
        assert!((&dst - strided * &b3).norm_max() < 1e-12);
        for (m, k, n) in [(0, 3, 2), (3, 0, 2), (3, 2, 0)] {
            let a = Mat::<f64>::zeros(m, k);
            let bb = Mat::<f64>::zeros(k, n);
            let mut d = Mat::from_fn(m, n, |_, _| 1.0);
            gemm(d.as_mut(), false, a.as_ref(), bb.as_ref(), 1.0);
            assert!(m * n == 0 || d.norm_max() == 0.0);
            let mut dt = Mat::<f64>::zeros(n, m);
            gemm(dt.as_mut(), false, bb.transpose(), a.transpose(), 1.0);
        }
        let l = Mat::<f64>::zeros(0, 0);
        let mut x = Mat::<f64>::zeros(0, 2);
        cholesky_solve_in_place(l.as_ref(), x.as_mut());
    }

    #[test]
    fn gemv_agrees_with_faer_below_and_above_the_kernel_threshold() {
        for (m, k) in [(3, 4), (7, 7), (8, 8), (14, 14), (14, 7), (7, 14)] {
            let a = Mat::from_fn(m, k, |i, j| ((i * 7 + j * 3) % 11) as f64 - 5.0);
            let x = Mat::from_fn(k, 1, |i, _| (i as f64) * 0.5 - 1.0);
            let y = Mat::from_fn(m, 1, |i, _| i as f64);
            for (add, alpha) in [(true, 2.0), (false, -1.0)] {
                let mut dst = y.clone();
                gemv(dst.col_mut(0), add, a.as_ref(), x.col(0), alpha);
                let base = if add { y.clone() } else { Mat::zeros(m, 1) };
                let expected = &base + (&a * &x) * alpha;
                assert!((&dst - &expected).norm_max() < 1e-12, "{m}x{k} add={add}");
                // transposed operand (rows contiguous)
                let xt = Mat::from_fn(m, 1, |i, _| 1.0 - i as f64);
                let mut dt = Mat::zeros(k, 1);
                gemv(dt.col_mut(0), false, a.transpose(), xt.col(0), alpha);
                assert!((&dt - (a.transpose() * &xt) * alpha).norm_max() < 1e-12);
            }
        }
    }
}
