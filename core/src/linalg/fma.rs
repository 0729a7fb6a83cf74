//! Kernels that do, entry by entry, the fused multiply-adds faer's own small kernels do on
//! an x86-64 CPU with AVX2 and FMA (pulp's `V3`, nano-gemm's AVX kernels), in the same order,
//! without their per-call dispatch: the same bits for less work on the 14 × 14 and 14 × 7
//! blocks of a 7-DoF robot. Where those kernels would not run (another CPU, other shapes),
//! callers keep faer.

use faer::{ColRef, MatRef};
use std::sync::atomic::{AtomicU8, Ordering};

/// 0: not yet probed, 1: the FMA path is available, 2: it is not.
static FMA_PATH: AtomicU8 = AtomicU8::new(0);

/// True if this CPU has every feature of pulp's x86-64-v3 level (which faer's matrix-vector
/// kernel needs, and which includes the AVX2 and FMA of nano-gemm's kernels): the kernels of
/// this module then give faer's results to the bit.
#[inline]
pub(crate) fn fma_path() -> bool {
    match FMA_PATH.load(Ordering::Relaxed) {
        1 => true,
        2 => false,
        _ => {
            let yes = probe();
            FMA_PATH.store(if yes { 1 } else { 2 }, Ordering::Relaxed);
            yes
        }
    }
}

#[cfg(target_arch = "x86_64")]
fn probe() -> bool {
    std::arch::is_x86_feature_detected!("sse3")
        && std::arch::is_x86_feature_detected!("ssse3")
        && std::arch::is_x86_feature_detected!("sse4.1")
        && std::arch::is_x86_feature_detected!("sse4.2")
        && std::arch::is_x86_feature_detected!("popcnt")
        && std::arch::is_x86_feature_detected!("fxsr")
        && std::arch::is_x86_feature_detected!("avx")
        && std::arch::is_x86_feature_detected!("avx2")
        && std::arch::is_x86_feature_detected!("bmi1")
        && std::arch::is_x86_feature_detected!("bmi2")
        && std::arch::is_x86_feature_detected!("fma")
        && std::arch::is_x86_feature_detected!("lzcnt")
}

#[cfg(not(target_arch = "x86_64"))]
fn probe() -> bool {
    false
}

/// `y = (add ? y : 0) + a·(alpha·x)` as faer's column-major matrix-vector kernel computes it:
/// column by column, `y_i = fma(a_ij, alpha·x_j, y_i)`. `a` needs contiguous columns of
/// `y.len()` rows. Only call when [`fma_path`] holds (the caller checks), else the results
/// are still exact FMAs but no longer faer's.
#[inline]
pub(crate) fn matvec(y: &mut [f64], add: bool, a: MatRef<'_, f64>, x: ColRef<'_, f64>, alpha: f64) {
    debug_assert_eq!(a.nrows(), y.len());
    debug_assert_eq!(a.ncols(), x.nrows());
    if !add {
        y.fill(0.0);
    }
    #[cfg(target_arch = "x86_64")]
    {
        if fma_path() {
            // SAFETY: the CPU has AVX2 and FMA (just checked).
            unsafe { matvec_avx2(y, a, x, alpha) };
            return;
        }
    }
    matvec_body(y, a, x, alpha);
}

/// [`matvec`] on AVX2: blocks of up to 16 rows of `y` held in four registers over all the
/// columns (the last register of a block masked), one FMA per register and column.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx,avx2,fma")]
unsafe fn matvec_avx2(y: &mut [f64], a: MatRef<'_, f64>, x: ColRef<'_, f64>, alpha: f64) {
    let m = y.len();
    if a.row_stride() != 1 || a.col_stride() < m as isize || m == 0 {
        matvec_body(y, a, x, alpha);
        return;
    }
    let (p, cs, n) = (a.as_ptr(), a.col_stride() as usize, a.ncols());
    let mut i0 = 0;
    while i0 < m {
        let rows = (m - i0).min(16);
        // SAFETY: rows i0..i0 + rows of every column are in bounds (checked strides); the
        // masks keep every access inside them.
        unsafe {
            match rows.div_ceil(4) {
                1 => matvec_block::<1>(&mut y[i0..i0 + rows], p.add(i0), cs, n, x, alpha),
                2 => matvec_block::<2>(&mut y[i0..i0 + rows], p.add(i0), cs, n, x, alpha),
                3 => matvec_block::<3>(&mut y[i0..i0 + rows], p.add(i0), cs, n, x, alpha),
                _ => matvec_block::<4>(&mut y[i0..i0 + rows], p.add(i0), cs, n, x, alpha),
            }
        }
        i0 += rows;
    }
}

/// Lane masks of a register holding the last `r` (1 ..= 4) entries of a block.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
pub(crate) fn lane_mask(r: usize) -> std::arch::x86_64::__m256i {
    use std::arch::x86_64::_mm256_setr_epi64x;
    let on = |l: usize| if l < r { -1 } else { 0 };
    // SAFETY: plain register construction (AVX is enabled by the callers).
    unsafe { _mm256_setr_epi64x(on(0), on(1), on(2), on(3)) }
}

/// `R` registers (4R ≥ `y.len()` > 4(R − 1) rows) of `y += A (alpha x)`, `a` pointing at the
/// block's first row of column 0, columns `cs` apart.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx,avx2,fma")]
unsafe fn matvec_block<const R: usize>(
    y: &mut [f64],
    a: *const f64,
    cs: usize,
    n: usize,
    x: ColRef<'_, f64>,
    alpha: f64,
) {
    use std::arch::x86_64::*;
    let last = lane_mask(y.len() - 4 * (R - 1));
    let full = _mm256_set1_epi64x(-1);
    let mask = |t: usize| if t + 1 == R { last } else { full };
    let yp = y.as_mut_ptr();
    let mut acc = [_mm256_setzero_pd(); R];
    for (t, r) in acc.iter_mut().enumerate() {
        // SAFETY: the mask keeps the load inside `y`.
        *r = unsafe { _mm256_maskload_pd(yp.add(4 * t), mask(t)) };
    }
    for j in 0..n {
        let s = _mm256_set1_pd(x[j] * alpha);
        // SAFETY: column j's rows of this block, masked as `y`.
        let col = unsafe { a.add(j * cs) };
        for (t, r) in acc.iter_mut().enumerate() {
            let v = unsafe { _mm256_maskload_pd(col.add(4 * t), mask(t)) };
            *r = _mm256_fmadd_pd(v, s, *r);
        }
    }
    for (t, r) in acc.iter().enumerate() {
        // SAFETY: as the loads.
        unsafe { _mm256_maskstore_pd(yp.add(4 * t), mask(t), *r) };
    }
}

#[inline(always)]
fn matvec_body(y: &mut [f64], a: MatRef<'_, f64>, x: ColRef<'_, f64>, alpha: f64) {
    let m = y.len();
    for (j, xj) in x.iter().enumerate() {
        let s = xj * alpha;
        let Some(col) = a.col(j).try_as_col_major() else {
            for (i, yi) in y.iter_mut().enumerate() {
                *yi = a[(i, j)].mul_add(s, *yi);
            }
            continue;
        };
        for (yi, aij) in y.iter_mut().zip(&col.as_slice()[..m]) {
            *yi = aij.mul_add(s, *yi);
        }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use faer::linalg::matmul::matmul;
    use faer::{Accum, Mat, Par};

    /// A deterministic pseudo-random matrix (entries of mixed sign and magnitude).
    pub(crate) fn random(m: usize, n: usize, seed: u64) -> Mat<f64> {
        let mut s = seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) | 1;
        Mat::from_fn(m, n, |_, _| {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            ((s >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 10f64.powi((s % 5) as i32 - 2)
        })
    }

    #[test]
    fn matvec_is_faers_to_the_bit() {
        if !fma_path() {
            return; // faer takes another kernel here: nothing to compare
        }
        for (m, k) in [
            (14, 14),
            (14, 7),
            (7, 14),
            (8, 8),
            (13, 5),
            (3, 30),
            (20, 20),
        ] {
            for (seed, (add, alpha)) in [(true, 1.0), (false, 1.0), (true, -1.0), (false, 0.5)]
                .into_iter()
                .enumerate()
            {
                let a = random(m, k, seed as u64 + 1);
                let x = random(k, 1, seed as u64 + 7);
                let y0 = random(m, 1, seed as u64 + 11);
                let mut expected = y0.clone();
                let accum = if add { Accum::Add } else { Accum::Replace };
                matmul(
                    expected.as_mut(),
                    accum,
                    a.as_ref(),
                    x.as_ref(),
                    alpha,
                    Par::Seq,
                );
                let mut y = y0.clone();
                matvec(y.col_as_slice_mut(0), add, a.as_ref(), x.col(0), alpha);
                for i in 0..m {
                    assert_eq!(
                        y[(i, 0)].to_bits(),
                        expected[(i, 0)].to_bits(),
                        "{m}x{k} add={add} entry {i}"
                    );
                }
            }
        }
    }
}
