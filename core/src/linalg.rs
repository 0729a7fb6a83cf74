//! Small dense helpers over faer used by every solver: sequential matmul and an in-place
//! Cholesky for the tiny SPD blocks (Quu, nu ≤ ~20) that appear once per knot.

use faer::linalg::matmul::matmul;
use faer::reborrow::{Reborrow, ReborrowMut};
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

/// Column `j` of `m` as a slice, if its entries are contiguous.
#[inline]
fn col_slice<'a>(m: MatRef<'a, f64>, j: usize) -> Option<&'a [f64]> {
    m.col(j).try_as_col_major().map(|c| c.as_slice())
}

/// Row `i` of `m` as a slice, if its entries are contiguous.
#[inline]
fn row_slice<'a>(m: MatRef<'a, f64>, i: usize) -> Option<&'a [f64]> {
    m.row(i)
        .transpose()
        .try_as_col_major()
        .map(|c| c.as_slice())
}

/// Largest factor [`cholesky_solve_in_place`] copies into a packed stack buffer.
const PACKED_MAX: usize = 16;

/// `dst = beta·dst + alpha·a·x` for a column `x`. A column-major `a` of 64 entries or more (the
/// 14×14, 14×7 and 7×14 blocks of a 7-DoF robot) goes to faer's runtime-dispatched SIMD kernel:
/// measured on the Panda FDDP solve it beats [`gemm`]'s plain loop there. Smaller shapes and
/// row-major (transposed) views keep the loop (faer's row-major kernel copies the vector first).
#[inline]
pub fn gemv(dst: ColMut<'_, f64>, add: bool, a: MatRef<'_, f64>, x: ColRef<'_, f64>, alpha: f64) {
    if a.nrows() * a.ncols() >= 64 && a.row_stride() == 1 {
        let accum = if add { Accum::Add } else { Accum::Replace };
        matmul(dst.as_mat_mut(), accum, a, x.as_mat(), alpha, Par::Seq);
        return;
    }
    gemm(dst.as_mat_mut(), add, a, x.as_mat(), alpha);
}

/// Dot product of two equally long slices, summed in order: the solvers' costs and models
/// are summed this way (changing the order changes their last bits, and with them iterates).
#[inline]
pub fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Dot product of two slices (over the shorter length) with four partial sums: independent
/// chains the CPU runs in parallel, faster than [`dot`] on long rows (the dense QP's), summed
/// in a different order.
#[inline(always)]
pub fn dot_4way(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut s = [0.0f64; 4];
    let (chunks_a, chunks_b) = (a.chunks_exact(4), b.chunks_exact(4));
    let tail: f64 = chunks_a
        .remainder()
        .iter()
        .zip(chunks_b.remainder())
        .map(|(x, y)| x * y)
        .sum();
    for (ca, cb) in chunks_a.zip(chunks_b) {
        s[0] += ca[0] * cb[0];
        s[1] += ca[1] * cb[1];
        s[2] += ca[2] * cb[2];
        s[3] += ca[3] * cb[3];
    }
    (s[0] + s[1]) + (s[2] + s[3]) + tail
}

/// `y += alpha · x` (over the shorter length).
#[inline(always)]
pub fn axpy(alpha: f64, x: &[f64], y: &mut [f64]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += alpha * xi;
    }
}

/// Largest absolute entry of a slice (0 for an empty slice).
#[inline]
pub fn norm_inf(a: &[f64]) -> f64 {
    a.iter().fold(0.0, |m, v| m.max(v.abs()))
}

/// True if every entry of the slice is finite.
#[inline]
pub fn slice_is_finite(a: &[f64]) -> bool {
    // An entry is not finite iff its exponent field is all ones; adding one unit of the
    // exponent's lowest bit to the masked field carries into the sign bit exactly then. The OR
    // over all entries is an integer reduction, which the compiler vectorises.
    const EXP: u64 = 0x7ff0_0000_0000_0000;
    const ONE: u64 = 1 << 52;
    let bad = a
        .iter()
        .fold(0u64, |acc, v| acc | ((v.to_bits() & EXP) + ONE));
    bad >> 63 == 0
}

/// True if every entry of the matrix is finite.
pub fn mat_is_finite(m: MatRef<'_, f64>) -> bool {
    (0..m.ncols()).all(|j| match col_slice(m, j) {
        Some(c) => slice_is_finite(c),
        None => {
            let c = m.col(j);
            (0..m.nrows()).all(|i| c[i].is_finite())
        }
    })
}

/// Replaces the lower triangle of the symmetric matrix `a` by its Cholesky factor `L` (a = L·Lᵀ).
/// The strict upper triangle is left untouched. Returns `false` if `a` is not positive definite.
pub fn cholesky_in_place(a: MatMut<'_, f64>) -> bool {
    let n = a.nrows();
    macro_rules! fixed {
        ($($n:literal)*) => {
            match n {
                $($n => return cholesky_fixed::<$n>(a),)*
                _ => {}
            }
        };
    }
    fixed!(1 2 3 4 5 6 7 8);
    cholesky_loop(a)
}

/// The general column-by-column Cholesky loop of [`cholesky_in_place`] (any order).
fn cholesky_loop(mut a: MatMut<'_, f64>) -> bool {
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

/// [`cholesky_in_place`] for order `N`, on a register copy of the lower triangle (`l[j]` =
/// column j): the same operations in the same order, unrolled. `a` is written back only on
/// success.
fn cholesky_fixed<const N: usize>(mut a: MatMut<'_, f64>) -> bool {
    let mut l = [[0.0; N]; N];
    for (j, c) in l.iter_mut().enumerate() {
        match col_slice(a.rb(), j) {
            Some(col) => c[j..].copy_from_slice(&col[j..]),
            None => {
                for (i, v) in c.iter_mut().enumerate().skip(j) {
                    *v = a[(i, j)];
                }
            }
        }
    }
    for j in 0..N {
        let mut d = l[j][j];
        for k in 0..j {
            d -= l[k][j] * l[k][j];
        }
        if !(d > 0.0) || !d.is_finite() {
            return false;
        }
        let d = d.sqrt();
        l[j][j] = d;
        for i in j + 1..N {
            let mut s = l[j][i];
            for k in 0..j {
                s -= l[k][i] * l[k][j];
            }
            l[j][i] = s / d;
        }
    }
    for (j, c) in l.iter().enumerate() {
        match a.rb_mut().col_mut(j).try_as_col_major_mut() {
            Some(col) => col.as_slice_mut()[j..].copy_from_slice(&c[j..]),
            None => {
                for (i, v) in c.iter().enumerate().skip(j) {
                    a[(i, j)] = *v;
                }
            }
        }
    }
    true
}

/// Solves `L·Lᵀ·X = B` in place (B overwritten by X), with `l` from [`cholesky_in_place`].
pub fn cholesky_solve_in_place(l: MatRef<'_, f64>, mut b: MatMut<'_, f64>) {
    let n = l.nrows();
    // L packed column by column (one slice per column instead of indexed reads)
    let mut packed = [0.0; PACKED_MAX * PACKED_MAX];
    let fast = n > 0 && n <= PACKED_MAX && (0..n).all(|j| col_slice(l, j).is_some());
    if fast {
        for j in 0..n {
            packed[j * n..(j + 1) * n].copy_from_slice(col_slice(l, j).unwrap_or_default());
        }
    }
    for c in 0..b.ncols() {
        let mut bc = b.rb_mut().col_mut(c);
        match (fast, bc.rb_mut().try_as_col_major_mut()) {
            (true, Some(x)) => {
                // the same operations in the same order as the indexed form below, read from
                // contiguous columns of L (forward: column-oriented updates; backward: dots)
                let x = x.as_slice_mut();
                for (i, li) in packed[..n * n].chunks_exact(n).enumerate() {
                    let xi = x[i] / li[i];
                    x[i] = xi;
                    for (xk, lk) in x[i + 1..n].iter_mut().zip(&li[i + 1..n]) {
                        *xk -= lk * xi;
                    }
                }
                for (i, li) in packed[..n * n].chunks_exact(n).enumerate().rev() {
                    let s = x[i + 1..n]
                        .iter()
                        .zip(&li[i + 1..n])
                        .fold(x[i], |s, (xk, lk)| s - lk * xk);
                    x[i] = s / li[i];
                }
            }
            _ => {
                for i in 0..n {
                    let mut s = bc[i];
                    for k in 0..i {
                        s -= l[(i, k)] * bc[k];
                    }
                    bc[i] = s / l[(i, i)];
                }
                for i in (0..n).rev() {
                    let mut s = bc[i];
                    for k in i + 1..n {
                        s -= l[(k, i)] * bc[k];
                    }
                    bc[i] = s / l[(i, i)];
                }
            }
        }
    }
}

/// `L Lᵀ x = x` for one right-hand side held in registers, `l[j]` = column j of L: the same
/// operations in the same order as the general loops of [`cholesky_solve_in_place`], with the
/// order known at compile time (fully unrolled for the small Quu of robot problems).
#[inline(always)]
fn solve_fixed_one<const N: usize>(l: &[[f64; N]; N], x: &mut [f64; N]) {
    for i in 0..N {
        let xi = x[i] / l[i][i];
        x[i] = xi;
        for k in i + 1..N {
            x[k] -= l[i][k] * xi;
        }
    }
    for i in (0..N).rev() {
        let mut s = x[i];
        for k in i + 1..N {
            s -= l[i][k] * x[k];
        }
        x[i] = s / l[i][i];
    }
}

/// [`cholesky_solve_transposed_in_place`] for a factor of order `N` (columns of `l` contiguous).
fn solve_transposed_fixed<const N: usize>(l: MatRef<'_, f64>, bt: &mut [f64], m: usize) {
    let mut lf = [[0.0; N]; N];
    for (j, c) in lf.iter_mut().enumerate() {
        c.copy_from_slice(col_slice(l, j).unwrap_or_default());
    }
    for r in 0..m {
        let mut x = [0.0; N];
        for (i, xi) in x.iter_mut().enumerate() {
            *xi = bt[i * m + r];
        }
        solve_fixed_one(&lf, &mut x);
        for (i, xi) in x.iter().enumerate() {
            bt[i * m + r] = *xi;
        }
    }
}

/// Solves `L·Lᵀ·X = B` for many right-hand sides stored **transposed**: `bt` holds `Bᵀ`
/// column-major with `m` rows (column i, `bt[i·m .. (i+1)·m]`, is row i of `B`, one entry per
/// right-hand side) and is overwritten by `Xᵀ`. Every entry goes through exactly the operations,
/// in the same order, of [`cholesky_solve_in_place`] on its column, so the result is the same to
/// the bit; here each step is an axpy over all right-hand sides at once (contiguous, vectorised)
/// instead of n short loops per right-hand side; for n ≤ 8 a fixed-size kernel solves one
/// right-hand side at a time fully unrolled (same operations again). `l` needs contiguous columns (as from a `Mat`);
/// otherwise, or if `bt.len() != m·n`, returns `false` and leaves `bt` untouched.
pub fn cholesky_solve_transposed_in_place(l: MatRef<'_, f64>, bt: &mut [f64], m: usize) -> bool {
    let n = l.nrows();
    if bt.len() != m * n || l.ncols() != n || (0..n).any(|j| col_slice(l, j).is_none()) {
        return false;
    }
    if m == 0 {
        return true;
    }
    macro_rules! fixed {
        ($($n:literal)*) => {
            match n {
                $($n => {
                    solve_transposed_fixed::<$n>(l, bt, m);
                    return true;
                })*
                _ => {}
            }
        };
    }
    fixed!(1 2 3 4 5 6 7 8);
    // forward, L y = b: y_i = b_i / L_ii, then b_k −= L_ki y_i for k > i
    for i in 0..n {
        let li = col_slice(l, i).unwrap_or_default();
        let (head, tail) = bt.split_at_mut((i + 1) * m);
        let yi = &mut head[i * m..];
        let d = li[i];
        for v in yi.iter_mut() {
            *v /= d;
        }
        for (k, bk) in tail.chunks_exact_mut(m).enumerate() {
            let lki = li[i + 1 + k];
            for (b, y) in bk.iter_mut().zip(yi.iter()) {
                *b -= lki * y;
            }
        }
    }
    // backward, Lᵀ x = y: x_i = (y_i − Σ_{k>i} L_ki x_k) / L_ii, k increasing
    for i in (0..n).rev() {
        let li = col_slice(l, i).unwrap_or_default();
        let (head, tail) = bt.split_at_mut((i + 1) * m);
        let xi = &mut head[i * m..];
        for (k, xk) in tail.chunks_exact(m).enumerate() {
            let lki = li[i + 1 + k];
            for (x, v) in xi.iter_mut().zip(xk) {
                *x -= lki * v;
            }
        }
        let d = li[i];
        for v in xi.iter_mut() {
            *v /= d;
        }
    }
    true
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
    fn transposed_solve_matches_the_column_solve_to_the_bit() {
        for (n, m) in [
            (7, 15),
            (3, 1),
            (1, 4),
            (5, 0),
            (0, 3),
            (8, 17),
            (9, 5),
            (12, 25),
        ] {
            let a = Mat::from_fn(n, n, |i, j| {
                let base = 1.0 / (1.0 + (i + j) as f64) + ((i * 3 + j * 5) % 7) as f64 * 0.01;
                if i == j {
                    base + n as f64
                } else {
                    base
                }
            });
            let a = &a + a.transpose();
            let mut l = a.clone();
            assert!(cholesky_in_place(l.as_mut()));
            let b = Mat::from_fn(n, m, |i, j| ((i * 11 + j * 7) % 13) as f64 * 0.3 - 1.7);
            let mut x = b.clone();
            cholesky_solve_in_place(l.as_ref(), x.as_mut());
            let mut bt: Vec<f64> = (0..n)
                .flat_map(|i| (0..m).map(move |j| (i, j)))
                .map(|(i, j)| b[(i, j)])
                .collect();
            assert!(cholesky_solve_transposed_in_place(l.as_ref(), &mut bt, m));
            for i in 0..n {
                for j in 0..m {
                    assert_eq!(
                        bt[i * m + j].to_bits(),
                        x[(i, j)].to_bits(),
                        "{n}x{m} ({i},{j})"
                    );
                }
            }
            if n > 0 && m > 0 {
                assert!((&a * &x - &b).norm_max() < 1e-12);
            }
        }
        // wrong buffer length or a strided factor: refused, buffer untouched
        let l = Mat::<f64>::identity(3, 3);
        let mut short = vec![1.0; 5];
        assert!(!cholesky_solve_transposed_in_place(
            l.as_ref(),
            &mut short,
            2
        ));
        assert_eq!(short, vec![1.0; 5]);
        let mut buf = vec![1.0; 6];
        assert!(!cholesky_solve_transposed_in_place(
            l.transpose(),
            &mut buf,
            2
        ));
        assert_eq!(buf, vec![1.0; 6]);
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

    #[test]
    fn fixed_size_cholesky_equals_the_general_loop_to_the_bit() {
        for n in 1..=10 {
            let b = Mat::from_fn(n, n, |i, j| ((i * 7 + j * 5) % 11) as f64 * 0.1 - 0.4);
            let a = &b * b.transpose() + Mat::<f64>::identity(n, n) * 0.5;
            let (mut x, mut y) = (a.clone(), a.clone());
            assert!(cholesky_in_place(x.as_mut()) && cholesky_loop(y.as_mut()));
            for j in 0..n {
                for i in j..n {
                    assert_eq!(
                        x[(i, j)].to_bits(),
                        y[(i, j)].to_bits(),
                        "n = {n} ({i},{j})"
                    );
                }
                for i in 0..j {
                    assert_eq!(x[(i, j)], a[(i, j)], "strict upper triangle untouched");
                }
            }
            let mut bad = a.clone();
            bad[(n - 1, n - 1)] = -1.0;
            assert!(!cholesky_in_place(bad.as_mut()));
        }
    }

    #[test]
    fn finiteness_checks_see_every_entry() {
        let specials = [
            0.0,
            -0.0,
            f64::MIN_POSITIVE,
            5e-324,
            f64::MAX,
            -f64::MAX,
            1.0,
            -2.5e300,
        ];
        for len in 0..11 {
            let mut v: Vec<f64> = (0..len).map(|i| specials[i % specials.len()]).collect();
            assert!(slice_is_finite(&v));
            for k in 0..len {
                for bad in [f64::NAN, -f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                    let keep = v[k];
                    v[k] = bad;
                    assert!(!slice_is_finite(&v), "len {len}, entry {k} = {bad}");
                    v[k] = keep;
                }
            }
        }
        let mut m = Mat::from_fn(5, 3, |i, j| specials[(i * 3 + j) % specials.len()]);
        assert!(mat_is_finite(m.as_ref()) && mat_is_finite(m.transpose()));
        m[(4, 2)] = f64::NAN;
        assert!(!mat_is_finite(m.as_ref()) && !mat_is_finite(m.transpose()));
        m[(4, 2)] = f64::NEG_INFINITY;
        assert!(!mat_is_finite(m.as_ref()) && !mat_is_finite(m.transpose()));
    }

    #[test]
    fn cholesky_rejects_indefinite() {
        let mut a = Mat::from_fn(2, 2, |i, j| if i == j { 1.0 } else { 2.0 });
        assert!(!cholesky_in_place(a.as_mut()));
    }
}
