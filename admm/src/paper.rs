//! The paper's scheme: each ADMM iteration runs `shooting_iterations` iterations of the
//! shooting solver on the nonlinear problem plus the penalty, then the z-step.

use crate::{Admm, AdmmError, AdmmIteration, AdmmReport, AdmmStatus, AdmmTiming};
use std::time::Instant;
use tompc_core::qp::QpBackend;
use tompc_core::{Dynamics, Problem, ShootingSettings, ShootingSolver, SolveStatus, Trajectory};

impl<S: ShootingSolver, Q: QpBackend> Admm<S, Q> {
    pub(crate) fn solve_paper<D: Dynamics>(
        &mut self,
        problem: &mut Problem<D>,
        y: &mut Trajectory,
        deadline: Option<Instant>,
    ) -> Result<AdmmReport, AdmmError> {
        // the paper's scheme: one ρ on every row, residuals in the rows' raw units
        for k in self.knots.iter_mut().flatten() {
            k.activate_all();
            k.scale.fill(1.0);
        }
        self.push_rho(false)?;
        let budget = self.active.max_iterations;
        self.inexact_admm(problem, y, deadline, budget, false)
    }

    /// Up to `budget` iterations of inexact ADMM on the nonlinear problem: the paper's scheme
    /// (`scaled = false`: one ρ on every row), or the linearized mode's fallback when its
    /// linearisation cannot make progress (`scaled = true`: its per-row ρ kept).
    pub(crate) fn inexact_admm<D: Dynamics>(
        &mut self,
        problem: &mut Problem<D>,
        y: &mut Trajectory,
        deadline: Option<Instant>,
        budget: usize,
        scaled: bool,
    ) -> Result<AdmmReport, AdmmError> {
        // The y-step must be solved at least as accurately as the ADMM tolerance asks: its
        // gradient near the solution is about ρ·r, so stop it well below (ρ·r_tol)².
        let needed = (0.01 * self.active.primal_tolerance * self.rho.max(1.0)).powi(2);
        let settings = self.shooting.settings();
        let y_step = ShootingSettings {
            max_iterations: self.active.shooting_iterations,
            stop_tolerance: settings.stop_tolerance.min(needed),
            ..*settings
        };
        self.iterate_paper(problem, y, deadline, budget, scaled, &y_step)
    }

    fn iterate_paper<D: Dynamics>(
        &mut self,
        problem: &mut Problem<D>,
        y: &mut Trajectory,
        deadline: Option<Instant>,
        budget: usize,
        scaled: bool,
        y_step: &ShootingSettings,
    ) -> Result<AdmmReport, AdmmError> {
        let (mut r, mut s) = (f64::INFINITY, f64::INFINITY);
        let mut timing = AdmmTiming::default();
        let (mut y_failures, mut z_failures) = (0, 0);
        let mut cost = f64::NAN;
        let (mut kkt, mut model_cost) = (None, false);
        let (mut status, mut iterations) = (AdmmStatus::MaxIterations, budget);
        for it in 1..=budget {
            self.load_targets();
            let t0 = Instant::now();
            let report =
                self.shooting
                    .solve_with(problem, Some(&self.penalty), y, y_step, &mut ())?;
            let t1 = Instant::now();
            let y_ok = report.status != SolveStatus::Stalled;
            y_failures += usize::from(!y_ok);
            (cost, model_cost) = (report.cost, false);
            self.compute_gy(y);
            let (rr, ss, failed, _) = self.z_steps(1.0);
            z_failures += failed;
            let last_failed = failed > 0;
            (r, s) = (rr, ss);
            let t2 = Instant::now();
            timing.inner += (t1 - t0).as_secs_f64();
            timing.z_step += (t2 - t1).as_secs_f64();
            self.record(AdmmIteration {
                iteration: it,
                linearization: 0,
                primal_residual: r,
                dual_residual: s,
                rho: self.rho,
                shooting_cost: report.cost,
                y_step_ok: y_ok,
                z_step_failures: failed,
                y_step_seconds: (t1 - t0).as_secs_f64(),
                z_step_seconds: (t2 - t1).as_secs_f64(),
            });
            if r <= self.active.primal_tolerance
                && s <= self.active.dual_tolerance
                && !last_failed
                && y_ok
            {
                // the paper's stop; `Converged` only if the plan is also certified
                let t3 = Instant::now();
                cost = problem.calc(y)?;
                problem.calc_diff(y)?;
                let primal = self.violation(y);
                let k = self.certificate(problem, y, primal);
                timing.linearize += t3.elapsed().as_secs_f64();
                kkt = Some(k);
                model_cost = true;
                if self.certified(&k) {
                    (status, iterations) = (AdmmStatus::Converged, it);
                    break;
                }
                if k.primal <= self.active.primal_tolerance && k.gap <= self.active.primal_tolerance
                {
                    (status, iterations) = (AdmmStatus::QpConverged, it);
                    break;
                }
                // the residuals hold but the plan does not (a row the split missed): go on
            }
            if deadline.is_some_and(|d| Instant::now() >= d) {
                (status, iterations) = (AdmmStatus::Deadline, it);
                break;
            }
            if let Some(f) = self.rho_change(r, s) {
                self.rescale_rho(f, scaled)?;
            }
        }
        Ok(AdmmReport {
            status,
            iterations,
            linearizations: 0,
            primal_residual: r,
            dual_residual: s,
            rho: self.rho,
            // the model cost (the shooting cost with the penalty taken out)
            cost: if model_cost {
                cost
            } else {
                cost - self.penalty_value(y)
            },
            y_step_failures: y_failures,
            z_step_failures: z_failures,
            timing,
            kkt,
        })
    }

    /// The penalty's value at `y` for its current targets.
    pub(crate) fn penalty_value(&self, y: &Trajectory) -> f64 {
        self.penalty.value(y)
    }
}
