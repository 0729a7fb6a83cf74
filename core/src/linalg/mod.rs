//! Small dense helpers over faer used by every solver: sequential matmul and an in-place
//! Cholesky for the tiny SPD blocks (Quu, nu ≤ ~20) that appear once per knot.

mod cholesky;
mod fma;
mod fma_matmul;
mod product;
mod transpose;
mod vector;

pub use cholesky::{
    cholesky_in_place, cholesky_solve_in_place, cholesky_solve_transposed_in_place,
};
pub use product::{affine, gemm, gemm_plus, gemv, gemv_transposed_add};
pub use transpose::transpose_into;
pub(crate) use vector::nonzero_spans;
pub use vector::{all_finite, axpy, dot, dot_4way, mat_is_finite, norm_inf, slice_is_finite};

use faer::{MatMut, MatRef};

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

/// Replaces each off-diagonal pair by its mean, making `a` exactly symmetric (both triangles
/// are read: a matrix that is symmetric up to rounding stays where it was).
pub fn symmetrize(mut a: MatMut<'_, f64>) {
    let n = a.nrows().min(a.ncols());
    let (rs, cs) = (a.row_stride(), a.col_stride());
    if rs == 1 && cs >= n as isize {
        // contiguous columns: column j below the diagonal against row j right of it, through
        // the raw pointer (the entries of the indexed form below, same operations)
        let p = a.as_ptr_mut();
        let cs = cs as usize;
        for j in 0..n {
            for i in j + 1..n {
                // SAFETY: i, j < n ≤ nrows, ncols; (i, j) and (j, i) are distinct entries.
                unsafe {
                    let lower = p.add(i + j * cs);
                    let upper = p.add(j + i * cs);
                    let v = 0.5 * (*lower + *upper);
                    *lower = v;
                    *upper = v;
                }
            }
        }
        return;
    }
    for j in 0..n {
        for i in j + 1..n {
            let v = 0.5 * (a[(i, j)] + a[(j, i)]);
            a[(i, j)] = v;
            a[(j, i)] = v;
        }
    }
}
