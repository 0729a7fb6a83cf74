//! The interaction model of paper (8): the environment as a spring-damper acting at the contact
//! frame, so the contact force is a function of the state and the MPC can plan it.

use crate::error::input_error;
use nalgebra::{DMatrix, Vector3};
use tompc_core::ModelError;
use tompc_multibody::spatial::{ang, cross_motion, lin};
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
    /// Rest position of the environment spring (world, m): e.g. a point of the surface.
    pub anchor: [f64; 3],
    /// Diagonal stiffness `K_env` (N/m).
    pub stiffness: [f64; 3],
    /// Diagonal damping `D_env` (N·s/m).
    pub damping: [f64; 3],
    /// `None`: paper (8) as written, which also pulls when the tool leaves the surface.
    /// `Some`: the environment only pushes (see [`Unilateral`]).
    #[serde(default)]
    pub unilateral: Option<Unilateral>,
}

/// A surface that can push but not pull: the force's component along `normal` (world, out of
/// the surface into free space) passes through a softplus of width `smoothing`,
/// `F_n ↦ s ln(1 + exp(F_n / s))`, which is ≈ F_n when pressing, ≈ 0 when the model would
/// pull, and smooth in between (so DDP keeps exact derivatives). The other components are kept.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Unilateral {
    /// Surface normal (world), pointing into free space; normalised on use.
    pub normal: [f64; 3],
    /// Width `s` of the softplus (N); the force at the rest point is `s ln 2`.
    pub smoothing: f64,
}

impl Unilateral {
    /// Checks that the normal is finite and nonzero and the width finite and positive.
    pub fn validate(&self) -> Result<(), String> {
        let n2: f64 = self.normal.iter().map(|v| v * v).sum();
        if !(n2.is_finite() && n2 > 1e-24) {
            return Err("unilateral.normal must be finite and nonzero".into());
        }
        if !(self.smoothing.is_finite() && self.smoothing > 0.0) {
            return Err("unilateral.smoothing must be finite and > 0".into());
        }
        Ok(())
    }

    /// The unit normal.
    fn unit_normal(&self) -> Vector3<f64> {
        Vector3::from(self.normal).normalize()
    }
}

/// `s ln(1 + exp(x / s))` and its derivative (the logistic function), without overflow.
fn softplus(x: f64, s: f64) -> (f64, f64) {
    let z = x / s;
    let value = s * (z.max(0.0) + (-z.abs()).exp().ln_1p());
    let slope = if z >= 0.0 {
        1.0 / (1.0 + (-z).exp())
    } else {
        let e = z.exp();
        e / (1.0 + e)
    };
    (value, slope)
}

impl InteractionModel {
    /// Checks the frame index and that gains are finite and non-negative.
    pub fn validate(&self, model: &Model) -> Result<(), crate::RobotError> {
        if self.frame >= model.frames().len() {
            return Err(crate::RobotError::Invalid {
                name: "interaction frame",
                why: format!("index {} out of range", self.frame),
            });
        }
        let gains = self.stiffness.iter().chain(&self.damping);
        if gains.clone().any(|g| !(g.is_finite() && *g >= 0.0)) {
            return Err(crate::RobotError::Invalid {
                name: "interaction gains",
                why: "stiffness and damping must be finite and ≥ 0".into(),
            });
        }
        if self.anchor.iter().any(|a| !a.is_finite()) {
            return Err(crate::RobotError::Invalid {
                name: "interaction anchor",
                why: "must be finite".into(),
            });
        }
        if let Some(u) = &self.unilateral {
            u.validate().map_err(|why| crate::RobotError::Invalid {
                name: "interaction",
                why,
            })?;
        }
        Ok(())
    }
}

/// The interaction force and its derivatives at one knot (the data collector's copy, read by
/// [`ForceResidual`](crate::ForceResidual)).
#[derive(Debug, Clone)]
pub struct InteractionTerms {
    /// `F(q, q̇)` (world axes, N).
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
    // the unilateral surface: F += (softplus(n·F) − n·F) n, and the same chain rule below
    let unilateral = im.unilateral.map(|u| {
        let n = u.unit_normal();
        let f_n = n.dot(&terms.force);
        let (pushed, slope) = softplus(f_n, u.smoothing);
        terms.force += (pushed - f_n) * n;
        (n, slope)
    });
    if diff {
        velocity_derivative(model, mb, im, v, &p, terms);
        force_derivative(im, unilateral, nv, terms);
    }
    Ok(())
}

/// `∂v/∂q` of the frame point's world velocity into `terms.dv_dq` (only joints supporting the
/// frame have nonzero Jacobian columns).
fn velocity_derivative(
    model: &Model,
    mb: &Data,
    im: &InteractionModel,
    v: &[f64],
    p: &Vector3<f64>,
    terms: &mut InteractionTerms,
) {
    let nv = model.nv();
    let support = |j: usize| j_supports(model, im, j);
    terms.dv_dq.fill(0.0);
    for k in 0..nv {
        if !support(k) {
            continue;
        }
        let jk = Vector3::new(terms.jac6[(0, k)], terms.jac6[(1, k)], terms.jac6[(2, k)]);
        let mut d = Vector3::zeros();
        for j in 0..nv {
            if v[j] == 0.0 || !support(j) {
                continue;
            }
            let mut term = ang(&mb.s[j]).cross(&jk);
            if k != j && model.is_ancestor(k, j) {
                // ∂S_j/∂q_k = S_k × S_j (motion cross product)
                let ds = cross_motion(&mb.s[k], &mb.s[j]);
                term += lin(&ds) + ang(&ds).cross(p);
            }
            d += term * v[j];
        }
        for i in 0..3 {
            terms.dv_dq[(i, k)] = d[i];
        }
    }
}

/// `∂F/∂x` from `J_c` and `∂v/∂q` (the spring-damper), then through the unilateral
/// surface's softplus when there is one (`(normal, slope)`).
fn force_derivative(
    im: &InteractionModel,
    unilateral: Option<(Vector3<f64>, f64)>,
    nv: usize,
    terms: &mut InteractionTerms,
) {
    for j in 0..nv {
        for i in 0..3 {
            terms.df_dx[(i, j)] =
                -im.stiffness[i] * terms.jacobian[(i, j)] - im.damping[i] * terms.dv_dq[(i, j)];
            terms.df_dx[(i, nv + j)] = -im.damping[i] * terms.jacobian[(i, j)];
        }
    }
    if let Some((n, slope)) = unilateral {
        for c in 0..2 * nv {
            let g =
                n.x * terms.df_dx[(0, c)] + n.y * terms.df_dx[(1, c)] + n.z * terms.df_dx[(2, c)];
            for i in 0..3 {
                terms.df_dx[(i, c)] += (slope - 1.0) * n[i] * g;
            }
        }
    }
}

/// True if joint `j` is on the path from the root to the frame's parent joint.
fn j_supports(model: &Model, im: &InteractionModel, j: usize) -> bool {
    match model.frames()[im.frame].parent {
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

#[cfg(test)]
mod tests {
    use super::softplus;

    #[test]
    fn softplus_limits_and_slope() {
        let s = 0.5;
        let (v, d) = softplus(0.0, s);
        assert!((v - s * 2f64.ln()).abs() < 1e-15 && (d - 0.5).abs() < 1e-15);
        let (v, d) = softplus(20.0, s);
        assert!((v - 20.0).abs() < 1e-12 && (d - 1.0).abs() < 1e-12);
        let (v, d) = softplus(-20.0, s);
        assert!(v > 0.0 && v < 1e-12 && d < 1e-12);
        for x in [-3.0, -0.4, 0.1, 2.0] {
            let h = 1e-6;
            let fd = (softplus(x + h, s).0 - softplus(x - h, s).0) / (2.0 * h);
            assert!((fd - softplus(x, s).1).abs() < 1e-8, "slope at {x}");
        }
        assert!(softplus(1e6, s).0.is_finite() && softplus(-1e6, s).0 == 0.0);
    }
}
