//! The linearized mode (SQP / real-time iteration): per linearisation, one model evaluation
//! and factorisation; inner ADMM iterations on the fixed LQ (affine sweep + linear rollout +
//! z-step); then one nonlinear step along the final policy.

use crate::knot::KnotState;
use crate::KnotConstraint;
use crate::{Admm, AdmmError, AdmmIteration, AdmmReport, AdmmStatus, AdmmTiming};
use std::time::Instant;
use tompc_core::qp::QpBackend;
use tompc_core::{Dynamics, LqTrial, Penalty, Problem, ShootingSolver, Trajectory};

/// Inner iterations over which the primal residual must fall ...
const STALL_WINDOW: usize = 10;
/// ... below this fraction of its value at the window's start, or the inner loop ends
/// (while it is above STALL_FLOOR, in row units, and 100 × the tolerance: a QP that cannot
/// be met leaves r of the order of the rows' scale; slow convergence near the solution is
/// no stall).
const STALL_RATIO: f64 = 0.9;
const STALL_FLOOR: f64 = 1e-3;

/// Most tightening of the inner tolerances (see `refine`).
const MIN_REFINE: f64 = 1e-3;

/// Sufficient-progress margin of the filter line search.
const FILTER_GAMMA: f64 = 1e-4;

/// How the inner iterations of one linearisation ended.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Inner {
    Converged,
    Budget,
    Stalled,
    Deadline,
}

impl<S: ShootingSolver, Q: QpBackend> Admm<S, Q> {
    pub(crate) fn solve_linearized<D: Dynamics>(
        &mut self,
        problem: &mut Problem<D>,
        y: &mut Trajectory,
        deadline: Option<Instant>,
    ) -> Result<AdmmReport, AdmmError> {
        let (nx, nu, horizon) = (problem.nx(), problem.nu(), problem.horizon());
        let mut y_lin = match self.y_lin.take() {
            Some(t) if t.horizon() == horizon && t.xs[0].len() == nx => t,
            _ => Trajectory::zeros(nx, nu, horizon),
        };
        let result = self.iterate_linearized(problem, y, &mut y_lin, deadline);
        self.y_lin = Some(y_lin);
        result
    }

    // Long (about 280 lines) on purpose for now: one outer loop whose exits (the certificate,
    // the real-time stop, a rejected step that resumes the inner loop, the fallback to inexact
    // ADMM) share a dozen running quantities (budget, residuals, filter state, timing). Its
    // named parts (`linearise`, `inner loop`, `nonlinear step`) are the next split.
    fn iterate_linearized<D: Dynamics>(
        &mut self,
        problem: &mut Problem<D>,
        y: &mut Trajectory,
        y_lin: &mut Trajectory,
        deadline: Option<Instant>,
    ) -> Result<AdmmReport, AdmmError> {
        let settings = self.active;
        let (tol, tol_dual) = (settings.primal_tolerance, settings.dual_tolerance);
        let alpha = settings.over_relaxation;
        // a real-time iteration's z sits back_off tolerances inside the boxes: the LQ iterate
        // holds the true bounds once it is within (back_off − 1) tolerances of z
        let inner_tol = if settings.real_time_iteration {
            tol * (settings.back_off - 1.0).max(1.0)
        } else {
            tol
        };
        let mut timing = AdmmTiming::default();
        let (mut y_failures, mut z_failures) = (0, 0);
        let (mut used, mut linearizations) = (0usize, 0usize);
        let mut s = f64::INFINITY;
        let mut r_plan = f64::INFINITY;
        let mut cost = f64::NAN;
        let mut kkt = None;
        let mut status = AdmmStatus::MaxIterations;
        let mut evaluate = true;
        let past = |d: Option<Instant>| d.is_some_and(|d| Instant::now() >= d);

        for (k, c) in self.knots.iter_mut().zip(&self.constraints) {
            if let (Some(k), Some(c)) = (k.as_mut(), c.as_ref()) {
                k.scale.copy_from_slice(&c.row_scale);
            }
        }
        self.compute_gy(y);
        // a step rejected after an inexact inner solve resumes the inner iterations on the same
        // linearisation (y, its derivatives and the factorisation are unchanged)
        let mut resume = false;
        // inner tolerances as a fraction of the outer ones: tightened when a converged QP's
        // step was still rejected (the QP must be solved more accurately than the plan)
        let mut refine = 1.0;
        // the inner dual tolerance as a fraction of the outer one: a plan that is feasible but
        // not yet stationary needs more accurate duals (ADMM's dual residual bounds the QP's
        // stationarity only up to the slow rate of its last iterations)
        let mut dual_refine = 1.0f64;
        // the knots' G y and `r_plan` describe the current y (set after an accepted step; a
        // first linearisation may roll y out, re-linearised rows change G)
        let mut measured = false;
        while resume || linearizations < settings.max_linearizations {
            if !resume {
                linearizations += 1;
                let t0 = Instant::now();
                // nonlinear rows about this linearisation point
                if self.row_linearization.is_some() {
                    self.relinearize_rows(y)?;
                    self.compute_gy(y);
                    measured = false;
                }
                // the split: rows of boxes near a bound (or carrying a dual)
                for (k, c) in self.knots.iter_mut().zip(&self.constraints) {
                    if let (Some(k), Some(c)) = (k.as_mut(), c.as_ref()) {
                        if settings.row_window.is_finite() {
                            k.choose_rows(c, settings.row_window);
                        } else {
                            k.activate_all();
                        }
                    }
                }
                self.push_rho(true)?;
                self.load_targets();
                self.shooting
                    .lq_linearize(problem, Some(&self.penalty), y, evaluate)?;
                // the certificate at the linearisation point, with the duals so far (the model
                // and its derivatives are at y now): a certified plan needs no further work
                if cost.is_nan() {
                    cost = problem.last_cost();
                }
                if !measured {
                    self.compute_gy(y);
                    r_plan = self.violation(y);
                }
                let k = self.certificate(problem, y, r_plan);
                kkt = Some(k);
                timing.linearize += t0.elapsed().as_secs_f64();
                if self.certified(&k) {
                    status = AdmmStatus::Converged;
                    break;
                }
                if k.primal <= tol && k.gap <= tol {
                    let f = settings.stationarity_tolerance / k.stationarity;
                    dual_refine = f.clamp(MIN_REFINE, 1.0);
                }
            }
            resume = false;
            // the inner iterations write G y_lin into the knots
            measured = false;

            // inner ADMM iterations on the LQ
            let mut inner = Inner::Budget;
            let cap = used.saturating_add(settings.max_inner_iterations);
            // r at the start of the current window of STALL_WINDOW iterations
            let (mut window_start, mut window_r) = (used, f64::INFINITY);
            while used < settings.max_iterations.min(cap) {
                used += 1;
                let t1 = Instant::now();
                self.load_targets();
                let stop = self
                    .shooting
                    .lq_solve(problem, Some(&self.penalty), y, y_lin)?;
                let t2 = Instant::now();
                self.compute_gy(y_lin);
                let (rr, ss, failed, escaped) = self.z_steps(alpha);
                let t3 = Instant::now();
                let r = rr;
                s = ss;
                z_failures += failed;
                timing.inner += (t2 - t1).as_secs_f64();
                timing.z_step += (t3 - t2).as_secs_f64();
                self.record(AdmmIteration {
                    iteration: used,
                    linearization: linearizations,
                    primal_residual: r,
                    dual_residual: s,
                    rho: self.rho,
                    shooting_cost: stop,
                    y_step_ok: true,
                    z_step_failures: failed,
                    y_step_seconds: (t2 - t1).as_secs_f64(),
                    z_step_seconds: (t3 - t2).as_secs_f64(),
                });
                if escaped {
                    // a row outside the split left its bound: bring it in, re-factorise
                    let t4 = Instant::now();
                    // only the knots up to the last one a row entered need a new factorisation
                    let mut through = 0;
                    for (t, (k, c)) in self.knots.iter_mut().zip(&self.constraints).enumerate() {
                        if let (Some(k), Some(c)) = (k.as_mut(), c.as_ref()) {
                            if k.admit_escaped(c, tol) {
                                through = t;
                            }
                        }
                    }
                    self.push_rho(true)?;
                    self.shooting
                        .lq_refactor_through(problem, Some(&self.penalty), y, through)?;
                    timing.refactor += t4.elapsed().as_secs_f64();
                    continue;
                }
                if r <= refine * inner_tol && s <= refine * dual_refine * tol_dual && failed == 0 {
                    inner = Inner::Converged;
                    break;
                }
                // A linearisation whose QP cannot be met (r stalls: e.g. linearised dynamics
                // that cannot bring a violated state back within the horizon) would only
                // inflate the duals: take the nonlinear step and re-linearise instead.
                if used - window_start >= STALL_WINDOW {
                    if r > STALL_RATIO * window_r && r > STALL_FLOOR.max(100.0 * tol) {
                        inner = Inner::Stalled;
                        break;
                    }
                    (window_start, window_r) = (used, r);
                }
                if past(deadline) {
                    inner = Inner::Deadline;
                    break;
                }
                if let Some(f) = self.rho_change(r, s) {
                    let t4 = Instant::now();
                    self.rescale_rho(f, true)?;
                    self.shooting.lq_refactor(problem, Some(&self.penalty), y)?;
                    timing.refactor += t4.elapsed().as_secs_f64();
                }
            }

            // one nonlinear step along the policy for the final targets
            let t5 = Instant::now();
            self.load_targets();
            self.shooting
                .lq_solve(problem, Some(&self.penalty), y, y_lin)?;
            // filter line search on (cost, violation): a trial is taken when it lowers the
            // violation (constraints in row units, and FDDP's gaps), or lowers the cost
            // without raising the violation past max(v₀, tolerance, the LQ prediction's)
            // (mim-solvers' CSQP uses a filter of this kind)
            let v_sets = self.violation(y);
            // the LQ prediction's own violation: an inexact QP solution may leave some, and a
            // step that only carries it over is no loss
            let v_lin = self.violation(y_lin);
            let outcome = {
                let (constraints, penalty, knots, scratch) = (
                    &self.constraints,
                    &self.penalty,
                    &self.knots,
                    &mut self.scratch,
                );
                let mut accept = |trial: LqTrial<'_>| {
                    let v0 = v_sets.max(trial.gap_before);
                    let v = violation_of(constraints, penalty, knots, trial.trajectory, scratch)
                        .max(trial.gap);
                    v <= (1.0 - FILTER_GAMMA) * v0
                        || (trial.cost <= trial.cost_before - FILTER_GAMMA * v0
                            && v <= v0.max(tol).max(1.001 * v_lin + tol))
                };
                self.shooting.lq_step(problem, y, &mut accept)?
            };
            timing.nonlinear_step += t5.elapsed().as_secs_f64();
            if !outcome.accepted {
                if matches!(inner, Inner::Budget | Inner::Converged)
                    && !settings.real_time_iteration
                    && used < settings.max_iterations
                    && refine > MIN_REFINE
                {
                    // the QP was solved too loosely for a step the filter accepts: refine it
                    // on the same linearisation
                    if inner == Inner::Converged {
                        refine *= 0.1;
                    }
                    resume = true;
                    continue;
                }
                y_failures += 1;
                if settings.real_time_iteration {
                    // MPC: keep the warm start (the last plan, shifted) for this call; the
                    // next call linearises afresh
                    self.compute_gy(y);
                    r_plan = self.violation(y);
                    status = AdmmStatus::MaxIterations;
                    break;
                }
                // the linearisation cannot make progress (typically a QP that cannot be met
                // from here): continue with inexact ADMM on the nonlinear problem, which can
                return self.fall_back(
                    problem,
                    y,
                    deadline,
                    used,
                    linearizations,
                    y_failures,
                    z_failures,
                    timing,
                );
            }
            evaluate = false;
            cost = outcome.cost;
            self.compute_gy(y);
            r_plan = self.violation(y);
            measured = true;

            // feasible: the plan holds the sets within the tolerance, and the ADMM converged
            // (in a real-time iteration: at least z has settled, dual residual within its
            // tolerance; the consensus may still be closing, the next call continues it)
            let settled = inner == Inner::Converged
                || (settings.real_time_iteration && s <= tol_dual && inner != Inner::Deadline);
            let feasible = settled && r_plan <= tol;
            status = if feasible {
                AdmmStatus::QpConverged
            } else {
                AdmmStatus::MaxIterations
            };
            if feasible && settings.real_time_iteration {
                break;
            }
            if inner == Inner::Deadline || past(deadline) {
                if !feasible {
                    status = AdmmStatus::Deadline;
                }
                break;
            }
            if used >= settings.max_iterations {
                break;
            }
        }
        Ok(AdmmReport {
            status,
            iterations: used,
            linearizations,
            primal_residual: r_plan,
            dual_residual: s,
            rho: self.rho,
            cost,
            y_step_failures: y_failures,
            z_step_failures: z_failures,
            timing,
            kkt,
        })
    }

    /// Ends a linearized solve with inexact-ADMM iterations (the remaining budget) and merges
    /// their report into this solve's.
    #[allow(clippy::too_many_arguments)]
    fn fall_back<D: Dynamics>(
        &mut self,
        problem: &mut Problem<D>,
        y: &mut Trajectory,
        deadline: Option<Instant>,
        used: usize,
        linearizations: usize,
        y_failures: usize,
        z_failures: usize,
        timing: AdmmTiming,
    ) -> Result<AdmmReport, AdmmError> {
        let budget = self
            .settings
            .max_iterations
            .saturating_sub(used)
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
        let mut rep = self.inexact_admm(problem, y, deadline, budget, true)?;
        rep.iterations += used;
        rep.linearizations = linearizations;
        rep.y_step_failures += y_failures;
        rep.z_step_failures += z_failures;
        rep.timing += timing;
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
/// boxes (raw set units otherwise). `scratch` holds G y of one knot.
fn violation_of<Q>(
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
            None => worst = worst.max(c.set.violation(gy)),
        }
    }
    worst
}
