//! Robot modelling for tompc over `tompc-multibody`, for any fixed-base model (the Panda is
//! the flagship's, not a special case here):
//!
//! * [`RobotDynamics`]: x = (q, q̇) ∈ R^{2 nv}, u = τ, q̈ = ABA(q, q̇, τ) plus the interaction
//!   model's contact force (paper (8)), explicit Euler (paper (10)) or semi-implicit Euler
//!   (Crocoddyl's `IntegratedActionModelEuler`), with `f_x, f_u` from the ABA derivatives; its
//!   knot data ([`RobotData`]) holds the kinematics that the residuals read;
//! * task residuals: [`FramePlacementResidual`], [`JointVelocityResidual`],
//!   [`GravityCompensatedControlResidual`], [`ForceResidual`], [`DistanceResidual`] (and core's
//!   `ControlResidual`), [`StackedResidual`] for several residuals as one cost term;
//! * constraint builders for ADMM: joint, velocity and torque boxes from the URDF limits
//!   ([`joint_limit_bounds`]), half-spaces on a frame ([`frame_half_space`]).

#![warn(missing_docs)]
// Index loops read better than iterator chains in the small dense kernels.
#![allow(clippy::needless_range_loop)]

mod distance;
mod dynamics;
mod error;
mod force;
mod interaction;
mod joint_residuals;
mod knot_residual;
mod limits;
mod placement;
mod stacked;

pub use distance::DistanceResidual;
pub use dynamics::{FrameKinematics, GravityTerms, Integrator, RobotData, RobotDynamics};
pub use error::RobotError;
pub use force::ForceResidual;
pub use interaction::{InteractionModel, InteractionTerms, Unilateral};
pub use joint_residuals::{GravityCompensatedControlResidual, JointVelocityResidual};
pub use limits::{
    frame_half_space, joint_limit_bounds, FrameHalfSpace, FrameHalfSpaceRows, LimitKinds,
};
pub use placement::FramePlacementResidual;
pub use stacked::StackedResidual;
