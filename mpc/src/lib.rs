//! The MPC runtime (paper Algorithm 1 and (34)) over any problem that implements
//! [`MpcProblem`]: [`Mpc`] makes one solve per call from the measured state with a shifted
//! warm start, and [`PlantController`] runs it at the plant rate, following its plans with the
//! problem's [`PlantLaw`]. [`TompcMpc`] is the paper's problem with its ADMM (or the
//! FDDP-barrier) and the PD law (34); [`ProblemMpc`] puts any [`tompc_core::Problem`] with a
//! shooting solver or an ADMM under MPC, its plans followed with the solver's feedback gains.

#![warn(missing_docs)]

mod closed_loop;
mod component;
mod controller;
mod exchange;
mod generic;
mod pd;
mod problem;
pub mod realtime;
mod reference;
mod tompc;

pub use closed_loop::{
    quaternion, run_closed_loop, ClosedLoopError, ClosedLoopSettings, LogRow, ObstacleMotion,
    PlanPath, ReplayTrack, RunLog, RunSummary,
};
pub use component::{
    CallReport, Command, ControllerError, ControllerSettings, ControllerStats, Deadline, Execution,
    Latency, PlantController,
};
pub use controller::{Mpc, MpcError, MpcOutput};
pub use generic::{FeedbackLaw, HoldCommand, ProblemMpc, ProblemSolver, References, Unconstrained};
pub use pd::{pd_torque, PdMode, PlanFollower};
pub use problem::{MpcProblem, PlanView, PlantLaw, StatePredictor};
pub use reference::{FnReference, TaskReference};
pub use tompc::{TompcLaw, TompcMpc, DEFAULT_STATE_LIMITS};
