//! The scenario file: what to simulate (task reference, obstacles, plant) and which
//! methods/configurations to run on it, as one TOML document the user can copy and edit.

use super::robot::{Robot, RobotSpec};
use serde::{Deserialize, Serialize};
use std::path::Path;
use tompc_mpc::{Latency, PdMode};
use tompc_problems::panda::{TompcConfig, Variant};
use tompc_sim::{PlantConfig, SimError};
use tompc_solvers::ConfigError;

/// The task the tool follows. In the file it is one table with `kind = "reach"` (etc.) beside
/// the kind's keys; [`ScenarioFile::from_toml_str`] reads it as `{reach = {...}}` so that a bad
/// value is reported with its key (serde's internally tagged enums lose the key).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum TaskSpec {
    /// Go from the start pose to `start + goal_offset` (orientation kept).
    Reach {
        /// Goal position relative to the tool's start position (m).
        goal_offset: [f64; 3],
    },
    /// A lemniscate of Bernoulli in the world X-Y plane, long axis along y, crossing at the
    /// start position.
    Lemniscate {
        /// Half width a (m).
        half_width: f64,
        /// Period of one figure-eight (s).
        period: f64,
    },
    /// Hold the pose and press with `f_z = amplitude·sin(ω t − 1.57) + mean` (world z).
    Force {
        /// Mean force (N).
        mean: f64,
        /// Amplitude (N).
        amplitude: f64,
        /// ω (rad/s; a run may override it).
        frequency: f64,
    },
    /// Wipe a circle in the X-Y plane of a board while pressing with a constant force.
    Wipe {
        /// Circle radius (m).
        radius: f64,
        /// Period of one circle (s).
        period: f64,
        /// Normal force (N).
        force: f64,
        /// Marker points spread evenly on the circle.
        markers: usize,
        /// A marker counts as reached when the tool passes within this distance (m).
        marker_radius: f64,
    },
}

/// An obstacle, placed relative to the tool's start position.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObstacleSpec {
    /// Name in reports.
    pub name: String,
    /// `sphere` | `box` | `capsule` | `cylinder`.
    pub shape: String,
    /// Radius of a sphere, capsule or cylinder (m).
    #[serde(default)]
    pub radius: f64,
    /// Half side lengths of a box (m).
    #[serde(default)]
    pub half_extents: [f64; 3],
    /// Half segment length of a capsule or half height of a cylinder (m).
    #[serde(default)]
    pub half_length: f64,
    /// Centre relative to the tool's start position (m).
    pub offset: [f64; 3],
    /// Roll-pitch-yaw of the obstacle (rad).
    #[serde(default)]
    pub rpy: [f64; 3],
    /// Constant velocity of a moving obstacle (m/s).
    #[serde(default)]
    pub velocity: [f64; 3],
}

/// The controller of a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ControllerKind {
    /// The MPC of `[controller]` with the run's overrides.
    #[default]
    Mpc,
    /// The instantaneous inverse-dynamics controller with the interaction model (Scenario 3).
    Id,
}

/// One method/configuration to run on the scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunSpec {
    /// Label in tables and legends.
    pub label: String,
    /// MPC or the ID baseline.
    #[serde(default)]
    pub controller: ControllerKind,
    /// Variant (overrides `[controller] variant`).
    #[serde(default)]
    pub variant: Option<Variant>,
    /// Horizon T (overrides).
    #[serde(default)]
    pub horizon: Option<usize>,
    /// σ of the FDDP barrier (overrides).
    #[serde(default)]
    pub sigma: Option<f64>,
    /// ADMM ρ (overrides).
    #[serde(default)]
    pub rho: Option<f64>,
    /// ADMM scheme, `"linearized"` or `"paper"` (overrides `[controller.admm] mode`).
    #[serde(default)]
    pub admm_mode: Option<tompc_admm::AdmmMode>,
    /// ADMM iteration budget per call (overrides `[controller.admm] max_iterations`).
    #[serde(default)]
    pub max_iterations: Option<usize>,
    /// ADMM primal tolerance (overrides `[controller.admm] primal_tolerance`).
    #[serde(default)]
    pub primal_tolerance: Option<f64>,
    /// ω of a force task (overrides).
    #[serde(default)]
    pub frequency: Option<f64>,
    /// The MPC model's rotor inertia per joint, or one value for all (overrides
    /// `[controller] armature`).
    #[serde(
        default,
        deserialize_with = "tompc_problems::per_joint::deserialize_option"
    )]
    pub armature: Option<Vec<f64>>,
    /// The MPC model's viscous joint damping (overrides `[controller] joint_damping`).
    #[serde(
        default,
        deserialize_with = "tompc_problems::per_joint::deserialize_option"
    )]
    pub joint_damping: Option<Vec<f64>>,
    /// Time between MPC calls (s), `0` = as fast as possible (overrides `[scenario]`).
    #[serde(default)]
    pub mpc_period: Option<f64>,
    /// When the plan takes effect (overrides `[scenario] latency`).
    #[serde(default)]
    pub latency: Option<Latency>,
    /// Latency compensation on or off (overrides `[scenario] latency_compensation`).
    #[serde(default)]
    pub latency_compensation: Option<bool>,
}

/// `[scenario]`: the common part.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioHeader {
    /// Scenario name (the CLI's NAME).
    pub name: String,
    /// One line for `tompc list`.
    pub description: String,
    /// Simulated time per run (s).
    pub duration: f64,
    /// Time between MPC calls (s).
    #[serde(default = "default_period")]
    pub mpc_period: f64,
    /// Log one row every this many plant steps.
    #[serde(default = "default_log_every")]
    pub log_every: usize,
    /// How the 1 kHz PD takes its targets from the plan: `interpolate` (default),
    /// `next_knot` (paper Algorithm 1: x₁ and u₀ until the next plan), `midpoint` or `blend`
    /// (see `tompc_mpc::PdMode`).
    #[serde(default)]
    pub pd_mode: PdMode,
    /// Cut-off (Hz) of a low-pass on the joint velocities the MPC plans from (none: raw).
    #[serde(default)]
    pub mpc_velocity_filter_hz: Option<f64>,
    /// When a call's plan takes effect on simulated time: `"none"` (at once, the paper's
    /// tables), `"measured"` (after the call's measured wall-clock time, rounded up to plant
    /// steps) or a number of seconds.
    #[serde(default)]
    pub latency: Latency,
    /// Plan from the state predicted at the time the plan takes effect (default: on when
    /// `latency` is not `"none"`).
    #[serde(default)]
    pub latency_compensation: Option<bool>,
    /// Wall-clock budget of each warm MPC call (s; default: with `latency = "measured"`,
    /// 0.8 × `mpc_period`, or 0.8 × the plan's knot step when `mpc_period = 0`; otherwise
    /// none, as a call takes no simulated time).
    #[serde(default)]
    pub deadline: Option<f64>,
    /// Which table the scenario feeds (`table1`, `table2` or none).
    #[serde(default)]
    pub table: Option<String>,
}

fn default_period() -> f64 {
    0.05
}

fn default_log_every() -> usize {
    10
}

/// A whole scenario file.
#[derive(Debug, Clone)]
pub struct ScenarioFile {
    /// `[scenario]`.
    pub header: ScenarioHeader,
    /// `[robot]`, resolved: the model and its start configuration (the Panda by default).
    pub robot: Robot,
    /// `[task]`.
    pub task: TaskSpec,
    /// `[[obstacles]]`.
    pub obstacles: Vec<ObstacleSpec>,
    /// `[[runs]]`.
    pub runs: Vec<RunSpec>,
    /// `[plant]`.
    pub plant: PlantConfig,
    /// `[controller]` (a ToMPC config: task keys and its `[controller.admm]`...).
    pub controller: TompcConfig,
    /// Fields that have no effect where they are, and values that are legal but almost surely
    /// a mistake ([`crate::warnings`]), each as `key: why` (printed by the CLI before it runs,
    /// kept in `summary.json`).
    pub warnings: Vec<String>,
}

/// Why a scenario file was rejected.
#[derive(Debug, thiserror::Error)]
pub enum SpecError {
    /// The file's layout or a value in it is wrong (the message names the section and key).
    #[error("scenario file: {0}")]
    Parse(String),
    /// Not valid TOML, an unknown key, or a value of the wrong type: the TOML reader's error,
    /// with the section it is in (`None`: the document's top level).
    #[error("scenario file: {}{source}", section.as_ref().map_or(String::new(), |s| format!("{s}: ")))]
    Toml {
        /// The section as the file writes it (`[scenario]`, `[task] (kind = "reach")`, ...).
        section: Option<String>,
        /// What the TOML reader reported.
        source: toml::de::Error,
    },
    /// The `[controller]` section is not a ToMPC config.
    #[error("scenario file: [controller]: {0}")]
    Controller(#[source] ConfigError),
    /// The `[plant]` section is not a plant config.
    #[error("scenario file: [plant]: {0}")]
    Plant(#[source] SimError),
}

fn take<T: for<'de> Deserialize<'de>>(
    table: &mut toml::Table,
    key: &str,
) -> Result<Option<T>, SpecError> {
    table
        .remove(key)
        .map(|v| {
            v.try_into().map_err(|source| SpecError::Toml {
                section: Some(format!("[{key}]")),
                source,
            })
        })
        .transpose()
}

/// `[task]`: its `kind` names the variant, the other keys are the variant's.
fn take_task(table: &mut toml::Table) -> Result<TaskSpec, SpecError> {
    let mut task = match table.remove("task") {
        Some(toml::Value::Table(t)) => t,
        Some(_) => return Err(SpecError::Parse("[task] must be a table".into())),
        None => return Err(SpecError::Parse("missing [task]".into())),
    };
    let kind = match task.remove("kind") {
        Some(toml::Value::String(k)) => k,
        Some(other) => {
            return Err(SpecError::Parse(format!(
                "[task]: kind must be a string (reach, lemniscate, force or wipe), got {other}"
            )))
        }
        None => {
            return Err(SpecError::Parse(
                "[task]: missing kind (reach, lemniscate, force or wipe)".into(),
            ))
        }
    };
    let mut tagged = toml::Table::new();
    tagged.insert(kind.clone(), toml::Value::Table(task));
    toml::Value::Table(tagged)
        .try_into()
        .map_err(|source| SpecError::Toml {
            section: Some(format!("[task] (kind = {})", crate::quoted(&kind))),
            source,
        })
}

impl ScenarioFile {
    /// Parses a scenario document; unknown sections and keys are errors. A relative
    /// `[robot] urdf` is taken from the current folder ([`from_toml_str_in`](Self::from_toml_str_in)
    /// takes it from the file's).
    pub fn from_toml_str(text: &str) -> Result<Self, SpecError> {
        Self::from_toml_str_in(text, None)
    }

    /// Parses a scenario document whose relative paths (`[robot] urdf`, `package_paths`) are
    /// relative to `dir`.
    pub fn from_toml_str_in(text: &str, dir: Option<&Path>) -> Result<Self, SpecError> {
        let table: toml::Table = text.parse().map_err(|source| SpecError::Toml {
            section: None,
            source,
        })?;
        Self::from_table_in(table, dir)
    }

    /// [`from_toml_str_in`](Self::from_toml_str_in) on a document already read as TOML (a
    /// sweep edits the base scenario's table, then reads it as a scenario).
    pub fn from_table_in(mut table: toml::Table, dir: Option<&Path>) -> Result<Self, SpecError> {
        let header: ScenarioHeader = take(&mut table, "scenario")?
            .ok_or_else(|| SpecError::Parse("missing [scenario]".into()))?;
        let mut warnings = Vec::new();
        let robot_spec: RobotSpec = take(&mut table, "robot")?.unwrap_or_default();
        let robot = robot_spec.resolve(dir, &mut warnings)?;
        let task = take_task(&mut table)?;
        let obstacles: Vec<ObstacleSpec> = take(&mut table, "obstacles")?.unwrap_or_default();
        let runs: Vec<RunSpec> = take(&mut table, "runs")?.unwrap_or_default();
        let plant: PlantConfig = take(&mut table, "plant")?.unwrap_or_default();
        let controller = controller_for(table.remove("controller"), &robot)?;
        let d_act = controller.task.avoidance.d_th1 + controller.task.avoidance.margin;
        if let Some(c) = robot.self_clearance.as_ref().filter(|c| c.distance < d_act) {
            warnings.push(format!(
                "[robot] self_collision: `{}` and `{}` are {:.4} m apart at q0, inside d_th1 + \
                 margin = {d_act} m: the controller starts on a violated row (list them in \
                 allowed_collisions)",
                c.links.0, c.links.1, c.distance
            ));
        }
        if let Some(key) = table.keys().next() {
            return Err(SpecError::Parse(format!("unknown section `{key}`")));
        }
        if runs.is_empty() {
            return Err(SpecError::Parse("no [[runs]]".into()));
        }
        plant.validate().map_err(SpecError::Plant)?;
        let mut file = Self {
            header,
            robot,
            task,
            obstacles,
            runs,
            plant,
            controller,
            warnings: Vec::new(),
        };
        warnings.extend(super::validate::validate(&file)?);
        warnings.extend(
            crate::warnings::scenario(&file)
                .iter()
                .map(|w| w.to_string()),
        );
        file.warnings = warnings;
        Ok(file)
    }
}

/// `[controller]` with the robot's defaults, its self-collision pairs, checked against the
/// robot (every per-joint list sized for it, the tool frame one of its frames).
fn controller_for(section: Option<toml::Value>, robot: &Robot) -> Result<TompcConfig, SpecError> {
    let mut config = match section {
        None => TompcConfig::for_robot(&robot.defaults),
        Some(toml::Value::Table(t)) => {
            if let (Some(mine), Some(toml::Value::String(theirs))) =
                (&robot.spec.tool_frame, t.get("tool_frame"))
            {
                if mine != theirs {
                    return Err(SpecError::Parse(format!(
                        "[controller] tool_frame = {} and [robot] tool_frame = {} differ: keep one",
                        crate::quoted(theirs),
                        crate::quoted(mine)
                    )));
                }
            }
            TompcConfig::from_table_for(t, &robot.defaults).map_err(SpecError::Controller)?
        }
        Some(_) => return Err(SpecError::Parse("[controller] must be a table".into())),
    };
    config.task.self_collision = robot.self_collision.clone();
    config
        .check_robot(&robot.model)
        .map_err(SpecError::Controller)?;
    Ok(config)
}
