//! `tompc.SolverConfig`, `tompc.ReachProblem` and `tompc.SolveResult`: the Panda reach of the
//! Crocoddyl comparison (optionally with the bounds of the constrained reach) solved with iLQR,
//! DDP, FDDP, or ADMM over any QP backend, from the same TOML the Rust side reads
//! (`tompc_solvers::SolverConfig`). The problem is rebuilt for every solve, so each solve
//! starts from the same warm start and two solves of one problem give the same answer.

use crate::convert::{rows_out, se3_in, vector_n};
use crate::errors::{input, input_msg, solver};
use crate::json::to_py;
use crate::observer::PyObserver;
use numpy::ndarray::Array3;
use numpy::{IntoPyArray, PyArray2, PyArray3};
use pyo3::prelude::*;
use pyo3::types::PyList;
use std::path::PathBuf;
use std::sync::Arc;
use tompc_admm::{state_and_control_bounds, KnotConstraint};
use tompc_core::{Problem, ShootingSolver, Solution, Trajectory};
use tompc_ddp::{Shooting, ShootingKind};
use tompc_multibody as mb;
use tompc_problems::panda::{
    reach_problem_with, CostScaling, ReachBounds, ReachProblem, ReachTask,
};
use tompc_robot::{Integrator, RobotDynamics};
use tompc_solvers::SolverConfig;

/// A solver configuration: the `[admm]`, `[shooting]` and `[qp]` sections of a TOML file, read
/// and validated exactly as the Rust side reads them.
#[pyclass(module = "tompc", name = "SolverConfig", frozen)]
pub struct PySolverConfig {
    pub config: SolverConfig,
}

#[pymethods]
impl PySolverConfig {
    /// The defaults (FDDP y-step, dense QP backend, the interior-point mode; `mode = "paper"` in
    /// `[admm]` for the paper's scheme).
    #[new]
    fn new() -> Self {
        Self {
            config: SolverConfig::default(),
        }
    }

    /// Parses TOML text (unknown sections and keys are errors).
    #[staticmethod]
    fn from_toml(text: &str) -> PyResult<Self> {
        Ok(Self {
            config: SolverConfig::from_toml_str(text).map_err(input)?,
        })
    }

    /// Reads a TOML file (e.g. `configs/swap_backends.toml`).
    #[staticmethod]
    fn from_file(path: PathBuf) -> PyResult<Self> {
        let text = std::fs::read_to_string(&path)
            .map_err(|e| input_msg(format!("reading {}: {e}", path.display())))?;
        let config = SolverConfig::from_toml_str(&text).map_err(|e| {
            input_msg(format!(
                "in {}: {}",
                path.display(),
                crate::errors::chain(&e)
            ))
        })?;
        Ok(Self { config })
    }

    /// The shooting solver of the y-step: 'fddp', 'ddp' or 'ilqr'.
    #[getter]
    fn shooting(&self) -> &'static str {
        self.config.shooting.name()
    }

    /// The QP backend of the z-steps ('dense', 'clarabel', 'osqp').
    #[getter]
    fn qp_backend(&self) -> &'static str {
        self.config.qp_backend.name()
    }

    fn __repr__(&self) -> String {
        format!(
            "SolverConfig(shooting='{}', qp_backend='{}', admm_mode='{}')",
            self.shooting(),
            self.qp_backend(),
            self.config.admm.mode
        )
    }
}

/// The Panda reach of the Crocoddyl comparison: bring `frame` to `target` from `q0` with velocity
/// and torque regularisation, T knots of `dt`; with `bounds` ('speed', 'torque', 'position',
/// 'mixed') the bounds of the constrained reach, which `solve(method='admm')` enforces.
#[pyclass(module = "tompc", name = "ReachProblem", frozen)]
pub struct PyReachProblem {
    model: Arc<mb::Model>,
    task: ReachTask,
    bounds: Option<ReachBounds>,
}

impl PyReachProblem {
    fn build(&self) -> PyResult<(ReachProblem, Vec<Option<KnotConstraint>>)> {
        let reach = reach_problem_with(self.model.clone(), &self.task).map_err(input)?;
        let (nx, nu, t) = (
            reach.problem.nx(),
            reach.problem.nu(),
            reach.problem.horizon(),
        );
        let constraints = match self.bounds {
            None => (0..=t).map(|_| None).collect(),
            Some(b) => {
                let (state, control) = b.bounds();
                state_and_control_bounds(nx, nu, t, &state, &control).map_err(input)?
            }
        };
        Ok((reach, constraints))
    }
}

/// Largest horizon accepted (a typo such as 10⁹ knots would otherwise exhaust the memory).
pub const MAX_HORIZON: usize = 100_000;

/// A horizon of 1 to [`MAX_HORIZON`] knots.
pub fn check_horizon(horizon: usize) -> PyResult<()> {
    if horizon == 0 || horizon > MAX_HORIZON {
        return Err(input_msg(format!(
            "horizon must be from 1 to {MAX_HORIZON} knots, got {horizon}"
        )));
    }
    Ok(())
}

/// 'semi_implicit_euler' (Crocoddyl's) or 'explicit_euler' (paper (10)).
pub fn parse_integrator(name: &str) -> PyResult<Integrator> {
    match name {
        "semi_implicit_euler" => Ok(Integrator::SemiImplicitEuler),
        "explicit_euler" => Ok(Integrator::ExplicitEuler),
        other => Err(input_msg(format!(
            "integrator must be 'semi_implicit_euler' or 'explicit_euler', got '{other}'"
        ))),
    }
}

fn parse_bounds(name: &str) -> PyResult<ReachBounds> {
    ReachBounds::ALL
        .into_iter()
        .find(|b| b.name() == name)
        .ok_or_else(|| {
            input_msg(format!(
                "bounds must be one of 'speed', 'torque', 'position', 'mixed', got '{name}'"
            ))
        })
}

#[pymethods]
impl PyReachProblem {
    /// Builds the reach (defaults: the Crocoddyl comparison's task on the built-in Panda).
    #[new]
    #[pyo3(signature = (
        horizon = 30, bounds = None, model = None, frame = "panda_hand", target = None,
        q0 = None, dt = 0.05, integrator = "semi_implicit_euler", scaling = "running_times_dt"
    ))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        horizon: usize,
        bounds: Option<&str>,
        model: Option<PyRef<'_, crate::model::PyModel>>,
        frame: &str,
        target: Option<&Bound<'_, PyAny>>,
        q0: Option<&Bound<'_, PyAny>>,
        dt: f64,
        integrator: &str,
        scaling: &str,
    ) -> PyResult<Self> {
        let model = match model {
            Some(m) => m.model.clone(),
            None => Arc::new(
                tompc_problems::panda::panda_model_from_str(tompc_problems::panda::PANDA_URDF)
                    .map_err(input)?,
            ),
        };
        check_horizon(horizon)?;
        let mut task = ReachTask::issue5(horizon);
        task.frame = frame.to_string();
        if let Some(t) = target {
            task.target = se3_in(t, "target")?;
        }
        if let Some(q) = q0 {
            task.q0 = vector_n(q, "q0", model.nv())?.slice().to_vec();
        } else if model.nv() != task.q0.len() {
            return Err(input_msg(format!(
                "the model has {} joints: give q0 (the default is the Panda's home pose)",
                model.nv()
            )));
        }
        if !(dt.is_finite() && dt > 0.0) {
            return Err(input_msg(format!(
                "dt must be positive and finite, got {dt}"
            )));
        }
        task.dt = dt;
        task.integrator = parse_integrator(integrator)?;
        task.scaling = match scaling {
            "running_times_dt" => CostScaling::RunningTimesDt,
            "none" => CostScaling::None,
            other => {
                return Err(input_msg(format!(
                    "scaling must be 'running_times_dt' or 'none', got '{other}'"
                )))
            }
        };
        let bounds = bounds.map(parse_bounds).transpose()?;
        if bounds.is_some() && model.nv() != 7 {
            return Err(input_msg("the reach bounds are defined for a 7-joint arm"));
        }
        let p = Self {
            model,
            task,
            bounds,
        };
        p.build()?; // every setup error now, not at the first solve
        Ok(p)
    }

    /// Number of running knots T.
    #[getter]
    fn horizon(&self) -> usize {
        self.task.horizon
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

    /// Solves from the warm start (x = x0, u = g(q0) at every knot).
    ///
    /// `method`: 'fddp', 'ddp', 'ilqr' (the shooting solver with `config`'s `[shooting]`
    /// settings; the bounds are ignored) or 'admm' (ADMM with `config`'s `[admm]`, its named
    /// shooting solver and QP backend, enforcing the bounds). `max_iterations` overrides the
    /// shooting solver's budget (shooting methods) or the ADMM's (admm). `callback`, if
    /// given, is called at every iteration with a dict (the log line and its `kind`:
    /// 'shooting', 'y_step' or 'admm'); returning False stops the solve ('stopped').
    #[pyo3(signature = (method = "fddp", config = None, max_iterations = None, callback = None))]
    fn solve(
        &self,
        py: Python<'_>,
        method: &str,
        config: Option<PyRef<'_, PySolverConfig>>,
        max_iterations: Option<usize>,
        callback: Option<Py<PyAny>>,
    ) -> PyResult<PySolveResult> {
        let config = config.map(|c| c.config.clone()).unwrap_or_default();
        let (reach, constraints) = self.build()?;
        solve_problem(
            py,
            reach.problem,
            reach.warm_start,
            constraints,
            method,
            config,
            max_iterations,
            callback,
        )
    }

    /// The cost of a trajectory `xs` ((T+1) × nx) and `us` (T × nu) under this problem.
    fn cost(&self, xs: &Bound<'_, PyAny>, us: &Bound<'_, PyAny>) -> PyResult<f64> {
        trajectory_cost(self.build()?.0.problem, xs, us)
    }

    fn __repr__(&self) -> String {
        format!(
            "ReachProblem(horizon={}, frame='{}', bounds={})",
            self.task.horizon,
            self.task.frame,
            self.bounds
                .map_or("None".into(), |b| format!("'{}'", b.name()))
        )
    }
}

/// Solves `problem` from `warm` with `method` ('fddp', 'ddp', 'ilqr': the shooting solver
/// with `config`'s `[shooting]`, the constraints ignored; 'admm': `config.build(constraints)`),
/// the GIL released meanwhile, `callback` called at every iteration ([`PyObserver`]).
/// The reach's solve: a fresh problem and solver each time.
#[allow(clippy::too_many_arguments)]
pub fn solve_problem(
    py: Python<'_>,
    mut problem: Problem<RobotDynamics>,
    mut warm: Trajectory,
    constraints: Vec<Option<KnotConstraint>>,
    method: &str,
    config: SolverConfig,
    max_iterations: Option<usize>,
    callback: Option<Py<PyAny>>,
) -> PyResult<PySolveResult> {
    let job = SolveJob {
        method,
        config,
        max_iterations,
        callback,
        release_gil: true,
    };
    solve_in_place(py, &mut problem, &mut warm, constraints, job, &mut None)
}

/// What one solve is asked to do.
pub struct SolveJob<'a> {
    /// 'fddp', 'ddp', 'ilqr' or 'admm'.
    pub method: &'a str,
    /// The settings (a deadline already in them).
    pub config: SolverConfig,
    /// Overrides the shooting solver's budget (shooting methods) or the ADMM's.
    pub max_iterations: Option<usize>,
    /// Called at every iteration; False stops the solve.
    pub callback: Option<Py<PyAny>>,
    /// Whether the solve runs with the GIL released: not when the problem has Python cost
    /// terms, which call back at every evaluation (the GIL held throughout saves taking it
    /// at every call).
    pub release_gil: bool,
}

/// Runs `f` with the GIL released if `release`, else with it held.
fn with_gil_released<T: Send>(py: Python<'_>, release: bool, f: impl FnOnce() -> T + Send) -> T {
    if release {
        py.detach(f)
    } else {
        f()
    }
}

/// Solves `problem` in place from `y` (left holding the solution) as `job` says. A shooting
/// method reuses `shooting` (its workspaces) when it is of the method's kind, and leaves its
/// solver there for the next solve; the ADMM is built for this solve, `constraints` given to
/// the problem for its length and taken back after, so a later shooting solve sees none.
pub fn solve_in_place(
    py: Python<'_>,
    problem: &mut Problem<RobotDynamics>,
    y: &mut Trajectory,
    constraints: Vec<Option<KnotConstraint>>,
    job: SolveJob<'_>,
    shooting: &mut Option<Shooting>,
) -> PyResult<PySolveResult> {
    let SolveJob {
        method,
        mut config,
        max_iterations,
        callback,
        release_gil,
    } = job;
    let mut observer = PyObserver::new(callback);
    let kind = match method {
        "fddp" => Some(ShootingKind::Fddp),
        "ddp" => Some(ShootingKind::Ddp),
        "ilqr" => Some(ShootingKind::Ilqr),
        "admm" => None,
        other => {
            return Err(input_msg(format!(
                "method must be 'fddp', 'ddp', 'ilqr' or 'admm', got '{other}'"
            )))
        }
    };
    let horizon = problem.horizon();
    let outcome = match kind {
        Some(kind) => {
            if let Some(n) = max_iterations {
                config.shooting_settings.max_iterations = n;
            }
            let options = config.shooting_settings;
            let s = match shooting {
                Some(s) if s.kind() == kind => s,
                _ => shooting.insert(Shooting::new(kind, options)),
            };
            let solved = with_gil_released(py, release_gil, || {
                s.solve_with(problem, None, y, &options, &mut observer)
                    .map(|s| Outcome::of(kind.name(), &s, horizon))
            });
            observer.finish()?;
            let mut outcome = solved.map_err(solver)?;
            outcome.log = serde_json::to_value(s.log()).unwrap_or_default();
            outcome
        }
        None => {
            if let Some(n) = max_iterations {
                config.admm.max_iterations = n;
            }
            problem.set_constraints(constraints).map_err(input)?;
            let solved = config.build(problem).map_err(input).and_then(|mut admm| {
                let options = *admm.settings();
                let solved = with_gil_released(py, release_gil, || {
                    admm.solve_with(problem, y, &options, &mut observer)
                        .map(|s| Outcome::of("admm", &s, horizon))
                });
                let mut outcome = solved.map_err(solver)?;
                outcome.log = serde_json::to_value(admm.log()).unwrap_or_default();
                Ok(outcome)
            });
            problem
                .set_constraints((0..=horizon).map(|_| None).collect())
                .map_err(input)?;
            observer.finish()?;
            solved?
        }
    };
    outcome.into_py(py, y)
}

/// The cost of `xs` ((T+1) × nx), `us` (T × nu) under `problem`.
pub fn trajectory_cost(
    mut problem: Problem<RobotDynamics>,
    xs: &Bound<'_, PyAny>,
    us: &Bound<'_, PyAny>,
) -> PyResult<f64> {
    let (t, nx, nu) = (problem.horizon(), problem.nx(), problem.nu());
    let xs = crate::convert::matrix(xs, "xs", t + 1, nx)?;
    let us = crate::convert::matrix(us, "us", t, nu)?;
    let y = Trajectory {
        xs: xs.chunks(nx).map(<[f64]>::to_vec).collect(),
        us: us.chunks(nu).map(<[f64]>::to_vec).collect(),
    };
    problem.calc(&y).map_err(solver)
}

/// The feedback gains K_t (nu × ndx) of the solution, stacked (T, nu, ndx); `None` if the
/// solver kept none.
fn gains(s: &Solution<'_>, horizon: usize) -> Option<Array3<f64>> {
    let ks: Option<Vec<&faer::Mat<f64>>> = (0..horizon).map(|t| s.gain(t)).collect();
    let ks = ks?;
    let (nu, ndx) = ks.first().map(|k| (k.nrows(), k.ncols()))?;
    Some(Array3::from_shape_fn((horizon, nu, ndx), |(t, i, j)| {
        ks[t][(i, j)]
    }))
}

struct Outcome {
    method: String,
    status: String,
    converged: bool,
    cost: f64,
    iterations: usize,
    log: serde_json::Value,
    report: serde_json::Value,
    gains: Option<Array3<f64>>,
    /// An ADMM's z and λ per knot (`None` entries: knots without constraint).
    duals: Option<(serde_json::Value, serde_json::Value)>,
}

impl Outcome {
    /// What the solution of `method` gives Python (the log is the solver's, added after).
    fn of(method: &str, s: &Solution<'_>, horizon: usize) -> Self {
        let knots = 0..=horizon;
        let z: Vec<Option<&[f64]>> = knots.clone().map(|t| s.z(t)).collect();
        let lambda: Vec<Option<&[f64]>> = knots.map(|t| s.multipliers(t)).collect();
        let duals = (method == "admm").then(|| {
            let value = |v: &Vec<Option<&[f64]>>| serde_json::to_value(v).unwrap_or_default();
            (value(&z), value(&lambda))
        });
        Self {
            method: method.into(),
            status: s.status.name().into(),
            converged: s.status.is_feasible(),
            cost: s.cost,
            iterations: s.iterations,
            log: serde_json::Value::Null,
            report: serde_json::to_value(s.report).unwrap_or_default(),
            gains: gains(s, horizon),
            duals,
        }
    }

    fn into_py(self, py: Python<'_>, y: &Trajectory) -> PyResult<PySolveResult> {
        let nx = y.xs.first().map_or(0, Vec::len);
        let nu = y.us.first().map_or(0, Vec::len);
        let log = to_py(py, &self.log)?;
        let log = log.cast_into::<PyList>().map_err(PyErr::from)?;
        Ok(PySolveResult {
            method: self.method,
            status: self.status,
            converged: self.converged,
            cost: self.cost,
            iterations: self.iterations,
            xs: rows_out(py, &y.xs, nx).unbind(),
            us: rows_out(py, &y.us, nu).unbind(),
            gains: self.gains.map(|g| g.into_pyarray(py).unbind()),
            log: log.unbind(),
            report: to_py(py, &self.report)?.unbind(),
            z: self
                .duals
                .as_ref()
                .map(|d| to_py(py, &d.0))
                .transpose()?
                .map(Bound::unbind),
            multipliers: self
                .duals
                .as_ref()
                .map(|d| to_py(py, &d.1))
                .transpose()?
                .map(Bound::unbind),
        })
    }
}

/// The outcome of `ReachProblem.solve`.
#[pyclass(module = "tompc", name = "SolveResult", frozen)]
pub struct PySolveResult {
    /// 'fddp', 'ddp', 'ilqr' or 'admm'.
    #[pyo3(get)]
    method: String,
    /// 'converged' (ADMM: KKT-certified), 'qp_converged' (ADMM: feasible), 'max_iterations',
    /// 'stalled' (shooting), 'deadline', 'stopped' (the callback returned False).
    #[pyo3(get)]
    status: String,
    /// Shooting: status 'converged'; ADMM: 'converged' or 'qp_converged'.
    #[pyo3(get)]
    converged: bool,
    /// Final cost (ADMM: the model cost, penalty excluded).
    #[pyo3(get)]
    cost: f64,
    /// Iterations (ADMM: inner iterations).
    #[pyo3(get)]
    iterations: usize,
    /// States, (T+1) × nx.
    #[pyo3(get)]
    xs: Py<PyArray2<f64>>,
    /// Controls, T × nu.
    #[pyo3(get)]
    us: Py<PyArray2<f64>>,
    /// Feedback gains K_t of the last backward pass (ADMM: of its last LQ solve), T × nu × ndx,
    /// with u = u_t + K_t (x − x_t); None if the solver kept none.
    #[pyo3(get)]
    gains: Option<Py<PyArray3<f64>>>,
    /// Per-iteration log: a list of dicts (shooting: iteration, cost, gap, stop,
    /// expected_decrease, step, regularization; ADMM: its iteration records).
    #[pyo3(get)]
    log: Py<PyList>,
    /// The Rust solver's full report as a dict.
    #[pyo3(get)]
    report: Py<PyAny>,
    /// ADMM: the consensus variables z per knot (T + 1 lists, None for a knot without
    /// constraint); None for a shooting solver.
    #[pyo3(get)]
    z: Option<Py<PyAny>>,
    /// ADMM: the multipliers λ per knot (as `z`); None for a shooting solver.
    #[pyo3(get)]
    multipliers: Option<Py<PyAny>>,
}

#[pymethods]
impl PySolveResult {
    fn __repr__(&self) -> String {
        format!(
            "SolveResult(method='{}', status='{}', cost={}, iterations={})",
            self.method, self.status, self.cost, self.iterations
        )
    }
}
