//! A cart-pole driven by a horizontal force, explicit Euler. State (p, θ, ṗ, θ̇) with θ = 0
//! hanging down and θ = π upright; control: the force on the cart (N).

use faer::MatMut;
use tompc_core::{Dynamics, ModelError};

/// Cart-pole parameters (point mass at the tip of a massless pole).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CartPole {
    /// Cart mass (kg).
    pub cart_mass: f64,
    /// Pole tip mass (kg).
    pub pole_mass: f64,
    /// Pole length (m).
    pub length: f64,
    /// Gravity (m/s²).
    pub gravity: f64,
    /// Integration step (s).
    pub dt: f64,
}

impl Default for CartPole {
    fn default() -> Self {
        Self {
            cart_mass: 1.0,
            pole_mass: 0.2,
            length: 0.5,
            gravity: 9.81,
            dt: 0.05,
        }
    }
}

/// Accelerations and their partial derivatives.
struct Accel {
    p_dd: f64,
    th_dd: f64,
    /// ∂p̈/∂(θ, θ̇, f)
    dp: [f64; 3],
    /// ∂θ̈/∂(θ, θ̇, f)
    dth: [f64; 3],
}

impl CartPole {
    fn accel(&self, theta: f64, omega: f64, f: f64) -> Accel {
        let (mc, mp, l, g) = (self.cart_mass, self.pole_mass, self.length, self.gravity);
        let (s, c) = theta.sin_cos();
        let d = mc + mp * s * s;
        let d_th = 2.0 * mp * s * c;
        let n1 = f + mp * s * (l * omega * omega + g * c);
        let n1_th = mp * (c * l * omega * omega + g * (c * c - s * s));
        let n1_om = 2.0 * mp * s * l * omega;
        let n2 = -f * c - mp * l * omega * omega * c * s - (mc + mp) * g * s;
        let n2_th = f * s - mp * l * omega * omega * (c * c - s * s) - (mc + mp) * g * c;
        let n2_om = -2.0 * mp * l * omega * c * s;
        Accel {
            p_dd: n1 / d,
            th_dd: n2 / (l * d),
            dp: [(n1_th * d - n1 * d_th) / (d * d), n1_om / d, 1.0 / d],
            dth: [
                (n2_th * d - n2 * d_th) / (l * d * d),
                n2_om / (l * d),
                -c / (l * d),
            ],
        }
    }
}

impl Dynamics for CartPole {
    type Data = ();
    fn nx(&self) -> usize {
        4
    }
    fn nu(&self) -> usize {
        1
    }
    fn create_data(&self) {}
    fn calc(&self, _: &mut (), x: &[f64], u: &[f64], x_next: &mut [f64]) -> Result<(), ModelError> {
        let a = self.accel(x[1], x[3], u[0]);
        let dt = self.dt;
        x_next[0] = x[0] + dt * x[2];
        x_next[1] = x[1] + dt * x[3];
        x_next[2] = x[2] + dt * a.p_dd;
        x_next[3] = x[3] + dt * a.th_dd;
        Ok(())
    }
    fn calc_diff(
        &self,
        _: &mut (),
        x: &[f64],
        u: &[f64],
        mut fx: MatMut<'_, f64>,
        mut fu: MatMut<'_, f64>,
    ) -> Result<(), ModelError> {
        let a = self.accel(x[1], x[3], u[0]);
        let dt = self.dt;
        fx.fill(0.0);
        for i in 0..4 {
            fx[(i, i)] = 1.0;
        }
        fx[(0, 2)] = dt;
        fx[(1, 3)] = dt;
        fx[(2, 1)] = dt * a.dp[0];
        fx[(2, 3)] += dt * a.dp[1];
        fx[(3, 1)] = dt * a.dth[0];
        fx[(3, 3)] += dt * a.dth[1];
        fu.fill(0.0);
        fu[(2, 0)] = dt * a.dp[2];
        fu[(3, 0)] = dt * a.dth[2];
        Ok(())
    }
}
