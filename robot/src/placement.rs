//! [`FramePlacementResidual`]: the SE(3) log error of a frame to a reference placement
//! (Pinocchio/Crocoddyl's frame-placement residual).

use crate::dynamics::{RobotData, RobotDynamics};
use crate::error::RobotError;
use crate::knot_residual::{Knot, KnotResidual};
use faer::MatMut;
use nalgebra::Matrix3;
use tompc_core::ModelError;
use tompc_multibody::spatial::{jlog6, log6};
use tompc_multibody::Se3;

/// `r(q) = log6(M_ref⁻¹ · oMf(q)) ∈ R⁶` (linear, angular; in the frame's axes), with
/// `∂r/∂q = Jlog6(r) · J_local(q)` and `∂r/∂q̇ = ∂r/∂u = 0`.
///
/// Reads the placement and Jacobian that [`RobotDynamics`] computed for the frame (it must be
/// tracked: see [`RobotDynamics::track_frame`]).
#[derive(Debug, Clone)]
pub struct FramePlacementResidual {
    frame: usize,
    slot: usize,
    nv: usize,
    reference: Se3,
    reference_inv: Se3,
}

impl FramePlacementResidual {
    /// Tracks `reference` with `frame`, which `dynamics` must track.
    pub fn new(dynamics: &RobotDynamics, frame: usize, reference: Se3) -> Result<Self, RobotError> {
        let slot = dynamics
            .slot_of(frame)
            .ok_or(RobotError::UntrackedFrame { frame })?;
        check_placement(&reference)?;
        Ok(Self {
            frame,
            slot,
            nv: dynamics.model().nv(),
            reference_inv: reference.inverse(),
            reference,
        })
    }

    /// The frame index.
    pub fn frame(&self) -> usize {
        self.frame
    }

    /// The reference placement.
    pub fn reference(&self) -> &Se3 {
        &self.reference
    }

    /// Replaces the reference placement (time-varying references).
    pub fn set_placement(&mut self, reference: Se3) -> Result<(), ModelError> {
        check_placement(&reference)?;
        self.reference_inv = reference.inverse();
        self.reference = reference;
        Ok(())
    }

    fn error(&self, shared: &RobotData) -> Result<tompc_multibody::Vec6, ModelError> {
        let fk = shared.frames.get(self.slot).ok_or_else(|| {
            ModelError::MissingData(format!(
                "slot {} for frame {}: build the residual with the problem's dynamics",
                self.slot, self.frame
            ))
        })?;
        Ok(log6(&self.reference_inv.compose(&fk.placement)))
    }
}

fn check_placement(m: &Se3) -> Result<(), ModelError> {
    if !(m.r.iter().chain(m.t.iter()).all(|v| v.is_finite())) {
        return Err(ModelError::NonFinite("reference placement".into()));
    }
    let err = (m.r.transpose() * m.r - Matrix3::identity()).amax();
    if err >= 1e-9 || m.r.determinant() <= 0.0 {
        return Err(ModelError::Invalid {
            what: "reference rotation".into(),
            why: format!("not a rotation matrix (|RᵀR − I| = {err:.1e})"),
        });
    }
    Ok(())
}

impl KnotResidual for FramePlacementResidual {
    const NAME: &'static str = "placement residual";

    fn rows(&self) -> usize {
        6
    }

    #[inline]
    fn value(&self, knot: Knot<'_>, r: &mut [f64]) -> Result<(), ModelError> {
        r.copy_from_slice(self.error(knot.data)?.as_slice());
        Ok(())
    }

    #[inline]
    fn state_jacobian(&self, knot: Knot<'_>, mut rx: MatMut<'_, f64>) -> Result<(), ModelError> {
        let e = self.error(knot.data)?;
        let jl = jlog6(&e);
        let jac = &knot.data.frames[self.slot].jacobian_local;
        let nv = self.nv;
        for j in 0..nv {
            let col = jac.fixed_view::<6, 1>(0, j);
            for i in 0..6 {
                let mut s = 0.0;
                for k in 0..6 {
                    s += jl[(i, k)] * col[k];
                }
                rx[(i, j)] = s;
                rx[(i, nv + j)] = 0.0;
            }
        }
        Ok(())
    }
}
