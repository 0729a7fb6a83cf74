//! [`DistanceResidual`]: the obstacle distances of every collision pair at the knot, for the
//! FDDP-barrier baseline of the paper's Section V-A.

use crate::dynamics::{RobotData, RobotDynamics};
use crate::error::RobotError;
use faer::MatMut;
use tompc_core::error::check_len;
use tompc_core::{ModelError, Residual};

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

impl Residual<RobotData> for DistanceResidual {
    fn dim(&self) -> usize {
        self.pairs
    }

    fn calc(
        &self,
        shared: &RobotData,
        _x: &[f64],
        _u: &[f64],
        r: &mut [f64],
    ) -> Result<(), ModelError> {
        check_len("distance residual", self.pairs, r.len())?;
        let set = shared.distances.as_ref().ok_or_else(|| {
            ModelError::MissingData("distances (give the dynamics a distance scene)".into())
        })?;
        for (ri, res) in r.iter_mut().zip(&set.results) {
            *ri = res.distance;
        }
        Ok(())
    }

    fn calc_diff(
        &self,
        shared: &RobotData,
        _x: &[f64],
        _u: &[f64],
        mut rx: MatMut<'_, f64>,
        mut ru: MatMut<'_, f64>,
    ) -> Result<(), ModelError> {
        let set = shared.distances.as_ref().ok_or_else(|| {
            ModelError::MissingData("distances (give the dynamics a distance scene)".into())
        })?;
        rx.fill(0.0);
        for i in 0..self.pairs {
            for j in 0..self.nv {
                rx[(i, j)] = set.jacobian[(i, j)];
            }
        }
        ru.fill(0.0);
        Ok(())
    }
}
