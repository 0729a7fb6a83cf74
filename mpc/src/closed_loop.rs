//! The closed loop of the paper's experiments in simulation: the plant of [`tompc_sim`] driven
//! by a ToMPC [`PlantController`] at the plant rate (1 kHz), true distances measured on the plant at every
//! step, and a log plus a summary of the run.

use crate::component::{ControllerError, ControllerSettings, ControllerStats, PlantController};
use crate::tompc::TompcMpc;
use serde::Serialize;
use std::io::Write;
use tompc_multibody::{compute_distances, forward_kinematics, CollisionSet, Data, Model, Se3};
use tompc_problems::panda::{JointLimitsSet, TompcProblem};
use tompc_sim::{Plant, SimError};

/// How a simulated run goes (the controller's own settings are in
/// [`crate::ControllerSettings`]).
#[derive(Debug, Clone, PartialEq)]
pub struct ClosedLoopSettings {
    /// Simulated time (s).
    pub duration: f64,
    /// Log one row every this many plant steps.
    pub log_every: usize,
}

impl Default for ClosedLoopSettings {
    fn default() -> Self {
        Self {
            duration: 3.0,
            log_every: 10,
        }
    }
}

/// One logged instant.
#[derive(Debug, Clone, Serialize)]
pub struct LogRow {
    /// Time (s).
    pub t: f64,
    /// Joint positions (rad).
    pub q: Vec<f64>,
    /// Joint velocities (rad/s).
    pub qd: Vec<f64>,
    /// Final command τ_des of (34), in N·m.
    pub tau_des: Vec<f64>,
    /// Feed-forward τ_mpc (N·m; g(q) while holding after an MPC error).
    pub tau_mpc: Vec<f64>,
    /// PD share τ_pd (N·m).
    pub tau_pd: Vec<f64>,
    /// Torque the plant's bodies received after noise and friction (N·m).
    pub tau_applied: Vec<f64>,
    /// Tool position (m).
    pub tool: [f64; 3],
    /// Tool orientation as a unit quaternion (w, x, y, z).
    pub tool_quaternion: [f64; 4],
    /// Reference position (m).
    pub reference: [f64; 3],
    /// Contact force on the robot (world, N); zero without contact.
    pub force: [f64; 3],
    /// Reference force (N).
    pub force_reference: [f64; 3],
    /// True distance of every pair (m).
    pub distances: Vec<f64>,
    /// Wall-clock time of the last MPC call (s).
    pub solve_time_s: f64,
    /// ADMM (or FDDP) iterations of the last MPC call.
    pub iterations: usize,
    /// ADMM primal residual of the last MPC call.
    pub primal_residual: f64,
    /// ξ of the last call.
    pub xi: f64,
}

/// Figures of one run: the controller's own statistics, and what only the plant knows (true
/// distances, tracking errors, limit violations).
#[derive(Debug, Clone, Default, Serialize)]
pub struct RunSummary {
    /// The controller's statistics over the run (calls, refusals, solve times, iterations).
    #[serde(flatten)]
    pub controller: ControllerStats,
    /// Smallest true distance over the run (m; ∞ without obstacles).
    pub min_distance_m: f64,
    /// Mean tool position error in the motion-controlled directions (m).
    pub position_error_mean_m: f64,
    /// RMS of that error (m).
    pub position_error_rms_m: f64,
    /// Position error at the end (m).
    pub final_position_error_m: f64,
    /// Mean absolute force error in the force-controlled directions (N; None without).
    pub force_error_mean_n: Option<f64>,
    /// RMS of that error (N).
    pub force_error_rms_n: Option<f64>,
    /// Largest violation of the joint, velocity and torque limits and of d ≥ d_th1 [rad, rad/s,
    /// N·m or m: the largest raw number].
    pub max_constraint_violation: f64,
}

/// Why a run stopped early.
#[derive(Debug, thiserror::Error)]
pub enum ClosedLoopError {
    /// The plant rejected a command or diverged.
    #[error(transparent)]
    Plant(#[from] SimError),
    /// The controller refused a state of the plant, or a model query failed.
    #[error(transparent)]
    Controller(#[from] ControllerError),
    /// A model query of the controller failed.
    #[error(transparent)]
    Robot(#[from] tompc_robot::RobotError),
    /// Bad settings.
    #[error("invalid closed-loop settings: {0}")]
    Settings(String),
    /// Writing the log failed.
    #[error("log: {0}")]
    Io(#[from] std::io::Error),
}

/// Poses of the obstacles at time t (same order as the controller's scene).
pub type ObstacleMotion = Box<dyn Fn(f64) -> Vec<Se3>>;

/// A finished run: the log and its summary.
#[derive(Debug, Clone)]
pub struct RunLog {
    /// Names of the pairs (for the distance columns).
    pub pair_names: Vec<String>,
    /// The rows.
    pub rows: Vec<LogRow>,
    /// The summary.
    pub summary: RunSummary,
    /// What a 3D replay shows beyond the rows (obstacle poses, closest pairs, plans); not part
    /// of the CSV.
    pub replay: ReplayTrack,
}

/// The replay's part of a log: per row the obstacles' poses, and every MPC plan as the tool
/// path it predicts. Kept apart from [`LogRow`] so the CSV columns stay what they are; the
/// distances and witness points of a replay are those of the logged state, computed again.
#[derive(Debug, Clone, Default, Serialize, serde::Deserialize, PartialEq)]
pub struct ReplayTrack {
    /// Per log row (same order), every obstacle's world pose: position (m) and unit
    /// quaternion (w, x, y, z).
    pub obstacles: Vec<Vec<[f64; 7]>>,
    /// The plans, in the order they were made.
    pub plans: Vec<PlanPath>,
}

/// One MPC plan as the tool path it predicts.
#[derive(Debug, Clone, Default, Serialize, serde::Deserialize, PartialEq)]
pub struct PlanPath {
    /// Time of the call that made it (s).
    pub t: f64,
    /// Knot step of the plan (s).
    pub dt: f64,
    /// The tool position at every knot x₀…x_T (world, m).
    pub tool: Vec<[f64; 3]>,
}

/// Most plant steps one run may take: a bound on the log's allocation (duration × rate).
pub const MAX_PLANT_STEPS: usize = 100_000_000;

/// Runs `controller` against `plant` for `settings.duration`. Refused MPC calls are counted,
/// not fatal: the controller holds the position where the refusal happened with gravity
/// compensation until a later call succeeds.
pub fn run_closed_loop(
    controller: &mut PlantController<TompcMpc>,
    plant: &mut Plant,
    obstacles: Option<&ObstacleMotion>,
    settings: &ClosedLoopSettings,
) -> Result<RunLog, ClosedLoopError> {
    let steps = plant_steps(settings, plant.dt(), controller.settings())?;
    let tp = controller.mpc()?.problem().tompc();
    let mut truth = Truth::new(tp, plant);
    let pair_names = pair_names(&tp.model, &truth.scene);
    let mut errors = TrackingErrors::new(&tp.config.task);
    let mut io = ControllerIo::new(tp.nv());
    let mut summary = RunSummary {
        min_distance_m: f64::INFINITY,
        ..Default::default()
    };
    let mut rows = Vec::with_capacity(steps / settings.log_every + 1);
    let mut track = TrackRecorder::new(tp);
    for step in 0..steps {
        let t = plant.time();
        // the controller sees the sensors; the reports below use the true state
        let (q_true, qd_true) = (plant.q().to_vec(), plant.v().to_vec());
        if let Some(motion) = obstacles {
            let poses = motion(t);
            truth.place_obstacles(&poses);
            controller.place_obstacles(t, poses)?;
        }
        io.tick(controller, t, plant.measured_state())?;
        let pose = truth.observe(plant.model(), &q_true, &qd_true, &mut summary)?;
        let (pose_ref, force_ref) = controller_reference(controller, t)?;
        summary.final_position_error_m = errors.add_position(&pose, &pose_ref);
        let contact = plant.contact_force();
        let force = contact.map(|c| c.force_world).unwrap_or([0.0; 3]);
        errors.add_force(&force, &force_ref);
        if step % settings.log_every == 0 {
            let sample = Sample {
                t,
                q: q_true,
                qd: qd_true,
                tool: pose,
                reference: pose_ref,
                force,
                force_reference: force_ref,
            };
            rows.push(sample.row(&io, &truth, plant.tau_applied()));
            track.record(controller, &truth)?;
        }
        plant.step(&io.tau_des)?;
    }
    summary.controller = controller.stats();
    errors.finish(&mut summary);
    Ok(RunLog {
        pair_names,
        rows,
        summary,
        replay: track.track,
    })
}

/// Records the replay's track at the log rows: the true scene, and each new plan's tool path
/// (forward kinematics on its own data, so nothing the run computes is touched).
struct TrackRecorder {
    model: std::sync::Arc<Model>,
    data: Data,
    tool: usize,
    dt: f64,
    last_plan: Option<f64>,
    track: ReplayTrack,
}

impl TrackRecorder {
    fn new(tp: &TompcProblem) -> Self {
        Self {
            model: tp.model.clone(),
            data: tp.model.create_data(),
            tool: tp.tool_frame,
            dt: tp.config.task.dt,
            last_plan: None,
            track: ReplayTrack::default(),
        }
    }

    fn record(
        &mut self,
        controller: &PlantController<TompcMpc>,
        truth: &Truth,
    ) -> Result<(), ClosedLoopError> {
        let obstacles = truth
            .scene
            .obstacles
            .iter()
            .map(|o| {
                let [w, x, y, z] = quaternion(&o.pose);
                [o.pose.t.x, o.pose.t.y, o.pose.t.z, w, x, y, z]
            })
            .collect();
        self.track.obstacles.push(obstacles);
        let mpc = controller.mpc()?;
        if let Some(t) = mpc.last_time().filter(|&t| self.last_plan != Some(t)) {
            self.last_plan = Some(t);
            let nq = self.model.nq();
            let mut tool = Vec::with_capacity(mpc.plan().xs.len());
            for x in &mpc.plan().xs {
                forward_kinematics(&self.model, &mut self.data, &x[..nq])
                    .map_err(SimError::from)?;
                let p = tompc_multibody::frame_placement(&self.model, &self.data, self.tool)
                    .map_err(SimError::from)?;
                tool.push([p.t.x, p.t.y, p.t.z]);
            }
            self.track.plans.push(PlanPath {
                t,
                dt: self.dt,
                tool,
            });
        }
        Ok(())
    }
}

/// What only the plant knows at each step: the true distances (on the plant's own scene copy,
/// its obstacles moved with the controller's) and the limit violations of the true state.
struct Truth {
    scene: CollisionSet,
    data: Data,
    limits: JointLimitsSet,
    d_th1: f64,
    tool: usize,
    nv: usize,
}

impl Truth {
    fn new(tp: &TompcProblem, plant: &Plant) -> Self {
        Self {
            scene: tp.scene.clone(),
            data: plant.model().create_data(),
            limits: tp.limits.clone(),
            d_th1: tp.config.task.avoidance.d_th1,
            tool: tp.tool_frame,
            nv: tp.nv(),
        }
    }

    fn place_obstacles(&mut self, poses: &[Se3]) {
        for (k, pose) in poses.iter().enumerate() {
            let _ = self.scene.set_obstacle_pose(k, *pose);
        }
    }

    /// Distances and limit violations at the true state `(q, qd)` of `model`, folded into
    /// `summary`; returns the tool's true pose.
    fn observe(
        &mut self,
        model: &Model,
        q: &[f64],
        qd: &[f64],
        summary: &mut RunSummary,
    ) -> Result<Se3, ClosedLoopError> {
        forward_kinematics(model, &mut self.data, q).map_err(SimError::from)?;
        compute_distances(model, &self.data, &mut self.scene).map_err(SimError::from)?;
        let dmin = self.scene.min_distance();
        summary.min_distance_m = summary.min_distance_m.min(dmin);
        let limits = &self.limits;
        let mut viol = if dmin.is_finite() {
            self.d_th1 - dmin
        } else {
            0.0
        };
        for j in 0..self.nv {
            viol = viol
                .max(limits.q_lower[j] - q[j])
                .max(q[j] - limits.q_upper[j])
                .max(qd[j].abs() - limits.v_max[j]);
        }
        summary.max_constraint_violation = summary.max_constraint_violation.max(viol);
        Ok(
            tompc_multibody::frame_placement(model, &self.data, self.tool)
                .map_err(SimError::from)?,
        )
    }
}

/// The controller's side of one step: its last answer.
struct ControllerIo {
    tau_des: Vec<f64>,
    tau_mpc: Vec<f64>,
    tau_pd: Vec<f64>,
    last: LastCall,
}

impl ControllerIo {
    fn new(nv: usize) -> Self {
        Self {
            tau_des: vec![0.0; nv],
            tau_mpc: vec![0.0; nv],
            tau_pd: vec![0.0; nv],
            last: LastCall::default(),
        }
    }

    /// Hands the measured state `x = (q, q̇)` to the controller and keeps its command (and
    /// the figures of its call, when it made an accepted one).
    fn tick(
        &mut self,
        controller: &mut PlantController<TompcMpc>,
        t: f64,
        x: &[f64],
    ) -> Result<(), ControllerError> {
        let command = controller.tick(t, x)?;
        self.tau_des.copy_from_slice(&command.u);
        self.tau_mpc.copy_from_slice(&command.u_ff);
        self.tau_pd.copy_from_slice(&command.u_fb);
        if let Some(r) = command.report.as_ref().filter(|r| r.error.is_none()) {
            self.last = LastCall {
                solve_time_s: r.solve_time_s,
                iterations: r.solve.iterations,
                primal_residual: r.solve.primal_residual,
                xi: r.xi,
            };
        }
        Ok(())
    }
}

/// The true state, tool pose, force and their references at one logged step.
struct Sample {
    t: f64,
    q: Vec<f64>,
    qd: Vec<f64>,
    tool: Se3,
    reference: Se3,
    force: [f64; 3],
    force_reference: [f64; 3],
}

impl Sample {
    fn row(self, io: &ControllerIo, truth: &Truth, tau_applied: &[f64]) -> LogRow {
        let (pose, pose_ref) = (&self.tool, &self.reference);
        LogRow {
            t: self.t,
            q: self.q,
            qd: self.qd,
            tau_des: io.tau_des.clone(),
            tau_mpc: io.tau_mpc.clone(),
            tau_pd: io.tau_pd.clone(),
            tau_applied: tau_applied.to_vec(),
            tool: [pose.t.x, pose.t.y, pose.t.z],
            tool_quaternion: quaternion(pose),
            reference: [pose_ref.t.x, pose_ref.t.y, pose_ref.t.z],
            force: self.force,
            force_reference: self.force_reference,
            distances: truth.scene.results.iter().map(|r| r.distance).collect(),
            solve_time_s: io.last.solve_time_s,
            iterations: io.last.iterations,
            primal_residual: io.last.primal_residual,
            xi: io.last.xi,
        }
    }
}

/// The number of plant steps of a run, after checking the settings against the plant's step
/// and the MPC period.
fn plant_steps(
    settings: &ClosedLoopSettings,
    plant_dt: f64,
    controller: &ControllerSettings,
) -> Result<usize, ClosedLoopError> {
    if controller.execution == crate::Execution::Realtime {
        return Err(ClosedLoopError::Settings(
            "the simulated closed loop runs the controller on simulated time, in the tick: \
             give it synchronous execution (a latency model, e.g. `Latency::Measured`, \
             delays its plans as a worker thread would)"
                .into(),
        ));
    }
    let mpc_period = controller.mpc_period;
    if (controller.plant_dt - plant_dt).abs() > 1e-9 * plant_dt {
        return Err(ClosedLoopError::Settings(format!(
            "the controller's plant_dt {} s is not the plant's step {plant_dt} s",
            controller.plant_dt
        )));
    }
    if !(settings.duration > 0.0 && settings.log_every > 0) {
        return Err(ClosedLoopError::Settings(
            "duration and log_every must be positive".into(),
        ));
    }
    let step_count = settings.duration / plant_dt;
    if !(step_count.is_finite() && step_count <= MAX_PLANT_STEPS as f64) {
        return Err(ClosedLoopError::Settings(format!(
            "duration {} s at a plant step of {plant_dt} s is {step_count:.3e} steps; at most \
             {MAX_PLANT_STEPS} are allowed (about 28 h at 1 kHz)",
            settings.duration
        )));
    }
    if mpc_period > settings.duration {
        return Err(ClosedLoopError::Settings(format!(
            "mpc_period must be at most the duration, got {mpc_period} s"
        )));
    }
    Ok(step_count.round() as usize)
}

/// "geometry~obstacle" (or "geometry~geometry") for every distance pair, in the log's order.
fn pair_names(model: &tompc_multibody::Model, truth: &CollisionSet) -> Vec<String> {
    truth
        .pairs
        .iter()
        .map(|p| {
            let g = &model.geometries()[p.geometry].name;
            match p.target {
                tompc_multibody::PairTarget::Obstacle(o) => {
                    format!("{g}~{}", truth.obstacles[o].name)
                }
                tompc_multibody::PairTarget::Geometry(o) => {
                    format!("{g}~{}", model.geometries()[o].name)
                }
            }
        })
        .collect()
}

/// The figures of the last accepted MPC call, repeated in the log rows until the next one.
#[derive(Debug, Clone, Copy)]
struct LastCall {
    solve_time_s: f64,
    iterations: usize,
    primal_residual: f64,
    xi: f64,
}

impl Default for LastCall {
    fn default() -> Self {
        Self {
            solve_time_s: 0.0,
            iterations: 0,
            primal_residual: 0.0,
            xi: 1.0,
        }
    }
}

/// Running sums of the tool's position error (in the motion directions) and force error (in
/// the force-controlled directions) over the plant steps.
struct TrackingErrors {
    motion_dirs: Vec<usize>,
    force_dirs: Vec<usize>,
    position: (f64, f64, usize),
    force: (f64, f64, usize),
}

impl TrackingErrors {
    fn new(task: &tompc_problems::panda::TaskConfig) -> Self {
        let force_dirs: Vec<usize> = (0..3)
            .filter(|&k| task.interaction.is_some() && task.weights.force[k] > 0.0)
            .collect();
        let motion_dirs = (0..3).filter(|k| !force_dirs.contains(k)).collect();
        Self {
            motion_dirs,
            force_dirs,
            position: (0.0, 0.0, 0),
            force: (0.0, 0.0, 0),
        }
    }

    /// Adds one step's position error; returns it (m).
    fn add_position(&mut self, pose: &Se3, reference: &Se3) -> f64 {
        let err2: f64 = self
            .motion_dirs
            .iter()
            .map(|&k| (pose.t[k] - reference.t[k]).powi(2))
            .sum();
        self.position.0 += err2.sqrt();
        self.position.1 += err2;
        self.position.2 += 1;
        err2.sqrt()
    }

    /// Adds one step's force errors.
    fn add_force(&mut self, force: &[f64; 3], reference: &[f64; 3]) {
        for &k in &self.force_dirs {
            let e = force[k] - reference[k];
            self.force.0 += e.abs();
            self.force.1 += e * e;
            self.force.2 += 1;
        }
    }

    /// The means and RMS into the summary.
    fn finish(&self, summary: &mut RunSummary) {
        let (sum, sq, n) = self.position;
        summary.position_error_mean_m = sum / n.max(1) as f64;
        summary.position_error_rms_m = (sq / n.max(1) as f64).sqrt();
        let (sum, sq, n) = self.force;
        if n > 0 {
            summary.force_error_mean_n = Some(sum / n as f64);
            summary.force_error_rms_n = Some((sq / n as f64).sqrt());
        }
    }
}

/// (w, x, y, z) of a placement's rotation.
pub fn quaternion(pose: &Se3) -> [f64; 4] {
    let q = nalgebra::UnitQuaternion::from_matrix(&pose.r);
    [q.w, q.i, q.j, q.k]
}

fn controller_reference(
    c: &PlantController<TompcMpc>,
    t: f64,
) -> Result<(Se3, [f64; 3]), ControllerError> {
    let r = c.mpc()?.problem().reference();
    Ok((r.pose(t), r.force(t)))
}

impl RunLog {
    /// Writes the rows as CSV (one column per scalar; vectors expand to `name_i`).
    pub fn write_csv(&self, out: &mut impl Write) -> std::io::Result<()> {
        let nv = self.rows.first().map_or(0, |r| r.q.len());
        let mut head = vec!["t".to_string()];
        for name in ["q", "qd", "tau_des", "tau_mpc", "tau_pd", "tau_applied"] {
            head.extend((1..=nv).map(|i| format!("{name}_{i}")));
        }
        for name in ["tool", "ref", "force", "force_ref"] {
            head.extend(["x", "y", "z"].iter().map(|a| format!("{name}_{a}")));
            if name == "tool" {
                head.extend(["qw", "qx", "qy", "qz"].iter().map(|a| format!("tool_{a}")));
            }
        }
        head.extend(self.pair_names.iter().map(|p| format!("d[{p}]")));
        head.extend(
            ["solve_time_s", "iterations", "primal_residual", "xi"]
                .iter()
                .map(|s| s.to_string()),
        );
        writeln!(out, "{}", head.join(","))?;
        for r in &self.rows {
            let mut v: Vec<String> = vec![format!("{:.4}", r.t)];
            for block in [
                &r.q,
                &r.qd,
                &r.tau_des,
                &r.tau_mpc,
                &r.tau_pd,
                &r.tau_applied,
            ] {
                v.extend(block.iter().map(|x| format!("{x:.6}")));
            }
            v.extend(r.tool.iter().map(|x| format!("{x:.6}")));
            v.extend(r.tool_quaternion.iter().map(|x| format!("{x:.6}")));
            for block in [&r.reference, &r.force, &r.force_reference] {
                v.extend(block.iter().map(|x| format!("{x:.6}")));
            }
            v.extend(r.distances.iter().map(|x| format!("{x:.6}")));
            v.push(format!("{:.6e}", r.solve_time_s));
            v.push(r.iterations.to_string());
            v.push(format!("{:.3e}", r.primal_residual));
            v.push(format!("{:.4}", r.xi));
            writeln!(out, "{}", v.join(","))?;
        }
        Ok(())
    }
}
