//! The Riccati solver of an [`LqProblem`]: the backward pass with regularisation (gains K,
//! feed-forward k, value function V, v), its restart from a knot, the affine sweep for new
//! linear terms on the same factorisation, the expected cost change, and the linear and the
//! nonlinear rollouts of the policy.
//!
//! With gaps f the value gradient seen by knot t is `V_x' = v_{t+1} + V_{t+1} f_{t+1}`
//! (Mastalli et al. 2020, FDDP); a [`Curvature`] (DDP) adds its term to the Q-function.

use super::{copy_mat, Curvature, KnotModels, LqProblem};
use crate::dynamics::Dynamics;
use crate::error::SolveError;
use crate::linalg::{
    cholesky_in_place, cholesky_solve_in_place, cholesky_solve_transposed_in_place, dot, gemm,
    gemm_plus, gemv, gemv_transposed_add, symmetrize, transpose_into,
};
use crate::problem::{KnotModel, Problem};
use crate::quadratic::QuadraticModel;
use crate::solver::{KnotPolicy, ShootingSettings};
use crate::trajectory::Trajectory;
use faer::{ColMut, ColRef, Mat};

/// Why a backward pass could not finish.
#[derive(Debug)]
pub enum RiccatiFailure {
    /// `Q_uu + reg·I` was not positive definite at this knot, or its value function came out
    /// non-finite: raise the regularisation.
    NotPositiveDefinite {
        /// The knot.
        knot: usize,
    },
    /// The [`Curvature`] term failed.
    Curvature(SolveError),
}

/// Per-knot results: value function, policy, factor, and the last linear rollout.
struct KnotRiccati {
    vx: Vec<f64>,
    vxx: Mat<f64>,
    /// Feed-forward `k` (nu) and gain `K` (nu × ndx) of `δu = k + K δx`.
    k: Vec<f64>,
    gain: Mat<f64>,
    /// Cholesky factor of the regularised Q_uu (kept for the affine sweeps).
    quu_chol: Mat<f64>,
    /// δx, δu of the last linear rollout.
    dx: Vec<f64>,
    du: Vec<f64>,
}

impl KnotRiccati {
    fn new(ndx: usize, nu: usize) -> Self {
        Self {
            vx: vec![0.0; ndx],
            vxx: Mat::zeros(ndx, ndx),
            k: vec![0.0; nu],
            gain: Mat::zeros(nu, ndx),
            quu_chol: Mat::zeros(nu, nu),
            dx: vec![0.0; ndx],
            du: vec![0.0; nu],
        }
    }
}

/// Scratch shared by all knots of a pass.
struct Scratch {
    qx: Vec<f64>,
    qu: Vec<f64>,
    qux: Mat<f64>,
    quu: Mat<f64>,
    quu_factor: Mat<f64>,
    v_plus: Vec<f64>,
    vxx_fx: Mat<f64>,
    vxx_fu: Mat<f64>,
    /// `f_xᵀ`, `f_uᵀ`, `Q_uxᵀ` of the current knot.
    fx_t: Mat<f64>,
    fu_t: Mat<f64>,
    qux_t: Mat<f64>,
    /// `−[Q_u Q_ux]ᵀ` ((1 + ndx) × nu, column-major), solved in place into `[k K]ᵀ`.
    rhs_t: Vec<f64>,
    dx: Vec<f64>,
    x_tmp: Vec<f64>,
}

/// The Riccati solver: per knot the value function `V_x·δx + ½δxᵀV_xxδx`, the policy
/// `δu = k + K δx` and the factor of the regularised `Q_uu`; sized once per shape
/// ([`Riccati::ensure`]), no allocation in any pass.
pub struct Riccati {
    shape: (usize, usize, usize, usize),
    knots: Vec<KnotRiccati>,
    s: Scratch,
}

impl Default for Riccati {
    fn default() -> Self {
        Self::new(0, 0, 0, 0)
    }
}

impl Riccati {
    /// For T running knots, `nx` state coordinates (of the nonlinear rollout), tangent
    /// dimension `ndx` and `nu` controls.
    pub fn new(horizon: usize, nx: usize, ndx: usize, nu: usize) -> Self {
        let mut knots: Vec<KnotRiccati> = (0..horizon).map(|_| KnotRiccati::new(ndx, nu)).collect();
        knots.push(KnotRiccati::new(ndx, 0));
        Self {
            shape: (horizon, nx, ndx, nu),
            knots,
            s: Scratch {
                qx: vec![0.0; ndx],
                qu: vec![0.0; nu],
                qux: Mat::zeros(nu, ndx),
                quu: Mat::zeros(nu, nu),
                quu_factor: Mat::zeros(nu, nu),
                v_plus: vec![0.0; ndx],
                vxx_fx: Mat::zeros(ndx, ndx),
                vxx_fu: Mat::zeros(ndx, nu),
                fx_t: Mat::zeros(ndx, ndx),
                fu_t: Mat::zeros(nu, ndx),
                qux_t: Mat::zeros(ndx, nu),
                rhs_t: vec![0.0; (ndx + 1) * nu],
                dx: vec![0.0; ndx],
                x_tmp: vec![0.0; nx],
            },
        }
    }

    /// Resizes for this shape if it changed (the only place that allocates).
    pub fn ensure(&mut self, horizon: usize, nx: usize, ndx: usize, nu: usize) {
        if self.shape != (horizon, nx, ndx, nu) {
            *self = Self::new(horizon, nx, ndx, nu);
        }
    }

    /// The number of running knots T.
    pub fn horizon(&self) -> usize {
        self.shape.0
    }

    /// Knot t's policy and value function (`None` past the last running knot).
    pub fn policy(&self, t: usize) -> Option<KnotPolicy<'_>> {
        (t < self.horizon()).then(|| {
            let knot = &self.knots[t];
            KnotPolicy {
                feedforward: &knot.k,
                gain: &knot.gain,
                value_gradient: &knot.vx,
                value_hessian: &knot.vxx,
            }
        })
    }

    /// δx_t of the last linear rollout (t ≤ T).
    pub fn dx(&self, t: usize) -> &[f64] {
        &self.knots[t].dx
    }

    /// The LQ's costate at knot t ≤ T after the last linear rollout, `V_x + V_xx δx_t` (the
    /// multiplier of its dynamics row), into `out` (ndx).
    pub fn costate(&self, t: usize, out: &mut [f64]) {
        let knot = &self.knots[t];
        out.copy_from_slice(&knot.vx);
        for (j, d) in knot.dx.iter().enumerate() {
            for (o, v) in out.iter_mut().zip(knot.vxx.col_as_slice(j)) {
                *o += v * d;
            }
        }
    }

    /// δu_t of the last linear rollout (t < T).
    pub fn du(&self, t: usize) -> &[f64] {
        &self.knots[t].du
    }

    /// The backward pass over every knot, terminal included, with `reg` on the diagonals of
    /// `Q_uu` and `V_xx` and the `curvature` term if any; returns the stopping measure
    /// Σ_t ‖Q_u,t‖².
    pub fn factorize<M: KnotModels + ?Sized>(
        &mut self,
        models: &mut M,
        lq: &LqProblem,
        reg: f64,
        curvature: Option<&mut dyn Curvature<M>>,
    ) -> Result<f64, RiccatiFailure> {
        self.backward(models, lq, reg, curvature, usize::MAX)
    }

    /// The backward pass restarted at knot `through` (< T) down to 0: valid when only the terms
    /// of knots ≤ `through` changed since the last full pass with the same `reg` (the later
    /// knots' value functions are still theirs). Returns Σ‖Q_u‖² over those knots.
    pub fn refactorize_through<M: KnotModels + ?Sized>(
        &mut self,
        models: &M,
        lq: &LqProblem,
        reg: f64,
        through: usize,
    ) -> Result<f64, RiccatiFailure> {
        let mut models = models;
        self.backward(&mut models, lq, reg, None, through)
    }

    /// [`Riccati::factorize`] with `reg` raised by the settings' rule
    /// ([`ShootingSettings::raised_regularization`]) until every `Q_uu` is positive definite;
    /// returns the (finite) stopping measure.
    pub fn factorize_regularized<M: KnotModels + ?Sized>(
        &mut self,
        models: &mut M,
        lq: &LqProblem,
        reg: &mut f64,
        settings: &ShootingSettings,
        mut curvature: Option<&mut dyn Curvature<M>>,
    ) -> Result<f64, SolveError> {
        loop {
            let term: Option<&mut dyn Curvature<M>> = match curvature {
                Some(ref mut c) => Some(&mut **c),
                None => None,
            };
            match self.factorize(models, lq, *reg, term) {
                Ok(stop) if stop.is_finite() => return Ok(stop),
                Ok(_) => {
                    return Err(SolveError::Diverged(
                        "non-finite gradient in backward pass".into(),
                    ))
                }
                Err(RiccatiFailure::Curvature(e)) => return Err(e),
                Err(RiccatiFailure::NotPositiveDefinite { .. }) => {
                    *reg = settings.raised_regularization(*reg);
                    if *reg > settings.reg_max {
                        return Err(SolveError::Diverged(format!(
                            "Quu not positive definite even with regularisation {:.1e}",
                            settings.reg_max
                        )));
                    }
                }
            }
        }
    }

    /// Knots `through` down to 0 (`through ≥ T`: the whole horizon, terminal knot included).
    fn backward<M: KnotModels + ?Sized>(
        &mut self,
        models: &mut M,
        lq: &LqProblem,
        reg: f64,
        mut curvature: Option<&mut dyn Curvature<M>>,
        through: usize,
    ) -> Result<f64, RiccatiFailure> {
        let (horizon, _, ndx, nu) = self.shape;
        // knots after `through` keep their factorisation (their terms did not change)
        let end = through.saturating_add(1).min(horizon);
        if through >= horizon {
            let kr = &mut self.knots[horizon];
            let c = lq.cost(&*models, horizon);
            kr.vx.copy_from_slice(&c.lx);
            copy_mat(&mut kr.vxx, &c.lxx);
            add_diagonal(&mut kr.vxx, reg);
        }
        let mut stop = 0.0;
        for t in (0..end).rev() {
            let (kr, next) = knot_and_next(&mut self.knots, t);
            let s = &mut self.s;
            {
                let model = models.knot_model(t);
                let c = lq.cost(&*models, t);
                q_gradients(s, next, lq.gap(t + 1), c, model);
                q_hessians(s, &mut kr.vxx, next, c, model);
            }
            if let Some(term) = curvature.as_mut() {
                term.add(
                    models,
                    t,
                    &s.v_plus,
                    kr.vxx.as_mut(),
                    s.qux.as_mut(),
                    s.quu.as_mut(),
                )
                .map_err(RiccatiFailure::Curvature)?;
                symmetrize(kr.vxx.as_mut());
                symmetrize(s.quu.as_mut());
            }

            stop += s.qu.iter().map(|v| v * v).sum::<f64>();
            policy(s, kr, reg, ndx, nu)
                .map_err(|()| RiccatiFailure::NotPositiveDefinite { knot: t })?;
            value_function(s, kr, reg)
                .map_err(|()| RiccatiFailure::NotPositiveDefinite { knot: t })?;
        }
        Ok(stop)
    }

    /// The affine sweep: on the factorisation of the last backward pass (gains `K_t`, the
    /// `Q_uu` factors and `V_xx` unchanged), the feed-forward terms and value gradients for
    /// the current linear terms q, r and gaps: `V_x' = v_{t+1} + V_xx f`, `Q_x = q + Aᵀ V_x'`,
    /// `Q_u = r + Bᵀ V_x'`, `k = −Q_uu⁻¹ Q_u`, `V_x = Q_x + Kᵀ Q_u`. Returns Σ‖Q_u‖².
    pub fn affine_sweep<M: KnotModels + ?Sized>(&mut self, models: &M, lq: &LqProblem) -> f64 {
        let horizon = self.horizon();
        {
            let kr = &mut self.knots[horizon];
            let c = lq.cost(models, horizon);
            kr.vx.copy_from_slice(&c.lx);
        }
        let mut stop = 0.0;
        for t in (0..horizon).rev() {
            let (kr, next) = knot_and_next(&mut self.knots, t);
            let s = &mut self.s;
            let model = models.knot_model(t);
            let c = lq.cost(models, t);
            q_gradients(s, next, lq.gap(t + 1), c, model);
            stop += s.qu.iter().map(|v| v * v).sum::<f64>();
            for (k, q) in kr.k.iter_mut().zip(&s.qu) {
                *k = -q;
            }
            if !kr.k.is_empty() {
                cholesky_solve_in_place(
                    kr.quu_chol.as_ref(),
                    faer::ColMut::from_slice_mut(&mut kr.k).as_mat_mut(),
                );
            }
            value_gradient(&mut kr.vx, s, &kr.gain);
        }
        stop
    }

    /// The linear rollout of the policy: `δx_0 = f_0`, `δu_t = k_t + K_t δx_t`,
    /// `δx_{t+1} = A δx_t + B δu_t + f_{t+1}` (read by [`Riccati::dx`], [`Riccati::du`]).
    pub fn linear_rollout<M: KnotModels + ?Sized>(&mut self, models: &M, lq: &LqProblem) {
        linear_rollout(&mut self.knots, models, lq, |_, _| {});
    }

    /// `out = y ⊕ α δ` after [`Riccati::linear_rollout`]: the states through the state
    /// space (`Dynamics::state_integrate`), the controls added. No model evaluation (α = 1:
    /// the LQ's prediction; smaller: a step along it).
    pub fn integrate_step<D: Dynamics>(
        &mut self,
        space: &D,
        y: &Trajectory,
        alpha: f64,
        out: &mut Trajectory,
    ) {
        let horizon = self.horizon();
        let s = &mut self.s;
        for (t, kr) in self.knots.iter().enumerate() {
            for (d, v) in s.dx.iter_mut().zip(&kr.dx) {
                *d = alpha * v;
            }
            space.state_integrate(&y.xs[t], &s.dx, &mut out.xs[t]);
            if t < horizon {
                for ((o, a), d) in out.us[t].iter_mut().zip(&y.us[t]).zip(&kr.du) {
                    *o = a + alpha * d;
                }
            }
        }
    }

    /// Coefficients `(d1, d2)` of the predicted cost change `α·d1 + ½α²·d2` along the policy,
    /// from its [`Riccati::linear_rollout`] (which this runs).
    pub fn expected_change<M: KnotModels + ?Sized>(
        &mut self,
        models: &M,
        lq: &LqProblem,
    ) -> (f64, f64) {
        let horizon = self.horizon();
        let (mut d1, mut d2) = (0.0, 0.0);
        let s = &mut self.s;
        linear_rollout(&mut self.knots, models, lq, |t, kr| {
            let c = lq.cost(models, t);
            let (dx, du) = (ColRef::from_slice(&kr.dx), ColRef::from_slice(&kr.du));
            d1 += dot(&c.lx, &kr.dx) + dot(&c.lu, &kr.du);
            // quadratic terms: δxᵀ Q δx + 2 δuᵀ S δx + δuᵀ R δu, via scratch vectors.
            gemv(
                ColMut::from_slice_mut(&mut s.qx),
                false,
                c.lxx.as_ref(),
                dx,
                1.0,
            );
            d2 += dot(&s.qx, &kr.dx);
            gemv(
                ColMut::from_slice_mut(&mut s.qu),
                false,
                c.lux.as_ref(),
                dx,
                1.0,
            );
            d2 += 2.0 * dot(&s.qu, &kr.du);
            gemv(
                ColMut::from_slice_mut(&mut s.qu),
                false,
                c.luu.as_ref(),
                du,
                1.0,
            );
            d2 += dot(&s.qu, &kr.du);
        });
        let kt = &self.knots[horizon];
        let c = lq.cost(models, horizon);
        d1 += dot(&c.lx, &kt.dx);
        gemv(
            ColMut::from_slice_mut(&mut s.qx),
            false,
            c.lxx.as_ref(),
            ColRef::from_slice(&kt.dx),
            1.0,
        );
        d2 += dot(&s.qx, &kt.dx);
        (d1, d2)
    }

    /// The nonlinear rollout of the policy with step `alpha` from `current` into `trial`:
    /// `u_t = ū_t + α k_t + K_t (x_t ⊖ x̄_t)` through the dynamics. With `close_gaps`
    /// (multiple shooting) the gaps of `lq` shrink to `(1 − α)·f`; otherwise the rollout starts
    /// at x0 and is dynamically feasible. Returns the cost (the problem's, no penalty).
    pub fn rollout<D: Dynamics>(
        &mut self,
        problem: &mut Problem<D>,
        lq: &LqProblem,
        current: &Trajectory,
        alpha: f64,
        close_gaps: bool,
        trial: &mut Trajectory,
    ) -> Result<f64, SolveError> {
        let horizon = problem.horizon();
        let s = &mut self.s;
        let space = problem.state_space();
        if close_gaps {
            // x̂_0 = x0 ⊕ (α − 1) f_0
            for (d, g) in s.dx.iter_mut().zip(lq.gap(0)) {
                *d = (alpha - 1.0) * g;
            }
            space.state_integrate(problem.x0(), &s.dx, &mut trial.xs[0]);
        } else {
            trial.xs[0].copy_from_slice(problem.x0());
        }
        let mut cost = 0.0;
        for t in 0..horizon {
            let kr = &self.knots[t];
            problem
                .state_space()
                .state_diff(&current.xs[t], &trial.xs[t], &mut s.dx);
            let u = &mut trial.us[t];
            u.copy_from_slice(&current.us[t]);
            for (ui, ki) in u.iter_mut().zip(&kr.k) {
                *ui += alpha * ki;
            }
            gemv(
                ColMut::from_slice_mut(u),
                true,
                kr.gain.as_ref(),
                ColRef::from_slice(&s.dx),
                1.0,
            );
            if !u.iter().all(|v| v.is_finite()) {
                return Err(SolveError::NonFinite {
                    what: "control",
                    knot: t,
                });
            }
            cost += problem.calc_knot(t, &trial.xs[t], &trial.us[t])?;
            let x_next = &problem.knot_data(t).x_next;
            if close_gaps {
                for (d, g) in s.dx.iter_mut().zip(lq.gap(t + 1)) {
                    *d = (alpha - 1.0) * g;
                }
                s.x_tmp.copy_from_slice(x_next);
                problem
                    .state_space()
                    .state_integrate(&s.x_tmp, &s.dx, &mut trial.xs[t + 1]);
            } else {
                trial.xs[t + 1].copy_from_slice(x_next);
            }
        }
        cost += problem.calc_terminal(&trial.xs[horizon])?;
        Ok(cost)
    }
}

/// Knot t, to update, and knot t + 1, to read (a backward pass).
#[inline(always)]
fn knot_and_next(knots: &mut [KnotRiccati], t: usize) -> (&mut KnotRiccati, &KnotRiccati) {
    let (head, tail) = knots.split_at_mut(t + 1);
    (&mut head[t], &tail[0])
}

/// `Q_xx` (formed in place in the knot's `V_xx`, which it becomes), `Q_ux` and `Q_uu` from the
/// next knot's `V_xx` and the dynamics' Jacobians (Gauss-Newton; a curvature term is added
/// after).
#[inline(always)]
fn q_hessians(
    s: &mut Scratch,
    vxx: &mut Mat<f64>,
    next: &KnotRiccati,
    c: &QuadraticModel,
    model: &KnotModel,
) {
    gemm(
        s.vxx_fx.as_mut(),
        false,
        next.vxx.as_ref(),
        model.fx.as_ref(),
        1.0,
    );
    gemm(
        s.vxx_fu.as_mut(),
        false,
        next.vxx.as_ref(),
        model.fu.as_ref(),
        1.0,
    );
    // Q_xx is formed in this knot's V_xx, which it becomes below (f_xᵀ, f_uᵀ were formed by
    // `q_gradients`).
    gemm_plus(
        vxx.as_mut(),
        c.lxx.as_ref(),
        s.fx_t.as_ref(),
        s.vxx_fx.as_ref(),
    );
    gemm_plus(
        s.qux.as_mut(),
        c.lux.as_ref(),
        s.fu_t.as_ref(),
        s.vxx_fx.as_ref(),
    );
    gemm_plus(
        s.quu.as_mut(),
        c.luu.as_ref(),
        s.fu_t.as_ref(),
        s.vxx_fu.as_ref(),
    );
}

/// The policy `Q_uu,reg · [k K] = −[Q_u Q_ux]`: the regularised `Q_uu` factorised (kept for
/// the affine sweeps) and solved for all 1 + ndx right-hand sides at once. `Err` if it is not
/// positive definite.
#[inline(always)]
fn policy(
    s: &mut Scratch,
    kr: &mut KnotRiccati,
    reg: f64,
    ndx: usize,
    nu: usize,
) -> Result<(), ()> {
    copy_mat(&mut s.quu_factor, &s.quu);
    add_diagonal(&mut s.quu_factor, reg);
    if nu > 0 && !cholesky_in_place(s.quu_factor.as_mut()) {
        return Err(());
    }
    copy_mat(&mut kr.quu_chol, &s.quu_factor);
    // All 1 + ndx right-hand sides at once, transposed: column i of `rhs_t` is
    // −[Q_u,i, Q_ux[i, :]] (from Q_uxᵀ, which V_xx needs below).
    let m = ndx + 1;
    transpose_into(s.qux_t.as_mut(), s.qux.as_ref());
    for (i, q) in s.qu.iter().enumerate() {
        let column = &mut s.rhs_t[i * m..(i + 1) * m];
        column[0] = -q;
        for (r, t) in column[1..].iter_mut().zip(s.qux_t.col_as_slice(i)) {
            *r = -t;
        }
    }
    if cholesky_solve_transposed_in_place(s.quu_factor.as_ref(), &mut s.rhs_t, m) {
        for (i, k) in kr.k.iter_mut().enumerate() {
            *k = s.rhs_t[i * m];
        }
        // K is the transpose of rows 1.. of the solved right-hand sides
        let solved = &s.rhs_t[1.min(s.rhs_t.len())..];
        transpose_into(
            kr.gain.as_mut(),
            faer::MatRef::from_column_major_slice_with_stride(solved, ndx, nu, m),
        );
    } else {
        // not reached (the factor is a `Mat`, the buffer sized by the solver)
        for (k, q) in kr.k.iter_mut().zip(&s.qu) {
            *k = -q;
        }
        cholesky_solve_in_place(
            s.quu_factor.as_ref(),
            faer::ColMut::from_slice_mut(&mut kr.k).as_mat_mut(),
        );
        for j in 0..ndx {
            for i in 0..nu {
                kr.gain[(i, j)] = -s.qux[(i, j)];
            }
        }
        cholesky_solve_in_place(s.quu_factor.as_ref(), kr.gain.as_mut());
    }
    Ok(())
}

/// The knot's value function from its policy: `V_x = Q_x + Kᵀ Q_u`, `V_xx = Q_xx + Q_uxᵀ K`
/// (symmetrised), plus `reg` on the diagonal. `Err` if `V_x` is not finite.
#[inline(always)]
fn value_function(s: &Scratch, kr: &mut KnotRiccati, reg: f64) -> Result<(), ()> {
    // Kᵀ with contiguous columns: the policy's solve left it in `rhs_t` (row i of K at
    // offset i(1 + ndx) + 1)
    let (nu, ndx) = (kr.gain.nrows(), kr.gain.ncols());
    let gain_t = faer::MatRef::from_column_major_slice_with_stride(
        &s.rhs_t[1.min(s.rhs_t.len())..],
        ndx,
        nu,
        ndx + 1,
    );
    kr.vx.copy_from_slice(&s.qx);
    gemv_transposed_add(&mut kr.vx, kr.gain.as_ref(), gain_t, &s.qu);
    gemm(
        kr.vxx.as_mut(),
        true,
        s.qux_t.as_ref(),
        kr.gain.as_ref(),
        1.0,
    );
    symmetrize(kr.vxx.as_mut());
    add_diagonal(&mut kr.vxx, reg);
    if !kr.vx.iter().all(|v| v.is_finite()) {
        return Err(());
    }
    Ok(())
}

/// `V_x = Q_x + Kᵀ Q_u` (the affine sweep; the backward pass has `Kᵀ` at hand).
#[inline(always)]
fn value_gradient(vx: &mut [f64], s: &Scratch, gain: &Mat<f64>) {
    vx.copy_from_slice(&s.qx);
    gemv(
        faer::ColMut::from_slice_mut(vx),
        true,
        gain.transpose(),
        ColRef::from_slice(&s.qu),
        1.0,
    );
}

/// The Q-function's gradients at a knot: `V_x' = v_{t+1} + V_xx,t+1 f_{t+1}` (the gap term
/// skipped when the gap is closed), `Q_x = q + Aᵀ V_x'`, `Q_u = r + Bᵀ V_x'`, into the
/// scratch's `v_plus`, `qx`, `qu`.
fn q_gradients(
    s: &mut Scratch,
    next: &KnotRiccati,
    next_gap: &[f64],
    c: &QuadraticModel,
    model: &KnotModel,
) {
    s.v_plus.copy_from_slice(&next.vx);
    if next_gap.iter().any(|g| *g != 0.0) {
        gemv(
            faer::ColMut::from_slice_mut(&mut s.v_plus),
            true,
            next.vxx.as_ref(),
            ColRef::from_slice(next_gap),
            1.0,
        );
    }
    // The transposed factors are formed explicitly (for these products and `q_hessians`'):
    // faer's kernel repacks a row-major left operand on every call, which costs more.
    transpose_into(s.fx_t.as_mut(), model.fx.as_ref());
    transpose_into(s.fu_t.as_mut(), model.fu.as_ref());
    s.qx.copy_from_slice(&c.lx);
    gemv_transposed_add(&mut s.qx, model.fx.as_ref(), s.fx_t.as_ref(), &s.v_plus);
    s.qu.copy_from_slice(&c.lu);
    gemv_transposed_add(&mut s.qu, model.fu.as_ref(), s.fu_t.as_ref(), &s.v_plus);
}

/// The linear rollout `δx_0 = f_0`, `δu_t = k_t + K_t δx_t`, `δx_{t+1} = A δx_t + B δu_t +
/// f_{t+1}` into the knots' `dx`, `du`; `visit(t, knot)` sees each running knot once its δu is
/// known (the expected change sums its terms there).
#[inline(always)]
fn linear_rollout<M: KnotModels + ?Sized>(
    knots: &mut [KnotRiccati],
    models: &M,
    lq: &LqProblem,
    mut visit: impl FnMut(usize, &KnotRiccati),
) {
    let horizon = knots.len() - 1;
    knots[0].dx.copy_from_slice(lq.gap(0));
    for t in 0..horizon {
        let (head, tail) = knots.split_at_mut(t + 1);
        let kr = &mut head[t];
        let next = &mut tail[0];
        policy_control(kr);
        visit(t, kr);
        linear_state_step(
            &mut next.dx,
            lq.gap(t + 1),
            models.knot_model(t),
            &kr.dx,
            &kr.du,
        );
    }
}

/// `δu = k + K δx` of a knot (its δx in `kr.dx`), into `kr.du`.
fn policy_control(kr: &mut KnotRiccati) {
    kr.du.copy_from_slice(&kr.k);
    gemv(
        ColMut::from_slice_mut(&mut kr.du),
        true,
        kr.gain.as_ref(),
        ColRef::from_slice(&kr.dx),
        1.0,
    );
}

/// `δx_{t+1} = f_{t+1} + A δx_t + B δu_t`.
fn linear_state_step(
    next_dx: &mut [f64],
    next_gap: &[f64],
    model: &KnotModel,
    dx: &[f64],
    du: &[f64],
) {
    next_dx.copy_from_slice(next_gap);
    gemv(
        ColMut::from_slice_mut(next_dx),
        true,
        model.fx.as_ref(),
        ColRef::from_slice(dx),
        1.0,
    );
    gemv(
        ColMut::from_slice_mut(next_dx),
        true,
        model.fu.as_ref(),
        ColRef::from_slice(du),
        1.0,
    );
}

fn add_diagonal(m: &mut Mat<f64>, v: f64) {
    for i in 0..m.nrows() {
        m[(i, i)] += v;
    }
}
