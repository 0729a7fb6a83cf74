//! `tompc.Problem`: an optimal-control problem assembled from Python out of the built-in
//! Panda dynamics (any fixed-base model; optionally with the interaction model (8) and a
//! distance scene) and residuals — frame placement, joint velocity, control,
//! gravity-compensated control, force, distance, or one written in Python — each weighted,
//! with a quadratic or a barrier activation, at the running knots or the terminal one; plus
//! state and control bounds for ADMM.
//!
//! Built once, solved many times (the MPC pattern): the Rust problem and the shooting solver
//! (with their workspaces) are kept between solves; `set_x0`, `set_target`, `set_weight` and
//! `shift` edit them in place. The description is kept beside them: adding a term rebuilds
//! the problem from it (the workspaces change shape), and an edit the Rust side refuses leaves
//! both as they were. A solve starts cold (x0 everywhere, u = g(q0)) unless it is given
//! `init_xs`/`init_us` or `warm=True` (the last solution, shifted by `shift`), so two cold
//! solves give the same answer.

use crate::convert::{rows_out, se3_in, se3_out, vec_out, vector, vector_n};
use crate::errors::{input, input_msg};
use crate::model::{frame_index, PyModel};
use crate::obstacle::PyObstacle;
use crate::pyresidual::{PyErrorSlot, PyFunctions, PyResidual};
use crate::solve::{parse_integrator, solve_in_place, PySolveResult, PySolverConfig, SolveJob};
use pyo3::prelude::*;
use pyo3::types::PyString;
use std::sync::Arc;
use tompc_admm::{state_and_control_bounds, Bound as VarBound, KnotConstraint};
use tompc_core::{
    Activation, ControlResidual, CostHandle, CostSum, Problem, Residual, Stage, TerminalStage,
    Trajectory,
};
use tompc_ddp::Shooting;
use tompc_multibody as mb;
use tompc_robot::{
    DistanceResidual, ForceResidual, FramePlacementResidual, GravityCompensatedControlResidual,
    Integrator, InteractionModel, JointVelocityResidual, RobotData, RobotDynamics, Unilateral,
};

/// Which residual a cost term weighs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Kind {
    Placement,
    JointVelocity,
    Control,
    GravityCompensatedControl,
    Force,
    Distance,
    Python,
}

const KINDS: &str = "'placement', 'joint_velocity', 'control', 'gravity_compensated_control', \
                     'force', 'distance'";

impl Kind {
    /// The kinds `add_cost` takes (a Python residual comes through `add_python_residual`).
    const BUILT_IN: [Kind; 6] = [
        Kind::Placement,
        Kind::JointVelocity,
        Kind::Control,
        Kind::GravityCompensatedControl,
        Kind::Force,
        Kind::Distance,
    ];

    /// The `residual` name `add_cost` takes.
    fn name(self) -> &'static str {
        match self {
            Kind::Placement => "placement",
            Kind::JointVelocity => "joint_velocity",
            Kind::Control => "control",
            Kind::GravityCompensatedControl => "gravity_compensated_control",
            Kind::Force => "force",
            Kind::Distance => "distance",
            Kind::Python => "python",
        }
    }
}

/// A term's target at one knot: a placement's pose, a vector residual's reference, or
/// nothing (the residual's default: zero references; distances and Python terms have none).
#[derive(Clone, Debug)]
pub(crate) enum Target {
    None,
    Pose(mb::Se3),
    Vector(Vec<f64>),
}

/// One cost term as given, with its target at every knot it lives on.
#[derive(Clone)]
pub(crate) struct Term {
    name: String,
    kind: Kind,
    weight: f64,
    frame: Option<usize>,
    weights: Option<Vec<f64>>,
    barrier: Option<(Vec<f64>, Vec<f64>)>,
    terminal: bool,
    /// One per knot of the term: T for a running term (knots 0..T−1), 1 for a terminal one.
    targets: Vec<Target>,
    /// A Python term's row count and functions.
    python: Option<(usize, Arc<PyFunctions>)>,
}

impl Term {
    /// The target at knot `t` (a terminal term has one, at t = T).
    fn target_at(&self, t: usize) -> &Target {
        let i = if self.terminal { 0 } else { t };
        self.targets.get(i).unwrap_or(&Target::None)
    }
}

/// A term's typed handle in its knots' cost sums (the same index at every running knot:
/// they are built alike).
#[derive(Clone, Copy)]
pub(crate) enum Handle {
    Placement(CostHandle<FramePlacementResidual>),
    JointVelocity(CostHandle<JointVelocityResidual>),
    Control(CostHandle<ControlResidual>),
    GravityCompensatedControl(CostHandle<GravityCompensatedControlResidual>),
    Force(CostHandle<ForceResidual>),
    Distance(CostHandle<DistanceResidual>),
    Python(CostHandle<PyResidual>),
}

impl Handle {
    fn set_weight(self, cost: &mut CostSum<RobotData>, weight: f64) -> Result<(), ModelError> {
        match self {
            Handle::Placement(h) => cost.set_weight(h, weight),
            Handle::JointVelocity(h) => cost.set_weight(h, weight),
            Handle::Control(h) => cost.set_weight(h, weight),
            Handle::GravityCompensatedControl(h) => cost.set_weight(h, weight),
            Handle::Force(h) => cost.set_weight(h, weight),
            Handle::Distance(h) => cost.set_weight(h, weight),
            Handle::Python(h) => cost.set_weight(h, weight),
        }
    }

    /// Writes `target` into the residual (nothing for [`Target::None`]).
    fn set_target(self, cost: &mut CostSum<RobotData>, target: &Target) -> Result<(), ModelError> {
        match (self, target) {
            (_, Target::None) => Ok(()),
            (Handle::Placement(h), Target::Pose(p)) => cost.residual_mut(h)?.set_placement(*p),
            (Handle::JointVelocity(h), Target::Vector(v)) => {
                cost.residual_mut(h)?.set_vector_reference(v)
            }
            (Handle::Control(h), Target::Vector(v)) => {
                cost.residual_mut(h)?.set_vector_reference(v)
            }
            (Handle::GravityCompensatedControl(h), Target::Vector(v)) => {
                cost.residual_mut(h)?.set_vector_reference(v)
            }
            (Handle::Force(h), Target::Vector(v)) => cost.residual_mut(h)?.set_vector_reference(v),
            _ => Err(ModelError::Invalid {
                what: "target".into(),
                why: "this cost takes no target of that kind".into(),
            }),
        }
    }
}

/// Makes a `Send` value `Sync` for the pyclass: it is reached only through `&mut self`
/// (PyO3's borrow checking makes those exclusive), so the mutex is never locked.
struct Exclusive<T>(std::sync::Mutex<T>);

impl<T> Exclusive<T> {
    fn new(value: T) -> Self {
        Self(std::sync::Mutex::new(value))
    }

    fn get(&mut self) -> &mut T {
        self.0
            .get_mut()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
    }
}

/// A knot's cost and its terms' handles, as (index into `PyProblem::terms`, handle).
type KnotCost = (CostSum<RobotData>, Vec<(usize, Handle)>);

/// A trajectory for Python: (xs, us).
pub(crate) type Arrays<'py> = (
    Bound<'py, numpy::PyArray2<f64>>,
    Bound<'py, numpy::PyArray2<f64>>,
);

/// The Rust problem built from the description, kept between solves.
pub(crate) struct Built {
    problem: Problem<RobotDynamics>,
    /// One per term, in the order of `PyProblem::terms`.
    handles: Vec<Handle>,
}

/// A [`PyProblem`] as it stands, taken by a controller (`PyProblem::snapshot`).
pub(crate) struct Snapshot {
    pub problem: Problem<RobotDynamics>,
    pub handles: Vec<Handle>,
    pub terms: Vec<Term>,
    pub constraints: Vec<Option<KnotConstraint>>,
    /// u = g(q0): the cold start's control.
    pub cold_control: Vec<f64>,
    /// Where its Python terms keep what they raise.
    pub errors: Arc<PyErrorSlot>,
    /// Whether it has Python terms.
    pub python: bool,
    pub nv: usize,
    pub dt: f64,
}

/// An optimal-control problem on a multibody model: x = (q, v), u = τ, q̈ = ABA(q, v, τ).
#[pyclass(module = "tompc", name = "Problem")]
pub struct PyProblem {
    model: Arc<mb::Model>,
    horizon: usize,
    dt: f64,
    integrator: Integrator,
    x0: Vec<f64>,
    interaction: Option<InteractionModel>,
    obstacles: Vec<mb::Obstacle>,
    terms: Vec<Term>,
    state_bounds: Vec<VarBound>,
    control_bounds: Vec<VarBound>,
    /// The problem as built from the fields above (`None`: to be rebuilt before use).
    built: Exclusive<Option<Built>>,
    /// The shooting solver of the last shooting solve, reused by the next one of its kind.
    shooting: Option<Shooting>,
    /// The last solution (shifted by `shift`): where `solve(warm=True)` starts.
    last: Option<Trajectory>,
    /// The first exception of a Python term during the current solve.
    errors: Arc<PyErrorSlot>,
}

fn activation(t: &Term, dim: usize) -> PyResult<Activation> {
    let weights = t.weights.clone().unwrap_or_else(|| vec![1.0; dim]);
    Ok(match &t.barrier {
        None => Activation::Quadratic { weights },
        Some((lower, upper)) => Activation::QuadraticBarrier {
            lower: lower.clone(),
            upper: upper.clone(),
            weights,
        },
    })
}

use tompc_core::{DimensionError, ModelError};

/// A residual whose reference a term may set from a vector (`reference=` in Python).
trait VectorReference {
    fn set_vector_reference(&mut self, r: &[f64]) -> Result<(), ModelError>;
}

macro_rules! vector_reference {
    ($($t:ty),*) => {$(
        impl VectorReference for $t {
            fn set_vector_reference(&mut self, r: &[f64]) -> Result<(), ModelError> {
                self.set_reference(r)
            }
        }
    )*};
}
vector_reference!(
    JointVelocityResidual,
    ControlResidual,
    GravityCompensatedControlResidual
);

impl VectorReference for ForceResidual {
    fn set_vector_reference(&mut self, r: &[f64]) -> Result<(), ModelError> {
        match r {
            [x, y, z] => self.set_target([*x, *y, *z]),
            _ => Err(ModelError::Dimension(DimensionError::new(
                "force reference",
                3,
                r.len(),
            ))),
        }
    }
}

/// Residuals without a vector reference (a placement takes `target=`).
macro_rules! no_vector_reference {
    ($($t:ty),*) => {$(
        impl VectorReference for $t {
            fn set_vector_reference(&mut self, _r: &[f64]) -> Result<(), ModelError> {
                Err(ModelError::Invalid {
                    what: "reference".into(),
                    why: "this cost has no vector reference".into(),
                })
            }
        }
    )*};
}
no_vector_reference!(FramePlacementResidual, DistanceResidual, PyResidual);

/// `cost 'name': the error chain` as an `InputError`.
fn term_error(name: &str, e: &(dyn std::error::Error + 'static)) -> PyErr {
    input_msg(format!("cost '{name}': {}", crate::errors::chain(e)))
}

/// Adds `residual` to `cost` as `t` says at knot `knot` (its reference there, activation and
/// weight) and returns its handle.
fn add<R: Residual<RobotData> + VectorReference + 'static>(
    cost: &mut CostSum<RobotData>,
    t: &Term,
    knot: usize,
    mut residual: R,
) -> PyResult<CostHandle<R>> {
    if let Target::Vector(r) = t.target_at(knot) {
        residual
            .set_vector_reference(r)
            .map_err(|e| term_error(&t.name, &e))?;
    }
    let a = activation(t, residual.dim())?;
    cost.add(t.name.clone(), residual, a, t.weight)
        .map_err(|e| term_error(&t.name, &e))
}

impl PyProblem {
    fn dynamics(&self) -> PyResult<RobotDynamics> {
        let mut d =
            RobotDynamics::new(self.model.clone(), self.dt, self.integrator).map_err(input)?;
        if let Some(i) = &self.interaction {
            d = d.with_interaction(i.clone()).map_err(input)?;
        }
        if self
            .terms
            .iter()
            .any(|t| t.kind == Kind::GravityCompensatedControl)
        {
            d = d.with_gravity_terms(true);
        }
        if !self.obstacles.is_empty() {
            let mut set = mb::CollisionSet::new(&self.model);
            for o in &self.obstacles {
                set.add_obstacle(o.clone()).map_err(input)?;
            }
            d = d.with_distances(set);
        }
        for t in &self.terms {
            if let Some(f) = t.frame {
                d.track_frame(f).map_err(input)?;
            }
        }
        Ok(d)
    }

    /// Knot `knot`'s cost (`terminal`: the terminal one) and the handles of its terms, as
    /// (index into `terms`, handle).
    fn cost_sum(&self, d: &RobotDynamics, terminal: bool, knot: usize) -> PyResult<KnotCost> {
        let nv = self.model.nv();
        let mut cost = CostSum::new(2 * nv, if terminal { 0 } else { nv });
        let pairs = self.obstacles.len() * self.model.geometries().len();
        let mut handles = Vec::new();
        for (i, t) in self.terms.iter().enumerate() {
            if t.terminal != terminal {
                continue;
            }
            let c = &mut cost;
            let handle = match t.kind {
                Kind::Placement => {
                    let (Some(f), Target::Pose(x)) = (t.frame, t.target_at(knot)) else {
                        return Err(input_msg(format!(
                            "cost '{}': a placement cost needs frame= and target=",
                            t.name
                        )));
                    };
                    let r = FramePlacementResidual::new(d, f, *x)
                        .map_err(|e| term_error(&t.name, &e))?;
                    Handle::Placement(add(c, t, knot, r)?)
                }
                Kind::JointVelocity => {
                    Handle::JointVelocity(add(c, t, knot, JointVelocityResidual::new(nv))?)
                }
                Kind::Control => {
                    Handle::Control(add(c, t, knot, ControlResidual::new(vec![0.0; nv]))?)
                }
                Kind::GravityCompensatedControl => Handle::GravityCompensatedControl(add(
                    c,
                    t,
                    knot,
                    GravityCompensatedControlResidual::new(d).map_err(input)?,
                )?),
                Kind::Force => {
                    Handle::Force(add(c, t, knot, ForceResidual::new(d).map_err(input)?)?)
                }
                Kind::Distance => Handle::Distance(add(
                    c,
                    t,
                    knot,
                    DistanceResidual::new(d, pairs).map_err(input)?,
                )?),
                Kind::Python => {
                    let Some((dim, f)) = &t.python else {
                        return Err(input_msg(format!("cost '{}': no Python function", t.name)));
                    };
                    let r = PyResidual::new(&t.name, *dim, f.clone(), self.errors.clone());
                    Handle::Python(add(c, t, knot, r)?)
                }
            };
            handles.push((i, handle));
        }
        Ok((cost, handles))
    }

    /// The Rust problem of the description and its terms' handles.
    fn build(&self) -> PyResult<Built> {
        let d = self.dynamics()?;
        let mut handles: Vec<Option<Handle>> = vec![None; self.terms.len()];
        let mut running = Vec::with_capacity(self.horizon);
        for k in 0..self.horizon {
            let (cost, hs) = self.cost_sum(&d, false, k)?;
            if k == 0 {
                for (i, h) in hs {
                    handles[i] = Some(h);
                }
            }
            running.push(cost);
        }
        let (terminal, hs) = self.cost_sum(&d, true, self.horizon)?;
        for (i, h) in hs {
            handles[i] = Some(h);
        }
        let d = Arc::new(d);
        let stages = running
            .into_iter()
            .map(|c| Stage::new(d.clone(), c))
            .collect();
        let problem = Problem::new(self.x0.clone(), stages, TerminalStage::new(d, terminal))
            .map_err(input)?;
        let handles = handles
            .into_iter()
            .collect::<Option<Vec<_>>>()
            .ok_or_else(|| input_msg("a cost term without a knot"))?;
        Ok(Built { problem, handles })
    }

    /// The built problem, built now if the description changed.
    fn ensure_built(&mut self) -> PyResult<&mut Built> {
        if self.built.get().is_none() {
            let b = self.build()?;
            *self.built.get() = Some(b);
        }
        self.built
            .get()
            .as_mut()
            .ok_or_else(|| input_msg("the problem could not be built"))
    }

    /// Rebuilds after a change of the description; `undo` restores it if the build fails.
    fn rebuild_or(&mut self, undo: impl FnOnce(&mut Self)) -> PyResult<()> {
        match self.build() {
            Ok(b) => {
                *self.built.get() = Some(b);
                Ok(())
            }
            Err(e) => {
                undo(self);
                Err(e)
            }
        }
    }

    /// The hard constraints of the bounds (one entry per knot, all `None` without bounds).
    fn constraints(&self) -> PyResult<Vec<Option<KnotConstraint>>> {
        let nv = self.model.nv();
        if self.state_bounds.is_empty() && self.control_bounds.is_empty() {
            return Ok((0..=self.horizon).map(|_| None).collect());
        }
        state_and_control_bounds(
            2 * nv,
            nv,
            self.horizon,
            &self.state_bounds,
            &self.control_bounds,
        )
        .map_err(input)
    }

    /// The cold start: x0 at every knot, u = g(q0) at every running knot.
    fn cold_start(&self) -> PyResult<Trajectory> {
        let nv = self.model.nv();
        let mut data = self.model.create_data();
        let g = mb::generalized_gravity(&self.model, &mut data, &self.x0[..nv]).map_err(input)?;
        Ok(Trajectory::constant(&self.x0, g.as_slice(), self.horizon))
    }

    /// Where a solve starts (see `solve`).
    fn initial(
        &self,
        init_xs: Option<&Bound<'_, PyAny>>,
        init_us: Option<&Bound<'_, PyAny>>,
        warm: bool,
    ) -> PyResult<Trajectory> {
        let (t, nx, nu) = (self.horizon, 2 * self.model.nv(), self.model.nv());
        if init_xs.is_none() && init_us.is_none() {
            if let (true, Some(last)) = (warm, &self.last) {
                return Ok(last.clone());
            }
            return self.cold_start();
        }
        let mut y = self.cold_start()?;
        if let Some(xs) = init_xs {
            let m = crate::convert::matrix(xs, "init_xs", t + 1, nx)?;
            y.xs = m.chunks(nx).map(<[f64]>::to_vec).collect();
        }
        if let Some(us) = init_us {
            let m = crate::convert::matrix(us, "init_us", t, nu)?;
            y.us = m.chunks(nu).map(<[f64]>::to_vec).collect();
        }
        Ok(y)
    }

    /// The edited copies `edited` of terms (index, term) go into the built problem in place;
    /// only if it accepts every one do they replace the description's terms.
    fn commit_terms(&mut self, edited: Vec<(usize, Term)>) -> PyResult<()> {
        let horizon = self.horizon;
        let built = self.ensure_built()?;
        if let Err(e) = push_terms(&mut built.problem, &built.handles, &edited, horizon) {
            // some knots may have taken it: rebuild from the unchanged description
            *self.built.get() = None;
            return Err(e);
        }
        for (i, t) in edited {
            self.terms[i] = t;
        }
        Ok(())
    }

    /// Runs `f` on the built problem, then raises what a Python term raised meanwhile
    /// (before the Rust side's error, which only says that it failed).
    fn with_python_errors<T>(&mut self, f: impl FnOnce(&mut Self) -> PyResult<T>) -> PyResult<T> {
        self.errors.take();
        let out = f(self);
        match self.errors.take() {
            Some(e) => Err(e),
            None => out,
        }
    }

    /// A copy of the problem as it stands, for a controller that owns its own: the Rust
    /// problem built anew, the terms and their handles, and what a solver needs besides.
    pub(crate) fn snapshot(&self) -> PyResult<Snapshot> {
        let Built { problem, handles } = self.build()?;
        Ok(Snapshot {
            problem,
            handles,
            terms: self.terms.clone(),
            constraints: self.constraints()?,
            cold_control: self.cold_start()?.us.swap_remove(0),
            errors: self.errors.clone(),
            python: self.has_python_terms(),
            nv: self.model.nv(),
            dt: self.dt,
        })
    }

    fn has_python_terms(&self) -> bool {
        self.terms.iter().any(|t| t.kind == Kind::Python)
    }

    /// Appends `term` and rebuilds; the term is dropped again if the build fails.
    fn push(&mut self, term: Term) -> PyResult<usize> {
        self.terms.push(term);
        self.rebuild_or(|p| {
            p.terms.pop();
        })?;
        Ok(self.terms.len() - 1)
    }

    fn check_weight(name: &str, weight: f64) -> PyResult<()> {
        if weight.is_finite() && weight >= 0.0 {
            Ok(())
        } else {
            Err(input_msg(format!(
                "cost '{name}': weight must be finite and >= 0, got {weight}"
            )))
        }
    }

    /// How many knots a term lives on: T running, 1 terminal.
    fn knots_of(&self, terminal: bool) -> usize {
        if terminal {
            1
        } else {
            self.horizon
        }
    }
}

/// The terms `term` names: an index (the handle `add_cost` returned) or every term of that
/// name (a running and a terminal term may share it).
pub(crate) fn select(terms: &[Term], term: &Bound<'_, PyAny>) -> PyResult<Vec<usize>> {
    if let Ok(name) = term.cast::<PyString>() {
        let name = name.to_str()?;
        let found: Vec<usize> = (0..terms.len())
            .filter(|&i| terms[i].name == name)
            .collect();
        if found.is_empty() {
            let names: Vec<String> = terms.iter().map(|t| format!("'{}'", t.name)).collect();
            return Err(input_msg(format!(
                "no cost term named '{name}' (the terms: {})",
                names.join(", ")
            )));
        }
        return Ok(found);
    }
    let i: usize = term.extract().map_err(|_| {
        input_msg("term must be a cost term's name (str) or the handle (int) add_cost returned")
    })?;
    if i >= terms.len() {
        return Err(input_msg(format!(
            "no cost term with handle {i} ({} terms)",
            terms.len()
        )));
    }
    Ok(vec![i])
}

/// `value` read as term `t`'s kind of target (`nv` joints).
fn parse_target(t: &Term, nv: usize, value: &Bound<'_, PyAny>) -> PyResult<Target> {
    let n = match t.kind {
        Kind::Placement => return Ok(Target::Pose(se3_in(value, "target")?)),
        Kind::JointVelocity | Kind::Control | Kind::GravityCompensatedControl => nv,
        Kind::Force => 3,
        Kind::Distance | Kind::Python => {
            return Err(input_msg(format!(
                "cost '{}' ({}) has no target (a Python term keeps its own in its function)",
                t.name,
                t.kind.name()
            )))
        }
    };
    Ok(Target::Vector(
        vector_n(value, "target", n)?.slice().to_vec(),
    ))
}

/// Edited copies of the terms `term` selects with `value` as their target at every knot of
/// them, or at `knot` only (0..T−1 running terms, T terminal ones).
pub(crate) fn target_edits(
    terms: &[Term],
    term: &Bound<'_, PyAny>,
    value: &Bound<'_, PyAny>,
    knot: Option<usize>,
    nv: usize,
    horizon: usize,
) -> PyResult<Vec<(usize, Term)>> {
    let which = select(terms, term)?;
    if let Some(k) = knot.filter(|&k| k > horizon) {
        return Err(input_msg(format!(
            "knot {k} out of range (0..{} running, {horizon} terminal)",
            horizon - 1
        )));
    }
    let mut edited = Vec::new();
    for i in which {
        let mut t = terms[i].clone();
        match knot {
            None => {
                let value = parse_target(&t, nv, value)?;
                t.targets.iter_mut().for_each(|x| *x = value.clone());
            }
            Some(k) if t.terminal == (k == horizon) => {
                let value = parse_target(&t, nv, value)?;
                t.targets[if t.terminal { 0 } else { k }] = value;
            }
            Some(_) => continue,
        }
        edited.push((i, t));
    }
    if edited.is_empty() {
        return Err(input_msg(format!(
            "no such term at knot {} (running terms live at 0..{}, terminal ones at {horizon})",
            knot.unwrap_or(0),
            horizon - 1
        )));
    }
    Ok(edited)
}

/// Edited copies of the terms `term` selects with weight `weight` (finite, ≥ 0).
pub(crate) fn weight_edits(
    terms: &[Term],
    term: &Bound<'_, PyAny>,
    weight: f64,
) -> PyResult<Vec<(usize, Term)>> {
    let mut edited = Vec::new();
    for i in select(terms, term)? {
        PyProblem::check_weight(&terms[i].name, weight)?;
        let mut t = terms[i].clone();
        t.weight = weight;
        edited.push((i, t));
    }
    Ok(edited)
}

/// Writes the terms `edited` (index, term: targets and weight) into `problem` at every knot
/// of each; `handles` are the terms' handles in its cost sums.
pub(crate) fn push_terms(
    problem: &mut Problem<RobotDynamics>,
    handles: &[Handle],
    edited: &[(usize, Term)],
    horizon: usize,
) -> PyResult<()> {
    for (i, term) in edited {
        let h = handles[*i];
        let pushed = if term.terminal {
            let cost = &mut problem.terminal_mut().cost;
            h.set_weight(cost, term.weight)
                .and_then(|()| h.set_target(cost, term.target_at(horizon)))
        } else {
            (0..horizon).try_for_each(|k| {
                let stage = problem.stage_mut(k).map_err(|e| ModelError::Invalid {
                    what: "knot".into(),
                    why: e.to_string(),
                })?;
                h.set_weight(&mut stage.cost, term.weight)?;
                h.set_target(&mut stage.cost, term.target_at(k))
            })
        };
        pushed.map_err(|e| term_error(&term.name, &e))?;
    }
    Ok(())
}

fn three(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<[f64; 3]> {
    let v = vector_n(obj, name, 3)?;
    let s = v.slice();
    Ok([s[0], s[1], s[2]])
}

/// Reads the `interaction` dict: frame, anchor, stiffness, damping, and optionally
/// unilateral_normal with smoothing.
fn interaction(model: &mb::Model, spec: &Bound<'_, PyAny>) -> PyResult<InteractionModel> {
    let get = |key: &str| -> PyResult<Option<Bound<'_, PyAny>>> {
        match spec.get_item(key) {
            Ok(v) if !v.is_none() => Ok(Some(v)),
            _ => Ok(None),
        }
    };
    let need = |key: &str| -> PyResult<Bound<'_, PyAny>> {
        get(key)?.ok_or_else(|| input_msg(format!("interaction needs '{key}'")))
    };
    let unilateral = match get("unilateral_normal")? {
        Some(n) => Some(Unilateral {
            normal: three(&n, "interaction unilateral_normal")?,
            smoothing: match get("smoothing")? {
                Some(s) => s
                    .extract::<f64>()
                    .map_err(|_| input_msg("interaction smoothing must be a number"))?,
                None => 1.0,
            },
        }),
        None => None,
    };
    let m = InteractionModel {
        frame: frame_index(model, &need("frame")?)?,
        anchor: three(&need("anchor")?, "interaction anchor")?,
        stiffness: three(&need("stiffness")?, "interaction stiffness")?,
        damping: three(&need("damping")?, "interaction damping")?,
        unilateral,
    };
    m.validate(model).map_err(input)?;
    Ok(m)
}

fn bounds(list: Option<Vec<(usize, f64, f64)>>, n: usize, what: &str) -> PyResult<Vec<VarBound>> {
    let mut out = Vec::new();
    for (i, lo, hi) in list.unwrap_or_default() {
        if i >= n {
            return Err(input_msg(format!(
                "{what} bound index {i} out of range ({n} entries)"
            )));
        }
        if lo.is_nan() || hi.is_nan() || lo > hi {
            return Err(input_msg(format!(
                "{what} bound {i}: need lower <= upper, got ({lo}, {hi})"
            )));
        }
        out.push(VarBound::new(i, lo, hi));
    }
    Ok(out)
}

/// Moves a trajectory one knot ahead in place, the last state and control repeated.
fn shift_trajectory(y: &mut Trajectory) {
    fn shift(rows: &mut [Vec<f64>]) {
        let n = rows.len();
        if n < 2 {
            return;
        }
        rows.rotate_left(1);
        let (head, last) = rows.split_at_mut(n - 1);
        last[0].copy_from_slice(&head[n - 2]);
    }
    shift(&mut y.xs);
    shift(&mut y.us);
}

#[pymethods]
impl PyProblem {
    /// A problem of `horizon` knots of `dt` from (q0, v0) (default: the Panda's home pose at
    /// rest) on `model` (default: the built-in Panda). `interaction` (dict: frame, anchor,
    /// stiffness, damping [, unilateral_normal, smoothing]) adds the contact force model (8);
    /// `obstacles` make the dynamics evaluate distances (for 'distance' costs).
    #[new]
    #[pyo3(signature = (
        model = None, horizon = 30, dt = 0.05, integrator = "semi_implicit_euler", q0 = None,
        v0 = None, interaction = None, obstacles = None
    ))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        model: Option<PyRef<'_, PyModel>>,
        horizon: usize,
        dt: f64,
        integrator: &str,
        q0: Option<&Bound<'_, PyAny>>,
        v0: Option<&Bound<'_, PyAny>>,
        interaction: Option<&Bound<'_, PyAny>>,
        obstacles: Option<Vec<PyRef<'_, PyObstacle>>>,
    ) -> PyResult<Self> {
        let model = match model {
            Some(m) => m.model.clone(),
            None => Arc::new(
                tompc_problems::panda::panda_model_from_str(tompc_problems::panda::PANDA_URDF)
                    .map_err(input)?,
            ),
        };
        let nv = model.nv();
        crate::solve::check_horizon(horizon)?;
        if !(dt.is_finite() && dt > 0.0) {
            return Err(input_msg(format!(
                "dt must be positive and finite, got {dt}"
            )));
        }
        let mut x0 = match q0 {
            Some(q) => vector_n(q, "q0", nv)?.slice().to_vec(),
            None if nv == 7 => tompc_problems::panda::PANDA_Q0.to_vec(),
            None => return Err(input_msg(format!("the model has {nv} joints: give q0"))),
        };
        match v0 {
            Some(v) => x0.extend_from_slice(vector_n(v, "v0", nv)?.slice()),
            None => x0.extend(std::iter::repeat_n(0.0, nv)),
        }
        let interaction = interaction
            .map(|i| self::interaction(&model, i))
            .transpose()?;
        let mut p = Self {
            horizon,
            dt,
            integrator: parse_integrator(integrator)?,
            x0,
            interaction,
            obstacles: obstacles
                .unwrap_or_default()
                .iter()
                .map(|o| o.obstacle.clone())
                .collect(),
            terms: Vec::new(),
            state_bounds: Vec::new(),
            control_bounds: Vec::new(),
            model,
            built: Exclusive::new(None),
            shooting: None,
            last: None,
            errors: Arc::new(PyErrorSlot::default()),
        };
        *p.built.get() = Some(p.build()?);
        Ok(p)
    }

    /// Adds the cost term `weight · activation(residual)` named `name`, at every running knot
    /// or (`terminal=True`) at the terminal knot, and returns its handle (an int for
    /// `set_target`/`set_weight`; the name works too and reaches every term of that name).
    /// `residual`: 'placement' (needs `frame` and `target`, a 4×4 transform),
    /// 'joint_velocity', 'control', 'gravity_compensated_control' (u − g(q)), 'force'
    /// (F_ref − F, needs `interaction`), 'distance' (one row per geometry × obstacle pair,
    /// needs `obstacles`). `reference` sets the residual's reference (v_ref, u_ref, F_ref);
    /// `weights` the per-row weights; `barrier=(lower, upper)` makes the activation a
    /// quadratic barrier (zero inside the bounds).
    #[pyo3(signature = (
        name, residual, weight = 1.0, terminal = false, frame = None, target = None,
        reference = None, weights = None, barrier = None
    ))]
    #[allow(clippy::too_many_arguments)]
    fn add_cost(
        &mut self,
        name: &str,
        residual: &str,
        weight: f64,
        terminal: bool,
        frame: Option<&Bound<'_, PyAny>>,
        target: Option<&Bound<'_, PyAny>>,
        reference: Option<&Bound<'_, PyAny>>,
        weights: Option<&Bound<'_, PyAny>>,
        barrier: Option<(Bound<'_, PyAny>, Bound<'_, PyAny>)>,
    ) -> PyResult<usize> {
        let Some(kind) = Kind::BUILT_IN.into_iter().find(|k| k.name() == residual) else {
            return Err(input_msg(format!(
                "residual must be one of {KINDS}, got '{residual}' (a residual of your own: \
                 add_python_residual)"
            )));
        };
        if terminal && matches!(kind, Kind::Control | Kind::GravityCompensatedControl) {
            return Err(input_msg(format!(
                "cost '{name}': '{residual}' weighs the control, which the terminal knot has not"
            )));
        }
        Self::check_weight(name, weight)?;
        let floats = |o: Option<&Bound<'_, PyAny>>, what: &str| -> PyResult<Option<Vec<f64>>> {
            o.map(|o| vector(o, what).map(|v| v.slice().to_vec()))
                .transpose()
        };
        let barrier = match barrier {
            Some((lo, hi)) => Some((
                vector(&lo, "barrier lower")?.slice().to_vec(),
                vector(&hi, "barrier upper")?.slice().to_vec(),
            )),
            None => None,
        };
        let target = match (kind, target, floats(reference, "reference")?) {
            (Kind::Placement, Some(t), None) => Target::Pose(se3_in(t, "target")?),
            (Kind::Placement, _, Some(_)) => {
                return Err(input_msg(format!(
                    "cost '{name}': a placement takes target= (a 4×4 transform), not reference="
                )))
            }
            (_, _, Some(r)) => Target::Vector(r),
            _ => Target::None,
        };
        let term = Term {
            name: name.to_string(),
            kind,
            weight,
            frame: frame.map(|f| frame_index(&self.model, f)).transpose()?,
            weights: floats(weights, "weights")?,
            barrier,
            terminal,
            targets: vec![target; self.knots_of(terminal)],
            python: None,
        };
        self.push(term)
    }

    /// Adds a cost term whose residual is a Python function, ½ · weight · Σ w_i r_i² with
    /// Gauss-Newton Hessians, and returns its handle. `residual(x, u)` returns r, shape
    /// (dim,), for x = (q, v) (nx,) and u (nu,) (length 0 at the terminal knot);
    /// `jacobian(x, u)`, if given, returns ∂r/∂(x, u), shape (dim, nx + len(u)); without it,
    /// central differences take 2 (nx + nu) calls of `residual` per knot and derivative
    /// evaluation. The functions are called once now (at x0) to check their shapes. An
    /// exception they raise in a solve ends the solve and is raised by `solve`; a wrong
    /// shape is a ValueError naming the term. Prototyping speed: a Python call per knot and
    /// evaluation (see BENCHMARKS-python.md), with the GIL held throughout the solve.
    #[pyo3(signature = (name, residual, dim, jacobian = None, weight = 1.0, terminal = false, weights = None))]
    #[allow(clippy::too_many_arguments)]
    fn add_python_residual(
        &mut self,
        py: Python<'_>,
        name: &str,
        residual: Bound<'_, PyAny>,
        dim: usize,
        jacobian: Option<Bound<'_, PyAny>>,
        weight: f64,
        terminal: bool,
        weights: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<usize> {
        if !residual.is_callable() {
            return Err(input_msg(format!(
                "cost '{name}': residual must be callable"
            )));
        }
        if jacobian.as_ref().is_some_and(|j| !j.is_callable()) {
            return Err(input_msg(format!(
                "cost '{name}': jacobian must be callable or None"
            )));
        }
        if dim == 0 {
            return Err(input_msg(format!("cost '{name}': dim must be at least 1")));
        }
        Self::check_weight(name, weight)?;
        let functions = Arc::new(PyFunctions {
            residual: residual.unbind(),
            jacobian: jacobian.map(Bound::unbind),
        });
        let probe = PyResidual::new(
            name,
            dim,
            functions.clone(),
            Arc::new(PyErrorSlot::default()),
        );
        let u0 = self.cold_start()?.us.swap_remove(0);
        probe.probe(py, &self.x0, if terminal { &[] } else { &u0 })?;
        let term = Term {
            name: name.to_string(),
            kind: Kind::Python,
            weight,
            frame: None,
            weights: weights
                .map(|w| vector(w, "weights").map(|v| v.slice().to_vec()))
                .transpose()?,
            barrier: None,
            terminal,
            targets: vec![Target::None; self.knots_of(terminal)],
            python: Some((dim, functions)),
        };
        self.push(term)
    }

    /// Bounds for `solve(method='admm')`: `state` = [(index into x = (q, v), lower, upper)]
    /// at knots 1..T, `control` = [(index into u, lower, upper)] at knots 0..T−1.
    #[pyo3(signature = (state = None, control = None))]
    fn add_bounds(
        &mut self,
        state: Option<Vec<(usize, f64, f64)>>,
        control: Option<Vec<(usize, f64, f64)>>,
    ) -> PyResult<()> {
        let nv = self.model.nv();
        let s = bounds(state, 2 * nv, "state")?;
        let c = bounds(control, nv, "control")?;
        let (old_s, old_c) = (self.state_bounds.len(), self.control_bounds.len());
        self.state_bounds.extend(s);
        self.control_bounds.extend(c);
        if let Err(e) = self.constraints() {
            self.state_bounds.truncate(old_s);
            self.control_bounds.truncate(old_c);
            return Err(e);
        }
        Ok(())
    }

    /// Sets the initial state x0 = (q, v), shape (nx,), for the next solves (the MPC's
    /// measured state). A cold start then starts from it; a warm one keeps its trajectory
    /// (FDDP closes the gap at knot 0).
    fn set_x0(&mut self, x0: &Bound<'_, PyAny>) -> PyResult<()> {
        let x = vector_n(x0, "x0", 2 * self.model.nv())?.slice().to_vec();
        self.ensure_built()?.problem.set_x0(&x).map_err(input)?;
        self.x0 = x;
        Ok(())
    }

    /// The initial state x0 = (q, v).
    #[getter]
    fn x0<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray1<f64>> {
        vec_out(py, &self.x0)
    }

    /// Sets the target of cost term `term` (its name: every term of that name; or the handle
    /// `add_cost` returned): a 4×4 transform for a placement, the reference (v_ref, u_ref,
    /// F_ref) for a vector residual. At every knot of the term, or at `knot` only (0..T−1 for
    /// running terms, T for terminal ones): a time-varying reference, which `shift` moves
    /// along. In place: the next solve reuses the problem and its workspaces.
    #[pyo3(signature = (term, target, knot = None))]
    fn set_target(
        &mut self,
        term: &Bound<'_, PyAny>,
        target: &Bound<'_, PyAny>,
        knot: Option<usize>,
    ) -> PyResult<()> {
        let nv = self.model.nv();
        let edited = target_edits(&self.terms, term, target, knot, nv, self.horizon)?;
        self.commit_terms(edited)
    }

    /// The target of cost term `term` at `knot` (default: its first knot): a 4×4 transform,
    /// a reference vector, or None (the residual's zero reference, or a term without one).
    #[pyo3(signature = (term, knot = None))]
    fn target<'py>(
        &self,
        py: Python<'py>,
        term: &Bound<'py, PyAny>,
        knot: Option<usize>,
    ) -> PyResult<Option<Bound<'py, PyAny>>> {
        let horizon = self.horizon;
        let found = select(&self.terms, term)?.into_iter().find_map(|i| {
            let t = &self.terms[i];
            match knot {
                None => Some(t.target_at(if t.terminal { horizon } else { 0 })),
                Some(k) if k < horizon && !t.terminal => Some(t.target_at(k)),
                Some(k) if k == horizon && t.terminal => Some(t.target_at(k)),
                Some(_) => None,
            }
        });
        let Some(target) = found else {
            return Err(input_msg(format!(
                "no such term at knot {}",
                knot.unwrap_or(0)
            )));
        };
        Ok(match target {
            Target::None => None,
            Target::Pose(p) => Some(se3_out(py, p).into_any()),
            Target::Vector(v) => Some(vec_out(py, v).into_any()),
        })
    }

    /// Sets the weight of cost term `term` (its name: every term of that name; or its
    /// handle), finite and ≥ 0 (0 switches it off), in place.
    fn set_weight(&mut self, term: &Bound<'_, PyAny>, weight: f64) -> PyResult<()> {
        let edited = weight_edits(&self.terms, term, weight)?;
        self.commit_terms(edited)
    }

    /// Moves one knot ahead, as an MPC does between calls: the stored solution (where
    /// `solve(warm=True)` starts; its last state and control repeated) and every running
    /// term's per-knot targets (knot k takes knot k+1's, the last one kept; set the new last
    /// one with `set_target(..., knot=T-1)`). x0 is not touched: `set_x0` the measured state.
    fn shift(&mut self) -> PyResult<()> {
        let mut edited = Vec::new();
        for (i, t) in self.terms.iter().enumerate() {
            if !t.terminal && t.targets.len() > 1 {
                let mut t = t.clone();
                t.targets.rotate_left(1);
                let n = t.targets.len();
                t.targets[n - 1] = t.targets[n - 2].clone();
                edited.push((i, t));
            }
        }
        self.commit_terms(edited)?;
        if let Some(y) = &mut self.last {
            shift_trajectory(y);
        }
        Ok(())
    }

    /// The trajectory `solve(warm=True)` starts from (the last solution, shifted by
    /// `shift`): (xs, us), or None before the first solve.
    #[getter]
    fn warm_start<'py>(&self, py: Python<'py>) -> Option<Arrays<'py>> {
        let (nx, nu) = (2 * self.model.nv(), self.model.nv());
        self.last
            .as_ref()
            .map(|y| (rows_out(py, &y.xs, nx), rows_out(py, &y.us, nu)))
    }

    /// The cost terms: a list of (name, residual, weight, terminal); a term's position in
    /// it is its handle.
    #[getter]
    fn costs(&self) -> Vec<(String, String, f64, bool)> {
        self.terms
            .iter()
            .map(|t| (t.name.clone(), t.kind.name().into(), t.weight, t.terminal))
            .collect()
    }

    /// Number of running knots T.
    #[getter]
    fn horizon(&self) -> usize {
        self.horizon
    }

    /// Knot length (s).
    #[getter]
    fn dt(&self) -> f64 {
        self.dt
    }

    /// State dimension (q, v).
    #[getter]
    fn nx(&self) -> usize {
        2 * self.model.nv()
    }

    /// Control dimension (τ).
    #[getter]
    fn nu(&self) -> usize {
        self.model.nv()
    }

    /// Solves the problem, kept between solves with the shooting solver's workspaces, as
    /// `ReachProblem.solve` does (`method`, `config`, `max_iterations`, `callback`: called
    /// at every iteration with a dict of its figures; returning False stops the solve,
    /// status 'stopped', with that iteration's iterate).
    ///
    /// Where it starts (Crocoddyl's rule, plus `warm`): from `init_xs` ((T+1) × nx) and
    /// `init_us` (T × nu) when given (either alone: the cold start for the other); else
    /// with `warm=True` from the last solution (shifted by `shift`), if there is one; else
    /// cold: x0 at every knot, u = g(q0). `deadline` (s): the solve's wall-clock budget,
    /// checked after every iteration (status 'deadline').
    #[pyo3(signature = (
        method = "fddp", config = None, max_iterations = None, callback = None, init_xs = None,
        init_us = None, warm = false, deadline = None
    ))]
    #[allow(clippy::too_many_arguments)]
    fn solve(
        &mut self,
        py: Python<'_>,
        method: &str,
        config: Option<PyRef<'_, PySolverConfig>>,
        max_iterations: Option<usize>,
        callback: Option<Py<PyAny>>,
        init_xs: Option<&Bound<'_, PyAny>>,
        init_us: Option<&Bound<'_, PyAny>>,
        warm: bool,
        deadline: Option<f64>,
    ) -> PyResult<PySolveResult> {
        let mut config = config.map(|c| c.config.clone()).unwrap_or_default();
        if let Some(d) = deadline {
            if !(d.is_finite() && (0.0..=1e6).contains(&d)) {
                return Err(input_msg(format!(
                    "deadline must be in [0, 1e6] seconds, got {d}"
                )));
            }
            config.shooting_settings.deadline_ms = Some(d * 1e3);
            config.admm.deadline_ms = Some(d * 1e3);
        }
        let python = self.has_python_terms();
        if python {
            // the Python terms call back under the GIL, which the rayon workers have not
            config.shooting_settings.parallel = false;
        }
        let mut y = self.initial(init_xs, init_us, warm)?;
        let constraints = if method == "admm" {
            self.constraints()?
        } else {
            (0..=self.horizon).map(|_| None).collect()
        };
        let job = SolveJob {
            method,
            config,
            max_iterations,
            callback,
            release_gil: !python,
        };
        let result = self.with_python_errors(|p| {
            let mut shooting = p.shooting.take();
            let out = p.ensure_built().and_then(|b| {
                solve_in_place(py, &mut b.problem, &mut y, constraints, job, &mut shooting)
            });
            p.shooting = shooting;
            out
        })?;
        self.last = Some(y);
        Ok(result)
    }

    /// The cost of a trajectory `xs` ((T+1) × nx), `us` (T × nu).
    fn cost(&mut self, xs: &Bound<'_, PyAny>, us: &Bound<'_, PyAny>) -> PyResult<f64> {
        let (t, nx, nu) = (self.horizon, 2 * self.model.nv(), self.model.nv());
        let xs = crate::convert::matrix(xs, "xs", t + 1, nx)?;
        let us = crate::convert::matrix(us, "us", t, nu)?;
        let y = Trajectory {
            xs: xs.chunks(nx).map(<[f64]>::to_vec).collect(),
            us: us.chunks(nu).map(<[f64]>::to_vec).collect(),
        };
        self.with_python_errors(|p| {
            p.ensure_built()?
                .problem
                .calc(&y)
                .map_err(crate::errors::solver)
        })
    }

    fn __repr__(&self) -> String {
        let names: Vec<String> = self.terms.iter().map(|t| format!("'{}'", t.name)).collect();
        format!(
            "Problem(horizon={}, dt={}, costs=[{}])",
            self.horizon,
            self.dt,
            names.join(", ")
        )
    }
}
