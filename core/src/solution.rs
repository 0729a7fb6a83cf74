//! What every solver returns: one [`Status`] family, one [`SolveReport`] (by value, `Copy`)
//! and the borrowed [`Solution`] (the report with the trajectory, the feedback gains and, for
//! an ADMM, z and λ), read in place without allocation.

use crate::solver::KnotPolicy;
use crate::trajectory::Trajectory;
use serde::{Deserialize, Serialize};

/// How a solve, or an MPC call, ended. Shown and serialised by [`Status::name`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    /// The stopping criterion was met. A shooting solver: Σ‖Q_u‖² and the gaps under their
    /// tolerances. An ADMM: certified, the plan satisfies the KKT conditions of the
    /// constrained problem to tolerance ([`KktResiduals`]).
    Converged,
    /// An ADMM's plan holds the constraints within the primal tolerance, but its stationarity
    /// is not certified (the paper mode's residual stop, or a real-time iteration that ends at
    /// the first feasible linearisation).
    QpConverged,
    /// The iteration budget ran out first; the trajectory is the last accepted iterate.
    MaxIterations,
    /// A shooting solver found no step length with enough decrease at its largest
    /// regularisation: the iterate is a (possibly non-stationary) best point.
    Stalled,
    /// The wall-clock deadline passed; the trajectory is the last accepted iterate (an MPC
    /// call's plan is then not followed).
    Deadline,
    /// An [`crate::Observer`] asked the solve to stop; the trajectory is the last accepted
    /// iterate (an MPC call's plan is then not followed).
    Stopped,
    /// An MPC call that produced no plan (never the status of a solve).
    Refused,
}

impl Status {
    /// Its name in reports, logs and serialised data (`converged`, ...).
    pub fn name(self) -> &'static str {
        match self {
            Status::Converged => "converged",
            Status::QpConverged => "qp_converged",
            Status::MaxIterations => "max_iterations",
            Status::Stalled => "stalled",
            Status::Deadline => "deadline",
            Status::Stopped => "stopped",
            Status::Refused => "refused",
        }
    }

    /// True for `Converged` and `QpConverged`: the solver met its tolerances (an ADMM: the
    /// plan holds the constraints to tolerance).
    pub fn is_feasible(self) -> bool {
        matches!(self, Status::Converged | Status::QpConverged)
    }

    /// True if an MPC call with this status has a plan to follow (every status but
    /// `Deadline`, `Stopped` and `Refused`).
    pub fn has_plan(self) -> bool {
        !matches!(self, Status::Deadline | Status::Stopped | Status::Refused)
    }
}

impl std::fmt::Display for Status {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.pad(self.name())
    }
}

/// Where an ADMM solve's time went (seconds; zeros for a shooting solver, whose whole time
/// is its caller's to measure).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct SolveTiming {
    /// Model evaluation and derivatives, and the first factorisation of each linearisation
    /// (ADMM paper mode: 0, all y-step time is in `inner`).
    pub linearize: f64,
    /// Re-factorisations after ρ or the split changed.
    pub refactor: f64,
    /// Inner y-steps (LQ re-solves; paper mode: the shooting solves).
    pub inner: f64,
    /// z-steps and dual updates.
    pub z_step: f64,
    /// Nonlinear steps (rollouts and line searches).
    pub nonlinear_step: f64,
}

impl std::ops::AddAssign for SolveTiming {
    fn add_assign(&mut self, o: Self) {
        self.linearize += o.linearize;
        self.refactor += o.refactor;
        self.inner += o.inner;
        self.z_step += o.z_step;
        self.nonlinear_step += o.nonlinear_step;
    }
}

impl SolveTiming {
    /// Every share multiplied by `f` (e.g. 1 / calls for a mean).
    pub fn scaled(self, f: f64) -> Self {
        Self {
            linearize: self.linearize * f,
            refactor: self.refactor * f,
            inner: self.inner * f,
            z_step: self.z_step * f,
            nonlinear_step: self.nonlinear_step * f,
        }
    }
}

/// KKT residuals of a constrained plan (what an ADMM's `Converged` is judged by).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct KktResiduals {
    /// max_t ‖∂L/∂u_t‖∞, the reduced gradient of the Lagrangian with multipliers λ = ρ w.
    pub stationarity: f64,
    /// The plan's largest violation of the sets (row units in the linearized mode).
    pub primal: f64,
    /// The largest dynamics gap ‖f(x_t, u_t) ⊖ x_{t+1}‖∞ (0 for single shooting).
    pub gap: f64,
    /// max_i |λ_i| |G_i y − z_i| (complementarity holds exactly at z, the projection; this
    /// is what the remaining consensus gap leaves of it).
    pub complementarity: f64,
    /// Rows with a nonzero multiplier: the size of the active set.
    pub active_rows: usize,
}

/// The summary of a solve, of any solver. Fields a solver does not have are 0 (counts and
/// ρ), NaN (measures it does not take) or `None`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SolveReport {
    /// How it ended.
    pub status: Status,
    /// Iterations taken (an ADMM: its own, the inner ones in the linearized mode).
    pub iterations: usize,
    /// Linearisations of an ADMM's linearized mode (0 otherwise).
    pub linearizations: usize,
    /// Final cost (a shooting solver: penalty included; an ADMM: of the returned plan,
    /// penalty excluded, NaN if not evaluated).
    pub cost: f64,
    /// Final ‖gap‖∞ of the dynamics. A shooting solver's; an ADMM's: its last y-step's
    /// (paper mode) or its last certificate's (linearized mode).
    pub gap: f64,
    /// Final stopping measure Σ_t ‖Q_u,t‖² of a shooting solver; an ADMM's: its last y-step's
    /// (paper mode) or its last LQ re-solve's (linearized mode; NaN if none ran).
    pub stop: f64,
    /// An ADMM's primal residual. Paper mode: the final ‖G y − z‖∞. Linearized mode: the
    /// returned plan's largest violation of the knot sets, in row units. 0 without
    /// constraints.
    pub primal_residual: f64,
    /// An ADMM's final dual residual (0 without constraints).
    pub dual_residual: f64,
    /// An ADMM's final ρ (0 without constraints).
    pub rho: f64,
    /// An ADMM's y-steps that ended badly (paper: `Stalled`; linearized: a nonlinear step
    /// with no acceptable step length).
    pub y_step_failures: usize,
    /// An ADMM's z-step QPs that failed (the knot kept its z and duals for that iteration);
    /// in the interior-point mode, the linearisations whose constrained LQ was not solved
    /// within its iteration budget (as an infeasible linearisation ends), so that the step
    /// was taken from the QP's last iterate.
    pub z_step_failures: usize,
    /// Interior-point mode: linearisations whose QP was infeasible as stated, so that it was
    /// solved with the violated rows' bounds relaxed toward the point (the restoration,
    /// which steps toward the sets). A plan that still violates the sets after such QPs is
    /// as far into them as the solve got: the problem may be infeasible from this start.
    #[serde(default)]
    pub relaxed_qps: usize,
    /// Where the time went.
    pub timing: SolveTiming,
    /// First-order optimality of a constrained plan, as last evaluated in this solve
    /// (`None`: not evaluated, or no constraints).
    pub kkt: Option<KktResiduals>,
}

impl SolveReport {
    /// A report of `status` after `iterations` with nothing measured yet: NaN cost, gap and
    /// stop, zero counts (what a solver fills in).
    pub fn new(status: Status, iterations: usize) -> Self {
        Self {
            status,
            iterations,
            linearizations: 0,
            cost: f64::NAN,
            gap: f64::NAN,
            stop: f64::NAN,
            primal_residual: 0.0,
            dual_residual: 0.0,
            rho: 0.0,
            y_step_failures: 0,
            z_step_failures: 0,
            relaxed_qps: 0,
            timing: SolveTiming::default(),
            kkt: None,
        }
    }
}

/// The feedback policies a solve leaves per knot (a shooting solver's last backward pass).
pub trait KnotPolicies {
    /// Knot `t`'s policy and value function (`None` before any backward pass, or past the
    /// horizon).
    fn policy(&self, t: usize) -> Option<KnotPolicy<'_>>;

    /// Knot `t`'s feedback gain K_t (nu × ndx), if any.
    fn feedback_gain(&self, t: usize) -> Option<&faer::Mat<f64>> {
        self.policy(t).map(|p| p.gain)
    }
}

/// The consensus variables and multipliers an ADMM keeps per knot.
pub trait KnotDuals {
    /// The z of knot `t` (`None` if the knot has no constraint).
    fn z(&self, t: usize) -> Option<&[f64]>;
    /// The multipliers λ_t of knot `t`, unscaled (0 for rows outside the split; `None` if
    /// the knot has no constraint).
    fn multipliers(&self, t: usize) -> Option<&[f64]>;
}

/// A finished solve, borrowed from the solver and the trajectory it wrote: the report (also
/// reached through `Deref`), the states and controls, the feedback gains and, for an ADMM,
/// z and λ. Nothing is copied: it lives as long as the solver and the trajectory are not
/// touched again; keep `solution.report` (`Copy`) to hold the summary longer.
#[derive(Clone, Copy)]
pub struct Solution<'a> {
    /// The summary.
    pub report: SolveReport,
    /// The solution y: states x₀…x_T and controls u₀…u_{T−1}.
    pub trajectory: &'a Trajectory,
    policies: Option<&'a dyn KnotPolicies>,
    duals: Option<&'a dyn KnotDuals>,
}

impl<'a> Solution<'a> {
    /// The solution of a solve that ended with `report` in `trajectory`, with the solver's
    /// feedback policies and (an ADMM) its duals.
    pub fn new(
        report: SolveReport,
        trajectory: &'a Trajectory,
        policies: Option<&'a dyn KnotPolicies>,
        duals: Option<&'a dyn KnotDuals>,
    ) -> Self {
        Self {
            report,
            trajectory,
            policies,
            duals,
        }
    }

    /// The states x₀…x_T.
    pub fn xs(&self) -> &'a [Vec<f64>] {
        &self.trajectory.xs
    }

    /// The controls u₀…u_{T−1}.
    pub fn us(&self) -> &'a [Vec<f64>] {
        &self.trajectory.us
    }

    /// Knot `t`'s feedback gain K_t (nu × ndx) of the last backward pass, if any.
    pub fn gain(&self, t: usize) -> Option<&'a faer::Mat<f64>> {
        self.policy(t).map(|p| p.gain)
    }

    /// Knot `t`'s policy and value function of the last backward pass, if any.
    pub fn policy(&self, t: usize) -> Option<KnotPolicy<'a>> {
        self.policies?.policy(t)
    }

    /// An ADMM's z of knot `t` (`None` for a shooting solver, or a knot without constraint).
    pub fn z(&self, t: usize) -> Option<&'a [f64]> {
        self.duals?.z(t)
    }

    /// An ADMM's multipliers λ_t of knot `t` (`None` for a shooting solver, or a knot without
    /// constraint).
    pub fn multipliers(&self, t: usize) -> Option<&'a [f64]> {
        self.duals?.multipliers(t)
    }
}

impl std::ops::Deref for Solution<'_> {
    type Target = SolveReport;
    fn deref(&self) -> &SolveReport {
        &self.report
    }
}

impl std::fmt::Debug for Solution<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Solution")
            .field("report", &self.report)
            .field("horizon", &self.trajectory.horizon())
            .finish_non_exhaustive()
    }
}
