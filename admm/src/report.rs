//! What an ADMM solve reports: [`AdmmReport`] with its [`AdmmStatus`], time split
//! ([`AdmmTiming`]) and KKT residuals, the per-iteration log line, and [`AdmmError`].

use serde::{Deserialize, Serialize};
use tompc_core::qp::QpError;
use tompc_core::{ProblemError, SolveError};

/// How an ADMM solve ended. Shown and serialised by [`AdmmStatus::name`] (`converged`,
/// `qp_converged`, `max_iterations`, `deadline`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AdmmStatus {
    /// Certified: the plan satisfies the KKT conditions of the constrained problem to
    /// tolerance (sets and dynamics within `primal_tolerance`, stationarity within
    /// `stationarity_tolerance`; see [`KktResiduals`]).
    Converged,
    /// Feasible, not certified stationary: the ADMM met its residual tolerances and the plan
    /// holds the constraints within the primal tolerance, but the KKT stationarity residual
    /// is above `stationarity_tolerance` (paper mode's residual stop, or a real-time
    /// iteration that ends at the first feasible linearisation).
    QpConverged,
    /// Iteration budget exhausted; the constraints may be violated by `primal_residual`.
    MaxIterations,
    /// The wall-clock deadline passed; the last iterate is returned.
    Deadline,
}

impl AdmmStatus {
    /// Its name in reports, logs and serialised data (`converged`, ...).
    pub fn name(self) -> &'static str {
        match self {
            AdmmStatus::Converged => "converged",
            AdmmStatus::QpConverged => "qp_converged",
            AdmmStatus::MaxIterations => "max_iterations",
            AdmmStatus::Deadline => "deadline",
        }
    }

    /// True for `Converged` and `QpConverged`: the plan meets the constraints to tolerance.
    pub fn is_feasible(self) -> bool {
        matches!(self, AdmmStatus::Converged | AdmmStatus::QpConverged)
    }
}

impl std::fmt::Display for AdmmStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.pad(self.name())
    }
}

/// One line of the ADMM log.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AdmmIteration {
    /// Iteration, from 1.
    pub iteration: usize,
    /// Linearisation it belongs to (linearized mode; 0 in paper mode).
    pub linearization: usize,
    /// ‖G y − z‖∞ (row units in the linearized mode).
    pub primal_residual: f64,
    /// ρ‖z − z_prev‖∞.
    pub dual_residual: f64,
    /// ρ used in this iteration.
    pub rho: f64,
    /// Shooting cost (penalty included) after the y-step (paper mode), or the stopping
    /// measure Σ‖Q_u‖² of the LQ re-solve (linearized mode).
    pub shooting_cost: f64,
    /// The y-step ended well (paper mode: no `Stalled` status; linearized: always true).
    pub y_step_ok: bool,
    /// Knots whose z-step QP failed in this iteration (their z and duals were kept).
    pub z_step_failures: usize,
    /// Time in the y-step (s).
    pub y_step_seconds: f64,
    /// Time in the z-step (s).
    pub z_step_seconds: f64,
}

/// Where a solve's time went (seconds).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct AdmmTiming {
    /// Model evaluation and derivatives, and the first factorisation of each linearisation
    /// (paper mode: 0, all y-step time is in `inner`).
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

impl std::ops::AddAssign for AdmmTiming {
    fn add_assign(&mut self, o: Self) {
        self.linearize += o.linearize;
        self.refactor += o.refactor;
        self.inner += o.inner;
        self.z_step += o.z_step;
        self.nonlinear_step += o.nonlinear_step;
    }
}

impl AdmmTiming {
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

/// Summary of an ADMM solve.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AdmmReport {
    /// How it ended.
    pub status: AdmmStatus,
    /// ADMM iterations taken (inner iterations in the linearized mode).
    pub iterations: usize,
    /// Linearisations (linearized mode; 0 in paper mode).
    pub linearizations: usize,
    /// Paper mode: the final ‖G y − z‖∞. Linearized mode: the returned plan's largest
    /// violation of the knot sets, in row units (what "the plan holds the constraints to
    /// tolerance" is judged by).
    pub primal_residual: f64,
    /// Final dual residual.
    pub dual_residual: f64,
    /// Final ρ.
    pub rho: f64,
    /// Cost of the returned y, penalty excluded (NaN if not evaluated).
    pub cost: f64,
    /// y-steps that ended badly (paper: `Stalled`; linearized: a nonlinear step with no
    /// acceptable step length).
    pub y_step_failures: usize,
    /// z-step QPs that failed (the knot kept its z and duals for that iteration).
    pub z_step_failures: usize,
    /// Where the time went.
    pub timing: AdmmTiming,
    /// First-order optimality of the plan, as last evaluated in this solve (`None`: not
    /// evaluated, e.g. a solve that ended by its budget before its first check).
    pub kkt: Option<KktResiduals>,
}

/// KKT residuals of a plan (what `Converged` is judged by).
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
    /// Rows with a nonzero multiplier: the size of the active set
    /// ([`Admm::active_set`](crate::Admm::active_set) lists them).
    pub active_rows: usize,
}

/// Errors of an ADMM solve.
#[derive(Debug, thiserror::Error)]
pub enum AdmmError {
    /// Constraints, settings or dimensions are invalid (checked before solving).
    #[error(transparent)]
    Problem(#[from] ProblemError),
    /// The y-step failed.
    #[error("y-step: {0}")]
    Shooting(#[from] SolveError),
    /// A z-step QP failed at a knot.
    #[error("z-step at knot {knot}: {source}")]
    Qp {
        /// The knot.
        knot: usize,
        /// The backend's error.
        source: QpError,
    },
}
