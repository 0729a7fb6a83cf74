//! Quadratic programs and the [`QpBackend`] trait.
//!
//! A QP here is `min ½ zᵀPz + qᵀz  s.t.  l ≤ Az ≤ u` with dense data: `P` (n×n, symmetric,
//! positive semidefinite), `q` (n), `A` (m×n), and bounds `l`, `u` (m) that may be infinite
//! (`-∞`/`+∞` drop a side) or equal (`l = u`, an equality row). ADMM's z-step (paper (32)) solves
//! hundreds of such small QPs per MPC cycle, so the trait is built for re-solving: a backend is
//! [`setup`](QpBackend::setup) once for a size, its data are then updated in place
//! (`update_*`), and each [`solve`](QpBackend::solve) is hot-started from the previous answer (or
//! from an explicit [`WarmStart`]) unless [`cold_start`](QpBackend::cold_start) was asked for.
//!
//! Sign convention of the duals (as OSQP): a solution `(x, y)` satisfies
//! `Px + q + Aᵀy = 0`, with `y_i ≥ 0` where the upper bound is active, `y_i ≤ 0` where the lower
//! bound is active, and `y_i = 0` where row `i` is inactive.
//!
//! Every input is validated before it reaches a solver: shapes, symmetry of `P`, `l ≤ u`, no NaN
//! and no infinity outside the bounds; bad input is a typed [`QpError`], never a panic.

mod checks;

use crate::error::{DimensionError, ExternalError};
pub use checks::*;
use faer::{Col, ColRef, Mat, MatRef};
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Relative tolerance of the symmetry check on `P`: `|P_ij − P_ji| ≤ tol · (1 + max(|P_ij|, |P_ji|))`.
///
/// Backends read both triangles (the dense backend symmetrises, the sparse ones keep the upper
/// triangle), so a visibly non-symmetric `P` is rejected rather than silently reinterpreted.
pub const SYMMETRY_TOLERANCE: f64 = 1e-9;

/// Errors raised on bad QP input (checked before solving) or by a backend that cannot run.
#[derive(Clone, Debug, PartialEq, Error)]
#[non_exhaustive]
pub enum QpError {
    /// `P` is not square.
    #[error("P must be square, got {rows}x{cols}")]
    NonSquareP {
        /// Rows of the given `P`.
        rows: usize,
        /// Columns of the given `P`.
        cols: usize,
    },
    /// `P` is not symmetric (beyond [`SYMMETRY_TOLERANCE`]).
    #[error("P must be symmetric: P[{row},{col}] = {upper} but P[{col},{row}] = {lower}")]
    NonSymmetricP {
        /// Row of the first offending entry (upper triangle).
        row: usize,
        /// Column of the first offending entry (upper triangle).
        col: usize,
        /// `P[row, col]`.
        upper: f64,
        /// `P[col, row]`.
        lower: f64,
    },
    /// A vector does not have the length the problem (or the set-up backend) expects; `what`
    /// names it (`"q"`, `"l"`, `"u"`, `"x"`, `"y"`, `"active_set"`, or the problem's `n`, `m`).
    #[error(transparent)]
    Dimension(#[from] DimensionError),
    /// A matrix does not have the shape the problem (or the set-up backend) expects.
    #[error("{what}: expected a {}×{} matrix, got {}×{}", expected.0, expected.1, got.0, got.1)]
    Shape {
        /// Which matrix (`"P"` or `"A"`).
        what: &'static str,
        /// Expected (rows, columns).
        expected: (usize, usize),
        /// Given (rows, columns).
        got: (usize, usize),
    },
    /// A bound pair is empty or meaningless: `l_i > u_i`, `l_i = +∞` or `u_i = −∞`.
    #[error("constraint {index}: invalid bounds l = {lower}, u = {upper} (need l <= u, l < +inf, u > -inf)")]
    InvalidBounds {
        /// Row of the constraint.
        index: usize,
        /// `l[index]`.
        lower: f64,
        /// `u[index]`.
        upper: f64,
    },
    /// A NaN anywhere, or an infinity in `P`, `q`, `A` or a warm start.
    #[error("{what}[{row},{col}] is not finite: {value}")]
    NotFinite {
        /// Which datum.
        what: &'static str,
        /// Row of the entry.
        row: usize,
        /// Column of the entry (0 for vectors).
        col: usize,
        /// The offending value.
        value: f64,
    },
    /// Settings out of range.
    #[error("invalid QP settings: {0}")]
    InvalidSettings(String),
    /// A data update or a solve was requested before [`QpBackend::setup`].
    #[error("QP backend used before setup()")]
    NotSetUp,
    /// The backend is not available in this build (e.g. OSQP without the cargo feature).
    #[error("QP backend `{backend}` is not available: {reason}")]
    Unavailable {
        /// Backend name.
        backend: &'static str,
        /// Why, and how to get it.
        reason: String,
    },
    /// The underlying solver refused the data or failed outside of a status it can report.
    #[error("QP backend `{backend}` failed: {source}")]
    Backend {
        /// Backend name.
        backend: &'static str,
        /// The solver's own error, typed ([`ExternalError::downcast_ref`] gives it back).
        source: ExternalError,
    },
}

/// How a solve ended. Only [`QpStatus::Solved`] (and, weaker, [`QpStatus::SolvedInaccurate`])
/// mean the primal/dual solutions are usable. Shown and serialised by [`QpStatus::name`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum QpStatus {
    /// No solve has run yet (or the last one was reset by a data update of another size).
    #[default]
    Unsolved,
    /// Solved to the backend's tolerances.
    Solved,
    /// The backend stopped with a solution of reduced accuracy (OSQP/Clarabel "inaccurate").
    SolvedInaccurate,
    /// No `z` satisfies `l ≤ Az ≤ u`.
    PrimalInfeasible,
    /// The objective is unbounded below on the feasible set.
    DualInfeasible,
    /// Iteration limit reached before convergence.
    MaxIterations,
    /// The solver broke down numerically (singular system, no progress, ...).
    NumericalError,
}

impl QpStatus {
    /// Its name in reports, logs and serialised data (`unsolved`, ...).
    pub fn name(self) -> &'static str {
        match self {
            QpStatus::Unsolved => "unsolved",
            QpStatus::Solved => "solved",
            QpStatus::SolvedInaccurate => "solved_inaccurate",
            QpStatus::PrimalInfeasible => "primal_infeasible",
            QpStatus::DualInfeasible => "dual_infeasible",
            QpStatus::MaxIterations => "max_iterations",
            QpStatus::NumericalError => "numerical_error",
        }
    }

    /// `true` for [`QpStatus::Solved`] and [`QpStatus::SolvedInaccurate`].
    pub fn is_solved(self) -> bool {
        matches!(self, QpStatus::Solved | QpStatus::SolvedInaccurate)
    }
}

impl std::fmt::Display for QpStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.pad(self.name())
    }
}

/// State of one constraint row at a solution; the active set an active-set backend hot-starts
/// from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ActiveBound {
    /// Neither bound is active (`y_i = 0`).
    #[default]
    Inactive,
    /// `a_iᵀz = l_i` is active (`y_i ≤ 0`).
    Lower,
    /// `a_iᵀz = u_i` is active (`y_i ≥ 0`).
    Upper,
    /// Equality row (`l_i = u_i`), always active.
    Equality,
}

/// Result of a solve: status, effort, objective and the primal/dual pair.
///
/// Backends own one preallocated `QpSolution` and overwrite it on each solve (no allocation).
#[derive(Clone, Debug, PartialEq)]
pub struct QpSolution {
    /// How the solve ended.
    pub status: QpStatus,
    /// Iterations of the backend (active-set changes for the dense backend, interior-point or
    /// ADMM iterations for Clarabel/OSQP).
    pub iterations: usize,
    /// `½ xᵀPx + qᵀx` at `x` (NaN when not solved).
    pub objective: f64,
    /// Primal solution `x` (length n).
    pub x: Col<f64>,
    /// Dual solution `y` (length m), sign convention of the module docs.
    pub y: Col<f64>,
    /// Active set at the solution (length m), as reported or inferred from `y` and `Ax`.
    pub active_set: Vec<ActiveBound>,
}

impl QpSolution {
    /// An unsolved, zeroed solution for `n` variables and `m` constraints.
    pub fn new(n: usize, m: usize) -> Self {
        Self {
            status: QpStatus::Unsolved,
            iterations: 0,
            objective: f64::NAN,
            x: Col::zeros(n),
            y: Col::zeros(m),
            active_set: vec![ActiveBound::Inactive; m],
        }
    }
}

/// A starting point for the next solve. Every field is optional; borrowed, so building one does
/// not allocate.
///
/// Interior-point backends (Clarabel) ignore it; OSQP uses `x`/`y`; the dense active-set backend
/// uses `active_set`, or else infers one from the signs of `y`.
#[derive(Clone, Copy, Debug, Default)]
pub struct WarmStart<'a> {
    /// Primal guess (length n).
    pub x: Option<ColRef<'a, f64>>,
    /// Dual guess (length m).
    pub y: Option<ColRef<'a, f64>>,
    /// Active-set guess (length m).
    pub active_set: Option<&'a [ActiveBound]>,
}

impl WarmStart<'_> {
    /// Checks the guesses against the set-up sizes: `x` finite of length n, `y` finite of
    /// length m, `active_set` of length m. Every backend validates with this before using any.
    pub fn check(&self, n: usize, m: usize) -> Result<(), QpError> {
        if let Some(x) = self.x {
            check_finite_col("x", x, n)?;
        }
        if let Some(y) = self.y {
            check_finite_col("y", y, m)?;
        }
        if let Some(a) = self.active_set {
            if a.len() != m {
                return Err(DimensionError::new("active_set", m, a.len()).into());
            }
        }
        Ok(())
    }
}

/// Settings shared by every backend; `serde`-deserialisable so one config file sets them.
/// Backend-specific knobs live on the backends' own constructors.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct QpSettings {
    /// Absolute tolerance on primal and dual residuals.
    pub eps_abs: f64,
    /// Relative tolerance on primal and dual residuals.
    pub eps_rel: f64,
    /// Iteration limit; `None` uses the backend's default.
    pub max_iterations: Option<usize>,
    /// Let the backend print its log.
    pub verbose: bool,
}

impl Default for QpSettings {
    fn default() -> Self {
        Self {
            eps_abs: 1e-8,
            eps_rel: 1e-8,
            max_iterations: None,
            verbose: false,
        }
    }
}

impl QpSettings {
    /// Checks the tolerances are positive and finite and the iteration limit is non-zero.
    pub fn validate(&self) -> Result<(), QpError> {
        if !(self.eps_abs.is_finite() && self.eps_abs > 0.0) {
            return Err(QpError::InvalidSettings(format!(
                "eps_abs must be positive and finite, got {}",
                self.eps_abs
            )));
        }
        if !(self.eps_rel.is_finite() && self.eps_rel >= 0.0) {
            return Err(QpError::InvalidSettings(format!(
                "eps_rel must be non-negative and finite, got {}",
                self.eps_rel
            )));
        }
        if self.max_iterations == Some(0) {
            return Err(QpError::InvalidSettings(
                "max_iterations must be at least 1".to_string(),
            ));
        }
        Ok(())
    }
}

/// Residuals of the KKT conditions of a candidate primal/dual pair, in the ∞-norm.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct KktResiduals {
    /// Largest bound violation of `Ax` (0 when feasible).
    pub primal: f64,
    /// `‖Px + q + Aᵀy‖∞`, and any dual of the wrong sign for an infinite bound.
    pub dual: f64,
    /// Largest `|y_i| ·` distance of `a_iᵀx` to the bound `y_i` multiplies.
    pub complementarity: f64,
}

/// A dense QP `min ½ zᵀPz + qᵀz s.t. l ≤ Az ≤ u`.
///
/// The fields are public so callers can fill them in place; [`QpProblem::validate`] (called by
/// every backend's `setup`/`update`) checks them.
#[derive(Clone, Debug, PartialEq)]
pub struct QpProblem {
    /// Quadratic cost, n×n symmetric positive semidefinite.
    pub p: Mat<f64>,
    /// Linear cost, length n.
    pub q: Col<f64>,
    /// Constraint matrix, m×n.
    pub a: Mat<f64>,
    /// Lower bounds, length m, may be `-∞`.
    pub l: Col<f64>,
    /// Upper bounds, length m, may be `+∞`.
    pub u: Col<f64>,
}

impl QpProblem {
    /// A problem with `n` variables and `m` free constraint rows: zero data, `l = −∞`, `u = +∞`.
    pub fn new(n: usize, m: usize) -> Self {
        Self {
            p: Mat::zeros(n, n),
            q: Col::zeros(n),
            a: Mat::zeros(m, n),
            l: Col::full(m, f64::NEG_INFINITY),
            u: Col::full(m, f64::INFINITY),
        }
    }

    /// Box-constrained QP `min ½ zᵀPz + qᵀz s.t. lower ≤ z ≤ upper` (A = I), validated.
    ///
    /// The common z-step shape without coupling constraints (joint limits only).
    pub fn with_box(
        p: MatRef<'_, f64>,
        q: ColRef<'_, f64>,
        lower: ColRef<'_, f64>,
        upper: ColRef<'_, f64>,
    ) -> Result<Self, QpError> {
        let n = q.nrows();
        check_p(p, n)?;
        check_q(q, n)?;
        check_bounds(lower, upper, n)?;
        Ok(Self {
            p: p.to_owned(),
            q: q.to_owned(),
            a: Mat::identity(n, n),
            l: lower.to_owned(),
            u: upper.to_owned(),
        })
    }

    /// Number of variables.
    pub fn n(&self) -> usize {
        self.q.nrows()
    }

    /// Number of constraint rows.
    pub fn m(&self) -> usize {
        self.a.nrows()
    }

    /// Checks shapes, symmetry of `P`, finiteness and `l ≤ u`; the first problem found is returned.
    pub fn validate(&self) -> Result<(), QpError> {
        let n = self.n();
        let m = self.m();
        check_p(self.p.as_ref(), n)?;
        check_q(self.q.as_ref(), n)?;
        check_a(self.a.as_ref(), m, n)?;
        check_bounds(self.l.as_ref(), self.u.as_ref(), m)
    }

    /// Validates `p` against this problem's size and copies it in (no allocation).
    pub fn set_p(&mut self, p: MatRef<'_, f64>) -> Result<(), QpError> {
        check_p(p, self.n())?;
        self.p.as_mut().copy_from(p);
        Ok(())
    }

    /// Validates `q` against this problem's size and copies it in (no allocation).
    pub fn set_q(&mut self, q: ColRef<'_, f64>) -> Result<(), QpError> {
        check_q(q, self.n())?;
        self.q.as_mut().copy_from(q);
        Ok(())
    }

    /// Validates `a` against this problem's size and copies it in (no allocation).
    pub fn set_a(&mut self, a: MatRef<'_, f64>) -> Result<(), QpError> {
        check_a(a, self.m(), self.n())?;
        self.a.as_mut().copy_from(a);
        Ok(())
    }

    /// Validates the bounds against this problem's size and copies them in (no allocation).
    pub fn set_bounds(&mut self, l: ColRef<'_, f64>, u: ColRef<'_, f64>) -> Result<(), QpError> {
        check_bounds(l, u, self.m())?;
        self.l.as_mut().copy_from(l);
        self.u.as_mut().copy_from(u);
        Ok(())
    }

    /// `½ xᵀPx + qᵀx`.
    pub fn objective(&self, x: ColRef<'_, f64>) -> f64 {
        let n = self.n();
        let mut value = 0.0;
        let xs = x.try_as_col_major().map(|c| c.as_slice());
        for j in 0..n {
            let col = self.p.col_as_slice(j);
            let px: f64 = match xs {
                Some(xs) => col.iter().zip(xs).map(|(p, x)| p * x).sum(),
                None => (0..n).map(|i| col[i] * x[i]).sum(),
            };
            value += x[j] * (0.5 * px + self.q[j]);
        }
        value
    }

    /// KKT residuals of `(x, y)` (sign convention of the module docs), for checking any
    /// backend's answer independently of the backend.
    pub fn kkt_residuals(&self, x: ColRef<'_, f64>, y: ColRef<'_, f64>) -> KktResiduals {
        let n = self.n();
        let m = self.m();
        let mut res = KktResiduals::default();
        // Stationarity: Px + q + Aᵀy.
        for j in 0..n {
            let mut g = self.q[j];
            for i in 0..n {
                g += self.p[(j, i)] * x[i];
            }
            for i in 0..m {
                g += self.a[(i, j)] * y[i];
            }
            res.dual = res.dual.max(g.abs());
        }
        for i in 0..m {
            let mut ax = 0.0;
            for j in 0..n {
                ax += self.a[(i, j)] * x[j];
            }
            let (l, u, yi) = (self.l[i], self.u[i], y[i]);
            res.primal = res.primal.max(l - ax).max(ax - u);
            if yi > 0.0 {
                if u.is_finite() {
                    res.complementarity = res.complementarity.max(yi * (u - ax).abs());
                } else {
                    res.dual = res.dual.max(yi);
                }
            } else if yi < 0.0 {
                if l.is_finite() {
                    res.complementarity = res.complementarity.max(-yi * (ax - l).abs());
                } else {
                    res.dual = res.dual.max(-yi);
                }
            }
        }
        res
    }
}

/// A QP solver that is set up once for a size and then re-solved with data updated in place.
///
/// Object safe and `Send`: ADMM is generic over `Q: QpBackend` and also holds
/// `Box<dyn QpBackend>` chosen from a config (`Box<dyn QpBackend>` itself implements the trait).
/// The intended cycle, allocation-free after `setup` for the dense backend:
///
/// ```text
/// backend.setup(&problem)?;          // once per size
/// loop {
///     backend.update_q(q.as_ref())?;  // only what changed
///     let sol = backend.solve()?;     // hot-started from the previous solve
/// }
/// ```
///
/// Updates validate their input and return a typed [`QpError`] before anything is solved.
pub trait QpBackend: Send {
    /// Short backend name (`"dense"`, `"clarabel"`, `"osqp"`).
    fn name(&self) -> &'static str;

    /// Validates `problem`, sizes every workspace for it and takes a copy of its data. Resets
    /// warm-start information. May allocate; call once per size.
    fn setup(&mut self, problem: &QpProblem) -> Result<(), QpError>;

    /// `(n, m)` of the set-up problem, `None` before [`QpBackend::setup`].
    fn dims(&self) -> Option<(usize, usize)> {
        self.problem().map(|p| (p.n(), p.m()))
    }

    /// The backend's current copy of the data, `None` before [`QpBackend::setup`].
    fn problem(&self) -> Option<&QpProblem>;

    /// Replaces `P` (same size, validated).
    fn update_p(&mut self, p: MatRef<'_, f64>) -> Result<(), QpError>;

    /// Replaces `q` (same size, validated).
    fn update_q(&mut self, q: ColRef<'_, f64>) -> Result<(), QpError>;

    /// Replaces `A` (same size, validated).
    fn update_a(&mut self, a: MatRef<'_, f64>) -> Result<(), QpError>;

    /// Replaces `l` and `u` (same size, validated).
    fn update_bounds(&mut self, l: ColRef<'_, f64>, u: ColRef<'_, f64>) -> Result<(), QpError>;

    /// Replaces all data with `problem`'s (same size). Validated as a whole first, so on error
    /// nothing has changed.
    fn update(&mut self, problem: &QpProblem) -> Result<(), QpError> {
        match self.dims() {
            None => return Err(QpError::NotSetUp),
            Some((n, m)) => {
                check_size(n, m, problem)?;
            }
        }
        problem.validate()?;
        self.update_p(problem.p.as_ref())?;
        self.update_q(problem.q.as_ref())?;
        self.update_a(problem.a.as_ref())?;
        self.update_bounds(problem.l.as_ref(), problem.u.as_ref())
    }

    /// Sets the starting point of the next solve (validated against the set-up size). Fields
    /// a backend cannot use are ignored.
    fn warm_start(&mut self, warm: WarmStart<'_>) -> Result<(), QpError>;

    /// Forgets the hot start: the next solve starts from scratch.
    fn cold_start(&mut self);

    /// Solves the current problem. An `Err` means the backend could not run (not set up, failed
    /// internally); infeasibility and iteration limits are statuses of the returned solution.
    fn solve(&mut self) -> Result<&QpSolution, QpError>;

    /// The last solution (status [`QpStatus::Unsolved`] before the first solve).
    fn solution(&self) -> &QpSolution;
}

impl<B: QpBackend + ?Sized> QpBackend for Box<B> {
    fn name(&self) -> &'static str {
        (**self).name()
    }
    fn setup(&mut self, problem: &QpProblem) -> Result<(), QpError> {
        (**self).setup(problem)
    }
    fn dims(&self) -> Option<(usize, usize)> {
        (**self).dims()
    }
    fn problem(&self) -> Option<&QpProblem> {
        (**self).problem()
    }
    fn update_p(&mut self, p: MatRef<'_, f64>) -> Result<(), QpError> {
        (**self).update_p(p)
    }
    fn update_q(&mut self, q: ColRef<'_, f64>) -> Result<(), QpError> {
        (**self).update_q(q)
    }
    fn update_a(&mut self, a: MatRef<'_, f64>) -> Result<(), QpError> {
        (**self).update_a(a)
    }
    fn update_bounds(&mut self, l: ColRef<'_, f64>, u: ColRef<'_, f64>) -> Result<(), QpError> {
        (**self).update_bounds(l, u)
    }
    fn update(&mut self, problem: &QpProblem) -> Result<(), QpError> {
        (**self).update(problem)
    }
    fn warm_start(&mut self, warm: WarmStart<'_>) -> Result<(), QpError> {
        (**self).warm_start(warm)
    }
    fn cold_start(&mut self) {
        (**self).cold_start()
    }
    fn solve(&mut self) -> Result<&QpSolution, QpError> {
        (**self).solve()
    }
    fn solution(&self) -> &QpSolution {
        (**self).solution()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn validation_catches_bad_input() {
        let mut qp = QpProblem::new(2, 1);
        assert!(qp.validate().is_ok());
        qp.p[(0, 1)] = 1.0;
        assert!(matches!(qp.validate(), Err(QpError::NonSymmetricP { .. })));
        qp.p[(1, 0)] = 1.0;
        qp.l[0] = 1.0;
        qp.u[0] = 0.0;
        assert!(matches!(
            qp.validate(),
            Err(QpError::InvalidBounds { index: 0, .. })
        ));
        qp.u[0] = 2.0;
        qp.q[1] = f64::NAN;
        assert!(matches!(
            qp.validate(),
            Err(QpError::NotFinite { what: "q", .. })
        ));
        assert!(matches!(
            check_p(Mat::<f64>::zeros(2, 3).as_ref(), 2),
            Err(QpError::NonSquareP { rows: 2, cols: 3 })
        ));
    }

    #[test]
    fn kkt_of_a_known_solution() {
        // min ½ z² − z s.t. z ≤ 0.5: z = 0.5, y = 0.5.
        let mut qp = QpProblem::new(1, 1);
        qp.p[(0, 0)] = 1.0;
        qp.q[0] = -1.0;
        qp.a[(0, 0)] = 1.0;
        qp.u[0] = 0.5;
        let x = Col::full(1, 0.5);
        let y = Col::full(1, 0.5);
        let r = qp.kkt_residuals(x.as_ref(), y.as_ref());
        assert!(r.primal <= 0.0 && r.dual.abs() < 1e-15 && r.complementarity < 1e-15);
        assert!((qp.objective(x.as_ref()) + 0.375).abs() < 1e-15);
    }
}
