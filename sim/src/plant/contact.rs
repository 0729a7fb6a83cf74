//! The surface contact: a compliant plane pushing on one frame's origin, with regularised
//! Coulomb friction.

use crate::config::SurfaceConfig;
use crate::error::SimError;
use nalgebra::{DMatrix, Vector3};
use tompc_multibody::{
    compute_minverse, frame_jacobian, frame_placement, frame_velocity, Data, FrameWrench, Model,
    ReferenceFrame, Vec6,
};

/// The contact between the surface and the robot at one state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactState {
    /// Force the surface applies on the robot, world axes (N; normal plus friction).
    pub force_world: [f64; 3],
    /// Normal component of that force (N), ≥ 0 (the surface never pulls).
    pub normal_force: f64,
    /// Penetration depth `δ = (point − p)·n` (m), > 0 while in contact.
    pub penetration: f64,
    /// World position of the contact frame's origin `p`, where the force is applied (m).
    pub point: [f64; 3],
    /// Velocity scale ε (m/s) of the friction regularisation actually used: the configured
    /// one, raised where the explicit integrators need it to stay stable (see
    /// [`SurfaceConfig::friction_velocity_scale`]).
    pub friction_velocity_scale: f64,
}

/// The surface with its normal normalised and its frame resolved.
#[derive(Clone, Debug)]
pub(super) struct Surface {
    point: Vector3<f64>,
    normal: Vector3<f64>,
    stiffness: f64,
    damping: f64,
    friction: f64,
    eps: f64,
    frame: usize,
}

impl Surface {
    pub(super) fn new(model: &Model, s: &SurfaceConfig) -> Result<Self, SimError> {
        let frame = model
            .frame_id(&s.frame)
            .ok_or_else(|| SimError::UnknownFrame {
                name: s.frame.clone(),
            })?;
        let n = Vector3::from(s.normal);
        let norm = n.norm();
        if !(norm.is_finite() && norm > 1e-12) {
            return Err(SimError::InvalidConfig {
                name: "surface.normal".into(),
                why: format!(
                    "[{}, {}, {}] must be finite and non-zero",
                    s.normal[0], s.normal[1], s.normal[2]
                ),
            });
        }
        Ok(Self {
            point: Vector3::from(s.point),
            normal: n / norm,
            stiffness: s.stiffness,
            damping: s.damping,
            friction: s.friction,
            eps: s.friction_velocity_scale,
            frame,
        })
    }

    /// Contact at `(q, v)`, whose velocity kinematics must be the last pass in `data`, with
    /// the wrench to hand to ABA; `None` while the frame is on the free side of the plane.
    /// `jac` is a 6×nv scratch; `dt` sets the stability bound of the friction regularisation.
    pub(super) fn evaluate(
        &self,
        model: &Model,
        data: &mut Data,
        q: &[f64],
        jac: &mut DMatrix<f64>,
        dt: f64,
    ) -> Result<Option<(ContactState, FrameWrench)>, SimError> {
        let p = frame_placement(model, data, self.frame)?.t;
        let n = self.normal;
        let penetration = (self.point - p).dot(&n);
        if penetration <= 0.0 {
            return Ok(None);
        }
        let twist = frame_velocity(model, data, self.frame, ReferenceFrame::LocalWorldAligned)?;
        let vel = Vector3::new(twist[0], twist[1], twist[2]);
        let vn = vel.dot(&n);
        let normal_force = (self.stiffness * penetration - self.damping * vn).max(0.0);
        let vt = vel - n * vn;
        let mut eps = self.eps;
        let mu_fn = self.friction * normal_force;
        if mu_fn > 0.0 {
            // Near sticking the regularised friction is a damper of rate μ f_n / ε on the
            // contact point; an explicit step is stable only if rate·dt·λ < 2, λ the largest
            // inverse effective mass in the tangent plane. Bound λ by the trace of the
            // tangential block of J M⁻¹ Jᵀ and raise ε so that rate·dt·λ ≤ 1.
            let lambda = tangential_inverse_mass(model, data, q, self.frame, &n, jac)?;
            eps = eps.max(mu_fn * dt * lambda);
        }
        let ft = vt * (-mu_fn / (vt.norm_squared() + eps * eps).sqrt());
        let f = n * normal_force + ft;
        let state = ContactState {
            force_world: [f.x, f.y, f.z],
            normal_force,
            penetration,
            point: [p.x, p.y, p.z],
            friction_velocity_scale: eps,
        };
        let wrench = FrameWrench {
            frame: self.frame,
            wrench: Vec6::new(f.x, f.y, f.z, 0.0, 0.0, 0.0),
            reference: ReferenceFrame::LocalWorldAligned,
        };
        Ok(Some((state, wrench)))
    }
}

/// Trace of the tangent-plane block of `W = J M⁻¹ Jᵀ` (J the linear world-axes Jacobian of
/// `frame`), an upper bound of the largest inverse effective mass of the contact point in
/// the plane normal to `n`. Redoes the position pass of `data` at `q` (velocities untouched).
fn tangential_inverse_mass(
    model: &Model,
    data: &mut Data,
    q: &[f64],
    frame: usize,
    n: &Vector3<f64>,
    jac: &mut DMatrix<f64>,
) -> Result<f64, SimError> {
    compute_minverse(model, data, q)?;
    frame_jacobian(model, data, frame, ReferenceFrame::LocalWorldAligned, jac)?;
    let nv = model.nv();
    let mut w = nalgebra::Matrix3::<f64>::zeros();
    for a in 0..3 {
        for b in a..3 {
            let mut sum = 0.0;
            for i in 0..nv {
                let mut row = 0.0;
                for j in 0..nv {
                    row += data.minv[(i, j)] * jac[(b, j)];
                }
                sum += jac[(a, i)] * row;
            }
            w[(a, b)] = sum;
            w[(b, a)] = sum;
        }
    }
    Ok((w.trace() - n.dot(&(w * n))).max(0.0))
}
