//! The linearized mode (SQP / real-time iteration): per linearisation, one model evaluation
//! and factorisation; inner ADMM iterations on the fixed LQ (affine sweep + linear rollout +
//! z-step); then one nonlinear step along the final policy.

use crate::{Admm, AdmmError, AdmmIteration, AdmmReport, AdmmStatus, AdmmTiming};
use std::time::Instant;
use tompc_core::qp::QpBackend;
use tompc_core::{Dynamics, Problem, ShootingSolver, Trajectory};

/// How the inner iterations of one linearisation ended.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Inner {
    Converged,
    Budget,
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

    fn iterate_linearized<D: Dynamics>(
        &mut self,
        problem: &mut Problem<D>,
        y: &mut Trajectory,
        y_lin: &mut Trajectory,
        deadline: Option<Instant>,
    ) -> Result<AdmmReport, AdmmError> {
        let settings = self.settings.clone();
        let (tol, tol_dual) = (settings.primal_tolerance, settings.dual_tolerance);
        let alpha = settings.over_relaxation;
        let mut timing = AdmmTiming::default();
        let (mut y_failures, mut z_failures) = (0, 0);
        let (mut used, mut linearizations) = (0, 0);
        let mut s = f64::INFINITY;
        let mut r_plan = f64::INFINITY;
        let mut cost = f64::NAN;
        let mut status = AdmmStatus::MaxIterations;
        let mut evaluate = true;
        let past = |d: Option<Instant>| d.is_some_and(|d| Instant::now() >= d);

        self.compute_gy(y);
        while linearizations < settings.max_linearizations {
            linearizations += 1;
            // the split: rows of boxes near a bound (or carrying a dual)
            let t0 = Instant::now();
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
            timing.linearize += t0.elapsed().as_secs_f64();

            // inner ADMM iterations on the LQ
            let mut inner = Inner::Budget;
            while used < settings.max_iterations {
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
                self.log.push(AdmmIteration {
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
                    for (k, c) in self.knots.iter_mut().zip(&self.constraints) {
                        if let (Some(k), Some(c)) = (k.as_mut(), c.as_ref()) {
                            k.admit_escaped(c, tol);
                        }
                    }
                    self.push_rho(true)?;
                    self.shooting.lq_refactor(problem, Some(&self.penalty), y)?;
                    timing.refactor += t4.elapsed().as_secs_f64();
                    continue;
                }
                if r <= tol && s <= tol_dual && failed == 0 {
                    inner = Inner::Converged;
                    break;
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
            let step = max_difference(y, y_lin);
            let outcome = self.shooting.lq_step(problem, Some(&self.penalty), y)?;
            timing.nonlinear_step += t5.elapsed().as_secs_f64();
            if outcome.accepted {
                evaluate = false;
            } else {
                y_failures += 1;
                evaluate = true;
            }
            cost = outcome.cost - self.penalty_value(y);
            self.compute_gy(y);
            r_plan = self.plan_residual();

            let feasible = inner == Inner::Converged && r_plan <= tol;
            if feasible && outcome.accepted && step <= settings.step_tolerance {
                status = AdmmStatus::Converged;
                break;
            }
            status = if feasible {
                AdmmStatus::QpConverged
            } else {
                AdmmStatus::MaxIterations
            };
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
        })
    }

    /// max over knots and rows of the plan's distance to z (rows in the split) or to the
    /// set's bounds (rows outside), in row units, from the knots' current `gy`.
    fn plan_residual(&self) -> f64 {
        let mut worst = 0.0f64;
        for (k, c) in self.knots.iter().zip(&self.constraints) {
            let (Some(k), Some(c)) = (k.as_ref(), c.as_ref()) else {
                continue;
            };
            let bounds = c.set.box_bounds();
            for i in 0..k.z.len() {
                let d = if k.active[i] {
                    (k.gy[i] - k.z[i]).abs()
                } else if let Some((lower, upper)) = bounds {
                    (lower[i] - k.gy[i]).max(k.gy[i] - upper[i]).max(0.0)
                } else {
                    0.0
                };
                worst = worst.max(d / k.scale[i]);
            }
        }
        worst
    }
}

/// max |a − b| over every state and control entry.
fn max_difference(a: &Trajectory, b: &Trajectory) -> f64 {
    let xs = a.xs.iter().zip(&b.xs);
    let us = a.us.iter().zip(&b.us);
    xs.chain(us)
        .flat_map(|(p, q)| p.iter().zip(q).map(|(x, y)| (x - y).abs()))
        .fold(0.0, f64::max)
}
