//! The iteration loop shared by the three solvers: evaluate, differentiate, backward pass with
//! Levenberg-Marquardt regularisation, expected-decrease model, line search, bookkeeping.

use std::ops::ControlFlow;
use tompc_core::lq::{LqScheme, LqWorkspace};
use tompc_core::{
    Dynamics, Iteration, IterationLog, KnotPolicy, Observer, Penalty, Problem, ShootingSettings,
    SolveError, SolveReport, SolveStart, Status, Trajectory,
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

/// Solver state: settings, the LQ workspace, log.
pub(crate) struct Engine {
    pub variant: Variant,
    pub settings: ShootingSettings,
    /// The options of the running solve (the settings, or a solve's own options).
    active: ShootingSettings,
    pub log: Vec<IterationLog>,
    /// The LQ data, its Riccati solver, the line search's trial (lent to the ADMM's
    /// linearized mode through `ShootingSolver::lq_workspace`).
    pub lq: LqWorkspace,
}

/// Total penalty value of a trajectory (0 without a penalty).
fn penalty_value(penalty: Option<&Penalty>, traj: &Trajectory) -> f64 {
    penalty.map_or(0.0, |p| p.value(traj))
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

/// The running quantities of one solve, and its report.
struct Progress {
    cost: f64,
    reg: f64,
    stop: f64,
    iterations: usize,
}

impl Progress {
    fn report(&self, status: Status, gap: f64) -> SolveReport {
        SolveReport {
            cost: self.cost,
            gap,
            stop: self.stop,
            ..SolveReport::new(status, self.iterations)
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
            lq: LqWorkspace::default(),
        }
    }

    /// How this variant forms its LQ.
    pub fn scheme(&self) -> LqScheme {
        LqScheme {
            multiple_shooting: self.variant == Variant::Fddp,
            second_order: self.variant == Variant::Ddp,
        }
    }

    /// Knot `t`'s policy and value function from the last backward pass (or LQ solve).
    pub fn policy(&self, t: usize) -> Option<KnotPolicy<'_>> {
        self.lq.riccati.policy(t)
    }

    /// Backtracking line search along the current policy from `warm` (cost `cost`); returns
    /// the accepted `(α, cost, expected decrease)` or `None`, and the last non-finite error.
    /// A search past `deadline` ends after its current trial (a `min_step` of 1e-300 is a
    /// thousand rollouts: the solve's budget must not wait for them).
    fn line_search<D: Dynamics>(
        &mut self,
        problem: &mut Problem<D>,
        penalty: Option<&Penalty>,
        warm: &Trajectory,
        cost: f64,
        deadline: Option<std::time::Instant>,
    ) -> Result<SearchOutcome, SolveError> {
        let s = &self.active;
        let multiple_shooting = self.variant == Variant::Fddp;
        let lq = &mut self.lq;
        let gaps_open = multiple_shooting && lq.data.gap_norm() > s.gap_tolerance;
        let (d1, d2) = lq.riccati.expected_change(problem, &lq.data);
        let mut alpha = 1.0;
        let mut last_error = None;
        while alpha >= s.min_step {
            let trial = lq
                .riccati
                .rollout(
                    problem,
                    &lq.data,
                    warm,
                    alpha,
                    multiple_shooting,
                    &mut lq.trial,
                )
                .map(|cost| cost + penalty_value(penalty, &lq.trial));
            match trial {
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
            if past(deadline) {
                break;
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

    /// One DDP solve, shown to `observer` from its start to its end.
    pub fn solve_with<D: Dynamics>(
        &mut self,
        name: &'static str,
        problem: &mut Problem<D>,
        penalty: Option<&Penalty>,
        warm: &mut Trajectory,
        options: &ShootingSettings,
        observer: &mut dyn Observer,
    ) -> Result<SolveReport, SolveError> {
        let start = std::time::Instant::now();
        let cost = self.begin_solve(problem, penalty, warm, options)?;
        observer.start(&SolveStart {
            solver: name,
            horizon: problem.horizon(),
            max_iterations: self.active.max_iterations,
        });
        let report = self.iterate(problem, penalty, warm, cost, start, observer)?;
        observer.end(&report);
        Ok(report)
    }

    /// The iterations of a solve from the warm start's `cost`: backward pass with
    /// regularisation, stop test, line search, then the accepted or rejected step's
    /// bookkeeping.
    fn iterate<D: Dynamics>(
        &mut self,
        problem: &mut Problem<D>,
        penalty: Option<&Penalty>,
        warm: &mut Trajectory,
        cost: f64,
        start: std::time::Instant,
        observer: &mut dyn Observer,
    ) -> Result<SolveReport, SolveError> {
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
            match penalty {
                Some(p) => self.lq.data.load_penalty(problem, p, warm, usize::MAX),
                None => self.lq.data.use_model_costs(),
            }
            run.stop = self.factorise(problem, warm, &mut run.reg)?;
            let gap = self.lq.data.gap_norm();
            if run.stop <= s.stop_tolerance && gap <= s.gap_tolerance {
                return Ok(run.report(Status::Converged, gap));
            }
            run.iterations += 1;
            let (accepted, last_error) =
                self.line_search(problem, penalty, warm, run.cost, deadline)?;
            let flow = match accepted {
                Some(step) => self.take_step(problem, warm, step, &mut run, observer),
                None => {
                    let flow = self.reject_step(problem, penalty, warm, &mut run, observer)?;
                    // a search the deadline cut short says nothing about the regularisation
                    if past(deadline) && !flow.is_break() {
                        return Ok(run.report(Status::Deadline, self.lq.data.gap_norm()));
                    }
                    if run.reg > s.reg_max {
                        if let Some(e) = last_error {
                            return Err(e);
                        }
                        return Ok(run.report(Status::Stalled, self.lq.data.gap_norm()));
                    }
                    flow
                }
            };
            if flow.is_break() {
                return Ok(run.report(Status::Stopped, self.lq.data.gap_norm()));
            }
            if past(deadline) {
                return Ok(run.report(Status::Deadline, self.lq.data.gap_norm()));
            }
        }
        Ok(run.report(Status::MaxIterations, self.lq.data.gap_norm()))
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
        if let Some(p) = penalty {
            p.check(problem)?;
        }
        self.lq.ensure(problem);
        self.log.clear();
        self.log.reserve(s.max_iterations.min(LOG_RESERVE));
        problem.set_parallel(s.parallel);
        if self.variant == Variant::Fddp {
            let c = Self::evaluate(problem, penalty, warm)?;
            self.lq.data.measure_gaps(problem, warm);
            Ok(c)
        } else {
            // Single shooting: the states follow from x0 and the controls.
            self.lq.trial.copy_from(warm);
            let c = problem.rollout(&mut self.lq.trial)?;
            warm.copy_from(&self.lq.trial);
            self.lq.data.clear_gaps();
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
        let scheme = self.scheme();
        self.lq.factorize(problem, y, scheme, &self.active, reg)
    }

    /// The accepted line-search trial becomes the iterate: gaps, regularisation, log.
    fn take_step<D: Dynamics>(
        &mut self,
        problem: &Problem<D>,
        warm: &mut Trajectory,
        (alpha, cost_try, expected): (f64, f64, f64),
        run: &mut Progress,
        observer: &mut dyn Observer,
    ) -> ControlFlow<()> {
        warm.copy_from(&self.lq.trial);
        run.cost = cost_try;
        self.gaps_after_step(problem, warm, alpha);
        run.reg = self.active.relaxed_regularization(run.reg, alpha);
        self.log_iteration(run, expected, alpha, observer)
    }

    /// No trial was accepted: the knot data back at the iterate, more regularisation, log.
    fn reject_step<D: Dynamics>(
        &mut self,
        problem: &mut Problem<D>,
        penalty: Option<&Penalty>,
        warm: &Trajectory,
        run: &mut Progress,
        observer: &mut dyn Observer,
    ) -> Result<ControlFlow<()>, SolveError> {
        // The trials overwrote the knot data: evaluate the current point again.
        Self::evaluate(problem, penalty, warm)?;
        run.reg = self.active.raised_regularization(run.reg);
        Ok(self.log_iteration(run, 0.0, 0.0, observer))
    }

    /// FDDP keeps the gaps a partial step leaves open; a full step (or single shooting)
    /// closes them.
    fn gaps_after_step<D: Dynamics>(&mut self, problem: &Problem<D>, y: &Trajectory, alpha: f64) {
        if self.variant == Variant::Fddp && alpha < 1.0 {
            self.lq.data.measure_gaps(problem, y);
        } else {
            self.lq.data.clear_gaps();
        }
    }

    /// Appends the iteration's log line and shows it to the observer, who may stop the solve.
    fn log_iteration(
        &mut self,
        run: &Progress,
        expected_decrease: f64,
        step: f64,
        observer: &mut dyn Observer,
    ) -> ControlFlow<()> {
        self.log.push(IterationLog {
            iteration: run.iterations,
            cost: run.cost,
            gap: self.lq.data.gap_norm(),
            stop: run.stop,
            expected_decrease,
            step,
            regularization: run.reg,
        });
        match self.log.last() {
            Some(line) => observer.iteration(Iteration::Shooting(line)),
            None => ControlFlow::Continue(()),
        }
    }
}

/// Whether `deadline` has passed (never without one).
fn past(deadline: Option<std::time::Instant>) -> bool {
    deadline.is_some_and(|d| std::time::Instant::now() >= d)
}
