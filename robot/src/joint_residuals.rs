//! Joint-space residuals over x = (q, q̇): joint velocity tracking and gravity-compensated
//! control (paper (24)).

use crate::dynamics::{RobotData, RobotDynamics};
use crate::error::RobotError;
use crate::knot_residual::{Knot, KnotResidual};
use faer::MatMut;
use tompc_core::error::check_len;
use tompc_core::ModelError;

/// `r = q̇ − q̇_ref` (the velocity half of the state); `q̇_ref = 0` by default.
#[derive(Debug, Clone)]
pub struct JointVelocityResidual {
    nq: usize,
    reference: Vec<f64>,
}

impl JointVelocityResidual {
    /// Velocity regularisation `r = q̇` for a model with `nv` joints.
    pub fn new(nv: usize) -> Self {
        Self {
            nq: nv,
            reference: vec![0.0; nv],
        }
    }

    /// Tracks `reference` (length nv).
    pub fn tracking(reference: Vec<f64>) -> Self {
        Self {
            nq: reference.len(),
            reference,
        }
    }

    /// Replaces `q̇_ref` (length nv).
    pub fn set_reference(&mut self, reference: &[f64]) -> Result<(), ModelError> {
        check_len("joint velocity reference", self.nq, reference.len())?;
        self.reference.copy_from_slice(reference);
        Ok(())
    }
}

impl KnotResidual for JointVelocityResidual {
    const NAME: &'static str = "joint velocity residual";

    fn rows(&self) -> usize {
        self.reference.len()
    }

    #[inline]
    fn value(&self, knot: Knot<'_>, r: &mut [f64]) -> Result<(), ModelError> {
        check_len("joint velocity residual x", 2 * self.nq, knot.x.len())?;
        for ((ri, vi), vr) in r.iter_mut().zip(&knot.x[self.nq..]).zip(&self.reference) {
            *ri = vi - vr;
        }
        Ok(())
    }

    fn state_jacobian(&self, _: Knot<'_>, mut rx: MatMut<'_, f64>) -> Result<(), ModelError> {
        rx.fill(0.0);
        for i in 0..self.nq {
            rx[(i, self.nq + i)] = 1.0;
        }
        Ok(())
    }
}

/// `r = u − g(q) − u_ref` (paper (24) with `u_ref = 0`): control effort beyond gravity
/// compensation, with `∂r/∂q = −∂g/∂q`, `∂r/∂u = I`. Needs
/// [`RobotDynamics::with_gravity_terms`].
#[derive(Debug, Clone)]
pub struct GravityCompensatedControlResidual {
    nv: usize,
    reference: Vec<f64>,
}

impl GravityCompensatedControlResidual {
    /// The residual for `dynamics`, which must compute the gravity terms.
    pub fn new(dynamics: &RobotDynamics) -> Result<Self, RobotError> {
        if !dynamics.has_gravity_terms() {
            return Err(RobotError::NoGravityTerms);
        }
        let nv = dynamics.model().nv();
        Ok(Self {
            nv,
            reference: vec![0.0; nv],
        })
    }

    fn gravity(shared: &RobotData) -> Result<&crate::GravityTerms, ModelError> {
        shared.gravity.as_ref().ok_or_else(|| {
            ModelError::MissingData("gravity terms (enable them in the dynamics)".into())
        })
    }

    /// Replaces `u_ref` (length nv), the control expected beyond gravity compensation.
    pub fn set_reference(&mut self, reference: &[f64]) -> Result<(), ModelError> {
        check_len(
            "gravity-compensated control reference",
            self.nv,
            reference.len(),
        )?;
        self.reference.copy_from_slice(reference);
        Ok(())
    }
}

impl KnotResidual for GravityCompensatedControlResidual {
    const NAME: &'static str = "gravity-compensated control residual";
    const CONTROL_IDENTITY: bool = true;

    fn rows(&self) -> usize {
        self.nv
    }

    #[inline]
    fn value(&self, knot: Knot<'_>, r: &mut [f64]) -> Result<(), ModelError> {
        let u = knot.u;
        check_len("gravity-compensated control u", self.nv, u.len())?;
        let g = Self::gravity(knot.data)?;
        for i in 0..self.nv {
            r[i] = u[i] - g.g[i] - self.reference[i];
        }
        Ok(())
    }

    #[inline]
    fn state_jacobian(&self, knot: Knot<'_>, mut rx: MatMut<'_, f64>) -> Result<(), ModelError> {
        let g = Self::gravity(knot.data)?;
        let n = self.nv;
        rx.fill(0.0);
        for j in 0..n {
            for i in 0..n {
                rx[(i, j)] = -g.dg_dq[(i, j)];
            }
        }
        Ok(())
    }
}
