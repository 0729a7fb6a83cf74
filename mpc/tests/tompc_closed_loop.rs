//! Closed-loop runs of ToMPC on the simulated Panda (release mode): reaching past a sphere with
//! model mismatch, pressing on a surface with a force reference, and bad input.

mod common;
use common::*;
use nalgebra::{Matrix3, Vector3};
use std::sync::Arc;
use tompc_mpc::{
    run_closed_loop, ClosedLoopError, ClosedLoopSettings, ControllerError, ControllerSettings,
    FnReference, Mpc, PlantController, RunLog, TompcMpc,
};
use tompc_multibody::{Model, Obstacle, Se3, Shape};
use tompc_problems::panda::{InteractionConfig, TompcConfig, Variant, PANDA_Q0};
use tompc_sim::{Mismatch, Plant, PlantConfig, SurfaceConfig};

/// The controller at the default plant-rate settings.
fn at_plant_rate(mpc: Mpc<TompcMpc>) -> PlantController<TompcMpc> {
    PlantController::new(mpc, ControllerSettings::default()).unwrap()
}

fn env_f64(name: &str, default: f64) -> f64 {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

fn ball(centre: Vector3<f64>) -> Obstacle {
    Obstacle {
        name: "ball".into(),
        shape: Shape::Sphere { radius: 0.05 },
        pose: Se3::new(Matrix3::identity(), centre),
    }
}

#[test]
fn reaching_past_a_sphere_with_model_mismatch() {
    let model = panda();
    let start = tool_start(&model);
    let mut goal = start;
    goal.t += Vector3::new(0.0, 0.3, -0.1);
    // a ball beside the path: inside d_th2 of the links on the way, clear of the goal
    let obstacle = ball(start.t + Vector3::new(0.1, 0.25, 0.1));
    let config = TompcConfig::default();
    assert_eq!(config.task.variant, Variant::Tompc);
    assert_eq!(config.solver.admm.rho, 2.0);
    let mpc = Mpc::tompc(
        model.clone(),
        &config,
        vec![obstacle],
        Box::new(goal),
        &x0(),
    )
    .unwrap();
    let plant_config = PlantConfig {
        mismatch: Mismatch {
            mass_scale: vec![1.1, 0.9, 1.1, 0.9, 1.1, 0.9, 1.1],
            viscous_friction: vec![0.5; 7],
            coulomb_friction: vec![0.3; 7],
            ..Default::default()
        },
        ..Default::default()
    };
    let mut plant = Plant::new(&model, &plant_config, &PANDA_Q0, &[0.0; 7]).unwrap();
    let settings = ClosedLoopSettings {
        duration: 3.0,
        ..Default::default()
    };
    let run = run_closed_loop(&mut at_plant_rate(mpc), &mut plant, None, &settings).unwrap();
    let s = &run.summary;
    eprintln!("{s:#?}");
    assert_eq!(
        s.controller.refused_calls, 0,
        "{:?}",
        s.controller.first_error
    );
    assert!(
        s.min_distance_m >= 0.02 - 1e-3,
        "min distance {}",
        s.min_distance_m
    );
    assert!(
        s.min_distance_m < 0.10,
        "the ball should be in the repulsive region on the way"
    );
    assert!(
        s.final_position_error_m <= 0.01,
        "final error {}",
        s.final_position_error_m
    );
    assert_eq!(s.controller.mpc_calls, 60);
    assert!(
        s.controller.avg_solve_time_s > 0.0
            && s.controller.max_solve_time_s >= s.controller.avg_solve_time_s
    );
    let mut csv = Vec::new();
    run.write_csv(&mut csv).unwrap();
    let text = String::from_utf8(csv).unwrap();
    assert_eq!(text.lines().count(), run.rows.len() + 1);
    assert!(text.lines().next().unwrap().contains("d[") && !text.contains("NaN"));
}

/// The contact scene: a horizontal surface just under the tool, the interaction model with the
/// surface's stiffness, the force direction (world z) force-controlled and free in Q_m.
fn contact_setup(force: f64) -> (Arc<Model>, TompcConfig, PlantConfig, Se3) {
    let model = panda();
    let start = tool_start(&model);
    let surface_z = start.t.z - 0.0005;
    let stiffness = env_f64("KS", 3000.0);
    let damping = env_f64("DS", 100.0);
    let mut config = TompcConfig::default();
    config.task.variant = Variant::Oampc;
    config.task.weights.motion = [100.0, 100.0, 0.0, 10.0, 10.0, 10.0];
    config.task.weights.force = [0.0, 0.0, env_f64("WF", 0.5)];
    config.task.interaction = Some(InteractionConfig {
        anchor: [start.t.x, start.t.y, surface_z],
        stiffness: [0.0, 0.0, stiffness],
        damping: [0.0, 0.0, damping],
        unilateral: None,
    });
    let plant = PlantConfig {
        surface: Some(SurfaceConfig {
            point: [start.t.x, start.t.y, surface_z],
            normal: [0.0, 0.0, 1.0],
            stiffness,
            damping,
            ..Default::default()
        }),
        ..Default::default()
    };
    let _ = force;
    (model, config, plant, start)
}

#[test]
fn pressing_with_a_constant_force_reference_settles_at_it() {
    let (model, config, plant_config, start) = contact_setup(10.0);
    let reference = FnReference {
        pose: move |_t: f64| start,
        force: |_t: f64| [0.0, 0.0, 10.0],
    };
    let mpc = Mpc::tompc(model.clone(), &config, vec![], Box::new(reference), &x0()).unwrap();
    let mut plant = Plant::new(&model, &plant_config, &PANDA_Q0, &[0.0; 7]).unwrap();
    let settings = ClosedLoopSettings {
        duration: env_f64("DUR", 3.0),
        ..Default::default()
    };
    let run = run_closed_loop(&mut at_plant_rate(mpc), &mut plant, None, &settings).unwrap();
    let s = &run.summary;
    eprintln!("{s:#?}");
    for r in run.rows.iter().step_by(25) {
        eprintln!("t {:.2} fz {:.3} z {:.4}", r.t, r.force[2], r.tool[2]);
    }
    assert_eq!(
        s.controller.refused_calls, 0,
        "{:?}",
        s.controller.first_error
    );
    let tail: Vec<f64> = run
        .rows
        .iter()
        .filter(|r| r.t >= settings.duration - 0.5)
        .map(|r| r.force[2])
        .collect();
    let (lo, hi) = tail
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), f| {
            (a.min(*f), b.max(*f))
        });
    assert!(
        lo >= 9.0 && hi <= 11.0,
        "settled force in [{lo:.3}, {hi:.3}] N"
    );
    assert!(s.force_error_rms_n.is_some());
}

/// NaN, short states, times that are not times and states no arm has are typed errors; the
/// controller recovers afterwards.
#[test]
fn bad_states_and_times_give_typed_errors() {
    let model = panda();
    let start = tool_start(&model);
    // NaN in the measured state: typed error, no panic
    let config = TompcConfig::default();
    let mut mpc = Mpc::tompc(model.clone(), &config, vec![], Box::new(start), &x0()).unwrap();
    let mut bad = x0();
    bad[3] = f64::NAN;
    assert!(mpc.step(0.0, &bad).is_err());
    assert!(mpc.step(0.0, &x0()[..10]).is_err());
    assert!(mpc.step(0.0, &x0()).is_ok(), "the controller recovers");
    // times that are not times, and states no arm has
    for t in [f64::NAN, f64::INFINITY, -5.0] {
        assert!(mpc.step(t, &x0()).is_err(), "t = {t}");
    }
    let mut huge = x0();
    huge[0] = 1e12;
    assert!(mpc.step(0.05, &huge).is_err());
    let mut fast = x0();
    fast[7 + 2] = 1e6;
    assert!(mpc.step(0.05, &fast).is_err());
    assert!(mpc.step(0.05, &x0()).is_ok());
    assert!(mpc.step(0.01, &x0()).is_err(), "time went back");
    mpc.problem_mut()
        .set_state_limits(f64::INFINITY, f64::INFINITY)
        .unwrap();
    assert!(mpc.problem_mut().set_state_limits(0.0, 1.0).is_err());
}

/// Runs `mpc` at the plant rate on a default plant from the Panda's start for `duration` s.
fn run_from_start(
    model: &Model,
    mpc: Mpc<TompcMpc>,
    duration: f64,
) -> (RunLog, PlantController<TompcMpc>, Plant) {
    let mut plant = Plant::new(model, &PlantConfig::default(), &PANDA_Q0, &[0.0; 7]).unwrap();
    let mut mpc = at_plant_rate(mpc);
    let run = run_closed_loop(
        &mut mpc,
        &mut plant,
        None,
        &ClosedLoopSettings {
            duration,
            ..Default::default()
        },
    )
    .unwrap();
    (run, mpc, plant)
}

/// An unreachable reference (2 m away): the controller still returns finite, limited commands.
#[test]
fn an_unreachable_reference_gets_finite_limited_commands() {
    let model = panda();
    let mut far = tool_start(&model);
    far.t.x += 2.0;
    let mut margin = TompcConfig::default();
    margin.task.limits.velocity_scale = 0.95;
    let mpc = Mpc::tompc(model.clone(), &margin, vec![], Box::new(far), &x0()).unwrap();
    let (run, mpc, _) = run_from_start(&model, mpc, 1.0);
    assert_eq!(run.summary.controller.refused_calls, 0);
    let tau_max = mpc.mpc().unwrap().problem().tompc().limits.tau_max.clone();
    assert!(run.rows.iter().all(|r| r
        .tau_des
        .iter()
        .zip(&tau_max)
        .all(|(t, m)| t.is_finite() && t.abs() <= *m + 1e-12)));
    // Saturated against the velocity limits, ADMM's per-cycle budget lets the measured
    // velocity overshoot the planned box by a few per cent; the 5 % margin of this config keeps
    // the URDF limits themselves.
    let v_urdf = model.velocity_limits();
    let worst = run
        .rows
        .iter()
        .flat_map(|r| r.qd.iter().zip(&v_urdf).map(|(v, m)| v.abs() - m))
        .fold(f64::NEG_INFINITY, f64::max);
    assert!(
        worst <= 0.0,
        "URDF velocity limit exceeded by {worst:.3} rad/s"
    );
    assert!(
        run.summary.final_position_error_m > 0.5,
        "it cannot get there"
    );
}

/// An obstacle inside a link at the start: typed error from the controller, and the closed
/// loop holds position with gravity compensation (it stays put) and reports every call.
#[test]
fn an_obstacle_inside_a_link_is_refused_and_the_loop_holds() {
    let model = panda();
    let start = tool_start(&model);
    let config = TompcConfig::default();
    let inside = ball(start.t + Vector3::new(0.0, 0.0, 0.05));
    let mut mpc = Mpc::tompc(
        model.clone(),
        &config,
        vec![inside.clone()],
        Box::new(start),
        &x0(),
    )
    .unwrap();
    assert!(matches!(
        mpc.step(0.0, &x0()),
        Err(tompc_mpc::MpcError::InCollision { .. })
    ));
    let mpc = Mpc::tompc(model.clone(), &config, vec![inside], Box::new(start), &x0()).unwrap();
    let (run, _, plant) = run_from_start(&model, mpc, 0.5);
    assert_eq!(
        run.summary.controller.refused_calls,
        run.summary.controller.mpc_calls
    );
    assert!(run
        .summary
        .controller
        .first_error
        .as_deref()
        .unwrap()
        .contains("collision"));
    let drift = plant
        .q()
        .iter()
        .zip(&PANDA_Q0)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(drift < 1e-3, "held position, drift {drift:.2e} rad");
}

/// Invalid configurations are refused before anything is built.
#[test]
fn invalid_configurations_are_refused() {
    for text in [
        "[avoidance]\nd_th1 = 0.05\nd_th2 = 0.05\n",
        "[weights]\njoint_velocity = -1.0\n",
    ] {
        assert!(TompcConfig::from_toml_str(text).is_err());
    }
}

/// Σ|Δτ_mpc| over the logged rows: how much the feed-forward jumps from plan to plan.
fn feedforward_variation(run: &tompc_mpc::RunLog) -> f64 {
    run.rows
        .windows(2)
        .map(|w| {
            w[1].tau_mpc
                .iter()
                .zip(&w[0].tau_mpc)
                .map(|(a, b)| (a - b).abs())
                .sum::<f64>()
        })
        .sum()
}

#[test]
fn a_velocity_low_pass_steadies_the_plans_under_sensor_noise() {
    let model = panda();
    let start = tool_start(&model);
    let config = TompcConfig::default();
    let noisy = PlantConfig {
        mismatch: Mismatch {
            velocity_noise_std: 5e-3,
            ..Default::default()
        },
        ..Default::default()
    };
    let run_with = |filter: Option<f64>| {
        let mpc = Mpc::tompc(model.clone(), &config, vec![], Box::new(start), &x0()).unwrap();
        let mut plant = Plant::new(&model, &noisy, &PANDA_Q0, &[0.0; 7]).unwrap();
        let settings = ClosedLoopSettings {
            duration: 1.0,
            ..Default::default()
        };
        let rate = ControllerSettings {
            mpc_velocity_filter_hz: filter,
            ..Default::default()
        };
        let mut controller = PlantController::new(mpc, rate).unwrap();
        run_closed_loop(&mut controller, &mut plant, None, &settings).unwrap()
    };
    let (raw, filtered) = (run_with(None), run_with(Some(10.0)));
    assert_eq!(
        raw.summary.controller.refused_calls + filtered.summary.controller.refused_calls,
        0
    );
    let (v_raw, v_filtered) = (
        feedforward_variation(&raw),
        feedforward_variation(&filtered),
    );
    eprintln!("Σ|Δτ_mpc|: raw {v_raw:.3}, filtered {v_filtered:.3} N·m");
    assert!(
        v_filtered < 0.5 * v_raw,
        "Σ|Δτ_mpc|: filtered {v_filtered:.2}, raw {v_raw:.2} N·m"
    );

    // a cut-off that is not a positive number is refused
    for hz in [0.0, -3.0, f64::NAN] {
        let mpc = Mpc::tompc(model.clone(), &config, vec![], Box::new(start), &x0()).unwrap();
        let rate = ControllerSettings {
            mpc_velocity_filter_hz: Some(hz),
            ..Default::default()
        };
        assert!(matches!(
            PlantController::new(mpc, rate),
            Err(ControllerError::Settings(_))
        ));
    }
}

/// Durations that would size the log past any memory (∞, 1e300 s, a billion seconds) or an
/// MPC period past the run are rejected before the loop allocates or simulates anything.
#[test]
fn runaway_durations_are_rejected_before_the_run() {
    let model = panda();
    let config = TompcConfig::default();
    let goal = tool_start(&model);
    for (duration, period) in [
        (f64::INFINITY, 0.05),
        (1e300, 0.05),
        (1e9, 0.05),
        (1.0, 5.0),
    ] {
        let mpc = Mpc::tompc(model.clone(), &config, vec![], Box::new(goal), &x0()).unwrap();
        let mut plant = Plant::new(&model, &PlantConfig::default(), &PANDA_Q0, &[0.0; 7]).unwrap();
        let settings = ClosedLoopSettings {
            duration,
            log_every: 10,
        };
        let rate = ControllerSettings {
            mpc_period: period,
            ..Default::default()
        };
        let mut controller = PlantController::new(mpc, rate).unwrap();
        let err =
            run_closed_loop(&mut controller, &mut plant, None, &settings).expect_err("rejected");
        assert!(
            matches!(err, ClosedLoopError::Settings(_)),
            "duration {duration}, period {period}: {err}"
        );
    }
}
