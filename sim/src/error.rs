//! Errors of the closed-loop plant.

use thiserror::Error;
use tompc_multibody::{DimensionError, NonFiniteError};

/// Why a plant could not be built or stepped. The plant never panics on bad input: every
/// rejected value is reported here, naming what was wrong.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum SimError {
    /// A configuration parameter is outside its valid range.
    #[error("invalid plant config `{name}`: {why}")]
    InvalidConfig {
        /// The parameter (e.g. `dt`, `mismatch.mass_scale[2]`, `surface.normal`).
        name: String,
        /// What is wrong with it.
        why: String,
    },
    /// An input or configuration vector has the wrong length (a per-joint list: `expected`
    /// is the number of joints, its other accepted lengths are named in `what`).
    #[error(transparent)]
    Dimension(#[from] DimensionError),
    /// An input (torque, state) or the integrated state contains NaN or ±∞.
    #[error(transparent)]
    NonFinite(#[from] NonFiniteError),
    /// The plant's model refused a configured change (a mass scale or an armature).
    #[error("invalid plant config `{name}`: {source}")]
    Model {
        /// The parameter (e.g. `mismatch.mass_scale[2]`, `mismatch.armature`).
        name: String,
        /// The model's error.
        source: tompc_multibody::ModelBuildError,
    },
    /// A frame name that the model does not have.
    #[error("the plant model has no frame named '{name}'")]
    UnknownFrame {
        /// The name asked for.
        name: String,
    },
    /// A multibody algorithm rejected its input.
    #[error("multibody evaluation failed: {0}")]
    Multibody(#[from] tompc_multibody::InputError),
}

/// Checks the length and finiteness of an input vector.
pub(crate) fn check_input(what: &'static str, x: &[f64], n: usize) -> Result<(), SimError> {
    DimensionError::check(|| what, n, x.len())?;
    check_finite(what, x)
}

/// Checks that every entry of `x` is finite.
pub(crate) fn check_finite(what: &'static str, x: &[f64]) -> Result<(), SimError> {
    Ok(NonFiniteError::check(what, x)?)
}
