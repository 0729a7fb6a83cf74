//! The 1 kHz layer of paper (34): `τ_des = τ_mpc + K_p (q_des − q) + K_d (q̇_des − q̇)`, with
//! the desired values read off the last MPC plan at the current time.

use serde::{Deserialize, Serialize};

/// How the PD targets are taken from the plan.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum PdMode {
    /// Linear interpolation of (q, q̇) between the plan's knots at the time since the plan was
    /// made; `τ_mpc` held per knot (zero-order hold, as the plan's u).
    #[default]
    Interpolate,
    /// Paper Algorithm 1 literally: `q_des, q̇_des = x₁`, `τ_mpc = u₀` until the next plan.
    NextKnot,
}

/// The last plan and when it was made; answers (q_des, q̇_des, τ_mpc) at any later time.
/// Buffers are allocated once; [`PlanFollower::set_plan`] and [`PlanFollower::desired`]
/// allocate nothing.
#[derive(Debug, Clone)]
pub struct PlanFollower {
    nv: usize,
    dt: f64,
    t0: f64,
    mode: PdMode,
    xs: Vec<Vec<f64>>,
    us: Vec<Vec<f64>>,
    q_des: Vec<f64>,
    qd_des: Vec<f64>,
    tau_ff: Vec<f64>,
}

impl PlanFollower {
    /// A follower for plans of `horizon` knots with step `dt`, for `nv` joints.
    pub fn new(nv: usize, horizon: usize, dt: f64, mode: PdMode) -> Self {
        Self {
            nv,
            dt,
            t0: 0.0,
            mode,
            xs: vec![vec![0.0; 2 * nv]; horizon + 1],
            us: vec![vec![0.0; nv]; horizon.max(1)],
            q_des: vec![0.0; nv],
            qd_des: vec![0.0; nv],
            tau_ff: vec![0.0; nv],
        }
    }

    /// Stores the plan made at time `t0`.
    pub fn set_plan(&mut self, t0: f64, xs: &[Vec<f64>], us: &[Vec<f64>]) {
        self.t0 = t0;
        for (a, b) in self.xs.iter_mut().zip(xs) {
            a.copy_from_slice(b);
        }
        for (a, b) in self.us.iter_mut().zip(us) {
            a.copy_from_slice(b);
        }
    }

    /// (q_des, q̇_des, τ_mpc) at time `t` (clamped to the plan's span).
    pub fn desired(&mut self, t: f64) -> (&[f64], &[f64], &[f64]) {
        let n = self.nv;
        match self.mode {
            PdMode::NextKnot => {
                let k = 1.min(self.xs.len() - 1);
                self.q_des.copy_from_slice(&self.xs[k][..n]);
                self.qd_des.copy_from_slice(&self.xs[k][n..]);
                self.tau_ff.copy_from_slice(&self.us[0]);
            }
            PdMode::Interpolate => {
                let s = ((t - self.t0) / self.dt).max(0.0);
                let last = self.xs.len() - 1;
                let k = (s.floor() as usize).min(last.saturating_sub(1));
                let a = (s - k as f64).clamp(0.0, 1.0);
                let (x0, x1) = (&self.xs[k], &self.xs[(k + 1).min(last)]);
                for i in 0..n {
                    self.q_des[i] = x0[i] + a * (x1[i] - x0[i]);
                    self.qd_des[i] = x0[n + i] + a * (x1[n + i] - x0[n + i]);
                }
                self.tau_ff
                    .copy_from_slice(&self.us[k.min(self.us.len() - 1)]);
            }
        }
        (&self.q_des, &self.qd_des, &self.tau_ff)
    }
}

/// Paper (34) with the result clamped to `±tau_max`: writes τ_des and the PD share τ_pd.
#[allow(clippy::too_many_arguments)]
pub fn pd_torque(
    kp: &[f64],
    kd: &[f64],
    q_des: &[f64],
    qd_des: &[f64],
    tau_mpc: &[f64],
    q: &[f64],
    qd: &[f64],
    tau_max: &[f64],
    tau_des: &mut [f64],
    tau_pd: &mut [f64],
) {
    for i in 0..q.len() {
        tau_pd[i] = kp[i] * (q_des[i] - q[i]) + kd[i] * (qd_des[i] - qd[i]);
        tau_des[i] = (tau_mpc[i] + tau_pd[i]).clamp(-tau_max[i], tau_max[i]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolates_between_knots_and_holds_the_torque() {
        let mut f = PlanFollower::new(1, 2, 0.1, PdMode::Interpolate);
        f.set_plan(
            1.0,
            &[vec![0.0, 1.0], vec![0.1, 2.0], vec![0.3, 2.0]],
            &[vec![5.0], vec![7.0]],
        );
        let (q, qd, u) = f.desired(1.05);
        assert!((q[0] - 0.05).abs() < 1e-12 && (qd[0] - 1.5).abs() < 1e-12 && u[0] == 5.0);
        let (q, _, u) = f.desired(1.15);
        assert!((q[0] - 0.2).abs() < 1e-12 && u[0] == 7.0);
        let (q, _, _) = f.desired(9.0);
        assert!((q[0] - 0.3).abs() < 1e-12, "clamped to the plan's end");
        let mut g = PlanFollower::new(1, 2, 0.1, PdMode::NextKnot);
        g.set_plan(
            0.0,
            &[vec![0.0, 1.0], vec![0.1, 2.0], vec![0.3, 2.0]],
            &[vec![5.0], vec![7.0]],
        );
        let (q, qd, u) = g.desired(0.07);
        assert_eq!((q[0], qd[0], u[0]), (0.1, 2.0, 5.0));
    }

    #[test]
    fn pd_law_and_clamp() {
        let (mut des, mut pd) = ([0.0; 2], [0.0; 2]);
        pd_torque(
            &[10.0, 10.0],
            &[1.0, 1.0],
            &[1.0, 0.0],
            &[0.0, 0.0],
            &[2.0, 50.0],
            &[0.5, 0.0],
            &[1.0, 0.0],
            &[87.0, 12.0],
            &mut des,
            &mut pd,
        );
        assert_eq!(pd, [4.0, 0.0]);
        assert_eq!(des, [6.0, 12.0]);
    }
}
