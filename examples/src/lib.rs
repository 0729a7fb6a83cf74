//! Runnable examples of tompc (`cargo run --release -p tompc-examples --example NAME`): a
//! problem of your own (`custom_problem`) and the same problem under MPC in closed loop
//! (`custom_mpc`), every shooting solver × QP backend from one TOML (`swap_backends`), the
//! constrained Panda reach against CSQP (`constrained_reach`), the comparison with Crocoddyl
//! (`compare`), per-call MPC reports (`call_reports`) and the protocol round trip
//! (`protocol_round_trip`). The application they use is the `tompc-app` crate.
//!
//! The library holds the README's custom problem, the unicycle that `custom_problem` solves
//! once and `custom_mpc` puts under MPC.

#![warn(missing_docs)]

use faer::MatMut;
use std::f64::consts::TAU;
use tompc_core::{Dynamics, ModelError, Residual};

/// The README's custom problem: x = (px, py, heading), u = (speed, turn rate), explicit Euler
/// with step `dt` (s).
pub struct Unicycle {
    /// The integration step (s).
    pub dt: f64,
}

impl Dynamics for Unicycle {
    type Data = ();
    fn nx(&self) -> usize {
        3
    }
    fn nu(&self) -> usize {
        2
    }
    fn create_data(&self) {}
    fn calc(&self, _: &mut (), x: &[f64], u: &[f64], xn: &mut [f64]) -> Result<(), ModelError> {
        let (s, c) = x[2].sin_cos();
        xn[0] = x[0] + self.dt * u[0] * c;
        xn[1] = x[1] + self.dt * u[0] * s;
        xn[2] = x[2] + self.dt * u[1];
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
        let (s, c) = x[2].sin_cos();
        fx.fill(0.0);
        fu.fill(0.0);
        for i in 0..3 {
            fx[(i, i)] = 1.0;
        }
        fx[(0, 2)] = -self.dt * u[0] * s;
        fx[(1, 2)] = self.dt * u[0] * c;
        fu[(0, 0)] = self.dt * c;
        fu[(1, 0)] = self.dt * s;
        fu[(2, 1)] = self.dt;
        Ok(())
    }
}

/// The README's custom residual: the goal (px, py, heading), the heading error wrapped to
/// (−π, π] (a full turn is no error). The goal is public: an MPC moves it through the cost's
/// typed handle.
pub struct Goal(pub [f64; 3]);

impl Residual<()> for Goal {
    fn dim(&self) -> usize {
        3
    }
    fn calc(&self, _: &(), x: &[f64], _: &[f64], r: &mut [f64]) -> Result<(), ModelError> {
        for ((r, x), g) in r.iter_mut().zip(x).zip(&self.0) {
            *r = x - g;
        }
        r[2] -= TAU * (r[2] / TAU).round();
        Ok(())
    }
    fn calc_diff(
        &self,
        _: &(),
        _: &[f64],
        _: &[f64],
        mut rx: MatMut<'_, f64>,
        _: MatMut<'_, f64>,
    ) -> Result<(), ModelError> {
        rx.fill(0.0);
        for i in 0..3 {
            rx[(i, i)] = 1.0;
        }
        Ok(())
    }
}
