//! The knot's workspace: what the costs read after the dynamics ran.

use super::RobotDynamics;
use crate::interaction::InteractionTerms;
use nalgebra::{DMatrix, DVector};
use tompc_multibody::{CollisionSet, Se3};

/// Placement and local Jacobian of one tracked frame, computed once per knot by the dynamics.
#[derive(Debug, Clone)]
pub struct FrameKinematics {
    /// The frame index in the model.
    pub frame: usize,
    /// World placement `oMf(q)` (after `calc`, `calc_diff` or `calc_terminal`).
    pub placement: Se3,
    /// 6×nv Jacobian in the frame's own axes (`ReferenceFrame::Local`), after `calc_diff` or
    /// `calc_terminal`.
    pub jacobian_local: DMatrix<f64>,
}

/// Generalised gravity and its derivative, when [`RobotDynamics::with_gravity_terms`] is on.
#[derive(Debug, Clone)]
pub struct GravityTerms {
    /// `g(q)` (after `calc` or `calc_terminal`).
    pub g: DVector<f64>,
    /// `∂g/∂q`, nv × nv (after `calc_diff` or `calc_terminal`).
    pub dg_dq: DMatrix<f64>,
}

/// Workspace of one knot: what the costs read (the data collector). The multibody recursions
/// run in a workspace that the dynamics lends for the call ([`RobotDynamics`]'s pool).
#[derive(Debug, Clone)]
pub struct RobotData {
    /// q̈ = ABA(q, q̇, τ) (after `calc` or `calc_diff`).
    pub ddq: DVector<f64>,
    /// Kinematics of the tracked frames, in the order of [`RobotDynamics::tracked_frames`].
    pub frames: Vec<FrameKinematics>,
    /// Gravity terms, if enabled.
    pub gravity: Option<GravityTerms>,
    /// Interaction force of paper (8) and its derivatives, if an interaction model is set.
    pub interaction: Option<InteractionTerms>,
    /// Obstacle distances and their Jacobian at this knot's q, if the dynamics evaluates them
    /// (the FDDP-barrier baseline; ADMM linearises at the measured state instead).
    pub distances: Option<CollisionSet>,
    pub(super) zeros: Vec<f64>,
    /// `u − D q̇` when the dynamics has joint damping.
    pub(super) drive: Vec<f64>,
    /// The state of the last successful `calc` (NaN: none), for `calc_diff` to reuse what
    /// depends on the state only.
    pub(super) evaluated_at: Vec<f64>,
}

impl RobotData {
    /// A workspace sized for `dynamics` (its tracked frames, gravity terms, interaction and
    /// distance scene).
    pub(super) fn new(dynamics: &RobotDynamics) -> Self {
        let n = dynamics.model.nv();
        RobotData {
            ddq: DVector::zeros(n),
            frames: dynamics
                .frames
                .iter()
                .map(|&frame| FrameKinematics {
                    frame,
                    placement: Se3::identity(),
                    jacobian_local: DMatrix::zeros(6, n),
                })
                .collect(),
            gravity: dynamics.gravity_terms.then(|| GravityTerms {
                g: DVector::zeros(n),
                dg_dq: DMatrix::zeros(n, n),
            }),
            interaction: dynamics
                .interaction
                .as_ref()
                .map(|_| InteractionTerms::new(n)),
            distances: dynamics
                .collision
                .as_ref()
                .and_then(|scene| scene.read().ok().map(|s| s.clone())),
            zeros: vec![0.0; n],
            drive: vec![0.0; n],
            evaluated_at: vec![f64::NAN; 2 * n],
        }
    }
}
