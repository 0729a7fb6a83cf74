//! The instantaneous inverse-dynamics baseline of Scenario 3: no horizon, no planning. Each
//! 1 kHz step computes `τ = h(q, q̇) + J_cᵀ w − D q̇ + K (q₀ − q)`, where `w` is a Cartesian
//! spring-damper towards the reference in the motion directions and the force reference fed
//! forward (the environment must push back with F_ref, so the robot pushes with −F_ref) plus a
//! correction by the interaction model's predicted force in the force directions.

use anyhow::Result;
use nalgebra::{DMatrix, Vector3};
use tompc_mpc::{ClosedLoopSettings, LogRow, RunLog, RunSummary, TaskReference};
use tompc_multibody::{
    forward_kinematics_velocity, frame_jacobian, frame_placement, frame_velocity,
    nonlinear_effects, Data, Model, ReferenceFrame, Se3,
};
use tompc_problems::panda::{InteractionConfig, TompcConfig};
use tompc_sim::Plant;

/// Cartesian stiffness (N/m) and damping (N·s/m) of the motion directions.
const K_CART: f64 = 800.0;
const D_CART: f64 = 60.0;
/// Gain on the interaction model's force error.
const K_FORCE: f64 = 0.5;
/// Joint-space posture spring and damping.
const K_POSTURE: f64 = 5.0;
const D_JOINT: f64 = 2.0;

/// Runs the ID controller on `plant` for the settings' duration, logging like the MPC loop;
/// its posture spring pulls towards `q0`.
pub fn run_id_controller(
    model: &Model,
    config: &TompcConfig,
    q0: &[f64],
    reference: Box<dyn TaskReference>,
    plant: &mut Plant,
    settings: &ClosedLoopSettings,
) -> Result<RunLog> {
    let mut law = IdLaw::new(model, config, q0)?;
    let steps = (settings.duration / plant.dt()).round() as usize;
    let mut rows = Vec::new();
    let mut summary = RunSummary {
        min_distance_m: f64::INFINITY,
        ..Default::default()
    };
    let mut sums = ErrorSums::default();
    for step in 0..steps {
        let t0 = std::time::Instant::now();
        let t = plant.time();
        // the controller sees the sensors; errors are measured on the true state
        let (target, f_ref) = law.torque(plant.measured_state(), reference.as_ref(), t)?;
        sums.add_time(t0.elapsed().as_secs_f64());
        let tool = plant.frame_pose(law.frame)?;
        summary.final_position_error_m = sums.add_position(&tool, &target, &law.force_dirs);
        let force = plant
            .contact_force()
            .map(|c| c.force_world)
            .unwrap_or([0.0; 3]);
        sums.add_force(&force, &f_ref, &law.force_dirs);
        if step % settings.log_every == 0 {
            let sample = Sample {
                t,
                tool,
                target,
                force,
                f_ref,
            };
            rows.push(sample.row(&law.tau, plant));
        }
        plant.step(&law.tau)?;
    }
    sums.finish(steps, &mut summary);
    Ok(RunLog {
        pair_names: Vec::new(),
        rows,
        summary,
        replay: Default::default(),
    })
}

/// The control law with its model, gains' directions and buffers.
struct IdLaw<'m> {
    model: &'m Model,
    frame: usize,
    inter: Option<InteractionConfig>,
    /// The force-controlled directions (the rest are motion-controlled).
    force_dirs: Vec<usize>,
    tau_max: Vec<f64>,
    /// The posture the joint spring pulls towards.
    posture: Vec<f64>,
    data: Data,
    jac: DMatrix<f64>,
    q: Vec<f64>,
    qd: Vec<f64>,
    h: Vec<f64>,
    /// The last torque command.
    tau: Vec<f64>,
}

impl<'m> IdLaw<'m> {
    fn new(model: &'m Model, config: &TompcConfig, q0: &[f64]) -> Result<Self> {
        let nv = model.nv();
        let inter = config.task.interaction.clone();
        let force_dirs: Vec<usize> = (0..3)
            .filter(|&k| inter.is_some() && config.task.weights.force[k] > 0.0)
            .collect();
        Ok(Self {
            model,
            frame: model.require_frame(&config.task.tool_frame)?,
            inter,
            force_dirs,
            tau_max: model.effort_limits(),
            posture: q0.to_vec(),
            data: model.create_data(),
            jac: DMatrix::zeros(6, nv),
            q: vec![0.0; nv],
            qd: vec![0.0; nv],
            h: vec![0.0; nv],
            tau: vec![0.0; nv],
        })
    }

    /// The command at the measured state `(q, q̇)` and time `t` into `self.tau`; returns the
    /// reference pose and force it aimed at.
    fn torque(
        &mut self,
        measured: &[f64],
        reference: &dyn TaskReference,
        t: f64,
    ) -> Result<(Se3, [f64; 3])> {
        let (model, frame, nv) = (self.model, self.frame, self.q.len());
        self.q.copy_from_slice(&measured[..nv]);
        self.qd.copy_from_slice(&measured[nv..]);
        let (q, qd) = (&self.q, &self.qd);
        forward_kinematics_velocity(model, &mut self.data, q, qd)?;
        let pose = frame_placement(model, &self.data, frame)?;
        let vel = frame_velocity(model, &self.data, frame, ReferenceFrame::LocalWorldAligned)?;
        frame_jacobian(
            model,
            &self.data,
            frame,
            ReferenceFrame::LocalWorldAligned,
            &mut self.jac,
        )?;
        let p = pose.t;
        let v = Vector3::new(vel[0], vel[1], vel[2]);
        let target = reference.pose(t);
        let f_ref = reference.force(t);
        let w = self.wrench(&p, &v, &target, &f_ref);
        self.h
            .copy_from_slice(nonlinear_effects(model, &mut self.data, q, qd)?.as_slice());
        for j in 0..nv {
            let jt_w: f64 = (0..3).map(|k| self.jac[(k, j)] * w[k]).sum();
            self.tau[j] = (self.h[j] + jt_w - D_JOINT * qd[j]
                + K_POSTURE * (self.posture[j] - q[j]))
                .clamp(-self.tau_max[j], self.tau_max[j]);
        }
        Ok((target, f_ref))
    }

    /// The Cartesian wrench on the tool at position `p`, velocity `v`: the force reference fed
    /// forward and corrected in the force directions, a spring-damper to `target` in the others.
    fn wrench(
        &self,
        p: &Vector3<f64>,
        v: &Vector3<f64>,
        target: &Se3,
        f_ref: &[f64; 3],
    ) -> Vector3<f64> {
        let mut w = Vector3::zeros();
        for k in 0..3 {
            if self.force_dirs.contains(&k) {
                let predicted = self
                    .inter
                    .as_ref()
                    .map(|i| i.stiffness[k] * (i.anchor[k] - p[k]) - i.damping[k] * v[k])
                    .unwrap_or(0.0);
                w[k] = -f_ref[k] - K_FORCE * (f_ref[k] - predicted);
            } else {
                w[k] = K_CART * (target.t[k] - p[k]) - D_CART * v[k];
            }
        }
        w
    }
}

/// Running sums of the tracking errors and the control law's wall-clock time.
#[derive(Default)]
struct ErrorSums {
    pos_sum: f64,
    pos_sq: f64,
    f_sum: f64,
    f_sq: f64,
    f_n: usize,
    time_sum: f64,
    time_max: f64,
}

impl ErrorSums {
    fn add_time(&mut self, dt: f64) {
        self.time_sum += dt;
        self.time_max = self.time_max.max(dt);
    }

    /// Adds the position error of the true `tool` pose in the motion directions; returns it.
    fn add_position(&mut self, tool: &Se3, target: &Se3, force_dirs: &[usize]) -> f64 {
        let pt = tool.t;
        let err2: f64 = (0..3)
            .filter(|k| !force_dirs.contains(k))
            .map(|k| (pt[k] - target.t[k]).powi(2))
            .sum();
        self.pos_sum += err2.sqrt();
        self.pos_sq += err2;
        err2.sqrt()
    }

    fn add_force(&mut self, force: &[f64; 3], f_ref: &[f64; 3], force_dirs: &[usize]) {
        for &k in force_dirs {
            let e = force[k] - f_ref[k];
            self.f_sum += e.abs();
            self.f_sq += e * e;
            self.f_n += 1;
        }
    }

    /// Means, RMS and the call counts over `steps` into `summary`.
    fn finish(&self, steps: usize, summary: &mut RunSummary) {
        let n = steps.max(1) as f64;
        summary.controller.mpc_calls = steps;
        summary.controller.avg_solve_time_s = self.time_sum / n;
        summary.controller.max_solve_time_s = self.time_max;
        summary.position_error_mean_m = self.pos_sum / n;
        summary.position_error_rms_m = (self.pos_sq / n).sqrt();
        if self.f_n > 0 {
            summary.force_error_mean_n = Some(self.f_sum / self.f_n as f64);
            summary.force_error_rms_n = Some((self.f_sq / self.f_n as f64).sqrt());
        }
    }
}

/// One logged instant: the true tool pose and force, and what the law aimed at.
struct Sample {
    t: f64,
    tool: Se3,
    target: Se3,
    force: [f64; 3],
    f_ref: [f64; 3],
}

impl Sample {
    fn row(&self, tau: &[f64], plant: &Plant) -> LogRow {
        let (pt, target) = (self.tool.t, &self.target);
        LogRow {
            t: self.t,
            q: plant.q().to_vec(),
            qd: plant.v().to_vec(),
            tau_des: tau.to_vec(),
            tau_mpc: tau.to_vec(),
            tau_pd: vec![0.0; tau.len()],
            tau_applied: plant.tau_applied().to_vec(),
            tool: [pt.x, pt.y, pt.z],
            tool_quaternion: tompc_mpc::quaternion(&self.tool),
            reference: [target.t.x, target.t.y, target.t.z],
            force: self.force,
            force_reference: self.f_ref,
            distances: Vec::new(),
            solve_time_s: 0.0,
            iterations: 0,
            primal_residual: 0.0,
            xi: 1.0,
        }
    }
}
