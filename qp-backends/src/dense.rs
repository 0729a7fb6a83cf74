//! Dense dual active-set QP solver with hot start (our own).
//!
//! # Method
//! With `H = P (+ εI) = L Lᵀ` (Cholesky) and the change of variables `v = Lᵀx + L⁻¹q`, the QP
//! becomes a least-distance problem `min ½‖v‖² s.t. σ m_iᵀv ≤ d_i` over the active rows, where
//! `m_i = L⁻¹a_i` (the rows of `M = A L⁻ᵀ`) and `σ = ±1` picks the upper or lower side of row
//! `i`. Its dual is a non-negative least-squares problem in the multipliers `λ` of a working set
//! `W` of linearly independent constraint sides, solved with an LDLᵀ factorisation of
//! `G_W = M_W M_Wᵀ` that is extended by one row when a constraint is added and refactored from the
//! removed position when one is dropped (the dual active-set scheme of Goldfarb–Idnani, in the
//! least-distance form used by DAQP).
//!
//! One iteration either (a) moves `λ` towards the minimiser `λ*` of the dual on `W` and drops the
//! constraint whose multiplier hits zero first, or, when `λ*` is dual feasible, (b) adds the most
//! violated constraint. Adding a constraint that is linearly dependent on `W` (degenerate or
//! redundant rows, duplicated rows, more active rows than variables) moves `λ` along the null
//! direction of `G_W` until an inequality multiplier of `W` vanishes and swaps it out; if none can
//! vanish, the dependence is a Farkas certificate and the problem is reported primal infeasible.
//! Equality rows are kept in `W` with free-sign multipliers.
//!
//! # Hot start
//! The working set and its factorisation survive between solves. An update of `q` or the bounds
//! keeps the factorisation; an update of `P` or `A` refactors `H` and `M` once and rebuilds the
//! LDLᵀ of the kept working set. So the ADMM z-step, where only `q` changes between iterations,
//! typically needs zero or one active-set change per solve.
//!
//! # Positive semidefinite P
//! If `P` is not numerically positive definite, the solver runs proximal-point iterations
//! `min ½xᵀPx + qᵀx + ε/2‖x − x_k‖²`, each hot-started from the previous working set, until the
//! stationarity residual `ε‖x_{k+1} − x_k‖` of the original problem is below tolerance; a constant
//! drift along a recession direction with `Pd = 0`, `qᵀd < 0` is reported dual infeasible.
//!
//! # Allocation
//! Every buffer is sized in [`QpBackend::setup`]; updates and solves allocate nothing.

use faer::{ColRef, MatRef};
use tompc_core::linalg::{axpy, dot_4way as dot, norm_inf as inf_norm};
use tompc_core::qp::{
    check_finite_col, col_slice, mismatch_error, ActiveBound, QpBackend, QpError, QpProblem,
    QpSettings, QpSolution, QpStatus, WarmStart,
};

/// Tuning of the dense active-set backend. Defaults suit well-scaled problems of tens of
/// variables.
#[derive(Clone, Debug, PartialEq)]
pub struct DenseSettings {
    /// A row counts as violated when it exceeds its bound by more than
    /// `feasibility_tolerance · (1 + |bound|)`.
    pub feasibility_tolerance: f64,
    /// A multiplier counts as negative (the constraint is dropped) below `-dual_tolerance`.
    pub dual_tolerance: f64,
    /// Relative pivot below which a new constraint is treated as linearly dependent on the
    /// working set: `d_new ≤ dependency_tolerance · ‖m_j‖²`.
    pub dependency_tolerance: f64,
    /// Relative pivot below which `P` is treated as singular and regularised.
    pub singular_tolerance: f64,
    /// Proximal weight `ε` (relative to `max(1, max P_ii)`) used when `P` is singular.
    pub proximal_weight: f64,
    /// Stationarity tolerance of the proximal iterations (absolute, scaled by `1 + ‖q‖∞`).
    pub stationarity_tolerance: f64,
    /// Add every violated row that is independent of the working set in one iteration (with
    /// zero multipliers), not only the most violated one. Off by default: on the z-step shape it
    /// tripled the active-set changes of a cold start (most of the rows added get dropped again)
    /// and was ~1.6× slower (`examples/qp_cpu_time.rs` compares both).
    pub add_all_violated: bool,
    /// Limit on active-set changes per solve; `None`: `10 (n + m) + 50`.
    pub max_iterations: Option<usize>,
    /// Limit on proximal iterations per solve (singular `P` only).
    pub max_proximal_iterations: usize,
}

impl Default for DenseSettings {
    fn default() -> Self {
        Self {
            feasibility_tolerance: 1e-9,
            dual_tolerance: 1e-12,
            dependency_tolerance: 1e-11,
            singular_tolerance: 1e-9,
            proximal_weight: 1e-3,
            stationarity_tolerance: 1e-9,
            add_all_violated: false,
            max_iterations: None,
            max_proximal_iterations: 2000,
        }
    }
}

impl DenseSettings {
    /// Dense settings from the backend-independent ones (`eps_abs` sets the feasibility and
    /// stationarity tolerances, never looser than the defaults, 1e-9).
    pub fn from_common(common: &QpSettings) -> Self {
        Self {
            feasibility_tolerance: (common.eps_abs * 0.1).min(1e-9),
            stationarity_tolerance: (common.eps_abs * 0.1).min(1e-9),
            max_iterations: common.max_iterations,
            ..Self::default()
        }
    }

    fn validate(&self) -> Result<(), QpError> {
        let positive = [
            ("feasibility_tolerance", self.feasibility_tolerance),
            ("dual_tolerance", self.dual_tolerance),
            ("dependency_tolerance", self.dependency_tolerance),
            ("singular_tolerance", self.singular_tolerance),
            ("proximal_weight", self.proximal_weight),
            ("stationarity_tolerance", self.stationarity_tolerance),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(QpError::InvalidSettings(format!(
                    "dense: {name} must be positive and finite, got {v}"
                )));
            }
        }
        if self.max_iterations == Some(0) || self.max_proximal_iterations == 0 {
            return Err(QpError::InvalidSettings(
                "dense: iteration limits must be at least 1".to_string(),
            ));
        }
        Ok(())
    }
}

/// Outcome of the inner dual active-set loop.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Inner {
    Solved,
    Infeasible,
    MaxIterations,
    Numerical,
    /// A violated row is dependent on W with no multiplier to trade, yet violated by less than
    /// √tol: accepted, flagged as reduced accuracy.
    Inaccurate,
}

/// The dense dual active-set backend (`"dense"`). See the module docs for the method.
#[derive(Clone, Debug)]
pub struct DenseActiveSet {
    settings: DenseSettings,
    prob: Option<QpProblem>,
    n: usize,
    m: usize,
    /// P or A changed: refactor H, recompute M, rebuild the LDLᵀ of W.
    factor_dirty: bool,
    /// The last factorisation succeeded (P positive semidefinite).
    factor_ok: bool,
    /// The working set was replaced (warm start) or M changed: rebuild its LDLᵀ.
    ldl_dirty: bool,
    /// Hot start from the current working set.
    hot: bool,
    /// Proximal weight in use (0 when P is positive definite).
    eps: f64,
    /// Cholesky factor of H, row-major lower triangle (n×n).
    chol: Vec<f64>,
    /// Rows m_i = L⁻¹a_i, row-major (m×n).
    mrows: Vec<f64>,
    /// The same M = A L⁻ᵀ, column-major (for M v and its own computation).
    mcols: Vec<f64>,
    /// ‖m_i‖².
    mnorm2: Vec<f64>,
    /// 1/‖m_i‖ (0 for zero rows).
    minv: Vec<f64>,
    /// Unconstrained minimiser −H⁻¹q_eff.
    xu: Vec<f64>,
    /// A · xu.
    axu: Vec<f64>,
    /// Effective linear cost (q − εx_k in the proximal iterations).
    qeff: Vec<f64>,
    /// Proximal centre.
    xprox: Vec<f64>,
    /// Working set: row index, side sign, equality flag, multiplier (first `w` entries).
    w: usize,
    w_row: Vec<usize>,
    w_sign: Vec<f64>,
    w_eq: Vec<bool>,
    lam: Vec<f64>,
    lam_star: Vec<f64>,
    /// Unit lower LDLᵀ factor of G_W, row-major with stride n, and its diagonal.
    ldl: Vec<f64>,
    ldl_d: Vec<f64>,
    /// Per row: 0 not in W, +1 upper side in W, -1 lower side in W.
    state: Vec<i8>,
    /// v = −Σ σ_k λ_k m_k and M v (so Ax = mv + axu).
    v: Vec<f64>,
    mv: Vec<f64>,
    /// Violated rows of the current point (row, side).
    viol: Vec<(usize, f64)>,
    /// Scratch (n).
    t1: Vec<f64>,
    t2: Vec<f64>,
    iterations: usize,
    max_iterations: usize,
    sol: QpSolution,
}

impl Default for DenseActiveSet {
    fn default() -> Self {
        Self::new()
    }
}

impl DenseActiveSet {
    /// A backend with default [`DenseSettings`].
    pub fn new() -> Self {
        Self::with_settings(DenseSettings::default())
    }

    /// A backend with the given settings (validated at [`QpBackend::setup`]).
    pub fn with_settings(settings: DenseSettings) -> Self {
        Self {
            settings,
            prob: None,
            n: 0,
            m: 0,
            factor_dirty: true,
            factor_ok: false,
            ldl_dirty: true,
            hot: false,
            eps: 0.0,
            chol: Vec::new(),
            mrows: Vec::new(),
            mcols: Vec::new(),
            mnorm2: Vec::new(),
            minv: Vec::new(),
            xu: Vec::new(),
            axu: Vec::new(),
            qeff: Vec::new(),
            xprox: Vec::new(),
            w: 0,
            w_row: Vec::new(),
            w_sign: Vec::new(),
            w_eq: Vec::new(),
            lam: Vec::new(),
            lam_star: Vec::new(),
            ldl: Vec::new(),
            ldl_d: Vec::new(),
            state: Vec::new(),
            v: Vec::new(),
            mv: Vec::new(),
            viol: Vec::new(),
            t1: Vec::new(),
            t2: Vec::new(),
            iterations: 0,
            max_iterations: 0,
            sol: QpSolution::new(0, 0),
        }
    }

    /// The settings in use.
    pub fn settings(&self) -> &DenseSettings {
        &self.settings
    }

    /// `true` when the last factorisation found `P` singular and the proximal iterations are used.
    pub fn is_regularised(&self) -> bool {
        self.eps > 0.0
    }

    fn require(&self) -> Result<&QpProblem, QpError> {
        self.prob.as_ref().ok_or(QpError::NotSetUp)
    }

    /// Cholesky of H = P + eps·I into `chol`; `false` if a pivot is below the threshold.
    fn cholesky(&mut self, p: MatRef<'_, f64>, eps: f64, threshold: f64) -> bool {
        let n = self.n;
        // Symmetrised lower triangle of H into `chol` (row-major), then in place.
        for j in 0..n {
            match col_slice(p, j) {
                Some(cj) => {
                    for (i, &pij) in cj.iter().enumerate().skip(j) {
                        let pji = col_slice(p, i).map_or(pij, |ci| ci[j]);
                        self.chol[i * n + j] = 0.5 * (pij + pji);
                    }
                }
                None => {
                    for i in j..n {
                        self.chol[i * n + j] = 0.5 * (p[(i, j)] + p[(j, i)]);
                    }
                }
            }
            self.chol[j * n + j] += eps;
        }
        for i in 0..n {
            let ri = i * n;
            for j in 0..=i {
                let rj = j * n;
                let s = self.chol[ri + j] - dot(&self.chol[ri..ri + j], &self.chol[rj..rj + j]);
                if i == j {
                    if s <= threshold {
                        return false;
                    }
                    self.chol[ri + i] = s.sqrt();
                } else {
                    self.chol[ri + j] = s / self.chol[rj + j];
                }
            }
        }
        true
    }

    /// Solves L z = b in place (forward).
    fn chol_forward(chol: &[f64], n: usize, b: &mut [f64]) {
        for i in 0..n {
            let r = i * n;
            let s = b[i] - dot(&chol[r..r + i], &b[..i]);
            b[i] = s / chol[r + i];
        }
    }

    /// Solves Lᵀ z = b in place (backward).
    fn chol_backward(chol: &[f64], n: usize, b: &mut [f64]) {
        for i in (0..n).rev() {
            let bi = b[i] / chol[i * n + i];
            b[i] = bi;
            for k in 0..i {
                b[k] -= chol[i * n + k] * bi;
            }
        }
    }

    /// Refactors H and recomputes M after a change of P or A.
    fn factorize(&mut self, force_regularise: bool) {
        let (n, m) = (self.n, self.m);
        let Some(prob) = self.prob.take() else {
            return;
        };
        let mut scale = 1.0f64;
        for i in 0..n {
            scale = scale.max(prob.p[(i, i)].abs());
        }
        let threshold = self.settings.singular_tolerance * scale;
        self.eps = 0.0;
        if force_regularise || !self.cholesky(prob.p.as_ref(), 0.0, threshold) {
            self.eps = self.settings.proximal_weight * scale;
            // P + εI with P ⪰ 0 is positive definite; failing here means P is indefinite.
            if !self.cholesky(prob.p.as_ref(), self.eps, 0.0) {
                self.prob = Some(prob);
                self.factor_ok = false;
                self.factor_dirty = false;
                return;
            }
        }
        // M = A L⁻ᵀ column by column (contiguous axpys over the m rows):
        // M[:, j] = (A[:, j] − Σ_{k<j} L[j, k] M[:, k]) / L[j, j].
        if m > 0 {
            for j in 0..n {
                let (done, rest) = self.mcols.split_at_mut(j * m);
                let col = &mut rest[..m];
                col.copy_from_slice(prob.a.col_as_slice(j));
                for k in 0..j {
                    let ljk = self.chol[j * n + k];
                    if ljk != 0.0 {
                        axpy(-ljk, &done[k * m..(k + 1) * m], col);
                    }
                }
                let inv = 1.0 / self.chol[j * n + j];
                for c in col.iter_mut() {
                    *c *= inv;
                }
            }
        }
        for i in 0..m {
            let row = &mut self.mrows[i * n..(i + 1) * n];
            for (j, r) in row.iter_mut().enumerate() {
                *r = self.mcols[j * m + i];
            }
            let nn = dot(row, row);
            self.mnorm2[i] = nn;
            self.minv[i] = if nn > 0.0 { 1.0 / nn.sqrt() } else { 0.0 };
        }
        self.prob = Some(prob);
        self.factor_dirty = false;
        self.factor_ok = true;
        self.ldl_dirty = true;
    }

    /// Unconstrained minimiser for `qeff` and its image under A.
    fn unconstrained(&mut self) {
        let (n, m) = (self.n, self.m);
        for j in 0..n {
            self.xu[j] = -self.qeff[j];
        }
        Self::chol_forward(&self.chol, n, &mut self.xu);
        Self::chol_backward(&self.chol, n, &mut self.xu);
        self.axu[..m].fill(0.0);
        if let Some(prob) = self.prob.as_ref() {
            for j in 0..n {
                let xj = self.xu[j];
                if xj != 0.0 {
                    axpy(xj, prob.a.col_as_slice(j), &mut self.axu[..m]);
                }
            }
        }
    }

    /// G entry between working-set positions (by row and sign) — a dot of two M rows.
    #[inline]
    fn g_entry(&self, row_a: usize, sign_a: f64, row_b: usize, sign_b: f64) -> f64 {
        let n = self.n;
        sign_a
            * sign_b
            * dot(
                &self.mrows[row_a * n..(row_a + 1) * n],
                &self.mrows[row_b * n..(row_b + 1) * n],
            )
    }

    /// Computes row `pos` of the LDLᵀ factor from rows `< pos` for the constraint
    /// (row, sign); writes L[pos, ..pos] (= l) and returns (d_new, ‖m‖²). Also leaves
    /// t = D l in `t1[..pos]`.
    fn ldl_row(&mut self, pos: usize, row: usize, sign: f64) -> f64 {
        let n = self.n;
        // g_k = G[pos, k]
        for k in 0..pos {
            self.t1[k] = self.g_entry(row, sign, self.w_row[k], self.w_sign[k]);
        }
        // Forward: L t = g (unit lower).
        for k in 0..pos {
            let r = k * n;
            let s = self.t1[k] - dot(&self.ldl[r..r + k], &self.t1[..k]);
            self.t1[k] = s;
        }
        let mut d = self.mnorm2[row];
        let r = pos * n;
        for k in 0..pos {
            let lk = self.t1[k] / self.ldl_d[k];
            self.ldl[r + k] = lk;
            d -= lk * self.t1[k];
        }
        d
    }

    /// Removes working-set position `pos` and refactors the trailing rows.
    fn remove(&mut self, pos: usize) {
        let row = self.w_row[pos];
        self.state[row] = 0;
        for k in pos..self.w - 1 {
            self.w_row[k] = self.w_row[k + 1];
            self.w_sign[k] = self.w_sign[k + 1];
            self.w_eq[k] = self.w_eq[k + 1];
            self.lam[k] = self.lam[k + 1];
        }
        self.w -= 1;
        for k in pos..self.w {
            let (r, s) = (self.w_row[k], self.w_sign[k]);
            let d = self.ldl_row(k, r, s);
            // A subset of an independent set stays independent; guard against round-off.
            self.ldl_d[k] = d.max(self.settings.dependency_tolerance * self.mnorm2[r]);
        }
    }

    /// Appends (row, sign) if independent of W. Returns `Err(())` with the null direction in
    /// `t2[..w]` (G_W p = −g) when dependent.
    fn try_append(&mut self, row: usize, sign: f64, eq: bool, lam0: f64) -> Result<(), ()> {
        let pos = self.w;
        let d = self.ldl_row(pos, row, sign);
        if pos >= self.n
            || d <= self.settings.dependency_tolerance * self.mnorm2[row]
            || self.mnorm2[row] == 0.0
        {
            // p = −L⁻ᵀ l.
            let n = self.n;
            for k in 0..pos {
                self.t2[k] = -self.ldl[pos * n + k];
            }
            for i in (0..pos).rev() {
                let pi = self.t2[i];
                for k in 0..i {
                    self.t2[k] -= self.ldl[i * n + k] * pi;
                }
            }
            return Err(());
        }
        self.ldl_d[pos] = d;
        self.w_row[pos] = row;
        self.w_sign[pos] = sign;
        self.w_eq[pos] = eq;
        self.lam[pos] = lam0;
        self.state[row] = if sign > 0.0 { 1 } else { -1 };
        self.w += 1;
        Ok(())
    }

    /// Adds the violated (row, sign), resolving linear dependence by swapping out a blocking
    /// inequality. Returns `false` if the dependence proves primal infeasibility.
    fn add(&mut self, row: usize, sign: f64, eq: bool) -> bool {
        let mut lam_j = 0.0;
        loop {
            if self.try_append(row, sign, eq, lam_j).is_ok() {
                return true;
            }
            // Move along the null direction (λ_W += α p, λ_j += α) until a multiplier vanishes.
            let mut best = f64::INFINITY;
            let mut block = usize::MAX;
            for k in 0..self.w {
                let p = self.t2[k];
                if !self.w_eq[k] && p < -1e-14 {
                    let ratio = self.lam[k].max(0.0) / -p;
                    if ratio < best {
                        best = ratio;
                        block = k;
                    }
                }
            }
            if block == usize::MAX {
                return false;
            }
            for k in 0..self.w {
                self.lam[k] += best * self.t2[k];
            }
            lam_j += best;
            self.lam[block] = 0.0;
            self.remove(block);
            self.iterations += 1;
            if self.iterations >= self.max_iterations {
                return true;
            }
        }
    }

    /// Bound of working-set entry k.
    #[inline]
    fn bound(prob: &QpProblem, row: usize, sign: f64) -> f64 {
        if sign > 0.0 {
            prob.u[row]
        } else {
            prob.l[row]
        }
    }

    /// Drops working-set entries whose side no longer exists and refreshes equality flags.
    /// Rebuilds the LDLᵀ when `rebuild`. Equality rows are not forced in: like inequalities they
    /// enter when violated, most violated first, which keeps nearly dependent equality sets
    /// (redundant rows through the same point) out of the factorisation.
    fn prepare_working_set(&mut self, rebuild: bool) {
        let Some(prob) = self.prob.take() else {
            return;
        };
        // Filter in place.
        let old_w = self.w;
        let mut kept = 0;
        for k in 0..old_w {
            let (row, sign) = (self.w_row[k], self.w_sign[k]);
            let b = Self::bound(&prob, row, sign);
            if b.is_finite() && self.mnorm2[row] > 0.0 {
                self.w_row[kept] = row;
                self.w_sign[kept] = sign;
                self.w_eq[kept] = prob.l[row] == prob.u[row];
                self.lam[kept] = if self.w_eq[kept] {
                    self.lam[k]
                } else {
                    self.lam[k].max(0.0)
                };
                kept += 1;
            } else {
                self.state[row] = 0;
            }
        }
        let changed = kept != old_w;
        self.w = kept;
        if rebuild || changed {
            // Re-add one by one, skipping dependent entries.
            let count = self.w;
            self.w = 0;
            for k in 0..count {
                let (row, sign, eq, lam) =
                    (self.w_row[k], self.w_sign[k], self.w_eq[k], self.lam[k]);
                self.state[row] = 0;
                // Writing position self.w ≤ k never overwrites unread entries.
                if self.try_append(row, sign, eq, lam).is_err() {
                    self.state[row] = 0;
                }
            }
        }
        self.prob = Some(prob);
    }

    /// The dual active-set loop on the current W, `xu`, `axu`.
    fn inner(&mut self) -> Inner {
        let n = self.n;
        let m = self.m;
        let Some(prob) = self.prob.take() else {
            return Inner::Infeasible;
        };
        let result = loop {
            if self.iterations >= self.max_iterations {
                break Inner::MaxIterations;
            }
            let w = self.w;
            // λ* = −G_W⁻¹ d_W with d_k = σ_k (b_k − a_kᵀxu).
            for k in 0..w {
                let (row, sign) = (self.w_row[k], self.w_sign[k]);
                let b = Self::bound(&prob, row, sign);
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
            // Dual feasibility of λ*.
            let mut alpha = 1.0f64;
            let mut block = usize::MAX;
            for k in 0..w {
                if !self.w_eq[k] && self.lam_star[k] < -self.settings.dual_tolerance {
                    let lk = self.lam[k].max(0.0);
                    let a = lk / (lk - self.lam_star[k]);
                    if a < alpha {
                        alpha = a;
                        block = k;
                    }
                }
            }
            if block != usize::MAX {
                for k in 0..w {
                    self.lam[k] += alpha * (self.lam_star[k] - self.lam[k]);
                }
                self.lam[block] = 0.0;
                self.remove(block);
                self.iterations += 1;
                continue;
            }
            self.lam[..w].copy_from_slice(&self.lam_star[..w]);
            // v = −Σ σ_k λ_k m_k, then M v.
            self.v[..n].fill(0.0);
            for k in 0..w {
                let row = self.w_row[k];
                let c = -self.w_sign[k] * self.lam[k];
                if c != 0.0 {
                    axpy(c, &self.mrows[row * n..(row + 1) * n], &mut self.v[..n]);
                }
            }
            // Most violated constraint (scaled by 1/‖m_i‖, i.e. by distance in v-space).
            let tol = self.settings.feasibility_tolerance;
            let mut worst = 0.0f64;
            let mut pick = usize::MAX;
            let mut pick_sign = 1.0;
            // M v by columns (contiguous axpys).
            self.mv[..m].fill(0.0);
            for j in 0..n {
                let vj = self.v[j];
                if vj != 0.0 {
                    axpy(vj, &self.mcols[j * m..(j + 1) * m], &mut self.mv[..m]);
                }
            }
            let mut nviol = 0;
            for i in 0..m {
                if self.state[i] != 0 {
                    continue;
                }
                let ax = self.mv[i] + self.axu[i];
                let (l, u) = (prob.l[i], prob.u[i]);
                let over = ax - u;
                if over > tol * (1.0 + u.abs()) {
                    self.viol[nviol] = (i, 1.0);
                    nviol += 1;
                    let score = over * self.minv[i];
                    if score > worst || pick == usize::MAX {
                        worst = score;
                        pick = i;
                        pick_sign = 1.0;
                    }
                }
                let under = l - ax;
                if under > tol * (1.0 + l.abs()) {
                    self.viol[nviol] = (i, -1.0);
                    nviol += 1;
                    let score = under * self.minv[i];
                    if score > worst || pick == usize::MAX {
                        worst = score;
                        pick = i;
                        pick_sign = -1.0;
                    }
                }
            }
            if pick == usize::MAX {
                break Inner::Solved;
            }
            if self.mnorm2[pick] == 0.0 {
                // A zero row whose bounds exclude 0.
                break Inner::Infeasible;
            }
            let eq = prob.l[pick] == prob.u[pick];
            if !self.add(pick, pick_sign, eq) {
                // Dependence certificate: infeasible unless the violation is within a loose
                // tolerance (then accept the point, flagged inaccurate). The Farkas certificate
                // z = σ_j e_j + Σ_k p_k σ_k e_{r_k} (Aᵀz = 0) is verified on the original data.
                let b = Self::bound(&prob, pick, pick_sign);
                let ax = self.mv[pick] + self.axu[pick];
                let viol = (ax - b).abs();
                let loose = tol.sqrt() * (1.0 + b.abs());
                if viol <= loose {
                    break Inner::Inaccurate;
                }
                break if self.verify_farkas(&prob, pick, pick_sign) {
                    Inner::Infeasible
                } else {
                    Inner::Numerical
                };
            }
            self.iterations += 1;
            if self.settings.add_all_violated && self.state[pick] != 0 {
                // Also add the other violated rows that are independent of W (λ = 0 keeps
                // the multipliers dual feasible), saving one λ*/Mv evaluation per row.
                for k in 0..nviol {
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
        };
        self.prob = Some(prob);
        result
    }

    /// Checks the infeasibility certificate of a failed add of (pick, sign), whose null
    /// direction over W is in `t2`: `‖Aᵀz‖∞` small relative to `‖z‖·‖A‖` and the bound sum
    /// `Σ z_i b_i` clearly negative relative to its terms.
    fn verify_farkas(&mut self, prob: &QpProblem, pick: usize, sign: f64) -> bool {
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
    fn primal_into_t1(&mut self) {
        let n = self.n;
        self.t1[..n].copy_from_slice(&self.v[..n]);
        Self::chol_backward(&self.chol, n, &mut self.t1[..n]);
        for j in 0..n {
            self.t1[j] += self.xu[j];
        }
    }

    /// Recomputes v from the current λ (after a solve, v matches λ already; used on exits).
    fn refresh_v(&mut self) {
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

    fn solve_impl(&mut self) -> QpStatus {
        let n = self.n;
        self.iterations = 0;
        if self.factor_dirty {
            self.factorize(false);
        }
        if !self.factor_ok {
            self.t1[..n].fill(f64::NAN);
            return QpStatus::NumericalError;
        }
        let rebuild = self.ldl_dirty;
        self.ldl_dirty = false;
        if !self.hot {
            for k in 0..self.w {
                self.state[self.w_row[k]] = 0;
            }
            self.w = 0;
        }
        self.prepare_working_set(rebuild);
        let Some(prob) = self.prob.take() else {
            return QpStatus::NumericalError;
        };
        for j in 0..n {
            self.qeff[j] = prob.q[j];
        }
        let qnorm = (0..n).fold(0.0f64, |a, j| a.max(prob.q[j].abs()));
        self.prob = Some(prob);

        if self.eps == 0.0 {
            self.unconstrained();
            let status = match self.inner() {
                Inner::Solved => QpStatus::Solved,
                Inner::Infeasible => QpStatus::PrimalInfeasible,
                Inner::MaxIterations => QpStatus::MaxIterations,
                Inner::Numerical => QpStatus::NumericalError,
                Inner::Inaccurate => QpStatus::SolvedInaccurate,
            };
            if status != QpStatus::NumericalError {
                self.refresh_v();
                self.primal_into_t1();
                return status;
            }
            // P is positive definite but too ill-conditioned for the plain dual method: retry
            // cold with the proximal regularisation.
            self.factorize(true);
            if !self.factor_ok {
                return QpStatus::NumericalError;
            }
            self.hot = false;
            for k in 0..self.w {
                self.state[self.w_row[k]] = 0;
            }
            self.w = 0;
            self.prepare_working_set(true);
            self.ldl_dirty = false;
        }

        // Proximal iterations for singular P.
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
            let Some(prob) = self.prob.as_ref() else {
                return QpStatus::NumericalError;
            };
            for j in 0..n {
                self.qeff[j] = prob.q[j] - eps * self.xprox[j];
            }
            self.unconstrained();
            match self.inner() {
                Inner::Solved => {}
                Inner::Infeasible => {
                    status = QpStatus::PrimalInfeasible;
                    break;
                }
                Inner::MaxIterations => {
                    status = QpStatus::MaxIterations;
                    break;
                }
                Inner::Numerical => {
                    status = QpStatus::NumericalError;
                    break;
                }
                Inner::Inaccurate => {
                    status = QpStatus::SolvedInaccurate;
                    break;
                }
            }
            self.refresh_v();
            self.primal_into_t1();
            // dx = x − xprox in t2.
            for j in 0..n {
                self.t2[j] = self.t1[j] - self.xprox[j];
            }
            let dxn = inf_norm(&self.t2[..n]);
            self.xprox[..n].copy_from_slice(&self.t1[..n]);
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

    /// Whether dx (in `t2`, ∞-norm `dxn`) is a direction of unboundedness: Pd ≈ 0, qᵀd < 0 and
    /// d in the recession cone of the constraints.
    fn recession_direction(&self, dxn: f64) -> bool {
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

    fn write_solution(&mut self, status: QpStatus) {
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

impl QpBackend for DenseActiveSet {
    fn name(&self) -> &'static str {
        "dense"
    }

    fn setup(&mut self, problem: &QpProblem) -> Result<(), QpError> {
        self.settings.validate()?;
        problem.validate()?;
        let (n, m) = (problem.n(), problem.m());
        self.n = n;
        self.m = m;
        self.prob = Some(problem.clone());
        self.chol = vec![0.0; n * n];
        self.mrows = vec![0.0; m * n];
        self.mcols = vec![0.0; m * n];
        self.mnorm2 = vec![0.0; m];
        self.minv = vec![0.0; m];
        self.xu = vec![0.0; n];
        self.axu = vec![0.0; m];
        self.qeff = vec![0.0; n];
        self.xprox = vec![0.0; n];
        let wmax = n + 1;
        self.w = 0;
        self.w_row = vec![0; wmax];
        self.w_sign = vec![0.0; wmax];
        self.w_eq = vec![false; wmax];
        self.lam = vec![0.0; wmax];
        self.lam_star = vec![0.0; wmax];
        self.ldl = vec![0.0; wmax * n.max(1)];
        self.ldl_d = vec![0.0; wmax];
        self.state = vec![0; m];
        self.v = vec![0.0; n];
        self.mv = vec![0.0; m];
        self.viol = vec![(0, 0.0); 2 * m];
        self.t1 = vec![0.0; wmax.max(n)];
        self.t2 = vec![0.0; wmax.max(n)];
        self.max_iterations = self.settings.max_iterations.unwrap_or(10 * (n + m) + 50);
        self.sol = QpSolution::new(n, m);
        self.factor_dirty = true;
        self.hot = false;
        Ok(())
    }

    fn dims(&self) -> Option<(usize, usize)> {
        self.prob.as_ref().map(|p| (p.n(), p.m()))
    }

    fn problem(&self) -> Option<&QpProblem> {
        self.prob.as_ref()
    }

    fn update_p(&mut self, p: MatRef<'_, f64>) -> Result<(), QpError> {
        self.prob.as_mut().ok_or(QpError::NotSetUp)?.set_p(p)?;
        self.factor_dirty = true;
        Ok(())
    }

    fn update_q(&mut self, q: ColRef<'_, f64>) -> Result<(), QpError> {
        self.prob.as_mut().ok_or(QpError::NotSetUp)?.set_q(q)
    }

    fn update_a(&mut self, a: MatRef<'_, f64>) -> Result<(), QpError> {
        self.prob.as_mut().ok_or(QpError::NotSetUp)?.set_a(a)?;
        self.factor_dirty = true;
        Ok(())
    }

    fn update_bounds(&mut self, l: ColRef<'_, f64>, u: ColRef<'_, f64>) -> Result<(), QpError> {
        self.prob
            .as_mut()
            .ok_or(QpError::NotSetUp)?
            .set_bounds(l, u)
    }

    fn update(&mut self, problem: &QpProblem) -> Result<(), QpError> {
        let prob = self.prob.as_mut().ok_or(QpError::NotSetUp)?;
        if problem.n() != prob.n() || problem.m() != prob.m() {
            return Err(mismatch_error(
                "problem",
                (prob.n(), prob.m()),
                (problem.n(), problem.m()),
            ));
        }
        problem.validate()?;
        prob.p.as_mut().copy_from(problem.p.as_ref());
        prob.q.as_mut().copy_from(problem.q.as_ref());
        prob.a.as_mut().copy_from(problem.a.as_ref());
        prob.l.as_mut().copy_from(problem.l.as_ref());
        prob.u.as_mut().copy_from(problem.u.as_ref());
        self.factor_dirty = true;
        Ok(())
    }

    fn warm_start(&mut self, warm: WarmStart<'_>) -> Result<(), QpError> {
        let (n, m) = {
            let p = self.require()?;
            (p.n(), p.m())
        };
        if let Some(x) = warm.x {
            check_finite_col("x", x, n)?;
        }
        if let Some(y) = warm.y {
            check_finite_col("y", y, m)?;
        }
        if let Some(active) = warm.active_set {
            if active.len() != m {
                return Err(mismatch_error("active_set", (m, 1), (active.len(), 1)));
            }
        }
        if warm.active_set.is_none() && warm.y.is_none() {
            // Nothing an active-set method can use beyond its own hot start.
            if let Some(x) = warm.x {
                for j in 0..n {
                    self.sol.x[j] = x[j];
                }
            }
            return Ok(());
        }
        // Install the guessed working set (independence is enforced at solve time).
        for k in 0..self.w {
            self.state[self.w_row[k]] = 0;
        }
        self.w = 0;
        for i in 0..m {
            if self.w >= n {
                break;
            }
            let (sign, eq, lam) = match (warm.active_set, warm.y) {
                (Some(active), y) => {
                    let yi = y.map_or(0.0, |y| y[i]);
                    match active[i] {
                        ActiveBound::Inactive => continue,
                        ActiveBound::Upper => (1.0, false, yi.max(0.0)),
                        ActiveBound::Lower => (-1.0, false, (-yi).max(0.0)),
                        ActiveBound::Equality => (1.0, true, yi),
                    }
                }
                (None, Some(y)) => {
                    if y[i] > 0.0 {
                        (1.0, false, y[i])
                    } else if y[i] < 0.0 {
                        (-1.0, false, -y[i])
                    } else {
                        continue;
                    }
                }
                (None, None) => continue,
            };
            let k = self.w;
            self.w_row[k] = i;
            self.w_sign[k] = sign;
            self.w_eq[k] = eq;
            self.lam[k] = lam;
            self.state[i] = if sign > 0.0 { 1 } else { -1 };
            self.w += 1;
        }
        // Force an LDLᵀ rebuild of the new set.
        self.ldl_dirty = true;
        self.hot = true;
        Ok(())
    }

    fn cold_start(&mut self) {
        self.hot = false;
    }

    fn solve(&mut self) -> Result<&QpSolution, QpError> {
        self.require()?;
        let status = self.solve_impl();
        self.write_solution(status);
        self.hot = true;
        Ok(&self.sol)
    }

    fn solution(&self) -> &QpSolution {
        &self.sol
    }
}
