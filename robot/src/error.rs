//! Errors of the Panda module: building models, dynamics, residuals and problems.

use tompc_core::{ModelError, ProblemError};

/// Why a Panda model, residual or problem could not be built.
#[derive(Debug, thiserror::Error)]
pub enum RobotError {
    /// The multibody model could not be read or built.
    #[error(transparent)]
    Multibody(#[from] tompc_multibody::ModelBuildError),
    /// A cost or model was rejected by `tompc-core`.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// The problem could not be assembled.
    #[error(transparent)]
    Problem(#[from] ProblemError),
    /// A model evaluation failed while building (e.g. the warm start's gravity torques).
    #[error("multibody evaluation failed: {0}")]
    Input(#[from] tompc_multibody::InputError),
    /// A residual needs a frame that the dynamics does not track in its data collector.
    #[error(
        "frame {frame} is not tracked by the dynamics: add it with RobotDynamics::track_frame"
    )]
    UntrackedFrame {
        /// The frame index.
        frame: usize,
    },
    /// A residual needs the gravity terms, which the dynamics does not compute.
    #[error("the dynamics does not compute g(q): enable RobotDynamics::with_gravity_terms")]
    NoGravityTerms,
    /// A parameter is outside its valid range.
    #[error("invalid {name}: {why}")]
    Invalid {
        /// The parameter.
        name: &'static str,
        /// What is wrong with it.
        why: String,
    },
}

/// Maps a multibody input error to the core's model error: a wrong length is the
/// [`tompc_core::DimensionError`] itself (one struct for both crates), a NaN/∞ input a
/// [`ModelError::NonFinite`], anything else (an index out of range, a singular mass matrix) the
/// multibody error itself, typed, in [`ModelError::External`].
pub(crate) fn input_error(e: tompc_multibody::InputError) -> ModelError {
    use tompc_multibody::{InputError, NonFiniteError};
    match e {
        InputError::Dimension(d) => d.into(),
        InputError::NonFinite(NonFiniteError { what, index, value }) => {
            ModelError::NonFinite(format!("{what}[{index}] = {value}"))
        }
        other => ModelError::external(other),
    }
}
