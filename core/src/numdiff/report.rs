//! What a check found: the entries with the largest errors, and the tolerance test.

use crate::error::ModelError;
use faer::MatRef;
use std::fmt;

/// Which derivative an [`Entry`] belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Block {
    /// `∂f/∂x` of dynamics (ndx × ndx).
    Fx,
    /// `∂f/∂u` of dynamics (ndx × nu).
    Fu,
    /// `∂r/∂x` of a residual (dim × ndx).
    Rx,
    /// `∂r/∂u` of a residual (dim × nu).
    Ru,
}

impl fmt::Display for Block {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Block::Fx => "Fx",
            Block::Fu => "Fu",
            Block::Rx => "Rx",
            Block::Ru => "Ru",
        })
    }
}

/// One entry of a derivative: where it is and its two values.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Entry {
    /// The derivative it belongs to.
    pub block: Block,
    /// Its row (the output: a state tangent or residual component).
    pub row: usize,
    /// Its column (the input: a state tangent or control component).
    pub col: usize,
    /// The value the model's `calc_diff` wrote.
    pub analytic: f64,
    /// The central-difference value.
    pub numeric: f64,
    /// The scale of its derivative: 1 + the largest magnitude in its block of finite
    /// differences.
    pub scale: f64,
}

impl Entry {
    /// `|analytic − numeric|`.
    pub fn abs_error(&self) -> f64 {
        (self.analytic - self.numeric).abs()
    }

    /// `|analytic − numeric| / scale`: the error relative to the scale of the derivative.
    pub fn rel_error(&self) -> f64 {
        self.abs_error() / self.scale
    }
}

impl fmt::Display for Entry {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}[{}, {}] (analytic {:e}, finite differences {:e})",
            self.block, self.row, self.col, self.analytic, self.numeric
        )
    }
}

/// The result of one check: the entries with the largest absolute and relative errors (the
/// first of equal ones, blocks in the order Fx, Fu or Rx, Ru, entries column by column).
/// Without any entry (empty derivatives) both are a zero entry at `[0, 0]` of the first block.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DerivativeReport {
    /// The entry with the largest [`Entry::abs_error`].
    pub largest_abs: Entry,
    /// The entry with the largest [`Entry::rel_error`].
    pub largest_rel: Entry,
}

impl DerivativeReport {
    /// The largest relative error [`Entry::rel_error`]: what [`DerivativeReport::check`]
    /// compares with the tolerance.
    pub fn max_error(&self) -> f64 {
        self.largest_rel.rel_error()
    }

    /// `Ok` when [`DerivativeReport::max_error`] is at most `tolerance`, else the worst entry.
    pub fn check(&self, tolerance: f64) -> Result<(), DerivativeMismatch> {
        if self.max_error() <= tolerance {
            Ok(())
        } else {
            Err(DerivativeMismatch {
                entry: self.largest_rel,
                tolerance,
            })
        }
    }
}

impl fmt::Display for DerivativeReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (rel, abs) = (&self.largest_rel, &self.largest_abs);
        write!(f, "largest error {:.1e} at {rel}", self.max_error())?;
        if abs.block != rel.block || abs.row != rel.row || abs.col != rel.col {
            write!(
                f,
                ", largest absolute error {:.1e} at {abs}",
                abs.abs_error()
            )?;
        }
        Ok(())
    }
}

/// A derivative that differs from its finite differences by more than the tolerance.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error("{entry} differs by {:.2e} (relative), more than the tolerance {tolerance:e}", entry.rel_error())]
pub struct DerivativeMismatch {
    /// The entry with the largest relative error.
    pub entry: Entry,
    /// The tolerance it was checked against.
    pub tolerance: f64,
}

/// The largest errors over the blocks, refusing non-finite values.
pub(super) fn compare(
    blocks: [(Block, MatRef<'_, f64>, MatRef<'_, f64>); 2],
) -> Result<DerivativeReport, ModelError> {
    let (mut largest_abs, mut largest_rel): (Option<Entry>, Option<Entry>) = (None, None);
    for (block, analytic, numeric) in blocks {
        let mut largest = 0.0f64;
        for col in 0..numeric.ncols() {
            for row in 0..numeric.nrows() {
                let n = numeric[(row, col)];
                if !n.is_finite() {
                    return Err(ModelError::NonFinite(format!(
                        "finite differences of {block}"
                    )));
                }
                largest = largest.max(n.abs());
            }
        }
        for col in 0..analytic.ncols() {
            for row in 0..analytic.nrows() {
                let e = Entry {
                    block,
                    row,
                    col,
                    analytic: analytic[(row, col)],
                    numeric: numeric[(row, col)],
                    scale: 1.0 + largest,
                };
                if !e.analytic.is_finite() {
                    return Err(ModelError::NonFinite(format!("analytic {block}")));
                }
                if largest_abs.is_none_or(|l| e.abs_error() > l.abs_error()) {
                    largest_abs = Some(e);
                }
                if largest_rel.is_none_or(|l| e.rel_error() > l.rel_error()) {
                    largest_rel = Some(e);
                }
            }
        }
    }
    let zero = Entry {
        block: blocks[0].0,
        row: 0,
        col: 0,
        analytic: 0.0,
        numeric: 0.0,
        scale: 1.0,
    };
    Ok(DerivativeReport {
        largest_abs: largest_abs.unwrap_or(zero),
        largest_rel: largest_rel.unwrap_or(zero),
    })
}
