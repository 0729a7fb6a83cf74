//! The `summary.json` row of a finished run ([`RunSummaryRecord`]), from its log and setup.

use super::run::RunSetup;
use super::smoothness;
use super::spec::{ControllerKind, ScenarioFile, TaskSpec};
use serde::Serialize;
use tompc_mpc::RunLog;
use tompc_problems::panda::Variant;

/// One row of `summary.json`.
#[derive(Debug, Clone, Serialize)]
pub struct RunSummaryRecord {
    /// Scenario name.
    pub scenario: String,
    /// Run label.
    pub label: String,
    /// `fddp-barrier` | `oampc` | `tompc` | `id`.
    pub method: String,
    /// Horizon T (None for `id`).
    pub horizon: Option<usize>,
    /// σ of the barrier (FDDP-barrier only).
    pub sigma: Option<f64>,
    /// ADMM ρ (ADMM variants only).
    pub rho: Option<f64>,
    /// ADMM scheme, `linearized` or `paper` (ADMM variants only).
    pub admm_mode: Option<String>,
    /// ω of the force reference (force scenarios).
    pub frequency: Option<f64>,
    /// Smallest true distance over the run (m; None without obstacles).
    pub min_distance_m: Option<f64>,
    /// Largest controller wall-clock time per call (s).
    pub max_solve_time_s: f64,
    /// Mean controller wall-clock time per call (s).
    pub avg_solve_time_s: f64,
    /// 99th percentile of the warm calls' wall-clock time (s).
    pub p99_solve_time_s: f64,
    /// Wall-clock time of the first (cold) call (s).
    pub first_solve_time_s: f64,
    /// Mean solver iterations per warm call (ADMM: inner iterations).
    pub avg_iterations: f64,
    /// Most solver iterations in one warm call.
    pub max_iterations_per_call: usize,
    /// Warm calls that did not report convergence.
    pub capped_calls: usize,
    /// Largest violation of its own (linearised) constraints by a plan whose call reported
    /// convergence.
    pub max_converged_plan_violation: f64,
    /// Mean time split of a warm ADMM call (s; ADMM variants only).
    pub avg_timing: Option<tompc_admm::SolveTiming>,
    /// Mean tool position error in the motion-controlled directions (m).
    pub position_error_mean_m: f64,
    /// RMS of it (m).
    pub position_error_rms_m: f64,
    /// Mean |force error| in the force-controlled directions (N).
    pub force_error_mean_n: Option<f64>,
    /// RMS force error (N).
    pub force_error_rms_n: Option<f64>,
    /// Largest violation of d ≥ d_th1 and the joint/velocity limits.
    pub max_constraint_violation: f64,
    /// Marker points reached (wipe scenario).
    pub markers_reached: Option<usize>,
    /// Marker points in all (wipe scenario).
    pub markers_total: Option<usize>,
    /// Controller calls.
    pub mpc_calls: usize,
    /// Calls that failed (the loop held position).
    pub solver_errors: usize,
    /// The first failure's message, if any.
    pub first_error: Option<String>,
    /// Mean |τ_mpc,2| / (|τ_mpc,2| + |τ_pd,2|) (MPC runs).
    pub feedforward_share_joint2: Option<f64>,
    /// Total variation of the measured normal force per second (N/s; force scenarios):
    /// `Σ|f_{k+1} − f_k| / duration` over the logged samples; lower is smoother.
    pub force_total_variation_n_per_s: Option<f64>,
    /// High-frequency RMS of the measured normal force (N; force scenarios): RMS of the
    /// force minus its local quadratic fit over 0.2 s (`smoothness::roughness`).
    pub force_roughness_n: Option<f64>,
    /// Tool position error at the end (m).
    pub final_position_error_m: f64,
    /// Plant steps at which each joint's torque command was clamped to its limit (MPC runs).
    pub torque_clamps: Option<Vec<usize>>,
    /// Time between MPC calls (s; 0: as fast as possible; MPC runs).
    pub mpc_period_s: Option<f64>,
    /// When a plan takes effect: `none`, `measured` or a fixed delay in seconds (MPC runs).
    pub latency: Option<tompc_mpc::Latency>,
    /// Whether the MPC planned from the state predicted for that time (MPC runs).
    pub latency_compensation: Option<bool>,
    /// Mean plant time from a warm call's state to the tick its plan took effect (s).
    pub latency_mean_s: Option<f64>,
    /// Largest such latency (s).
    pub latency_max_s: Option<f64>,
    /// Mean age of the plan followed (s).
    pub plan_age_mean_s: Option<f64>,
    /// MPC calls per second of simulated time.
    pub mpc_rate_hz: Option<f64>,
    /// Warm calls that reached their deadline (their plans were not used).
    pub deadline_calls: Option<usize>,
    /// The scenario file's warnings (`key: why`): fields without effect and values that are
    /// legal but almost surely a mistake (`tompc_app::warnings`); empty for a clean file.
    pub warnings: Vec<String>,
}

/// What one run produced, before it is summarised.
pub(super) struct Outcome {
    pub log: RunLog,
    pub method: String,
    pub markers: Vec<(f64, f64, bool)>,
}

/// Total variation per second and high-frequency roughness of the logged normal force, for a
/// contact task (`None` otherwise).
fn force_smoothness(log: &RunLog, duration: f64, contact: bool) -> (Option<f64>, Option<f64>) {
    let normal_force: Vec<f64> = log.rows.iter().map(|r| r.force[2]).collect();
    let tv = contact.then(|| smoothness::total_variation_per_s(&normal_force, duration));
    let log_dt = match log.rows.as_slice() {
        [a, b, ..] => b.t - a.t,
        _ => 0.0,
    };
    let roughness = contact
        .then(|| smoothness::roughness(&normal_force, log_dt))
        .flatten();
    (tv, roughness)
}

/// The `summary.json` row of one run.
pub(super) fn summarize(
    file: &ScenarioFile,
    setup: &RunSetup,
    outcome: &Outcome,
    duration: f64,
) -> RunSummaryRecord {
    let (run, config) = (&setup.spec, &setup.config);
    let contact = matches!(file.task, TaskSpec::Force { .. } | TaskSpec::Wipe { .. });
    let (log, markers) = (&outcome.log, &outcome.markers);
    let s = &log.summary;
    let mpc_run = run.controller == ControllerKind::Mpc;
    let variant = config.task.variant;
    let (tv, roughness) = force_smoothness(log, duration, contact);
    RunSummaryRecord {
        scenario: file.header.name.clone(),
        label: run.label.clone(),
        method: outcome.method.clone(),
        horizon: mpc_run.then_some(config.task.horizon),
        sigma: (mpc_run && variant == Variant::FddpBarrier)
            .then_some(config.task.avoidance.barrier_sigma),
        rho: (mpc_run && variant.uses_admm()).then_some(config.solver.admm.rho),
        admm_mode: (mpc_run && variant.uses_admm()).then(|| config.solver.admm.mode.to_string()),
        frequency: match &file.task {
            TaskSpec::Force { frequency, .. } => Some(run.frequency.unwrap_or(*frequency)),
            _ => None,
        },
        min_distance_m: s.min_distance_m.is_finite().then_some(s.min_distance_m),
        max_solve_time_s: s.controller.max_solve_time_s,
        avg_solve_time_s: s.controller.avg_solve_time_s,
        p99_solve_time_s: s.controller.p99_solve_time_s,
        first_solve_time_s: s.controller.first_solve_time_s,
        avg_iterations: s.controller.avg_iterations,
        max_iterations_per_call: s.controller.max_iterations_per_call,
        capped_calls: s.controller.capped_calls,
        max_converged_plan_violation: s.controller.max_converged_plan_violation,
        avg_timing: (mpc_run && variant.uses_admm()).then_some(s.controller.avg_timing),
        position_error_mean_m: s.position_error_mean_m,
        position_error_rms_m: s.position_error_rms_m,
        force_error_mean_n: s.force_error_mean_n,
        force_error_rms_n: s.force_error_rms_n,
        max_constraint_violation: s.max_constraint_violation,
        markers_reached: (!markers.is_empty()).then(|| markers.iter().filter(|m| m.2).count()),
        markers_total: (!markers.is_empty()).then_some(markers.len()),
        mpc_calls: s.controller.mpc_calls,
        solver_errors: s.controller.refused_calls,
        first_error: s.controller.first_error.clone(),
        feedforward_share_joint2: mpc_run.then_some(s.controller.feedforward_share_joint2),
        force_total_variation_n_per_s: tv,
        force_roughness_n: roughness,
        final_position_error_m: s.final_position_error_m,
        torque_clamps: mpc_run.then(|| s.controller.torque_clamps.clone()),
        mpc_period_s: mpc_run.then_some(setup.rate.mpc_period),
        latency: mpc_run.then_some(setup.rate.latency),
        latency_compensation: mpc_run.then_some(setup.rate.latency_compensation),
        latency_mean_s: mpc_run.then_some(s.controller.latency_mean_s),
        latency_max_s: mpc_run.then_some(s.controller.latency_max_s),
        plan_age_mean_s: mpc_run.then_some(s.controller.plan_age_mean_s),
        mpc_rate_hz: mpc_run.then_some(s.controller.mpc_rate_hz),
        deadline_calls: mpc_run.then_some(s.controller.deadline_calls),
        warnings: file.warnings.clone(),
    }
}
