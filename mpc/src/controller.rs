//! [`MpcController`]: one MPC cycle of paper Algorithm 1 per call.

use crate::reference::TaskReference;
use std::sync::Arc;
use std::time::Instant;
use tompc_admm::{Admm, AdmmStatus};
use tompc_core::qp::QpBackend;
use tompc_core::{DimensionError, ShootingSettings, ShootingSolver, Trajectory};
use tompc_ddp::Shooting;
use tompc_multibody::{Model, Obstacle, Se3};
use tompc_problems::panda::{CycleInfo, TompcConfig, TompcProblem, Variant};
use tompc_robot::RobotError;

/// Why a cycle produced no command. The caller keeps the robot safe (e.g. holds position with
/// gravity compensation, as [`crate`]'s closed loop does) and reports.
#[derive(Debug, thiserror::Error)]
pub enum MpcError {
    /// The measured state has the wrong length or a NaN/∞.
    #[error("measured state rejected: {0}")]
    BadState(String),
    /// A link already penetrates an obstacle at the measured state: no plan can start there.
    #[error("pair {pair} is in collision at the measured state (distance {distance:.4} m)")]
    InCollision {
        /// The pair index in the scene.
        pair: usize,
        /// Its (negative) distance (m).
        distance: f64,
    },
    /// The solver could not be built from the config.
    #[error("building the solver: {0}")]
    Build(#[from] tompc_problems::config::ConfigError),
    /// The ADMM failed (diverged, NaN in the model, a QP backend error...).
    #[error("ADMM failed: {0}")]
    Admm(#[from] tompc_admm::AdmmError),
    /// The FDDP-barrier's shooting solver failed.
    #[error("shooting solver failed: {0}")]
    Shooting(#[from] tompc_core::SolveError),
    /// The solver returned a plan with NaN or ∞.
    #[error("solver failed: the plan is not finite")]
    NonFinitePlan,
    /// Building or updating the problem failed.
    #[error(transparent)]
    Problem(#[from] RobotError),
}

/// One cycle's command and report.
#[derive(Debug, Clone)]
pub struct MpcOutput {
    /// `q_des` = q of the plan's knot 1.
    pub q_des: Vec<f64>,
    /// `q̇_des` = q̇ of the plan's knot 1.
    pub qd_des: Vec<f64>,
    /// `τ_mpc` = u₀.
    pub tau_mpc: Vec<f64>,
    /// Wall-clock time of the whole cycle, update and solve (s).
    pub solve_time_s: f64,
    /// ADMM iterations (or FDDP iterations for the barrier variant).
    pub iterations: usize,
    /// ADMM primal residual ‖Gy − z‖∞ at the end (0 for the barrier variant).
    pub primal_residual: f64,
    /// True if the solver met its tolerances (ADMM: `Converged` or `QpConverged`, the plan
    /// holds the constraints to tolerance) or converged (FDDP).
    pub converged: bool,
    /// The ADMM's own status (`None` for the barrier variant).
    pub admm_status: Option<AdmmStatus>,
    /// True if the solve stopped at its wall-clock deadline (either variant).
    pub deadline_reached: bool,
    /// Linearisations of the ADMM's linearized mode (0 otherwise).
    pub linearizations: usize,
    /// Where the ADMM's time went (zeros for the barrier variant).
    pub timing: tompc_admm::AdmmTiming,
    /// What the update at the measured state found.
    pub cycle: CycleInfo,
}

enum Solver {
    Admm(Box<Admm<Shooting, Box<dyn QpBackend>>>),
    /// The FDDP-barrier baseline: the solver alone, constraints as costs.
    FddpBarrier(Box<Shooting>),
}

/// The MPC controller: problem, solver, warm start and reference.
pub struct MpcController {
    problem: TompcProblem,
    solver: Solver,
    plan: Trajectory,
    last_time: Option<f64>,
    reference: Box<dyn TaskReference>,
    /// Largest |q| (rad) and |q̇| (rad/s) accepted as a measurement.
    state_limits: (f64, f64),
}

/// Default plausibility limits of a measured state: |q| ≤ 100 rad, |q̇| ≤ 100 rad/s (no arm
/// turns a joint 16 times or at 955 rpm; larger values are sensor or unit errors).
pub const DEFAULT_STATE_LIMITS: (f64, f64) = (100.0, 100.0);

impl MpcController {
    /// Builds the controller for `config` and the obstacles, starting at `x0`.
    pub fn new(
        model: Arc<Model>,
        config: &TompcConfig,
        obstacles: Vec<Obstacle>,
        reference: Box<dyn TaskReference>,
        x0: &[f64],
    ) -> Result<Self, MpcError> {
        check_state(x0, 2 * model.nv())?;
        let problem = TompcProblem::new(model, config, obstacles, x0)?;
        let solver = if config.task.variant.uses_admm() {
            let admm = config.solver.build(&problem.problem)?;
            Solver::Admm(Box::new(admm))
        } else {
            let settings = ShootingSettings {
                max_iterations: config.task.barrier_iterations,
                ..config.solver.shooting_settings
            };
            Solver::FddpBarrier(Box::new(Shooting::new(config.solver.shooting, settings)))
        };
        let nv = problem.nv();
        Ok(Self {
            plan: Trajectory::constant(x0, &vec![0.0; nv], config.task.horizon),
            problem,
            solver,
            last_time: None,
            reference,
            state_limits: DEFAULT_STATE_LIMITS,
        })
    }

    /// Changes the plausibility limits of measured states (|q| ≤ `max_abs_position` rad,
    /// |q̇| ≤ `max_abs_velocity` rad/s; both positive, ∞ turns the check off).
    pub fn set_state_limits(
        &mut self,
        max_abs_position: f64,
        max_abs_velocity: f64,
    ) -> Result<(), MpcError> {
        if !(max_abs_position > 0.0 && max_abs_velocity > 0.0) {
            return Err(MpcError::BadState(format!(
                "state limits must be positive, got {max_abs_position} and {max_abs_velocity}"
            )));
        }
        self.state_limits = (max_abs_position, max_abs_velocity);
        Ok(())
    }

    /// The problem (read its scene, limits, config).
    pub fn problem(&self) -> &TompcProblem {
        &self.problem
    }

    /// The problem, mutable (e.g. to move obstacles with [`TompcProblem::set_obstacle_pose`]).
    pub fn problem_mut(&mut self) -> &mut TompcProblem {
        &mut self.problem
    }

    /// The last plan (x₀…x_T, u₀…u_{T−1}).
    pub fn plan(&self) -> &Trajectory {
        &self.plan
    }

    /// The ADMM log of the last solve (empty for the barrier variant).
    pub fn admm_log(&self) -> &[tompc_admm::AdmmIteration] {
        match &self.solver {
            Solver::Admm(a) => a.log(),
            Solver::FddpBarrier(_) => &[],
        }
    }

    /// Largest violation by the last plan of the constraints the last cycle imposed (the
    /// knot sets of (25c)-(25e), linearised distances included; torques in units of τ_max).
    /// 0 for the barrier variant, which has none.
    pub fn plan_violation(&mut self) -> f64 {
        match &self.solver {
            Solver::Admm(_) => self.problem.problem.constraint_violation(&self.plan),
            Solver::FddpBarrier(_) => 0.0,
        }
    }

    /// The variant this controller runs.
    pub fn variant(&self) -> Variant {
        self.problem.config.task.variant
    }

    /// The task reference.
    pub fn reference(&self) -> &dyn TaskReference {
        self.reference.as_ref()
    }

    /// Replaces the task reference.
    pub fn set_reference(&mut self, reference: Box<dyn TaskReference>) {
        self.reference = reference;
    }

    /// One cycle at time `t` from the measured state `x`: shift the warm start by the knots
    /// elapsed since the last call, update references, distances, ξ, ℓ_rep and the linearised
    /// constraints at `x`, solve, and return the command.
    pub fn step(&mut self, t: f64, x: &[f64]) -> Result<MpcOutput, MpcError> {
        self.step_within(t, x, None)
    }

    /// [`MpcController::step`] with a wall-clock budget (s) for this call's solve (ADMM:
    /// the call ends with status `Deadline` once it is spent; `None` keeps the solver's own
    /// deadline). The first, cold-started call always runs under the solver's own.
    pub fn step_within(
        &mut self,
        t: f64,
        x: &[f64],
        deadline_s: Option<f64>,
    ) -> Result<MpcOutput, MpcError> {
        let start = Instant::now();
        let nv = self.problem.nv();
        self.check_call(t, x)?;
        self.shift_warm_start(t, x)?;
        let cycle = self.prepare_cycle(t, x)?;
        let first = self.last_time.is_none();
        let solve = self.solve(first, deadline_s.filter(|_| !first))?;
        if !self.plan.is_finite() {
            return Err(MpcError::NonFinitePlan);
        }
        self.last_time = Some(t);
        Ok(MpcOutput {
            q_des: self.plan.xs[1][..nv].to_vec(),
            qd_des: self.plan.xs[1][nv..].to_vec(),
            tau_mpc: self.plan.us[0].clone(),
            solve_time_s: start.elapsed().as_secs_f64(),
            iterations: solve.iterations,
            primal_residual: solve.primal_residual,
            converged: solve.converged,
            admm_status: solve.admm_status,
            deadline_reached: solve.deadline_reached,
            linearizations: solve.linearizations,
            timing: solve.timing,
            cycle,
        })
    }

    /// Refuses a state of the wrong length, NaN/∞, outside the state limits, or a time before
    /// the last call's.
    fn check_call(&self, t: f64, x: &[f64]) -> Result<(), MpcError> {
        let nv = self.problem.nv();
        check_state(x, 2 * nv)?;
        if !(t.is_finite() && t >= 0.0) {
            return Err(MpcError::BadState(format!(
                "time t = {t} must be finite and ≥ 0"
            )));
        }
        if let Some(last) = self.last_time {
            if t < last {
                return Err(MpcError::BadState(format!(
                    "time t = {t} is before the last call's {last}"
                )));
            }
        }
        let (max_q, max_qd) = self.state_limits;
        if let Some(i) = (0..nv).find(|&i| x[i].abs() > max_q) {
            return Err(MpcError::BadState(format!(
                "q[{i}] = {} rad is outside ±{max_q} rad (set_state_limits to change)",
                x[i]
            )));
        }
        if let Some(i) = (0..nv).find(|&i| x[nv + i].abs() > max_qd) {
            return Err(MpcError::BadState(format!(
                "q̇[{i}] = {} rad/s is outside ±{max_qd} rad/s (set_state_limits to change)",
                x[nv + i]
            )));
        }
        Ok(())
    }

    /// The warm start: gravity compensation at x on the first call, else the last plan (and
    /// the ADMM's z and duals) shifted by the knots elapsed; x₀ = x.
    fn shift_warm_start(&mut self, t: f64, x: &[f64]) -> Result<(), MpcError> {
        let nv = self.problem.nv();
        let (horizon, dt) = (
            self.problem.config.task.horizon,
            self.problem.config.task.dt,
        );
        match self.last_time {
            None => {
                let g = self.problem.gravity(&x[..nv])?;
                self.plan = Trajectory::constant(x, &g, horizon);
            }
            Some(last) => {
                let shifts = ((t - last) / dt).round().max(0.0) as usize;
                for _ in 0..shifts.min(horizon) {
                    self.plan.shift();
                    if let Solver::Admm(admm) = &mut self.solver {
                        admm.shift_warm_start();
                    }
                }
            }
        }
        self.plan.xs[0].copy_from_slice(x);
        self.problem.problem.set_x0(x).map_err(RobotError::from)?;
        Ok(())
    }

    /// The references of every knot at t + kΔt and the cycle's update at the measured state
    /// (distances, ξ, ℓ_rep, the ADMM's distance rows); refuses a state already in collision.
    fn prepare_cycle(&mut self, t: f64, x: &[f64]) -> Result<CycleInfo, MpcError> {
        let reference = &self.reference;
        self.problem
            .set_references(t, &|tk: f64| -> Se3 { reference.pose(tk) }, &|tk: f64| {
                reference.force(tk)
            })?;
        let plan = match &self.solver {
            Solver::Admm(_) => Some(self.plan.xs.as_slice()),
            Solver::FddpBarrier(_) => None,
        };
        let cycle = self.problem.update_cycle(x, plan)?;
        if cycle.min_distance < 0.0 {
            let (pair, distance) = self
                .problem
                .scene
                .results
                .iter()
                .enumerate()
                .map(|(k, r)| (k, r.distance))
                .fold((0, f64::INFINITY), |a, b| if b.1 < a.1 { b } else { a });
            return Err(MpcError::InCollision { pair, distance });
        }
        Ok(cycle)
    }

    /// One solve from the warm start; the `first` (cold) call gets the larger budget, a warm
    /// one the `deadline_s` if given.
    fn solve(&mut self, first: bool, deadline_s: Option<f64>) -> Result<SolveFigures, MpcError> {
        let budget = self.problem.config.task.first_call_iterations;
        let linearizations_budget = self.problem.config.task.first_call_linearizations;
        match &mut self.solver {
            Solver::Admm(admm) => {
                let mut options = *admm.settings();
                options.deadline_ms = tighter_deadline_ms(options.deadline_ms, deadline_s);
                if first {
                    options.max_iterations = budget.max(options.max_iterations);
                    options.max_linearizations =
                        linearizations_budget.max(options.max_linearizations);
                    // the cold call solves on (re-linearises until its budget or the
                    // certificate) instead of stopping at its first feasible QP: the warm
                    // calls then start from a settled plan
                    options.real_time_iteration = false;
                }
                let report =
                    admm.solve_with(&mut self.problem.problem, &mut self.plan, &options)?;
                Ok(SolveFigures {
                    iterations: report.iterations,
                    primal_residual: report.primal_residual,
                    converged: report.status.is_feasible(),
                    deadline_reached: report.status == AdmmStatus::Deadline,
                    admm_status: Some(report.status),
                    linearizations: report.linearizations,
                    timing: report.timing,
                })
            }
            Solver::FddpBarrier(fddp) => {
                let mut options = *fddp.settings();
                if first {
                    options.max_iterations = budget.max(options.max_iterations);
                }
                options.deadline_ms = tighter_deadline_ms(options.deadline_ms, deadline_s);
                let report = fddp.solve_with(
                    &mut self.problem.problem,
                    None,
                    &mut self.plan,
                    &options,
                    &mut (),
                )?;
                Ok(SolveFigures {
                    iterations: report.iterations,
                    primal_residual: 0.0,
                    converged: report.status == tompc_core::SolveStatus::Converged,
                    deadline_reached: report.status == tompc_core::SolveStatus::Deadline,
                    admm_status: None,
                    linearizations: 0,
                    timing: tompc_admm::AdmmTiming::default(),
                })
            }
        }
    }
}

/// What one solve of a cycle reports (into [`MpcOutput`]).
struct SolveFigures {
    iterations: usize,
    primal_residual: f64,
    converged: bool,
    deadline_reached: bool,
    admm_status: Option<AdmmStatus>,
    linearizations: usize,
    timing: tompc_admm::AdmmTiming,
}

/// The tighter of a solver's own deadline (ms) and a call's budget (s).
fn tighter_deadline_ms(own_ms: Option<f64>, call_s: Option<f64>) -> Option<f64> {
    match (own_ms, call_s) {
        (Some(own), Some(call)) => Some(own.min(call * 1e3)),
        (own, call) => own.or(call.map(|s| s * 1e3)),
    }
}

fn check_state(x: &[f64], n: usize) -> Result<(), MpcError> {
    DimensionError::check(|| "x", n, x.len()).map_err(|e| MpcError::BadState(e.to_string()))?;
    if let Some(i) = x.iter().position(|v| !v.is_finite()) {
        return Err(MpcError::BadState(format!("entry {i} is {}", x[i])));
    }
    Ok(())
}
