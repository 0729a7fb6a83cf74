//! `tompc.MpcController`: the MPC runtime over a `tompc.Problem` of the user's, at the plant
//! rate: `tompc_mpc::PlantController` of a `ProblemMpc` (the problem with a shooting solver,
//! or an ADMM when it has bounds), whose plant-side law is the plan's controls plus the
//! solver's feedback gains. The controller takes a copy of the problem as it stands; its
//! targets and weights change through the controller's own `set_target` / `set_weight`. The
//! MPC runs in the tick (synchronous), with the GIL held (a Python term calls back).

use crate::controller::{command_dict, empty_command, keep, tick_error};
use crate::convert::{rows_out, vec_out, vector_n};
use crate::errors::{input, input_msg, TompcError};
use crate::json::to_py;
use crate::problem::{push_terms, target_edits, weight_edits, Arrays, Handle, PyProblem, Term};
use crate::pyresidual::PyErrorSlot;
use crate::solve::PySolverConfig;
use faer::Mat;
use numpy::PyArray1;
use pyo3::prelude::*;
use std::sync::{Arc, Mutex, MutexGuard};
use tompc_admm::Admm;
use tompc_core::qp::QpBackend;
use tompc_core::{Problem, SolveReport, Trajectory};
use tompc_ddp::{Shooting, ShootingKind};
use tompc_mpc::{
    CallReport, Command, ControllerSettings, Deadline, Mpc, MpcError, PlantController, ProblemMpc,
    ProblemSolver, Unconstrained,
};
use tompc_robot::RobotDynamics;

/// The solver of a user's problem under MPC: a shooting solver alone, or the ADMM of the
/// config for a problem with bounds.
enum AnySolver {
    Shooting(Box<Unconstrained<Shooting>>),
    Admm(Box<Admm<Shooting, Box<dyn QpBackend>>>),
}

impl ProblemSolver<RobotDynamics> for AnySolver {
    fn solve(
        &mut self,
        problem: &mut Problem<RobotDynamics>,
        plan: &mut Trajectory,
        min_iterations: Option<usize>,
        deadline_s: Option<f64>,
    ) -> Result<SolveReport, MpcError> {
        match self {
            AnySolver::Shooting(s) => s.as_mut().solve(problem, plan, min_iterations, deadline_s),
            AnySolver::Admm(a) => ProblemSolver::<RobotDynamics>::solve(
                a.as_mut(),
                problem,
                plan,
                min_iterations,
                deadline_s,
            ),
        }
    }

    fn shift_warm_start(&mut self) {
        match self {
            AnySolver::Shooting(s) => {
                ProblemSolver::<RobotDynamics>::shift_warm_start(s.as_mut());
            }
            AnySolver::Admm(a) => ProblemSolver::<RobotDynamics>::shift_warm_start(a.as_mut()),
        }
    }

    fn feedback_gain(&self, k: usize) -> Option<&Mat<f64>> {
        match self {
            AnySolver::Shooting(s) => ProblemSolver::<RobotDynamics>::feedback_gain(s.as_ref(), k),
            AnySolver::Admm(a) => ProblemSolver::<RobotDynamics>::feedback_gain(a.as_ref(), k),
        }
    }
}

/// Everything a tick touches, behind one lock.
struct Inner {
    controller: PlantController<ProblemMpc<RobotDynamics, AnySolver>>,
    terms: Vec<Term>,
    handles: Vec<Handle>,
    last_report: Option<CallReport>,
    last: Command,
    /// The measured state (q, v), made once.
    x: Vec<f64>,
}

/// The MPC of a `tompc.Problem` at the plant rate: `tick(t, q, v)` at every plant step.
#[pyclass(module = "tompc", name = "MpcController", frozen)]
pub struct PyMpcController {
    inner: Mutex<Inner>,
    errors: Arc<PyErrorSlot>,
    nv: usize,
    horizon: usize,
}

fn mpc_error(e: MpcError) -> PyErr {
    input_msg(crate::errors::chain(&e))
}

impl PyMpcController {
    fn lock(&self) -> PyResult<MutexGuard<'_, Inner>> {
        self.inner
            .lock()
            .map_err(|_| TompcError::new_err("the controller was poisoned by an earlier panic"))
    }

    /// Runs `f`, then raises what a Python term raised meanwhile.
    fn with_python_errors<T>(&self, f: impl FnOnce() -> PyResult<T>) -> PyResult<T> {
        self.errors.take();
        let out = f();
        match self.errors.take() {
            Some(e) => Err(e),
            None => out,
        }
    }
}

#[pymethods]
impl PyMpcController {
    /// The MPC of `problem` as it stands now (a copy: later edits of `problem` do not reach
    /// it; use this controller's `set_target` / `set_weight`). `method`: 'fddp', 'ddp',
    /// 'ilqr' (`config`'s `[shooting]`; bounds ignored) or 'admm' (`config`'s `[admm]`, the
    /// problem's bounds). A call every `mpc_period` s (default: the problem's dt) of at most
    /// `max_iterations` (default: the config's), within `deadline` s if given; the first
    /// call, cold from the measured state with u = g(q0), gets at least
    /// `first_call_iterations`. Between calls the plan's controls and the solver's feedback
    /// gains give τ = u_k + K_k (x − x_k) (no clamp).
    #[new]
    #[pyo3(signature = (
        problem, method = "fddp", config = None, mpc_period = None, plant_dt = 0.001,
        max_iterations = None, deadline = None, first_call_iterations = 100
    ))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        problem: PyRef<'_, PyProblem>,
        method: &str,
        config: Option<PyRef<'_, PySolverConfig>>,
        mpc_period: Option<f64>,
        plant_dt: f64,
        max_iterations: Option<usize>,
        deadline: Option<f64>,
        first_call_iterations: usize,
    ) -> PyResult<Self> {
        let mut config = config.map(|c| c.config.clone()).unwrap_or_default();
        let snap = problem.snapshot()?;
        if snap.python {
            config.shooting_settings.parallel = false;
        }
        let mut p = snap.problem;
        let horizon = p.horizon();
        let solver = match method {
            "admm" => {
                if let Some(n) = max_iterations {
                    config.admm.max_iterations = n;
                }
                p.set_constraints(snap.constraints).map_err(input)?;
                AnySolver::Admm(Box::new(config.build(&p).map_err(input)?))
            }
            name => {
                let kind = match name {
                    "fddp" => ShootingKind::Fddp,
                    "ddp" => ShootingKind::Ddp,
                    "ilqr" => ShootingKind::Ilqr,
                    other => {
                        return Err(input_msg(format!(
                            "method must be 'fddp', 'ddp', 'ilqr' or 'admm', got '{other}'"
                        )))
                    }
                };
                if let Some(n) = max_iterations {
                    config.shooting_settings.max_iterations = n;
                }
                AnySolver::Shooting(Box::new(Unconstrained(Shooting::new(
                    kind,
                    config.shooting_settings,
                ))))
            }
        };
        let mpc = ProblemMpc::new(p, solver, snap.dt)
            .and_then(|m| m.with_cold_start(snap.cold_control))
            .map_err(mpc_error)?
            .with_first_call_iterations(first_call_iterations);
        let mut settings = ControllerSettings {
            mpc_period: mpc_period.unwrap_or(snap.dt),
            plant_dt,
            ..ControllerSettings::default()
        };
        if let Some(d) = deadline {
            settings.deadline = Deadline::Seconds(d);
        }
        let controller = PlantController::new(Mpc::new(mpc), settings).map_err(tick_error)?;
        let last = empty_command(controller.nx(), controller.nu());
        Ok(Self {
            inner: Mutex::new(Inner {
                controller,
                terms: snap.terms,
                handles: snap.handles,
                last_report: None,
                last,
                x: vec![0.0; 2 * snap.nv],
            }),
            errors: snap.errors,
            nv: snap.nv,
            horizon,
        })
    }

    /// One plant step: the torque (nv,) for the measured state (q, v) at time t (s, increasing
    /// from call to call). A bad input raises `InputError` and changes nothing (apply
    /// `hold()` then); an exception of a Python term in an MPC call is raised here.
    fn tick<'py>(
        &self,
        py: Python<'py>,
        t: f64,
        q: &Bound<'py, PyAny>,
        v: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let (q, v) = (vector_n(q, "q", self.nv)?, vector_n(v, "v", self.nv)?);
        let mut inner = self.lock()?;
        let inner = &mut *inner;
        self.with_python_errors(|| {
            inner.x[..self.nv].copy_from_slice(q.slice());
            inner.x[self.nv..].copy_from_slice(v.slice());
            let command = inner.controller.tick(t, &inner.x).map_err(tick_error)?;
            if let Some(r) = &command.report {
                inner.last_report = Some(r.clone());
            }
            keep(&mut inner.last, command);
            Ok(())
        })?;
        Ok(vec_out(py, &inner.last.u))
    }

    /// The torque for a step whose input was refused (the plan's hold command: the last one).
    fn hold<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let mut inner = self.lock()?;
        let inner = &mut *inner;
        let c = inner.controller.hold().map_err(tick_error)?;
        keep(&mut inner.last, c);
        Ok(vec_out(py, &inner.last.u))
    }

    /// True if a tick at time `t` calls the MPC (set the targets of that call before it).
    fn mpc_due(&self, t: f64) -> PyResult<bool> {
        Ok(self.lock()?.controller.mpc_due(t))
    }

    /// Sets a cost term's target for the next MPC calls, as `Problem.set_target` (knot k of
    /// a call is at t_call + k·dt).
    #[pyo3(signature = (term, target, knot = None))]
    fn set_target(
        &self,
        term: &Bound<'_, PyAny>,
        target: &Bound<'_, PyAny>,
        knot: Option<usize>,
    ) -> PyResult<()> {
        let mut inner = self.lock()?;
        let edited = target_edits(&inner.terms, term, target, knot, self.nv, self.horizon)?;
        self.commit(&mut inner, edited)
    }

    /// Sets a cost term's weight for the next MPC calls, as `Problem.set_weight`.
    fn set_weight(&self, term: &Bound<'_, PyAny>, weight: f64) -> PyResult<()> {
        let mut inner = self.lock()?;
        let edited = weight_edits(&inner.terms, term, weight)?;
        self.commit(&mut inner, edited)
    }

    /// The last MPC call's plan: (xs, us), from the time of that call.
    fn plan<'py>(&self, py: Python<'py>) -> PyResult<Arrays<'py>> {
        let inner = self.lock()?;
        let mpc = inner.controller.mpc().map_err(tick_error)?;
        let plan = mpc.plan();
        Ok((
            rows_out(py, &plan.xs, 2 * self.nv),
            rows_out(py, &plan.us, self.nv),
        ))
    }

    /// The last command as a dict (as `Controller.command()`).
    fn command<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, pyo3::types::PyDict>> {
        command_dict(py, &self.lock()?.last)
    }

    /// The report of the most recent MPC call as a dict, or None before the first call.
    fn last_report<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        let inner = self.lock()?;
        inner.last_report.as_ref().map(|r| to_py(py, r)).transpose()
    }

    /// The run statistics so far as a dict (as `Controller.stats()`).
    fn stats<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &self.lock()?.controller.stats())
    }

    /// Number of joints.
    #[getter]
    fn nv(&self) -> usize {
        self.nv
    }

    /// Knots of the MPC's horizon.
    #[getter]
    fn horizon(&self) -> usize {
        self.horizon
    }

    fn __repr__(&self) -> String {
        format!("MpcController(nv={}, horizon={})", self.nv, self.horizon)
    }
}

impl PyMpcController {
    /// Writes the edited terms into the MPC's problem; only if it takes them all do they
    /// replace the controller's copy of the description.
    fn commit(&self, inner: &mut Inner, edited: Vec<(usize, Term)>) -> PyResult<()> {
        let problem = inner
            .controller
            .mpc_mut()
            .map_err(tick_error)?
            .problem_mut()
            .problem_mut();
        if let Err(e) = push_terms(problem, &inner.handles, &edited, self.horizon) {
            // the knots that took it go back to the description
            let unchanged: Vec<(usize, Term)> = edited
                .iter()
                .map(|(i, _)| (*i, inner.terms[*i].clone()))
                .collect();
            push_terms(problem, &inner.handles, &unchanged, self.horizon)?;
            return Err(e);
        }
        for (i, t) in edited {
            inner.terms[i] = t;
        }
        Ok(())
    }
}
