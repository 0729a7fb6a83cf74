//! [`QuadraticModel`]: the local quadratic model of a knot's cost, `ℓ_x, ℓ_u, ℓ_xx, ℓ_ux, ℓ_uu`.
//! One type for what the cost writes ([`CostSum::calc_diff`](crate::CostSum::calc_diff)), the
//! problem keeps per knot ([`KnotModel`](crate::KnotModel)), the ADMM penalty adds to
//! ([`KnotPenalty::add_to_model`](crate::KnotPenalty::add_to_model)) and the solvers read.

use crate::linalg::all_finite;
use faer::Mat;

/// Gradient and (Gauss-Newton) Hessian of a cost at one knot (`nu = 0` at the terminal knot).
#[derive(Debug, Clone)]
pub struct QuadraticModel {
    /// `∂ℓ/∂x` (ndx).
    pub lx: Vec<f64>,
    /// `∂ℓ/∂u` (nu).
    pub lu: Vec<f64>,
    /// `∂²ℓ/∂x²` (ndx × ndx).
    pub lxx: Mat<f64>,
    /// `∂²ℓ/∂u∂x` (nu × ndx).
    pub lux: Mat<f64>,
    /// `∂²ℓ/∂u²` (nu × nu).
    pub luu: Mat<f64>,
}

impl QuadraticModel {
    /// The zero model for tangent dimension `ndx` and control dimension `nu`.
    pub fn zeros(ndx: usize, nu: usize) -> Self {
        Self {
            lx: vec![0.0; ndx],
            lu: vec![0.0; nu],
            lxx: Mat::zeros(ndx, ndx),
            lux: Mat::zeros(nu, ndx),
            luu: Mat::zeros(nu, nu),
        }
    }

    /// Sets every entry to zero (before a cost accumulates its terms into it).
    pub fn clear(&mut self) {
        self.lx.fill(0.0);
        self.lu.fill(0.0);
        self.lxx.fill(0.0);
        self.lux.fill(0.0);
        self.luu.fill(0.0);
    }

    /// True if every entry is finite.
    pub fn is_finite(&self) -> bool {
        all_finite(&[&self.lx, &self.lu], &self.blocks())
    }

    /// The Hessian blocks `ℓ_xx, ℓ_ux, ℓ_uu`.
    pub(crate) fn blocks(&self) -> [faer::MatRef<'_, f64>; 3] {
        [self.lxx.as_ref(), self.lux.as_ref(), self.luu.as_ref()]
    }
}
