//! In-place Cholesky factorisation and solves for the small SPD blocks (Quu), with
//! fixed-size kernels that do the general loops' operations in the same order.

use super::col_slice;
use faer::reborrow::{Reborrow, ReborrowMut};
use faer::{MatMut, MatRef};

/// Largest factor [`cholesky_solve_in_place`] copies into a packed stack buffer.
const PACKED_MAX: usize = 16;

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
    #[cfg(target_arch = "x86_64")]
    {
        if super::fma::fma_path() {
            // SAFETY: the CPU has AVX (just checked); `bt` holds N rows of m entries.
            unsafe { solve_transposed_fixed_avx(&lf, bt, m) };
            return;
        }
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

/// [`solve_transposed_fixed`] four right-hand sides at a time, one per lane of an AVX
/// register: [`solve_fixed_one`]'s operations (divisions, then products subtracted, unfused)
/// lane by lane, so the same bits, with the divisions' latency shared by four solves.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx,avx2")]
unsafe fn solve_transposed_fixed_avx<const N: usize>(l: &[[f64; N]; N], bt: &mut [f64], m: usize) {
    use std::arch::x86_64::*;
    assert!(bt.len() >= N * m);
    let p = bt.as_mut_ptr();
    for r0 in (0..m).step_by(4) {
        let mask = super::fma::lane_mask((m - r0).min(4));
        let mut x = [_mm256_setzero_pd(); N];
        for (i, xi) in x.iter_mut().enumerate() {
            // SAFETY: entries r0 .. r0 + 4 of row i (masked to the m right-hand sides).
            *xi = unsafe { _mm256_maskload_pd(p.add(i * m + r0), mask) };
        }
        let at = |v: f64| _mm256_set1_pd(v);
        for i in 0..N {
            let xi = _mm256_div_pd(x[i], at(l[i][i]));
            x[i] = xi;
            for k in i + 1..N {
                x[k] = _mm256_sub_pd(x[k], _mm256_mul_pd(at(l[i][k]), xi));
            }
        }
        for i in (0..N).rev() {
            let mut s = x[i];
            for k in i + 1..N {
                s = _mm256_sub_pd(s, _mm256_mul_pd(at(l[i][k]), x[k]));
            }
            x[i] = _mm256_div_pd(s, at(l[i][i]));
        }
        for (i, xi) in x.iter().enumerate() {
            // SAFETY: as the loads.
            unsafe { _mm256_maskstore_pd(p.add(i * m + r0), mask, *xi) };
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
    fn cholesky_rejects_indefinite() {
        let mut a = Mat::from_fn(2, 2, |i, j| if i == j { 1.0 } else { 2.0 });
        assert!(!cholesky_in_place(a.as_mut()));
    }
}
