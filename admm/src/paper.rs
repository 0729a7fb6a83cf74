//! The paper's scheme: each ADMM iteration runs `shooting_iterations` iterations of the
//! shooting solver on the nonlinear problem plus the penalty, then the z-step.

use crate::{Admm, AdmmError, AdmmIteration, AdmmReport, AdmmStatus, AdmmTiming, KktResiduals};
use std::time::Instant;
use tompc_core::qp::QpBackend;
use tompc_core::{Dynamics, Problem, ShootingSettings, ShootingSolver, SolveStatus, Trajectory};

/// What the inexact-ADMM iterations update as they run, and report at their end.
struct PaperRun {
    r: f64,
    s: f64,
    timing: AdmmTiming,
    y_failures: usize,
    z_failures: usize,
    cost: f64,
    kkt: Option<KktResiduals>,
    /// `cost` is the model's (from the stop test), not the shooting cost with the penalty.
    model_cost: bool,
}

impl PaperRun {
    fn new() -> Self {
        Self {
            r: f64::INFINITY,
            s: f64::INFINITY,
            timing: AdmmTiming::default(),
            y_failures: 0,
            z_failures: 0,
            cost: f64::NAN,
            kkt: None,
            model_cost: false,
        }
    }
}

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

    /// The inexact-ADMM loop: y-step and z-step, the paper's stop test, the deadline and ρ
    /// adaptation.
    fn iterate_paper<D: Dynamics>(
        &mut self,
        problem: &mut Problem<D>,
        y: &mut Trajectory,
        deadline: Option<Instant>,
        budget: usize,
        scaled: bool,
        y_step: &ShootingSettings,
    ) -> Result<AdmmReport, AdmmError> {
        let mut run = PaperRun::new();
        let (mut status, mut iterations) = (AdmmStatus::MaxIterations, budget);
        for it in 1..=budget {
            let (y_ok, failed) = self.paper_iteration(problem, y, y_step, it, &mut run)?;
            if run.r <= self.active.primal_tolerance
                && run.s <= self.active.dual_tolerance
                && failed == 0
                && y_ok
            {
                if let Some(stop) = self.paper_stop(problem, y, &mut run)? {
                    (status, iterations) = (stop, it);
                    break;
                }
                // the residuals hold but the plan does not (a row the split missed): go on
            }
            if deadline.is_some_and(|d| Instant::now() >= d) {
                (status, iterations) = (AdmmStatus::Deadline, it);
                break;
            }
            if let Some(f) = self.rho_change(run.r, run.s) {
                self.rescale_rho(f, scaled)?;
            }
        }
        // the model cost (the shooting cost with the penalty taken out)
        let cost = if run.model_cost {
            run.cost
        } else {
            run.cost - self.penalty_value(y)
        };
        Ok(AdmmReport {
            status,
            iterations,
            linearizations: 0,
            primal_residual: run.r,
            dual_residual: run.s,
            rho: self.rho,
            cost,
            y_step_failures: run.y_failures,
            z_step_failures: run.z_failures,
            timing: run.timing,
            kkt: run.kkt,
        })
    }

    /// Iteration `it`: the y-step (shooting iterations on the nonlinear problem plus the
    /// penalty), the z-step and dual update, and its log line. Returns whether the y-step
    /// made progress and the z-step's failures.
    fn paper_iteration<D: Dynamics>(
        &mut self,
        problem: &mut Problem<D>,
        y: &mut Trajectory,
        y_step: &ShootingSettings,
        it: usize,
        run: &mut PaperRun,
    ) -> Result<(bool, usize), AdmmError> {
        self.load_targets();
        let t0 = Instant::now();
        let report = self
            .shooting
            .solve_with(problem, Some(&self.penalty), y, y_step, &mut ())?;
        let t1 = Instant::now();
        let y_ok = report.status != SolveStatus::Stalled;
        run.y_failures += usize::from(!y_ok);
        (run.cost, run.model_cost) = (report.cost, false);
        self.compute_gy(y);
        let (r, s, failed, _) = self.z_steps(1.0);
        run.z_failures += failed;
        (run.r, run.s) = (r, s);
        let t2 = Instant::now();
        run.timing.inner += (t1 - t0).as_secs_f64();
        run.timing.z_step += (t2 - t1).as_secs_f64();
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
        Ok((y_ok, failed))
    }

    /// The paper's stop, once the residuals hold: the model and its certificate at `y`.
    /// `Converged` only if the plan is certified, `QpConverged` if it is feasible, `None`
    /// (go on) otherwise.
    fn paper_stop<D: Dynamics>(
        &mut self,
        problem: &mut Problem<D>,
        y: &Trajectory,
        run: &mut PaperRun,
    ) -> Result<Option<AdmmStatus>, AdmmError> {
        let t3 = Instant::now();
        run.cost = problem.calc(y)?;
        problem.calc_diff(y)?;
        let primal = self.violation(y);
        let k = self.certificate(problem, y, primal);
        run.timing.linearize += t3.elapsed().as_secs_f64();
        run.kkt = Some(k);
        run.model_cost = true;
        let tol = self.active.primal_tolerance;
        Ok(if self.certified(&k) {
            Some(AdmmStatus::Converged)
        } else if k.primal <= tol && k.gap <= tol {
            Some(AdmmStatus::QpConverged)
        } else {
            None
        })
    }

    /// The penalty's value at `y` for its current targets.
    pub(crate) fn penalty_value(&self, y: &Trajectory) -> f64 {
        self.penalty.value(y)
    }
}
