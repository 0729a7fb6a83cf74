//! Clarabel backend (pure-Rust interior point).
//!
//! `l ≤ Az ≤ u` is mapped to Clarabel's conic form `A'z + s = b, s ∈ K` by stacking the
//! equality rows (`s ∈ {0}`), the finite upper bounds (`a_iᵀz ≤ u_i`) and the negated finite
//! lower bounds (`−a_iᵀz ≤ −l_i`) in a non-negative cone; rows with both bounds infinite are
//! dropped. While the pattern of finite bounds stays the same, data updates overwrite the
//! solver's values in place (presolve off, structural zeros kept); a changed pattern rebuilds the
//! solver. Interior-point methods do not warm start: [`QpBackend::warm_start`] is validated and
//! ignored.

use crate::set_up;
use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use faer::{ColRef, MatRef};
use tompc_core::qp::{
    ActiveBound, QpBackend, QpError, QpProblem, QpSettings, QpSolution, QpStatus, WarmStart,
};
use tompc_core::ExternalError;

/// Row kinds in the conic form.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    Free,
    Equality,
    Upper,
    Lower,
    Both,
}

fn kind_of(l: f64, u: f64) -> Kind {
    if l == u {
        Kind::Equality
    } else {
        match (l.is_finite(), u.is_finite()) {
            (false, false) => Kind::Free,
            (false, true) => Kind::Upper,
            (true, false) => Kind::Lower,
            (true, true) => Kind::Both,
        }
    }
}

/// The Clarabel backend (`"clarabel"`).
pub struct ClarabelBackend {
    settings: QpSettings,
    prob: Option<QpProblem>,
    kinds: Vec<Kind>,
    /// Conic rows: (source row, sign) in stacking order.
    rows: Vec<(usize, f64)>,
    n_eq: usize,
    p_vals: Vec<f64>,
    a_vals: Vec<f64>,
    b: Vec<f64>,
    q: Vec<f64>,
    solver: Option<DefaultSolver<f64>>,
    /// Data changed since the solver last saw it.
    dirty: bool,
    sol: QpSolution,
}

impl ClarabelBackend {
    /// A Clarabel backend with the given settings (`eps_abs` sets Clarabel's gap and feasibility
    /// tolerances, `eps_rel` its relative gap tolerance).
    pub fn new(settings: QpSettings) -> Self {
        Self {
            settings,
            prob: None,
            kinds: Vec::new(),
            rows: Vec::new(),
            n_eq: 0,
            p_vals: Vec::new(),
            a_vals: Vec::new(),
            b: Vec::new(),
            q: Vec::new(),
            solver: None,
            dirty: true,
            sol: QpSolution::new(0, 0),
        }
    }

    fn clarabel_settings(&self) -> DefaultSettings<f64> {
        let s = &self.settings;
        DefaultSettings {
            verbose: s.verbose,
            max_iter: s
                .max_iterations
                .map_or(200, |k| k.min(u32::MAX as usize) as u32),
            tol_gap_abs: s.eps_abs,
            tol_gap_rel: s.eps_rel.max(1e-12),
            tol_feas: s.eps_abs,
            // Infeasibility checks start once κ/τ exceeds 1000/tol_ktratio; the default (1e-6)
            // lets some infeasible QPs stall with InsufficientProgress just below that.
            tol_ktratio: 1e-3,
            reduced_tol_ktratio: 1e-2,
            presolve_enable: false,
            input_sparse_dropzeros: false,
            ..DefaultSettings::default()
        }
    }

    /// Recomputes the conic data values from the stored problem (structure in `rows`).
    fn fill_values(&mut self) {
        let Some(prob) = self.prob.as_ref() else {
            return;
        };
        let n = prob.n();
        self.p_vals.clear();
        for j in 0..n {
            for i in 0..=j {
                self.p_vals.push(0.5 * (prob.p[(i, j)] + prob.p[(j, i)]));
            }
        }
        self.a_vals.clear();
        for j in 0..n {
            for &(r, sign) in &self.rows {
                self.a_vals.push(sign * prob.a[(r, j)]);
            }
        }
        self.b.clear();
        for (k, &(r, sign)) in self.rows.iter().enumerate() {
            let bound = if k < self.n_eq || sign > 0.0 {
                prob.u[r]
            } else {
                -prob.l[r]
            };
            self.b.push(bound);
        }
        self.q.clear();
        for j in 0..n {
            self.q.push(prob.q[j]);
        }
    }

    /// Rebuilds the row structure; returns `true` if it changed.
    fn restructure(&mut self) -> bool {
        let Some(prob) = self.prob.as_ref() else {
            return false;
        };
        let m = prob.m();
        let mut changed = self.kinds.len() != m;
        if !changed {
            for i in 0..m {
                if self.kinds[i] != kind_of(prob.l[i], prob.u[i]) {
                    changed = true;
                    break;
                }
            }
        }
        if !changed {
            return false;
        }
        self.kinds.clear();
        self.kinds
            .extend((0..m).map(|i| kind_of(prob.l[i], prob.u[i])));
        self.rows.clear();
        for (i, k) in self.kinds.iter().enumerate() {
            if *k == Kind::Equality {
                self.rows.push((i, 1.0));
            }
        }
        self.n_eq = self.rows.len();
        for (i, k) in self.kinds.iter().enumerate() {
            if matches!(k, Kind::Upper | Kind::Both) {
                self.rows.push((i, 1.0));
            }
        }
        for (i, k) in self.kinds.iter().enumerate() {
            if matches!(k, Kind::Lower | Kind::Both) {
                self.rows.push((i, -1.0));
            }
        }
        true
    }

    fn build_solver(&mut self, n: usize) -> Result<(), QpError> {
        let mrows = self.rows.len();
        let p_colptr: Vec<usize> = (0..=n).map(|j| j * (j + 1) / 2).collect();
        let p_rowval: Vec<usize> = (0..n).flat_map(|j| 0..=j).collect();
        let p = CscMatrix::new(n, n, p_colptr, p_rowval, self.p_vals.clone());
        let a_colptr: Vec<usize> = (0..=n).map(|j| j * mrows).collect();
        let a_rowval: Vec<usize> = (0..n).flat_map(|_| 0..mrows).collect();
        let a = CscMatrix::new(mrows, n, a_colptr, a_rowval, self.a_vals.clone());
        let mut cones = Vec::with_capacity(2);
        if self.n_eq > 0 {
            cones.push(SupportedConeT::ZeroConeT(self.n_eq));
        }
        if mrows > self.n_eq {
            cones.push(SupportedConeT::NonnegativeConeT(mrows - self.n_eq));
        }
        let solver = DefaultSolver::new(&p, &self.q, &a, &self.b, &cones, self.clarabel_settings())
            .map_err(|e| QpError::Backend {
                backend: "clarabel",
                source: ExternalError::new(e),
            })?;
        self.solver = Some(solver);
        Ok(())
    }

    /// Brings the solver up to date with the stored problem: its values updated in place,
    /// or the solver rebuilt when the row structure changed (or an update was refused).
    fn refresh_solver(&mut self, n: usize) -> Result<(), QpError> {
        let changed = self.restructure();
        self.fill_values();
        if changed || self.solver.is_none() {
            return self.build_solver(n);
        }
        let updated = match self.solver.as_mut() {
            Some(solver) => solver
                .update_P(&self.p_vals)
                .and_then(|_| solver.update_A(&self.a_vals))
                .and_then(|_| solver.update_q(&self.q))
                .and_then(|_| solver.update_b(&self.b))
                .is_ok(),
            None => false,
        };
        if !updated {
            self.build_solver(n)?;
        }
        Ok(())
    }

    /// The solver's status, x, the multipliers of the original rows (both sides summed) and
    /// the active set into `sol`.
    fn read_solution(&mut self, n: usize, m: usize) {
        let Some(solver) = self.solver.as_ref() else {
            return;
        };
        let s = &solver.solution;
        self.sol.status = match s.status {
            SolverStatus::Solved => QpStatus::Solved,
            SolverStatus::AlmostSolved => QpStatus::SolvedInaccurate,
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
                QpStatus::PrimalInfeasible
            }
            SolverStatus::DualInfeasible | SolverStatus::AlmostDualInfeasible => {
                QpStatus::DualInfeasible
            }
            SolverStatus::MaxIterations | SolverStatus::MaxTime => QpStatus::MaxIterations,
            _ => QpStatus::NumericalError,
        };
        self.sol.iterations = s.iterations as usize;
        for j in 0..n {
            self.sol.x[j] = s.x[j];
        }
        for i in 0..m {
            self.sol.y[i] = 0.0;
        }
        for (k, &(r, sign)) in self.rows.iter().enumerate() {
            self.sol.y[r] += sign * s.z[k];
        }
        // Active set from the slacks: a side is active where its dual exceeds its slack.
        for i in 0..m {
            self.sol.active_set[i] = ActiveBound::Inactive;
        }
        for (k, &(r, sign)) in self.rows.iter().enumerate() {
            if k < self.n_eq {
                self.sol.active_set[r] = ActiveBound::Equality;
            } else if s.z[k] > s.s[k] {
                self.sol.active_set[r] = if sign > 0.0 {
                    ActiveBound::Upper
                } else {
                    ActiveBound::Lower
                };
            }
        }
    }

    /// Checks Clarabel's verdict on the original data: a numerical error whose last iterate
    /// meets the KKT conditions loosely is reduced accuracy; a "solved" answer that is not
    /// primal feasible is a numerical error.
    fn check_answer(&mut self, n: usize) {
        let Some(p) = &self.prob else {
            return;
        };
        if self.sol.status == QpStatus::NumericalError {
            // Clarabel stops with "insufficient progress" when asked for more accuracy than the
            // data allow; its last iterate is often a good answer.
            let kkt = p.kkt_residuals(self.sol.x.as_ref(), self.sol.y.as_ref());
            let scale = 1.0 + (0..n).fold(0.0f64, |a, j| a.max(p.q[j].abs()));
            let tol = self.settings.eps_abs.sqrt().max(1e-6) * scale;
            if kkt.primal <= tol && kkt.dual <= tol && kkt.complementarity <= tol {
                self.sol.status = QpStatus::SolvedInaccurate;
            }
        }
        if self.sol.status.is_solved() {
            // Clarabel's stopping test is relative to the iterate's norms: on some infeasible
            // problems with nearly flat directions it diverges (|x| ~ 1e5, objective ~ 1e10)
            // and stops with "solved". Never pass on such an answer.
            if !crate::primal_feasible(p, &self.sol, self.settings.eps_abs) {
                self.sol.status = QpStatus::NumericalError;
            }
        }
    }
}

impl QpBackend for ClarabelBackend {
    fn name(&self) -> &'static str {
        "clarabel"
    }

    fn setup(&mut self, problem: &QpProblem) -> Result<(), QpError> {
        self.settings.validate()?;
        problem.validate()?;
        self.prob = Some(problem.clone());
        self.kinds.clear();
        self.solver = None;
        self.dirty = true;
        self.sol = QpSolution::new(problem.n(), problem.m());
        Ok(())
    }

    fn problem(&self) -> Option<&QpProblem> {
        self.prob.as_ref()
    }

    fn update_p(&mut self, p: MatRef<'_, f64>) -> Result<(), QpError> {
        set_up(&mut self.prob)?.set_p(p)?;
        self.dirty = true;
        Ok(())
    }

    fn update_q(&mut self, q: ColRef<'_, f64>) -> Result<(), QpError> {
        set_up(&mut self.prob)?.set_q(q)?;
        self.dirty = true;
        Ok(())
    }

    fn update_a(&mut self, a: MatRef<'_, f64>) -> Result<(), QpError> {
        set_up(&mut self.prob)?.set_a(a)?;
        self.dirty = true;
        Ok(())
    }

    fn update_bounds(&mut self, l: ColRef<'_, f64>, u: ColRef<'_, f64>) -> Result<(), QpError> {
        set_up(&mut self.prob)?.set_bounds(l, u)?;
        self.dirty = true;
        Ok(())
    }

    fn warm_start(&mut self, warm: WarmStart<'_>) -> Result<(), QpError> {
        let (n, m) = self.dims().ok_or(QpError::NotSetUp)?;
        warm.check(n, m)
    }

    fn cold_start(&mut self) {}

    fn solve(&mut self) -> Result<&QpSolution, QpError> {
        let (n, m) = self.dims().ok_or(QpError::NotSetUp)?;
        if self.dirty || self.solver.is_none() {
            self.refresh_solver(n)?;
            self.dirty = false;
        }
        let Some(solver) = self.solver.as_mut() else {
            return Err(QpError::NotSetUp);
        };
        solver.solve();
        self.read_solution(n, m);
        self.check_answer(n);
        self.sol.objective = match (&self.prob, self.sol.status.is_solved()) {
            (Some(p), true) => p.objective(self.sol.x.as_ref()),
            _ => f64::NAN,
        };
        Ok(&self.sol)
    }

    fn solution(&self) -> &QpSolution {
        &self.sol
    }
}
