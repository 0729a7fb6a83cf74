//! Small optimal-control problems on the public traits of `tompc-core`, for the solver crates'
//! tests and benches and for tutorials: linear dynamics and LQR (with an independent Riccati
//! reference), the double integrator, the pendulum and the cart-pole swing-up, and constrained
//! versions of the swing-ups for ADMM. They depend on `core` only, so testing a solver builds
//! no robot model.

#![warn(missing_docs)]
#![allow(clippy::needless_range_loop)]

pub mod cartpole;
pub mod constrained;
pub mod linear;
pub mod lqr;
pub mod pendulum;
pub mod swing_up;

pub use cartpole::CartPole;
pub use linear::{double_integrator, LinearDynamics};
pub use lqr::Lqr;
pub use pendulum::Pendulum;
pub use swing_up::{cartpole_swing_up, pendulum_swing_up, BuildError};
