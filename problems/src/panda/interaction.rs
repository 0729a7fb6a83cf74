//! The interaction model of paper (8): the environment as a spring-damper acting at the contact
//! frame, so the contact force is a function of the state and the MPC can plan it.

use super::error::input_error;
use nalgebra::{DMatrix, Vector3};
use tompc_core::ModelError;
use tompc_multibody::spatial::{ang, lin};
use tompc_multibody::{frame_jacobian, frame_placement, Data, Model, ReferenceFrame};

/// `F(q, q̇) = K ⊙ (p_anchor − p(q)) − D ⊙ v(q, q̇)`: the force (world axes) that the environment
/// applies on the robot at the origin of `frame`, where `p` and `v` are the frame origin's world
/// position and linear velocity. Stiffness and damping are diagonal in world axes (paper (8):
/// `K_env`, `D_env`); zero entries leave a direction free (a planar surface along z:
/// `K = (0, 0, k)`). The damper opposes the contact velocity so the model is dissipative.
///
/// The contact is a point: moments are not modelled (a pointed tool cannot transmit them).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct InteractionModel {
    /// Contact frame index in the model.
    pub frame: usize,
    /// Rest position of the environment spring (world) [m]: e.g. a point of the surface.
    pub anchor: [f64; 3],
    /// Diagonal stiffness `K_env` [N/m].
    pub stiffness: [f64; 3],
    /// Diagonal damping `D_env` [N·s/m].
    pub damping: [f64; 3],
}

impl InteractionModel {
    /// Checks the frame index and that gains are finite and non-negative.
    pub fn validate(&self, model: &Model) -> Result<(), super::PandaError> {
        if self.frame >= model.frames.len() {
            return Err(super::PandaError::Invalid {
                name: "interaction frame",
                why: format!("index {} out of range", self.frame),
            });
        }
        let gains = self.stiffness.iter().chain(&self.damping);
        if gains.clone().any(|g| !(g.is_finite() && *g >= 0.0)) {
            return Err(super::PandaError::Invalid {
                name: "interaction gains",
                why: "stiffness and damping must be finite and ≥ 0".into(),
            });
        }
        if self.anchor.iter().any(|a| !a.is_finite()) {
            return Err(super::PandaError::Invalid {
                name: "interaction anchor",
                why: "must be finite".into(),
            });
        }
        Ok(())
    }
}

/// The interaction force and its derivatives at one knot (the data collector's copy, read by
/// [`ForceResidual`](super::ForceResidual)).
#[derive(Debug, Clone)]
pub struct InteractionTerms {
    /// `F(q, q̇)` (world axes) [N].
    pub force: Vector3<f64>,
    /// Linear Jacobian of the frame origin in world axes, 3 × nv (`J_c`).
    pub jacobian: DMatrix<f64>,
    /// `∂F/∂x = [∂F/∂q, ∂F/∂q̇]`, 3 × 2nv.
    pub df_dx: DMatrix<f64>,
    /// `∂v/∂q` scratch, 3 × nv.
    dv_dq: DMatrix<f64>,
    /// 6 × nv scratch for the frame Jacobian.
    jac6: DMatrix<f64>,
    /// `M⁻¹ J_cᵀ` scratch, nv × 3.
    minv_jt: DMatrix<f64>,
}

impl InteractionTerms {
    /// Zeroed terms for `nv` joints.
    pub fn new(nv: usize) -> Self {
        Self {
            force: Vector3::zeros(),
            jacobian: DMatrix::zeros(3, nv),
            df_dx: DMatrix::zeros(3, 2 * nv),
            dv_dq: DMatrix::zeros(3, nv),
            jac6: DMatrix::zeros(6, nv),
            minv_jt: DMatrix::zeros(nv, 3),
        }
    }
}

/// Motion cross product `(v1, w1) × (v2, w2) = (w1 × v2 + v1 × w2, w1 × w2)`.
fn motion_cross(
    a: &(Vector3<f64>, Vector3<f64>),
    b: &(Vector3<f64>, Vector3<f64>),
) -> (Vector3<f64>, Vector3<f64>) {
    (a.1.cross(&b.0) + a.0.cross(&b.1), a.1.cross(&b.1))
}

/// Evaluates the force at the kinematics in `mb` (after `forward_kinematics`, with joint
/// velocities `v`); with `diff`, also `J_c` and `∂F/∂x`.
///
/// The velocity derivative uses the world motion subspaces `S_j`: the frame point moves with
/// `∂p/∂q_k = J_k`, and `∂S_j/∂q_k = S_k × S_j` when joint k is a strict ancestor of j, so
/// `∂v/∂q_k = Σ_j q̇_j [∂S_j,lin + ∂S_j,ang × p + S_j,ang × J_k]`.
pub(crate) fn evaluate(
    model: &Model,
    mb: &Data,
    im: &InteractionModel,
    v: &[f64],
    terms: &mut InteractionTerms,
    diff: bool,
) -> Result<(), ModelError> {
    let omf = frame_placement(model, mb, im.frame).map_err(input_error)?;
    let p = omf.t;
    frame_jacobian(
        model,
        mb,
        im.frame,
        ReferenceFrame::LocalWorldAligned,
        &mut terms.jac6,
    )
    .map_err(input_error)?;
    let nv = model.nv();
    let mut vel = Vector3::zeros();
    for j in 0..nv {
        let col = Vector3::new(terms.jac6[(0, j)], terms.jac6[(1, j)], terms.jac6[(2, j)]);
        vel += col * v[j];
        for i in 0..3 {
            terms.jacobian[(i, j)] = col[i];
        }
    }
    for i in 0..3 {
        terms.force[i] = im.stiffness[i] * (im.anchor[i] - p[i]) - im.damping[i] * vel[i];
    }
    if !diff {
        return Ok(());
    }
    // ∂v/∂q (only joints supporting the frame have nonzero Jacobian columns).
    let support = |j: usize| j_supports(model, im, j);
    terms.dv_dq.fill(0.0);
    for k in 0..nv {
        if !support(k) {
            continue;
        }
        let sk = (lin(&mb.s[k]), ang(&mb.s[k]));
        let jk = Vector3::new(terms.jac6[(0, k)], terms.jac6[(1, k)], terms.jac6[(2, k)]);
        let mut d = Vector3::zeros();
        for j in 0..nv {
            if v[j] == 0.0 || !support(j) {
                continue;
            }
            let sj = (lin(&mb.s[j]), ang(&mb.s[j]));
            let mut term = sj.1.cross(&jk);
            if k != j && model.is_ancestor(k, j) {
                let ds = motion_cross(&sk, &sj);
                term += ds.0 + ds.1.cross(&p);
            }
            d += term * v[j];
        }
        for i in 0..3 {
            terms.dv_dq[(i, k)] = d[i];
        }
    }
    for j in 0..nv {
        for i in 0..3 {
            terms.df_dx[(i, j)] =
                -im.stiffness[i] * terms.jacobian[(i, j)] - im.damping[i] * terms.dv_dq[(i, j)];
            terms.df_dx[(i, nv + j)] = -im.damping[i] * terms.jacobian[(i, j)];
        }
    }
    Ok(())
}

/// True if joint `j` is on the path from the root to the frame's parent joint.
fn j_supports(model: &Model, im: &InteractionModel, j: usize) -> bool {
    match model.frames[im.frame].parent {
        Some(parent) => model.is_ancestor(j, parent),
        None => false,
    }
}

/// Adds the state dependence of the force to the ABA derivatives in `mb` (which hold the
/// force constant): `∂q̈/∂x += M⁻¹ J_cᵀ ∂F/∂x`.
pub(crate) fn add_force_derivatives(mb: &mut Data, terms: &mut InteractionTerms) {
    let nv = mb.minv.nrows();
    // W = M⁻¹ J_cᵀ (nv × 3)
    for i in 0..nv {
        for c in 0..3 {
            let mut s = 0.0;
            for k in 0..nv {
                s += mb.minv[(i, k)] * terms.jacobian[(c, k)];
            }
            terms.minv_jt[(i, c)] = s;
        }
    }
    for j in 0..nv {
        for i in 0..nv {
            let (mut dq, mut dv) = (0.0, 0.0);
            for c in 0..3 {
                dq += terms.minv_jt[(i, c)] * terms.df_dx[(c, j)];
                dv += terms.minv_jt[(i, c)] * terms.df_dx[(c, nv + j)];
            }
            mb.ddq_dq[(i, j)] += dq;
            mb.ddq_dv[(i, j)] += dv;
        }
    }
}
