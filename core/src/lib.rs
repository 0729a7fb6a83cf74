//! The vocabulary of tompc: dynamics, costs, stages, problems, trajectories, solver traits and errors.

pub mod qp;
