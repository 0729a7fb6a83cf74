//! Solver workspace: every buffer a shooting iteration needs, sized once per problem shape.

use faer::Mat;
use tompc_core::{
    DimensionError, Dynamics, KnotModel, Penalty, Problem, ProblemError, QuadraticModel, Trajectory,
};

/// The quadratic cost model a pass reads at a knot: the solver's penalised copy if the knot
/// is `penalised` (made by [`Workspace::load_models`]), else the problem's model itself
/// (unpenalised knots are not copied).
pub(crate) fn cost_model<'a>(
    copy: &'a QuadraticModel,
    penalised: bool,
    m: &'a KnotModel,
) -> &'a QuadraticModel {
    if penalised {
        copy
    } else {
        &m.cost
    }
}

/// Per-knot buffers: the penalised quadratic model, the value function and the policy.
pub(crate) struct KnotWs {
    /// Penalised cost model, valid if `penalised` (otherwise read the problem's).
    pub cost: QuadraticModel,
    pub penalised: bool,
    pub vx: Vec<f64>,
    pub vxx: Mat<f64>,
    /// Feed-forward `k` (nu) and gain `K` (nu × ndx) of `δu = αk + Kδx`.
    pub k: Vec<f64>,
    pub gain: Mat<f64>,
    /// Cholesky factor of the regularised Q_uu of the last backward pass (kept for the LQ
    /// interface's affine sweeps).
    pub quu_chol: Mat<f64>,
    /// Gap `f̄_t`: `x0 ⊖ x_0` at t = 0, `f(x_{t-1}, u_{t-1}) ⊖ x_t` after.
    pub gap: Vec<f64>,
    /// Linearised search direction in state, for the expected-decrease model.
    pub dx: Vec<f64>,
}

impl KnotWs {
    fn new(ndx: usize, nu: usize) -> Self {
        Self {
            cost: QuadraticModel::zeros(ndx, nu),
            penalised: false,
            vx: vec![0.0; ndx],
            vxx: Mat::zeros(ndx, ndx),
            k: vec![0.0; nu],
            gain: Mat::zeros(nu, ndx),
            quu_chol: Mat::zeros(nu, nu),
            gap: vec![0.0; ndx],
            dx: vec![0.0; ndx],
        }
    }
}

/// Scratch shared by all knots of a backward or forward pass.
pub(crate) struct Scratch {
    pub qx: Vec<f64>,
    pub qu: Vec<f64>,
    pub qux: Mat<f64>,
    pub quu: Mat<f64>,
    pub quu_factor: Mat<f64>,
    pub v_plus: Vec<f64>,
    pub vxx_fx: Mat<f64>,
    pub vxx_fu: Mat<f64>,
    /// `f_xᵀ`, `f_uᵀ`, `Q_uxᵀ` of the current knot.
    pub fx_t: Mat<f64>,
    pub fu_t: Mat<f64>,
    pub qux_t: Mat<f64>,
    /// `−[Q_u Q_ux]ᵀ` ((1 + ndx) × nu, column-major), solved in place into `[k K]ᵀ`.
    pub rhs_t: Vec<f64>,
    pub du: Vec<f64>,
    pub dx: Vec<f64>,
    pub x_tmp: Vec<f64>,
}

/// All buffers of a solver, reused across iterations and solves of same-shaped problems.
pub(crate) struct Workspace {
    pub shape: (usize, usize, usize, usize),
    pub knots: Vec<KnotWs>,
    pub scratch: Scratch,
    pub trial: Trajectory,
    pub gap_norm: f64,
}

impl Workspace {
    pub fn empty() -> Self {
        Self::new(0, 0, 0, 0)
    }

    fn new(horizon: usize, nx: usize, ndx: usize, nu: usize) -> Self {
        let mut knots: Vec<KnotWs> = (0..horizon).map(|_| KnotWs::new(ndx, nu)).collect();
        knots.push(KnotWs::new(ndx, 0));
        Self {
            shape: (horizon, nx, ndx, nu),
            knots,
            scratch: Scratch {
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
                du: vec![0.0; nu],
                dx: vec![0.0; ndx],
                x_tmp: vec![0.0; nx],
            },
            trial: Trajectory::zeros(nx, nu, horizon),
            gap_norm: 0.0,
        }
    }

    /// Resizes for `problem` if its shape changed (the only place that allocates).
    pub fn ensure<D: Dynamics>(&mut self, problem: &Problem<D>) {
        let shape = (problem.horizon(), problem.nx(), problem.ndx(), problem.nu());
        if self.shape != shape {
            *self = Self::new(shape.0, shape.1, shape.2, shape.3);
        }
    }

    /// Copies the quadratic model of every penalised knot from the problem and adds the
    /// penalty to it; the other knots are read from the problem directly (see [`cost_model`]).
    pub fn load_models<D: Dynamics>(
        &mut self,
        problem: &Problem<D>,
        penalty: Option<&Penalty>,
        traj: &Trajectory,
    ) {
        self.load_models_through(problem, penalty, traj, usize::MAX);
    }

    /// [`Workspace::load_models`] for knots 0..=`through` only (the others keep their copies);
    /// the gradients of every knot are refreshed.
    pub fn load_models_through<D: Dynamics>(
        &mut self,
        problem: &Problem<D>,
        penalty: Option<&Penalty>,
        traj: &Trajectory,
        through: usize,
    ) {
        let count = through.saturating_add(1).min(self.knots.len());
        for (t, kw) in self.knots.iter_mut().enumerate().take(count) {
            let Some(p) = penalty.and_then(|p| p.knots[t].as_ref()) else {
                kw.penalised = false;
                continue;
            };
            let m = &problem.knot_data(t).model;
            let c = &mut kw.cost;
            copy_mat(&mut c.lxx, &m.cost.lxx);
            copy_mat(&mut c.lux, &m.cost.lux);
            copy_mat(&mut c.luu, &m.cost.luu);
            p.add_hessian(c);
            kw.penalised = true;
        }
        self.load_gradients(problem, penalty, traj);
    }

    /// Refreshes only the gradients of the penalised knots for the penalty's current targets
    /// (its Hessian, in the copies since [`Workspace::load_models`], does not depend on them).
    pub fn load_gradients<D: Dynamics>(
        &mut self,
        problem: &Problem<D>,
        penalty: Option<&Penalty>,
        traj: &Trajectory,
    ) {
        let horizon = problem.horizon();
        for (t, kw) in self.knots.iter_mut().enumerate() {
            let Some(p) = penalty.and_then(|p| p.knots[t].as_ref()) else {
                continue;
            };
            let m = &problem.knot_data(t).model;
            let c = &mut kw.cost;
            c.lx.copy_from_slice(&m.cost.lx);
            c.lu.copy_from_slice(&m.cost.lu);
            let u: &[f64] = if t < horizon { &traj.us[t] } else { &[] };
            p.add_gradient(&traj.xs[t], u, &mut c.lx, &mut c.lu);
        }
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

/// Checks that a penalty fits the problem: T + 1 entries, G of the right widths, Euclidean states.
pub(crate) fn check_penalty<D: Dynamics>(
    problem: &Problem<D>,
    penalty: Option<&Penalty>,
) -> Result<(), ProblemError> {
    let Some(p) = penalty else { return Ok(()) };
    let horizon = problem.horizon();
    // the message is formatted only on failure: a warm solve allocates nothing
    let dim = |what: &dyn Fn() -> String, expected: usize, got: usize| {
        DimensionError::check(what, expected, got).map_err(ProblemError::from)
    };
    dim(&|| "penalty knots".into(), horizon + 1, p.knots.len())?;
    if problem.nx() != problem.ndx() {
        return Err(ProblemError::InvalidSetting {
            name: "penalty",
            why: "penalties need Euclidean states (nx = ndx)".into(),
        });
    }
    for (t, k) in p.knots.iter().enumerate() {
        if let Some(k) = k {
            let nu = if t < horizon { problem.nu() } else { 0 };
            dim(
                &|| format!("penalty[{t}] gx columns"),
                problem.nx(),
                k.gx().ncols(),
            )?;
            dim(&|| format!("penalty[{t}] gu columns"), nu, k.gu().ncols())?;
            if k.target.iter().any(|v| !v.is_finite()) {
                return Err(ProblemError::NonFinite(format!("penalty[{t}] target")));
            }
        }
    }
    Ok(())
}

/// Total penalty value of a trajectory (0 without a penalty).
pub(crate) fn penalty_value(penalty: Option<&Penalty>, traj: &Trajectory) -> f64 {
    penalty.map_or(0.0, |p| p.value(traj))
}
