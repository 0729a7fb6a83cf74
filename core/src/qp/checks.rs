//! The input checks every [`QpBackend`](super::QpBackend) runs before data reach a solver:
//! shapes, symmetry of `P`, `l ≤ u`, finiteness (bad input is a typed [`QpError`], never a panic).

use super::{QpError, QpProblem, SYMMETRY_TOLERANCE};
use crate::error::DimensionError;
use faer::{ColRef, MatRef};

/// The [`QpError::Shape`] of matrix `what` (expected vs given (rows, columns)).
fn shape_error(what: &'static str, expected: (usize, usize), got: (usize, usize)) -> QpError {
    QpError::Shape {
        what,
        expected,
        got,
    }
}

/// Checks `problem` has `n` variables and `m` constraint rows (an update of a set-up backend).
pub fn check_size(n: usize, m: usize, problem: &QpProblem) -> Result<(), QpError> {
    DimensionError::check(|| "variables n of the QP", n, problem.n())?;
    DimensionError::check(|| "constraint rows m of the QP", m, problem.m())?;
    Ok(())
}

/// Checks `P` is n×n, finite and symmetric (to [`SYMMETRY_TOLERANCE`]).
pub fn check_p(p: MatRef<'_, f64>, n: usize) -> Result<(), QpError> {
    if p.nrows() != p.ncols() {
        return Err(QpError::NonSquareP {
            rows: p.nrows(),
            cols: p.ncols(),
        });
    }
    if p.nrows() != n {
        return Err(shape_error("P", (n, n), (p.nrows(), p.ncols())));
    }
    // Fast path over contiguous columns; the indexed loops below locate an error exactly.
    let fast = (0..n).all(|j| {
        let (Some(cj), true) = (col_slice(p, j), true) else {
            return false;
        };
        cj.iter().all(|v| v.is_finite())
            && (0..j).all(|i| {
                let lower = col_slice(p, i).map_or(f64::NAN, |ci| ci[j]);
                let upper = cj[i];
                (upper - lower).abs() <= SYMMETRY_TOLERANCE * (1.0 + upper.abs().max(lower.abs()))
            })
    });
    if fast {
        return Ok(());
    }
    for j in 0..n {
        for i in 0..n {
            let v = p[(i, j)];
            if !v.is_finite() {
                return Err(QpError::NotFinite {
                    what: "P",
                    row: i,
                    col: j,
                    value: v,
                });
            }
        }
    }
    for j in 0..n {
        for i in 0..j {
            let (upper, lower) = (p[(i, j)], p[(j, i)]);
            if (upper - lower).abs() > SYMMETRY_TOLERANCE * (1.0 + upper.abs().max(lower.abs())) {
                return Err(QpError::NonSymmetricP {
                    row: i,
                    col: j,
                    upper,
                    lower,
                });
            }
        }
    }
    Ok(())
}

/// Column `j` of `m` as a slice when it is contiguous (always for an owned `Mat`).
pub fn col_slice(m: MatRef<'_, f64>, j: usize) -> Option<&[f64]> {
    m.col(j).try_as_col_major().map(|c| c.as_slice())
}

/// Checks `q` has length n and is finite.
pub fn check_q(q: ColRef<'_, f64>, n: usize) -> Result<(), QpError> {
    check_finite_col("q", q, n)
}

/// Checks a vector has length `len` and is finite (used for `q` and warm starts).
pub fn check_finite_col(what: &'static str, v: ColRef<'_, f64>, len: usize) -> Result<(), QpError> {
    if v.nrows() != len {
        return Err(DimensionError::new(what, len, v.nrows()).into());
    }
    for i in 0..len {
        if !v[i].is_finite() {
            return Err(QpError::NotFinite {
                what,
                row: i,
                col: 0,
                value: v[i],
            });
        }
    }
    Ok(())
}

/// Checks `A` is m×n and finite.
pub fn check_a(a: MatRef<'_, f64>, m: usize, n: usize) -> Result<(), QpError> {
    if a.nrows() != m || a.ncols() != n {
        return Err(shape_error("A", (m, n), (a.nrows(), a.ncols())));
    }
    if (0..n).all(|j| col_slice(a, j).is_some_and(|c| c.iter().all(|v| v.is_finite()))) {
        return Ok(());
    }
    for j in 0..n {
        for i in 0..m {
            let v = a[(i, j)];
            if !v.is_finite() {
                return Err(QpError::NotFinite {
                    what: "A",
                    row: i,
                    col: j,
                    value: v,
                });
            }
        }
    }
    Ok(())
}

/// Checks `l`, `u` have length m, hold no NaN, and `l_i ≤ u_i`, `l_i < +∞`, `u_i > −∞`.
pub fn check_bounds(l: ColRef<'_, f64>, u: ColRef<'_, f64>, m: usize) -> Result<(), QpError> {
    if l.nrows() != m {
        return Err(DimensionError::new("l", m, l.nrows()).into());
    }
    if u.nrows() != m {
        return Err(DimensionError::new("u", m, u.nrows()).into());
    }
    for i in 0..m {
        let (lo, up) = (l[i], u[i]);
        if lo.is_nan() {
            return Err(QpError::NotFinite {
                what: "l",
                row: i,
                col: 0,
                value: lo,
            });
        }
        if up.is_nan() {
            return Err(QpError::NotFinite {
                what: "u",
                row: i,
                col: 0,
                value: up,
            });
        }
        if lo > up || lo == f64::INFINITY || up == f64::NEG_INFINITY {
            return Err(QpError::InvalidBounds {
                index: i,
                lower: lo,
                upper: up,
            });
        }
    }
    Ok(())
}
