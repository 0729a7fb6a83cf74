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
    /// `q_des, q̇_des = (x₀ + x₁)/2`, `τ_mpc = u₀`, held until the next plan: the mean of
    /// `Interpolate`'s targets over the first knot step, without their ramp.
    Midpoint,
    /// `Midpoint`'s targets, reached by a linear blend over one knot step from the targets in
    /// force when the plan arrived: the targets are continuous (no step at a plan switch) at
    /// the price of up to one knot step of lag. Made for force tracking on a stiff contact
    /// (Scenario 3); free-space motion tracks better with `Interpolate` (RESULTS.md).
    Blend,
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
    /// The last plan's mid-step targets (q, q̇, τ), read by `Midpoint` and `Blend` ...
    blend_to: Vec<f64>,
    /// ... and, for `Blend`, the targets in force when that plan arrived.
    blend_from: Vec<f64>,
    has_plan: bool,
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
            blend_from: vec![0.0; 3 * nv],
            blend_to: vec![0.0; 3 * nv],
            has_plan: false,
        }
    }

    /// Stores the plan made at time `t0`.
    pub fn set_plan(&mut self, t0: f64, xs: &[Vec<f64>], us: &[Vec<f64>]) {
        if self.has_plan {
            // where the blend stands now: the start of the next one
            let a = self.blend_fraction(t0);
            for (from, to) in self.blend_from.iter_mut().zip(&self.blend_to) {
                *from += a * (to - *from);
            }
        }
        self.t0 = t0;
        for (a, b) in self.xs.iter_mut().zip(xs) {
            a.copy_from_slice(b);
        }
        for (a, b) in self.us.iter_mut().zip(us) {
            a.copy_from_slice(b);
        }
        let n2 = 2 * self.nv;
        let (x0, x1) = (&self.xs[0], &self.xs[1.min(self.xs.len() - 1)]);
        for i in 0..n2 {
            self.blend_to[i] = 0.5 * (x0[i] + x1[i]);
        }
        self.blend_to[n2..].copy_from_slice(&self.us[0]);
        if !self.has_plan {
            self.blend_from.copy_from_slice(&self.blend_to);
            self.has_plan = true;
        }
    }

    /// How far the blend towards the last plan's targets has gone at time `t`, in [0, 1].
    fn blend_fraction(&self, t: f64) -> f64 {
        ((t - self.t0) / self.dt).clamp(0.0, 1.0)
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
            PdMode::Midpoint => {
                self.q_des.copy_from_slice(&self.blend_to[..n]);
                self.qd_des.copy_from_slice(&self.blend_to[n..2 * n]);
                self.tau_ff.copy_from_slice(&self.blend_to[2 * n..]);
            }
            PdMode::Blend => {
                let a = self.blend_fraction(t);
                let (from, to) = (&self.blend_from, &self.blend_to);
                let at = |i: usize| from[i] + a * (to[i] - from[i]);
                for i in 0..n {
                    self.q_des[i] = at(i);
                    self.qd_des[i] = at(n + i);
                    self.tau_ff[i] = at(2 * n + i);
                }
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
    fn midpoint_holds_and_blend_is_continuous_across_plans() {
        let plan_a = [vec![0.0, 1.0], vec![0.2, 3.0]];
        let plan_b = [vec![1.0, 0.0], vec![1.4, 2.0]];
        let mut m = PlanFollower::new(1, 1, 0.1, PdMode::Midpoint);
        m.set_plan(0.0, &plan_a, &[vec![4.0]]);
        for t in [0.0, 0.05, 0.2] {
            let (q, qd, u) = m.desired(t);
            assert_eq!((q[0], qd[0], u[0]), (0.1, 2.0, 4.0));
        }
        let mut b = PlanFollower::new(1, 1, 0.1, PdMode::Blend);
        b.set_plan(0.0, &plan_a, &[vec![4.0]]);
        let (q, qd, u) = b.desired(0.03);
        assert_eq!((q[0], qd[0], u[0]), (0.1, 2.0, 4.0), "first plan: no blend");
        // the next plan arrives half a step later: its targets are reached one step after it
        b.set_plan(0.05, &plan_b, &[vec![8.0]]);
        let (q, qd, u) = b.desired(0.05);
        assert!((q[0] - 0.1).abs() < 1e-12 && (qd[0] - 2.0).abs() < 1e-12 && u[0] == 4.0);
        let (q, qd, u) = b.desired(0.1);
        assert!((q[0] - 0.65).abs() < 1e-12 && (qd[0] - 1.5).abs() < 1e-12);
        assert!((u[0] - 6.0).abs() < 1e-12);
        let (q, _, u) = b.desired(0.2);
        assert!((q[0] - 1.2).abs() < 1e-12 && u[0] == 8.0);
        // a plan arriving mid-blend starts from where the blend stood
        b.set_plan(0.1, &plan_a, &[vec![4.0]]);
        let (q, _, _) = b.desired(0.1);
        assert!(
            (q[0] - 0.65).abs() < 1e-12,
            "no step at a plan switch: {}",
            q[0]
        );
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
