//! The one [`tompc_core::Residual`] implementation of the robot's residuals. Each residual says only how it
//! reads its value and its state Jacobian from the knot (mostly from the terms the dynamics
//! left in [`RobotData`]); the row check, the trait's signatures and `∂r/∂u` are written here
//! once.

use crate::dynamics::RobotData;
use faer::MatMut;
use tompc_core::ModelError;

/// What a residual reads at a knot.
#[derive(Clone, Copy)]
pub(crate) struct Knot<'a> {
    /// The terms the dynamics computed at the knot.
    pub data: &'a RobotData,
    /// The state x = (q, q̇).
    pub x: &'a [f64],
    /// The control u = τ.
    pub u: &'a [f64],
}

/// A residual over the robot's knot data.
pub(crate) trait KnotResidual {
    /// The residual's name in dimension errors.
    const NAME: &'static str;
    /// `∂r/∂u`: the identity (residuals of the form `u − …`) when true, zero otherwise.
    const CONTROL_IDENTITY: bool = false;
    /// Number of rows.
    fn rows(&self) -> usize;
    /// Writes `r` (`rows()` entries, already checked).
    fn value(&self, knot: Knot<'_>, r: &mut [f64]) -> Result<(), ModelError>;
    /// Writes every entry of `∂r/∂x` (`rows()` × 2 nv).
    fn state_jacobian(&self, knot: Knot<'_>, rx: MatMut<'_, f64>) -> Result<(), ModelError>;
}

/// Implements [`tompc_core::Residual`] over [`RobotData`] for [`KnotResidual`]s (a blanket impl of core's
/// trait is not allowed here, so the impl is stamped out per type).
macro_rules! knot_residuals {
    ($($t:ty),* $(,)?) => {$(
        impl tompc_core::Residual<RobotData> for $t {
            fn dim(&self) -> usize {
                KnotResidual::rows(self)
            }

            fn calc(
                &self,
                data: &RobotData,
                x: &[f64],
                u: &[f64],
                r: &mut [f64],
            ) -> Result<(), ModelError> {
                tompc_core::error::check_len(Self::NAME, self.rows(), r.len())?;
                self.value(Knot { data, x, u }, r)
            }

            fn calc_diff(
                &self,
                data: &RobotData,
                x: &[f64],
                u: &[f64],
                rx: MatMut<'_, f64>,
                mut ru: MatMut<'_, f64>,
            ) -> Result<(), ModelError> {
                self.state_jacobian(Knot { data, x, u }, rx)?;
                ru.fill(0.0);
                if Self::CONTROL_IDENTITY {
                    for i in 0..self.rows() {
                        ru[(i, i)] = 1.0;
                    }
                }
                Ok(())
            }
        }
    )*};
}

knot_residuals!(
    crate::JointVelocityResidual,
    crate::GravityCompensatedControlResidual,
    crate::DistanceResidual,
    crate::ForceResidual,
    crate::FramePlacementResidual,
);
