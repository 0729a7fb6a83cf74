//! A problem other than ToMPC under the plant-rate controller: the cart-pole swing-up of
//! `tompc-toy-problems` under FDDP MPC, synchronous, the plant the cart-pole itself integrated
//! at the plant step and driven by the generic law (the plan's force plus the FDDP gains).

use std::f64::consts::PI;
use tompc_admm::{Admm, AdmmSettings};
use tompc_core::qp::QpSettings;
use tompc_core::{Dynamics, ShootingSettings, Status};
use tompc_ddp::Shooting;
use tompc_mpc::{
    ControllerError, ControllerSettings, Mpc, PlantController, ProblemMpc, Unconstrained,
};
use tompc_qp_backends::ClarabelBackend;
use tompc_toy_problems::constrained::cartpole_with_limits;
use tompc_toy_problems::{cartpole_swing_up, CartPole};

const PLANT_DT: f64 = 0.005;
const DURATION: f64 = 5.0;

/// The final state of a run from hanging at rest, the largest |θ| on the way, and every MPC
/// call's status (none without an MPC: `command` gives the force instead).
fn run(
    mut command: impl FnMut(f64, &[f64]) -> (f64, Option<Status>),
) -> ([f64; 4], f64, Vec<Status>) {
    let plant = CartPole {
        dt: PLANT_DT,
        ..CartPole::default()
    };
    let (mut x, mut next) = ([0.0; 4], [0.0; 4]);
    let (mut swing, mut statuses) = (0.0f64, Vec::new());
    for step in 0..(DURATION / PLANT_DT).round() as usize {
        let (u, status) = command(step as f64 * PLANT_DT, &x);
        statuses.extend(status);
        plant.calc(&mut (), &x, &[u], &mut next).unwrap();
        x = next;
        swing = swing.max(x[1].abs());
    }
    (x, swing, statuses)
}

/// Distance of θ from upright, over whole turns.
fn from_upright(theta: f64) -> f64 {
    let d = (theta - PI).rem_euclid(2.0 * PI);
    d.min(2.0 * PI - d)
}

#[test]
fn fddp_mpc_swings_the_cart_pole_up_through_the_plant_rate_controller() {
    let model = CartPole::default();
    let problem = cartpole_swing_up(model, 40).unwrap();
    let fddp = Shooting::fddp(ShootingSettings {
        max_iterations: 10,
        ..ShootingSettings::default()
    });
    let mpc = ProblemMpc::new(problem, Unconstrained(fddp), model.dt)
        .unwrap()
        .with_first_call_iterations(200);
    let settings = ControllerSettings {
        mpc_period: model.dt,
        plant_dt: PLANT_DT,
        ..ControllerSettings::default()
    };
    let mut controller = PlantController::new(Mpc::new(mpc), settings).unwrap();
    let (x, swing, statuses) = run(|t, x| {
        let c = controller.tick(t, x).unwrap();
        assert!(!c.holding, "t = {t}: holding");
        (c.u[0], c.report.as_ref().map(|r| r.solve.status))
    });
    let stats = controller.stats();
    assert_eq!(stats.mpc_calls, statuses.len());
    assert_eq!(stats.mpc_calls, 100, "one call per knot step");
    assert!(
        statuses
            .iter()
            .all(|s| matches!(s, Status::Converged | Status::MaxIterations)),
        "every call converged or used its budget: {statuses:?}"
    );
    assert!(
        swing > PI / 2.0,
        "the pole went over the horizontal: {swing}"
    );
    assert!(
        from_upright(x[1]) < 0.15 && x[3].abs() < 0.5,
        "upright and slow at the end: θ = {}, θ̇ = {}",
        x[1],
        x[3]
    );
    assert!(
        x[0].abs() < 1.0,
        "the cart stayed near the origin: {}",
        x[0]
    );

    // without the MPC the pole hangs where it started
    let (x, swing, _) = run(|_, _| (0.0, None));
    assert!(swing < 1e-9 && from_upright(x[1]) > 3.0, "{x:?}");
}

/// The swing-up with |p| ≤ 1 m and |f| ≤ 20 N on every knot, under an ADMM MPC: the
/// constraints reach the ADMM through the problem's stages, its z and duals are shifted with
/// the plan, every converged plan holds them, and the pole ends upright.
#[test]
fn an_admm_mpc_keeps_the_constrained_cart_pole_within_its_limits() {
    let (mut problem, constraints) = cartpole_with_limits(40, 1.0, 20.0, false).unwrap();
    problem.set_constraints(constraints).unwrap();
    let settings = AdmmSettings {
        max_iterations: 200,
        ..AdmmSettings::paper()
    };
    let backend = || Ok(ClarabelBackend::new(QpSettings::default())); // boxes: never called
    let admm = Admm::new(Shooting::default(), backend, &problem, settings).unwrap();
    let mpc = ProblemMpc::new(problem, admm, CartPole::default().dt)
        .unwrap()
        .with_first_call_iterations(2000);
    let settings = ControllerSettings {
        plant_dt: PLANT_DT,
        ..ControllerSettings::default()
    };
    let mut controller = PlantController::new(Mpc::new(mpc), settings).unwrap();
    let (mut track, mut force) = (0.0f64, 0.0f64);
    let (x, _, statuses) = run(|t, x| {
        let c = controller.tick(t, x).unwrap();
        track = track.max(x[0].abs());
        force = force.max(c.u_ff[0].abs());
        (c.u[0], c.report.as_ref().map(|r| r.solve.status))
    });
    let stats = controller.stats();
    assert_eq!(stats.refused_calls, 0, "{:?}", stats.first_error);
    assert!(statuses.iter().all(|s| s.has_plan()), "{statuses:?}");
    assert!(statuses.iter().filter(|s| s.is_feasible()).count() > statuses.len() / 2);
    assert!(
        stats.max_converged_plan_violation < 1e-2,
        "{}",
        stats.max_converged_plan_violation
    );
    assert!(
        force < 20.0 + 1e-2,
        "the plans' force stays within its limit: {force}"
    );
    assert!(track < 1.0, "the cart stays on its track: {track}");
    assert!(
        from_upright(x[1]) < 0.15 && x[3].abs() < 0.5,
        "upright at the end: {x:?}"
    );
}

#[test]
fn latency_compensation_and_the_velocity_filter_need_what_a_generic_problem_lacks() {
    let build = || {
        let problem = cartpole_swing_up(CartPole::default(), 10).unwrap();
        let mpc = ProblemMpc::new(problem, Unconstrained(Shooting::default()), 0.05).unwrap();
        Mpc::new(mpc)
    };
    for settings in [
        ControllerSettings {
            latency_compensation: true,
            ..ControllerSettings::default()
        },
        ControllerSettings {
            mpc_velocity_filter_hz: Some(50.0),
            ..ControllerSettings::default()
        },
    ] {
        let error = PlantController::new(build(), settings).err().unwrap();
        assert!(matches!(error, ControllerError::Settings(_)), "{error}");
    }
    // a state of the wrong length is refused, and the hold is the last command (zeros)
    let mut c = PlantController::new(build(), ControllerSettings::default()).unwrap();
    assert!(matches!(
        c.tick(0.0, &[0.0; 3]),
        Err(ControllerError::BadInput(_))
    ));
    assert!(
        c.tick_qv(0.0, &[0.0; 2], &[0.0; 2]).is_err(),
        "no (q, v) split"
    );
    let u = c.tick(0.0, &[0.0; 4]).unwrap().u[0];
    assert!(u.abs() > 0.0, "the MPC pushes the cart");
    let held = c.hold().unwrap();
    assert!(held.holding && held.u[0] == u && held.u_fb[0] == 0.0);
}
