//! The linearized mode's LQ subproblem, formed and solved here on the shooting solver's lent
//! buffers ([`ShootingSolver::lq_workspace`], [`tompc_core::lq`]): the linearisation (model
//! evaluation, derivatives, the penalty's terms, the factorisation), re-factorisations after ρ
//! or the split changed, the LQ solve for new targets, and the nonlinear step along the
//! policy.

use super::Run;
use crate::{Admm, AdmmError};
use tompc_core::lq::{LqScheme, LqWorkspace};
use tompc_core::qp::QpBackend;
use tompc_core::{
    Dynamics, Penalty, Problem, ShootingSettings, ShootingSolver, SolveError, Trajectory,
};

/// What one nonlinear step along the LQ policy did ([`lq_step`]).
#[derive(Debug, Clone, Copy)]
pub(super) struct LqStep {
    /// A step length was accepted (otherwise the trajectory is unchanged).
    pub accepted: bool,
    /// Cost (penalty excluded) after the step, or at the unchanged trajectory.
    pub cost: f64,
}

/// One trial point of [`lq_step`]'s line search, for the filter to accept or reject.
#[derive(Debug, Clone, Copy)]
pub(super) struct LqTrial<'a> {
    /// Cost (penalty excluded) at the linearisation point.
    pub cost_before: f64,
    /// Cost (penalty excluded) of the trial.
    pub cost: f64,
    /// ‖gaps‖∞ at the linearisation point (FDDP's dynamic infeasibility; 0 for single
    /// shooting).
    pub gap_before: f64,
    /// ‖gaps‖∞ left by the trial (`(1 − α)·gap_before` for FDDP).
    pub gap: f64,
    /// The trial trajectory (dynamically consistent up to the `(1 − α)` gaps of FDDP).
    pub trajectory: &'a Trajectory,
}

/// The LQ state of one linearized solve (beside the solver's lent buffers).
pub(super) struct LqRun {
    /// The shooting solver's settings and scheme at the last linearisation.
    settings: ShootingSettings,
    scheme: LqScheme,
    /// The regularisation of the current factorisation.
    reg: f64,
    /// The model cost (penalty excluded) at the linearisation point.
    model_cost: f64,
}

impl LqRun {
    pub(super) fn new() -> Self {
        Self {
            settings: ShootingSettings::default(),
            scheme: LqScheme {
                multiple_shooting: false,
                second_order: false,
            },
            reg: 0.0,
            model_cost: f64::NAN,
        }
    }
}

impl LqRun {
    /// The linearisation's scheme closes gaps (multiple shooting): [`direct_step`] applies.
    pub(super) fn multiple_shooting(&self) -> bool {
        self.scheme.multiple_shooting
    }

    /// Drops the regularisation back to the solver's initial value: the interior point's
    /// QP is convex, so a regularisation raised for one factorisation (rounding with large
    /// barrier weights) must not damp the next ones.
    pub(super) fn reset_regularization(&mut self) {
        self.reg = self.settings.reg_init;
    }
}

/// The shooting solver's LQ buffers, or why the linearized mode cannot run on it.
pub(super) fn lent<S: ShootingSolver>(
    shooting: &mut S,
) -> Result<(LqScheme, &mut LqWorkspace), SolveError> {
    let name = shooting.name();
    shooting.lq_workspace().ok_or_else(|| {
        SolveError::Unsupported(format!(
            "the shooting solver `{name}` lends no LQ workspace (ShootingSolver::lq_workspace); \
             use the ADMM's \"paper\" mode with it"
        ))
    })
}

impl<S: ShootingSolver, Q: QpBackend> Admm<S, Q> {
    /// Linearises at `y` and factorises the LQ with the ADMM penalty's terms
    /// ([`linearize_lq`]).
    pub(super) fn lq_linearize<D: Dynamics>(
        &mut self,
        problem: &mut Problem<D>,
        y: &mut Trajectory,
        run: &mut Run<'_>,
    ) -> Result<(), AdmmError> {
        let evaluate = run.evaluate;
        linearize_lq(
            &mut self.shooting,
            &self.penalty,
            problem,
            y,
            &mut run.lq,
            evaluate,
        )
    }

    /// Re-factorises at the same linearisation after the penalty's weights ρ changed.
    pub(super) fn lq_refactor<D: Dynamics>(
        &mut self,
        problem: &mut Problem<D>,
        y: &Trajectory,
        run: &mut Run<'_>,
    ) -> Result<(), AdmmError> {
        refactor_lq(&mut self.shooting, &self.penalty, problem, y, &mut run.lq)
    }

    /// [`Admm::lq_refactor`] when only the penalty of knots ≤ `through` changed (a row entered
    /// the split there): the backward pass restarts at `through`, the later knots keep their
    /// factorisation. The whole pass for the terminal knot, the exact second-order term, or a
    /// factorisation that needs more regularisation.
    pub(super) fn lq_refactor_through<D: Dynamics>(
        &mut self,
        problem: &mut Problem<D>,
        y: &Trajectory,
        through: usize,
        run: &mut Run<'_>,
    ) -> Result<(), AdmmError> {
        refactor_lq_through(
            &mut self.shooting,
            &self.penalty,
            problem,
            y,
            &mut run.lq,
            through,
        )
    }

    /// Solves the factorised LQ for the penalty's current targets (an affine sweep and a
    /// linear rollout, no model evaluation): `out = y ⊕ δ`, the LQ prediction. Returns the
    /// stopping measure Σ‖Q_u‖² at `y`.
    pub(super) fn lq_solve<D: Dynamics>(
        &mut self,
        problem: &Problem<D>,
        y: &Trajectory,
        out: &mut Trajectory,
    ) -> Result<f64, AdmmError> {
        problem
            .check_trajectory(out, "LQ output")
            .map_err(SolveError::from)?;
        let stop = sweep_lq(&mut self.shooting, &self.penalty, problem, y)?;
        let (_, ws) = lent(&mut self.shooting)?;
        ws.riccati
            .integrate_step(problem.state_space(), y, 1.0, out);
        Ok(stop)
    }
}

/// Linearises at `y` and factorises the LQ with `penalty`'s terms. With `evaluate` the model
/// is evaluated first (a single-shooting solver rolls `y` out from x0, FDDP measures its gaps)
/// and the regularisation restarts; otherwise the last accepted step left the problem's data
/// at `y`.
pub(super) fn linearize_lq<S: ShootingSolver, D: Dynamics>(
    shooting: &mut S,
    penalty: &Penalty,
    problem: &mut Problem<D>,
    y: &mut Trajectory,
    lq: &mut LqRun,
    evaluate: bool,
) -> Result<(), AdmmError> {
    let settings = *shooting.settings();
    let (scheme, ws) = lent(shooting)?;
    settings.validate().map_err(SolveError::from)?;
    problem
        .check_trajectory(y, "LQ linearisation point")
        .map_err(SolveError::from)?;
    penalty.check(problem).map_err(SolveError::from)?;
    ws.ensure(problem);
    problem.set_parallel(settings.parallel);
    (lq.settings, lq.scheme) = (settings, scheme);
    if evaluate {
        if scheme.multiple_shooting {
            lq.model_cost = problem.calc(y)?;
            ws.data.measure_gaps(problem, y);
        } else {
            lq.model_cost = problem.rollout(y)?;
            ws.data.clear_gaps();
        }
        lq.reg = settings.reg_init;
    }
    problem.calc_diff(y)?;
    ws.data.load_penalty(problem, penalty, y, usize::MAX);
    ws.factorize(problem, y, scheme, &settings, &mut lq.reg)?;
    Ok(())
}

/// Re-factorises at the same linearisation after `penalty`'s weights changed.
pub(super) fn refactor_lq<S: ShootingSolver, D: Dynamics>(
    shooting: &mut S,
    penalty: &Penalty,
    problem: &mut Problem<D>,
    y: &Trajectory,
    lq: &mut LqRun,
) -> Result<(), AdmmError> {
    let (scheme, ws) = lent(shooting)?;
    penalty.check(problem).map_err(SolveError::from)?;
    ws.data.load_penalty(problem, penalty, y, usize::MAX);
    ws.factorize(problem, y, scheme, &lq.settings, &mut lq.reg)?;
    Ok(())
}

/// [`refactor_lq`] when only `penalty`'s terms of knots ≤ `through` changed since the last
/// factorisation (same regularisation): the backward pass restarts at `through`. The whole
/// pass for the terminal knot, the exact second-order term, or a factorisation that needs more
/// regularisation.
pub(super) fn refactor_lq_through<S: ShootingSolver, D: Dynamics>(
    shooting: &mut S,
    penalty: &Penalty,
    problem: &mut Problem<D>,
    y: &Trajectory,
    lq: &mut LqRun,
    through: usize,
) -> Result<(), AdmmError> {
    let (scheme, ws) = lent(shooting)?;
    penalty.check(problem).map_err(SolveError::from)?;
    if through >= problem.horizon() || scheme.uses_second_order(problem, &lq.settings) {
        return refactor_lq(shooting, penalty, problem, y, lq);
    }
    ws.data.load_penalty(problem, penalty, y, through);
    match ws
        .riccati
        .refactorize_through(problem, &ws.data, lq.reg, through)
    {
        Ok(stop) if stop.is_finite() => Ok(()),
        Ok(_) | Err(_) => refactor_lq(shooting, penalty, problem, y, lq),
    }
}

/// On the last factorisation, the LQ solved for `penalty`'s current targets: an affine sweep
/// and a linear rollout (read by `Riccati::dx`, `Riccati::du`). Returns Σ‖Q_u‖² at `y`.
pub(super) fn sweep_lq<S: ShootingSolver, D: Dynamics>(
    shooting: &mut S,
    penalty: &Penalty,
    problem: &Problem<D>,
    y: &Trajectory,
) -> Result<f64, AdmmError> {
    let (_, ws) = lent(shooting)?;
    ws.data.load_penalty_gradients(problem, penalty, y);
    let stop = ws.riccati.affine_sweep(problem, &ws.data);
    if !stop.is_finite() {
        return Err(SolveError::Diverged("non-finite LQ gradient".into()).into());
    }
    ws.riccati.linear_rollout(problem, &ws.data);
    Ok(stop)
}

/// One nonlinear step from `y` along the policy of the last `Admm::lq_solve`: rollouts
/// with α = 1, ½, … (down to the solver's `min_step`), the first that `accept` takes is
/// kept. FDDP leaves `(1 − α)` of the gaps open.
pub(super) fn lq_step<S: ShootingSolver, D: Dynamics>(
    shooting: &mut S,
    problem: &mut Problem<D>,
    y: &mut Trajectory,
    lq: &mut LqRun,
    accept: &mut dyn FnMut(LqTrial<'_>) -> bool,
) -> Result<LqStep, AdmmError> {
    let (_, ws) = lent(shooting)?;
    let s = lq.settings;
    let multiple_shooting = lq.scheme.multiple_shooting;
    let cost_before = lq.model_cost;
    let mut alpha = 1.0;
    let mut accepted = None;
    while alpha >= s.min_step {
        match ws.riccati.rollout(
            problem,
            &ws.data,
            y,
            alpha,
            multiple_shooting,
            &mut ws.trial,
        ) {
            Ok(cost) => {
                let gap_before = ws.data.gap_norm();
                let trial = LqTrial {
                    cost_before,
                    cost,
                    gap_before,
                    gap: if multiple_shooting {
                        (1.0 - alpha) * gap_before
                    } else {
                        0.0
                    },
                    trajectory: &ws.trial,
                };
                if cost.is_finite() && accept(trial) {
                    accepted = Some((alpha, cost));
                    break;
                }
            }
            // a trial that blew up (non-finite rollout) is a rejected trial
            Err(SolveError::NonFinite { .. }) => {}
            Err(e) => return Err(e.into()),
        }
        alpha *= 0.5;
    }
    match accepted {
        Some((alpha, cost)) => {
            y.copy_from(&ws.trial);
            // a partial FDDP step leaves gaps open; a full one (or single shooting)
            // closes them
            if multiple_shooting && alpha < 1.0 {
                ws.data.measure_gaps(problem, y);
            } else {
                ws.data.clear_gaps();
            }
            lq.reg = s.relaxed_regularization(lq.reg, alpha);
            lq.model_cost = cost;
            Ok(LqStep {
                accepted: true,
                cost,
            })
        }
        None => {
            // no step length taken: the caller decides what to do (the trials overwrote
            // the knots' values, not their derivatives: the LQ is still valid)
            lq.reg = s.raised_regularization(lq.reg);
            Ok(LqStep {
                accepted: false,
                cost: cost_before,
            })
        }
    }
}

/// One step from `y` along the last linear rollout's δ itself, `y ⊕ α δ` for α = 1, ½, …
/// (multiple shooting: the trial's gaps are the linearisation's error, which the next LQ
/// closes), the first that `accept` takes is kept. Unlike [`lq_step`]'s rollout, the
/// feedback does not move the controls: rows linear in (x, u) hold exactly as the QP put
/// them, which a restoration from an infeasible linearisation needs (a torque bound the
/// rollout's feedback would cross).
pub(super) fn direct_step<S: ShootingSolver, D: Dynamics>(
    shooting: &mut S,
    problem: &mut Problem<D>,
    y: &mut Trajectory,
    lq: &mut LqRun,
    accept: &mut dyn FnMut(LqTrial<'_>) -> bool,
) -> Result<LqStep, AdmmError> {
    let (_, ws) = lent(shooting)?;
    let s = lq.settings;
    let cost_before = lq.model_cost;
    let gap_before = ws.data.gap_norm();
    let mut alpha = 1.0;
    let mut accepted = None;
    while alpha >= s.min_step {
        ws.riccati
            .integrate_step(problem.state_space(), y, alpha, &mut ws.trial);
        match problem.calc(&ws.trial) {
            Ok(cost) if cost.is_finite() => {
                // the LQ's gaps become the trial's (measured again at y if none is taken)
                let gap = ws.data.measure_gaps(problem, &ws.trial);
                let candidate = LqTrial {
                    cost_before,
                    cost,
                    gap_before,
                    gap,
                    trajectory: &ws.trial,
                };
                if accept(candidate) {
                    accepted = Some(cost);
                    break;
                }
            }
            Ok(_) | Err(SolveError::NonFinite { .. }) => {}
            Err(e) => return Err(e.into()),
        }
        alpha *= 0.5;
    }
    match accepted {
        Some(cost) => {
            y.copy_from(&ws.trial);
            lq.reg = s.relaxed_regularization(lq.reg, alpha);
            lq.model_cost = cost;
            Ok(LqStep {
                accepted: true,
                cost,
            })
        }
        None => {
            // the trials left the problem's data and the gaps at the last trial: y's again
            lq.model_cost = problem.calc(y)?;
            ws.data.measure_gaps(problem, y);
            lq.reg = s.raised_regularization(lq.reg);
            Ok(LqStep {
                accepted: false,
                cost: cost_before,
            })
        }
    }
}
