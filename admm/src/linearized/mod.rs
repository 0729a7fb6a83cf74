//! The linearized mode (SQP / real-time iteration): per linearisation, one model evaluation
//! and factorisation; inner ADMM iterations on the fixed LQ (affine sweep + linear rollout +
//! z-step); then one nonlinear step along the final policy. The LQ is formed and solved here
//! (`lq.rs`) on the shooting solver's lent buffers.

mod inner;
pub(crate) mod interior;
mod lq;
mod step;

use crate::{Admm, AdmmError, AdmmSettings, KktResiduals, SolveReport, SolveTiming, Status};
use std::time::Instant;
use tompc_core::qp::QpBackend;
use tompc_core::{Dynamics, Observer, Problem, ShootingSolver, Trajectory};

/// Most tightening of the inner tolerances (see `refine`).
const MIN_REFINE: f64 = 1e-3;

/// How the inner iterations of one linearisation ended.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Inner {
    Converged,
    Budget,
    Stalled,
    Deadline,
    /// The observer stopped the solve.
    Stopped,
}

/// What a solve does after the filter rejected the nonlinear step.
enum Rejected {
    /// Solve the same QP more accurately and try the step again.
    Resume,
    /// End this call (a real-time iteration keeps its warm start).
    Stop,
    /// Hand the remaining budget to inexact ADMM on the nonlinear problem.
    FallBack,
}

/// What one linearized solve keeps fixed: its settings, tolerances and deadline.
struct Limits {
    settings: AdmmSettings,
    tol: f64,
    tol_dual: f64,
    alpha: f64,
    /// Primal tolerance of the inner iterations.
    inner_tol: f64,
    deadline: Option<Instant>,
}

impl Limits {
    fn new(settings: AdmmSettings, deadline: Option<Instant>) -> Self {
        let tol = settings.primal_tolerance;
        // a real-time iteration's z sits back_off tolerances inside the boxes: the LQ iterate
        // holds the true bounds once it is within (back_off − 1) tolerances of z
        let inner_tol = if settings.real_time_iteration {
            tol * (settings.back_off - 1.0).max(1.0)
        } else {
            tol
        };
        Self {
            settings,
            tol,
            tol_dual: settings.dual_tolerance,
            alpha: settings.over_relaxation,
            inner_tol,
            deadline,
        }
    }

    fn past_deadline(&self) -> bool {
        self.deadline.is_some_and(|d| Instant::now() >= d)
    }
}

/// What the phases of one linearized solve update as it runs, and report at its end.
struct Run<'o> {
    /// Told about every inner iteration; may stop the solve.
    observer: &'o mut dyn Observer,
    timing: SolveTiming,
    y_failures: usize,
    z_failures: usize,
    /// QPs solved with relaxed bounds (the interior point's restoration).
    relaxed: usize,
    /// ADMM iterations used so far (over every linearisation).
    used: usize,
    linearizations: usize,
    /// Dual residual of the last inner iteration.
    s: f64,
    /// Stopping measure Σ‖Q_u‖² of the last LQ re-solve.
    stop: f64,
    /// Violation of the sets by the current plan.
    r_plan: f64,
    cost: f64,
    kkt: Option<KktResiduals>,
    status: Status,
    /// The next linearisation evaluates the model afresh (no accepted step left it current).
    evaluate: bool,
    /// Inner tolerances as a fraction of the outer ones: tightened when a converged QP's
    /// step was still rejected (the QP must be solved more accurately than the plan).
    refine: f64,
    /// The inner dual tolerance as a fraction of the outer one: a plan that is feasible but
    /// not yet stationary needs more accurate duals (ADMM's dual residual bounds the QP's
    /// stationarity only up to the slow rate of its last iterations).
    dual_refine: f64,
    /// The knots' G y and `r_plan` describe the current y (set after an accepted step; a
    /// first linearisation may roll y out, re-linearised rows change G).
    measured: bool,
    /// The LQ's regularisation, model cost and the solver's settings at the linearisation.
    lq: lq::LqRun,
}

impl<'o> Run<'o> {
    fn new(observer: &'o mut dyn Observer) -> Self {
        Self {
            observer,
            timing: SolveTiming::default(),
            y_failures: 0,
            z_failures: 0,
            relaxed: 0,
            used: 0,
            linearizations: 0,
            s: f64::INFINITY,
            stop: f64::NAN,
            r_plan: f64::INFINITY,
            cost: f64::NAN,
            kkt: None,
            status: Status::MaxIterations,
            evaluate: true,
            refine: 1.0,
            dual_refine: 1.0,
            measured: false,
            lq: lq::LqRun::new(),
        }
    }

    fn report(&self, rho: f64) -> SolveReport {
        SolveReport {
            linearizations: self.linearizations,
            primal_residual: self.r_plan,
            dual_residual: self.s,
            rho,
            cost: self.cost,
            gap: self.kkt.map_or(f64::NAN, |k| k.gap),
            stop: self.stop,
            y_step_failures: self.y_failures,
            z_step_failures: self.z_failures,
            relaxed_qps: self.relaxed,
            timing: self.timing,
            kkt: self.kkt,
            ..SolveReport::new(self.status, self.used)
        }
    }
}

impl<S: ShootingSolver, Q: QpBackend> Admm<S, Q> {
    pub(crate) fn solve_linearized<D: Dynamics>(
        &mut self,
        problem: &mut Problem<D>,
        y: &mut Trajectory,
        deadline: Option<Instant>,
        observer: &mut dyn Observer,
    ) -> Result<SolveReport, AdmmError> {
        let (nx, nu, horizon) = (problem.nx(), problem.nu(), problem.horizon());
        let mut y_lin = match self.y_lin.take() {
            Some(t) if t.horizon() == horizon && t.xs[0].len() == nx => t,
            _ => Trajectory::zeros(nx, nu, horizon),
        };
        let result = self.iterate_linearized(problem, y, &mut y_lin, deadline, observer);
        self.y_lin = Some(y_lin);
        result
    }

    /// The outer loop: linearise (unless resuming), inner ADMM iterations on the LQ, one
    /// nonlinear step, then the status decision.
    fn iterate_linearized<D: Dynamics>(
        &mut self,
        problem: &mut Problem<D>,
        y: &mut Trajectory,
        y_lin: &mut Trajectory,
        deadline: Option<Instant>,
        observer: &mut dyn Observer,
    ) -> Result<SolveReport, AdmmError> {
        let limits = Limits::new(self.active, deadline);
        let mut run = Run::new(observer);
        for (k, c) in self.knots.iter_mut().zip(&self.constraints) {
            if let (Some(k), Some(c)) = (k.as_mut(), c.as_ref()) {
                k.scale.copy_from_slice(&c.row_scale);
                k.refresh_rows(c);
            }
        }
        self.compute_gy(y);
        // a step rejected after an inexact inner solve resumes the inner iterations on the same
        // linearisation (y, its derivatives and the factorisation are unchanged)
        let mut resume = false;
        while resume || run.linearizations < limits.settings.max_linearizations {
            if !resume && self.linearise(problem, y, &limits, &mut run)? {
                run.status = Status::Converged;
                break;
            }
            resume = false;
            // the inner iterations write G y_lin into the knots
            run.measured = false;
            let inner = self.inner_iterations(problem, y, y_lin, &limits, &mut run)?;
            if inner == Inner::Stopped {
                // y is the last accepted plan; the LQ iterate is dropped
                run.status = Status::Stopped;
                break;
            }
            let outcome = self.nonlinear_step(problem, y, y_lin, &limits, &mut run)?;
            if !outcome.accepted {
                match self.after_rejection(y, inner, &limits, &mut run) {
                    Rejected::Resume => {
                        resume = true;
                        continue;
                    }
                    Rejected::Stop => break,
                    Rejected::FallBack => return self.fall_back(problem, y, deadline, &mut run),
                }
            }
            self.take_step(y, &outcome, &mut run);
            if Self::done_after_step(inner, &limits, &mut run) {
                break;
            }
        }
        Ok(run.report(self.rho))
    }

    /// A new linearisation: rows re-linearised, the split chosen, the LQ factorised about
    /// `y`, and its certificate. Returns whether the plan is already certified.
    fn linearise<D: Dynamics>(
        &mut self,
        problem: &mut Problem<D>,
        y: &mut Trajectory,
        limits: &Limits,
        run: &mut Run<'_>,
    ) -> Result<bool, AdmmError> {
        run.linearizations += 1;
        let t0 = Instant::now();
        // nonlinear rows about this linearisation point
        if self.row_linearization.is_some() {
            self.relinearize_rows(y)?;
            self.compute_gy(y);
            run.measured = false;
        }
        self.choose_split(&limits.settings);
        self.push_rho(true)?;
        self.load_targets();
        self.lq_linearize(problem, y, run)?;
        // the certificate at the linearisation point, with the duals so far (the model and
        // its derivatives are at y now): a certified plan needs no further work
        if run.cost.is_nan() {
            run.cost = problem.last_cost();
        }
        if !run.measured {
            self.compute_gy(y);
            run.r_plan = self.violation(y);
        }
        let k = self.certificate(problem, y, run.r_plan);
        run.kkt = Some(k);
        run.timing.linearize += t0.elapsed().as_secs_f64();
        if self.certified(&k) {
            return Ok(true);
        }
        if k.primal <= limits.tol && k.gap <= limits.tol {
            let f = limits.settings.stationarity_tolerance / k.stationarity;
            run.dual_refine = f.clamp(MIN_REFINE, 1.0);
        }
        Ok(false)
    }

    /// The split: the rows of boxes and the QP rows of polytopes near a bound (or carrying a
    /// dual), or every row.
    fn choose_split(&mut self, settings: &AdmmSettings) {
        for (k, c) in self.knots.iter_mut().zip(&self.constraints) {
            if let (Some(k), Some(c)) = (k.as_mut(), c.as_ref()) {
                // the set's rows may have been re-linearised
                k.refresh_rows(c);
                if settings.row_window.is_finite() {
                    k.choose_rows(c, settings.row_window);
                } else {
                    k.activate_all();
                }
            }
        }
    }
}
