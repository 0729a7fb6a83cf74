//! The dense active-set iterations: the inner primal-dual loop, infeasibility and
//! unboundedness certificates, and the written solution.

use super::*;

/// The most violated side of a row outside W, and how many sides are violated.
struct Violated {
    row: usize,
    sign: f64,
    count: usize,
}

/// The backend status for the inner loop's outcome.
fn status_of(inner: Inner) -> QpStatus {
    match inner {
        Inner::Solved => QpStatus::Solved,
        Inner::Infeasible => QpStatus::PrimalInfeasible,
        Inner::MaxIterations => QpStatus::MaxIterations,
        Inner::Numerical => QpStatus::NumericalError,
        Inner::Inaccurate => QpStatus::SolvedInaccurate,
    }
}

impl DenseActiveSet {
    /// The dual active-set loop on the current W, `xu`, `axu`: each pass moves λ towards the
    /// working set's minimiser and drops a row, or adds the most violated one (see the module
    /// docs).
    pub(super) fn inner(&mut self) -> Inner {
        let Some(prob) = self.prob.take() else {
            return Inner::Infeasible;
        };
        let result = loop {
            if self.iterations >= self.max_iterations {
                break Inner::MaxIterations;
            }
            self.dual_minimiser(&prob);
            if let Some((block, alpha)) = self.blocking_multiplier() {
                self.step_and_drop(block, alpha);
                continue;
            }
            let w = self.w;
            self.lam[..w].copy_from_slice(&self.lam_star[..w]);
            self.refresh_v();
            let Some(worst) = self.most_violated(&prob) else {
                break Inner::Solved;
            };
            let (pick, pick_sign) = (worst.row, worst.sign);
            if self.mnorm2[pick] == 0.0 {
                // A zero row whose bounds exclude 0.
                break Inner::Infeasible;
            }
            let eq = prob.l[pick] == prob.u[pick];
            if !self.add(pick, pick_sign, eq) {
                break self.dependent_row(&prob, pick, pick_sign);
            }
            self.iterations += 1;
            if self.settings.add_all_violated && self.state[pick] != 0 {
                self.add_other_violated(&prob, worst.count);
            }
        };
        self.prob = Some(prob);
        result
    }

    /// λ* = −G_W⁻¹ d_W with d_k = σ_k (b_k − a_kᵀxu), into `lam_star`.
    fn dual_minimiser(&mut self, prob: &QpProblem) {
        let (n, w) = (self.n, self.w);
        for k in 0..w {
            let (row, sign) = (self.w_row[k], self.w_sign[k]);
            let b = Self::bound(prob, row, sign);
            self.lam_star[k] = -sign * (b - self.axu[row]);
        }
        for k in 0..w {
            let r = k * n;
            let s = self.lam_star[k] - dot(&self.ldl[r..r + k], &self.lam_star[..k]);
            self.lam_star[k] = s;
        }
        for k in 0..w {
            self.lam_star[k] /= self.ldl_d[k];
        }
        for i in (0..w).rev() {
            let li = self.lam_star[i];
            for k in 0..i {
                self.lam_star[k] -= self.ldl[i * n + k] * li;
            }
        }
    }

    /// Dual feasibility of λ*: the inequality whose multiplier reaches zero first on the way
    /// from λ to λ*, with the step length, if any does.
    fn blocking_multiplier(&self) -> Option<(usize, f64)> {
        let mut alpha = 1.0f64;
        let mut block = None;
        for k in 0..self.w {
            if !self.w_eq[k] && self.lam_star[k] < -self.settings.dual_tolerance {
                let lk = self.lam[k].max(0.0);
                let a = lk / (lk - self.lam_star[k]);
                if a < alpha {
                    alpha = a;
                    block = Some(k);
                }
            }
        }
        block.map(|k| (k, alpha))
    }

    /// λ moves by `alpha` towards λ* and the blocking row leaves W.
    fn step_and_drop(&mut self, block: usize, alpha: f64) {
        for k in 0..self.w {
            self.lam[k] += alpha * (self.lam_star[k] - self.lam[k]);
        }
        self.lam[block] = 0.0;
        self.remove(block);
        self.iterations += 1;
    }

    /// M v, then the most violated side of a row outside W (scaled by 1/‖m_i‖, i.e. by
    /// distance in v-space); every violated side is listed in `viol`.
    fn most_violated(&mut self, prob: &QpProblem) -> Option<Violated> {
        let (n, m) = (self.n, self.m);
        let tol = self.settings.feasibility_tolerance;
        // M v by columns (contiguous axpys).
        self.mv[..m].fill(0.0);
        for j in 0..n {
            let vj = self.v[j];
            if vj != 0.0 {
                axpy(vj, &self.mcols[j * m..(j + 1) * m], &mut self.mv[..m]);
            }
        }
        let mut worst = 0.0f64;
        let mut pick: Option<Violated> = None;
        let mut count = 0;
        for i in 0..m {
            if self.state[i] != 0 {
                continue;
            }
            let ax = self.mv[i] + self.axu[i];
            let (l, u) = (prob.l[i], prob.u[i]);
            let over = ax - u;
            let under = l - ax;
            for (excess, bound, sign) in [(over, u, 1.0), (under, l, -1.0)] {
                if excess > tol * (1.0 + bound.abs()) {
                    self.viol[count] = (i, sign);
                    count += 1;
                    let score = excess * self.minv[i];
                    if score > worst || pick.is_none() {
                        worst = score;
                        pick = Some(Violated {
                            row: i,
                            sign,
                            count: 0,
                        });
                    }
                }
            }
        }
        pick.map(|p| Violated { count, ..p })
    }

    /// A violated row dependent on W with no multiplier to trade: accepted (flagged
    /// inaccurate) if its violation is within a loose tolerance, else infeasible if the Farkas
    /// certificate z = σ_j e_j + Σ_k p_k σ_k e_{r_k} (Aᵀz = 0) holds on the original data.
    fn dependent_row(&mut self, prob: &QpProblem, pick: usize, pick_sign: f64) -> Inner {
        let tol = self.settings.feasibility_tolerance;
        let b = Self::bound(prob, pick, pick_sign);
        let ax = self.mv[pick] + self.axu[pick];
        let viol = (ax - b).abs();
        let loose = tol.sqrt() * (1.0 + b.abs());
        if viol <= loose {
            return Inner::Inaccurate;
        }
        if self.verify_farkas(prob, pick, pick_sign) {
            Inner::Infeasible
        } else {
            Inner::Numerical
        }
    }

    /// Also adds the other violated rows (the first `count` of `viol`) that are independent
    /// of W (λ = 0 keeps the multipliers dual feasible), saving one λ*/Mv evaluation per row.
    fn add_other_violated(&mut self, prob: &QpProblem, count: usize) {
        for k in 0..count {
            let (row, sign) = self.viol[k];
            if self.state[row] != 0 || self.mnorm2[row] == 0.0 {
                continue;
            }
            let eq = prob.l[row] == prob.u[row];
            if self.try_append(row, sign, eq, 0.0).is_ok() {
                self.iterations += 1;
            }
        }
    }

    /// Checks the infeasibility certificate of a failed add of (pick, sign), whose null
    /// direction over W is in `t2`: `‖Aᵀz‖∞` small relative to `‖z‖·‖A‖` and the bound sum
    /// `Σ z_i b_i` clearly negative relative to its terms.
    pub(super) fn verify_farkas(&mut self, prob: &QpProblem, pick: usize, sign: f64) -> bool {
        let n = self.n;
        let mut amax = 0.0f64;
        for j in 0..n {
            let mut s = sign * prob.a[(pick, j)];
            amax = amax.max(prob.a[(pick, j)].abs());
            for k in 0..self.w {
                let r = self.w_row[k];
                s += self.t2[k] * self.w_sign[k] * prob.a[(r, j)];
                amax = amax.max(prob.a[(r, j)].abs());
            }
            self.t1[j] = s;
        }
        let mut zmax = 1.0f64;
        let mut bsum = sign * Self::bound(prob, pick, sign);
        let mut bscale = Self::bound(prob, pick, sign).abs();
        for k in 0..self.w {
            let r = self.w_row[k];
            let z = self.t2[k] * self.w_sign[k];
            zmax = zmax.max(z.abs());
            let b = Self::bound(prob, r, self.w_sign[k]);
            bsum += z * b;
            bscale = bscale.max((z * b).abs());
        }
        let residual = inf_norm(&self.t1[..n]);
        // Relative tests: an ill-conditioned working set gives large multipliers (|z| ~ 1e5 was
        // seen) with a small relative residual; a spurious certificate of a feasible problem
        // would have a bound sum near zero relative to its terms.
        residual <= 1e-5 * zmax * amax.max(1.0) && bsum < -1e-3 * (1.0 + bscale)
    }

    /// x = xu + L⁻ᵀ v into `t1`.
    pub(super) fn primal_into_t1(&mut self) {
        let n = self.n;
        self.t1[..n].copy_from_slice(&self.v[..n]);
        Self::chol_backward(&self.chol, n, &mut self.t1[..n]);
        for j in 0..n {
            self.t1[j] += self.xu[j];
        }
    }

    /// Recomputes v from the current λ (after a solve, v matches λ already; used on exits).
    pub(super) fn refresh_v(&mut self) {
        let n = self.n;
        self.v[..n].fill(0.0);
        for k in 0..self.w {
            let row = self.w_row[k];
            let c = -self.w_sign[k] * self.lam[k];
            if c != 0.0 {
                axpy(c, &self.mrows[row * n..(row + 1) * n], &mut self.v[..n]);
            }
        }
    }

    /// One solve: the plain dual method when P is positive definite (retried with the
    /// proximal regularisation if it fails numerically), proximal iterations otherwise.
    pub(super) fn solve_impl(&mut self) -> QpStatus {
        let Some(qnorm) = self.begin_solve() else {
            return QpStatus::NumericalError;
        };
        if self.eps == 0.0 {
            let status = self.solve_definite();
            if status != QpStatus::NumericalError {
                return status;
            }
            // P is positive definite but too ill-conditioned for the plain dual method: retry
            // cold with the proximal regularisation.
            if !self.restart_proximal() {
                return QpStatus::NumericalError;
            }
        }
        self.solve_proximal(qnorm)
    }

    /// Factorisation and working set ready for a solve, `qeff = q`; returns ‖q‖∞, or `None`
    /// if P could not be factorised.
    fn begin_solve(&mut self) -> Option<f64> {
        let n = self.n;
        self.iterations = 0;
        if self.factor_dirty {
            self.factorize(false);
        }
        if !self.factor_ok {
            self.t1[..n].fill(f64::NAN);
            return None;
        }
        let rebuild = self.ldl_dirty;
        self.ldl_dirty = false;
        if !self.hot {
            self.clear_working_set();
        }
        self.prepare_working_set(rebuild);
        let prob = self.prob.take()?;
        for j in 0..n {
            self.qeff[j] = prob.q[j];
        }
        let qnorm = (0..n).fold(0.0f64, |a, j| a.max(prob.q[j].abs()));
        self.prob = Some(prob);
        Some(qnorm)
    }

    /// Empties the working set.
    fn clear_working_set(&mut self) {
        for k in 0..self.w {
            self.state[self.w_row[k]] = 0;
        }
        self.w = 0;
    }

    /// The plain dual method (P positive definite), the primal point in `t1` unless it
    /// failed numerically.
    fn solve_definite(&mut self) -> QpStatus {
        self.unconstrained();
        let status = status_of(self.inner());
        if status != QpStatus::NumericalError {
            self.refresh_v();
            self.primal_into_t1();
        }
        status
    }

    /// Refactorises with the proximal term and starts again from an empty working set;
    /// `false` if even that factorisation fails.
    fn restart_proximal(&mut self) -> bool {
        self.factorize(true);
        if !self.factor_ok {
            return false;
        }
        self.hot = false;
        self.clear_working_set();
        self.prepare_working_set(true);
        self.ldl_dirty = false;
        true
    }

    /// Proximal iterations for singular P, until the stationarity residual ε‖x_{k+1} − x_k‖
    /// is below tolerance (relative to `qnorm`), a recession direction shows, or the inner
    /// loop fails.
    fn solve_proximal(&mut self, qnorm: f64) -> QpStatus {
        let n = self.n;
        if !(self.hot && self.sol.status.is_solved()) {
            self.xprox[..n].fill(0.0);
        } else {
            for j in 0..n {
                self.xprox[j] = self.sol.x[j];
            }
        }
        let eps = self.eps;
        let tol = self.settings.stationarity_tolerance * (1.0 + qnorm);
        let mut status = QpStatus::MaxIterations;
        let mut last_residual = f64::INFINITY;
        for _outer in 0..self.settings.max_proximal_iterations {
            let Some(dxn) = self.proximal_step(eps) else {
                return QpStatus::NumericalError;
            };
            let dxn = match dxn {
                Ok(dxn) => dxn,
                Err(failed) => {
                    status = failed;
                    break;
                }
            };
            last_residual = eps * dxn;
            if last_residual <= tol {
                status = QpStatus::Solved;
                break;
            }
            if self.recession_direction(dxn) {
                status = QpStatus::DualInfeasible;
                break;
            }
        }
        if status == QpStatus::MaxIterations && last_residual <= 1e3 * tol {
            // Slow proximal convergence along a nearly flat direction: usable, but flagged.
            status = QpStatus::SolvedInaccurate;
        }
        self.refresh_v();
        self.primal_into_t1();
        status
    }

    /// One proximal iteration about `xprox`: the new point becomes the centre, its move
    /// dx = x − xprox is left in `t2`. Returns ‖dx‖∞, the inner loop's failure status, or
    /// `None` without a problem.
    fn proximal_step(&mut self, eps: f64) -> Option<Result<f64, QpStatus>> {
        let n = self.n;
        let prob = self.prob.as_ref()?;
        for j in 0..n {
            self.qeff[j] = prob.q[j] - eps * self.xprox[j];
        }
        self.unconstrained();
        let inner = self.inner();
        if inner != Inner::Solved {
            return Some(Err(status_of(inner)));
        }
        self.refresh_v();
        self.primal_into_t1();
        for j in 0..n {
            self.t2[j] = self.t1[j] - self.xprox[j];
        }
        let dxn = inf_norm(&self.t2[..n]);
        self.xprox[..n].copy_from_slice(&self.t1[..n]);
        Some(Ok(dxn))
    }

    /// Whether dx (in `t2`, ∞-norm `dxn`) is a direction of unboundedness: Pd ≈ 0, qᵀd < 0 and
    /// d in the recession cone of the constraints.
    pub(super) fn recession_direction(&self, dxn: f64) -> bool {
        let Some(prob) = self.prob.as_ref() else {
            return false;
        };
        let (n, m) = (self.n, self.m);
        if dxn <= 0.0 {
            return false;
        }
        let tol = 1e-7;
        let mut qd = 0.0;
        let mut pscale = 1.0f64;
        for j in 0..n {
            qd += prob.q[j] * self.t2[j] / dxn;
            for i in 0..n {
                pscale = pscale.max(prob.p[(i, j)].abs());
            }
        }
        let qn = (0..n).fold(0.0f64, |a, j| a.max(prob.q[j].abs()));
        if qd >= -tol * (1.0 + qn) {
            return false;
        }
        for i in 0..n {
            let mut pd = 0.0;
            for j in 0..n {
                pd += prob.p[(i, j)] * self.t2[j] / dxn;
            }
            if pd.abs() > tol * pscale {
                return false;
            }
        }
        for i in 0..m {
            let mut ad = 0.0;
            for j in 0..n {
                ad += prob.a[(i, j)] * self.t2[j] / dxn;
            }
            if (prob.u[i].is_finite() && ad > tol) || (prob.l[i].is_finite() && ad < -tol) {
                return false;
            }
        }
        true
    }

    pub(super) fn write_solution(&mut self, status: QpStatus) {
        let (n, m) = (self.n, self.m);
        self.sol.status = status;
        self.sol.iterations = self.iterations;
        for j in 0..n {
            self.sol.x[j] = self.t1[j];
        }
        for i in 0..m {
            self.sol.y[i] = 0.0;
            self.sol.active_set[i] = ActiveBound::Inactive;
        }
        for k in 0..self.w {
            let row = self.w_row[k];
            self.sol.y[row] = self.w_sign[k] * self.lam[k];
            self.sol.active_set[row] = if self.w_eq[k] {
                ActiveBound::Equality
            } else if self.w_sign[k] > 0.0 {
                ActiveBound::Upper
            } else {
                ActiveBound::Lower
            };
        }
        self.sol.objective = match (&self.prob, status.is_solved()) {
            (Some(prob), true) => prob.objective(self.sol.x.as_ref()),
            _ => f64::NAN,
        };
    }
}
