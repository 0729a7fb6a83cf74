//! Rigid-body dynamics for tompc: URDF models, kinematics, RNEA/CRBA/ABA, analytic
//! derivatives and collision distances, for fixed-base robots (`nq = nv`).
//!
//! Workflow: build a [`Model`] (from URDF with [`Model::from_urdf_file`] or in code with
//! [`ModelBuilder`]), create its [`Data`] once ([`Model::create_data`]), then call the
//! algorithms, which write their results into preallocated `Data` fields and never allocate.
//!
//! Conventions (shared with the rest of tompc, as in Pinocchio):
//! * spatial vectors and Jacobian rows are ordered **(linear, angular)**;
//! * Jacobians are 6×nv; gravity is (0, 0, −9.81) in the world frame;
//! * inputs are `&[f64]` slices (a `DVector` gives one with `as_slice()`); vector/matrix
//!   outputs are `DVector`/`DMatrix` fields of [`Data`] (`tau`, `ddq`, `m`, `minv`, `drnea_dq`,
//!   ...); Jacobians go into a caller-provided 6×nv `DMatrix`;
//! * bad inputs (wrong length, NaN) are typed [`InputError`]s naming the argument; bad models
//!   are typed [`ModelError`]s naming the element.

#![warn(missing_docs)]

pub mod collision;
pub mod data;
pub mod derivatives;
pub mod dynamics;
pub mod error;
pub mod kinematics;
pub mod model;
pub mod spatial;
mod summary;
pub mod urdf;

pub use collision::{
    compute_distances, shape_distance, CollisionPair, CollisionSet, DistanceResult, Obstacle,
    PairTarget,
};
pub use data::Data;
pub use derivatives::{aba_derivatives, rnea_derivatives};
pub use dynamics::{
    aba, compute_minverse, crba, generalized_gravity, kinetic_energy, nonlinear_effects,
    potential_energy, rnea, FrameWrench,
};
pub use error::{InputError, ModelError};
pub use kinematics::{
    compute_frame_jacobian, forward_kinematics, forward_kinematics_velocity, frame_jacobian,
    frame_log_error, frame_placement, frame_velocity, update_frame_placements, ReferenceFrame,
};
pub use model::{
    Frame, FrameKind, Geometry, Joint, JointLimits, JointSpec, JointSpecKind, JointType, Model,
    ModelBuilder, Shape,
};
pub use spatial::{Inertia, Mat6, Se3, Vec6};
pub use urdf::builder_from_urdf_str;
