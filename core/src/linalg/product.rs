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
    if alpha == 1.0 && super::fma_matmul::applies(&dst, a, b) {
        // faer's own kernel for this shape, without its dispatch (the same bits)
        super::fma_matmul::matmul(dst, add, a, b);
        return;
    }
    let accum = if add { Accum::Add } else { Accum::Replace };
    matmul(dst, accum, a, b, alpha, Par::Seq);
}

/// `dst = c + a·b`: the same bits as copying `c` into `dst` and [`gemm`]`(dst, true, a, b, 1.0)`,
/// without the copy where faer's kernel would run (`c` has `dst`'s shape).
pub fn gemm_plus(
    mut dst: MatMut<'_, f64>,
    c: MatRef<'_, f64>,
    a: MatRef<'_, f64>,
    b: MatRef<'_, f64>,
) {
    let contiguous = c.row_stride() == 1 && c.col_stride() >= c.nrows() as isize;
    if a.nrows() * a.ncols() * b.ncols() > SMALL_PRODUCT
        && contiguous
        && (c.nrows(), c.ncols()) == (dst.nrows(), dst.ncols())
        && super::fma_matmul::applies(&dst, a, b)
    {
        let other = super::fma_matmul::Addend::Other(c);
        super::fma_matmul::matmul_plus(dst, Some(other), a, b);
        return;
    }
    dst.copy_from(c);
    gemm(dst, true, a, b, 1.0);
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

/// `dst += aᵀ·x` given `a_t`, a copy of `aᵀ` with contiguous columns: the same bits as
/// [`gemv`]`(dst, true, a.transpose(), x, 1.0)`, whose small loop sums each entry as a dot
/// product of a strided row; here the rows of `dst` are summed side by side, one column of
/// `a_t` at a time, each entry from 0 in increasing index, unfused (the same operations).
pub fn gemv_transposed_add(dst: &mut [f64], a: MatRef<'_, f64>, a_t: MatRef<'_, f64>, x: &[f64]) {
    debug_assert_eq!((a_t.nrows(), a_t.ncols()), (a.ncols(), a.nrows()));
    let (m, k) = (a_t.nrows(), a_t.ncols());
    assert!(
        dst.len() == m && x.len() == k,
        "gemv_transposed_add: operand lengths"
    );
    let contiguous = a_t.row_stride() == 1 && a_t.col_stride() >= m as isize;
    let gemv_takes_faer = m * k >= 64 && a.col_stride() == 1;
    if m * k > SMALL_PRODUCT || k == 0 || !contiguous || gemv_takes_faer {
        // where `gemv` does not take its small loop: `gemv` itself
        gemv(
            ColMut::from_slice_mut(dst),
            true,
            a.transpose(),
            ColRef::from_slice(x),
            1.0,
        );
        return;
    }
    #[cfg(target_arch = "x86_64")]
    {
        if super::fma::fma_path() {
            // SAFETY: the CPU has AVX2 (just checked); `a_t` has contiguous columns of m rows.
            unsafe { transposed_add_avx2(dst, a_t, x) };
            return;
        }
    }
    const BLOCK: usize = 16;
    let mut acc = [0.0; BLOCK];
    for i0 in (0..m).step_by(BLOCK) {
        let rows = BLOCK.min(m - i0);
        let acc = &mut acc[..rows];
        acc.fill(0.0);
        for (l, xl) in x.iter().enumerate() {
            let col = &col_slice(a_t, l).unwrap_or_default()[i0..i0 + rows];
            for (s, v) in acc.iter_mut().zip(col) {
                *s += v * xl;
            }
        }
        for (d, s) in dst[i0..i0 + rows].iter_mut().zip(acc.iter()) {
            *d += *s;
        }
    }
}

/// [`gemv_transposed_add`]'s loop in AVX2 registers: blocks of up to 16 rows, each column of
/// `a_t` multiplied by its `x` entry and added (separate multiply and add, as the loop).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx,avx2")]
unsafe fn transposed_add_avx2(dst: &mut [f64], a_t: MatRef<'_, f64>, x: &[f64]) {
    let (m, cs, p) = (a_t.nrows(), a_t.col_stride() as usize, a_t.as_ptr());
    let mut i0 = 0;
    while i0 < m {
        let rows = (m - i0).min(16);
        let d = &mut dst[i0..i0 + rows];
        // SAFETY: rows i0 .. i0 + rows of every column of `a_t` are in bounds.
        unsafe {
            let a = p.add(i0);
            match rows.div_ceil(4) {
                1 => transposed_add_block::<1>(d, a, cs, x),
                2 => transposed_add_block::<2>(d, a, cs, x),
                3 => transposed_add_block::<3>(d, a, cs, x),
                _ => transposed_add_block::<4>(d, a, cs, x),
            }
        }
        i0 += rows;
    }
}

/// `R` registers (4R ≥ `d.len()` > 4(R − 1) rows) of [`transposed_add_avx2`], `a` at the
/// block's first row of column 0, columns `cs` apart.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx,avx2")]
unsafe fn transposed_add_block<const R: usize>(d: &mut [f64], a: *const f64, cs: usize, x: &[f64]) {
    use std::arch::x86_64::*;
    let last = super::fma::lane_mask(d.len() - 4 * (R - 1));
    let full = _mm256_set1_epi64x(-1);
    let mask = |t: usize| if t + 1 == R { last } else { full };
    let mut acc = [_mm256_setzero_pd(); R];
    for (l, xl) in x.iter().enumerate() {
        let s = _mm256_set1_pd(*xl);
        for (t, r) in acc.iter_mut().enumerate() {
            // SAFETY: rows 4t .. of the block in column l (masked to the block).
            let p = unsafe { a.add(l * cs + 4 * t) };
            let v = if t + 1 < R {
                unsafe { _mm256_loadu_pd(p) }
            } else {
                unsafe { _mm256_maskload_pd(p, last) }
            };
            *r = _mm256_add_pd(*r, _mm256_mul_pd(v, s));
        }
    }
    let dp = d.as_mut_ptr();
    for (t, r) in acc.iter().enumerate() {
        // SAFETY: entries 4t .. of `d`, masked as the loads.
        unsafe {
            let sum = _mm256_add_pd(_mm256_maskload_pd(dp.add(4 * t), mask(t)), *r);
            _mm256_maskstore_pd(dp.add(4 * t), mask(t), sum);
        }
    }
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
    fn the_transposed_product_from_a_copy_is_gemvs_to_the_bit() {
        for (m, k) in [
            (14, 14),
            (14, 7),
            (7, 14),
            (3, 5),
            (20, 30),
            (1, 6),
            (40, 12),
        ] {
            let a = crate::linalg::fma::tests::random(m, k, (m * 31 + k) as u64);
            let x = crate::linalg::fma::tests::random(m, 1, 5);
            let y0 = crate::linalg::fma::tests::random(k, 1, 9);
            let mut expected = y0.clone();
            gemv(expected.col_mut(0), true, a.transpose(), x.col(0), 1.0);
            let a_t = a.transpose().to_owned();
            let mut got = y0.clone();
            gemv_transposed_add(
                got.col_as_slice_mut(0),
                a.as_ref(),
                a_t.as_ref(),
                x.col_as_slice(0),
            );
            for i in 0..k {
                assert_eq!(
                    got[(i, 0)].to_bits(),
                    expected[(i, 0)].to_bits(),
                    "{m}x{k} entry {i}"
                );
            }
        }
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
