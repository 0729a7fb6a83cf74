//! The LQ subproblem of a shooting iteration as data ([`LqProblem`]) and its Riccati solver
//! ([`Riccati`]), shared by the shooting solvers (`tompc-ddp`) and the ADMM's linearized mode.
//!
//! About a trajectory y, knot t's subproblem in the deviations (δx, δu) is
//! `δx_{t+1} = A_t δx_t + B_t δu_t + f_{t+1}`, `δx_0 = f_0`, with the cost
//! `½δxᵀQδx + δuᵀSδx + ½δuᵀRδu + qᵀδx + rᵀδu` per knot and `½δxᵀQ_Tδx + q_Tᵀδx` at the end.
//! A = f_x, B = f_u and the cost (Q = ℓ_xx, S = ℓ_ux, R = ℓ_uu, q = ℓ_x, r = ℓ_u) are the
//! problem's [`KnotModel`]s, read where `calc_diff` wrote them ([`KnotModels`]); the
//! [`LqProblem`] holds what a solver adds: the gaps f, and its own copy of the cost of the
//! knots whose cost it changes (an augmented Lagrangian's penalty). The other knots are read in
//! place, so a shooting iteration copies no model.

mod riccati;
#[cfg(test)]
mod tests;

pub use riccati::{Riccati, RiccatiFailure};

use crate::dynamics::{Dynamics, SecondOrderScratch};
use crate::error::SolveError;
use crate::linalg::norm_inf;
use crate::penalty::Penalty;
use crate::problem::{KnotModel, Problem};
use crate::quadratic::QuadraticModel;
use crate::solver::ShootingSettings;
use crate::trajectory::Trajectory;
use faer::{Mat, MatMut};

/// Where the Riccati solver reads knot t's A = f_x, B = f_u and base cost: a [`Problem`]
/// after `calc_diff`, or a plain slice of T + 1 [`KnotModel`]s (the terminal one with an empty
/// `fx`, `fu`).
pub trait KnotModels {
    /// The number of running knots T.
    fn horizon(&self) -> usize;
    /// Knot t's model (t ≤ T).
    fn knot_model(&self, t: usize) -> &KnotModel;
}

impl<D: Dynamics> KnotModels for Problem<D> {
    #[inline(always)]
    fn horizon(&self) -> usize {
        Problem::horizon(self)
    }
    #[inline(always)]
    fn knot_model(&self, t: usize) -> &KnotModel {
        &self.knot_data(t).model
    }
}

impl KnotModels for [KnotModel] {
    fn horizon(&self) -> usize {
        self.len().saturating_sub(1)
    }
    fn knot_model(&self, t: usize) -> &KnotModel {
        &self[t]
    }
}

impl<M: KnotModels + ?Sized> KnotModels for &M {
    #[inline(always)]
    fn horizon(&self) -> usize {
        (**self).horizon()
    }
    #[inline(always)]
    fn knot_model(&self, t: usize) -> &KnotModel {
        (**self).knot_model(t)
    }
}

/// One knot's solver-side terms.
struct LqKnot {
    /// The knot's own cost, valid if `own_cost` (otherwise the model's is read).
    cost: QuadraticModel,
    own_cost: bool,
    /// Gap `f_t`: `x0 ⊖ x_0` at t = 0, `f(x_{t-1}, u_{t-1}) ⊖ x_t` after.
    gap: Vec<f64>,
}

/// The solver-side terms of an LQ subproblem over T + 1 knots (see the module): the gaps and
/// the costs a solver changed. Sized once per problem shape ([`LqProblem::ensure`]).
pub struct LqProblem {
    shape: (usize, usize, usize),
    knots: Vec<LqKnot>,
    gap_norm: f64,
}

impl Default for LqProblem {
    fn default() -> Self {
        Self::new(0, 0, 0)
    }
}

impl LqProblem {
    /// T + 1 knots of tangent dimension `ndx` and `nu` controls (none at the terminal knot),
    /// gaps closed, every cost read from the models.
    pub fn new(horizon: usize, ndx: usize, nu: usize) -> Self {
        let knot = |nu| LqKnot {
            cost: QuadraticModel::zeros(ndx, nu),
            own_cost: false,
            gap: vec![0.0; ndx],
        };
        let mut knots: Vec<LqKnot> = (0..horizon).map(|_| knot(nu)).collect();
        knots.push(knot(0));
        Self {
            shape: (horizon, ndx, nu),
            knots,
            gap_norm: 0.0,
        }
    }

    /// Resizes for this shape if it changed (the only place that allocates).
    pub fn ensure(&mut self, horizon: usize, ndx: usize, nu: usize) {
        if self.shape != (horizon, ndx, nu) {
            *self = Self::new(horizon, ndx, nu);
        }
    }

    /// The number of running knots T.
    pub fn horizon(&self) -> usize {
        self.shape.0
    }

    /// Knot t's cost: its own copy if it has one, else the model's.
    #[inline(always)]
    pub fn cost<'a, M: KnotModels + ?Sized>(
        &'a self,
        models: &'a M,
        t: usize,
    ) -> &'a QuadraticModel {
        let k = &self.knots[t];
        if k.own_cost {
            &k.cost
        } else {
            &models.knot_model(t).cost
        }
    }

    /// Whether knot t's cost is its own copy.
    pub fn has_own_cost(&self, t: usize) -> bool {
        self.knots[t].own_cost
    }

    /// Knot t's cost becomes its own copy, its Hessian copied from `base`; returns it for the
    /// caller to add its terms (its gradient is set by [`LqProblem::own_gradient`]).
    pub fn own_hessian(&mut self, t: usize, base: &QuadraticModel) -> &mut QuadraticModel {
        let k = &mut self.knots[t];
        copy_mat(&mut k.cost.lxx, &base.lxx);
        copy_mat(&mut k.cost.lux, &base.lux);
        copy_mat(&mut k.cost.luu, &base.luu);
        k.own_cost = true;
        &mut k.cost
    }

    /// Copies `base`'s gradient into knot t's own cost and returns it (read only once the knot
    /// owns its cost, [`LqProblem::own_hessian`]).
    pub fn own_gradient(&mut self, t: usize, base: &QuadraticModel) -> &mut QuadraticModel {
        let c = &mut self.knots[t].cost;
        c.lx.copy_from_slice(&base.lx);
        c.lu.copy_from_slice(&base.lu);
        c
    }

    /// Every knot reads the model's cost again.
    pub fn use_model_costs(&mut self) {
        for k in &mut self.knots {
            k.own_cost = false;
        }
    }

    /// The augmented Lagrangian's terms on the costs: knots 0..=`through` with a penalty
    /// entry own the model's Hessian plus `Gᵀdiag(ρ)G`, those without read the model's cost
    /// (later knots keep what they had); then [`LqProblem::load_penalty_gradients`]. The
    /// penalty fits the problem ([`Penalty::check`]).
    pub fn load_penalty<M: KnotModels + ?Sized>(
        &mut self,
        models: &M,
        penalty: &Penalty,
        y: &Trajectory,
        through: usize,
    ) {
        let count = through.saturating_add(1).min(self.knots.len());
        for t in 0..count {
            let Some(p) = penalty.knots[t].as_ref() else {
                self.knots[t].own_cost = false;
                continue;
            };
            p.add_hessian(self.own_hessian(t, &models.knot_model(t).cost));
        }
        self.load_penalty_gradients(models, penalty, y);
    }

    /// The gradients of the penalised knots, the model's plus `Gᵀdiag(ρ)(G y − c)` at `y` for
    /// the penalty's current targets c (all that changes when only the targets move).
    pub fn load_penalty_gradients<M: KnotModels + ?Sized>(
        &mut self,
        models: &M,
        penalty: &Penalty,
        y: &Trajectory,
    ) {
        let horizon = self.horizon();
        for t in 0..self.knots.len() {
            let Some(p) = penalty.knots[t].as_ref() else {
                continue;
            };
            let c = self.own_gradient(t, &models.knot_model(t).cost);
            let u: &[f64] = if t < horizon { &y.us[t] } else { &[] };
            p.add_gradient(&y.xs[t], u, &mut c.lx, &mut c.lu);
        }
    }

    /// Gap `f_t` (ndx).
    pub fn gap(&self, t: usize) -> &[f64] {
        &self.knots[t].gap
    }

    /// ‖f‖∞ over every knot, as of the last [`LqProblem::measure_gaps`],
    /// [`LqProblem::set_gaps`] or [`LqProblem::clear_gaps`].
    pub fn gap_norm(&self) -> f64 {
        self.gap_norm
    }

    /// The gaps of `traj` from the problem's last `calc` at `traj` (multiple shooting):
    /// `f_0 = x0 ⊖ x_0`, `f_{t+1} = f(x_t, u_t) ⊖ x_{t+1}`. Returns ‖f‖∞.
    pub fn measure_gaps<D: Dynamics>(&mut self, problem: &Problem<D>, traj: &Trajectory) -> f64 {
        let space = problem.state_space();
        let horizon = problem.horizon();
        space.state_diff(&traj.xs[0], problem.x0(), &mut self.knots[0].gap);
        for t in 0..horizon {
            space.state_diff(
                &traj.xs[t + 1],
                &problem.knot_data(t).x_next,
                &mut self.knots[t + 1].gap,
            );
        }
        self.refresh_gap_norm()
    }

    /// Writes every gap through `fill(t, f_t)`; returns ‖f‖∞.
    pub fn set_gaps(&mut self, mut fill: impl FnMut(usize, &mut [f64])) -> f64 {
        for (t, k) in self.knots.iter_mut().enumerate() {
            fill(t, &mut k.gap);
        }
        self.refresh_gap_norm()
    }

    /// Closes every gap (single shooting, or after a full multiple-shooting step).
    pub fn clear_gaps(&mut self) {
        for k in &mut self.knots {
            k.gap.fill(0.0);
        }
        self.gap_norm = 0.0;
    }

    fn refresh_gap_norm(&mut self) -> f64 {
        let norm = self
            .knots
            .iter()
            .map(|k| norm_inf(&k.gap))
            .fold(0.0, f64::max);
        self.gap_norm = norm;
        norm
    }
}

/// A term added to knot t's Q-function Hessians during the backward pass, once the next knot's
/// value gradient is known: DDP's second-order dynamics term ([`DynamicsCurvature`]).
pub trait Curvature<M: ?Sized> {
    /// Adds knot t's term to `Q_xx` (ndx × ndx), `Q_ux` (nu × ndx) and `Q_uu` (nu × nu) for the
    /// next knot's value gradient `v_next` (its gap term included); the solver symmetrises
    /// `Q_xx` and `Q_uu` after.
    fn add(
        &mut self,
        models: &mut M,
        t: usize,
        v_next: &[f64],
        qxx: MatMut<'_, f64>,
        qux: MatMut<'_, f64>,
        quu: MatMut<'_, f64>,
    ) -> Result<(), SolveError>;
}

/// DDP's term `V_x'·∇²f` of the dynamics at `traj`
/// ([`Dynamics::second_order_contraction`]).
pub struct DynamicsCurvature<'a> {
    traj: &'a Trajectory,
    scratch: &'a mut SecondOrderScratch,
}

impl<'a> DynamicsCurvature<'a> {
    /// The term at the linearisation point `traj`, with the finite-difference scratch.
    pub fn new(traj: &'a Trajectory, scratch: &'a mut SecondOrderScratch) -> Self {
        Self { traj, scratch }
    }
}

impl<D: Dynamics> Curvature<Problem<D>> for DynamicsCurvature<'_> {
    fn add(
        &mut self,
        problem: &mut Problem<D>,
        t: usize,
        v_next: &[f64],
        qxx: MatMut<'_, f64>,
        qux: MatMut<'_, f64>,
        quu: MatMut<'_, f64>,
    ) -> Result<(), SolveError> {
        let (stage, data) = problem.knot_mut(t);
        stage
            .dynamics
            .second_order_contraction(
                &mut data.dynamics,
                &self.traj.xs[t],
                &self.traj.us[t],
                v_next,
                self.scratch,
                qxx,
                qux,
                quu,
            )
            .map_err(|source| SolveError::Model { knot: t, source })
    }
}

/// How a shooting solver forms a linearisation's LQ and steps along its policy
/// ([`crate::ShootingSolver::lq_workspace`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LqScheme {
    /// Multiple shooting (FDDP): the linearisation keeps the iterate's gaps, and a step of
    /// length α leaves `(1 − α)` of them. Otherwise the states are rolled out from x0 and the
    /// gaps are closed.
    pub multiple_shooting: bool,
    /// The dynamics' second-order term enters the backward pass (DDP), where the dynamics
    /// have it analytically or the settings ask for finite differences
    /// ([`LqScheme::uses_second_order`]).
    pub second_order: bool,
}

impl LqScheme {
    /// Whether the backward pass adds [`DynamicsCurvature`] on `problem` with `settings`
    /// (Gauss-Newton otherwise).
    pub fn uses_second_order<D: Dynamics>(
        &self,
        problem: &Problem<D>,
        settings: &ShootingSettings,
    ) -> bool {
        self.second_order
            && (problem.state_space().has_analytic_second_order()
                || settings.finite_difference_second_order)
    }
}

/// A shooting solver's LQ buffers: the data, its Riccati solver, the trial trajectory of the
/// nonlinear rollout and DDP's second-order scratch. Sized once per problem shape.
pub struct LqWorkspace {
    /// The solver-side LQ terms.
    pub data: LqProblem,
    /// The factorisation, policy and value function.
    pub riccati: Riccati,
    /// The trial of [`Riccati::rollout`].
    pub trial: Trajectory,
    /// Scratch of [`DynamicsCurvature`].
    pub second_order: SecondOrderScratch,
}

impl Default for LqWorkspace {
    fn default() -> Self {
        Self {
            data: LqProblem::default(),
            riccati: Riccati::default(),
            trial: Trajectory::zeros(0, 0, 0),
            second_order: SecondOrderScratch::default(),
        }
    }
}

impl LqWorkspace {
    /// Resizes for `problem` if its shape changed (the only place that allocates).
    pub fn ensure<D: Dynamics>(&mut self, problem: &Problem<D>) {
        let (horizon, nx, ndx, nu) = (problem.horizon(), problem.nx(), problem.ndx(), problem.nu());
        self.data.ensure(horizon, ndx, nu);
        self.riccati.ensure(horizon, nx, ndx, nu);
        let t = &self.trial;
        let fits = t.horizon() == horizon
            && t.xs.first().map_or(0, Vec::len) == nx
            && t.us.first().map_or(nu, Vec::len) == nu;
        if !fits {
            self.trial = Trajectory::zeros(nx, nu, horizon);
        }
    }
}

impl LqWorkspace {
    /// The backward pass on `problem`'s models (after `calc_diff` at `y`) and this
    /// workspace's terms, with [`DynamicsCurvature`] at `y` where `scheme` uses it, `reg`
    /// raised until every `Q_uu` is positive definite
    /// ([`Riccati::factorize_regularized`]); returns the stopping measure Σ‖Q_u‖².
    pub fn factorize<D: Dynamics>(
        &mut self,
        problem: &mut Problem<D>,
        y: &Trajectory,
        scheme: LqScheme,
        settings: &ShootingSettings,
        reg: &mut f64,
    ) -> Result<f64, SolveError> {
        let second_order = scheme.uses_second_order(problem, settings);
        let mut term = DynamicsCurvature::new(y, &mut self.second_order);
        let curvature = second_order.then_some(&mut term as &mut dyn Curvature<Problem<D>>);
        self.riccati
            .factorize_regularized(problem, &self.data, reg, settings, curvature)
    }
}

/// `dst = src` for equally shaped matrices, column by column (faer's general `copy_from` costs
/// several times more for the small blocks of a knot). Panics if the shapes differ.
pub(crate) fn copy_mat(dst: &mut Mat<f64>, src: &Mat<f64>) {
    assert_eq!((dst.nrows(), dst.ncols()), (src.nrows(), src.ncols()));
    for j in 0..src.ncols() {
        dst.col_as_slice_mut(j).copy_from_slice(src.col_as_slice(j));
    }
}
