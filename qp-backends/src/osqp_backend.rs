//! OSQP backend (ADMM, C library through the `osqp` 0.6 crate; cargo feature `osqp`).
//!
//! The dense data are passed with a full (dense) sparsity pattern, `P` as its upper triangle, so
//! every later update keeps the pattern and goes through OSQP's in-place update functions; the
//! KKT factorisation is redone only when `P` or `A` change. Infinite bounds are clamped to OSQP's
//! infinity (1e30). OSQP warm starts from its previous iterate by default; an explicit
//! [`WarmStart`] sets `x`/`y`, and [`QpBackend::cold_start`] resets them to zero.

use std::borrow::Cow;

use crate::set_up;
use faer::{ColRef, MatRef};
use osqp::{CscMatrix, Problem, Settings, Status};
use tompc_core::qp::{
    ActiveBound, QpBackend, QpError, QpProblem, QpSettings, QpSolution, QpStatus, WarmStart,
};
use tompc_core::ExternalError;

/// OSQP's representation of an infinite bound.
const OSQP_INFTY: f64 = 1e30;

/// The OSQP backend (`"osqp"`).
pub struct OsqpBackend {
    settings: QpSettings,
    prob: Option<QpProblem>,
    p_indptr: Vec<usize>,
    p_indices: Vec<usize>,
    p_data: Vec<f64>,
    a_indptr: Vec<usize>,
    a_indices: Vec<usize>,
    a_data: Vec<f64>,
    q: Vec<f64>,
    l: Vec<f64>,
    u: Vec<f64>,
    /// Zeros for cold starts (max(n, m) long).
    zeros: Vec<f64>,
    solver: Option<Problem>,
    polish: bool,
    sol: QpSolution,
}

fn backend_error(error: osqp::SetupError) -> QpError {
    QpError::Backend {
        backend: "osqp",
        source: ExternalError::new(error),
    }
}

impl OsqpBackend {
    /// An OSQP backend with the given settings (`eps_abs`/`eps_rel` are OSQP's tolerances;
    /// polishing is on so a converged answer is refined to active-set accuracy).
    pub fn new(settings: QpSettings) -> Self {
        Self {
            settings,
            prob: None,
            p_indptr: Vec::new(),
            p_indices: Vec::new(),
            p_data: Vec::new(),
            a_indptr: Vec::new(),
            a_indices: Vec::new(),
            a_data: Vec::new(),
            q: Vec::new(),
            l: Vec::new(),
            u: Vec::new(),
            zeros: Vec::new(),
            solver: None,
            polish: true,
            sol: QpSolution::new(0, 0),
        }
    }

    /// Switches OSQP's solution polishing (on by default). Off is faster but leaves ADMM's
    /// accuracy (`eps_abs`/`eps_rel`); takes effect at the next [`QpBackend::setup`].
    pub fn with_polish(mut self, polish: bool) -> Self {
        self.polish = polish;
        self
    }

    fn osqp_settings(&self) -> Settings {
        let s = &self.settings;
        // OSQP's infeasibility tolerances default to 1e-4, loose enough to call a bounded
        // problem with nearly flat directions dual infeasible; tie them to the accuracy asked.
        let eps_inf = (s.eps_abs * 1e3).clamp(1e-6, 1e-4);
        Settings::default()
            .verbose(s.verbose)
            .eps_abs(s.eps_abs)
            .eps_rel(s.eps_rel)
            .eps_prim_inf(eps_inf)
            .eps_dual_inf(eps_inf)
            .max_iter(
                s.max_iterations
                    .map_or(20_000, |k| k.min(u32::MAX as usize) as u32),
            )
            .polish(self.polish)
            .warm_start(true)
    }

    fn fill_p(&mut self, p: MatRef<'_, f64>) {
        let n = p.nrows();
        let mut k = 0;
        for j in 0..n {
            for i in 0..=j {
                self.p_data[k] = 0.5 * (p[(i, j)] + p[(j, i)]);
                k += 1;
            }
        }
    }

    fn fill_a(&mut self, a: MatRef<'_, f64>) {
        let (m, n) = (a.nrows(), a.ncols());
        for j in 0..n {
            for i in 0..m {
                self.a_data[j * m + i] = a[(i, j)];
            }
        }
    }

    fn fill_bounds(&mut self, l: ColRef<'_, f64>, u: ColRef<'_, f64>) {
        for i in 0..l.nrows() {
            self.l[i] = l[i].max(-OSQP_INFTY);
            self.u[i] = u[i].min(OSQP_INFTY);
        }
    }
}

impl QpBackend for OsqpBackend {
    fn name(&self) -> &'static str {
        "osqp"
    }

    fn setup(&mut self, problem: &QpProblem) -> Result<(), QpError> {
        self.settings.validate()?;
        problem.validate()?;
        let (n, m) = (problem.n(), problem.m());
        self.p_indptr = (0..=n).map(|j| j * (j + 1) / 2).collect();
        self.p_indices = (0..n).flat_map(|j| 0..=j).collect();
        self.p_data = vec![0.0; n * (n + 1) / 2];
        self.a_indptr = (0..=n).map(|j| j * m).collect();
        self.a_indices = (0..n).flat_map(|_| 0..m).collect();
        self.a_data = vec![0.0; m * n];
        self.q = (0..n).map(|j| problem.q[j]).collect();
        self.l = vec![0.0; m];
        self.u = vec![0.0; m];
        self.zeros = vec![0.0; n.max(m)];
        self.fill_p(problem.p.as_ref());
        self.fill_a(problem.a.as_ref());
        self.fill_bounds(problem.l.as_ref(), problem.u.as_ref());
        let p = CscMatrix {
            nrows: n,
            ncols: n,
            indptr: Cow::Borrowed(&self.p_indptr),
            indices: Cow::Borrowed(&self.p_indices),
            data: Cow::Borrowed(&self.p_data),
        };
        let a = CscMatrix {
            nrows: m,
            ncols: n,
            indptr: Cow::Borrowed(&self.a_indptr),
            indices: Cow::Borrowed(&self.a_indices),
            data: Cow::Borrowed(&self.a_data),
        };
        let solver = Problem::new(p, &self.q, a, &self.l, &self.u, &self.osqp_settings())
            .map_err(backend_error)?;
        self.solver = Some(solver);
        self.prob = Some(problem.clone());
        self.sol = QpSolution::new(n, m);
        Ok(())
    }

    fn problem(&self) -> Option<&QpProblem> {
        self.prob.as_ref()
    }

    fn update_p(&mut self, p: MatRef<'_, f64>) -> Result<(), QpError> {
        set_up(&mut self.prob)?.set_p(p)?;
        self.fill_p(p);
        let n = p.nrows();
        let csc = CscMatrix {
            nrows: n,
            ncols: n,
            indptr: Cow::Borrowed(&self.p_indptr),
            indices: Cow::Borrowed(&self.p_indices),
            data: Cow::Borrowed(&self.p_data),
        };
        if let Some(solver) = self.solver.as_mut() {
            solver.update_P(csc);
        }
        Ok(())
    }

    fn update_q(&mut self, q: ColRef<'_, f64>) -> Result<(), QpError> {
        set_up(&mut self.prob)?.set_q(q)?;
        for j in 0..q.nrows() {
            self.q[j] = q[j];
        }
        if let Some(solver) = self.solver.as_mut() {
            solver.update_lin_cost(&self.q);
        }
        Ok(())
    }

    fn update_a(&mut self, a: MatRef<'_, f64>) -> Result<(), QpError> {
        set_up(&mut self.prob)?.set_a(a)?;
        self.fill_a(a);
        let csc = CscMatrix {
            nrows: a.nrows(),
            ncols: a.ncols(),
            indptr: Cow::Borrowed(&self.a_indptr),
            indices: Cow::Borrowed(&self.a_indices),
            data: Cow::Borrowed(&self.a_data),
        };
        if let Some(solver) = self.solver.as_mut() {
            solver.update_A(csc);
        }
        Ok(())
    }

    fn update_bounds(&mut self, l: ColRef<'_, f64>, u: ColRef<'_, f64>) -> Result<(), QpError> {
        set_up(&mut self.prob)?.set_bounds(l, u)?;
        self.fill_bounds(l, u);
        if let Some(solver) = self.solver.as_mut() {
            solver.update_bounds(&self.l, &self.u);
        }
        Ok(())
    }

    fn warm_start(&mut self, warm: WarmStart<'_>) -> Result<(), QpError> {
        let (n, m) = self.dims().ok_or(QpError::NotSetUp)?;
        warm.check(n, m)?;
        if let Some(x) = warm.x {
            // Reuse the solution buffer as contiguous storage.
            self.sol.x.as_mut().copy_from(x);
            if let (Some(solver), Some(xs)) =
                (self.solver.as_mut(), self.sol.x.as_ref().try_as_col_major())
            {
                solver.warm_start_x(xs.as_slice());
            }
        }
        if let Some(y) = warm.y {
            self.sol.y.as_mut().copy_from(y);
            if let (Some(solver), Some(ys)) =
                (self.solver.as_mut(), self.sol.y.as_ref().try_as_col_major())
            {
                solver.warm_start_y(ys.as_slice());
            }
        }
        Ok(())
    }

    fn cold_start(&mut self) {
        let Some((n, m)) = self.dims() else {
            return;
        };
        if let Some(solver) = self.solver.as_mut() {
            solver.warm_start(&self.zeros[..n], &self.zeros[..m]);
        }
    }

    fn solve(&mut self) -> Result<&QpSolution, QpError> {
        let (n, m) = self.dims().ok_or(QpError::NotSetUp)?;
        let solver = self.solver.as_mut().ok_or(QpError::NotSetUp)?;
        let result = solver.solve();
        let status = match &result {
            Status::Solved(_) => QpStatus::Solved,
            Status::SolvedInaccurate(_) => QpStatus::SolvedInaccurate,
            Status::MaxIterationsReached(_) | Status::TimeLimitReached(_) => {
                QpStatus::MaxIterations
            }
            Status::PrimalInfeasible(_) | Status::PrimalInfeasibleInaccurate(_) => {
                QpStatus::PrimalInfeasible
            }
            Status::DualInfeasible(_) | Status::DualInfeasibleInaccurate(_) => {
                QpStatus::DualInfeasible
            }
            _ => QpStatus::NumericalError,
        };
        self.sol.status = status;
        self.sol.iterations = result.iter() as usize;
        // `Status::solution()` is only `Some` for `Solved`; the iterate of an inaccurate or
        // iteration-limited run is still the best available answer.
        let iterate = match &result {
            Status::Solved(s)
            | Status::SolvedInaccurate(s)
            | Status::MaxIterationsReached(s)
            | Status::TimeLimitReached(s) => Some(s.clone()),
            _ => None,
        };
        if let Some(s) = iterate {
            let (x, y) = (s.x(), s.y());
            for (j, &xj) in x.iter().enumerate().take(n) {
                self.sol.x[j] = xj;
            }
            for (i, &yi) in y.iter().enumerate().take(m) {
                self.sol.y[i] = yi;
            }
        }
        if let Some(prob) = self.prob.as_ref() {
            for i in 0..m {
                let yi = self.sol.y[i];
                self.sol.active_set[i] = if prob.l[i] == prob.u[i] {
                    ActiveBound::Equality
                } else if yi > 0.0 {
                    ActiveBound::Upper
                } else if yi < 0.0 {
                    ActiveBound::Lower
                } else {
                    ActiveBound::Inactive
                };
            }
            // As for Clarabel: never pass on a "solved" answer that is not feasible.
            if status.is_solved() && !crate::primal_feasible(prob, &self.sol, self.settings.eps_abs)
            {
                self.sol.status = QpStatus::NumericalError;
            }
            self.sol.objective = if self.sol.status.is_solved() {
                prob.objective(self.sol.x.as_ref())
            } else {
                f64::NAN
            };
        }
        Ok(&self.sol)
    }

    fn solution(&self) -> &QpSolution {
        &self.sol
    }
}
