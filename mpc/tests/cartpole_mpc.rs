//! A problem other than ToMPC under the plant-rate controller: the cart-pole swing-up of
//! `tompc-toy-problems` under FDDP MPC, synchronous, the plant the cart-pole itself integrated
//! at the plant step and driven by the generic law (the plan's force plus the FDDP gains).

use std::f64::consts::PI;
use tompc_core::{Dynamics, ShootingSettings};
use tompc_ddp::Shooting;
use tompc_mpc::{CallStatus, ControllerSettings, Mpc, PlantController, ProblemMpc, Unconstrained};
use tompc_toy_problems::{cartpole_swing_up, CartPole};

const PLANT_DT: f64 = 0.005;
const DURATION: f64 = 5.0;

/// The final state of a run from hanging at rest, the largest |θ| on the way, and every MPC
/// call's status (none without an MPC: `command` gives the force instead).
fn run(
    mut command: impl FnMut(f64, &[f64]) -> (f64, Option<CallStatus>),
) -> ([f64; 4], f64, Vec<CallStatus>) {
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
        (c.u[0], c.report.as_ref().map(|r| r.status))
    });
    let stats = controller.stats();
    assert_eq!(stats.mpc_calls, statuses.len());
    assert_eq!(stats.mpc_calls, 100, "one call per knot step");
    assert!(
        statuses
            .iter()
            .all(|s| matches!(s, CallStatus::Converged | CallStatus::MaxIterations)),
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
