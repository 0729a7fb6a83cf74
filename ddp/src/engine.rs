//! The iteration loop shared by the three solvers: evaluate, differentiate, backward pass with
//! Levenberg-Marquardt regularisation, expected-decrease model, line search, bookkeeping.

use crate::backward::{affine_sweep, backward_pass, BackwardFailure};
use crate::forward::{clear_gaps, expected_change, linear_rollout, trial_rollout, update_gaps};
use crate::workspace::{check_penalty, penalty_value, Workspace};
use tompc_core::{
    Dynamics, IterationLog, KnotPolicy, LqStep, LqTrial, Penalty, Problem, ProblemError,
    SecondOrderScratch, ShootingSettings, SolveError, SolveObserver, SolveReport, SolveStatus,
    Trajectory,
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

/// Largest number of log lines reserved up front (the log grows past it only if a solve
/// really takes that many iterations).
const LOG_RESERVE: usize = 1000;

/// Solver state: settings, workspace, log.
pub(crate) struct Engine {
    pub variant: Variant,
    pub settings: ShootingSettings,
    /// The options of the running solve (the settings, or a solve's own options).
    active: ShootingSettings,
    pub log: Vec<IterationLog>,
    ws: Workspace,
    second_order: SecondOrderScratch,
    /// LQ interface: the regularisation of the current factorisation ...
    lq_reg: f64,
    /// ... the model cost (penalty excluded) at the linearisation point ...
    lq_model_cost: f64,
    /// ... whether a factorisation exists for the current linearisation ...
    lq_factorised: bool,
    /// ... and whether the problem's data was left at the current trajectory by the last
    /// accepted `lq_step` (so the next linearisation needs no `calc`).
    lq_data_current: bool,
}

/// A line search's accepted `(α, cost, expected decrease)`, if any, and the last non-finite
/// trial's error.
type SearchOutcome = (Option<(f64, f64, f64)>, Option<SolveError>);

/// Whether a trial with `actual` decrease is accepted when the model predicted `expected`
/// (negative: an increase) with first-order term `d1`. A predicted increase is tolerated
/// (up to `accept_increase ×`) only while gaps are open: closing them may cost; a
/// single-shooting step or a feasible FDDP iterate never accepts a cost increase.
fn accept_step(
    s: &ShootingSettings,
    d1: f64,
    expected: f64,
    actual: f64,
    cost: f64,
    gaps_open: bool,
) -> bool {
    let rounding = TINY_CHANGE * cost.abs().max(1.0);
    if d1.abs() < TINY_CHANGE {
        actual.is_finite() && (gaps_open || actual >= -rounding)
    } else if expected >= 0.0 {
        actual >= s.armijo * expected
    } else if gaps_open {
        actual >= s.accept_increase * expected
    } else {
        actual >= -rounding
    }
}

/// Regularisation raised after a failed factorisation or a rejected step.
fn raised(s: &ShootingSettings, reg: f64) -> f64 {
    (reg * s.reg_factor).max(s.reg_restart)
}

/// Regularisation after an accepted step of length `alpha`: lowered after a long step,
/// raised after a very short one.
fn relaxed(s: &ShootingSettings, reg: f64, alpha: f64) -> f64 {
    if alpha > 0.5 {
        (reg / s.reg_factor).max(s.reg_min)
    } else if alpha <= 0.01 {
        raised(s, reg)
    } else {
        reg
    }
}

/// The running quantities of one solve, and its report.
struct Progress {
    cost: f64,
    reg: f64,
    stop: f64,
    iterations: usize,
}

impl Progress {
    fn report(&self, status: SolveStatus, gap: f64) -> SolveReport {
        SolveReport {
            status,
            iterations: self.iterations,
            cost: self.cost,
            gap,
            stop: self.stop,
        }
    }
}

impl Engine {
    pub fn new(variant: Variant, settings: ShootingSettings) -> Self {
        Self {
            variant,
            settings,
            active: settings,
            log: Vec::new(),
            ws: Workspace::empty(),
            second_order: SecondOrderScratch::default(),
            lq_reg: 0.0,
            lq_model_cost: f64::NAN,
            lq_factorised: false,
            lq_data_current: false,
        }
    }

    /// Knot `t`'s policy and value function from the last backward pass.
    pub fn policy(&self, t: usize) -> Option<KnotPolicy<'_>> {
        let h = self.ws.shape.0;
        (t < h).then(|| {
            let knot = &self.ws.knots[t];
            KnotPolicy {
                feedforward: &knot.k,
                gain: &knot.gain,
                value_gradient: &knot.vx,
                value_hessian: &knot.vxx,
            }
        })
    }

    /// Backtracking line search along the current policy from `warm` (cost `cost`); returns
    /// the accepted `(α, cost, expected decrease)` or `None`, and the last non-finite error.
    fn line_search<D: Dynamics>(
        &mut self,
        problem: &mut Problem<D>,
        penalty: Option<&Penalty>,
        warm: &Trajectory,
        cost: f64,
    ) -> Result<SearchOutcome, SolveError> {
        let s = &self.active;
        let multiple_shooting = self.variant == Variant::Fddp;
        let gaps_open = multiple_shooting && self.ws.gap_norm > s.gap_tolerance;
        let (d1, d2) = expected_change(problem, &mut self.ws);
        let mut alpha = 1.0;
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
                    if accept_step(s, d1, expected, actual, cost, gaps_open) {
                        return Ok((Some((alpha, cost_try, expected)), last_error));
                    }
                }
                Err(e @ SolveError::NonFinite { .. }) => last_error = Some(e),
                Err(e) => return Err(e),
            }
            alpha *= 0.5;
        }
        Ok((None, last_error))
    }

    /// Evaluates every knot at `traj` (no rollout); cost with penalty.
    fn evaluate<D: Dynamics>(
        problem: &mut Problem<D>,
        penalty: Option<&Penalty>,
        traj: &Trajectory,
    ) -> Result<f64, SolveError> {
        Ok(problem.calc(traj)? + penalty_value(penalty, traj))
    }

    /// One DDP solve: backward pass with regularisation, stop test, line search, then the
    /// accepted or rejected step's bookkeeping.
    pub fn solve_with<D: Dynamics>(
        &mut self,
        problem: &mut Problem<D>,
        penalty: Option<&Penalty>,
        warm: &mut Trajectory,
        options: &ShootingSettings,
        observer: &mut dyn SolveObserver,
    ) -> Result<SolveReport, SolveError> {
        let start = std::time::Instant::now();
        let cost = self.begin_solve(problem, penalty, warm, options)?;
        let s = self.active;
        let deadline = s
            .deadline_ms
            .map(|ms| start + std::time::Duration::from_secs_f64(ms / 1e3));
        let mut run = Progress {
            cost,
            reg: s.reg_init,
            stop: f64::INFINITY,
            iterations: 0,
        };
        while run.iterations < s.max_iterations {
            problem.calc_diff(warm)?;
            self.ws.load_models(problem, penalty, warm);
            run.stop = self.factorise(problem, warm, &mut run.reg)?;
            if run.stop <= s.stop_tolerance && self.ws.gap_norm <= s.gap_tolerance {
                return Ok(run.report(SolveStatus::Converged, self.ws.gap_norm));
            }
            run.iterations += 1;
            let (accepted, last_error) = self.line_search(problem, penalty, warm, run.cost)?;
            match accepted {
                Some(step) => self.take_step(problem, warm, step, &mut run, observer),
                None => {
                    self.reject_step(problem, penalty, warm, &mut run, observer)?;
                    if run.reg > s.reg_max {
                        if let Some(e) = last_error {
                            return Err(e);
                        }
                        return Ok(run.report(SolveStatus::Stalled, self.ws.gap_norm));
                    }
                }
            }
            if deadline.is_some_and(|d| std::time::Instant::now() >= d) {
                return Ok(run.report(SolveStatus::Deadline, self.ws.gap_norm));
            }
        }
        Ok(run.report(SolveStatus::MaxIterations, self.ws.gap_norm))
    }

    /// Checks a solve's inputs, sizes the workspace, and returns the warm start's cost
    /// (single shooting rolls the states out from x0 first; FDDP measures the gaps).
    fn begin_solve<D: Dynamics>(
        &mut self,
        problem: &mut Problem<D>,
        penalty: Option<&Penalty>,
        warm: &mut Trajectory,
        options: &ShootingSettings,
    ) -> Result<f64, SolveError> {
        self.active = *options;
        let s = self.active;
        s.validate()?;
        if problem.has_constraints() {
            return Err(SolveError::Unsupported(
                "the problem's stages carry hard constraints, which a shooting solver alone \
                 would ignore: solve it with the ADMM (Admm::new)"
                    .into(),
            ));
        }
        problem.check_trajectory(warm, "warm start")?;
        check_penalty(problem, penalty)?;
        self.ws.ensure(problem);
        self.log.clear();
        self.log.reserve(s.max_iterations.min(LOG_RESERVE));
        self.lq_factorised = false;
        self.lq_data_current = false;
        problem.set_parallel(s.parallel);
        if self.variant == Variant::Fddp {
            let c = Self::evaluate(problem, penalty, warm)?;
            update_gaps(problem, &mut self.ws, warm);
            Ok(c)
        } else {
            // Single shooting: the states follow from x0 and the controls.
            self.ws.trial.copy_from(warm);
            let c = problem.rollout(&mut self.ws.trial)?;
            warm.copy_from(&self.ws.trial);
            clear_gaps(&mut self.ws);
            Ok(c + penalty_value(penalty, warm))
        }
    }

    /// Backward pass at the loaded models, `reg` raised until Q_uu is positive definite;
    /// returns the (finite) stop measure.
    fn factorise<D: Dynamics>(
        &mut self,
        problem: &mut Problem<D>,
        y: &Trajectory,
        reg: &mut f64,
    ) -> Result<f64, SolveError> {
        let s = &self.active;
        loop {
            let so = self
                .second_order_term(problem)
                .then_some(&mut self.second_order);
            match backward_pass(problem, &mut self.ws, y, *reg, so, usize::MAX) {
                Ok(stop) if stop.is_finite() => return Ok(stop),
                Ok(_) => {
                    return Err(SolveError::Diverged(
                        "non-finite gradient in backward pass".into(),
                    ))
                }
                Err(BackwardFailure::Model(e)) => return Err(e),
                Err(BackwardFailure::NotPositiveDefinite) => {
                    *reg = raised(s, *reg);
                    if *reg > s.reg_max {
                        return Err(SolveError::Diverged(format!(
                            "Quu not positive definite even with regularisation {:.1e}",
                            s.reg_max
                        )));
                    }
                }
            }
        }
    }

    /// The accepted line-search trial becomes the iterate: gaps, regularisation, log.
    fn take_step<D: Dynamics>(
        &mut self,
        problem: &Problem<D>,
        warm: &mut Trajectory,
        (alpha, cost_try, expected): (f64, f64, f64),
        run: &mut Progress,
        observer: &mut dyn SolveObserver,
    ) {
        warm.copy_from(&self.ws.trial);
        run.cost = cost_try;
        self.gaps_after_step(problem, warm, alpha);
        run.reg = relaxed(&self.active, run.reg, alpha);
        self.log_iteration(run, expected, alpha, observer);
    }

    /// No trial was accepted: the knot data back at the iterate, more regularisation, log.
    fn reject_step<D: Dynamics>(
        &mut self,
        problem: &mut Problem<D>,
        penalty: Option<&Penalty>,
        warm: &Trajectory,
        run: &mut Progress,
        observer: &mut dyn SolveObserver,
    ) -> Result<(), SolveError> {
        // The trials overwrote the knot data: evaluate the current point again.
        Self::evaluate(problem, penalty, warm)?;
        run.reg = raised(&self.active, run.reg);
        self.log_iteration(run, 0.0, 0.0, observer);
        Ok(())
    }

    /// FDDP keeps the gaps a partial step leaves open; a full step (or single shooting)
    /// closes them.
    fn gaps_after_step<D: Dynamics>(&mut self, problem: &Problem<D>, y: &Trajectory, alpha: f64) {
        if self.variant == Variant::Fddp && alpha < 1.0 {
            update_gaps(problem, &mut self.ws, y);
        } else {
            clear_gaps(&mut self.ws);
        }
    }

    /// Appends the iteration's log line and shows it to the observer.
    fn log_iteration(
        &mut self,
        run: &Progress,
        expected_decrease: f64,
        step: f64,
        observer: &mut dyn SolveObserver,
    ) {
        self.log.push(IterationLog {
            iteration: run.iterations,
            cost: run.cost,
            gap: self.ws.gap_norm,
            stop: run.stop,
            expected_decrease,
            step,
            regularization: run.reg,
        });
        if let Some(line) = self.log.last() {
            observer.on_iteration(line);
        }
    }

    /// Backward pass at the current models with the LQ regularisation, raised until Q_uu is
    /// positive definite.
    fn lq_factorise<D: Dynamics>(
        &mut self,
        problem: &mut Problem<D>,
        y: &Trajectory,
    ) -> Result<f64, SolveError> {
        let mut reg = self.lq_reg;
        let result = self.factorise(problem, y, &mut reg);
        self.lq_reg = reg;
        if result.is_ok() {
            self.lq_factorised = true;
        }
        result
    }

    /// The LQ entry points after `lq_linearize` need its factorisation.
    fn require_factorised(&self, name: &'static str) -> Result<(), SolveError> {
        if self.lq_factorised {
            Ok(())
        } else {
            Err(ProblemError::InvalidSetting {
                name,
                why: "called before lq_linearize".into(),
            }
            .into())
        }
    }

    /// DDP's second-order dynamics term is used: analytic, or by finite differences when
    /// the settings ask for it (Gauss-Newton otherwise).
    fn second_order_term<D: Dynamics>(&self, problem: &Problem<D>) -> bool {
        self.variant == Variant::Ddp
            && (problem.state_space().has_analytic_second_order()
                || self.active.finite_difference_second_order)
    }

    pub fn lq_linearize<D: Dynamics>(
        &mut self,
        problem: &mut Problem<D>,
        penalty: Option<&Penalty>,
        y: &mut Trajectory,
        evaluate: bool,
    ) -> Result<f64, SolveError> {
        self.active = self.settings;
        self.active.validate()?;
        problem.check_trajectory(y, "LQ linearisation point")?;
        check_penalty(problem, penalty)?;
        self.ws.ensure(problem);
        problem.set_parallel(self.active.parallel);
        if evaluate || !self.lq_data_current {
            if self.variant == Variant::Fddp {
                self.lq_model_cost = problem.calc(y)?;
                update_gaps(problem, &mut self.ws, y);
            } else {
                self.lq_model_cost = problem.rollout(y)?;
                clear_gaps(&mut self.ws);
            }
            self.lq_reg = self.active.reg_init;
        }
        problem.calc_diff(y)?;
        self.ws.load_models(problem, penalty, y);
        self.lq_factorise(problem, y)
    }

    pub fn lq_refactor<D: Dynamics>(
        &mut self,
        problem: &mut Problem<D>,
        penalty: Option<&Penalty>,
        y: &Trajectory,
    ) -> Result<(), SolveError> {
        self.require_factorised("lq_refactor")?;
        check_penalty(problem, penalty)?;
        self.ws.load_models(problem, penalty, y);
        self.lq_factorise(problem, y).map(|_| ())
    }

    /// [`Engine::lq_refactor`] when only the penalty of knots ≤ `through` changed: the
    /// backward pass restarts at `through` (the later knots keep their factorisation). Falls
    /// back to the whole pass for the terminal knot, the exact second-order term, or a
    /// factorisation that needs more regularisation.
    pub fn lq_refactor_through<D: Dynamics>(
        &mut self,
        problem: &mut Problem<D>,
        penalty: Option<&Penalty>,
        y: &Trajectory,
        through: usize,
    ) -> Result<(), SolveError> {
        self.require_factorised("lq_refactor_through")?;
        check_penalty(problem, penalty)?;
        if through >= problem.horizon() || self.second_order_term(problem) {
            return self.lq_refactor(problem, penalty, y);
        }
        self.ws.load_models_through(problem, penalty, y, through);
        match backward_pass(problem, &mut self.ws, y, self.lq_reg, None, through) {
            Ok(stop) if stop.is_finite() => Ok(()),
            Ok(_) | Err(_) => self.lq_refactor(problem, penalty, y),
        }
    }

    pub fn lq_solve<D: Dynamics>(
        &mut self,
        problem: &Problem<D>,
        penalty: Option<&Penalty>,
        y: &Trajectory,
        out: &mut Trajectory,
    ) -> Result<f64, SolveError> {
        self.require_factorised("lq_solve")?;
        problem.check_trajectory(out, "LQ output")?;
        self.ws.load_gradients(problem, penalty, y);
        let stop = affine_sweep(problem, &mut self.ws);
        if !stop.is_finite() {
            return Err(SolveError::Diverged("non-finite LQ gradient".into()));
        }
        linear_rollout(problem, &mut self.ws, y, out);
        Ok(stop)
    }

    pub fn lq_step<D: Dynamics>(
        &mut self,
        problem: &mut Problem<D>,
        y: &mut Trajectory,
        accept: &mut dyn FnMut(LqTrial<'_>) -> bool,
    ) -> Result<LqStep, SolveError> {
        self.require_factorised("lq_step")?;
        let s = self.active;
        let multiple_shooting = self.variant == Variant::Fddp;
        let cost_before = self.lq_model_cost;
        let mut alpha = 1.0;
        let mut accepted = None;
        while alpha >= s.min_step {
            match trial_rollout(problem, None, &mut self.ws, y, alpha, multiple_shooting) {
                Ok(cost) => {
                    let gap_before = self.ws.gap_norm;
                    let trial = LqTrial {
                        alpha,
                        cost_before,
                        cost,
                        gap_before,
                        gap: if multiple_shooting {
                            (1.0 - alpha) * gap_before
                        } else {
                            0.0
                        },
                        trajectory: &self.ws.trial,
                    };
                    if cost.is_finite() && accept(trial) {
                        accepted = Some((alpha, cost));
                        break;
                    }
                }
                // a trial that blew up (non-finite rollout) is a rejected trial
                Err(SolveError::NonFinite { .. }) => {}
                Err(e) => return Err(e),
            }
            alpha *= 0.5;
        }
        match accepted {
            Some((alpha, cost)) => {
                y.copy_from(&self.ws.trial);
                self.gaps_after_step(problem, y, alpha);
                self.lq_reg = relaxed(&s, self.lq_reg, alpha);
                self.lq_model_cost = cost;
                self.lq_data_current = true;
                self.lq_factorised = false;
                Ok(LqStep {
                    accepted: true,
                    step: alpha,
                    cost,
                    gap: self.ws.gap_norm,
                })
            }
            None => {
                // no step length taken: the caller decides what to do
                self.lq_reg = raised(&s, self.lq_reg);
                // the trials overwrote the knot data
                self.lq_data_current = false;
                Ok(LqStep {
                    accepted: false,
                    step: 0.0,
                    cost: cost_before,
                    gap: self.ws.gap_norm,
                })
            }
        }
    }
}
