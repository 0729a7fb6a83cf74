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
    nonlinear_effects, Model, ReferenceFrame,
};
use tompc_problems::panda::{TompcConfig, PANDA_Q0};
use tompc_sim::Plant;

/// Cartesian stiffness [N/m] and damping [N·s/m] of the motion directions.
const K_CART: f64 = 800.0;
const D_CART: f64 = 60.0;
/// Gain on the interaction model's force error.
const K_FORCE: f64 = 0.5;
/// Joint-space posture spring and damping.
const K_POSTURE: f64 = 5.0;
const D_JOINT: f64 = 2.0;

/// Runs the ID controller on `plant` for the settings' duration, logging like the MPC loop.
pub fn run_id_controller(
    model: &Model,
    config: &TompcConfig,
    reference: Box<dyn TaskReference>,
    plant: &mut Plant,
    settings: &ClosedLoopSettings,
) -> Result<RunLog> {
    let nv = model.nv();
    let frame = model.require_frame(&config.task.tool_frame)?;
    let inter = config.task.interaction.clone();
    let force_dirs: Vec<usize> = (0..3)
        .filter(|&k| inter.is_some() && config.task.weights.force[k] > 0.0)
        .collect();
    let tau_max = model.effort_limits();
    let mut data = model.create_data();
    let mut jac = DMatrix::zeros(6, nv);
    let steps = (settings.duration / plant.dt()).round() as usize;
    let mut rows = Vec::new();
    let mut summary = RunSummary {
        min_distance_m: f64::INFINITY,
        ..Default::default()
    };
    let (mut pos_sum, mut pos_sq, mut f_sum, mut f_sq, mut f_n) = (0.0, 0.0, 0.0, 0.0, 0usize);
    let (mut tau, mut q, mut qd, mut h) =
        (vec![0.0; nv], vec![0.0; nv], vec![0.0; nv], vec![0.0; nv]);
    let (mut time_sum, mut time_max) = (0.0, 0.0f64);
    for step in 0..steps {
        let t0 = std::time::Instant::now();
        let t = plant.time();
        // the controller sees the sensors; errors are measured on the true state
        let measured = plant.measured_state();
        q.copy_from_slice(&measured[..nv]);
        qd.copy_from_slice(&measured[nv..]);
        forward_kinematics_velocity(model, &mut data, &q, &qd)?;
        let pose = frame_placement(model, &data, frame)?;
        let vel = frame_velocity(model, &data, frame, ReferenceFrame::LocalWorldAligned)?;
        frame_jacobian(
            model,
            &data,
            frame,
            ReferenceFrame::LocalWorldAligned,
            &mut jac,
        )?;
        let p = pose.t;
        let v = Vector3::new(vel[0], vel[1], vel[2]);
        let target = reference.pose(t);
        let f_ref = reference.force(t);
        let mut w = Vector3::zeros();
        for k in 0..3 {
            if force_dirs.contains(&k) {
                let predicted = inter
                    .as_ref()
                    .map(|i| i.stiffness[k] * (i.anchor[k] - p[k]) - i.damping[k] * v[k])
                    .unwrap_or(0.0);
                w[k] = -f_ref[k] - K_FORCE * (f_ref[k] - predicted);
            } else {
                w[k] = K_CART * (target.t[k] - p[k]) - D_CART * v[k];
            }
        }
        h.copy_from_slice(nonlinear_effects(model, &mut data, &q, &qd)?.as_slice());
        for j in 0..nv {
            let jt_w: f64 = (0..3).map(|k| jac[(k, j)] * w[k]).sum();
            tau[j] = (h[j] + jt_w - D_JOINT * qd[j] + K_POSTURE * (PANDA_Q0[j] - q[j]))
                .clamp(-tau_max[j], tau_max[j]);
        }
        let dt = t0.elapsed().as_secs_f64();
        time_sum += dt;
        time_max = time_max.max(dt);
        let true_pose = plant.frame_pose(frame)?;
        let pt = true_pose.t;
        let err2: f64 = (0..3)
            .filter(|k| !force_dirs.contains(k))
            .map(|k| (pt[k] - target.t[k]).powi(2))
            .sum();
        pos_sum += err2.sqrt();
        pos_sq += err2;
        summary.final_position_error_m = err2.sqrt();
        let force = plant
            .contact_force()
            .map(|c| c.force_world)
            .unwrap_or([0.0; 3]);
        for &k in &force_dirs {
            let e = force[k] - f_ref[k];
            f_sum += e.abs();
            f_sq += e * e;
            f_n += 1;
        }
        if step % settings.log_every == 0 {
            rows.push(LogRow {
                t,
                q: plant.q().to_vec(),
                qd: plant.v().to_vec(),
                tau_des: tau.clone(),
                tau_mpc: tau.clone(),
                tau_pd: vec![0.0; nv],
                tau_applied: plant.tau_applied().to_vec(),
                tool: [pt.x, pt.y, pt.z],
                tool_quaternion: tompc_mpc::quaternion(&true_pose),
                reference: [target.t.x, target.t.y, target.t.z],
                force,
                force_reference: f_ref,
                distances: Vec::new(),
                solve_time_s: 0.0,
                iterations: 0,
                primal_residual: 0.0,
                xi: 1.0,
            });
        }
        plant.step(&tau)?;
    }
    let n = steps.max(1) as f64;
    summary.controller.mpc_calls = steps;
    summary.controller.avg_solve_time_s = time_sum / n;
    summary.controller.max_solve_time_s = time_max;
    summary.position_error_mean_m = pos_sum / n;
    summary.position_error_rms_m = (pos_sq / n).sqrt();
    if f_n > 0 {
        summary.force_error_mean_n = Some(f_sum / f_n as f64);
        summary.force_error_rms_n = Some((f_sq / f_n as f64).sqrt());
    }
    Ok(RunLog {
        pair_names: Vec::new(),
        rows,
        summary,
    })
}
