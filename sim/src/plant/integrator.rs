//! The two integrators of one plant step (semi-implicit Euler and RK4) and their buffers.

use super::dynamics::Drive;
use super::Plant;
use crate::config::PlantIntegrator;
use crate::error::{check_finite, SimError};
use nalgebra::DMatrix;

/// Preallocated buffers of one step.
#[derive(Clone, Debug)]
pub(super) struct Workspace {
    /// Stage velocities (the `q` slopes of RK4).
    kq: [Vec<f64>; 4],
    /// Stage accelerations.
    kv: [Vec<f64>; 4],
    /// Stage state.
    q_s: Vec<f64>,
    v_s: Vec<f64>,
    /// Applied torque of stages 2–4 (stage 1's is the reported one).
    tau_s: Vec<f64>,
    /// Integrated state, committed only when finite.
    pub(super) q_new: Vec<f64>,
    pub(super) v_new: Vec<f64>,
    /// Contact-frame Jacobian (6×nv).
    pub(super) jac: DMatrix<f64>,
}

impl Workspace {
    pub(super) fn new(n: usize) -> Self {
        Self {
            kq: std::array::from_fn(|_| vec![0.0; n]),
            kv: std::array::from_fn(|_| vec![0.0; n]),
            q_s: vec![0.0; n],
            v_s: vec![0.0; n],
            tau_s: vec![0.0; n],
            q_new: vec![0.0; n],
            v_new: vec![0.0; n],
            jac: DMatrix::zeros(6, n),
        }
    }
}

impl Plant {
    /// Integrates one step from `(q, v)` into `ws.q_new`, `ws.v_new` (checked finite).
    pub(super) fn integrate(&mut self) -> Result<(), SimError> {
        let dt = self.config.dt;
        let n = self.q.len();
        let drive = Drive {
            model: &self.model,
            forces: &self.forces,
            tau_cmd: &self.tau_cmd,
            noise: &self.noise,
            dt,
        };
        let ws = &mut self.ws;
        // stage 1 (the only one of semi-implicit Euler): the reported applied torque
        drive.evaluate(
            &mut self.data,
            &self.q,
            &self.v,
            &mut self.tau_applied,
            &mut ws.kv[0],
            &mut ws.jac,
        )?;
        match self.config.integrator {
            PlantIntegrator::SemiImplicitEuler => {
                for i in 0..n {
                    ws.v_new[i] = self.v[i] + dt * ws.kv[0][i];
                    ws.q_new[i] = self.q[i] + dt * ws.v_new[i];
                }
            }
            PlantIntegrator::Rk4 => {
                ws.kq[0].copy_from_slice(&self.v);
                for (stage, h) in [(1, 0.5 * dt), (2, 0.5 * dt), (3, dt)] {
                    for i in 0..n {
                        ws.q_s[i] = self.q[i] + h * ws.kq[stage - 1][i];
                        ws.v_s[i] = self.v[i] + h * ws.kv[stage - 1][i];
                    }
                    check_finite("q (RK4 stage)", &ws.q_s)?;
                    check_finite("v (RK4 stage)", &ws.v_s)?;
                    drive.evaluate(
                        &mut self.data,
                        &ws.q_s,
                        &ws.v_s,
                        &mut ws.tau_s,
                        &mut ws.kv[stage],
                        &mut ws.jac,
                    )?;
                    ws.kq[stage].copy_from_slice(&ws.v_s);
                }
                let c = dt / 6.0;
                for i in 0..n {
                    ws.q_new[i] = self.q[i]
                        + c * (ws.kq[0][i] + 2.0 * ws.kq[1][i] + 2.0 * ws.kq[2][i] + ws.kq[3][i]);
                    ws.v_new[i] = self.v[i]
                        + c * (ws.kv[0][i] + 2.0 * ws.kv[1][i] + 2.0 * ws.kv[2][i] + ws.kv[3][i]);
                }
            }
        }
        check_finite("q (integrated)", &ws.q_new)?;
        check_finite("v (integrated)", &ws.v_new)?;
        Ok(())
    }
}
