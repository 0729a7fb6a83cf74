//! The closed-loop plant: the simulated robot that the MPC and the 1 kHz PD controller drive.
//!
//! A [`Plant`] integrates `M(q) q̈ + C(q, q̇) q̇ + g(q) = τ_cmd + τ_noise − τ_friction(q̇) + J_cᵀ F`
//! on its own copy of the robot model, which may differ from the controller's nominal model
//! ([`Mismatch::mass_scale`], see [`perturbed_model`]). The terms:
//! * `τ_noise`: Gaussian, [`Mismatch::torque_noise_std`], seeded and deterministic, drawn once
//!   per step and held over it;
//! * `τ_friction = b q̇ + c tanh(q̇ / 0.01)`: viscous and smoothed Coulomb joint friction;
//! * `F`: the force of an optional compliant planar surface ([`SurfaceConfig`]) on the contact
//!   frame's origin: `f_n = max(0, k δ − d ṗ·n)` while the penetration `δ > 0`, and regularised
//!   Coulomb friction `f_t = −μ f_n v_t / sqrt(|v_t|² + ε²)` (applied with world axes at the
//!   frame origin, no moment).
//!
//! The plant does not clamp torques (the controller does); it rejects non-finite input with a
//! [`SimError`] and never panics. [`Plant::step`] allocates nothing.
//!
//! ```
//! use tompc_sim::{Plant, PlantConfig, PlantIntegrator};
//! let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../problems/assets/panda.urdf");
//! let model = tompc_multibody::Model::from_urdf_file(path).unwrap();
//! let config = PlantConfig { integrator: PlantIntegrator::Rk4, ..Default::default() };
//! let q0 = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785];
//! let mut plant = Plant::new(&model, &config, &q0, &[0.0; 7]).unwrap();
//! let mut data = model.create_data();
//! let g = tompc_multibody::generalized_gravity(&model, &mut data, &q0).unwrap().clone();
//! for _ in 0..100 {
//!     plant.step(g.as_slice()).unwrap(); // gravity compensation holds the arm
//! }
//! assert!((plant.q()[1] - q0[1]).abs() < 1e-9);
//! assert!((plant.time() - 0.1).abs() < 1e-12);
//! ```

#![warn(missing_docs)]

mod config;
mod error;
mod plant;
mod rng;

pub use config::{Mismatch, PlantConfig, PlantIntegrator, SurfaceConfig};
pub use error::SimError;
pub use plant::{perturbed_model, ContactState, Plant, COULOMB_VELOCITY_SCALE};
pub use rng::GaussianRng;
