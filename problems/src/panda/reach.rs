//! The reaching problem of the tompc-vs-Crocoddyl comparison: bring the hand to a
//! placement with velocity and torque regularisation, from the Panda's home pose.

use std::f64::consts::PI;
use std::path::Path;
use std::sync::Arc;
use tompc_core::{
    Activation, ControlResidual, CostSum, DimensionError, ModelError, Problem, Stage,
    TerminalStage, Trajectory,
};
use tompc_multibody::{builder_from_urdf_str, generalized_gravity, Model, Se3};
use tompc_robot::FramePlacementResidual;
use tompc_robot::JointVelocityResidual;
use tompc_robot::RobotError;
use tompc_robot::StackedResidual;
use tompc_robot::{Integrator, RobotDynamics};

/// The Panda's home configuration used by the Crocoddyl comparison (and Crocoddyl's examples).
pub const PANDA_Q0: [f64; 7] = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785];

/// The two prismatic finger joints of the Franka Hand, locked at 0 for the 7-DoF arm.
pub const PANDA_FINGER_JOINTS: [&str; 2] = ["panda_finger_joint1", "panda_finger_joint2"];

/// Reads a Panda URDF and locks the finger joints that are movable in it at 0 (example-robot-data
/// ships them prismatic; our `problems/assets/panda.urdf` has them fixed already).
pub fn load_panda_model(path: impl AsRef<Path>) -> Result<Model, RobotError> {
    let p = path.as_ref();
    let xml = std::fs::read_to_string(p).map_err(|e| tompc_multibody::ModelBuildError::Io {
        path: p.display().to_string(),
        message: e.to_string(),
    })?;
    panda_model_from_str(&xml)
}

/// The repository's Panda URDF (`problems/assets/panda.urdf`), compiled in so that programs
/// built on tompc need no checkout at run time.
pub const PANDA_URDF: &str = include_str!("../../assets/panda.urdf");

/// [`load_panda_model`] from URDF text (e.g. [`PANDA_URDF`]).
pub fn panda_model_from_str(xml: &str) -> Result<Model, RobotError> {
    let full = Model::from_urdf_str(xml)?;
    let mut builder = builder_from_urdf_str(xml)?;
    for joint in PANDA_FINGER_JOINTS {
        if full.joint_id(joint).is_some() {
            builder.lock_joint(joint, 0.0)?;
        }
    }
    Ok(builder.build()?)
}

/// How running costs are weighted in time.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CostScaling {
    /// Running costs as written (the paper's formulation).
    None,
    /// Running costs multiplied by Δt, terminal cost not (Crocoddyl's
    /// `IntegratedActionModelEuler`).
    RunningTimesDt,
}

/// Weights of the reaching task (each multiplies a ½-weighted sum of squares).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ReachWeights {
    /// Running frame-placement weight (the comparison's: 100).
    pub placement_running: f64,
    /// Terminal frame-placement weight (the comparison's: 1000).
    pub placement_terminal: f64,
    /// Joint-velocity weight, running and terminal (the comparison's: 1).
    pub velocity: f64,
    /// Running control weight (the comparison's: 0.01).
    pub control: f64,
}

impl Default for ReachWeights {
    fn default() -> Self {
        Self {
            placement_running: 100.0,
            placement_terminal: 1000.0,
            velocity: 1.0,
            control: 0.01,
        }
    }
}

/// Everything that defines a reaching problem. [`ReachTask::issue5`] is the Crocoddyl
/// comparison's.
#[derive(Debug, Clone)]
pub struct ReachTask {
    /// Name of the tracked frame.
    pub frame: String,
    /// Target placement of the frame.
    pub target: Se3,
    /// Initial configuration (the initial velocity is zero).
    pub q0: Vec<f64>,
    /// Number of running knots T.
    pub horizon: usize,
    /// Time step Δt.
    pub dt: f64,
    /// Integrator of the dynamics.
    pub integrator: Integrator,
    /// Time weighting of the running costs.
    pub scaling: CostScaling,
    /// Cost weights.
    pub weights: ReachWeights,
    /// Build each running cost as one term over a [`StackedResidual`] (placement, velocity,
    /// control) instead of three named terms: same cost, fewer small products per knot.
    pub fused_running_cost: bool,
}

impl ReachTask {
    /// The Crocoddyl comparison's task for horizon T: frame `panda_hand`, target rotation
    /// rpy(π, 0, 0) at (0.5, 0.2, 0.4), q0 = [`PANDA_Q0`], Δt = 0.05, Crocoddyl's integrator and
    /// cost scaling.
    pub fn issue5(horizon: usize) -> Self {
        Self {
            frame: "panda_hand".into(),
            target: Se3::from_xyz_rpy([0.5, 0.2, 0.4], [PI, 0.0, 0.0]),
            q0: PANDA_Q0.to_vec(),
            horizon,
            dt: 0.05,
            integrator: Integrator::SemiImplicitEuler,
            scaling: CostScaling::RunningTimesDt,
            weights: ReachWeights::default(),
            fused_running_cost: false,
        }
    }
}

/// A built reaching problem and its warm start (x = x0 and u = g(q0) at every knot).
pub struct ReachProblem {
    /// The shooting problem.
    pub problem: Problem<RobotDynamics>,
    /// The warm start.
    pub warm_start: Trajectory,
}

/// The Crocoddyl comparison's reaching problem on `model` for `frame`, with the given horizon,
/// step, integrator and cost scaling (target, q0 and weights of [`ReachTask::issue5`]).
pub fn reach_problem(
    model: Arc<Model>,
    frame: &str,
    horizon: usize,
    dt: f64,
    integrator: Integrator,
    scaling: CostScaling,
) -> Result<ReachProblem, RobotError> {
    let task = ReachTask {
        frame: frame.into(),
        horizon,
        dt,
        integrator,
        scaling,
        ..ReachTask::issue5(horizon)
    };
    reach_problem_with(model, &task)
}

/// Builds the reaching problem described by `task`:
/// running `s·[w_p ½‖log6(M_ref⁻¹M_f(q))‖² + w_v ½‖q̇‖² + w_u ½‖u‖²]` (`s` = Δt or 1, see
/// [`CostScaling`]), terminal `w_pT ½‖log6(…)‖² + w_v ½‖q̇‖²`.
pub fn reach_problem_with(model: Arc<Model>, task: &ReachTask) -> Result<ReachProblem, RobotError> {
    let nv = model.nv();
    if task.horizon == 0 {
        return Err(RobotError::Invalid {
            name: "horizon",
            why: "must be at least 1".into(),
        });
    }
    DimensionError::check(|| "q0 (one per joint)", nv, task.q0.len()).map_err(ModelError::from)?;
    let w = &task.weights;
    for (name, v) in [
        ("placement_running weight", w.placement_running),
        ("placement_terminal weight", w.placement_terminal),
        ("velocity weight", w.velocity),
        ("control weight", w.control),
    ] {
        if !(v >= 0.0 && v.is_finite()) {
            return Err(RobotError::Invalid {
                name: "weight",
                why: format!("{name} must be finite and ≥ 0, got {v}"),
            });
        }
    }
    let frame = model.require_frame(&task.frame)?;
    let mut dynamics = RobotDynamics::new(model.clone(), task.dt, task.integrator)?;
    dynamics.track_frame(frame)?;
    let s = match task.scaling {
        CostScaling::None => 1.0,
        CostScaling::RunningTimesDt => task.dt,
    };
    let (nx, nu) = (2 * nv, nv);
    let placement = FramePlacementResidual::new(&dynamics, frame, task.target)?;
    let dynamics = Arc::new(dynamics);
    let mut stages = Vec::with_capacity(task.horizon);
    for _ in 0..task.horizon {
        let cost = if task.fused_running_cost {
            let stacked = StackedResidual::new()
                .with(placement.clone())
                .with(JointVelocityResidual::new(nv))
                .with(ControlResidual::new(vec![0.0; nu]));
            let weights = std::iter::repeat_n(s * w.placement_running, 6)
                .chain(std::iter::repeat_n(s * w.velocity, nv))
                .chain(std::iter::repeat_n(s * w.control, nu))
                .collect();
            let mut cost = CostSum::new(nx, nu);
            cost.add("reach", stacked, Activation::Quadratic { weights }, 1.0)?;
            cost
        } else {
            CostSum::new(nx, nu)
                .with("placement", placement.clone(), s * w.placement_running)?
                .with("velocity", JointVelocityResidual::new(nv), s * w.velocity)?
                .with(
                    "control",
                    ControlResidual::new(vec![0.0; nu]),
                    s * w.control,
                )?
        };
        stages.push(Stage::new(dynamics.clone(), cost));
    }
    let terminal = CostSum::new(nx, 0)
        .with("placement", placement, w.placement_terminal)?
        .with("velocity", JointVelocityResidual::new(nv), w.velocity)?;
    let mut x0 = task.q0.clone();
    x0.extend(std::iter::repeat_n(0.0, nv));
    let mut data = model.create_data();
    let g = generalized_gravity(&model, &mut data, &task.q0)?;
    let warm_start = Trajectory::constant(&x0, g.as_slice(), task.horizon);
    let problem = Problem::new(x0, stages, TerminalStage::new(dynamics, terminal))?;
    Ok(ReachProblem {
        problem,
        warm_start,
    })
}
