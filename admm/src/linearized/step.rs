//! The nonlinear step of a linearisation: the filter line search, what follows a rejected
//! or an accepted step, and the fallback to inexact ADMM.

use super::lq::{lq_step, LqStep, LqTrial};
use super::{Inner, Limits, Rejected, Run, MIN_REFINE};
use crate::knot::KnotState;
use crate::KnotConstraint;
use crate::{Admm, AdmmError, SolveReport, Status};
use std::time::Instant;
use tompc_core::qp::QpBackend;
use tompc_core::{Dynamics, Penalty, Problem, ShootingSolver, Trajectory};

/// Sufficient-progress margin of the filter line search.
const FILTER_GAMMA: f64 = 1e-4;

/// The filter on (cost, violation) of the nonlinear step: a trial is taken when it lowers
/// the violation (constraints in row units, and FDDP's gaps), or lowers the cost without
/// raising the violation past max(v₀, tolerance, the LQ prediction's).
struct Filter {
    /// Violation of the sets by the current plan.
    v_sets: f64,
    /// The LQ prediction's own violation: an inexact QP solution may leave some, and a step
    /// that only carries it over is no loss.
    v_lin: f64,
    tol: f64,
}

impl Filter {
    /// Whether `trial`, whose violation (sets and gaps) is `v`, is taken.
    fn accepts(&self, trial: &LqTrial<'_>, v: f64) -> bool {
        let v0 = self.v_sets.max(trial.gap_before);
        v <= (1.0 - FILTER_GAMMA) * v0
            || (trial.cost <= trial.cost_before - FILTER_GAMMA * v0
                && v <= v0.max(self.tol).max(1.001 * self.v_lin + self.tol))
    }
}

impl<S: ShootingSolver, Q: QpBackend> Admm<S, Q> {
    /// One nonlinear step along the policy for the final targets, through the filter line
    /// search on (cost, violation) (mim-solvers' CSQP uses a filter of this kind).
    pub(super) fn nonlinear_step<D: Dynamics>(
        &mut self,
        problem: &mut Problem<D>,
        y: &mut Trajectory,
        y_lin: &mut Trajectory,
        limits: &Limits,
        run: &mut Run<'_>,
    ) -> Result<LqStep, AdmmError> {
        let t5 = Instant::now();
        self.load_targets();
        self.lq_solve(problem, y, y_lin)?;
        let filter = Filter {
            v_sets: self.violation(y),
            v_lin: self.violation(y_lin),
            tol: limits.tol,
        };
        let (constraints, penalty, knots, scratch, shooting) = (
            &self.constraints,
            &self.penalty,
            &self.knots,
            &mut self.scratch,
            &mut self.shooting,
        );
        let mut accept = |trial: LqTrial<'_>| {
            let v =
                violation_of(constraints, penalty, knots, trial.trajectory, scratch).max(trial.gap);
            filter.accepts(&trial, v)
        };
        let outcome = lq_step(shooting, problem, y, &mut run.lq, &mut accept)?;
        run.timing.nonlinear_step += t5.elapsed().as_secs_f64();
        Ok(outcome)
    }

    /// The next move after the filter rejected the step from the inner iterations that
    /// ended as `inner`.
    pub(super) fn after_rejection(
        &mut self,
        y: &Trajectory,
        inner: Inner,
        limits: &Limits,
        run: &mut Run<'_>,
    ) -> Rejected {
        let rti = limits.settings.real_time_iteration;
        if matches!(inner, Inner::Budget | Inner::Converged)
            && !rti
            && run.used < limits.settings.max_iterations
            && run.refine > MIN_REFINE
        {
            // the QP was solved too loosely for a step the filter accepts: refine it on the
            // same linearisation
            if inner == Inner::Converged {
                run.refine *= 0.1;
            }
            return Rejected::Resume;
        }
        run.y_failures += 1;
        if rti {
            // MPC: keep the warm start (the last plan, shifted) for this call; the next call
            // linearises afresh
            self.compute_gy(y);
            run.r_plan = self.violation(y);
            run.status = Status::MaxIterations;
            return Rejected::Stop;
        }
        // the linearisation cannot make progress (typically a QP that cannot be met from
        // here): continue with inexact ADMM on the nonlinear problem, which can
        Rejected::FallBack
    }

    /// Bookkeeping of an accepted step: its cost, and the plan's G y and violation.
    pub(super) fn take_step(&mut self, y: &Trajectory, outcome: &LqStep, run: &mut Run) {
        run.evaluate = false;
        run.cost = outcome.cost;
        self.compute_gy(y);
        run.r_plan = self.violation(y);
        run.measured = true;
    }

    /// The status after an accepted step, and whether the solve ends with it.
    pub(super) fn done_after_step(inner: Inner, limits: &Limits, run: &mut Run) -> bool {
        let rti = limits.settings.real_time_iteration;
        // feasible: the plan holds the sets within the tolerance, and the ADMM converged
        // (in a real-time iteration: at least z has settled, dual residual within its
        // tolerance; the consensus may still be closing, the next call continues it)
        let settled = inner == Inner::Converged
            || (rti && run.s <= limits.tol_dual && inner != Inner::Deadline);
        let feasible = settled && run.r_plan <= limits.tol;
        run.status = if feasible {
            Status::QpConverged
        } else {
            Status::MaxIterations
        };
        if feasible && rti {
            return true;
        }
        if inner == Inner::Deadline || limits.past_deadline() {
            if !feasible {
                run.status = Status::Deadline;
            }
            return true;
        }
        run.used >= limits.settings.max_iterations
    }

    /// Ends a linearized solve with inexact-ADMM iterations (the remaining budget) and merges
    /// their report into this solve's.
    pub(super) fn fall_back<D: Dynamics>(
        &mut self,
        problem: &mut Problem<D>,
        y: &mut Trajectory,
        deadline: Option<Instant>,
        run: &mut Run<'_>,
    ) -> Result<SolveReport, AdmmError> {
        let budget = self
            .settings
            .max_iterations
            .saturating_sub(run.used)
            .max(self.active.max_inner_iterations);
        // duals built on a QP that could not be met are no guide: restart them from y, with
        // every row in the split (the inexact iterations have no row window)
        self.compute_gy(y);
        for (k, c) in self.knots.iter_mut().zip(&self.constraints) {
            if let (Some(k), Some(c)) = (k.as_mut(), c.as_ref()) {
                k.activate_all();
                k.w.iter_mut().for_each(|w| *w = 0.0);
                k.v.copy_from_slice(&k.gy);
                if c.set.has_closed_form() {
                    c.set.project(&k.v, &k.rho, &mut k.z);
                } else {
                    k.z.copy_from_slice(&k.gy);
                }
            }
        }
        self.push_rho(true)?;
        let mut rep = self.inexact_admm(problem, y, deadline, budget, true, run.observer)?;
        rep.iterations += run.used;
        rep.linearizations = run.linearizations;
        rep.y_step_failures += run.y_failures;
        rep.z_step_failures += run.z_failures;
        rep.relaxed_qps += run.relaxed;
        rep.timing += run.timing;
        Ok(rep)
    }

    /// The violation of the constraints by `y` (see [`violation_of`]).
    pub(crate) fn violation(&mut self, y: &Trajectory) -> f64 {
        violation_of(
            &self.constraints,
            &self.penalty,
            &self.knots,
            y,
            &mut self.scratch,
        )
    }
}

/// Largest violation of the knot sets by `G y`, row by row in units of the row scale for
/// boxes, of the normalised rows for QP sets (raw set units otherwise). `scratch` holds G y of one knot.
fn violation_of<Q: QpBackend>(
    constraints: &[Option<KnotConstraint>],
    penalty: &Penalty,
    knots: &[Option<KnotState<Q>>],
    y: &Trajectory,
    scratch: &mut Vec<f64>,
) -> f64 {
    let horizon = y.horizon();
    let mut worst = 0.0f64;
    for (t, c) in constraints.iter().enumerate() {
        let (Some(c), Some(p), Some(k)) = (c, penalty.knots[t].as_ref(), knots[t].as_ref()) else {
            continue;
        };
        let m = c.set.dim();
        if scratch.len() < m {
            scratch.resize(m, 0.0);
        }
        let gy = &mut scratch[..m];
        let u: &[f64] = if t < horizon { &y.us[t] } else { &[] };
        p.apply(&y.xs[t], u, gy);
        match c.set.box_bounds() {
            Some((lower, upper)) => {
                for i in 0..m {
                    let v = (lower[i] - gy[i]).max(gy[i] - upper[i]).max(0.0);
                    worst = worst.max(v / k.scale[i]);
                }
            }
            None => worst = worst.max(k.row_violation(gy).unwrap_or_else(|| c.set.violation(gy))),
        }
    }
    worst
}
