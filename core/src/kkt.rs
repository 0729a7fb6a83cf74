//! First-order optimality (KKT) measures of a constrained shooting problem at a trajectory:
//! what lets a constrained solver say `Converged` only at a stationary point.
//!
//! The Lagrangian of the multiple-shooting problem with constraint rows `G_t (x_t, u_t)` and
//! multipliers `λ_t` is
//! `L = Σ_t ℓ_t + ℓ_T + Σ_t λ_tᵀ G_t (x_t, u_t) + Σ_t p_{t+1}ᵀ (f(x_t, u_t) ⊖ x_{t+1})`.
//! Choosing the costates `p` so that `∂L/∂x_t = 0` (the adjoint recursion
//! `p_T = ℓ_x,T + G_x,Tᵀ λ_T`, `p_t = ℓ_x,t + G_x,tᵀ λ_t + f_x,tᵀ p_{t+1}`) leaves
//! `∂L/∂u_t = ℓ_u,t + G_u,tᵀ λ_t + f_u,tᵀ p_{t+1}`: the reduced gradient, whose largest entry is
//! the stationarity residual. Primal feasibility adds the dynamics gaps `f(x_t, u_t) ⊖ x_{t+1}`
//! (zero after a single-shooting rollout) to the constraint violation the caller measures.
//! (On a state manifold the adjoint uses `∂(a ⊖ b)/∂b ≈ −I`, exact where the gaps vanish.)

use crate::dynamics::Dynamics;
use crate::problem::{KnotModel, Problem};
use crate::trajectory::Trajectory;

/// Workspace of [`stationarity`] and [`max_gap`], created once and reused (no allocation per
/// call once sized).
#[derive(Debug, Clone, Default)]
pub struct KktScratch {
    p: Vec<f64>,
    p_prev: Vec<f64>,
    gx: Vec<f64>,
    gu: Vec<f64>,
    dx: Vec<f64>,
}

impl KktScratch {
    fn ensure(&mut self, ndx: usize, nu: usize) {
        for (v, n) in [
            (&mut self.p, ndx),
            (&mut self.p_prev, ndx),
            (&mut self.gx, ndx),
            (&mut self.dx, ndx),
        ] {
            v.resize(n, 0.0);
        }
        self.gu.resize(nu, 0.0);
    }
}

/// The stationarity residual `max_t ‖∂L/∂u_t‖∞` at the point of the problem's last `calc_diff`
/// (the caller keeps them consistent). `add_multiplier_gradient(t, gx, gu)` adds the constraint
/// term `G_tᵀ λ_t` of knot `t` (0..=T; `gu` is empty at the terminal knot); for a problem
/// without constraints it adds nothing, and the result is the unconstrained gradient norm.
pub fn stationarity<D: Dynamics>(
    problem: &Problem<D>,
    scratch: &mut KktScratch,
    mut add_multiplier_gradient: impl FnMut(usize, &mut [f64], &mut [f64]),
) -> f64 {
    let (ndx, nu, horizon) = (problem.ndx(), problem.nu(), problem.horizon());
    scratch.ensure(ndx, nu);
    let KktScratch {
        p, p_prev, gx, gu, ..
    } = scratch;
    // p_T
    let m = &problem.knot_data(horizon).model;
    gx.copy_from_slice(&m.cost.lx);
    add_multiplier_gradient(horizon, gx, &mut []);
    p.copy_from_slice(gx);
    let mut worst = 0.0f64;
    for t in (0..horizon).rev() {
        let m = &problem.knot_data(t).model;
        knot_gradients(m, t, gx, gu, &mut add_multiplier_gradient);
        // ∂L/∂u_t = ℓ_u + G_uᵀλ + f_uᵀ p_{t+1}
        worst = worst.max(control_residual(m, gu, p));
        if t > 0 {
            // p_t = ℓ_x + G_xᵀλ + f_xᵀ p_{t+1}
            for j in 0..ndx {
                let mut g = gx[j];
                for i in 0..ndx {
                    g += m.fx[(i, j)] * p[i];
                }
                p_prev[j] = g;
            }
            std::mem::swap(p, p_prev);
        }
    }
    if worst.is_nan() {
        f64::INFINITY
    } else {
        worst
    }
}

/// The stationarity residual of the multiple-shooting KKT conditions with given costates
/// `λ_t` (t = 0..=T, ndx each): `max_t max(‖ℓ_u + G_uᵀν + f_uᵀλ_{t+1}‖∞, ‖ℓ_x + G_xᵀν +
/// f_xᵀλ_{t+1} − λ_t‖∞)` (no state residual at t = 0: x_0 is given), at the point of the
/// problem's last `calc_diff`. Each knot's residual is local, so rounding is not amplified
/// along the horizon as by the reduced gradient of [`stationarity`] (whose adjoint recursion
/// multiplies a knot's error by ‖f_x‖ per knot); with the costates that make every state
/// residual zero the two coincide.
pub fn multiple_shooting_stationarity<D: Dynamics>(
    problem: &Problem<D>,
    scratch: &mut KktScratch,
    costates: &[Vec<f64>],
    mut add_multiplier_gradient: impl FnMut(usize, &mut [f64], &mut [f64]),
) -> f64 {
    let (ndx, nu, horizon) = (problem.ndx(), problem.nu(), problem.horizon());
    if costates.len() != horizon + 1 || costates.iter().any(|l| l.len() != ndx) {
        return f64::INFINITY;
    }
    scratch.ensure(ndx, nu);
    let KktScratch { gx, gu, .. } = scratch;
    let m = &problem.knot_data(horizon).model;
    gx.copy_from_slice(&m.cost.lx);
    add_multiplier_gradient(horizon, gx, &mut []);
    let mut worst = gx
        .iter()
        .zip(&costates[horizon])
        .fold(0.0f64, |a, (g, l)| a.max((g - l).abs()));
    for t in (0..horizon).rev() {
        let m = &problem.knot_data(t).model;
        knot_gradients(m, t, gx, gu, &mut add_multiplier_gradient);
        let next = &costates[t + 1];
        worst = worst.max(control_residual(m, gu, next));
        if t > 0 {
            for j in 0..ndx {
                let mut g = gx[j] - costates[t][j];
                for i in 0..ndx {
                    g += m.fx[(i, j)] * next[i];
                }
                worst = worst.max(g.abs());
            }
        }
    }
    if worst.is_nan() {
        f64::INFINITY
    } else {
        worst
    }
}

/// `ℓ_x + G_xᵀλ` and `ℓ_u + G_uᵀλ` of running knot t into `gx`, `gu`.
fn knot_gradients(
    m: &KnotModel,
    t: usize,
    gx: &mut [f64],
    gu: &mut [f64],
    add_multiplier_gradient: &mut impl FnMut(usize, &mut [f64], &mut [f64]),
) {
    gx.copy_from_slice(&m.cost.lx);
    gu.copy_from_slice(&m.cost.lu);
    add_multiplier_gradient(t, gx, gu);
}

/// `‖g_u + f_uᵀ p‖∞`: the control residual of a knot for the next knot's costate `p`.
fn control_residual(m: &KnotModel, gu: &[f64], p: &[f64]) -> f64 {
    let mut worst = 0.0f64;
    for (j, g0) in gu.iter().enumerate() {
        let mut g = *g0;
        for (i, pi) in p.iter().enumerate() {
            g += m.fu[(i, j)] * pi;
        }
        worst = worst.max(g.abs());
    }
    worst
}

/// The largest dynamics gap `max_t ‖f(x_t, u_t) ⊖ x_{t+1}‖∞` after the problem's last `calc`
/// at `traj` (0 after a rollout).
pub fn max_gap<D: Dynamics>(
    problem: &Problem<D>,
    traj: &Trajectory,
    scratch: &mut KktScratch,
) -> f64 {
    let (ndx, nu) = (problem.ndx(), problem.nu());
    scratch.ensure(ndx, nu);
    let mut worst = 0.0f64;
    for t in 0..problem.horizon() {
        let next = &problem.knot_data(t).x_next;
        problem
            .state_space()
            .state_diff(&traj.xs[t + 1], next, &mut scratch.dx);
        worst = scratch.dx.iter().fold(worst, |w, d| w.max(d.abs()));
    }
    if worst.is_nan() {
        f64::INFINITY
    } else {
        worst
    }
}
