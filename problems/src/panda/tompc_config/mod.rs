//! [`TompcConfig`]: every weight and threshold of the ToMPC problem (paper (16)-(25)), read from
//! TOML with documented defaults, plus the solver sections of [`SolverConfig`].
//!
//! Weights follow the ½-convention of the cost sums (`½ Σ w_i r_i²`, as Crocoddyl).
//!
//! ```toml
//! variant = "tompc"            # "tompc" | "oampc" | "fddp-barrier"
//! horizon = 30                 # T
//! dt = 0.05                    # Δt [s]
//! tool_frame = "panda_tcp"     # the robot's default (RobotDefaults): the Panda's TCP
//! armature = []                # the MPC model's rotor inertia per joint [kg·m²] (one value: all)
//! joint_damping = []           # its viscous joint damping [N·m·s/rad]: joints driven by u − D q̇
//!
//! [weights]
//! motion = [100, 100, 100, 10, 10, 10]   # Q_m: SE(3) log error (translation, rotation), reference-frame axes
//! joint_velocity = 0.1                     # Q_s (one value: every joint; or one per joint)
//! force = [0, 0, 0]                        # Q_f (world axes); complementary to Q_m
//! control = 1e-4                           # R on u − g(q) (one value or one per joint)
//! terminal_scale = 1.0                     # ℓ_T = terminal_scale · (ℓ_m + ℓ_f)
//!
//! [avoidance]
//! d_th1 = 0.02                 # hard distance threshold [m]
//! d_th2 = 0.10                 # repulsive region [m]
//! k_rep = 1.0                  # repulsive velocity gain [1/s]
//! alpha = 1.0                  # goal relaxation shape
//! q_rep = 10.0                 # Q_rep (all joints) [per (m/s)² in the "normal" form]
//! repulsion_form = "normal"    # ℓ_rep: "normal" (obstacle-normal part) | "paper" (22) as written
//! relax = [0, 0, 0, 1, 1, 1]   # S: task directions relaxed by ξ(d) and left out of the task
//!                              # Jacobian of N_task: orientation relaxed, position kept
//! barrier_sigma = 10.0         # σ of the FDDP-barrier baseline
//! activation_distance = 0.30   # pairs farther than this get no constraint row this cycle [m]
//! margin = 0.0                 # controllers act at d_th1 + margin (absorbs model mismatch) [m]
//! repulsion_knots = 5          # ℓ_rep on knots 1..=5 (N_task holds near the measured state)
//!
//! [limits]                     # from the URDF, scaled
//! position_margin = 0.0        # rad kept away from the joint stops
//! velocity_scale = 1.0
//! torque_scale = 1.0
//!
//! [pd]                         # paper (34), 1 kHz; the robot's defaults (here the Panda's)
//! kp = [100, 100, 100, 100, 50, 30, 20]
//! kd = [10, 10, 10, 10, 5, 3, 2]
//!
//! [interaction]                # optional: paper (8) at the tool frame
//! anchor = [0.5, 0.0, 0.1]     # environment rest point [m]
//! stiffness = [0, 0, 3000]     # K_env [N/m]
//! damping = [0, 0, 150]        # D_env [N·s/m]
//! # unilateral = { normal = [0, 0, 1], smoothing = 0.5 }   # push only (softplus width [N])
//!
//! [admm]                       # solver sections, as SolverConfig
//! mode = "linearized"          # ToMPC's default; "paper": the paper's scheme
//! rho = 2.0
//! max_iterations = 80          # inner LQ iterations per call (paper mode: ADMM iterations)
//! back_off = 3.0               # warm calls aim 3 tolerances inside the boxes (RTI back-off)
//! ```

mod checks;
mod robot;
use checks::{check_avoidance, check_interaction, check_limits, check_timing, check_weights};
pub use robot::{RobotDefaults, SelfCollision};

use serde::{Deserialize, Serialize};
use tompc_robot::Integrator;
use tompc_solvers::{readable, ConfigError, SolverConfig};

/// Which controller the configuration builds (paper Section V).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Variant {
    /// Everything: ADMM with hard constraints, ℓ_rep and goal relaxation ξ(d).
    #[serde(rename = "tompc")]
    Tompc,
    /// The paper's benchmark: ADMM with hard constraints, ℓ_rep = 0 and ξ = 1.
    #[serde(rename = "oampc")]
    Oampc,
    /// No ADMM: plain FDDP with the quadratic distance barrier of Section V-A in the cost.
    #[serde(rename = "fddp-barrier")]
    FddpBarrier,
}

impl Variant {
    /// The name used in configs and reports.
    pub fn name(self) -> &'static str {
        match self {
            Variant::Tompc => "tompc",
            Variant::Oampc => "oampc",
            Variant::FddpBarrier => "fddp-barrier",
        }
    }

    /// True if the variant solves through ADMM.
    pub fn uses_admm(self) -> bool {
        !matches!(self, Variant::FddpBarrier)
    }
}

/// Cost weights (½-convention).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Weights {
    /// Q_m on the SE(3) log error (translation, rotation) in the reference frame's axes.
    pub motion: [f64; 6],
    /// Q_s on q̇: one value (every joint) or one per joint.
    #[serde(deserialize_with = "crate::per_joint::deserialize")]
    pub joint_velocity: Vec<f64>,
    /// Q_f on `F_ref − F` (world axes).
    pub force: [f64; 3],
    /// R on `u − g(q)`: one value (every joint) or one per joint.
    #[serde(deserialize_with = "crate::per_joint::deserialize")]
    pub control: Vec<f64>,
    /// Terminal cost = this × (ℓ_m + ℓ_f) at the last knot.
    pub terminal_scale: f64,
}

impl Default for Weights {
    fn default() -> Self {
        Self {
            motion: [100.0, 100.0, 100.0, 10.0, 10.0, 10.0],
            joint_velocity: vec![0.1],
            force: [0.0; 3],
            control: vec![1e-4],
            terminal_scale: 1.0,
        }
    }
}

/// How ℓ_rep (22) shapes the joint velocity inside the repulsive region.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum RepulsionForm {
    /// Paper (22) as written: `‖N (q̇ − J̄_A v⁺)‖²_Q_rep`. It sets every null-space direction
    /// of q̇, so it also damps the self-motion the rest of the task needs.
    #[serde(rename = "paper")]
    Paper,
    /// Only the obstacle-normal part of (22): `Q_rep (n̂ᵀ J_A N q̇ − k_rep (d_th2 − d))²`, the
    /// closest point's normal speed produced by null-space motion should be the repulsive
    /// speed of (20); the other null-space directions stay free.
    #[serde(rename = "normal")]
    Normal,
}

/// How ToMPC states its knot constraints for the ADMM (the `constraint_form` key of
/// `[avoidance]`). Both forms hold the same constraints and either ADMM mode solves either:
/// the choice is the problem's, not the solver's.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ConstraintForm {
    /// The pairing of the published methods: `polytope` under the paper's ADMM scheme,
    /// `box` under the linearized mode.
    #[default]
    Auto,
    /// z = (q, q̇, u/τ_max, one row per pair) as one box: every row projects in closed form
    /// with its own ρ, and ℓ_rep goes into the y-step (a projection has no cost).
    Box,
    /// Paper (32): the joint boxes plus the distance rows as a polytope, solved by the QP
    /// backend per knot, with ℓ_rep as that QP's cost (unless `repulsion_in_y_step`).
    Polytope,
}

impl ConstraintForm {
    /// Its name in a config file (`auto`, `box`, `polytope`).
    pub fn name(self) -> &'static str {
        match self {
            ConstraintForm::Auto => "auto",
            ConstraintForm::Box => "box",
            ConstraintForm::Polytope => "polytope",
        }
    }
}

impl std::fmt::Display for ConstraintForm {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.pad(self.name())
    }
}

/// Avoidance thresholds and gains (paper (15), (20)-(23), Section V-A).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AvoidanceConfig {
    /// d_th1: hard minimum distance (m).
    pub d_th1: f64,
    /// d_th2 > d_th1: start of the repulsive region (m).
    pub d_th2: f64,
    /// k_rep of (20), in 1/s.
    pub k_rep: f64,
    /// α of (23).
    pub alpha: f64,
    /// Q_rep of (22) (all joints).
    pub q_rep: f64,
    /// Which form of ℓ_rep (22) the z-step uses.
    pub repulsion_form: RepulsionForm,
    /// Selection S of (23): 1 for task directions irrelevant to the manipulation (relaxed by ξ
    /// and left out of the task Jacobian of N_task in (22)), 0 for those the task needs.
    /// Default `[0, 0, 0, 1, 1, 1]`: the orientation is relaxed and N_task is the null space
    /// of the position Jacobian (4-D on the Panda), room for the links to move away while the
    /// tool stays on its path. All six set to 1 means: relax everything and take N_task of the
    /// full 6-D pose.
    pub relax: [f64; 6],
    /// σ of the FDDP-barrier baseline.
    pub barrier_sigma: f64,
    /// Pairs farther than this at the measured state get no constraint row in this cycle (m).
    pub activation_distance: f64,
    /// ℓ_rep is applied to the knots 1..=repulsion_knots: N_task and J̄_A are evaluated at the
    /// measured state, so they describe the null space only near it.
    pub repulsion_knots: usize,
    /// Linearise knot t's distance rows at q_t of the shifted warm start (one more distance
    /// query per knot) instead of at the measured state for every knot (paper (14)). Better
    /// when the plan moves far within the horizon; one query per cycle is the paper's choice.
    pub linearize_along_plan: bool,
    /// Put ℓ_rep in the shooting problem (y-step) instead of the z-step QP of paper (32). Same
    /// problem at ADMM convergence; with a few ADMM iterations per cycle the z-step form lags
    /// (its effect reaches y only through the duals, which the warm start carries on).
    pub repulsion_in_y_step: bool,
    /// Tightening (m) of the distance threshold used by the controllers (constraint rows and the
    /// FDDP barrier act at `d_th1 + margin`) to absorb what the plan does not model (friction,
    /// mass errors, PD tracking between MPC calls). Reports still measure against d_th1.
    pub margin: f64,
    /// ADMM's linearized mode: the natural unit of a distance row (m). The row's ADMM weight
    /// is ρ/scale² against ρ on the joint rows (radians, rad/s, torque fractions), and its
    /// residual is measured in this unit.
    pub distance_row_scale: f64,
    /// How the knot constraints are stated ([`ConstraintForm`]).
    pub constraint_form: ConstraintForm,
}

impl Default for AvoidanceConfig {
    fn default() -> Self {
        Self {
            d_th1: 0.02,
            d_th2: 0.10,
            k_rep: 1.0,
            alpha: 1.0,
            q_rep: 10.0,
            repulsion_form: RepulsionForm::Normal,
            relax: [0.0, 0.0, 0.0, 1.0, 1.0, 1.0],
            barrier_sigma: 10.0,
            activation_distance: 0.30,
            margin: 0.0,
            repulsion_knots: 5,
            repulsion_in_y_step: false,
            linearize_along_plan: false,
            distance_row_scale: 0.2,
            constraint_form: ConstraintForm::Auto,
        }
    }
}

/// Joint limits taken from the URDF and scaled.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LimitsConfig {
    /// Margin kept from each position stop (rad).
    pub position_margin: f64,
    /// Fraction of the URDF velocity limits used.
    pub velocity_scale: f64,
    /// Fraction of the URDF effort limits used.
    pub torque_scale: f64,
}

impl Default for LimitsConfig {
    fn default() -> Self {
        Self {
            position_margin: 0.0,
            velocity_scale: 1.0,
            torque_scale: 1.0,
        }
    }
}

/// PD gains of paper (34): one value (every joint) or one per joint. The defaults are the
/// robot's ([`RobotDefaults`]; `Default` gives the Panda's).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PdGains {
    /// K_p (N·m/rad).
    #[serde(deserialize_with = "crate::per_joint::deserialize")]
    pub kp: Vec<f64>,
    /// K_d (N·m·s/rad).
    #[serde(deserialize_with = "crate::per_joint::deserialize")]
    pub kd: Vec<f64>,
}

impl Default for PdGains {
    fn default() -> Self {
        let panda = RobotDefaults::panda();
        Self {
            kp: panda.kp,
            kd: panda.kd,
        }
    }
}

/// The interaction model (8) at the tool frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InteractionConfig {
    /// Environment rest point (world, m).
    pub anchor: [f64; 3],
    /// K_env (N/m).
    pub stiffness: [f64; 3],
    /// D_env (N·s/m).
    pub damping: [f64; 3],
    /// A surface that only pushes (`{ normal = [0, 0, 1], smoothing = 0.5 }`); absent: paper
    /// (8) as written.
    #[serde(default)]
    pub unilateral: Option<tompc_robot::Unilateral>,
}

/// The ToMPC task: everything but the scene (obstacles, references) and the plant.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TaskConfig {
    /// Which controller.
    pub variant: Variant,
    /// Horizon T (knots).
    pub horizon: usize,
    /// Δt (s).
    pub dt: f64,
    /// Time discretisation (the paper: explicit Euler (10)).
    pub integrator: Integrator,
    /// The task frame (hand or tool; the robot's default: [`RobotDefaults`]).
    pub tool_frame: String,
    /// Cost weights.
    pub weights: Weights,
    /// Avoidance.
    pub avoidance: AvoidanceConfig,
    /// Limits.
    pub limits: LimitsConfig,
    /// PD gains of the 1 kHz loop.
    pub pd: PdGains,
    /// Interaction model (force tasks).
    pub interaction: Option<InteractionConfig>,
    /// Shooting iterations of the FDDP-barrier variant per MPC call.
    pub barrier_iterations: usize,
    /// Iteration budget (ADMM, or FDDP for the barrier variant) of the first MPC call, which
    /// starts cold; later calls use the solver's `max_iterations` from a shifted warm start.
    pub first_call_iterations: usize,
    /// Linearisations the first MPC call may take (ADMM's linearized mode); later calls use
    /// the solver's `max_linearizations`.
    pub first_call_linearizations: usize,
    /// Evaluate ∂g/∂q of the control cost `R‖u − g(q)‖²` once per MPC call, at the measured
    /// state, instead of at every knot (one RNEA-derivative pass per knot saved). It enters
    /// only the cost's Gauss-Newton model, never a value (its measured effect:
    /// bench/history/BENCHMARKS-history.md, "Fast ADMM").
    pub gravity_derivative_once: bool,
    /// Rotor inertia, or armature (kg·m²), per joint that the MPC's model adds to the diagonal of
    /// M; empty = the model's own (0 for our URDF), one value = every joint. Must be ≥ 0.
    #[serde(deserialize_with = "crate::per_joint::deserialize")]
    pub armature: Vec<f64>,
    /// Viscous joint damping (N·m·s/rad) per joint in the MPC's model (τ − D q̇ drives the
    /// joints); empty = none, one value = every joint. Must be ≥ 0.
    #[serde(deserialize_with = "crate::per_joint::deserialize")]
    pub joint_damping: Vec<f64>,
    /// Pairs of the robot's own geometry kept apart like the obstacle pairs (none by
    /// default). Not a key of the config: a scenario sets it from `[robot] self_collision`.
    #[serde(skip)]
    pub self_collision: SelfCollision,
}

impl Default for TaskConfig {
    fn default() -> Self {
        Self {
            variant: Variant::Tompc,
            horizon: 30,
            dt: 0.05,
            integrator: Integrator::ExplicitEuler,
            tool_frame: RobotDefaults::panda().tool_frame,
            weights: Weights::default(),
            avoidance: AvoidanceConfig::default(),
            limits: LimitsConfig::default(),
            pd: PdGains::default(),
            interaction: None,
            barrier_iterations: 10,
            first_call_iterations: 200,
            first_call_linearizations: 10,
            gravity_derivative_once: false,
            armature: Vec::new(),
            joint_damping: Vec::new(),
            self_collision: SelfCollision::Off,
        }
    }
}

/// A ToMPC configuration: the task and the solver that solves it.
#[derive(Debug, Clone, PartialEq)]
pub struct TompcConfig {
    /// The task.
    pub task: TaskConfig,
    /// Shooting solver, QP backend, ADMM settings.
    pub solver: SolverConfig,
}

impl Default for TompcConfig {
    fn default() -> Self {
        // ToMPC's settings start from the paper's (Table I), not the library's defaults
        let mut solver = SolverConfig {
            admm: tompc_admm::AdmmSettings::paper(),
            ..SolverConfig::default()
        };
        solver.admm.rho = 2.0;
        solver.admm.max_iterations = 80;
        // 3e-3 in row units: 0.6 mm on the distance rows (row scale 0.2 m), 30 % of the
        // 2 mm margin, so a plan a call stops on stays above d_th1 + 1.4 mm; 3e-3 rad / rad/s
        // and 0.3 % of τ_max on the joint rows
        solver.admm.primal_tolerance = 3e-3;
        solver.admm.dual_tolerance = 1e-1;
        solver.admm.shooting_iterations = 1;
        // the linearized mode (the paper mode reads none of the settings below)
        solver.admm.mode = tompc_admm::AdmmMode::Linearized;
        solver.admm.max_linearizations = 5;
        solver.admm.max_inner_iterations = 60;
        solver.admm.real_time_iteration = true;
        solver.admm.row_window = 0.25;
        // warm calls aim 3 tolerances inside the boxes (1.8 mm on a distance row): one
        // linearisation's plan then keeps them after its nonlinear rollout (RESULTS.md)
        solver.admm.back_off = 3.0;
        solver.admm.over_relaxation = 1.6;
        Self {
            task: TaskConfig::default(),
            solver,
        }
    }
}

fn invalid(why: String) -> ConfigError {
    ConfigError::Parse(why)
}

impl TompcConfig {
    /// True when the knot constraints are stated as one box with the distance rows in z
    /// ([`ConstraintForm::Box`], or `auto` under the linearized mode).
    pub fn box_constraint_form(&self) -> bool {
        match self.task.avoidance.constraint_form {
            ConstraintForm::Box => true,
            ConstraintForm::Polytope => false,
            ConstraintForm::Auto => self.solver.admm.mode == tompc_admm::AdmmMode::Linearized,
        }
    }

    /// Reads a whole TOML document (task keys at the top level, `[admm]`, `[shooting]`, `[qp]`
    /// for the solver). Unknown keys are errors.
    pub fn from_toml_str(text: &str) -> Result<Self, ConfigError> {
        let table: toml::Table = text.parse().map_err(|source| ConfigError::Toml {
            section: None,
            source,
        })?;
        Self::from_table(table)
    }

    /// Reads a parsed TOML table (see [`from_toml_str`](Self::from_toml_str)) with the
    /// Panda's defaults.
    pub fn from_table(table: toml::Table) -> Result<Self, ConfigError> {
        Self::from_table_for(table, &RobotDefaults::panda())
    }

    /// Reads a parsed TOML table with the defaults of a robot: `tool_frame`, `pd.kp` and
    /// `pd.kd` the table does not give are the robot's.
    pub fn from_table_for(
        mut table: toml::Table,
        robot: &RobotDefaults,
    ) -> Result<Self, ConfigError> {
        robot.fill_in(&mut table);
        let defaults = Self::default();
        let mut solver_table = toml::Table::new();
        for key in ["admm", "shooting", "qp"] {
            if let Some(v) = table.remove(key) {
                solver_table.insert(key.into(), v);
            }
        }
        let solver = if solver_table.is_empty() {
            defaults.solver
        } else {
            // start from the ToMPC defaults, then apply the user's [admm] keys
            let mut admm = toml::Table::try_from(defaults.solver.admm)
                .map_err(|e| ConfigError::Parse(e.to_string()))?;
            admm.retain(|k, v| k == "mode" || !matches!(v, toml::Value::String(_)));
            if let Some(toml::Value::Table(user)) = solver_table.get("admm") {
                for (k, v) in user {
                    admm.insert(k.clone(), v.clone());
                }
            }
            solver_table.insert("admm".into(), toml::Value::Table(admm));
            SolverConfig::from_toml_str(&solver_table.to_string())?
        };
        let task: TaskConfig =
            toml::Value::Table(table)
                .try_into()
                .map_err(|source| ConfigError::Toml {
                    section: None,
                    source,
                })?;
        let config = Self { task, solver };
        config.validate()?;
        Ok(config)
    }

    /// Rejects thresholds and weights the problem cannot use (before anything is built).
    pub fn validate(&self) -> Result<(), ConfigError> {
        let t = &self.task;
        check_timing(t)?;
        check_weights(t)?;
        check_avoidance(&t.avoidance)?;
        check_limits(&t.limits)?;
        match &t.interaction {
            Some(i) => check_interaction(i, &t.weights),
            None => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_and_overrides() {
        let c = TompcConfig::from_toml_str(
            "variant = \"oampc\"\nhorizon = 10\n[avoidance]\nd_th2 = 0.2\n[admm]\nrho = 5.0\n",
        )
        .unwrap();
        assert_eq!(c.task.variant, Variant::Oampc);
        assert_eq!(c.task.horizon, 10);
        assert_eq!(c.task.avoidance.d_th1, 0.02);
        assert_eq!(c.task.avoidance.d_th2, 0.2);
        assert_eq!(c.solver.admm.rho, 5.0);
        // ToMPC defaults survive a partial [admm]
        assert_eq!(c.solver.admm.max_iterations, 80);
        assert_eq!(c.solver.admm.mode, tompc_admm::AdmmMode::Linearized);
        let paper = TompcConfig::from_toml_str("[admm]\nmode = \"paper\"\n").unwrap();
        assert_eq!(paper.solver.admm.mode, tompc_admm::AdmmMode::Paper);
        assert_eq!(TompcConfig::default().solver.admm.rho, 2.0);
        assert_eq!(c.task.avoidance.repulsion_form, RepulsionForm::Normal);
        let p = TompcConfig::from_toml_str("[avoidance]\nrepulsion_form = \"paper\"\n").unwrap();
        assert_eq!(p.task.avoidance.repulsion_form, RepulsionForm::Paper);
    }

    #[test]
    fn rejects_bad_thresholds_weights_and_keys() {
        for bad in [
            "[avoidance]\nd_th1 = 0.1\nd_th2 = 0.05\n",
            "[avoidance]\nd_th1 = 0.1\nd_th2 = 0.1\n",
            "[weights]\ncontrol = -1.0\n",
            "[weights]\nmotion = [1, 1, -1, 1, 1, 1]\n",
            "[pd]\nkp = [1, 1, 1, 1, 1, 1, -3]\n",
            "horizon = 0\n",
            "colour = \"red\"\n",
            "variant = \"mpc\"\n",
            "[weights]\nforce = [0, 0, 1]\n[interaction]\nanchor = [0, 0, 0]\nstiffness = [0, 0, 1]\ndamping = [0, 0, 1]\n",
            "[admm]\nrho = -2.0\n",
            "[avoidance]\nrepulsion_form = \"sideways\"\n",
            "first_call_linearizations = 0\n",
            "[avoidance]\ndistance_row_scale = 0.0\n",
            "[avoidance]\ndistance_row_scale = nan\n",
            "[avoidance]\nconstraint_form = \"cube\"\n",
            "[admm]\nmode = \"fast\"\n",
            "[admm]\nover_relaxation = 2.0\n",
            "[admm]\nmax_linearizations = 0\n",
            "[admm]\nmax_iterations = 0\n",
            "[admm]\nmax_inner_iterations = 0\n",
            "[admm]\nrow_window = -1.0\n",
            "[admm]\nback_off = 11.0\n",
            "armature = [-0.1]\n",
            "joint_damping = [inf]\n",
            "[admm]\nback_off = nan\n",
            "[admm]\nstationarity_tolerance = nan\n",
            "[admm]\ndeadline_ms = inf\n",
            "[shooting]\nreg_restart = 0.0\n",
        ] {
            assert!(TompcConfig::from_toml_str(bad).is_err(), "accepted: {bad}");
        }
    }
}
