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

use crate::set_up;
use faer::{ColRef, MatRef};
use tompc_core::linalg::{axpy, dot_4way as dot, norm_inf as inf_norm};
use tompc_core::qp::{
    check_size, col_slice, ActiveBound, QpBackend, QpError, QpProblem, QpSettings, QpSolution,
    QpStatus, WarmStart,
};

mod factor;
mod iterate;
mod working_set;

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

    fn problem(&self) -> Option<&QpProblem> {
        self.prob.as_ref()
    }

    fn update_p(&mut self, p: MatRef<'_, f64>) -> Result<(), QpError> {
        set_up(&mut self.prob)?.set_p(p)?;
        self.factor_dirty = true;
        Ok(())
    }

    fn update_q(&mut self, q: ColRef<'_, f64>) -> Result<(), QpError> {
        set_up(&mut self.prob)?.set_q(q)
    }

    fn update_a(&mut self, a: MatRef<'_, f64>) -> Result<(), QpError> {
        set_up(&mut self.prob)?.set_a(a)?;
        self.factor_dirty = true;
        Ok(())
    }

    fn update_bounds(&mut self, l: ColRef<'_, f64>, u: ColRef<'_, f64>) -> Result<(), QpError> {
        set_up(&mut self.prob)?.set_bounds(l, u)
    }

    fn update(&mut self, problem: &QpProblem) -> Result<(), QpError> {
        let prob = set_up(&mut self.prob)?;
        check_size(prob.n(), prob.m(), problem)?;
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
        warm.check(n, m)?;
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
