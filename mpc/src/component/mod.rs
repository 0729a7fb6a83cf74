//! [`Controller`]: the whole ToMPC controller as one component at the plant rate. Call
//! [`Controller::tick`] with the measured `(t, q, q̇)` at every plant step (1 kHz) and apply
//! the torque it returns: it hands states to the [`MpcController`] on its schedule, follows the
//! newest plan with the PD law (34), holds with gravity compensation when a call is refused,
//! clamps to the torque limits and keeps the per-call reports and run statistics. Our simulated
//! plant ([`crate::run_closed_loop`]), `tompc control` and any other plant use this one object.
//!
//! The MPC runs in the tick ([`Execution::Synchronous`], the paper's tables, with an optional
//! [`Latency`] model on simulated time) or in a worker thread ([`Execution::Realtime`]), where
//! a tick never waits for a solve: states and plans cross through two lock-free single-slot
//! exchanges, and a plan is followed where it is now (indexed by `t − plan_t`).

mod engine;
mod predict;
mod tick;
mod types;
mod worker;

pub use types::{
    CallReport, CallStatus, Command, ControllerError, ControllerSettings, ControllerStats,
    Deadline, Execution, Latency,
};

use crate::controller::MpcController;
use engine::Engine;
use predict::{LatencyEstimate, Predictor, PredictorSetup};
use std::sync::{Arc, Mutex};
use tick::TickSide;
use tompc_multibody::{Obstacle, Se3};
use tompc_robot::RobotError;
use worker::{CallSums, Worker};

/// The controller at the plant rate (see the module docs).
pub struct Controller {
    settings: ControllerSettings,
    tick: TickSide,
    engine: Engine,
    sums: Arc<Mutex<CallSums>>,
    obstacles: Vec<Obstacle>,
}

impl Controller {
    /// Wraps `mpc`; the first tick plans from its state. In real-time execution this starts
    /// the worker thread, which the controller joins when it is dropped.
    pub fn new(mpc: MpcController, settings: ControllerSettings) -> Result<Self, ControllerError> {
        settings.validate()?;
        let tp = mpc.problem();
        let task = &tp.config.task;
        let (kp, kd) = (task.pd.kp.clone(), task.pd.kd.clone());
        let tau_max = tp.limits.tau_max.clone();
        let obstacles = tp.scene.obstacles.clone();
        let initial_latency = match (settings.execution, settings.latency) {
            (types::Execution::Synchronous, Latency::Fixed(s)) => s,
            _ => 0.0,
        };
        let latency = LatencyEstimate::new(initial_latency);
        let tick = TickSide::new(tp, &settings, latency.clone());
        let predictor = Predictor::new(PredictorSetup {
            model: tp.model.clone(),
            horizon: task.horizon,
            knot_dt: task.dt,
            pd_mode: settings.pd_mode,
            kp,
            kd,
            tau_max,
            plant_dt: settings.plant_dt,
        });
        let sums = Arc::new(Mutex::new(CallSums::default()));
        let worker = Worker {
            deadline_s: settings.deadline_s(task.dt),
            compensation: settings.latency_compensation,
            predictor,
            latency,
            sums: sums.clone(),
            broken: false,
            last_plan_t: f64::NEG_INFINITY,
            mpc,
        };
        let engine = Engine::new(worker, &settings)?;
        Ok(Self {
            settings,
            tick,
            engine,
            sums,
            obstacles,
        })
    }

    /// The MPC inside (problem, plan, reference, solver log); in real-time execution it
    /// belongs to the worker thread.
    pub fn mpc(&self) -> Result<&MpcController, ControllerError> {
        self.engine
            .mpc()
            .ok_or(ControllerError::InWorker("reading the MPC"))
    }

    /// The MPC inside, mutable (e.g. to change its reference between ticks); in real-time
    /// execution it belongs to the worker thread.
    pub fn mpc_mut(&mut self) -> Result<&mut MpcController, ControllerError> {
        self.engine
            .mpc_mut()
            .ok_or(ControllerError::InWorker("changing the MPC"))
    }

    /// The settings.
    pub fn settings(&self) -> &ControllerSettings {
        &self.settings
    }

    /// Joints.
    pub fn nv(&self) -> usize {
        self.tick.nv()
    }

    /// The scene's obstacles as they were when the controller was built.
    pub fn obstacles(&self) -> &[Obstacle] {
        &self.obstacles
    }

    /// True if a tick at time `t` may start an MPC call (synchronous: the grid k · mpc_period;
    /// a late tick calls once and the grid resumes after it; real time: always, the worker
    /// takes the newest state when it is due).
    pub fn mpc_due(&self, t: f64) -> bool {
        self.engine.due(t)
    }

    /// Hands the obstacles' poses (scene order) to the next MPC call if the tick at `t` may
    /// make one. Call it before [`Controller::tick`].
    pub fn place_obstacles(
        &mut self,
        t: f64,
        poses: impl IntoIterator<Item = Se3>,
    ) -> Result<(), RobotError> {
        if !self.mpc_due(t) {
            return Ok(());
        }
        self.engine.stage_obstacles(poses, self.obstacles.len())
    }

    /// One plant step: the command for the measured state `(q, v)` at time `t`. On `Err` the
    /// input was not used: apply [`Controller::hold`] instead.
    pub fn tick(&mut self, t: f64, q: &[f64], v: &[f64]) -> Result<&Command, ControllerError> {
        self.tick.accept(t, q, v)?;
        self.engine.exchange(t, &mut self.tick)?;
        self.tick.command(t, q, v)
    }

    /// The command for a tick whose input was refused: gravity compensation at the last
    /// accepted q (the start state before any), no PD (the state is not known).
    pub fn hold(&mut self) -> Result<&Command, ControllerError> {
        self.tick.hold()
    }

    /// The statistics so far.
    pub fn stats(&self) -> ControllerStats {
        let calls = self.sums.lock().map(|s| s.clone()).unwrap_or_default();
        self.tick.stats(&calls)
    }

    /// Stops the MPC worker (real-time execution) and waits for it; reports a worker that
    /// ended by a panic. Dropping the controller does the same, silently.
    pub fn shutdown(&mut self) -> Result<(), ControllerError> {
        self.engine.shutdown()
    }
}
