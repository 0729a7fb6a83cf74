//! Values that are legal but almost surely a mistake: each rule is one function returning a
//! [`Warning`] that names the key and says why. The commands print them on stderr before
//! anything runs and `summary.json` keeps them (`warnings` of every run); nothing is refused
//! here: what cannot run is an error where it is read ([`crate::scenarios::validate`], the
//! solvers' `validate`).
//!
//! [`scenario`] applies every rule to a scenario file (the `[controller]` config, the task, the
//! PD gains against the robot model, the runs' ADMM), [`solver_config`] to a solver config
//! (`configs/swap_backends.toml`), [`solve_command`] to the options of `tompc solve`.

use crate::scenarios::{tool_start, ControllerKind, ScenarioFile, TaskSpec};
use nalgebra::Vector3;
use tompc_core::ShootingSettings;
use tompc_multibody::{crba, JointType, Model};
use tompc_problems::panda::TompcConfig;
use tompc_qp_backends::QpBackendKind;
use tompc_solvers::{readable, SolverConfig};

/// A setting that runs but is almost surely not what was meant.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Warning {
    /// The key as the file writes it (`[controller.admm] max_iterations`).
    pub key: String,
    /// Why it is suspect.
    pub message: String,
}

impl Warning {
    fn new(key: &str, message: impl Into<String>) -> Self {
        Self {
            key: key.to_string(),
            message: message.into(),
        }
    }
}

impl std::fmt::Display for Warning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.key, self.message)
    }
}

/// An iteration cap at or above this is no cap (a billion nonlinear iterations is hours).
pub const ABSURD_ITERATIONS: usize = 1_000_000_000;
/// A PD gain above this (N·m/rad, N·m·s/rad) is no gain of a robot arm's joint.
pub const ABSURD_PD_GAIN: f64 = 1e6;
/// A wall-clock budget above this (s) is no budget.
pub const LONGEST_DEADLINE_S: f64 = 3600.0;

/// `n` at or above [`ABSURD_ITERATIONS`]: the cap bounds nothing, only the deadline (if any)
/// ends such a solve.
pub fn iteration_cap(key: &str, n: usize) -> Option<Warning> {
    (n >= ABSURD_ITERATIONS).then(|| {
        Warning::new(
            key,
            format!(
                "{n} iterations is no cap (≥ {ABSURD_ITERATIONS}): a solve that does not \
                 converge runs until its deadline, or for hours without one"
            ),
        )
    })
}

/// A wall-clock budget of 0 (every solve ends after its first iteration with status
/// `deadline`) or above [`LONGEST_DEADLINE_S`] (no budget at all).
pub fn deadline(key: &str, seconds: f64) -> Option<Warning> {
    if seconds == 0.0 {
        Some(Warning::new(
            key,
            "a budget of 0: every solve stops after its first iteration with status `deadline`",
        ))
    } else if seconds > LONGEST_DEADLINE_S {
        Some(Warning::new(
            key,
            format!(
                "a budget of {} s (above {LONGEST_DEADLINE_S} s) bounds nothing: remove it or \
                 give a real one",
                readable(seconds)
            ),
        ))
    } else {
        None
    }
}

/// A QP backend this build does not contain (OSQP without the cargo feature `osqp`). What
/// happens then is precise, and not silent either way: an ADMM whose knots need a QP (the
/// `polytope` constraint form) fails to build with an error naming the backend and the
/// feature; one whose sets all project in closed form (the `box` form) never calls a backend,
/// so the name has no effect: that case is this warning. `needs_qp` says which case it is.
pub fn qp_backend_missing(key: &str, kind: QpBackendKind, needs_qp: bool) -> Option<Warning> {
    if kind.is_available() {
        return None;
    }
    let outcome = if needs_qp {
        "the run's knot sets need a QP, so building its ADMM fails (an error)"
    } else {
        "the run's knot sets all project in closed form (boxes), so no backend is called and \
         the name has no effect"
    };
    Some(Warning::new(
        key,
        format!(
            "{} is not in this build (it needs the cargo feature `{}`): {outcome}",
            crate::quoted(kind.name()),
            kind.name()
        ),
    ))
}

/// Where the arm's reach is measured from and how far it goes: the origin of the first joint
/// of the tool frame's chain (it does not move with q: its parent is the fixed base) and the
/// sum of the chain's link lengths beyond it, read from the model: the joint placements'
/// offsets, the tool frame's offset and the stroke of every prismatic joint. No point the tool
/// reaches is farther from the centre (triangle inequality). `None` when the frame is on the
/// base or a prismatic joint of the chain has no finite limits.
pub fn arm_reach(model: &Model, frame: usize) -> Option<(Vector3<f64>, f64)> {
    let f = model.frames().get(frame)?;
    let joints = model.joints();
    let mut radius = f.placement.t.norm();
    let mut j = f.parent?;
    loop {
        let joint = &joints[j];
        if joint.kind == JointType::Prismatic {
            let stroke = joint.limits.lower.abs().max(joint.limits.upper.abs());
            if !stroke.is_finite() {
                return None;
            }
            radius += stroke;
        }
        match joint.parent {
            Some(p) => {
                radius += joint.placement.t.norm();
                j = p;
            }
            None => return Some((joint.placement.t, radius)),
        }
    }
}

/// A task target farther from the arm's base than its reach ([`arm_reach`]): the tool cannot
/// get there in any configuration, the MPC tracks an unreachable pose at full stretch.
pub fn target_beyond_reach(
    key: &str,
    model: &Model,
    frame: usize,
    target: &Vector3<f64>,
) -> Option<Warning> {
    let (centre, reach) = arm_reach(model, frame)?;
    let d = (target - centre).norm();
    (d > reach).then(|| {
        Warning::new(
            key,
            format!(
                "the target {:.3} m from the arm's first joint is beyond its reach of {:.3} m \
                 (the sum of its link lengths): the tool cannot get there",
                d, reach
            ),
        )
    })
}

/// PD gains above [`ABSURD_PD_GAIN`].
pub fn pd_gain_absurd(key: &str, gains: &[f64]) -> Option<Warning> {
    let (i, g) = gains
        .iter()
        .copied()
        .enumerate()
        .find(|(_, g)| g.abs() > ABSURD_PD_GAIN)?;
    Some(Warning::new(
        key,
        format!(
            "entry {i} = {} is above {} : no joint of an arm takes such a gain",
            readable(g),
            readable(ABSURD_PD_GAIN)
        ),
    ))
}

/// Joint `i` whose PD loop at the plant step `h` is unstable. The rule: the PD torque
/// `−k_p q − k_d q̇` on a joint of effective inertia `m`, stepped by the plant's
/// semi-implicit Euler (its default integrator: v⁺ = v + h·τ/m, q⁺ = q + h·v⁺), has the
/// characteristic polynomial z² − (2 − a − b) z + (1 − a) with a = h k_d/m, b = h² k_p/m,
/// whose roots lie in the unit circle (Jury) iff a < 2 and 2a + b < 4. The effective inertia
/// is the smallest the joint can feel at q0: `1/(M⁻¹)_ii`, the joint's inertia with every
/// other joint free (M from CRBA on `model`, which is the *plant's*: its mass scaling and
/// rotor armature included), which is at most `M_ii`. Only q0 is checked (the inertia changes
/// with q); friction is left out (it only adds damping, which the rule would count against
/// `a`); RK4 tolerates about 1.4× larger gains, so the rule errs on the safe side there. A
/// loop this stiff is kept bounded only by the torque clamp: it chatters at the limits instead
/// of tracking.
pub fn pd_loop_unstable(
    key: &str,
    model: &Model,
    q0: &[f64],
    kp: &[f64],
    kd: &[f64],
    h: f64,
) -> Option<Warning> {
    let mut data = model.create_data();
    let m = crba(model, &mut data, q0).ok()?.clone();
    let inv = m.try_inverse()?;
    let nv = model.nv();
    (0..nv).find_map(|i| {
        let (kp, kd) = (*kp.get(i)?, *kd.get(i)?);
        let inertia = 1.0 / inv[(i, i)];
        let (a, b) = (h * kd / inertia, h * h * kp / inertia);
        (inertia.is_finite() && !(a < 2.0 && 2.0 * a + b < 4.0)).then(|| {
            Warning::new(
                key,
                format!(
                    "joint {i} ({}): k_p = {}, k_d = {} make the {} Hz PD loop unstable on its \
                     effective inertia {:.3e} kg·m² at q0 (stable needs h·k_d/m < 2 and \
                     2h·k_d/m + h²·k_p/m < 4, here {:.3} and {:.3})",
                    model.joints()[i].name,
                    readable(kp),
                    readable(kd),
                    readable(1.0 / h),
                    inertia,
                    a,
                    2.0 * a + b
                ),
            )
        })
    })
}

/// The plan's knot step finer than the plant step: the MPC plans motions between two plant
/// steps that the plant never sees (an MPC *period* below the plant step is refused where the
/// scenario is read; this is the knot grid).
pub fn knot_step_below_plant_step(key: &str, dt: f64, plant_dt: f64) -> Option<Warning> {
    (dt < plant_dt).then(|| {
        Warning::new(
            key,
            format!(
                "the knot step {} s is finer than the plant step {} s: the MPC runs faster than \
                 the plant it controls",
                readable(dt),
                readable(plant_dt)
            ),
        )
    })
}

/// One knot step longer than the scenario: the run ends before the plan's first knot.
pub fn knot_step_beyond_duration(key: &str, dt: f64, duration: f64) -> Option<Warning> {
    (dt > duration).then(|| {
        Warning::new(
            key,
            format!(
                "the knot step {} s is longer than the scenario's duration {} s: the run ends \
                 before the plan's first knot",
                readable(dt),
                readable(duration)
            ),
        )
    })
}

/// The iteration caps and deadline of a shooting solver's settings in `section`.
fn shooting_settings(section: &str, s: &ShootingSettings, out: &mut Vec<Warning>) {
    out.extend(iteration_cap(
        &format!("{section} max_iterations"),
        s.max_iterations,
    ));
    if let Some(ms) = s.deadline_ms {
        out.extend(deadline(&format!("{section} deadline_ms"), ms / 1e3));
    }
}

/// The solver half of a config: iteration caps, deadlines and the QP backend; `prefix` is
/// where its sections sit (`""` in a solver config, `"controller."` in a scenario file).
/// `needs_qp`: whether the problem it solves has knot sets without a closed-form projection.
pub fn solver_config(prefix: &str, c: &SolverConfig, needs_qp: bool) -> Vec<Warning> {
    let mut out = Vec::new();
    let admm = format!("[{prefix}admm]");
    let a = &c.admm;
    for (key, n) in [
        ("max_iterations", a.max_iterations),
        ("max_linearizations", a.max_linearizations),
        ("max_inner_iterations", a.max_inner_iterations),
        ("shooting_iterations", a.shooting_iterations),
    ] {
        out.extend(iteration_cap(&format!("{admm} {key}"), n));
    }
    if let Some(ms) = a.deadline_ms {
        out.extend(deadline(&format!("{admm} deadline_ms"), ms / 1e3));
    }
    shooting_settings(
        &format!("[{prefix}shooting]"),
        &c.shooting_settings,
        &mut out,
    );
    // one z-step QP runs to the backend's own cap: the ADMM's deadline is checked between calls
    if let Some(n) = c.qp.max_iterations {
        out.extend(iteration_cap(&format!("[{prefix}qp] max_iterations"), n));
    }
    out.extend(qp_backend_missing(
        &format!("{admm} qp_backend"),
        c.qp_backend,
        needs_qp,
    ));
    out
}

/// The `tompc solve` options.
pub fn solve_command(max_iterations: usize, deadline_ms: Option<f64>) -> Vec<Warning> {
    let mut out = Vec::new();
    out.extend(iteration_cap("--max-iterations", max_iterations));
    if let Some(ms) = deadline_ms {
        out.extend(deadline("--deadline-ms", ms / 1e3));
    }
    out
}

/// The task's points farthest apart, for the reach check: the goal of a reach, the points of
/// a lemniscate or a wiping circle (sampled), nothing for a force task (it holds the start).
fn task_targets(task: &TaskSpec, start: &Vector3<f64>) -> (&'static str, Vec<Vector3<f64>>) {
    const SAMPLES: usize = 64;
    let around = |f: &dyn Fn(f64) -> Vector3<f64>| -> Vec<Vector3<f64>> {
        (0..SAMPLES)
            .map(|k| f(std::f64::consts::TAU * k as f64 / SAMPLES as f64))
            .collect()
    };
    match task {
        TaskSpec::Reach { goal_offset } => (
            "[task] goal_offset",
            vec![start + Vector3::from(*goal_offset)],
        ),
        TaskSpec::Lemniscate { half_width, .. } => (
            "[task] half_width",
            around(&|s| {
                let d = 1.0 + s.sin().powi(2);
                start
                    + Vector3::new(
                        half_width * s.sin() * s.cos() / d,
                        half_width * s.cos() / d,
                        0.0,
                    )
            }),
        ),
        TaskSpec::Wipe { radius, .. } => (
            "[task] radius",
            around(&|s| start + Vector3::new(radius * (s.cos() - 1.0), radius * s.sin(), 0.0)),
        ),
        TaskSpec::Force { .. } => ("[task]", Vec::new()),
    }
}

/// The controller config's own rules: iteration caps, deadlines, the knot step, the PD gains.
fn controller(file: &ScenarioFile, c: &TompcConfig, out: &mut Vec<Warning>) {
    let t = &c.task;
    for (key, n) in [
        ("barrier_iterations", t.barrier_iterations),
        ("first_call_iterations", t.first_call_iterations),
        ("first_call_linearizations", t.first_call_linearizations),
    ] {
        out.extend(iteration_cap(&format!("[controller] {key}"), n));
    }
    out.extend(knot_step_below_plant_step(
        "[controller] dt",
        t.dt,
        file.plant.dt,
    ));
    out.extend(knot_step_beyond_duration(
        "[controller] dt",
        t.dt,
        file.header.duration,
    ));
    out.extend(pd_gain_absurd("[controller.pd] kp", &t.pd.kp));
    out.extend(pd_gain_absurd("[controller.pd] kd", &t.pd.kd));
    let model = &file.robot.model;
    let nv = model.nv();
    let gains = tompc_problems::per_joint::expand("kp", &t.pd.kp, nv, false)
        .ok()
        .flatten()
        .zip(
            tompc_problems::per_joint::expand("kd", &t.pd.kd, nv, false)
                .ok()
                .flatten(),
        );
    // the loop runs on the plant: its model carries the plant's mass scaling and armature
    let q0 = &file.robot.q0;
    let plant = tompc_sim::Plant::new(model, &file.plant, q0, &vec![0.0; nv]);
    if let (Some((kp, kd)), Ok(plant)) = (gains, plant) {
        out.extend(pd_loop_unstable(
            "[controller.pd]",
            plant.model(),
            q0,
            &kp,
            &kd,
            file.plant.dt,
        ));
    }
}

/// Every rule on a parsed scenario file, each warning once (a rule that fires for several
/// runs alike is told once).
pub fn scenario(file: &ScenarioFile) -> Vec<Warning> {
    let mut out = Vec::new();
    if let Some(d) = file.header.deadline {
        out.extend(deadline("[scenario] deadline", d));
    }
    let model = &file.robot.model;
    let frame_name = &file.controller.task.tool_frame;
    if let (Some(frame), Ok(start)) = (
        model.frame_id(frame_name),
        tool_start(model, frame_name, &file.robot.q0),
    ) {
        let (key, targets) = task_targets(&file.task, &start.t);
        if let Some((centre, _)) = arm_reach(model, frame) {
            // the farthest target is the one to name
            let farthest = targets
                .iter()
                .max_by(|a, b| (*a - centre).norm().total_cmp(&(*b - centre).norm()));
            if let Some(p) = farthest {
                out.extend(target_beyond_reach(key, model, frame, p));
            }
        }
    }
    controller(file, &file.controller, &mut out);
    let mut solver_warned = false;
    for run in &file.runs {
        if run.controller != ControllerKind::Mpc {
            continue;
        }
        let mut c = file.controller.clone();
        crate::scenarios::apply_overrides(&mut c, run);
        if !c.task.variant.uses_admm() {
            continue;
        }
        for w in solver_config("controller.", &c.solver, !c.box_constraint_form()) {
            if !out.contains(&w) {
                out.push(w);
            }
        }
        solver_warned = true;
    }
    if !solver_warned {
        // no ADMM run: its caps still bound the FDDP-barrier's shooting settings
        let mut s = Vec::new();
        shooting_settings(
            "[controller.shooting]",
            &file.controller.solver.shooting_settings,
            &mut s,
        );
        out.extend(s);
    }
    out
}
