//! `tompc.Controller`: the ToMPC controller of one scenario run at the plant rate
//! (`tompc_mpc::PlantController` of a `TompcMpc`), built exactly as `tompc control` builds it
//! (`tompc_app::scenarios::RunSetup::new(file, run).controller()`, on the scenario's `[robot]`), and
//! `tompc.run_scenario` / `tompc.list_scenarios` for whole scenarios. The obstacles move as the
//! scenario says (or as the caller measures them), placed before each MPC call as the process
//! does it.

use crate::convert::{floats, vec_out, vector};
use crate::errors::{input_anyhow, input_msg, TompcError};
use crate::json::to_py;
use numpy::PyArray1;
use pyo3::prelude::*;
use std::path::PathBuf;
use std::sync::Mutex;
use tompc_app::control::hello;
use tompc_app::scenarios::{self, ControllerKind, RunSetup, ScenarioFile};
use tompc_mpc::{
    CallReport, Command, ControllerError, Deadline, Execution, PlantController, TompcMpc,
};
use tompc_multibody::Se3;

/// Everything a tick touches, behind one lock (the class is shared with Python threads).
struct Inner {
    controller: PlantController<TompcMpc>,
    /// Obstacle poses at t = 0 and constant velocities (the scenario's motion).
    base: Vec<Se3>,
    velocities: Vec<[f64; 3]>,
    /// The report of the most recent MPC call.
    last_report: Option<CallReport>,
    /// A copy of the last command (the Rust controller lends it only until the next call);
    /// its buffers are made once and overwritten in place.
    last: Command,
}

/// Copies `c` into `last` without allocating (the report is cloned only on MPC ticks).
pub(crate) fn keep(last: &mut Command, c: &Command) {
    last.t = c.t;
    last.u.copy_from_slice(&c.u);
    last.u_ff.copy_from_slice(&c.u_ff);
    last.u_fb.copy_from_slice(&c.u_fb);
    last.x_des.copy_from_slice(&c.x_des);
    last.holding = c.holding;
    last.plan_age_s = c.plan_age_s;
    last.mpc_rate_hz = c.mpc_rate_hz;
    last.report.clone_from(&c.report);
}

/// A command as the dict `command()` returns.
pub(crate) fn command_dict<'py>(
    py: Python<'py>,
    c: &Command,
) -> PyResult<Bound<'py, pyo3::types::PyDict>> {
    let d = pyo3::types::PyDict::new(py);
    d.set_item("t", c.t)?;
    let (q_des, v_des) = c.x_des.split_at(c.u.len());
    d.set_item("tau", vec_out(py, &c.u))?;
    d.set_item("tau_mpc", vec_out(py, &c.u_ff))?;
    d.set_item("tau_pd", vec_out(py, &c.u_fb))?;
    d.set_item("q_des", vec_out(py, q_des))?;
    d.set_item("v_des", vec_out(py, v_des))?;
    d.set_item("holding", c.holding)?;
    d.set_item("plan_age_s", c.plan_age_s)?;
    d.set_item("mpc_rate_hz", c.mpc_rate_hz)?;
    match &c.report {
        Some(r) => d.set_item("mpc", to_py(py, r)?)?,
        None => d.set_item("mpc", py.None())?,
    }
    Ok(d)
}

/// A command's buffers for a controller of `nx` states and `nu` controls (zeros).
pub(crate) fn empty_command(nx: usize, nu: usize) -> Command {
    let zeros = vec![0.0; nu];
    Command {
        t: 0.0,
        u: zeros.clone(),
        u_ff: zeros.clone(),
        u_fb: zeros,
        x_des: vec![0.0; nx],
        holding: false,
        plan_age_s: None,
        mpc_rate_hz: 0.0,
        report: None,
    }
}

/// The ToMPC controller of a scenario run: call `tick(t, q, v)` at every plant step and apply
/// the torque it returns.
#[pyclass(module = "tompc", name = "Controller", frozen)]
pub struct PyController {
    inner: Mutex<Inner>,
    /// The `tompc control` hello line (joints, q0, limits, rates, obstacles, surface).
    hello: String,
    nv: usize,
}

fn source(scenario: Option<&str>, file: Option<PathBuf>) -> PyResult<(ScenarioFile, String)> {
    match (scenario, file) {
        (Some(_), Some(_)) => Err(input_msg("give a scenario name or a file, not both")),
        (Some(name), None) => Ok((
            scenarios::find(name).map_err(input_anyhow)?,
            format!("built-in scenario `{name}`"),
        )),
        (None, Some(path)) => Ok((
            scenarios::load(&path).map_err(input_anyhow)?,
            path.display().to_string(),
        )),
        (None, None) => Err(input_msg(
            "give a scenario name (see tompc.list_scenarios()) or a scenario file",
        )),
    }
}

fn lock(m: &Mutex<Inner>) -> PyResult<std::sync::MutexGuard<'_, Inner>> {
    m.lock()
        .map_err(|_| TompcError::new_err("the controller was poisoned by an earlier panic"))
}

pub(crate) fn tick_error(e: ControllerError) -> PyErr {
    match e {
        ControllerError::BadInput(_) => crate::errors::input(e),
        other => TompcError::new_err(crate::errors::chain(&other)),
    }
}

impl Inner {
    /// Moves the MPC's obstacles before a due call: to `given` positions (orientations kept)
    /// or along the scenario's motion.
    fn place(&mut self, t: f64, given: Option<&[f64]>) -> PyResult<()> {
        if !(t.is_finite() && self.controller.mpc_due(t)) {
            return Ok(());
        }
        let moving = self.velocities.iter().any(|v| *v != [0.0; 3]);
        let poses: Vec<Se3> = match given {
            Some(p) => {
                if p.len() != 3 * self.base.len() {
                    return Err(input_msg(format!(
                        "obstacles must be {} positions (shape ({}, 3)), got {} numbers",
                        self.base.len(),
                        self.base.len(),
                        p.len()
                    )));
                }
                if let Some(i) = p.iter().position(|x| !x.is_finite()) {
                    return Err(input_msg(format!(
                        "obstacles[{}, {}] is not finite",
                        i / 3,
                        i % 3
                    )));
                }
                self.base
                    .iter()
                    .zip(p.chunks(3))
                    .map(|(b, c)| Se3::new(b.r, nalgebra::Vector3::new(c[0], c[1], c[2])))
                    .collect()
            }
            None if moving => self
                .base
                .iter()
                .zip(&self.velocities)
                .map(|(b, v)| Se3::new(b.r, b.t + nalgebra::Vector3::from(*v) * t))
                .collect(),
            None => return Ok(()),
        };
        self.controller
            .place_obstacles(t, poses)
            .map_err(|e| input_msg(format!("obstacles: {}", crate::errors::chain(&e))))
    }
}

#[pymethods]
impl PyController {
    /// The controller of run `run` (from 0; default: the first MPC run) of the shipped
    /// scenario `scenario` (see `list_scenarios()`) or of the scenario file `file`.
    /// `realtime=True` runs the MPC in a worker thread (`tick` never waits for a solve; only
    /// the first waits for the cold plan); `mpc_period` (s; 0 = as fast as possible),
    /// `deadline` (s) per warm call and `latency_compensation` override the scenario's.
    #[new]
    #[pyo3(signature = (
        scenario = None, run = None, file = None, realtime = false, mpc_period = None,
        deadline = None, latency_compensation = None
    ))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        scenario: Option<&str>,
        run: Option<usize>,
        file: Option<PathBuf>,
        realtime: bool,
        mpc_period: Option<f64>,
        deadline: Option<f64>,
        latency_compensation: Option<bool>,
    ) -> PyResult<Self> {
        let (file, origin) = source(scenario, file)?;
        let index = match run {
            Some(i) => i,
            None => file
                .runs
                .iter()
                .position(|r| r.controller == ControllerKind::Mpc)
                .ok_or_else(|| input_msg(format!("{origin} has no MPC run")))?,
        };
        let context = |e: anyhow::Error| input_anyhow(e.context(format!("{origin}, run {index}")));
        let setup = RunSetup::new(&file, index).map_err(context)?;
        let mut rate = setup.rate.clone();
        if realtime {
            rate.execution = Execution::Realtime;
            rate.latency_compensation = true;
        }
        if let Some(p) = mpc_period {
            rate.mpc_period = p;
        }
        if let Some(d) = deadline {
            rate.deadline = Deadline::Seconds(d);
        }
        if let Some(c) = latency_compensation {
            rate.latency_compensation = c;
        }
        let controller = setup.controller_with(rate.clone()).map_err(context)?;
        let line = hello(&setup, &rate, &file.header.name, index, file.plant.dt);
        let hello = serde_json::to_string(&line)
            .map_err(|e| TompcError::new_err(format!("hello line: {e}")))?;
        let nv = controller.nu();
        let last = empty_command(controller.nx(), nv);
        Ok(Self {
            inner: Mutex::new(Inner {
                controller,
                base: setup.obstacles.iter().map(|o| o.pose).collect(),
                velocities: setup.obstacle_velocities.clone(),
                last_report: None,
                last,
            }),
            hello,
            nv,
        })
    }

    /// One plant step: the torque (nv,) to apply for the measured state (q, v) at time t (s).
    /// `t` must increase from call to call. `obstacles` (n_obstacles × 3, optional) are the
    /// measured obstacle centres; without them the obstacles move as the scenario says.
    /// A bad input raises `InputError` and changes nothing: apply `hold()` then.
    #[pyo3(signature = (t, q, v, obstacles = None))]
    fn tick<'py>(
        &self,
        py: Python<'py>,
        t: f64,
        q: &Bound<'py, PyAny>,
        v: &Bound<'py, PyAny>,
        obstacles: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let (q, v) = (vector(q, "q")?, vector(v, "v")?);
        let given = obstacles.map(|o| floats(o, "obstacles")).transpose()?;
        let mut inner = lock(&self.inner)?;
        inner.place(t, given.as_ref().map(|g| g.slice()))?;
        let inner = &mut *inner;
        let command = inner
            .controller
            .tick_qv(t, q.slice(), v.slice())
            .map_err(tick_error)?;
        if let Some(r) = &command.report {
            inner.last_report = Some(r.clone());
        }
        keep(&mut inner.last, command);
        Ok(vec_out(py, &inner.last.u))
    }

    /// The torque for a step whose input was refused: gravity compensation at the last
    /// accepted q (the start state before any).
    fn hold<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let mut inner = lock(&self.inner)?;
        let inner = &mut *inner;
        let c = inner.controller.hold().map_err(tick_error)?;
        keep(&mut inner.last, c);
        Ok(vec_out(py, &inner.last.u))
    }

    /// The last command (of `tick` or `hold`) as a dict: t, tau, tau_mpc, tau_pd, q_des, v_des (numpy arrays),
    /// holding, and `mpc`, the report of the MPC call made at that tick (or None).
    fn command<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, pyo3::types::PyDict>> {
        command_dict(py, &lock(&self.inner)?.last)
    }

    /// The report of the most recent MPC call as a dict (status, error, iterations,
    /// linearizations, primal_residual, plan_violation, solve_time_s, xi, timing), or None
    /// before the first call. Same fields as the `mpc` object of docs/protocol.md.
    fn last_report<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        let inner = lock(&self.inner)?;
        inner.last_report.as_ref().map(|r| to_py(py, r)).transpose()
    }

    /// The run statistics so far as a dict (the `summary` of docs/protocol.md): ticks,
    /// rejected inputs, MPC calls, refusals, solve times, iterations, capped calls, clamps.
    fn stats<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let inner = lock(&self.inner)?;
        to_py(py, &inner.controller.stats())
    }

    /// Stops the MPC worker (real-time controllers) and waits for it; the controller then
    /// holds. Dropping the object does the same.
    fn close(&self) -> PyResult<()> {
        lock(&self.inner)?
            .controller
            .shutdown()
            .map_err(|e| TompcError::new_err(crate::errors::chain(&e)))
    }

    /// True if a tick at time `t` calls the MPC.
    fn mpc_due(&self, t: f64) -> PyResult<bool> {
        Ok(lock(&self.inner)?.controller.mpc_due(t))
    }

    /// The run's description as a dict: the hello line of `tompc control` (scenario, run,
    /// label, method, robot, joints, q0, v0, tau_max, q_lower, q_upper, v_max, mpc_period,
    /// plant_dt, d_th1, tool_frame, obstacles, surface).
    #[getter]
    fn info<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let v: serde_json::Value = serde_json::from_str(&self.hello)
            .map_err(|e| TompcError::new_err(format!("hello line: {e}")))?;
        to_py(py, &v)
    }

    /// Number of joints.
    #[getter]
    fn nv(&self) -> usize {
        self.nv
    }

    /// Ticks the controller over a recorded sequence inside Rust, timing each
    /// `PlantController::tick` alone: seconds per tick, shape (n,). `ts` (n,), `qs` and `vs`
    /// (n × nv). The reference of `python/bench_overhead.py`.
    fn _rust_tick_seconds<'py>(
        &self,
        py: Python<'py>,
        ts: &Bound<'py, PyAny>,
        qs: &Bound<'py, PyAny>,
        vs: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let ts = vector(ts, "ts")?.slice().to_vec();
        let n = ts.len();
        let qs = crate::convert::matrix(qs, "qs", n, self.nv)?;
        let vs = crate::convert::matrix(vs, "vs", n, self.nv)?;
        let mut inner = lock(&self.inner)?;
        let nv = self.nv;
        let mut out = Vec::with_capacity(n);
        for (k, &t) in ts.iter().enumerate() {
            inner.place(t, None)?;
            let (q, v) = (&qs[k * nv..(k + 1) * nv], &vs[k * nv..(k + 1) * nv]);
            let start = std::time::Instant::now();
            let c = inner.controller.tick_qv(t, q, v).map_err(tick_error)?;
            std::hint::black_box(&c.u);
            out.push(start.elapsed().as_secs_f64());
        }
        Ok(vec_out(py, &out))
    }

    fn __repr__(&self) -> String {
        format!(
            "Controller({})",
            self.hello.chars().take(160).collect::<String>()
        )
    }
}

/// The shipped scenarios: a list of (name, file under configs/scenarios/, description).
#[pyfunction]
pub fn list_scenarios() -> PyResult<Vec<(String, String, String)>> {
    scenarios::list_scenarios().map_err(input_anyhow)
}

/// Runs every `[[runs]]` entry of a scenario (shipped `scenario` or `file`) in closed loop
/// with tompc's simulated plant, as `tompc scenario NAME` does; `duration` (s) overrides the
/// file's. Returns the summary rows (the `summary.json` layout) as dicts; with `out_dir` also
/// writes summary.json, the CSV logs and the figures there.
#[pyfunction]
#[pyo3(signature = (scenario = None, file = None, duration = None, out_dir = None))]
pub fn run_scenario<'py>(
    py: Python<'py>,
    scenario: Option<&str>,
    file: Option<PathBuf>,
    duration: Option<f64>,
    out_dir: Option<PathBuf>,
) -> PyResult<Bound<'py, PyAny>> {
    let (file, origin) = source(scenario, file)?;
    if let Some(d) = duration {
        if !(d.is_finite() && d > 0.0) {
            return Err(input_msg(format!("duration must be positive, got {d}")));
        }
    }
    let records = py
        .detach(|| scenarios::run_scenario(&file, duration, |_| {}))
        .map_err(|e| {
            crate::errors::SolverError::new_err(format!(
                "{origin}: {}",
                crate::errors::chain(e.as_ref())
            ))
        })?;
    if let Some(dir) = out_dir {
        scenarios::write_outputs(&file, &records, &dir).map_err(|e| {
            TompcError::new_err(format!(
                "writing {}: {}",
                dir.display(),
                crate::errors::chain(e.as_ref())
            ))
        })?;
    }
    let rows: Vec<_> = records.iter().map(|r| &r.summary).collect();
    to_py(py, &rows)
}
