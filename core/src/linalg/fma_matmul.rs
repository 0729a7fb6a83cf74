//! The small matrix product `dst (+)= a·b` with, entry by entry, the operations of the
//! nano-gemm kernels faer runs for products of at most 16³ multiply-adds: `acc = a_i0 b_0j`,
//! then `acc = fma(a_il, b_lj, acc)` for l = 1, 2, …, then `dst + acc` (or `acc`). Done here
//! without faer's per-call planning and dispatch, which cost as much as the arithmetic on
//! the 14 × 14 and 14 × 7 blocks of a 7-DoF robot's Riccati recursion.

use super::fma::{fma_path, lane_mask};
use faer::{MatMut, MatRef};

/// faer hands products of at most this many multiply-adds to nano-gemm.
const NANO_GEMM_LIMIT: usize = 16 * 16 * 16;

/// True if [`matmul`] gives faer's `matmul(dst, accum, a, b, 1.0, Par::Seq)` to the bit for
/// these operands: the CPU has the FMA path, the shape is nano-gemm's and none of faer's
/// special cases (a matrix-vector or rank-one product), `a` and `dst` have contiguous
/// columns and no stride is negative.
pub(crate) fn applies(dst: &MatMut<'_, f64>, a: MatRef<'_, f64>, b: MatRef<'_, f64>) -> bool {
    let (m, k, n) = (a.nrows(), a.ncols(), b.ncols());
    m >= 3
        && n >= 2
        && k >= 2
        && m * n * k <= NANO_GEMM_LIMIT
        && a.row_stride() == 1
        && a.col_stride() >= m as isize
        && dst.row_stride() == 1
        && dst.col_stride() >= m as isize
        && b.row_stride() >= 0
        && b.col_stride() >= 0
        && fma_path()
}

/// `dst = (add ? dst : 0) + a·b` in nano-gemm's order (module doc). Call only where
/// [`applies`] holds.
pub(crate) fn matmul(dst: MatMut<'_, f64>, add: bool, a: MatRef<'_, f64>, b: MatRef<'_, f64>) {
    matmul_plus(dst, add.then_some(Addend::Dst), a, b);
}

/// What a product is added to: the destination itself, or another matrix of its shape with
/// contiguous columns (`dst = c + a·b` without copying `c` into `dst` first: the same bits).
#[derive(Clone, Copy)]
pub(crate) enum Addend<'a> {
    Dst,
    Other(MatRef<'a, f64>),
}

/// `dst = addend + a·b` (nothing added for `None`) in nano-gemm's order. Call only where
/// [`applies`] holds and an `Other` addend has `dst`'s shape with contiguous columns.
pub(crate) fn matmul_plus(
    dst: MatMut<'_, f64>,
    addend: Option<Addend<'_>>,
    a: MatRef<'_, f64>,
    b: MatRef<'_, f64>,
) {
    debug_assert!(applies(&dst, a, b));
    #[cfg(target_arch = "x86_64")]
    {
        let shape = Shape {
            m: a.nrows(),
            k: a.ncols(),
            n: b.ncols(),
            a_cs: a.col_stride() as usize,
            b_rs: b.row_stride() as usize,
            b_cs: b.col_stride() as usize,
            dst_cs: dst.col_stride() as usize,
        };
        let dp = dst.as_ptr_mut();
        let (add, cs) = match addend {
            None => (None, 0),
            Some(Addend::Dst) => (Some(dp as *const f64), shape.dst_cs),
            Some(Addend::Other(c)) => {
                assert!(
                    c.nrows() == dst.nrows()
                        && c.ncols() == dst.ncols()
                        && c.row_stride() == 1
                        && c.col_stride() >= c.nrows() as isize,
                    "matmul_plus: the addend's shape"
                );
                (Some(c.as_ptr()), c.col_stride() as usize)
            }
        };
        // SAFETY: `applies` checked the CPU features and that every stride is non-negative
        // with contiguous columns of `a` and `dst` (and the addend, just checked); the kernel
        // stays inside the shapes.
        unsafe { matmul_avx2(dp, a.as_ptr(), b.as_ptr(), &shape, add.map(|p| (p, cs))) };
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        let _ = (dst, addend, a, b);
        unreachable!("the FMA path is only taken on x86-64");
    }
}

/// Dimensions and strides of one product (`a` m × k, `b` k × n, `dst` m × n).
#[cfg(target_arch = "x86_64")]
struct Shape {
    m: usize,
    k: usize,
    n: usize,
    a_cs: usize,
    b_rs: usize,
    b_cs: usize,
    dst_cs: usize,
}

/// Blocks of up to 16 rows (four registers, the last masked) by two columns.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx,avx2,fma")]
unsafe fn matmul_avx2(
    dst: *mut f64,
    a: *const f64,
    b: *const f64,
    s: &Shape,
    add: Option<(*const f64, usize)>,
) {
    let mut i0 = 0;
    while i0 < s.m {
        let rows = (s.m - i0).min(16);
        let mut j = 0;
        while j < s.n {
            let cols = (s.n - j).min(2);
            // SAFETY: rows i0..i0 + rows and columns j..j + cols are inside dst and a's rows,
            // b's columns (the caller's shape); the masks keep partial registers inside.
            unsafe {
                let d = dst.add(i0 + j * s.dst_cs);
                let ap = a.add(i0);
                let bp = b.add(j * s.b_cs);
                // (a `map` closure would not be inlined into this AVX function)
                #[allow(clippy::manual_map)]
                let add = match add {
                    Some((c, cs)) => Some((c.add(i0 + j * cs), cs)),
                    None => None,
                };
                match (rows.div_ceil(4), cols) {
                    (1, 1) => block::<1, 1>(d, ap, bp, s, rows, add),
                    (2, 1) => block::<2, 1>(d, ap, bp, s, rows, add),
                    (3, 1) => block::<3, 1>(d, ap, bp, s, rows, add),
                    (_, 1) => block::<4, 1>(d, ap, bp, s, rows, add),
                    (1, _) => block::<1, 2>(d, ap, bp, s, rows, add),
                    (2, _) => block::<2, 2>(d, ap, bp, s, rows, add),
                    (3, _) => block::<3, 2>(d, ap, bp, s, rows, add),
                    (_, _) => block::<4, 2>(d, ap, bp, s, rows, add),
                }
            }
            j += cols;
        }
        i0 += rows;
    }
}

/// `R` registers of rows (4R ≥ `rows` > 4(R − 1)) by `C` columns of the product, accumulated
/// over the whole depth in registers, then stored (added to `dst` if `add`).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx,avx2,fma")]
unsafe fn block<const R: usize, const C: usize>(
    dst: *mut f64,
    a: *const f64,
    b: *const f64,
    s: &Shape,
    rows: usize,
    add: Option<(*const f64, usize)>,
) {
    use std::arch::x86_64::*;
    let last = lane_mask(rows - 4 * (R - 1));
    let full = _mm256_set1_epi64x(-1);
    let mask = |t: usize| if t + 1 == R { last } else { full };
    let mut acc = [[_mm256_setzero_pd(); C]; R];
    let mut lhs = [_mm256_setzero_pd(); R];
    for l in 0..s.k {
        // SAFETY (whole loop): column l of a's block and b's entries (l, j + c) are in
        // bounds; masked lanes are neither read nor written.
        unsafe {
            let col = a.add(l * s.a_cs);
            for (t, v) in lhs.iter_mut().enumerate() {
                // (a plain load for a full register: a masked one is slower on some CPUs)
                *v = if t + 1 < R {
                    _mm256_loadu_pd(col.add(4 * t))
                } else {
                    _mm256_maskload_pd(col.add(4 * t), last)
                };
            }
            for c in 0..C {
                let x = _mm256_set1_pd(*b.add(l * s.b_rs + c * s.b_cs));
                for t in 0..R {
                    acc[t][c] = if l == 0 {
                        _mm256_mul_pd(lhs[t], x)
                    } else {
                        _mm256_fmadd_pd(lhs[t], x, acc[t][c])
                    };
                }
            }
        }
    }
    for c in 0..C {
        for (t, block) in acc.iter().enumerate() {
            // SAFETY: as the loads, in dst's column c.
            unsafe {
                let p = dst.add(c * s.dst_cs + 4 * t);
                let v = match add {
                    Some((q, cs)) => {
                        _mm256_add_pd(_mm256_maskload_pd(q.add(c * cs + 4 * t), mask(t)), block[c])
                    }
                    None => block[c],
                };
                _mm256_maskstore_pd(p, mask(t), v);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linalg::fma::tests::random;
    use faer::linalg::matmul::matmul as faer_matmul;
    use faer::{Accum, Mat, Par};

    #[test]
    fn the_product_is_faers_to_the_bit() {
        if !fma_path() {
            return; // faer takes another kernel here: nothing to compare
        }
        let shapes = [
            (14, 14, 14),
            (14, 14, 7),
            (7, 14, 14),
            (7, 14, 7),
            (14, 7, 14),
            (3, 2, 2),
            (5, 3, 9),
            (16, 16, 16),
            (17, 6, 5),
            (9, 11, 3),
            (30, 10, 13),
        ];
        for (seed, &(m, k, n)) in shapes.iter().enumerate() {
            for add in [true, false] {
                let a = random(m, k, 3 * seed as u64 + 1);
                let b = random(k, n, 3 * seed as u64 + 2);
                let d0 = random(m, n, 3 * seed as u64 + 3);
                let mut expected = d0.clone();
                let accum = if add { Accum::Add } else { Accum::Replace };
                faer_matmul(
                    expected.as_mut(),
                    accum,
                    a.as_ref(),
                    b.as_ref(),
                    1.0,
                    Par::Seq,
                );
                let mut got = d0.clone();
                assert!(applies(&got.as_mut(), a.as_ref(), b.as_ref()));
                matmul(got.as_mut(), add, a.as_ref(), b.as_ref());
                for j in 0..n {
                    for i in 0..m {
                        assert_eq!(
                            got[(i, j)].to_bits(),
                            expected[(i, j)].to_bits(),
                            "{m}x{k}x{n} add={add} entry ({i}, {j})"
                        );
                    }
                }
                // the same sum added to another matrix instead of dst
                let mut other = random(m, n, 99);
                matmul_plus(
                    other.as_mut(),
                    add.then_some(Addend::Other(d0.as_ref())),
                    a.as_ref(),
                    b.as_ref(),
                );
                assert!(
                    (0..n)
                        .all(|j| (0..m)
                            .all(|i| other[(i, j)].to_bits() == expected[(i, j)].to_bits())),
                    "{m}x{k}x{n} add={add}, another addend"
                );
                // a transposed right operand (row-major) and a view into a larger matrix
                let big = random(k + 3, n + 2, seed as u64 + 40);
                let bt = random(n, k, seed as u64 + 50);
                for b in [big.as_ref().submatrix(1, 2, k, n), bt.transpose()] {
                    let mut expected = d0.clone();
                    faer_matmul(expected.as_mut(), accum, a.as_ref(), b, 1.0, Par::Seq);
                    let mut got = d0.clone();
                    matmul(got.as_mut(), add, a.as_ref(), b);
                    assert!(
                        (0..n)
                            .all(|j| (0..m)
                                .all(|i| got[(i, j)].to_bits() == expected[(i, j)].to_bits())),
                        "{m}x{k}x{n} add={add}, strided right operand"
                    );
                }
            }
        }
    }

    #[test]
    fn shapes_faer_treats_otherwise_are_left_to_faer() {
        let a = Mat::<f64>::zeros(14, 1);
        let b = Mat::<f64>::zeros(1, 14);
        let mut d = Mat::<f64>::zeros(14, 14);
        assert!(!applies(&d.as_mut(), a.as_ref(), b.as_ref()), "rank one");
        let a = Mat::<f64>::zeros(14, 14);
        let x = Mat::<f64>::zeros(14, 1);
        let mut y = Mat::<f64>::zeros(14, 1);
        assert!(
            !applies(&y.as_mut(), a.as_ref(), x.as_ref()),
            "matrix-vector"
        );
        let big = Mat::<f64>::zeros(40, 40);
        let mut d = Mat::<f64>::zeros(40, 40);
        assert!(
            !applies(&d.as_mut(), big.as_ref(), big.as_ref()),
            "beyond nano-gemm"
        );
        let mut d = Mat::<f64>::zeros(14, 14);
        assert!(
            !applies(&d.as_mut(), a.transpose(), a.as_ref()),
            "row-major left"
        );
    }
}
