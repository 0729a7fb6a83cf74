//! A damped pendulum driven by a torque, explicit Euler: state (θ, θ̇), θ = 0 hanging down.

use faer::MatMut;
use tompc_core::{Dynamics, ModelError, SecondOrderScratch};

/// Pendulum parameters. `θ̈ = −(g/l) sin θ − b θ̇ + u / (m l²)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pendulum {
    /// Mass at the tip (kg).
    pub mass: f64,
    /// Length (m).
    pub length: f64,
    /// Viscous damping coefficient (1/s).
    pub damping: f64,
    /// Gravity (m/s²).
    pub gravity: f64,
    /// Integration step (s).
    pub dt: f64,
}

impl Default for Pendulum {
    fn default() -> Self {
        Self {
            mass: 1.0,
            length: 1.0,
            damping: 0.1,
            gravity: 9.81,
            dt: 0.05,
        }
    }
}

impl Dynamics for Pendulum {
    type Data = ();
    fn nx(&self) -> usize {
        2
    }
    fn nu(&self) -> usize {
        1
    }
    fn create_data(&self) {}
    fn calc(&self, _: &mut (), x: &[f64], u: &[f64], x_next: &mut [f64]) -> Result<(), ModelError> {
        let acc = -(self.gravity / self.length) * x[0].sin() - self.damping * x[1]
            + u[0] / (self.mass * self.length * self.length);
        x_next[0] = x[0] + self.dt * x[1];
        x_next[1] = x[1] + self.dt * acc;
        Ok(())
    }
    fn calc_diff(
        &self,
        _: &mut (),
        x: &[f64],
        _u: &[f64],
        mut fx: MatMut<'_, f64>,
        mut fu: MatMut<'_, f64>,
    ) -> Result<(), ModelError> {
        let dt = self.dt;
        fx[(0, 0)] = 1.0;
        fx[(0, 1)] = dt;
        fx[(1, 0)] = -dt * (self.gravity / self.length) * x[0].cos();
        fx[(1, 1)] = 1.0 - dt * self.damping;
        fu[(0, 0)] = 0.0;
        fu[(1, 0)] = dt / (self.mass * self.length * self.length);
        Ok(())
    }
    fn has_analytic_second_order(&self) -> bool {
        true
    }
    #[allow(clippy::too_many_arguments)]
    fn second_order_contraction(
        &self,
        _: &mut (),
        x: &[f64],
        _u: &[f64],
        w: &[f64],
        _scratch: &mut SecondOrderScratch,
        mut hxx: MatMut<'_, f64>,
        _hux: MatMut<'_, f64>,
        _huu: MatMut<'_, f64>,
    ) -> Result<(), ModelError> {
        // Only ∂²(θ̇')/∂θ² = dt (g/l) sin θ is non-zero.
        hxx[(0, 0)] += w[1] * self.dt * (self.gravity / self.length) * x[0].sin();
        Ok(())
    }
}
