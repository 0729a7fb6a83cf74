//! [`Data`]: the workspace of the algorithms, created once per model (and per thread/knot).
//!
//! All per-joint quantities are expressed in the **world frame**, as spatial vectors taken at the
//! world origin (Pinocchio's WORLD convention). Outputs are nalgebra `DVector`/`DMatrix` fields
//! allocated here once; the algorithms overwrite them and allocate nothing.

use crate::model::Model;
use crate::spatial::{Mat6, OriginInertia, Se3, Vec6};
use nalgebra::{DMatrix, DVector};

/// Workspace and outputs of the algorithms for one [`Model`].
#[derive(Clone, Debug)]
pub struct Data {
    /// World placement of each joint frame (updated by every algorithm that takes `q`).
    pub omi: Vec<Se3>,
    /// World placement of each frame (updated by [`update_frame_placements`](crate::update_frame_placements)).
    pub omf: Vec<Se3>,
    /// World-frame motion subspace (joint axis as a twist at the world origin) of each joint.
    pub s: Vec<Vec6>,
    /// World-frame spatial velocity of each joint's body (at the world origin).
    pub v: Vec<Vec6>,
    /// World-frame spatial acceleration of each body, **including** the gravity offset
    /// `a_base = −g` used by RNEA/ABA (so it is the "acceleration + gravity" of Featherstone).
    pub a: Vec<Vec6>,
    /// World-frame net spatial force transmitted by each joint (RNEA backward pass).
    pub f: Vec<Vec6>,
    /// Joint torques from [`rnea`](crate::rnea) / [`rnea_derivatives`](crate::rnea_derivatives).
    pub tau: DVector<f64>,
    /// Nonlinear effects `C(q, q̇) q̇ + g(q)` from [`nonlinear_effects`](crate::nonlinear_effects).
    pub nle: DVector<f64>,
    /// Generalised gravity `g(q)` from [`generalized_gravity`](crate::generalized_gravity).
    pub g: DVector<f64>,
    /// Joint accelerations from [`aba`](crate::aba) / [`aba_derivatives`](crate::aba_derivatives).
    pub ddq: DVector<f64>,
    /// Joint-space mass matrix (both triangles) from [`crba`](crate::crba).
    pub m: DMatrix<f64>,
    /// Inverse mass matrix from [`compute_minverse`](crate::compute_minverse); also ∂q̈/∂τ after
    /// [`aba_derivatives`](crate::aba_derivatives).
    pub minv: DMatrix<f64>,
    /// ∂τ/∂q from [`rnea_derivatives`](crate::rnea_derivatives).
    pub drnea_dq: DMatrix<f64>,
    /// ∂τ/∂q̇ from [`rnea_derivatives`](crate::rnea_derivatives).
    pub drnea_dv: DMatrix<f64>,
    /// ∂q̈/∂q from [`aba_derivatives`](crate::aba_derivatives).
    pub ddq_dq: DMatrix<f64>,
    /// ∂q̈/∂q̇ from [`aba_derivatives`](crate::aba_derivatives).
    pub ddq_dv: DMatrix<f64>,
    // ---- scratch ----
    pub(crate) fext: Vec<Vec6>,
    pub(crate) ia: Vec<Mat6>,
    pub(crate) oc: Vec<OriginInertia>,
    pub(crate) yvc: Vec<Mat6>,
    pub(crate) hc: Vec<Vec6>,
    pub(crate) psid: Vec<Vec6>,
    pub(crate) psidd: Vec<Vec6>,
    pub(crate) alpha: Vec<Vec6>,
    pub(crate) beta: Vec<Vec6>,
    pub(crate) pa: Vec<Vec6>,
    pub(crate) c: Vec<Vec6>,
    pub(crate) uvec: Vec<Vec6>,
    pub(crate) dinv: Vec<f64>,
    pub(crate) uu: Vec<f64>,
    pub(crate) fmat: Vec<Vec6>,
    pub(crate) chol: DMatrix<f64>,
    /// `(sin qᵢ, cos qᵢ)` of the last position pass (`(0, 1)` for a prismatic joint).
    pub(crate) sc: Vec<(f64, f64)>,
    /// Whether the last `load_fext` put a wrench on a moving body (else `fext` is stale).
    pub(crate) has_fext: bool,
}

impl Data {
    /// Allocates the workspace for `model` (the only allocation).
    pub fn new(model: &Model) -> Data {
        let n = model.nv();
        let z6 = vec![Vec6::zeros(); n];
        Data {
            omi: vec![Se3::identity(); n],
            omf: model.frames.iter().map(|f| f.placement).collect(),
            s: z6.clone(),
            v: z6.clone(),
            a: z6.clone(),
            f: z6.clone(),
            tau: DVector::zeros(n),
            nle: DVector::zeros(n),
            g: DVector::zeros(n),
            ddq: DVector::zeros(n),
            m: DMatrix::zeros(n, n),
            minv: DMatrix::zeros(n, n),
            drnea_dq: DMatrix::zeros(n, n),
            drnea_dv: DMatrix::zeros(n, n),
            ddq_dq: DMatrix::zeros(n, n),
            ddq_dv: DMatrix::zeros(n, n),
            fext: z6.clone(),
            ia: vec![Mat6::zeros(); n],
            oc: vec![OriginInertia::zero(); n],
            yvc: vec![Mat6::zeros(); n],
            hc: z6.clone(),
            psid: z6.clone(),
            psidd: z6.clone(),
            alpha: z6.clone(),
            beta: z6.clone(),
            pa: z6.clone(),
            c: z6.clone(),
            uvec: z6,
            dinv: vec![0.0; n],
            uu: vec![0.0; n],
            fmat: vec![Vec6::zeros(); n * n],
            chol: DMatrix::zeros(n, n),
            sc: vec![(0.0, 1.0); n],
            has_fext: false,
        }
    }
}

impl Model {
    /// Creates the [`Data`] workspace of this model.
    pub fn create_data(&self) -> Data {
        Data::new(self)
    }
}
