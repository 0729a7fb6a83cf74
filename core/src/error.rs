//! Typed errors shared by models and solvers.
//!
//! Two small types are shared by the enums here: [`DimensionError`], the one shape of a size
//! that does not fit (every "wrong length" of the solver crates is one), and [`ExternalError`],
//! an error of a library the model calls (a multibody algorithm, a collision query) that `core`
//! cannot name, kept typed rather than turned into text.

use std::sync::Arc;
use thiserror::Error;

/// A size that does not fit (`tompc-errors`' struct, the same one multibody's errors carry):
/// the one shape of the dimension errors of models, problems and QPs.
pub use tompc_errors::DimensionError;

/// An error of a library below the model that `core` cannot name (a multibody algorithm that
/// rejected its input, a collision query), kept typed: [`ExternalError::downcast_ref`] gives the
/// original error back, and its message and sources are shown as they are.
///
/// Equality is by type name and message: the errors of the solvers derive `PartialEq` (tests
/// compare them, a report compares the error of one call with the next), and a
/// `dyn Error` has no equality of its own. Two external errors are equal when they have the same
/// type and say the same thing, whether or not they are the same object.
#[derive(Debug, Clone)]
pub struct ExternalError {
    type_name: &'static str,
    error: Arc<dyn std::error::Error + Send + Sync>,
}

impl ExternalError {
    /// Wraps `error`, keeping its type.
    pub fn new<E: std::error::Error + Send + Sync + 'static>(error: E) -> Self {
        Self {
            type_name: std::any::type_name::<E>(),
            error: Arc::new(error),
        }
    }

    /// The original error if it is an `E`.
    pub fn downcast_ref<E: std::error::Error + 'static>(&self) -> Option<&E> {
        self.error.downcast_ref::<E>()
    }

    /// The original error.
    pub fn get(&self) -> &(dyn std::error::Error + Send + Sync + 'static) {
        &*self.error
    }

    /// The Rust type name of the original error (e.g. `tompc_multibody::error::InputError`).
    pub fn type_name(&self) -> &'static str {
        self.type_name
    }
}

impl std::fmt::Display for ExternalError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.error.fmt(f)
    }
}

/// Transparent: the message is the original's, and so are its sources.
impl std::error::Error for ExternalError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        self.error.source()
    }
}

impl PartialEq for ExternalError {
    fn eq(&self, other: &Self) -> bool {
        self.type_name == other.type_name && self.error.to_string() == other.error.to_string()
    }
}

/// An error raised while evaluating a model (dynamics, residual or cost) at one point.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ModelError {
    /// An input or output had the wrong length.
    #[error(transparent)]
    Dimension(#[from] DimensionError),
    /// The model produced or received a non-finite number.
    #[error("non-finite value in {0}")]
    NonFinite(String),
    /// A [`CostHandle`](crate::CostHandle) that does not name a term of this cost.
    #[error("invalid cost handle: {0}")]
    InvalidHandle(String),
    /// The knot's data lacks what the model needs (e.g. a residual built for other dynamics,
    /// or a cost workspace made before terms were added).
    #[error("the knot data has no {0}")]
    MissingData(String),
    /// A value is outside what the model accepts (e.g. a reference that is not a rotation).
    #[error("invalid {what}: {why}")]
    Invalid {
        /// Which value.
        what: String,
        /// Why it is refused.
        why: String,
    },
    /// A library below the model failed (e.g. a multibody algorithm or a collision query): its
    /// error, typed ([`ExternalError::downcast_ref`]).
    #[error(transparent)]
    External(ExternalError),
}

impl ModelError {
    /// A [`ModelError::External`] holding `error`.
    pub fn external<E: std::error::Error + Send + Sync + 'static>(error: E) -> Self {
        ModelError::External(ExternalError::new(error))
    }
}

/// Checks a length, naming the quantity in the error: the one dimension check of models.
pub fn check_len(what: &str, expected: usize, got: usize) -> Result<(), ModelError> {
    if expected == got {
        Ok(())
    } else {
        Err(DimensionError::new(what.to_owned(), expected, got).into())
    }
}

/// An error found while building a [`crate::Problem`] or checking a trajectory against it.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ProblemError {
    /// Sizes do not fit together.
    #[error(transparent)]
    Dimension(#[from] DimensionError),
    /// A given vector contains NaN or infinity.
    #[error("non-finite value in {0}")]
    NonFinite(String),
    /// The problem has no running stage.
    #[error("a problem needs at least one running stage")]
    EmptyHorizon,
    /// A stage or knot index is out of range.
    #[error("knot {index} out of range (horizon {horizon})")]
    KnotOutOfRange {
        /// The index asked for.
        index: usize,
        /// The problem's horizon T.
        horizon: usize,
    },
    /// A cost term name that does not exist.
    #[error("no cost term named `{0}`")]
    UnknownCost(String),
    /// A setting is outside its valid range.
    #[error("invalid setting {name}: {why}")]
    InvalidSetting {
        /// The setting.
        name: &'static str,
        /// What is wrong with it.
        why: String,
    },
}

/// An error that ends a solve. The trajectory handed back by the solver is the last finite iterate.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum SolveError {
    /// The problem, warm start or penalty does not fit together.
    #[error(transparent)]
    Problem(#[from] ProblemError),
    /// A model failed at a knot.
    #[error("model error at knot {knot}: {source}")]
    Model {
        /// The knot (0..=T, T = terminal) where the model failed.
        knot: usize,
        /// What the model reported.
        source: ModelError,
    },
    /// A value, gradient or Hessian became NaN or infinite at a knot.
    #[error("non-finite {what} at knot {knot}")]
    NonFinite {
        /// Which quantity became non-finite (`cost`, `dynamics`, `derivatives`, ...).
        what: &'static str,
        /// The knot where it happened.
        knot: usize,
    },
    /// The regularisation hit its upper bound without a usable step: the problem is too
    /// ill-conditioned or not bounded below along the search direction.
    #[error("diverged: {0}")]
    Diverged(String),
    /// The solver does not offer what was asked of it (e.g. the LQ interface).
    #[error("unsupported: {0}")]
    Unsupported(String),
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, Error, PartialEq)]
    #[error("pair {0} is too close")]
    struct Below(usize);

    #[test]
    fn a_dimension_error_names_what_and_both_sizes() {
        let e = ModelError::from(DimensionError::new("x0", 14, 7));
        assert_eq!(e.to_string(), "x0: expected dimension 14, got 7");
        assert_eq!(DimensionError::check(|| "u", 2, 2), Ok(()));
        let p =
            ProblemError::from(DimensionError::check(|| format!("us[{}]", 3), 2, 1).unwrap_err());
        assert_eq!(p.to_string(), "us[3]: expected dimension 2, got 1");
    }

    #[test]
    fn an_external_error_keeps_its_type_and_message() {
        let e = ModelError::external(Below(3));
        assert_eq!(e.to_string(), "pair 3 is too close");
        let ModelError::External(x) = &e else {
            panic!("not external: {e}")
        };
        assert_eq!(x.downcast_ref::<Below>(), Some(&Below(3)));
        assert!(x.downcast_ref::<DimensionError>().is_none());
        assert!(x.type_name().ends_with("Below"), "{}", x.type_name());
        // equal by type and message, not by identity
        assert_eq!(e, ModelError::external(Below(3)));
        assert_ne!(e, ModelError::external(Below(4)));
        assert_ne!(
            e,
            ModelError::external(DimensionError::new("pair 3 is too close", 0, 0))
        );
        assert_eq!(e.clone(), e);
    }
}
