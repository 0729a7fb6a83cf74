//! Ready optimal-control problems for tompc, built on the public traits of `tompc-core`:
//! linear dynamics and LQR (with an independent Riccati reference), the double integrator, the
//! pendulum and the cart-pole swing-up. The Panda ToMPC problem joins them later.

#![allow(clippy::needless_range_loop)]

pub mod cartpole;
pub mod config;
pub mod constrained;
pub mod linear;
pub mod lqr;
pub mod mpc;
pub mod panda;
pub mod pendulum;
pub mod sim;
pub mod swing_up;

pub use cartpole::CartPole;
pub use config::{readable, ConfigError, SolverConfig};
pub use linear::{double_integrator, LinearDynamics};
pub use lqr::Lqr;
pub use pendulum::Pendulum;
pub use swing_up::{cartpole_swing_up, pendulum_swing_up, BuildError};
