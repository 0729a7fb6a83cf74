//! The error shapes shared below every other tompc crate: [`DimensionError`], a size that does
//! not fit, and [`NonFiniteError`], a NaN or ±∞ entry. `tompc-core` (the solvers' vocabulary)
//! and `tompc-multibody` (the rigid-body algorithms, which do not depend on `core`) both use
//! these, so one struct crosses from a multibody call into a model error unchanged.

#![warn(missing_docs)]

use std::borrow::Cow;
use thiserror::Error;

/// A size that does not fit: `what` has `got` where `expected` is needed. The one shape of every
/// "wrong length" (`core`'s `ModelError::Dimension`, `ProblemError::Dimension`,
/// `QpError::Dimension`, multibody's `InputError::Dimension`, the plant's `SimError::Dimension`
/// wrap it).
#[derive(Debug, Error, Clone, PartialEq, Eq)]
#[error("{what}: expected dimension {expected}, got {got}")]
pub struct DimensionError {
    /// Which quantity has the wrong size (`x0`, `q`, `warm start: us[3]`, `armature`, ...).
    pub what: Cow<'static, str>,
    /// The size needed.
    pub expected: usize,
    /// The size given.
    pub got: usize,
}

impl DimensionError {
    /// `what` has `got` where `expected` is needed (a `&'static str` name allocates nothing).
    pub fn new(what: impl Into<Cow<'static, str>>, expected: usize, got: usize) -> Self {
        Self {
            what: what.into(),
            expected,
            got,
        }
    }

    /// `Ok` if `expected == got`; the name is formatted only on failure.
    #[inline]
    pub fn check<S: Into<Cow<'static, str>>>(
        what: impl FnOnce() -> S,
        expected: usize,
        got: usize,
    ) -> Result<(), Self> {
        if expected == got {
            Ok(())
        } else {
            Err(Self::new(what(), expected, got))
        }
    }
}

/// An input vector with a NaN or ±∞ entry: `what[index]` is `value`.
#[derive(Debug, Error, Clone, PartialEq)]
#[error("{what}[{index}] is not finite ({value})")]
pub struct NonFiniteError {
    /// Which vector (`q`, `tau_cmd`, `v (integrated)`, ...).
    pub what: &'static str,
    /// The first offending index.
    pub index: usize,
    /// The value there.
    pub value: f64,
}

impl NonFiniteError {
    /// `Ok` if every entry of `x` is finite, else the first that is not.
    #[inline]
    pub fn check(what: &'static str, x: &[f64]) -> Result<(), Self> {
        match x.iter().position(|v| !v.is_finite()) {
            Some(index) => Err(Self {
                what,
                index,
                value: x[index],
            }),
            None => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn checks_name_the_first_fault() {
        assert!(DimensionError::check(|| "q", 3, 3).is_ok());
        let e = DimensionError::check(|| format!("us[{}]", 2), 3, 4).unwrap_err();
        assert_eq!(e.to_string(), "us[2]: expected dimension 3, got 4");
        assert!(NonFiniteError::check("v", &[0.0, 1.0]).is_ok());
        let e = NonFiniteError::check("v", &[0.0, f64::NAN, f64::INFINITY]).unwrap_err();
        assert_eq!((e.what, e.index), ("v", 1));
        assert_eq!(
            NonFiniteError::check("v", &[f64::NEG_INFINITY])
                .unwrap_err()
                .to_string(),
            "v[0] is not finite (-inf)"
        );
    }
}
