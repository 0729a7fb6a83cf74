//! Fixed-size spatial algebra (Featherstone's notation, Pinocchio's ordering).
//!
//! Spatial motion vectors (twists) and force vectors (wrenches) are `Vector6<f64>` ordered
//! **(linear, angular)**, like Pinocchio. A placement [`Se3`] maps coordinates of a child frame into
//! its parent frame: `p_parent = R p_child + t`.
//!
//! One module per concept: [`Vec6`] and the cross products (`vector`), placements [`Se3`]
//! (`se3`), exponential and log maps with their Jacobians (`lie`), and inertias (`inertia`).
//! Everything is re-exported here, so `spatial::X` is the one public path.

mod inertia;
mod lie;
mod se3;
mod vector;

pub use inertia::{Inertia, OriginInertia};
pub use lie::{jlog3, jlog6, log3, log6};
pub use se3::{axis_rotation, axis_rotation_sc, Se3};
pub use vector::{
    ang, cross_force, cross_motion, cross_motion_matrix, force_bar_matrix, lin, skew, vec6, Mat6,
    Vec6,
};

#[cfg(test)]
mod tests;
