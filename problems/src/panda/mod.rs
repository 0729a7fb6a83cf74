//! ToMPC on the Franka Panda (paper Sections II-IV) and the Panda reaches, built from the
//! generic robot modelling of `tompc-robot`:
//!
//! * [`TompcProblem`] with its config ([`TompcConfig`]): the paper's MPC problem, task-oriented
//!   avoidance ([`null_space_projector`], [`goal_relaxation`], the repulsion cost) and the
//!   ADMM constraint rows;
//! * [`reach_problem`] / [`reach_problem_with`]: the reaching task of the Crocoddyl comparison
//!   with its warm start, and the constrained reach ([`constrained_reach`]) checked against
//!   mim-solvers' CSQP;
//! * the repository's Panda ([`PANDA_URDF`], [`load_panda_model`], [`PANDA_Q0`]).

mod avoidance;
mod constrained_reach;
mod reach;
mod tompc_config;
mod tompc_knots;
mod tompc_problem;
mod tompc_rows;

pub use avoidance::{
    goal_relaxation, linearised_lower_bound, null_space_projector, point_jacobian,
    point_velocity_to_joints, repulsive_velocity, RepulsionQuadratic, RepulsionResidual,
    RepulsionTarget,
};
pub use constrained_reach::{
    constrained_reach, constrained_reach_case, reference_cost, solve_constrained_reach,
    solve_constrained_reach_with, solve_reach_case, solve_reach_case_with, unseen_cases,
    ReachBounds, ReachCase, ReachSolve, UnseenCase,
};
pub use reach::{
    load_panda_model, panda_model_from_str, reach_problem, reach_problem_with, CostScaling,
    ReachProblem, ReachTask, ReachWeights, PANDA_FINGER_JOINTS, PANDA_Q0, PANDA_URDF,
};
pub use tompc_config::{
    AvoidanceConfig, ConstraintForm, InteractionConfig, LimitsConfig, PdGains, RepulsionForm,
    RobotDefaults, SelfCollision, TaskConfig, TompcConfig, Variant, Weights,
};
pub use tompc_problem::{CycleInfo, JointLimitsSet, TompcProblem};
