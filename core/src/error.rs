//! Typed errors shared by models and solvers.

use thiserror::Error;

/// An error raised while evaluating a model (dynamics, residual or cost) at one point.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ModelError {
    /// An input or output had the wrong length.
    #[error("{what}: expected dimension {expected}, got {got}")]
    Dimension {
        /// Which quantity had the wrong size.
        what: String,
        /// The size the model expects.
        expected: usize,
        /// The size it was given.
        got: usize,
    },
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
    /// Anything else the model wants to report (a library below it failed: its message).
    #[error("{0}")]
    Other(String),
}

/// Checks a length, naming the quantity in the error: the one dimension check of models.
pub fn check_len(what: &str, expected: usize, got: usize) -> Result<(), ModelError> {
    if expected == got {
        Ok(())
    } else {
        Err(ModelError::Dimension {
            what: what.to_string(),
            expected,
            got,
        })
    }
}

/// An error found while building a [`crate::Problem`] or checking a trajectory against it.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ProblemError {
    /// Sizes do not fit together.
    #[error("dimension mismatch in {what}: expected {expected}, got {got}")]
    Dimension {
        /// Which quantity had the wrong size (e.g. `x0`, `warm start us[3]`).
        what: String,
        /// The size the problem expects.
        expected: usize,
        /// The size it was given.
        got: usize,
    },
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
