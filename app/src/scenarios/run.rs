//! Runs a scenario file: one closed-loop simulation per `[[runs]]` entry, each summarised in
//! the `summary.json` layout.

use super::id::run_id_controller;
use super::spec::{ControllerKind, ObstacleSpec, RunSpec, ScenarioFile, TaskSpec};
use super::summary::{summarize, Outcome, RunSummaryRecord};
use anyhow::{bail, Context, Result};
use nalgebra::{Rotation3, Vector3};
use std::sync::Arc;
use tompc_mpc::{
    run_closed_loop, ClosedLoopSettings, ControllerSettings, Deadline, FnReference, Latency, Mpc,
    ObstacleMotion, PlantController, RunLog, TaskReference, TompcMpc,
};
use tompc_multibody::{forward_kinematics, frame_placement, Model, Obstacle, Se3, Shape};
use tompc_problems::panda::{panda_model_from_str, TompcConfig, PANDA_URDF};
use tompc_sim::{Plant, PlantConfig, SurfaceConfig};

/// The Panda of the repository (its URDF is compiled into the program).
pub fn panda_model() -> Result<Arc<Model>> {
    Ok(Arc::new(
        panda_model_from_str(PANDA_URDF).context("loading the built-in Panda URDF")?,
    ))
}

/// A finished run: its spec, summary and log.
pub struct RunRecord {
    /// What was run.
    pub spec: RunSpec,
    /// The summary row.
    pub summary: RunSummaryRecord,
    /// The time series.
    pub log: RunLog,
    /// Marker points (x, y, reached) of the wipe scenario.
    pub markers: Vec<(f64, f64, bool)>,
}

fn obstacle(spec: &ObstacleSpec, start: &Vector3<f64>) -> Result<Obstacle> {
    let shape = match spec.shape.as_str() {
        "sphere" => Shape::Sphere {
            radius: spec.radius,
        },
        "box" => Shape::Box {
            half_extents: Vector3::from(spec.half_extents),
        },
        "capsule" => Shape::Capsule {
            radius: spec.radius,
            half_length: spec.half_length,
        },
        "cylinder" => Shape::Cylinder {
            radius: spec.radius,
            half_length: spec.half_length,
        },
        other => bail!("obstacle `{}`: unknown shape `{other}`", spec.name),
    };
    let r = Rotation3::from_euler_angles(spec.rpy[0], spec.rpy[1], spec.rpy[2]).into_inner();
    Ok(Obstacle {
        name: spec.name.clone(),
        shape,
        pose: Se3::new(r, start + Vector3::from(spec.offset)),
    })
}

/// Tool start pose at the start configuration `q0`.
pub fn tool_start(model: &Model, frame: &str, q0: &[f64]) -> Result<Se3> {
    let mut data = model.create_data();
    forward_kinematics(model, &mut data, q0)?;
    Ok(frame_placement(model, &data, model.require_frame(frame)?)?)
}

/// Pose and force reference of the task.
fn reference(task: &TaskSpec, start: Se3) -> Box<dyn TaskReference> {
    match task.clone() {
        TaskSpec::Reach { goal_offset } => {
            let mut goal = start;
            goal.t += Vector3::from(goal_offset);
            Box::new(goal)
        }
        TaskSpec::Lemniscate { half_width, period } => {
            // long axis along world y, centred on the start (the crossing point, s = π/2)
            Box::new(FnReference {
                pose: move |t: f64| {
                    let s = std::f64::consts::TAU * t / period + std::f64::consts::FRAC_PI_2;
                    let d = 1.0 + s.sin().powi(2);
                    let mut m = start;
                    m.t = start.t
                        + Vector3::new(
                            half_width * s.sin() * s.cos() / d,
                            half_width * s.cos() / d,
                            0.0,
                        );
                    m
                },
                force: |_t: f64| [0.0; 3],
            })
        }
        TaskSpec::Force {
            mean,
            amplitude,
            frequency: w,
        } => Box::new(FnReference {
            pose: move |_t: f64| start,
            force: move |t: f64| [0.0, 0.0, amplitude * (w * t - 1.57).sin() + mean],
        }),
        TaskSpec::Wipe {
            radius,
            period,
            force,
            ..
        } => {
            let centre = start.t - Vector3::new(radius, 0.0, 0.0);
            Box::new(FnReference {
                pose: move |t: f64| {
                    let s = std::f64::consts::TAU * t / period;
                    let mut m = start;
                    m.t = centre + Vector3::new(radius * s.cos(), radius * s.sin(), 0.0);
                    m
                },
                force: move |_t: f64| [0.0, 0.0, force],
            })
        }
    }
}

/// Everything one `[[runs]]` entry needs, assembled from the scenario file: the per-run
/// overrides applied to the controller config, the plant, the obstacles and their motion, the
/// task reference. [`RunSetup::controller`] builds the plant-rate [`PlantController`] of an MPC run:
/// the one our simulation, `tompc control` and any other plant drive.
pub struct RunSetup {
    /// The `[[runs]]` entry.
    pub spec: RunSpec,
    /// The controller config with the run's overrides.
    pub config: TompcConfig,
    /// The simulated plant's config (contact surface placed for contact tasks).
    pub plant: PlantConfig,
    /// The obstacles at t = 0.
    pub obstacles: Vec<Obstacle>,
    /// Their constant velocities (world, m/s), in the same order.
    pub obstacle_velocities: Vec<[f64; 3]>,
    /// The start state (q, q̇).
    pub x0: Vec<f64>,
    /// The tool's start pose.
    pub tool_start: Se3,
    /// The plant-rate settings (MPC period, PD mode, velocity filter).
    pub rate: ControllerSettings,
    /// The robot model (the scenario's `[robot]`).
    pub model: Arc<Model>,
    /// The robot's name: `panda`, `ur5e` or the URDF's path.
    pub robot: String,
    task: TaskSpec,
}

impl RunSetup {
    /// Assembles run `index` (from 0) of `file`, on the file's robot.
    pub fn new(file: &ScenarioFile, index: usize) -> Result<Self> {
        let Some(run) = file.runs.get(index) else {
            bail!(
                "scenario `{}` has {} runs (0 to {}), no run {index}",
                file.header.name,
                file.runs.len(),
                file.runs.len().saturating_sub(1)
            );
        };
        let model = file.robot.model.clone();
        let q0 = &file.robot.q0;
        let frame = file.controller.task.tool_frame.clone();
        let start = tool_start(&model, &frame, q0)?;
        let contact = matches!(file.task, TaskSpec::Force { .. } | TaskSpec::Wipe { .. });
        let mut config: TompcConfig = file.controller.clone();
        apply_overrides(&mut config, run);
        let mut plant: PlantConfig = file.plant.clone();
        if contact {
            place_surface(&mut config, &mut plant, &start, &frame)?;
        }
        config.validate()?;
        let obstacles: Vec<Obstacle> = file
            .obstacles
            .iter()
            .map(|o| obstacle(o, &start.t))
            .collect::<Result<_>>()?;
        let mut task = file.task.clone();
        if let (TaskSpec::Force { frequency, .. }, Some(w)) = (&mut task, run.frequency) {
            *frequency = w;
        }
        Ok(Self {
            spec: run.clone(),
            config,
            plant,
            obstacles,
            obstacle_velocities: file.obstacles.iter().map(|o| o.velocity).collect(),
            x0: q0.iter().copied().chain(vec![0.0; q0.len()]).collect(),
            tool_start: start,
            rate: rate_settings(file, run),
            model,
            robot: file.robot.name.clone(),
            task,
        })
    }

    /// The task's pose and force reference.
    pub fn reference(&self) -> Box<dyn TaskReference> {
        reference(&self.task, self.tool_start)
    }

    /// The obstacles' poses over time, if any obstacle moves.
    pub fn obstacle_motion(&self) -> Option<ObstacleMotion> {
        if self.obstacle_velocities.iter().all(|v| *v == [0.0; 3]) {
            return None;
        }
        let base: Vec<Se3> = self.obstacles.iter().map(|o| o.pose).collect();
        let vel: Vec<Vector3<f64>> = self
            .obstacle_velocities
            .iter()
            .map(|v| Vector3::from(*v))
            .collect();
        Some(Box::new(move |t: f64| {
            base.iter()
                .zip(&vel)
                .map(|(p, v)| Se3::new(p.r, p.t + v * t))
                .collect()
        }))
    }

    /// The plant-rate controller of an MPC run (an `id` run has none: it is not an MPC).
    pub fn controller(&self) -> Result<PlantController<TompcMpc>> {
        self.controller_with(self.rate.clone())
    }

    /// [`RunSetup::controller`] with other plant-rate settings (e.g. real-time execution).
    pub fn controller_with(&self, rate: ControllerSettings) -> Result<PlantController<TompcMpc>> {
        anyhow::ensure!(
            self.spec.controller == ControllerKind::Mpc,
            "run {} is the inverse-dynamics baseline, not an MPC controller",
            crate::quoted(&self.spec.label)
        );
        let mpc = Mpc::tompc(
            self.model.clone(),
            &self.config,
            self.obstacles.clone(),
            self.reference(),
            &self.x0,
        )?;
        Ok(PlantController::new(mpc, rate)?)
    }
}

/// The plant-rate settings of `run`: the scenario's, with the run's overrides.
fn rate_settings(file: &ScenarioFile, run: &RunSpec) -> ControllerSettings {
    let h = &file.header;
    let latency = run.latency.unwrap_or(h.latency);
    let compensation = run
        .latency_compensation
        .or(h.latency_compensation)
        .unwrap_or(latency != Latency::None);
    ControllerSettings {
        mpc_period: run.mpc_period.unwrap_or(h.mpc_period),
        plant_dt: file.plant.dt,
        pd_mode: h.pd_mode,
        mpc_velocity_filter_hz: h.mpc_velocity_filter_hz,
        latency,
        latency_compensation: compensation,
        deadline: h.deadline.map_or(Deadline::default(), Deadline::Seconds),
        ..ControllerSettings::default()
    }
}

/// The run's overrides of the controller config.
pub fn apply_overrides(config: &mut TompcConfig, run: &RunSpec) {
    if let Some(v) = run.variant {
        config.task.variant = v;
    }
    if let Some(t) = run.horizon {
        config.task.horizon = t;
    }
    if let Some(s) = run.sigma {
        config.task.avoidance.barrier_sigma = s;
    }
    if let Some(r) = run.rho {
        config.solver.admm.rho = r;
    }
    if let Some(m) = run.admm_mode {
        config.solver.admm.mode = m;
    }
    if let Some(n) = run.max_iterations {
        config.solver.admm.max_iterations = n;
    }
    if let Some(tol) = run.primal_tolerance {
        config.solver.admm.primal_tolerance = tol;
    }
    if let Some(a) = &run.armature {
        config.task.armature = a.clone();
    }
    if let Some(d) = &run.joint_damping {
        config.task.joint_damping = d.clone();
    }
}

/// A contact task's surface: half a millimetre below the tool's start, horizontal, pushing on
/// the tool frame; the interaction model is anchored there too. Without a `[plant.surface]` the
/// surface takes the interaction model's vertical stiffness and damping.
fn place_surface(
    config: &mut TompcConfig,
    plant: &mut PlantConfig,
    start: &Se3,
    frame: &str,
) -> Result<()> {
    let Some(inter) = config.task.interaction.as_mut() else {
        bail!("a contact task needs [controller.interaction]");
    };
    let surface_z = start.t.z - 0.0005;
    inter.anchor = [start.t.x, start.t.y, surface_z];
    let base = plant.surface.take().unwrap_or(SurfaceConfig {
        stiffness: inter.stiffness[2],
        damping: inter.damping[2],
        ..Default::default()
    });
    plant.surface = Some(SurfaceConfig {
        point: [start.t.x, start.t.y, surface_z],
        normal: [0.0, 0.0, 1.0],
        frame: frame.to_string(),
        ..base
    });
    Ok(())
}

/// Runs every `[[runs]]` entry (with `duration` overriding the file's, for quick runs);
/// `on_done` is called after each run (progress).
pub fn run_scenario(
    file: &ScenarioFile,
    duration: Option<f64>,
    mut on_done: impl FnMut(&RunRecord),
) -> Result<Vec<RunRecord>> {
    let mut out = Vec::with_capacity(file.runs.len());
    for index in 0..file.runs.len() {
        let record = run_one(file, index, duration)?;
        on_done(&record);
        out.push(record);
    }
    Ok(out)
}

/// Runs the `[[runs]]` entry `index` (from 0) alone, on a fresh plant (with `duration`
/// overriding the file's): what [`run_scenario`] does for each entry, and what a sweep does
/// for each of its runs.
pub fn run_one(file: &ScenarioFile, index: usize, duration: Option<f64>) -> Result<RunRecord> {
    let model = file.robot.model.clone();
    let duration = duration.unwrap_or(file.header.duration);
    let setup = RunSetup::new(file, index)?;
    let (log, method) = simulate(&setup, &model, file, duration)?;
    let markers = wipe_markers(&file.task, &setup.tool_start, &log);
    let outcome = Outcome {
        log,
        method,
        markers,
    };
    let summary = summarize(file, &setup, &outcome, duration);
    Ok(RunRecord {
        spec: setup.spec.clone(),
        summary,
        log: outcome.log,
        markers: outcome.markers,
    })
}

/// One run's closed loop on a fresh plant: its log and the method's name.
fn simulate(
    setup: &RunSetup,
    model: &Model,
    file: &ScenarioFile,
    duration: f64,
) -> Result<(RunLog, String)> {
    let (run, config) = (&setup.spec, &setup.config);
    let (q0, v0) = setup.x0.split_at(model.nv());
    let mut plant = Plant::new(model, &setup.plant, q0, v0)?;
    let settings = ClosedLoopSettings {
        duration,
        log_every: file.header.log_every,
    };
    Ok(match run.controller {
        ControllerKind::Mpc => {
            let mut controller = setup.controller()?;
            let motion = setup.obstacle_motion();
            let log = run_closed_loop(&mut controller, &mut plant, motion.as_ref(), &settings)?;
            (log, config.task.variant.name().to_string())
        }
        ControllerKind::Id => {
            let reference = setup.reference();
            let log = run_id_controller(model, config, q0, reference, &mut plant, &settings)?;
            (log, "id".to_string())
        }
    })
}

/// The wipe task's marker points on its circle, each with whether the logged tool came within
/// the marker radius; none for other tasks.
fn wipe_markers(task: &TaskSpec, start: &Se3, log: &RunLog) -> Vec<(f64, f64, bool)> {
    match task {
        TaskSpec::Wipe {
            radius,
            markers,
            marker_radius,
            ..
        } => {
            let centre = start.t - Vector3::new(*radius, 0.0, 0.0);
            (0..*markers)
                .map(|k| {
                    let a = std::f64::consts::TAU * k as f64 / *markers as f64;
                    let p = centre + Vector3::new(radius * a.cos(), radius * a.sin(), 0.0);
                    let reached = log
                        .rows
                        .iter()
                        .any(|r| (Vector3::from(r.tool) - p).norm() <= *marker_radius);
                    (p.x, p.y, reached)
                })
                .collect()
        }
        _ => Vec::new(),
    }
}
