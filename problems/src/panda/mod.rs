//! The Franka Panda (and any fixed-base `tompc-multibody` model): discrete dynamics over the
//! multibody forward dynamics with analytic derivatives, task residuals that read the
//! kinematics the dynamics computed (the knot's data collector), and the reaching problem of
//! issue 5 (the Crocoddyl comparison).
//!
//! * [`PandaDynamics`]: x = (q, q̇) ∈ R^{2 nv}, u = τ, q̈ = ABA(q, q̇, τ), explicit Euler (paper
//!   (10)) or semi-implicit Euler (Crocoddyl's `IntegratedActionModelEuler`), with
//!   `f_x, f_u` assembled block-wise from the ABA derivatives;
//! * [`FramePlacementResidual`], [`JointVelocityResidual`],
//!   [`GravityCompensatedControlResidual`] (and core's `ControlResidual`);
//! * [`StackedResidual`]: several residuals as one cost term;
//! * [`reach_problem`] / [`reach_problem_with`]: the issue-5 reaching task with its warm start.

mod avoidance;
mod constrained_reach;
mod distance;
mod dynamics;
mod error;
mod force;
mod interaction;
mod joint_residuals;
mod limits;
mod placement;
mod reach;
mod stacked;
mod tompc_config;
mod tompc_problem;

pub use avoidance::{
    goal_relaxation, linearised_lower_bound, null_space_projector, point_jacobian,
    point_velocity_to_joints, repulsive_velocity, RepulsionQuadratic, RepulsionResidual,
};
pub use constrained_reach::{
    constrained_reach, reference_cost, solve_constrained_reach, ReachBounds, ReachSolve,
};
pub use distance::DistanceResidual;
pub use dynamics::{FrameKinematics, GravityTerms, Integrator, PandaData, PandaDynamics};
pub use error::PandaError;
pub use force::ForceResidual;
pub use interaction::{InteractionModel, InteractionTerms, Unilateral};
pub use joint_residuals::{GravityCompensatedControlResidual, JointVelocityResidual};
pub use limits::{
    frame_half_space, joint_limit_bounds, FrameHalfSpace, FrameHalfSpaceRows, LimitKinds,
};
pub use placement::FramePlacementResidual;
pub use reach::{
    load_panda_model, panda_model_from_str, reach_problem, reach_problem_with, CostScaling,
    ReachProblem, ReachTask, ReachWeights, PANDA_FINGER_JOINTS, PANDA_Q0, PANDA_URDF,
};
pub use stacked::StackedResidual;
pub use tompc_config::{
    AvoidanceConfig, InteractionConfig, LimitsConfig, PdGains, RepulsionForm, TaskConfig,
    TompcConfig, Variant, Weights,
};
pub use tompc_problem::{CycleInfo, JointLimitsSet, TompcProblem};
