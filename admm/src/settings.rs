//! [`AdmmSettings`] and [`AdmmMode`]: how an ADMM solve runs, validated before a solve.

use serde::{Deserialize, Serialize};
use tompc_core::ProblemError;

/// Which ADMM scheme runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum AdmmMode {
    /// The paper's scheme: a few shooting iterations per ADMM iteration, one scalar ρ (the
    /// scheme of the paper's Table I; [`AdmmSettings::paper`]).
    Paper,
    /// Linearise once, iterate on the LQ (SQP / RTI), per-row ρ, over-relaxation: for warm
    /// starts (MPC), where it is several times faster. From a start whose linearisation
    /// cannot be made feasible it falls back to inexact ADMM iterations.
    Linearized,
    /// SQP whose QP (the constrained LQ of each linearisation) is solved by a stage-wise
    /// primal-dual interior point on the shooting solver's Riccati recursion: each QP to
    /// high accuracy in tens of steps, so the linearisations converge like Newton's method.
    /// For sets with a row form (boxes, polytopes without a cost); others are solved by the
    /// linearized mode. A QP that is infeasible at a point violating the sets is solved with
    /// those rows relaxed toward the point (a restoration; `SolveReport::relaxed_qps`). The
    /// default ([`AdmmSettings::default`]).
    #[default]
    #[serde(rename = "interior_point")]
    InteriorPoint,
}

impl AdmmMode {
    /// The name a config file uses (`paper`, ...).
    pub fn name(self) -> &'static str {
        match self {
            AdmmMode::Paper => "paper",
            AdmmMode::Linearized => "linearized",
            AdmmMode::InteriorPoint => "interior_point",
        }
    }
}

impl std::fmt::Display for AdmmMode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.pad(self.name())
    }
}

/// Settings of the ADMM loop (the shooting solver and QP backend carry their own).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AdmmSettings {
    /// Which scheme runs.
    pub mode: AdmmMode,
    /// Initial penalty ρ (the paper uses 2); per row ρ/s_i² in the linearized mode.
    pub rho: f64,
    /// ADMM iteration budget of one solve (in the linearized mode: inner iterations, summed
    /// over the linearisations).
    pub max_iterations: usize,
    /// Stop when max_i |G_i y − z_i| (in units of s_i in the linearized mode) ≤ this ...
    pub primal_tolerance: f64,
    /// ... and ρ‖z − z_prev‖∞ (scaled likewise) ≤ this.
    pub dual_tolerance: f64,
    /// Paper mode: shooting iterations per ADMM iteration (1 = inexact ADMM).
    pub shooting_iterations: usize,
    /// Rebalance ρ when one residual exceeds the other by `adaptive_rho_ratio`.
    pub adaptive_rho: bool,
    /// Residual ratio that triggers a ρ update.
    pub adaptive_rho_ratio: f64,
    /// Factor by which ρ is scaled up or down.
    pub adaptive_rho_factor: f64,
    /// Wall-clock budget in milliseconds: the solve returns its last iterate with status
    /// `Deadline` when it passes. Default 60 000 ms, a guard against settings that would run
    /// for hours (an MPC sets its own, e.g. a fraction of its period); `None` removes it.
    pub deadline_ms: Option<f64>,
    /// Solve the knots' z-steps in parallel (rayon).
    pub parallel_z_step: bool,
    /// Linearized mode: over-relaxation α in [1, 2) (1 = none).
    pub over_relaxation: f64,
    /// Linearized mode: most linearisations (model derivatives + factorisation) per solve.
    pub max_linearizations: usize,
    /// Linearized mode: most inner iterations on one linearisation (the QP need not be
    /// solved exactly far from the solution: the next linearisation refines it).
    pub max_inner_iterations: usize,
    /// A solve reports `Converged` only when the largest entry of the Lagrangian's reduced
    /// gradient ∂L/∂u (the KKT stationarity residual, with the ADMM's multipliers) is at most
    /// this, besides the plan holding the sets and the dynamics within `primal_tolerance`.
    /// Feasible solves that are not (yet) stationary report `QpConverged`.
    pub stationarity_tolerance: f64,
    /// Linearized mode, real-time iteration (for MPC): the solve ends as soon as a
    /// linearisation's ADMM converged and the plan holds the constraints (`QpConverged`),
    /// re-linearising only to restore it; a step the filter rejects keeps the warm start for
    /// this call (reported) instead of falling back to inexact ADMM: the next call continues.
    pub real_time_iteration: bool,
    /// Linearized mode: rows of box sets whose G y lies farther than `row_window · s_i` from
    /// both bounds are left out of the split (ρ_i = 0: ADMM damps no direction that no bound
    /// touches); they re-enter when they approach a bound. A polytope's rows farther than
    /// `row_window` row units (σ_k = ‖A_k diag(s)‖₂) leave its z-step QP, and the z_i no row
    /// of the QP touches leave the split. ∞ keeps every row.
    pub row_window: f64,
    /// Linearized mode, real-time iteration: the z-step aims this multiple of
    /// `primal_tolerance` (in row units) inside each finite box bound, so the plan of one
    /// linearisation keeps the bounds although its nonlinear rollout departs from the linear
    /// prediction (constraint back-off). 0 aims at the bounds themselves. With a back-off b
    /// the inner iterations stop once G y is within max(1, b − 1) tolerances of z: the LQ
    /// iterate is then inside the true bounds, and the plan is checked against them.
    pub back_off: f64,
}

impl Default for AdmmSettings {
    /// The interior-point mode (SQP with a stage-wise interior point per QP), the best
    /// general method here: on the constrained Panda reach it reaches mim-solvers' CSQP
    /// optimum on every variant and route. Tolerances 1e-6 (row units, and ∂L/∂u); the
    /// other fields as [`AdmmSettings::paper`].
    fn default() -> Self {
        Self {
            mode: AdmmMode::InteriorPoint,
            max_iterations: 2000,
            max_linearizations: 100,
            primal_tolerance: 1e-6,
            dual_tolerance: 1e-6,
            stationarity_tolerance: 1e-6,
            ..Self::paper()
        }
    }
}

impl AdmmSettings {
    /// The paper's scheme with its settings (ρ = 2, 50 iterations of 3 shooting iterations,
    /// tolerances 1e-3): the library's default before the interior-point mode, and what
    /// ToMPC's configs start from.
    pub fn paper() -> Self {
        Self {
            mode: AdmmMode::Paper,
            rho: 2.0,
            max_iterations: 50,
            primal_tolerance: 1e-3,
            dual_tolerance: 1e-3,
            shooting_iterations: 3,
            adaptive_rho: false,
            adaptive_rho_ratio: 10.0,
            adaptive_rho_factor: 5.0,
            deadline_ms: Some(60_000.0),
            parallel_z_step: false,
            over_relaxation: 1.6,
            max_linearizations: 50,
            max_inner_iterations: 50,
            stationarity_tolerance: 1e-4,
            real_time_iteration: false,
            row_window: 0.25,
            back_off: 0.0,
        }
    }
}

/// The ρ a solve accepts.
const RHO_RANGE: (f64, f64) = (1e-8, 1e8);
/// The tolerances a solve accepts.
const TOLERANCE_RANGE: (f64, f64) = (1e-15, 1e3);

impl AdmmSettings {
    /// The linearized mode with the settings of [`AdmmSettings::paper`], except a budget of
    /// 5000 inner iterations (one costs an affine sweep, a linear rollout and the z-steps:
    /// about 40 µs on the Panda at T = 30, so the budget is ~0.2 s; the paper mode's 50
    /// iterations are nonlinear solves).
    pub fn linearized() -> Self {
        Self {
            mode: AdmmMode::Linearized,
            max_iterations: 5000,
            ..Self::paper()
        }
    }

    /// The interior-point mode with its defaults ([`AdmmSettings::default`]).
    pub fn interior_point() -> Self {
        Self::default()
    }

    /// Checks ranges.
    pub fn validate(&self) -> Result<(), ProblemError> {
        let bad = |name, why: &str| {
            Err(ProblemError::InvalidSetting {
                name,
                why: why.into(),
            })
        };
        // beyond these a solve only loses digits: ρ scales the penalty against costs of order
        // one (ADMM's rows are scaled), and a tolerance under 1e-15 is below rounding
        if !(RHO_RANGE.0..=RHO_RANGE.1).contains(&self.rho) {
            return bad("rho", "must lie in [1e-8, 1e8]");
        }
        for (name, tol) in [
            ("primal_tolerance", self.primal_tolerance),
            ("dual_tolerance", self.dual_tolerance),
            ("stationarity_tolerance", self.stationarity_tolerance),
        ] {
            if !(TOLERANCE_RANGE.0..=TOLERANCE_RANGE.1).contains(&tol) {
                return bad(name, "must lie in [1e-15, 1e3]");
            }
        }
        if self.max_iterations == 0 {
            return bad("max_iterations", "must be at least 1");
        }
        if self.shooting_iterations == 0 {
            return bad("shooting_iterations", "must be at least 1");
        }
        if !(self.adaptive_rho_ratio > 1.0 && self.adaptive_rho_factor > 1.0) {
            return bad("adaptive_rho_ratio", "ratio and factor must be > 1");
        }
        if !(self.adaptive_rho_factor.is_finite() && self.adaptive_rho_ratio.is_finite()) {
            return bad("adaptive_rho_ratio", "ratio and factor must be finite");
        }
        if let Some(d) = self.deadline_ms {
            if !(0.0..=1e9).contains(&d) {
                return bad("deadline_ms", "must be in [0, 1e9] ms");
            }
        }
        if !(self.over_relaxation >= 1.0 && self.over_relaxation < 2.0) {
            return bad("over_relaxation", "must be in [1, 2)");
        }
        if self.max_linearizations == 0 {
            return bad("max_linearizations", "must be at least 1");
        }
        if self.max_inner_iterations == 0 {
            return bad("max_inner_iterations", "must be at least 1");
        }
        if !(self.row_window >= 0.0) {
            return bad("row_window", "must be ≥ 0 (∞: every row in the split)");
        }
        if !(0.0..=10.0).contains(&self.back_off) {
            return bad(
                "back_off",
                "must lie in [0, 10] (a multiple of primal_tolerance)",
            );
        }
        Ok(())
    }
}
