//! The shooting problem: x0, T running stages, a terminal stage, and every knot's workspace.

use crate::constraint::{BoxSet, PolytopeSet};
use crate::cost::CostSum;
use crate::dynamics::Dynamics;
use crate::error::{DimensionError, ModelError, ProblemError, SolveError};
use crate::knot_constraint::{KnotConstraint, RowLinearization};
use crate::linalg::all_finite;
use crate::quadratic::QuadraticModel;
use crate::stage::{Stage, TerminalStage};
use crate::trajectory::Trajectory;
use faer::Mat;
use rayon::prelude::*;

/// Evaluation results of one knot: the data half of the model/data split.
pub struct KnotData<D: Dynamics> {
    /// The dynamics workspace (also read by the costs).
    pub dynamics: D::Data,
    /// The cost workspace.
    pub cost: crate::cost::CostSumData,
    /// `f(x_t, u_t)` from the last `calc` (empty at the terminal knot).
    pub x_next: Vec<f64>,
    /// Cost value from the last `calc`.
    pub value: f64,
    /// The quadratic model of the knot from the last `calc_diff`.
    pub model: KnotModel,
}

/// Derivatives of one knot: `f_x, f_u` and the cost's quadratic model.
#[derive(Debug, Clone)]
pub struct KnotModel {
    /// `∂f/∂x`, ndx × ndx (0 × 0 at the terminal knot).
    pub fx: Mat<f64>,
    /// `∂f/∂u`, ndx × nu.
    pub fu: Mat<f64>,
    /// The cost's gradient and (Gauss-Newton) Hessian.
    pub cost: QuadraticModel,
}

impl KnotModel {
    fn new(ndx: usize, nu: usize, has_dynamics: bool) -> Self {
        let nf = if has_dynamics { ndx } else { 0 };
        Self {
            fx: Mat::zeros(nf, nf),
            fu: Mat::zeros(nf, nu),
            cost: QuadraticModel::zeros(ndx, nu),
        }
    }

    fn is_finite(&self) -> bool {
        let [lxx, lux, luu] = self.cost.blocks();
        all_finite(
            &[&self.cost.lx, &self.cost.lu],
            &[lxx, lux, luu, self.fx.as_ref(), self.fu.as_ref()],
        )
    }
}

/// An optimal-control problem in shooting form:
/// `min Σ_t ℓ_t(x_t, u_t) + ℓ_T(x_T)  s.t.  x_{t+1} = f_t(x_t, u_t), x_0 = x0`.
///
/// It owns the models, the knots' hard constraints (on their stages) and one workspace per
/// knot, created once here; evaluation reuses them. Time-varying references are changed in
/// place through [`Problem::stage_mut`], constraints through [`Problem::constraint_mut`]: a
/// constrained solver (the ADMM) only reads them.
pub struct Problem<D: Dynamics> {
    x0: Vec<f64>,
    stages: Vec<Stage<D>>,
    terminal: TerminalStage<D>,
    data: Vec<KnotData<D>>,
    terminal_data: KnotData<D>,
    parallel: bool,
    /// Knots whose constraint maps (G, row scales) were edited since a solver last read them.
    constraint_edited: Vec<bool>,
    /// The constraint rows that linearise nonlinear functions of (x, u), if any.
    row_linearization: Option<Box<dyn RowLinearization>>,
}

fn model_err(knot: usize) -> impl Fn(ModelError) -> SolveError {
    move |source| SolveError::Model { knot, source }
}

fn check_len(what: impl Fn() -> String, expected: usize, got: usize) -> Result<(), ProblemError> {
    Ok(DimensionError::check(what, expected, got)?)
}

fn check_finite(what: impl Fn() -> String, v: &[f64]) -> Result<(), ProblemError> {
    if v.iter().all(|e| e.is_finite()) {
        Ok(())
    } else {
        Err(ProblemError::NonFinite(what()))
    }
}

impl<D: Dynamics> Problem<D> {
    /// Builds a problem and every knot's workspace. All stages must agree on nx, ndx and nu, and
    /// the costs must be built for those sizes (terminal cost with nu = 0).
    pub fn new(
        x0: Vec<f64>,
        stages: Vec<Stage<D>>,
        terminal: TerminalStage<D>,
    ) -> Result<Self, ProblemError> {
        let first = stages.first().ok_or(ProblemError::EmptyHorizon)?;
        let (nx, ndx, nu) = (
            first.dynamics.nx(),
            first.dynamics.ndx(),
            first.dynamics.nu(),
        );
        check_len(|| "x0".into(), nx, x0.len())?;
        check_finite(|| "x0".into(), &x0)?;
        for (t, s) in stages.iter().enumerate() {
            check_len(|| format!("stage {t} dynamics nx"), nx, s.dynamics.nx())?;
            check_len(|| format!("stage {t} dynamics ndx"), ndx, s.dynamics.ndx())?;
            check_len(|| format!("stage {t} dynamics nu"), nu, s.dynamics.nu())?;
            check_len(|| format!("stage {t} cost ndx"), ndx, s.cost.ndx())?;
            check_len(|| format!("stage {t} cost nu"), nu, s.cost.nu())?;
        }
        check_len(|| "terminal cost ndx".into(), ndx, terminal.cost.ndx())?;
        check_len(|| "terminal cost nu".into(), 0, terminal.cost.nu())?;
        check_len(|| "terminal dynamics nx".into(), nx, terminal.dynamics.nx())?;
        let data = stages
            .iter()
            .map(|s| KnotData {
                dynamics: s.dynamics.create_data(),
                cost: s.cost.create_data(),
                x_next: vec![0.0; nx],
                value: 0.0,
                model: KnotModel::new(ndx, nu, true),
            })
            .collect();
        let terminal_data = KnotData {
            dynamics: terminal.dynamics.create_data(),
            cost: terminal.cost.create_data(),
            x_next: Vec::new(),
            value: 0.0,
            model: KnotModel::new(ndx, 0, false),
        };
        let knots = stages.len() + 1;
        Ok(Self {
            x0,
            stages,
            terminal,
            data,
            terminal_data,
            parallel: false,
            constraint_edited: vec![false; knots],
            row_linearization: None,
        })
    }

    /// Number of running knots T.
    pub fn horizon(&self) -> usize {
        self.stages.len()
    }
    /// State dimension.
    pub fn nx(&self) -> usize {
        self.x0.len()
    }
    /// State tangent dimension.
    pub fn ndx(&self) -> usize {
        self.stages[0].dynamics.ndx()
    }
    /// Control dimension.
    pub fn nu(&self) -> usize {
        self.stages[0].dynamics.nu()
    }
    /// The initial state.
    pub fn x0(&self) -> &[f64] {
        &self.x0
    }

    /// Replaces the initial state in place (each MPC cycle does this with the measured state).
    pub fn set_x0(&mut self, x0: &[f64]) -> Result<(), ProblemError> {
        check_len(|| "x0".into(), self.nx(), x0.len())?;
        check_finite(|| "x0".into(), x0)?;
        self.x0.copy_from_slice(x0);
        Ok(())
    }

    /// Evaluate knots in parallel (rayon) in [`Problem::calc`] / [`Problem::calc_diff`].
    pub fn set_parallel(&mut self, parallel: bool) {
        self.parallel = parallel;
    }

    /// True if any knot carries a hard constraint.
    pub fn has_constraints(&self) -> bool {
        self.stages.iter().any(|s| s.constraint.is_some()) || self.terminal.constraint.is_some()
    }

    /// The hard constraint of knot `t` (`t == T`: the terminal one), if any.
    pub fn constraint(&self, t: usize) -> Option<&KnotConstraint> {
        match t.cmp(&self.horizon()) {
            std::cmp::Ordering::Less => self.stages[t].constraint.as_ref(),
            std::cmp::Ordering::Equal => self.terminal.constraint.as_ref(),
            std::cmp::Ordering::Greater => None,
        }
    }

    /// The hard constraint of knot `t`, to edit in place between solves (its maps G, row
    /// scales or set; shapes must stay the same, the next solve re-checks them). Marks the knot
    /// edited, so a constrained solver re-reads its maps.
    pub fn constraint_mut(&mut self, t: usize) -> Option<&mut KnotConstraint> {
        let slot = constraint_place(&mut self.stages, &mut self.terminal, t)?.as_mut()?;
        self.constraint_edited[t] = true;
        Some(slot)
    }

    /// The set of knot `t`'s constraint as a [`BoxSet`], to update its bounds in place between
    /// solves (a solver re-reads the sets at every solve; the maps G are not marked edited).
    pub fn box_set_mut(&mut self, t: usize) -> Option<&mut BoxSet> {
        self.constraint_slot(t)?.as_mut()?.set.as_box_mut()
    }

    /// The set of knot `t`'s constraint as a [`PolytopeSet`], to update its rows, bounds and
    /// cost in place between solves (its QP shape must stay the same).
    pub fn polytope_set_mut(&mut self, t: usize) -> Option<&mut PolytopeSet> {
        self.constraint_slot(t)?.as_mut()?.set.as_polytope_mut()
    }

    /// Replaces every knot's hard constraint (T + 1 entries, the terminal last; `None` where a
    /// knot has none), e.g. to pair a problem built without them with a constrained solver.
    pub fn set_constraints(
        &mut self,
        constraints: Vec<Option<KnotConstraint>>,
    ) -> Result<(), ProblemError> {
        let knots = self.horizon() + 1;
        check_len(
            || "constraints (one entry per knot, T + 1)".into(),
            knots,
            constraints.len(),
        )?;
        for (t, c) in constraints.into_iter().enumerate() {
            if let Some(slot) = self.constraint_slot(t) {
                *slot = c;
            }
            self.constraint_edited[t] = true;
        }
        Ok(())
    }

    /// Knot `t`'s constraint place itself, for a constrained solver that holds the constraints
    /// for the length of one solve (it swaps them out and back, which allocates nothing).
    pub fn constraint_slot(&mut self, t: usize) -> Option<&mut Option<KnotConstraint>> {
        constraint_place(&mut self.stages, &mut self.terminal, t)
    }

    /// True if knot `t`'s constraint maps were edited since the last call (which clears it).
    pub fn take_constraint_edited(&mut self, t: usize) -> bool {
        self.constraint_edited
            .get_mut(t)
            .is_some_and(std::mem::take)
    }

    /// Largest violation of the knots' sets by `G (x_t, u_t)` of `traj` (each set's own
    /// units), over every knot: how far a plan is from meeting the constraints as they stand
    /// (0 without constraints).
    pub fn constraint_violation(&self, traj: &Trajectory) -> f64 {
        let horizon = traj.horizon().min(self.horizon());
        let mut worst = 0.0f64;
        let mut gy = Vec::new();
        for t in 0..=horizon {
            let Some(c) = self.constraint(t) else {
                continue;
            };
            gy.resize(c.set.dim(), 0.0);
            let u: &[f64] = if t < traj.horizon() { &traj.us[t] } else { &[] };
            c.apply(&traj.xs[t], u, &mut gy);
            worst = worst.max(c.set.violation(&gy));
        }
        worst
    }

    /// Declares constraint rows that linearise nonlinear functions of (x, u) (a frame's
    /// position against a plane, a distance): a solver that re-linearises (the ADMM's
    /// linearized mode) asks `rows` to rewrite them about each linearisation point.
    pub fn set_row_linearization(&mut self, rows: Box<dyn RowLinearization>) {
        self.row_linearization = Some(rows);
    }

    /// The nonlinear rows' linearisation (see [`Problem::set_row_linearization`]), for a solver
    /// to hold for the length of a solve and give back.
    pub fn row_linearization_slot(&mut self) -> &mut Option<Box<dyn RowLinearization>> {
        &mut self.row_linearization
    }

    /// Takes the problem apart into its stages (e.g. to rebuild it after adding cost terms,
    /// which changes the shape of the knots' workspaces).
    pub fn into_parts(self) -> (Vec<Stage<D>>, TerminalStage<D>) {
        (self.stages, self.terminal)
    }

    /// The running stages.
    pub fn stages(&self) -> &[Stage<D>] {
        &self.stages
    }

    /// Mutable access to running stage `t` (to update references or weights in place).
    pub fn stage_mut(&mut self, t: usize) -> Result<&mut Stage<D>, ProblemError> {
        let horizon = self.horizon();
        self.stages
            .get_mut(t)
            .ok_or(ProblemError::KnotOutOfRange { index: t, horizon })
    }

    /// The terminal stage.
    pub fn terminal(&self) -> &TerminalStage<D> {
        &self.terminal
    }

    /// Mutable access to the terminal stage.
    pub fn terminal_mut(&mut self) -> &mut TerminalStage<D> {
        &mut self.terminal
    }

    /// Workspace of running knot `t` (`t < T`) or of the terminal knot (`t == T`).
    pub fn knot_data(&self, t: usize) -> &KnotData<D> {
        if t < self.horizon() {
            &self.data[t]
        } else {
            &self.terminal_data
        }
    }

    /// The total cost of the last evaluation of every knot (`calc` or `rollout`), without
    /// evaluating anything.
    pub fn last_cost(&self) -> f64 {
        self.data.iter().map(|d| d.value).sum::<f64>() + self.terminal_data.value
    }

    /// Mutable workspace and model of running knot `t`, e.g. for DDP's second-order term.
    pub fn knot_mut(&mut self, t: usize) -> (&Stage<D>, &mut KnotData<D>) {
        (&self.stages[t], &mut self.data[t])
    }

    /// The dynamics of the first stage: the state space the solvers use for `diff`/`integrate`.
    pub fn state_space(&self) -> &D {
        &self.stages[0].dynamics
    }

    /// Checks that a trajectory fits the problem (lengths, dimensions, finiteness).
    pub fn check_trajectory(&self, traj: &Trajectory, name: &str) -> Result<(), ProblemError> {
        let t = self.horizon();
        check_len(|| format!("{name}: number of states"), t + 1, traj.xs.len())?;
        check_len(|| format!("{name}: number of controls"), t, traj.us.len())?;
        for (k, x) in traj.xs.iter().enumerate() {
            check_len(|| format!("{name}: xs[{k}]"), self.nx(), x.len())?;
            check_finite(|| format!("{name}: xs[{k}]"), x)?;
        }
        for (k, u) in traj.us.iter().enumerate() {
            check_len(|| format!("{name}: us[{k}]"), self.nu(), u.len())?;
            check_finite(|| format!("{name}: us[{k}]"), u)?;
        }
        Ok(())
    }

    /// Evaluates `f` and ℓ at running knot `t`; returns the cost. Errors name the knot.
    pub fn calc_knot(&mut self, t: usize, x: &[f64], u: &[f64]) -> Result<f64, SolveError> {
        calc_running(&self.stages[t], &mut self.data[t], t, x, u)
    }

    /// Evaluates the terminal cost at `x`.
    pub fn calc_terminal(&mut self, x: &[f64]) -> Result<f64, SolveError> {
        let t = self.horizon();
        let (s, d) = (&self.terminal, &mut self.terminal_data);
        s.dynamics
            .calc_terminal(&mut d.dynamics, x)
            .map_err(model_err(t))?;
        d.value = s
            .cost
            .calc(&mut d.cost, &d.dynamics, x, &[])
            .map_err(model_err(t))?;
        if !d.value.is_finite() {
            return Err(SolveError::NonFinite {
                what: "cost",
                knot: t,
            });
        }
        Ok(d.value)
    }

    /// Derivatives at running knot `t` (after [`Problem::calc_knot`] at the same point).
    pub fn calc_diff_knot(&mut self, t: usize, x: &[f64], u: &[f64]) -> Result<(), SolveError> {
        calc_diff_running(&self.stages[t], &mut self.data[t], t, x, u)
    }

    /// Derivatives of the terminal cost (after [`Problem::calc_terminal`]).
    pub fn calc_diff_terminal(&mut self, x: &[f64]) -> Result<(), SolveError> {
        let t = self.horizon();
        cost_derivatives(&self.terminal.cost, &mut self.terminal_data, t, x, &[])
    }

    /// Evaluates every knot at `traj` (no rollout: `x_next` is `f(x_t, u_t)`, not `x_{t+1}`).
    /// Returns the total cost.
    pub fn calc(&mut self, traj: &Trajectory) -> Result<f64, SolveError> {
        self.for_each_running(|t, s, d| {
            calc_running(s, d, t, &traj.xs[t], &traj.us[t]).map(|_| ())
        })?;
        let running: f64 = self.data.iter().map(|d| d.value).sum();
        Ok(running + self.calc_terminal(&traj.xs[self.horizon()])?)
    }

    /// Derivatives at every knot (after [`Problem::calc`] at the same trajectory).
    pub fn calc_diff(&mut self, traj: &Trajectory) -> Result<(), SolveError> {
        self.for_each_running(|t, s, d| calc_diff_running(s, d, t, &traj.xs[t], &traj.us[t]))?;
        self.calc_diff_terminal(&traj.xs[self.horizon()])
    }

    /// Runs `work` on every running knot, in parallel (rayon) when the problem is set so.
    fn for_each_running(
        &mut self,
        work: impl Fn(usize, &Stage<D>, &mut KnotData<D>) -> Result<(), SolveError> + Sync,
    ) -> Result<(), SolveError> {
        if self.parallel {
            self.stages
                .par_iter()
                .zip(self.data.par_iter_mut())
                .enumerate()
                .try_for_each(|(t, (s, d))| work(t, s, d))
        } else {
            let mut knots = self.stages.iter().zip(self.data.iter_mut()).enumerate();
            knots.try_for_each(|(t, (s, d))| work(t, s, d))
        }
    }

    /// Single-shooting rollout: `xs[0] = x0`, `xs[t+1] = f(xs[t], us[t])`. Returns the cost.
    pub fn rollout(&mut self, traj: &mut Trajectory) -> Result<f64, SolveError> {
        traj.xs[0].copy_from_slice(&self.x0);
        let mut cost = 0.0;
        for t in 0..self.horizon() {
            cost += calc_running(
                &self.stages[t],
                &mut self.data[t],
                t,
                &traj.xs[t],
                &traj.us[t],
            )?;
            traj.xs[t + 1].copy_from_slice(&self.data[t].x_next);
        }
        let t_end = self.horizon();
        Ok(cost + self.calc_terminal(&traj.xs[t_end])?)
    }
}

/// Knot `t`'s constraint place (`t == T`: the terminal stage's), borrowing only the stages, so
/// that the problem's other fields stay free.
fn constraint_place<'a, D: Dynamics>(
    stages: &'a mut [Stage<D>],
    terminal: &'a mut TerminalStage<D>,
    t: usize,
) -> Option<&'a mut Option<KnotConstraint>> {
    match t.cmp(&stages.len()) {
        std::cmp::Ordering::Less => Some(&mut stages[t].constraint),
        std::cmp::Ordering::Equal => Some(&mut terminal.constraint),
        std::cmp::Ordering::Greater => None,
    }
}

fn calc_running<D: Dynamics>(
    s: &Stage<D>,
    d: &mut KnotData<D>,
    t: usize,
    x: &[f64],
    u: &[f64],
) -> Result<f64, SolveError> {
    s.dynamics
        .calc(&mut d.dynamics, x, u, &mut d.x_next)
        .map_err(model_err(t))?;
    if !d.x_next.iter().all(|v| v.is_finite()) {
        return Err(SolveError::NonFinite {
            what: "dynamics",
            knot: t,
        });
    }
    d.value = s
        .cost
        .calc(&mut d.cost, &d.dynamics, x, u)
        .map_err(model_err(t))?;
    if !d.value.is_finite() {
        return Err(SolveError::NonFinite {
            what: "cost",
            knot: t,
        });
    }
    Ok(d.value)
}

fn calc_diff_running<D: Dynamics>(
    s: &Stage<D>,
    d: &mut KnotData<D>,
    t: usize,
    x: &[f64],
    u: &[f64],
) -> Result<(), SolveError> {
    let m = &mut d.model;
    s.dynamics
        .calc_diff(&mut d.dynamics, x, u, m.fx.as_mut(), m.fu.as_mut())
        .map_err(model_err(t))?;
    cost_derivatives(&s.cost, d, t, x, u)
}

/// The cost's derivatives at knot `t` into the knot's model (after the dynamics' derivatives,
/// which the residuals may read), checked finite.
fn cost_derivatives<D: Dynamics>(
    cost: &CostSum<D::Data>,
    d: &mut KnotData<D>,
    t: usize,
    x: &[f64],
    u: &[f64],
) -> Result<(), SolveError> {
    let m = &mut d.model;
    m.cost.clear();
    cost.calc_diff(&mut d.cost, &d.dynamics, x, u, &mut m.cost)
        .map_err(model_err(t))?;
    if !m.is_finite() {
        return Err(SolveError::NonFinite {
            what: "derivatives",
            knot: t,
        });
    }
    Ok(())
}
