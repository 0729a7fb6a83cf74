//! [`DistanceResidual`]: the obstacle distances of every collision pair at the knot, for the
//! FDDP-barrier baseline of the paper's Section V-A.

use crate::dynamics::{RobotData, RobotDynamics};
use crate::error::RobotError;
use crate::knot_residual::{Knot, KnotResidual};
use faer::MatMut;
use tompc_core::ModelError;

/// `r(q) = d(q)` ∈ R^{npairs} with `∂r/∂q` the distance Jacobian of paper (13). With a
/// `QuadraticBarrier { lower: d_th1, upper: ∞ }` activation and weight σ it is the barrier
/// `σ/2 Σ (d_i − d_th1)²` over the pairs with `d_i ≤ d_th1`. Needs
/// [`RobotDynamics::with_distances`].
#[derive(Debug, Clone)]
pub struct DistanceResidual {
    pairs: usize,
    nv: usize,
}

impl DistanceResidual {
    /// The residual for `dynamics`, which must evaluate distances.
    pub fn new(dynamics: &RobotDynamics, pairs: usize) -> Result<Self, RobotError> {
        let data = tompc_core::Dynamics::create_data(dynamics);
        match &data.distances {
            Some(set) if set.pairs.len() == pairs => Ok(Self {
                pairs,
                nv: dynamics.model().nv(),
            }),
            Some(set) => Err(RobotError::Invalid {
                name: "distance residual",
                why: format!("{pairs} pairs asked, the scene has {}", set.pairs.len()),
            }),
            None => Err(RobotError::Invalid {
                name: "distance residual",
                why: "the dynamics evaluates no distances (RobotDynamics::with_distances)".into(),
            }),
        }
    }
}

impl DistanceResidual {
    fn set(data: &RobotData) -> Result<&tompc_multibody::CollisionSet, ModelError> {
        data.distances.as_ref().ok_or_else(|| {
            ModelError::MissingData("distances (give the dynamics a distance scene)".into())
        })
    }
}

impl KnotResidual for DistanceResidual {
    const NAME: &'static str = "distance residual";

    fn rows(&self) -> usize {
        self.pairs
    }

    #[inline]
    fn value(&self, knot: Knot<'_>, r: &mut [f64]) -> Result<(), ModelError> {
        for (ri, res) in r.iter_mut().zip(&Self::set(knot.data)?.results) {
            *ri = res.distance;
        }
        Ok(())
    }

    #[inline]
    fn state_jacobian(&self, knot: Knot<'_>, mut rx: MatMut<'_, f64>) -> Result<(), ModelError> {
        let set = Self::set(knot.data)?;
        rx.fill(0.0);
        for i in 0..self.pairs {
            for j in 0..self.nv {
                rx[(i, j)] = set.jacobian[(i, j)];
            }
        }
        Ok(())
    }
}
