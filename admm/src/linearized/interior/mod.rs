//! The interior-point mode ([`AdmmMode::InteriorPoint`](crate::AdmmMode)): SQP whose QP, the
//! constrained LQ of each linearisation, is solved by a primal-dual interior point that
//! keeps the LQ's stage structure (each Newton step is one Riccati factorisation of the
//! shooting solver's LQ with the barrier's weights, as HPIPM does inside acados). A QP is
//! solved to high accuracy in tens of steps, so the linearisations converge as Newton-type
//! SQP does, with no ADMM tail; then one nonlinear step along the final policy through the
//! linearized mode's filter, and the same KKT certificate.
//!
//! Sets must have a row form (boxes, and polytopes without a cost); a problem whose sets do
//! not (or whose state space is not a vector space) is solved by the linearized mode.

mod newton;
mod rows;

pub(crate) use rows::Rows;

use super::lq::{
    direct_step, lent, linearize_lq, lq_step, refactor_lq, refactor_lq_through, sweep_lq, LqRun,
    LqTrial,
};
use super::{Limits, Run};
use crate::{Admm, AdmmError, AdmmIteration, KktResiduals, SolveReport, Status};
use newton::Phase;
use std::time::Instant;
use tompc_core::kkt::{max_gap, multiple_shooting_stationarity, stationarity};
use tompc_core::qp::QpBackend;
use tompc_core::{Dynamics, Observer, Problem, ShootingSolver, SolveError, Trajectory};

/// Slack floor of a QP's cold start, in row units (rows are scaled to order one).
const START_FLOOR: f64 = 1e-1;
/// Complementarity of a QP's cold start.
const START_MU: f64 = 1e-1;
/// The augmented-Lagrangian weight (row units) of the polish.
const POLISH_RHO: f64 = 1e4;
/// The distance of held rows from their bounds below which the polish stops in any case
/// (rounding of the rows' values).
const POLISH_FLOOR: f64 = 1e-13;
/// Most active-set corrections of one polish.
const POLISH_ROUNDS: usize = 4;
/// Most multiplier updates of one polish round.
const POLISH_STEPS: usize = 40;
/// The largest barrier weight of the step's LQ when the polish failed (a larger one can
/// break the factorisation's positive definiteness by rounding).
const CLEAN_MAX_SIGMA: f64 = 1e10;
/// Sufficient-progress margin of the step's filter.
const FILTER_GAMMA: f64 = 1e-4;
/// Relative cost change that is rounding, not loss.
const COST_NOISE: f64 = 1e-13;
/// The largest violation (row units) a step may leave when it lowers the cost.
const MAX_STEP_VIOLATION: f64 = 1e-1;
/// Slack and multiplier floor of a warm start.
const WARM_FLOOR: f64 = 1e-10;
/// The factor by which a restoration shrinks the fraction of the violation a QP must
/// remove, and by which the next linearisation grows it again.
const RESTORE_FACTOR: f64 = 0.25;
/// Most relaxed QPs of one linearisation (κ down to 4⁻⁴).
const RESTORE_ROUNDS: usize = 4;
/// Fraction of the way to the boundary a step may go.
const TO_BOUNDARY: f64 = 0.995;

/// When the interior point's QP counts as solved.
#[derive(Debug, Clone, Copy)]
struct QpGoal {
    /// Largest average complementarity μ.
    mu: f64,
    /// Largest slack-equation residual (row units).
    primal: f64,
    /// The dual residual must have fallen by this factor (it falls by 1 − α per step).
    dual_factor: f64,
}

impl QpGoal {
    /// Solved: the solution lies μ/λ inside each active bound, which biases the cost by
    /// about μ per bound, so μ is taken well below the tolerances.
    fn solve(qp_tol: f64) -> Self {
        Self {
            mu: (1e-2 * qp_tol).clamp(MU_FLOOR, 1e-12),
            primal: qp_tol,
            dual_factor: 1e-10,
        }
    }

    /// Far enough that the rows with λ > s are the active set, for the polish.
    fn identify(qp_tol: f64) -> Self {
        Self {
            mu: IDENTIFY_MU.max((1e-2 * qp_tol).clamp(MU_FLOOR, 1e-12)),
            primal: qp_tol,
            dual_factor: 1e-4,
        }
    }
}

/// The smallest complementarity a QP is driven to (rounding of the slacks).
const MU_FLOOR: f64 = 1e-15;
/// The complementarity at which the polish is first tried (its active-set corrections cover
/// a guess this early: 15-20 % faster to 1e-4 on the constrained reach than at 1e-7).
const IDENTIFY_MU: f64 = 1e-3;

/// How the QP of one linearisation ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum QpEnd {
    Solved,
    Budget,
    Deadline,
    Stopped,
}

/// What follows a solve's last linearisation.
enum Flow {
    Done,
    /// No step could be taken: inexact ADMM continues.
    FallBack,
}

/// The factorisation of a QP's first Newton step from the rows' slacks and multipliers as
/// they were just started: the barrier's weights, the predictor's targets, the regularisation
/// back at its start (the QP is convex).
fn predictor_factorization<S: ShootingSolver, D: Dynamics>(
    shooting: &mut S,
    rows: &mut Rows,
    problem: &mut Problem<D>,
    y: &Trajectory,
    lq: &mut LqRun,
) -> Result<(), AdmmError> {
    rows.weights(f64::INFINITY)?;
    rows.targets(Phase::Predictor);
    lq.reset_regularization();
    refactor_lq(shooting, &rows.penalty, problem, y, lq)
}

impl<S: ShootingSolver, Q: QpBackend> Admm<S, Q> {
    /// The interior-point mode, or the linearized mode where the sets have no row form.
    pub(crate) fn solve_interior<D: Dynamics>(
        &mut self,
        problem: &mut Problem<D>,
        y: &mut Trajectory,
        deadline: Option<Instant>,
        observer: &mut dyn Observer,
    ) -> Result<SolveReport, AdmmError> {
        let (nx, nu) = (problem.nx(), problem.nu());
        self.relinearize_rows(y)?;
        let rows = if problem.ndx() == nx {
            Rows::prepare(self.interior.take(), &mut self.constraints, nx, nu)?
        } else {
            None
        };
        let Some(mut rows) = rows else {
            return self.solve_linearized(problem, y, deadline, observer);
        };
        rows.has_costates = false;
        rows.relaxation = 1.0;
        rows.restoring = false;
        self.interior = Some(rows);
        let limits = Limits::new(self.active, deadline);
        let mut run = Run::new(observer);
        let flow = self.iterate_interior(problem, y, &limits, &mut run)?;
        self.keep_interior_duals(y)?;
        match flow {
            Flow::Done => Ok(run.report(self.rho)),
            Flow::FallBack => self.fall_back(problem, y, deadline, &mut run),
        }
    }

    /// Linearise, solve the QP, step; until certified or out of budget.
    fn iterate_interior<D: Dynamics>(
        &mut self,
        problem: &mut Problem<D>,
        y: &mut Trajectory,
        limits: &Limits,
        run: &mut Run<'_>,
    ) -> Result<Flow, AdmmError> {
        let tol = limits.tol;
        // the QP is solved well inside the outer tolerances
        let qp_tol = 1e-2 * tol.min(limits.settings.stationarity_tolerance);
        let mut qp_end = QpEnd::Budget;
        loop {
            let warm = qp_end == QpEnd::Solved;
            let resume =
                warm && !run.evaluate && self.interior.as_ref().is_some_and(|r| r.resumable);
            if self.interior_linearize(problem, y, warm, resume, run)? {
                run.status = Status::Converged;
                return Ok(Flow::Done);
            }
            let feasible = qp_end == QpEnd::Solved && run.r_plan <= tol;
            run.status = if feasible {
                Status::QpConverged
            } else {
                Status::MaxIterations
            };
            if run.linearizations > limits.settings.max_linearizations
                || run.used >= limits.settings.max_iterations
            {
                return Ok(Flow::Done);
            }
            if limits.past_deadline() {
                if !feasible {
                    run.status = Status::Deadline;
                }
                return Ok(Flow::Done);
            }
            let resumed = if resume {
                self.resumed_qp(problem, y, limits, run)?
            } else {
                QpEnd::Budget
            };
            if resumed == QpEnd::Stopped {
                run.status = Status::Stopped;
                return Ok(Flow::Done);
            }
            let (taken, end) = if resumed == QpEnd::Solved {
                // the last active set, polished on this linearisation's factorisation, is
                // this QP's solution: no interior-point step was needed
                (self.filter_step(problem, y, limits, run)?, QpEnd::Solved)
            } else {
                if resume {
                    self.interior_warm_start(problem, y, run)?;
                }
                // far enough for the polish to find the active set; the rest only if it fails
                qp_end =
                    self.interior_qp(problem, y, QpGoal::identify(qp_tol), true, limits, run)?;
                if qp_end == QpEnd::Budget && run.r_plan > tol {
                    qp_end = self.restore(problem, y, qp_tol, limits, run)?;
                }
                if qp_end == QpEnd::Stopped {
                    run.status = Status::Stopped;
                    return Ok(Flow::Done);
                }
                self.interior_step(problem, y, qp_tol, qp_end, limits, run)?
            };
            qp_end = end;
            if self.interior.as_ref().is_some_and(|r| r.relaxation < 1.0) {
                run.relaxed += 1;
            }
            if qp_end == QpEnd::Stopped {
                run.status = Status::Stopped;
                return Ok(Flow::Done);
            }
            if !taken {
                run.y_failures += 1;
                if self.interior.as_ref().is_some_and(|r| r.restoring) {
                    // no step lowers the violation further: inexact ADMM from here only
                    // wandered farther from the sets (5-40× the start's violation on
                    // infeasible reaches), so the least-violating point found is returned
                    run.status = Status::Stalled;
                    return Ok(Flow::Done);
                }
                return Ok(Flow::FallBack);
            }
            if qp_end == QpEnd::Deadline || limits.past_deadline() {
                // a plan from a solved QP that holds the sets, or the budget ran out first
                let feasible = qp_end == QpEnd::Solved && run.r_plan <= tol;
                run.status = if feasible {
                    Status::QpConverged
                } else {
                    Status::Deadline
                };
                return Ok(Flow::Done);
            }
            if limits.settings.real_time_iteration && run.r_plan <= tol {
                run.status = Status::QpConverged;
                return Ok(Flow::Done);
            }
        }
    }

    /// A new linearisation at `y`: the rows there, the QP's cold start, the model's
    /// derivatives and the first Newton step's factorisation; then the certificate with the
    /// last QP's multipliers. Returns whether `y` is certified.
    fn interior_linearize<D: Dynamics>(
        &mut self,
        problem: &mut Problem<D>,
        y: &mut Trajectory,
        warm: bool,
        resume: bool,
        run: &mut Run<'_>,
    ) -> Result<bool, AdmmError> {
        run.linearizations += 1;
        let t0 = Instant::now();
        if self.row_linearization.is_some() && run.linearizations > 1 {
            self.relinearize_rows(y)?;
        }
        let Some(rows) = self.interior.as_mut() else {
            return Ok(false);
        };
        rows.fill(&mut self.constraints)?;
        let evaluate = run.evaluate;
        let warm = !evaluate && warm;
        let start = |rows: &mut Rows| {
            if warm {
                rows.warm_start(WARM_FLOOR);
            } else {
                rows.start(START_FLOOR, START_MU);
            }
        };
        rows.measure(y);
        if rows.relaxation < 1.0 {
            // a restoration is under way: ask for more of the violation each linearisation
            rows.relax((rows.relaxation / RESTORE_FACTOR).min(1.0));
        }
        if resume {
            // the factorisation is the polish's, for the last QP's active set
            rows.save_nu();
            rows.polish_resume(POLISH_RHO)?;
            rows.polish_targets();
        } else {
            start(rows);
            rows.weights(f64::INFINITY)?;
            rows.targets(Phase::Predictor);
        }
        run.lq.reset_regularization();
        linearize_lq(
            &mut self.shooting,
            &rows.penalty,
            problem,
            y,
            &mut run.lq,
            evaluate,
        )?;
        if evaluate {
            // a single-shooting evaluation rolled y out: measure the rows again
            rows.measure(y);
            if rows.relaxation < 1.0 {
                rows.relax(rows.relaxation);
            }
            start(rows);
            predictor_factorization(&mut self.shooting, rows, problem, y, &mut run.lq)?;
        }
        if run.cost.is_nan() {
            run.cost = problem.last_cost();
        }
        run.r_plan = rows.violation(y);
        if run.r_plan <= self.active.primal_tolerance {
            // the point holds the sets: the restoration is over, steps follow the rollout
            rows.restoring = false;
        }
        let k = self.interior_certificate(problem, y, run.r_plan);
        run.kkt = Some(k);
        run.timing.linearize += t0.elapsed().as_secs_f64();
        Ok(self.certified(&k))
    }

    /// The QP of the current linearisation by Mehrotra's predictor-corrector, from the
    /// factorisation `interior_linearize` (or the last step) left.
    fn interior_qp<D: Dynamics>(
        &mut self,
        problem: &mut Problem<D>,
        y: &Trajectory,
        goal: QpGoal,
        factorized: bool,
        limits: &Limits,
        run: &mut Run<'_>,
    ) -> Result<QpEnd, AdmmError> {
        let cap = run
            .used
            .saturating_add(limits.settings.max_inner_iterations);
        let mut first = factorized;
        let mut end = QpEnd::Budget;
        while run.used < limits.settings.max_iterations.min(cap) {
            run.used += 1;
            let t1 = Instant::now();
            let Some(rows) = self.interior.as_mut() else {
                return Ok(QpEnd::Budget);
            };
            if !first {
                rows.weights(f64::INFINITY)?;
                rows.targets(Phase::Predictor);
                run.lq.reset_regularization();
                match refactor_lq(&mut self.shooting, &rows.penalty, problem, y, &mut run.lq) {
                    // barrier weights so large that rounding broke positive definiteness:
                    // the QP is as solved as it gets (the polish or capped weights follow)
                    Err(AdmmError::Shooting(SolveError::Diverged(_))) => break,
                    r => r?,
                }
            }
            first = false;
            let mu = rows.mu_after(0.0);
            {
                let (_, ws) = lent(&mut self.shooting)?;
                ws.riccati.linear_rollout(problem, &ws.data);
            }
            self.read_lq_rows(problem)?;
            let Some(rows) = self.interior.as_mut() else {
                return Ok(QpEnd::Budget);
            };
            let alpha_aff = rows.directions(Phase::Predictor);
            let mu_aff = rows.mu_after(alpha_aff);
            let sigma = if mu > 0.0 {
                (mu_aff / mu).powi(3).min(1.0)
            } else {
                0.0
            };
            rows.targets(Phase::Corrector {
                sigma_mu: sigma * mu,
            });
            sweep_lq(&mut self.shooting, &rows.penalty, problem, y)?;
            self.read_lq_rows(problem)?;
            let Some(rows) = self.interior.as_mut() else {
                return Ok(QpEnd::Budget);
            };
            // IPOPT's rule: the fraction to the boundary tends to 1 with μ, so late steps
            // are full and the dual residual (which falls by 1 − α) vanishes
            let tau = (1.0 - mu).clamp(TO_BOUNDARY, 1.0 - 1e-8);
            let alpha = (tau
                * rows.directions(Phase::Corrector {
                    sigma_mu: sigma * mu,
                }))
            .min(1.0);
            rows.step(alpha);
            rows.dual_factor *= 1.0 - alpha;
            let dual_factor = rows.dual_factor;
            let (mu, rp) = (rows.mu_after(0.0), rows.slack_residual());
            run.timing.inner += t1.elapsed().as_secs_f64();
            run.s = mu;
            let line = AdmmIteration {
                iteration: run.used,
                linearization: run.linearizations,
                primal_residual: rp,
                dual_residual: mu,
                rho: sigma,
                shooting_cost: f64::NAN,
                y_step_ok: true,
                z_step_failures: 0,
                y_step_seconds: t1.elapsed().as_secs_f64(),
                z_step_seconds: 0.0,
            };
            if self.record(line, run.observer).is_break() {
                return Ok(QpEnd::Stopped);
            }
            if mu <= goal.mu && rp <= goal.primal && dual_factor <= goal.dual_factor {
                end = QpEnd::Solved;
                break;
            }
            if limits.past_deadline() {
                end = QpEnd::Deadline;
                break;
            }
        }
        if let Some(rows) = self.interior.as_mut() {
            rows.keep_multipliers();
        }
        Ok(end)
    }

    /// The QP of a linearisation whose point violates the sets and whose QP the interior
    /// point did not solve (an infeasible linearisation, e.g. a warm start beyond a torque
    /// bound that the linear model cannot bring back within the speed bounds): solved again
    /// with the violated rows' bounds relaxed toward the point ([`Rows::relax`], κ shrunk
    /// by `RESTORE_FACTOR` each time), so the step lowers the violation as far as this
    /// linearisation allows instead of following an infeasible QP's last iterate.
    fn restore<D: Dynamics>(
        &mut self,
        problem: &mut Problem<D>,
        y: &Trajectory,
        qp_tol: f64,
        limits: &Limits,
        run: &mut Run<'_>,
    ) -> Result<QpEnd, AdmmError> {
        let mut end = QpEnd::Budget;
        for _ in 0..RESTORE_ROUNDS {
            // the solve's own budget ran out (not this QP's): nothing to relax for
            if run.used >= limits.settings.max_iterations {
                break;
            }
            let Some(rows) = self.interior.as_mut() else {
                break;
            };
            rows.restoring = true;
            rows.relax(rows.relaxation * RESTORE_FACTOR);
            rows.start(START_FLOOR, START_MU);
            predictor_factorization(&mut self.shooting, rows, problem, y, &mut run.lq)?;
            end = self.interior_qp(problem, y, QpGoal::identify(qp_tol), true, limits, run)?;
            if end != QpEnd::Budget {
                break;
            }
        }
        Ok(end)
    }

    /// e·δ⁺ of every row from the last linear rollout.
    fn read_lq_rows<D: Dynamics>(&mut self, problem: &Problem<D>) -> Result<(), AdmmError> {
        let horizon = problem.horizon();
        let (_, ws) = lent(&mut self.shooting)?;
        let Some(rows) = self.interior.as_mut() else {
            return Ok(());
        };
        for (t, (k, p)) in rows.knots.iter_mut().zip(&rows.penalty.knots).enumerate() {
            if let (Some(k), Some(p)) = (k.as_mut(), p.as_ref()) {
                let du: &[f64] = if t < horizon { ws.riccati.du(t) } else { &[] };
                p.apply(ws.riccati.dx(t), du, &mut k.ed_plus);
            }
        }
        Ok(())
    }

    /// The nonlinear step along the policy of the QP (polished, or solved to `qp_tol` if
    /// the polish fails), through the filter. Returns whether a step was taken and how the
    /// QP ended.
    fn interior_step<D: Dynamics>(
        &mut self,
        problem: &mut Problem<D>,
        y: &mut Trajectory,
        qp_tol: f64,
        mut qp_end: QpEnd,
        limits: &Limits,
        run: &mut Run<'_>,
    ) -> Result<(bool, QpEnd), AdmmError> {
        let t5 = Instant::now();
        let polished = self.polish(problem, y, limits, run)?;
        run.timing.nonlinear_step += t5.elapsed().as_secs_f64();
        if !polished {
            if qp_end == QpEnd::Solved {
                // the active set was not found yet: finish the QP
                qp_end = self.interior_qp(problem, y, QpGoal::solve(qp_tol), false, limits, run)?;
                if qp_end == QpEnd::Stopped {
                    return Ok((false, qp_end));
                }
            }
            let Some(rows) = self.interior.as_mut() else {
                return Ok((false, qp_end));
            };
            rows.weights(CLEAN_MAX_SIGMA)?;
            rows.targets(Phase::Clean);
            run.lq.reset_regularization();
            refactor_lq(&mut self.shooting, &rows.penalty, problem, y, &mut run.lq)?;
            sweep_lq(&mut self.shooting, &rows.penalty, problem, y)?;
            if qp_end == QpEnd::Budget {
                // neither the polish nor the interior point solved this QP (an infeasible
                // linearisation ends so): the step is the QP's last iterate, and the report
                // counts it
                run.z_failures += 1;
            }
        }
        Ok((self.filter_step(problem, y, limits, run)?, qp_end))
    }

    /// The QP of a linearisation factorised for the last QP's active set
    /// ([`Rows::polish_resume`]): the polish on that factorisation, told to the observer as
    /// one iteration. `Solved` if it settled (then its policy is this QP's solution),
    /// `Budget` if not (ν is restored), `Stopped` if the observer said so.
    fn resumed_qp<D: Dynamics>(
        &mut self,
        problem: &mut Problem<D>,
        y: &Trajectory,
        limits: &Limits,
        run: &mut Run<'_>,
    ) -> Result<QpEnd, AdmmError> {
        run.used += 1;
        let t1 = Instant::now();
        let settled = self.polish_rounds(problem, y, true, limits, run)?;
        run.timing.inner += t1.elapsed().as_secs_f64();
        let line = AdmmIteration {
            iteration: run.used,
            linearization: run.linearizations,
            primal_residual: run.r_plan,
            dual_residual: 0.0,
            rho: POLISH_RHO,
            shooting_cost: f64::NAN,
            y_step_ok: true,
            z_step_failures: 0,
            y_step_seconds: t1.elapsed().as_secs_f64(),
            z_step_seconds: 0.0,
        };
        Ok(if self.record(line, run.observer).is_break() {
            QpEnd::Stopped
        } else if settled {
            QpEnd::Solved
        } else {
            QpEnd::Budget
        })
    }

    /// The interior point's warm start at a linearisation that was factorised for the
    /// polish (whose QP the polish did not settle): the multipliers from the last QP's ν,
    /// the slacks from this linearisation, the barrier's factorisation.
    fn interior_warm_start<D: Dynamics>(
        &mut self,
        problem: &mut Problem<D>,
        y: &Trajectory,
        run: &mut Run<'_>,
    ) -> Result<(), AdmmError> {
        let Some(rows) = self.interior.as_mut() else {
            return Ok(());
        };
        rows.multipliers_from_nu();
        rows.warm_start(WARM_FLOOR);
        predictor_factorization(&mut self.shooting, rows, problem, y, &mut run.lq)
    }

    /// The nonlinear step along the current LQ policy through the filter; returns whether
    /// it was taken.
    fn filter_step<D: Dynamics>(
        &mut self,
        problem: &mut Problem<D>,
        y: &mut Trajectory,
        limits: &Limits,
        run: &mut Run<'_>,
    ) -> Result<bool, AdmmError> {
        let t5 = Instant::now();
        let horizon = problem.horizon();
        let Some(rows) = self.interior.as_mut() else {
            return Ok(false);
        };
        {
            // the QP's costates, for the next linearisation's certificate
            let (_, ws) = lent(&mut self.shooting)?;
            for (t, l) in rows.costates.iter_mut().enumerate().take(horizon + 1) {
                ws.riccati.costate(t, l);
            }
            rows.has_costates = true;
        }
        let v0 = run.r_plan;
        let tol = limits.tol;
        let restoring = rows.restoring;
        // a step is taken unless the current point dominates it (no lower cost and no lower
        // violation, with a margin), as CSQP's filter: a full step that lowers the cost may
        // leave a violation of the linearisation's error, which the next QPs remove
        let mut accept = |trial: LqTrial<'_>| {
            let v = rows.violation(trial.trajectory).max(trial.gap);
            let v_before = v0.max(trial.gap_before);
            // (a converged solve's steps change the cost by rounding only: no loss)
            let noise = COST_NOISE * trial.cost_before.abs();
            v <= v_before.max(tol).max(MAX_STEP_VIOLATION)
                && (v <= (1.0 - FILTER_GAMMA) * v_before
                    || trial.cost <= trial.cost_before - FILTER_GAMMA * v + noise)
        };
        let outcome = if restoring && run.lq.multiple_shooting() {
            direct_step(&mut self.shooting, problem, y, &mut run.lq, &mut accept)?
        } else {
            lq_step(&mut self.shooting, problem, y, &mut run.lq, &mut accept)?
        };
        run.timing.nonlinear_step += t5.elapsed().as_secs_f64();
        if !outcome.accepted {
            return Ok(false);
        }
        run.evaluate = false;
        run.cost = outcome.cost;
        run.r_plan = rows.violation(y);
        Ok(true)
    }

    /// The polish of a solved QP: its active rows held at their bounds by an augmented
    /// Lagrangian on one factorisation, which removes the barrier's bias (the solution lies
    /// on the bounds, not μ/λ inside) and gives multipliers to the last digits (Σ·e·δ of
    /// a large Σ loses them). Leaves that LQ's policy for the step and returns true, or
    /// false when the polished point is not the QP's (then the caller restores the
    /// interior point's).
    fn polish<D: Dynamics>(
        &mut self,
        problem: &mut Problem<D>,
        y: &Trajectory,
        limits: &Limits,
        run: &mut Run<'_>,
    ) -> Result<bool, AdmmError> {
        let Some(rows) = self.interior.as_mut() else {
            return Ok(false);
        };
        rows.save_nu();
        if rows.polish_start(POLISH_RHO)? == 0 {
            rows.restore_nu();
            rows.resumable = false;
            return Ok(false);
        }
        self.polish_rounds(problem, y, false, limits, run)
    }

    /// The polish's rounds from the rows' held set (ν saved): multiplier updates on one
    /// factorisation per round (the first one already made if `factorized`), then the
    /// active-set correction. Returns whether it settled; then the LQ's policy is the
    /// polished one and the held set is kept for the next linearisation.
    fn polish_rounds<D: Dynamics>(
        &mut self,
        problem: &mut Problem<D>,
        y: &Trajectory,
        factorized: bool,
        limits: &Limits,
        run: &mut Run<'_>,
    ) -> Result<bool, AdmmError> {
        let mut first = factorized;
        // after an active-set correction only the knots up to the last changed one are
        // factorised again
        let mut through = None;
        // the held rows on their bounds, and ν settled well inside the stationarity tolerance
        // (each update moves ν by ρ times the rows' distance from their bounds)
        let goal =
            (1e-3 * limits.tol).min(1e-3 * limits.settings.stationarity_tolerance / POLISH_RHO);
        let mut settled = false;
        'rounds: for _ in 0..POLISH_ROUNDS {
            if !first {
                let refactored = match (through, self.interior.as_ref()) {
                    (Some(t), Some(rows)) => refactor_lq_through(
                        &mut self.shooting,
                        &rows.penalty,
                        problem,
                        y,
                        &mut run.lq,
                        t,
                    ),
                    _ => {
                        run.lq.reset_regularization();
                        self.refactor_rows(problem, y, run)
                    }
                };
                match refactored {
                    Err(AdmmError::Shooting(SolveError::Diverged(_))) => break,
                    r => r?,
                }
            }
            first = false;
            let mut worst = f64::INFINITY;
            for _ in 0..POLISH_STEPS {
                if let Some(rows) = self.interior.as_mut() {
                    rows.polish_targets();
                }
                self.sweep_rows(problem, y)?;
                let Some(rows) = self.interior.as_mut() else {
                    break 'rounds;
                };
                worst = rows.polish_update();
                if worst <= goal {
                    break;
                }
            }
            let Some(rows) = self.interior.as_mut() else {
                break;
            };
            // rounding of the rows' values bounds what the updates can reach
            if !(worst <= goal.max(POLISH_FLOOR)) {
                break;
            }
            // a held row pulling the wrong way beyond rounding is freed
            let dual_tol = 1e-9 * rows.largest_multiplier().max(1.0);
            let (changed, last) = rows.polish_correct(POLISH_RHO, 0.0, dual_tol)?;
            if changed == 0 {
                settled = true;
                break;
            }
            through = Some(last);
        }
        let Some(rows) = self.interior.as_mut() else {
            return Ok(false);
        };
        if !settled {
            rows.restore_nu();
            rows.resumable = false;
            return Ok(false);
        }
        rows.polish_clean_signs();
        rows.polish_record();
        // the policy for the final multipliers
        rows.polish_targets();
        self.sweep_rows(problem, y)?;
        Ok(true)
    }

    /// Re-factorises the LQ with the rows' current weights.
    fn refactor_rows<D: Dynamics>(
        &mut self,
        problem: &mut Problem<D>,
        y: &Trajectory,
        run: &mut Run<'_>,
    ) -> Result<(), AdmmError> {
        if let Some(rows) = self.interior.as_ref() {
            refactor_lq(&mut self.shooting, &rows.penalty, problem, y, &mut run.lq)?;
        }
        Ok(())
    }

    /// Solves the factorised LQ for the rows' current targets and reads e·δ⁺.
    fn sweep_rows<D: Dynamics>(
        &mut self,
        problem: &Problem<D>,
        y: &Trajectory,
    ) -> Result<(), AdmmError> {
        if let Some(rows) = self.interior.as_ref() {
            sweep_lq(&mut self.shooting, &rows.penalty, problem, y)?;
        }
        self.read_lq_rows(problem)
    }

    /// KKT residuals of `y` (the problem's derivatives at `y`) with the last QP's
    /// multipliers on the rows.
    fn interior_certificate<D: Dynamics>(
        &mut self,
        problem: &Problem<D>,
        y: &Trajectory,
        primal: f64,
    ) -> KktResiduals {
        let Some(rows) = self.interior.as_ref() else {
            return KktResiduals {
                stationarity: f64::INFINITY,
                primal,
                gap: f64::INFINITY,
                complementarity: 0.0,
                active_rows: 0,
            };
        };
        let (knots, penalty) = (&rows.knots, &rows.penalty);
        let add = |t: usize, gx: &mut [f64], gu: &mut [f64]| {
            if let (Some(k), Some(p)) = (knots[t].as_ref(), penalty.knots[t].as_ref()) {
                p.add_transpose(&k.nu, gx, gu);
            }
        };
        // with the last QP's costates, CSQP's measure: each knot's residual on its own (the
        // reduced gradient's adjoint recursion amplifies the multipliers' rounding by ‖f_x‖
        // per knot, a floor of 1e-5 at T = 40 on the constrained reach)
        let stat = if rows.has_costates {
            multiple_shooting_stationarity(problem, &mut self.kkt_scratch, &rows.costates, add)
        } else {
            stationarity(problem, &mut self.kkt_scratch, add)
        };
        let gap = max_gap(problem, y, &mut self.kkt_scratch);
        let largest = knots
            .iter()
            .flatten()
            .flat_map(|k| k.nu.iter())
            .fold(0.0f64, |a, v| a.max(v.abs()));
        let threshold = crate::certificate::active_threshold(largest);
        let (mut complementarity, mut active_rows) = (0.0f64, 0usize);
        for k in knots.iter().flatten() {
            for r in 0..k.len() {
                let v = k.gy[r];
                let l = k.nu[r];
                // the distance to the bound the multiplier pushes against
                let slack = if l > 0.0 {
                    k.set_hi[r] - v
                } else {
                    v - k.set_lo[r]
                };
                if l != 0.0 && slack.is_finite() {
                    complementarity = complementarity.max(l.abs() * slack.abs());
                }
                active_rows += usize::from(l.abs() > threshold);
            }
        }
        KktResiduals {
            stationarity: stat,
            primal,
            gap,
            complementarity,
            active_rows,
        }
    }

    /// The rows' multipliers in each set's own row space, as the ADMM keeps them (z = G y
    /// projected, w = λ/ρ), so the solution reads them and a later solve in another mode
    /// starts from them.
    fn keep_interior_duals(&mut self, y: &Trajectory) -> Result<(), AdmmError> {
        for k in self.knots.iter_mut().flatten() {
            k.activate_all();
        }
        self.push_rho(true)?;
        self.compute_gy(y);
        let Some(rows) = self.interior.as_ref() else {
            return Ok(());
        };
        for (t, (k, c)) in self
            .knots
            .iter_mut()
            .zip(self.constraints.iter_mut())
            .enumerate()
        {
            let (Some(k), Some(c)) = (k.as_mut(), c.as_mut()) else {
                continue;
            };
            rows.set_multipliers(t, c, &mut k.lambda);
            if c.set.has_closed_form() {
                c.set.project(&k.gy, &k.rho, &mut k.z);
            } else {
                k.z.copy_from_slice(&k.gy);
            }
            for ((w, l), r) in k.w.iter_mut().zip(&k.lambda).zip(&k.rho) {
                *w = if *r > 0.0 { l / r } else { 0.0 };
            }
        }
        Ok(())
    }
}
