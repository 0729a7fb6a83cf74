//! Forward passes: the expected-decrease model, trial rollouts (single shooting and FDDP's
//! gap-closing rollout) and gap bookkeeping.

use crate::workspace::{cost_model, penalty_value, Workspace};
use faer::{ColMut, ColRef};
use tompc_core::linalg::{dot, gemv};
use tompc_core::{Dynamics, Penalty, Problem, SolveError, Trajectory};

/// Coefficients `(d1, d2)` of the predicted cost change `α·d1 + ½α²·d2` along the direction,
/// from a linear rollout `δx_{t+1} = f_x δx_t + f_u δu_t + f̄_{t+1}`, `δu_t = k_t + K_t δx_t`.
pub(crate) fn expected_change<D: Dynamics>(problem: &Problem<D>, ws: &mut Workspace) -> (f64, f64) {
    let horizon = problem.horizon();
    let (mut d1, mut d2) = (0.0, 0.0);
    {
        let k0 = &mut ws.knots[0];
        k0.dx.copy_from_slice(&k0.gap);
    }
    for t in 0..horizon {
        let (head, tail) = ws.knots.split_at_mut(t + 1);
        let kw = &head[t];
        let next = &mut tail[0];
        let s = &mut ws.scratch;
        let model = &problem.knot_data(t).model;
        let c = cost_model(&kw.cost, kw.penalised, model);
        let dx = ColRef::from_slice(&kw.dx);
        // δu = k + K δx
        policy_control(&mut s.du, kw);
        let du = ColRef::from_slice(&s.du);
        d1 += dot(&c.lx, &kw.dx) + dot(&c.lu, &s.du);
        // quadratic terms: δxᵀ lxx δx + 2 δuᵀ lux δx + δuᵀ luu δu, via scratch vectors.
        gemv(
            ColMut::from_slice_mut(&mut s.qx),
            false,
            c.lxx.as_ref(),
            dx,
            1.0,
        );
        d2 += dot(&s.qx, &kw.dx);
        gemv(
            ColMut::from_slice_mut(&mut s.qu),
            false,
            c.lux.as_ref(),
            dx,
            1.0,
        );
        d2 += 2.0 * dot(&s.qu, &s.du);
        gemv(
            ColMut::from_slice_mut(&mut s.qu),
            false,
            c.luu.as_ref(),
            du,
            1.0,
        );
        d2 += dot(&s.qu, &s.du);
        linear_state_step(&mut next.dx, &next.gap, model, &kw.dx, &s.du);
    }
    let kt = &ws.knots[horizon];
    let c = cost_model(&kt.cost, kt.penalised, &problem.knot_data(horizon).model);
    let s = &mut ws.scratch;
    d1 += dot(&c.lx, &kt.dx);
    gemv(
        ColMut::from_slice_mut(&mut s.qx),
        false,
        c.lxx.as_ref(),
        ColRef::from_slice(&kt.dx),
        1.0,
    );
    d2 += dot(&s.qx, &kt.dx);
    (d1, d2)
}

/// `δu = k + K δx` of knot `kw` (its δx in `kw.dx`).
fn policy_control(du: &mut [f64], kw: &crate::workspace::KnotWs) {
    du.copy_from_slice(&kw.k);
    gemv(
        ColMut::from_slice_mut(du),
        true,
        kw.gain.as_ref(),
        ColRef::from_slice(&kw.dx),
        1.0,
    );
}

/// `δx_{t+1} = f̄_{t+1} + f_x δx_t + f_u δu_t`.
fn linear_state_step(
    next_dx: &mut [f64],
    next_gap: &[f64],
    model: &tompc_core::KnotModel,
    dx: &[f64],
    du: &[f64],
) {
    next_dx.copy_from_slice(next_gap);
    gemv(
        ColMut::from_slice_mut(next_dx),
        true,
        model.fx.as_ref(),
        ColRef::from_slice(dx),
        1.0,
    );
    gemv(
        ColMut::from_slice_mut(next_dx),
        true,
        model.fu.as_ref(),
        ColRef::from_slice(du),
        1.0,
    );
}

/// Rolls the policy out with step `alpha` into `ws.trial` and returns its cost (penalty
/// included). With `close_gaps` (FDDP) the remaining gaps shrink to `(1 − α)·f̄`; otherwise the
/// rollout starts at x0 and is dynamically feasible.
pub(crate) fn trial_rollout<D: Dynamics>(
    problem: &mut Problem<D>,
    penalty: Option<&Penalty>,
    ws: &mut Workspace,
    current: &Trajectory,
    alpha: f64,
    close_gaps: bool,
) -> Result<f64, SolveError> {
    let horizon = problem.horizon();
    let trial = &mut ws.trial;
    let s = &mut ws.scratch;
    let space = problem.state_space();
    if close_gaps {
        // x̂_0 = x0 ⊕ (α − 1) f̄_0
        for (d, g) in s.dx.iter_mut().zip(&ws.knots[0].gap) {
            *d = (alpha - 1.0) * g;
        }
        space.state_integrate(problem.x0(), &s.dx, &mut trial.xs[0]);
    } else {
        trial.xs[0].copy_from_slice(problem.x0());
    }
    let mut cost = 0.0;
    for t in 0..horizon {
        let kw = &ws.knots[t];
        problem
            .state_space()
            .state_diff(&current.xs[t], &trial.xs[t], &mut s.dx);
        let u = &mut trial.us[t];
        u.copy_from_slice(&current.us[t]);
        for (ui, ki) in u.iter_mut().zip(&kw.k) {
            *ui += alpha * ki;
        }
        gemv(
            ColMut::from_slice_mut(u),
            true,
            kw.gain.as_ref(),
            ColRef::from_slice(&s.dx),
            1.0,
        );
        if !u.iter().all(|v| v.is_finite()) {
            return Err(SolveError::NonFinite {
                what: "control",
                knot: t,
            });
        }
        cost += problem.calc_knot(t, &trial.xs[t], &trial.us[t])?;
        let x_next = &problem.knot_data(t).x_next;
        if close_gaps {
            for (d, g) in s.dx.iter_mut().zip(&ws.knots[t + 1].gap) {
                *d = (alpha - 1.0) * g;
            }
            s.x_tmp.copy_from_slice(x_next);
            problem
                .state_space()
                .state_integrate(&s.x_tmp, &s.dx, &mut trial.xs[t + 1]);
        } else {
            trial.xs[t + 1].copy_from_slice(x_next);
        }
    }
    cost += problem.calc_terminal(&trial.xs[horizon])?;
    Ok(cost + penalty_value(penalty, trial))
}

/// Recomputes the gaps `f̄` of `traj` from the problem's last `calc` at `traj`; returns ‖f̄‖∞.
pub(crate) fn update_gaps<D: Dynamics>(
    problem: &Problem<D>,
    ws: &mut Workspace,
    traj: &Trajectory,
) -> f64 {
    let space = problem.state_space();
    let horizon = problem.horizon();
    space.state_diff(&traj.xs[0], problem.x0(), &mut ws.knots[0].gap);
    for t in 0..horizon {
        space.state_diff(
            &traj.xs[t + 1],
            &problem.knot_data(t).x_next,
            &mut ws.knots[t + 1].gap,
        );
    }
    let norm = ws
        .knots
        .iter()
        .map(|k| tompc_core::linalg::norm_inf(&k.gap))
        .fold(0.0, f64::max);
    ws.gap_norm = norm;
    norm
}

/// Sets every gap to zero (single shooting, or after a full FDDP step).
pub(crate) fn clear_gaps(ws: &mut Workspace) {
    for k in &mut ws.knots {
        k.gap.fill(0.0);
    }
    ws.gap_norm = 0.0;
}

/// The LQ prediction of the current policy: `δx_0 = f̄_0`, `δu_t = k_t + K_t δx_t`,
/// `δx_{t+1} = f_x δx_t + f_u δu_t + f̄_{t+1}`; writes `out = y + δ` (Euclidean states) and
/// leaves δx in the workspace. No model evaluation, no allocation.
pub(crate) fn linear_rollout<D: Dynamics>(
    problem: &Problem<D>,
    ws: &mut Workspace,
    y: &Trajectory,
    out: &mut Trajectory,
) {
    let horizon = problem.horizon();
    {
        let k0 = &mut ws.knots[0];
        k0.dx.copy_from_slice(&k0.gap);
    }
    for t in 0..horizon {
        let (head, tail) = ws.knots.split_at_mut(t + 1);
        let kw = &head[t];
        let next = &mut tail[0];
        let s = &mut ws.scratch;
        let model = &problem.knot_data(t).model;
        policy_control(&mut s.du, kw);
        for ((o, a), d) in out.xs[t].iter_mut().zip(&y.xs[t]).zip(&kw.dx) {
            *o = a + d;
        }
        for ((o, a), d) in out.us[t].iter_mut().zip(&y.us[t]).zip(&s.du) {
            *o = a + d;
        }
        linear_state_step(&mut next.dx, &next.gap, model, &kw.dx, &s.du);
    }
    for ((o, a), d) in out.xs[horizon]
        .iter_mut()
        .zip(&y.xs[horizon])
        .zip(&ws.knots[horizon].dx)
    {
        *o = a + d;
    }
}
