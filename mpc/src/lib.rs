//! The MPC runtime of ToMPC (paper Algorithm 1 and (34)): [`MpcController`] runs one ADMM (or
//! FDDP-barrier) solve per cycle from the measured state with a shifted warm start, and
//! [`PlanFollower`] turns its plan into the 1 kHz PD command.

#![warn(missing_docs)]

mod closed_loop;
mod component;
mod controller;
mod exchange;
mod pd;
pub mod realtime;
mod reference;

pub use closed_loop::{
    quaternion, run_closed_loop, ClosedLoopError, ClosedLoopSettings, LogRow, ObstacleMotion,
    RunLog, RunSummary,
};
pub use component::{
    CallReport, CallStatus, Command, Controller, ControllerError, ControllerSettings,
    ControllerStats, Deadline, Execution, Latency,
};
pub use controller::{MpcController, MpcError, MpcOutput};
pub use pd::{pd_torque, PdMode, PlanFollower};
pub use reference::{FnReference, TaskReference};
