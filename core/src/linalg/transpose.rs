//! `dst = srcᵀ` for the small blocks of the Riccati recursion (the dynamics' Jacobians are
//! transposed once per knot so that the products read contiguous columns).

use faer::{MatMut, MatRef};

/// `dst = srcᵀ` (`dst` sized `src.ncols() × src.nrows()`). Panics on other shapes (a caller's
/// bug: the solvers size both once).
pub fn transpose_into(mut dst: MatMut<'_, f64>, src: MatRef<'_, f64>) {
    assert_eq!((dst.nrows(), dst.ncols()), (src.ncols(), src.nrows()));
    let (rows, cols) = (src.nrows(), src.ncols());
    let plain = |rs: isize, cs: isize, n: usize| rs == 1 && cs >= n as isize;
    if rows == 0
        || cols == 0
        || !plain(src.row_stride(), src.col_stride(), rows)
        || !plain(dst.row_stride(), dst.col_stride(), cols)
    {
        for j in 0..cols {
            for i in 0..rows {
                dst[(j, i)] = src[(i, j)];
            }
        }
        return;
    }
    let (s_cs, d_cs) = (src.col_stride() as usize, dst.col_stride() as usize);
    let (sp, dp) = (src.as_ptr(), dst.as_ptr_mut());
    #[cfg(target_arch = "x86_64")]
    {
        if super::fma::fma_path() {
            // SAFETY: AVX is available (just checked); both have contiguous columns of the
            // asserted shapes.
            unsafe { transpose_avx(dp, d_cs, sp, s_cs, rows, cols) };
            return;
        }
    }
    for j in 0..cols {
        for i in 0..rows {
            // SAFETY: as above, entry by entry.
            unsafe { *dp.add(j + i * d_cs) = *sp.add(i + j * s_cs) };
        }
    }
}

/// 4 × 4 blocks through registers, the blocks at the edges masked.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx,avx2")]
unsafe fn transpose_avx(
    dp: *mut f64,
    d_cs: usize,
    sp: *const f64,
    s_cs: usize,
    rows: usize,
    cols: usize,
) {
    use super::fma::lane_mask;
    use std::arch::x86_64::*;
    for j0 in (0..cols).step_by(4) {
        let cw = (cols - j0).min(4);
        let store_mask = lane_mask(cw);
        for i0 in (0..rows).step_by(4) {
            let rh = (rows - i0).min(4);
            let load_mask = lane_mask(rh);
            // SAFETY: rows i0..i0 + rh of columns j0..j0 + cw of src, and their mirror in
            // dst, are inside the shapes; the masks keep every access to them (absent
            // columns read as zero and are never stored).
            unsafe {
                let at = |c: usize| {
                    if c < cw {
                        _mm256_maskload_pd(sp.add(i0 + (j0 + c) * s_cs), load_mask)
                    } else {
                        _mm256_setzero_pd()
                    }
                };
                let (c0, c1, c2, c3) = (at(0), at(1), at(2), at(3));
                let (t0, t1) = (_mm256_unpacklo_pd(c0, c1), _mm256_unpackhi_pd(c0, c1));
                let (t2, t3) = (_mm256_unpacklo_pd(c2, c3), _mm256_unpackhi_pd(c2, c3));
                let out = [
                    _mm256_permute2f128_pd::<0x20>(t0, t2),
                    _mm256_permute2f128_pd::<0x20>(t1, t3),
                    _mm256_permute2f128_pd::<0x31>(t0, t2),
                    _mm256_permute2f128_pd::<0x31>(t1, t3),
                ];
                for (r, v) in out.iter().enumerate().take(rh) {
                    _mm256_maskstore_pd(dp.add(j0 + (i0 + r) * d_cs), store_mask, *v);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use faer::Mat;

    #[test]
    fn every_entry_lands_at_its_mirror() {
        for (m, n) in [
            (14, 14),
            (14, 7),
            (7, 14),
            (1, 1),
            (3, 5),
            (4, 4),
            (9, 13),
            (0, 3),
        ] {
            let src = Mat::from_fn(m, n, |i, j| (i * 100 + j) as f64 + 0.5);
            let mut dst = Mat::from_fn(n, m, |_, _| f64::NAN);
            transpose_into(dst.as_mut(), src.as_ref());
            assert_eq!(dst, src.transpose().to_owned(), "{m}x{n}");
            // a view: the strided path
            let big = Mat::from_fn(m + 2, n + 1, |i, j| (i * 7 + j) as f64);
            let view = big.as_ref().submatrix(1, 1, m, n);
            let mut dst = Mat::zeros(n, m);
            transpose_into(dst.as_mut(), view.transpose().transpose());
            assert_eq!(dst, view.transpose().to_owned(), "{m}x{n} view");
        }
    }

    #[test]
    #[should_panic]
    fn a_wrong_shape_is_a_bug() {
        let src = Mat::<f64>::zeros(3, 2);
        let mut dst = Mat::<f64>::zeros(3, 2);
        transpose_into(dst.as_mut(), src.as_ref());
    }
}
