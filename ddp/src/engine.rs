//! The iteration loop shared by the three solvers: evaluate, differentiate, backward pass with
//! Levenberg-Marquardt regularisation, expected-decrease model, line search, bookkeeping.

use crate::backward::{backward_pass, BackwardFailure};
use crate::forward::{clear_gaps, expected_change, trial_rollout, update_gaps};
use crate::workspace::{check_penalty, penalty_value, Workspace};
use tompc_core::{
    Dynamics, IterationLog, Penalty, Problem, SecondOrderScratch, ShootingSettings, SolveError,
    SolveReport, SolveStatus, Trajectory,
};

/// Which variant of the machinery runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Variant {
    /// Gauss-Newton, single shooting.
    Ilqr,
    /// iLQR plus the second-order dynamics contraction.
    Ddp,
    /// Feasibility-driven DDP: multiple shooting, gaps carried and closed.
    Fddp,
}

/// A predicted change below this magnitude counts as zero (accept any step): the iterate is
/// already stationary to machine precision.
const TINY_CHANGE: f64 = 1e-12;

/// Solver state: settings, workspace, log.
pub(crate) struct Engine {
    pub variant: Variant,
    pub settings: ShootingSettings,
    pub log: Vec<IterationLog>,
    ws: Workspace,
    second_order: SecondOrderScratch,
}

impl Engine {
    pub fn new(variant: Variant, settings: ShootingSettings) -> Self {
        Self {
            variant,
            settings,
            log: Vec::new(),
            ws: Workspace::empty(),
            second_order: SecondOrderScratch::default(),
        }
    }

    /// Evaluates every knot at `traj` (no rollout); cost with penalty.
    fn evaluate<D: Dynamics>(
        problem: &mut Problem<D>,
        penalty: Option<&Penalty>,
        traj: &Trajectory,
    ) -> Result<f64, SolveError> {
        Ok(problem.calc(traj)? + penalty_value(penalty, traj))
    }

    pub fn solve<D: Dynamics>(
        &mut self,
        problem: &mut Problem<D>,
        penalty: Option<&Penalty>,
        warm: &mut Trajectory,
    ) -> Result<SolveReport, SolveError> {
        let s = self.settings.clone();
        s.validate()?;
        problem.check_trajectory(warm, "warm start")?;
        check_penalty(problem, penalty)?;
        self.ws.ensure(problem);
        self.log.clear();
        self.log.reserve(s.max_iterations);
        problem.set_parallel(s.parallel);
        let multiple_shooting = self.variant == Variant::Fddp;

        let mut cost = if multiple_shooting {
            let c = Self::evaluate(problem, penalty, warm)?;
            update_gaps(problem, &mut self.ws, warm);
            c
        } else {
            // Single shooting: the states follow from x0 and the controls.
            self.ws.trial.copy_from(warm);
            let c = problem.rollout(&mut self.ws.trial)?;
            warm.copy_from(&self.ws.trial);
            clear_gaps(&mut self.ws);
            c + penalty_value(penalty, warm)
        };

        let mut reg = s.reg_init;
        let mut stop = f64::INFINITY;
        let mut iterations = 0;
        let report = |status, iterations, cost, gap, stop| SolveReport {
            status,
            iterations,
            cost,
            gap,
            stop,
        };
        while iterations < s.max_iterations {
            problem.calc_diff(warm)?;
            self.ws.load_models(problem, penalty, warm);
            stop = loop {
                let so = (self.variant == Variant::Ddp).then_some(&mut self.second_order);
                match backward_pass(problem, &mut self.ws, warm, reg, so) {
                    Ok(stop) => break stop,
                    Err(BackwardFailure::Model(e)) => return Err(e),
                    Err(BackwardFailure::NotPositiveDefinite) => {
                        reg = (reg * s.reg_factor).max(s.reg_restart);
                        if reg > s.reg_max {
                            return Err(SolveError::Diverged(format!(
                                "Quu not positive definite even with regularisation {:.1e}",
                                s.reg_max
                            )));
                        }
                    }
                }
            };
            if !stop.is_finite() {
                return Err(SolveError::Diverged(
                    "non-finite gradient in backward pass".into(),
                ));
            }
            if stop <= s.stop_tolerance && self.ws.gap_norm <= s.gap_tolerance {
                return Ok(report(
                    SolveStatus::Converged,
                    iterations,
                    cost,
                    self.ws.gap_norm,
                    stop,
                ));
            }
            iterations += 1;

            let (d1, d2) = expected_change(problem, &mut self.ws);
            let mut alpha = 1.0;
            let mut accepted = None;
            let mut last_error = None;
            while alpha >= s.min_step {
                match trial_rollout(
                    problem,
                    penalty,
                    &mut self.ws,
                    warm,
                    alpha,
                    multiple_shooting,
                ) {
                    Ok(cost_try) => {
                        let actual = cost - cost_try;
                        let expected = -(alpha * d1 + 0.5 * alpha * alpha * d2);
                        let ok = if d1.abs() < TINY_CHANGE {
                            cost_try.is_finite()
                        } else if expected >= 0.0 {
                            actual >= s.armijo * expected
                        } else {
                            actual >= s.accept_increase * expected
                        };
                        if ok {
                            accepted = Some((alpha, cost_try, expected));
                            break;
                        }
                    }
                    Err(e @ SolveError::NonFinite { .. }) => last_error = Some(e),
                    Err(e) => return Err(e),
                }
                alpha *= 0.5;
            }

            match accepted {
                Some((alpha, cost_try, expected)) => {
                    warm.copy_from(&self.ws.trial);
                    cost = cost_try;
                    if multiple_shooting && alpha < 1.0 {
                        update_gaps(problem, &mut self.ws, warm);
                    } else {
                        clear_gaps(&mut self.ws);
                    }
                    if alpha > 0.5 {
                        reg = (reg / s.reg_factor).max(s.reg_min);
                    } else if alpha <= 0.01 {
                        reg = (reg * s.reg_factor).max(s.reg_restart);
                    }
                    self.log.push(IterationLog {
                        iteration: iterations,
                        cost,
                        gap: self.ws.gap_norm,
                        stop,
                        expected_decrease: expected,
                        step: alpha,
                        regularization: reg,
                    });
                }
                None => {
                    // The trials overwrote the knot data: evaluate the current point again.
                    match Self::evaluate(problem, penalty, warm) {
                        Ok(_) => {}
                        Err(e) => return Err(e),
                    }
                    reg = (reg * s.reg_factor).max(s.reg_restart);
                    self.log.push(IterationLog {
                        iteration: iterations,
                        cost,
                        gap: self.ws.gap_norm,
                        stop,
                        expected_decrease: 0.0,
                        step: 0.0,
                        regularization: reg,
                    });
                    if reg > s.reg_max {
                        if let Some(e) = last_error {
                            return Err(e);
                        }
                        return Ok(report(
                            SolveStatus::Stalled,
                            iterations,
                            cost,
                            self.ws.gap_norm,
                            stop,
                        ));
                    }
                }
            }
        }
        Ok(report(
            SolveStatus::MaxIterations,
            iterations,
            cost,
            self.ws.gap_norm,
            stop,
        ))
    }
}
