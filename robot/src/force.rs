//! [`ForceResidual`]: force tracking of paper (19) through the interaction model (8).

use crate::dynamics::{RobotData, RobotDynamics};
use crate::error::RobotError;
use crate::knot_residual::{Knot, KnotResidual};
use faer::MatMut;
use tompc_core::ModelError;

/// `r(x) = F_ref − F(q, q̇)` ∈ R³ (world axes), `∂r/∂x = −∂F/∂x`: reads the interaction terms
/// the dynamics computed at the knot (needs [`RobotDynamics::with_interaction`]). Weighted by
/// `Q_f`, it is ℓ_f of (19); zero weights leave a direction to motion tracking.
#[derive(Debug, Clone)]
pub struct ForceResidual {
    reference: [f64; 3],
    nv: usize,
}

impl ForceResidual {
    /// The residual for `dynamics` (which must have an interaction model), reference zero.
    pub fn new(dynamics: &RobotDynamics) -> Result<Self, RobotError> {
        if dynamics.interaction().is_none() {
            return Err(RobotError::Invalid {
                name: "force residual",
                why: "the dynamics has no interaction model (RobotDynamics::with_interaction)"
                    .into(),
            });
        }
        Ok(Self {
            reference: [0.0; 3],
            nv: dynamics.model().nv(),
        })
    }

    fn terms(shared: &RobotData) -> Result<&crate::InteractionTerms, ModelError> {
        shared.interaction.as_ref().ok_or_else(|| {
            ModelError::MissingData(
                "interaction terms (set an interaction model on the dynamics)".into(),
            )
        })
    }

    /// Sets the force reference F_ref (world axes, N).
    pub fn set_target(&mut self, force: [f64; 3]) -> Result<(), ModelError> {
        if force.iter().any(|v| !v.is_finite()) {
            return Err(ModelError::NonFinite("force reference".into()));
        }
        self.reference.copy_from_slice(&force);
        Ok(())
    }
}

impl KnotResidual for ForceResidual {
    const NAME: &'static str = "force residual";

    fn rows(&self) -> usize {
        3
    }

    #[inline]
    fn value(&self, knot: Knot<'_>, r: &mut [f64]) -> Result<(), ModelError> {
        let f = &Self::terms(knot.data)?.force;
        for i in 0..3 {
            r[i] = self.reference[i] - f[i];
        }
        Ok(())
    }

    #[inline]
    fn state_jacobian(&self, knot: Knot<'_>, mut rx: MatMut<'_, f64>) -> Result<(), ModelError> {
        let t = Self::terms(knot.data)?;
        for j in 0..2 * self.nv {
            for i in 0..3 {
                rx[(i, j)] = -t.df_dx[(i, j)];
            }
        }
        Ok(())
    }
}
