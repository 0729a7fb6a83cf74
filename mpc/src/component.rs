//! [`Controller`]: the whole ToMPC controller as one component at the plant rate. Call
//! [`Controller::tick`] with the measured `(t, q, q̇)` at every plant step (1 kHz) and apply
//! the torque it returns: it runs the [`MpcController`] on its own schedule, follows the plan
//! with the PD law (34), holds with gravity compensation when a call is refused, clamps to the
//! torque limits and keeps the per-call reports and run statistics. Our simulated plant
//! ([`crate::run_closed_loop`]), `tompc control` and any other plant use this one object.

use crate::controller::MpcController;
use crate::pd::{pd_torque, PdMode, PlanFollower};
use serde::Serialize;
use tompc_admm::{AdmmStatus, AdmmTiming};
use tompc_multibody::Se3;
use tompc_robot::RobotError;

/// How the controller runs at the plant rate.
#[derive(Debug, Clone, PartialEq)]
pub struct ControllerSettings {
    /// Time between MPC calls [s] (the paper: the MPC step Δt).
    pub mpc_period: f64,
    /// How the PD targets follow the plan.
    pub pd_mode: PdMode,
    /// Cut-off [Hz] of a first-order low-pass on the measured joint velocities that the MPC
    /// plans from; `None` gives it the raw measurement. The PD law always reads the raw one.
    pub mpc_velocity_filter_hz: Option<f64>,
}

impl Default for ControllerSettings {
    fn default() -> Self {
        Self {
            mpc_period: 0.05,
            pd_mode: PdMode::Interpolate,
            mpc_velocity_filter_hz: None,
        }
    }
}

/// How one MPC call ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum CallStatus {
    /// ADMM: the plan is certified (KKT); FDDP-barrier: the solver converged.
    Converged,
    /// ADMM: the plan holds the constraints to tolerance, stationarity not certified.
    QpConverged,
    /// The iteration budget ran out (FDDP-barrier: also a stalled line search).
    MaxIterations,
    /// The wall-clock deadline passed.
    Deadline,
    /// The call produced no plan (see [`CallReport::error`]); the controller holds.
    Refused,
}

impl CallStatus {
    /// True if the plan met the solver's tolerances.
    pub fn is_converged(self) -> bool {
        matches!(self, CallStatus::Converged | CallStatus::QpConverged)
    }
}

/// What one MPC call did.
#[derive(Debug, Clone, Serialize)]
pub struct CallReport {
    /// How it ended.
    pub status: CallStatus,
    /// Why it was refused (`status == Refused`).
    pub error: Option<String>,
    /// ADMM (or FDDP) iterations.
    pub iterations: usize,
    /// Linearisations (ADMM linearized mode).
    pub linearizations: usize,
    /// ADMM primal residual at the end (0 for the barrier variant).
    pub primal_residual: f64,
    /// Largest violation by the plan of the constraints its call imposed (converged calls).
    pub plan_violation: Option<f64>,
    /// Wall-clock time of the call [s].
    pub solve_time_s: f64,
    /// ξ of the call (1 when no obstacle is near).
    pub xi: f64,
    /// Where the ADMM's time went.
    pub timing: AdmmTiming,
}

/// One plant step's command. Buffers are kept by the controller: reading it allocates nothing.
#[derive(Debug, Clone)]
pub struct Command {
    /// Time of the state it answers [s].
    pub t: f64,
    /// Torque to apply τ_des of (34), clamped to ±τ_max [N·m].
    pub tau: Vec<f64>,
    /// Its feed-forward share τ_mpc (g(q) while holding) [N·m].
    pub tau_mpc: Vec<f64>,
    /// Its PD share [N·m].
    pub tau_pd: Vec<f64>,
    /// PD target q_des [rad].
    pub q_des: Vec<f64>,
    /// PD target q̇_des [rad/s].
    pub v_des: Vec<f64>,
    /// True while holding a position after a refused call (or for a bad input).
    pub holding: bool,
    /// The report of the MPC call made at this tick, if one was due.
    pub report: Option<CallReport>,
}

/// Figures of the controller over its life (the first call is the cold one; "warm" figures
/// exclude it).
#[derive(Debug, Clone, Default, Serialize)]
pub struct ControllerStats {
    /// Plant steps served.
    pub ticks: usize,
    /// Inputs rejected by [`Controller::tick`] (bad length, NaN, time not after the last).
    pub rejected_inputs: usize,
    /// MPC calls made.
    pub mpc_calls: usize,
    /// Calls refused (no plan; the controller held position with gravity compensation).
    pub refused_calls: usize,
    /// The first refusal's message.
    pub first_error: Option<String>,
    /// Wall-clock time of the first, cold-started call [s].
    pub first_solve_time_s: f64,
    /// Mean wall-clock time of the warm calls [s].
    pub avg_solve_time_s: f64,
    /// Largest wall-clock time of a warm call [s].
    pub max_solve_time_s: f64,
    /// 99th percentile of the warm calls' wall-clock time [s].
    pub p99_solve_time_s: f64,
    /// Mean iterations per warm call.
    pub avg_iterations: f64,
    /// Most iterations in one warm call.
    pub max_iterations_per_call: usize,
    /// Warm calls that did not converge (capped by the iteration budget or the deadline).
    pub capped_calls: usize,
    /// Largest violation of its own constraints by a plan whose call converged.
    pub max_converged_plan_violation: f64,
    /// Mean time split of a warm ADMM call [s].
    pub avg_timing: AdmmTiming,
    /// Mean of |τ_mpc,2| / (|τ_mpc,2| + |τ_pd,2|) for joint 2 (paper Fig. 7).
    pub feedforward_share_joint2: f64,
    /// Plant steps at which each joint's command was clamped to its torque limit.
    pub torque_clamps: Vec<usize>,
}

/// Why [`Controller::tick`] refused an input (the caller applies [`Controller::hold`]).
#[derive(Debug, thiserror::Error)]
pub enum ControllerError {
    /// The measurement is malformed: wrong length, NaN/∞, or a time not after the last tick.
    #[error("bad input: {0}")]
    BadInput(String),
    /// Bad settings.
    #[error("invalid controller settings: {0}")]
    Settings(String),
    /// A model query failed.
    #[error(transparent)]
    Model(#[from] RobotError),
}

/// The controller at the plant rate (see the module docs).
pub struct Controller {
    mpc: MpcController,
    settings: ControllerSettings,
    follower: PlanFollower,
    nv: usize,
    /// The MPC's start state: measured q, q̇ through the optional low-pass.
    x_mpc: Vec<f64>,
    /// Index of the next MPC call on the grid k · mpc_period.
    next_call: u64,
    last_t: Option<f64>,
    /// Last accepted q (the hold of a bad input) and its gravity torque.
    last_q: Vec<f64>,
    hold: Option<Vec<f64>>,
    command: Command,
    kp: Vec<f64>,
    kd: Vec<f64>,
    tau_max: Vec<f64>,
    sums: Sums,
}

/// Running sums behind [`ControllerStats`].
#[derive(Default)]
struct Sums {
    stats: ControllerStats,
    solve: f64,
    iterations: usize,
    warm: usize,
    warm_times: Vec<f64>,
    timing: AdmmTiming,
    share: f64,
    share_n: usize,
}

impl Controller {
    /// Wraps `mpc`; the first tick plans from its state.
    pub fn new(mpc: MpcController, settings: ControllerSettings) -> Result<Self, ControllerError> {
        if !(settings.mpc_period.is_finite() && settings.mpc_period > 0.0) {
            return Err(ControllerError::Settings(format!(
                "mpc_period must be positive and finite, got {}",
                settings.mpc_period
            )));
        }
        if let Some(hz) = settings.mpc_velocity_filter_hz {
            if !(hz.is_finite() && hz > 0.0) {
                return Err(ControllerError::Settings(format!(
                    "mpc_velocity_filter_hz must be positive and finite, got {hz}"
                )));
            }
        }
        let tp = mpc.problem();
        let nv = tp.nv();
        let task = &tp.config.task;
        let follower = PlanFollower::new(nv, task.horizon, task.dt, settings.pd_mode);
        let tau_max = tp.limits.tau_max.clone();
        let (kp, kd) = (task.pd.kp.clone(), task.pd.kd.clone());
        let last_q = tp.problem.x0()[..nv].to_vec();
        let vector = vec![0.0; nv];
        Ok(Self {
            mpc,
            settings,
            follower,
            nv,
            x_mpc: vec![0.0; 2 * nv],
            next_call: 0,
            last_t: None,
            last_q,
            hold: None,
            command: Command {
                t: 0.0,
                tau: vector.clone(),
                tau_mpc: vector.clone(),
                tau_pd: vector.clone(),
                q_des: vector.clone(),
                v_des: vector,
                holding: false,
                report: None,
            },
            kp,
            kd,
            tau_max,
            sums: Sums {
                stats: ControllerStats {
                    torque_clamps: vec![0; nv],
                    ..Default::default()
                },
                ..Default::default()
            },
        })
    }

    /// The MPC inside (problem, plan, reference, solver log).
    pub fn mpc(&self) -> &MpcController {
        &self.mpc
    }

    /// The MPC inside, mutable (e.g. to move obstacles with
    /// [`tompc_problems::panda::TompcProblem::set_obstacle_pose`] before a call).
    pub fn mpc_mut(&mut self) -> &mut MpcController {
        &mut self.mpc
    }

    /// The settings.
    pub fn settings(&self) -> &ControllerSettings {
        &self.settings
    }

    /// Joints.
    pub fn nv(&self) -> usize {
        self.nv
    }

    /// True if a tick at time `t` calls the MPC (the grid k · mpc_period; a late tick calls
    /// once and the grid resumes after it).
    pub fn mpc_due(&self, t: f64) -> bool {
        t + self.grid_tolerance() >= self.next_call as f64 * self.settings.mpc_period
    }

    /// Moves the MPC's obstacles to `poses` (scene order) if the tick at `t` calls the MPC:
    /// only the calls read them. Call it before [`Controller::tick`].
    pub fn place_obstacles(
        &mut self,
        t: f64,
        poses: impl IntoIterator<Item = Se3>,
    ) -> Result<(), RobotError> {
        if !self.mpc_due(t) {
            return Ok(());
        }
        let problem = self.mpc.problem_mut();
        for (k, pose) in poses.into_iter().enumerate() {
            problem.set_obstacle_pose(k, pose)?;
        }
        Ok(())
    }

    fn grid_tolerance(&self) -> f64 {
        1e-6 * self.settings.mpc_period
    }

    /// One plant step: the command for the measured state `(q, v)` at time `t`. On `Err` the
    /// input was not used: apply [`Controller::hold`] instead.
    pub fn tick(&mut self, t: f64, q: &[f64], v: &[f64]) -> Result<&Command, ControllerError> {
        if let Err(e) = self.check_input(t, q, v) {
            self.sums.stats.rejected_inputs += 1;
            return Err(e);
        }
        let nv = self.nv;
        self.x_mpc[..nv].copy_from_slice(q);
        match (self.settings.mpc_velocity_filter_hz, self.last_t) {
            (Some(hz), Some(last)) => {
                let a = 1.0 - (-std::f64::consts::TAU * hz * (t - last)).exp();
                for (f, v) in self.x_mpc[nv..].iter_mut().zip(v) {
                    *f += a * (v - *f);
                }
            }
            _ => self.x_mpc[nv..].copy_from_slice(v),
        }
        self.sums.stats.ticks += 1;
        self.command.report = None;
        if self.mpc_due(t) {
            self.next_call =
                ((t + self.grid_tolerance()) / self.settings.mpc_period).floor() as u64 + 1;
            let report = self.call_mpc(t, q);
            self.command.report = Some(report);
        }
        self.compute_command(t, q, v)?;
        self.last_t = Some(t);
        self.last_q.copy_from_slice(q);
        Ok(&self.command)
    }

    /// The command for a tick whose input was refused: gravity compensation at the last
    /// accepted q (the start state before any), no PD (the state is not known).
    pub fn hold(&mut self) -> Result<&Command, ControllerError> {
        let g = self.mpc.problem_mut().gravity(&self.last_q)?;
        let c = &mut self.command;
        c.t = self.last_t.unwrap_or(0.0);
        c.tau_mpc.copy_from_slice(&g[..self.nv]);
        for ((tau, g), limit) in c.tau.iter_mut().zip(g).zip(&self.tau_max) {
            *tau = g.clamp(-limit, *limit);
        }
        c.tau_pd.fill(0.0);
        c.q_des.copy_from_slice(&self.last_q);
        c.v_des.fill(0.0);
        c.holding = true;
        c.report = None;
        Ok(&self.command)
    }

    /// The statistics so far.
    pub fn stats(&self) -> ControllerStats {
        let s = &self.sums;
        let mut out = s.stats.clone();
        let warm = s.warm.max(1) as f64;
        out.avg_solve_time_s = s.solve / warm;
        out.avg_iterations = s.iterations as f64 / warm;
        out.avg_timing = s.timing.scaled(1.0 / warm);
        out.feedforward_share_joint2 = s.share / s.share_n.max(1) as f64;
        let mut times = s.warm_times.clone();
        times.sort_by(f64::total_cmp);
        if let Some(last) = times.len().checked_sub(1) {
            let k = ((0.99 * times.len() as f64).ceil() as usize).saturating_sub(1);
            out.p99_solve_time_s = times[k.min(last)];
        }
        out
    }

    fn check_input(&self, t: f64, q: &[f64], v: &[f64]) -> Result<(), ControllerError> {
        let nv = self.nv;
        if q.len() != nv || v.len() != nv {
            return Err(ControllerError::BadInput(format!(
                "q and v need {nv} values each, got {} and {}",
                q.len(),
                v.len()
            )));
        }
        if let Some(i) = q.iter().chain(v).position(|x| !x.is_finite()) {
            let name = if i < nv { "q" } else { "v" };
            return Err(ControllerError::BadInput(format!(
                "{name}[{}] is not finite",
                i % nv
            )));
        }
        if !t.is_finite() {
            return Err(ControllerError::BadInput(format!("t = {t} is not finite")));
        }
        if let Some(last) = self.last_t {
            if t <= last {
                return Err(ControllerError::BadInput(format!(
                    "t = {t} is not after the last tick's t = {last}"
                )));
            }
        }
        Ok(())
    }

    /// Runs the MPC at time `t`, updates the follower or the hold, and records the call.
    fn call_mpc(&mut self, t: f64, q: &[f64]) -> CallReport {
        let sums = &mut self.sums;
        sums.stats.mpc_calls += 1;
        let first = sums.stats.mpc_calls == 1;
        match self.mpc.step(t, &self.x_mpc) {
            Ok(out) => {
                let plan = self.mpc.plan();
                self.follower.set_plan(t, &plan.xs, &plan.us);
                self.hold = None;
                let status = match out.admm_status {
                    Some(AdmmStatus::Converged) => CallStatus::Converged,
                    Some(AdmmStatus::QpConverged) => CallStatus::QpConverged,
                    Some(AdmmStatus::MaxIterations) => CallStatus::MaxIterations,
                    Some(AdmmStatus::Deadline) => CallStatus::Deadline,
                    None if out.converged => CallStatus::Converged,
                    None => CallStatus::MaxIterations,
                };
                let plan_violation = out.converged.then(|| self.mpc.plan_violation());
                let s = &mut sums.stats;
                if first {
                    s.first_solve_time_s = out.solve_time_s;
                } else {
                    sums.solve += out.solve_time_s;
                    sums.iterations += out.iterations;
                    sums.warm += 1;
                    sums.warm_times.push(out.solve_time_s);
                    sums.timing += out.timing;
                    s.max_solve_time_s = s.max_solve_time_s.max(out.solve_time_s);
                    s.max_iterations_per_call = s.max_iterations_per_call.max(out.iterations);
                    s.capped_calls += usize::from(!out.converged);
                }
                if let Some(v) = plan_violation {
                    s.max_converged_plan_violation = s.max_converged_plan_violation.max(v);
                }
                CallReport {
                    status,
                    error: None,
                    iterations: out.iterations,
                    linearizations: out.linearizations,
                    primal_residual: out.primal_residual,
                    plan_violation,
                    solve_time_s: out.solve_time_s,
                    xi: out.cycle.xi,
                    timing: out.timing,
                }
            }
            Err(e) => {
                let message = e.to_string();
                sums.stats.refused_calls += 1;
                sums.stats
                    .first_error
                    .get_or_insert_with(|| message.clone());
                if self.hold.is_none() {
                    self.hold = Some(q.to_vec());
                }
                refused(message)
            }
        }
    }

    /// τ_des of (34) from the plan, or the hold with gravity compensation.
    fn compute_command(&mut self, t: f64, q: &[f64], v: &[f64]) -> Result<(), ControllerError> {
        let c = &mut self.command;
        c.t = t;
        match &self.hold {
            None => {
                let (q_des, v_des, tau_ff) = self.follower.desired(t);
                c.q_des.copy_from_slice(q_des);
                c.v_des.copy_from_slice(v_des);
                c.tau_mpc.copy_from_slice(tau_ff);
                c.holding = false;
            }
            Some(q_hold) => {
                let g = self.mpc.problem_mut().gravity(q)?;
                c.q_des.copy_from_slice(q_hold);
                c.v_des.fill(0.0);
                c.tau_mpc.copy_from_slice(&g);
                c.holding = true;
            }
        }
        pd_torque(
            &self.kp,
            &self.kd,
            &c.q_des,
            &c.v_des,
            &c.tau_mpc,
            q,
            v,
            &self.tau_max,
            &mut c.tau,
            &mut c.tau_pd,
        );
        let stats = &mut self.sums.stats;
        for i in 0..self.nv {
            if (c.tau_mpc[i] + c.tau_pd[i]).abs() > self.tau_max[i] {
                stats.torque_clamps[i] += 1;
            }
        }
        if !c.holding && self.nv > 1 {
            let (a, b) = (c.tau_mpc[1].abs(), c.tau_pd[1].abs());
            if a + b > 1e-9 {
                self.sums.share += a / (a + b);
                self.sums.share_n += 1;
            }
        }
        Ok(())
    }
}

fn refused(message: String) -> CallReport {
    CallReport {
        status: CallStatus::Refused,
        error: Some(message),
        iterations: 0,
        linearizations: 0,
        primal_residual: f64::NAN,
        plan_violation: None,
        solve_time_s: 0.0,
        xi: f64::NAN,
        timing: AdmmTiming::default(),
    }
}
