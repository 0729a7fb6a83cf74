//! The plant's integrators on our Panda: energy conservation without forces, gravity
//! compensation, and RK4's convergence in the step.

mod common;

use common::*;
use tompc_sim::{Plant, PlantConfig, PlantIntegrator};

/// Zero gravity, no torque, no friction: kinetic energy is a constant of the motion.
#[test]
fn integrators_conserve_kinetic_energy_without_forces() {
    let model = zero_gravity(&panda());
    let e0 = energy(&model, &Q0, &V0);
    for (integrator, tolerance) in [
        (PlantIntegrator::Rk4, 1e-6),
        (PlantIntegrator::SemiImplicitEuler, 1e-2),
    ] {
        let mut plant = Plant::new(&model, &config(integrator), &Q0, &V0).unwrap();
        let mut worst = 0.0f64;
        for _ in 0..1000 {
            plant.step(&[0.0; 7]).unwrap();
            let e = energy(plant.model(), plant.q(), plant.v());
            worst = worst.max((e - e0).abs() / e0);
        }
        assert!((plant.time() - 1.0).abs() < 1e-12);
        assert!(
            worst < tolerance,
            "{integrator:?}: relative energy error {worst:e} ≥ {tolerance:e}"
        );
        // the arm really moved (an integrator that froze would pass the energy check)
        assert!(max_abs_diff(plant.q(), &Q0) > 0.3);
    }
}

/// τ = g(q) at rest holds the arm still.
#[test]
fn gravity_compensation_holds_the_arm() {
    let model = panda();
    let g = gravity(&model, &Q0);
    let mut plant = Plant::new(&model, &config(PlantIntegrator::Rk4), &Q0, &[0.0; 7]).unwrap();
    for _ in 0..500 {
        plant.step(&g).unwrap();
    }
    let dq = max_abs_diff(plant.q(), &Q0);
    assert!(dq < 1e-9, "drift {dq:e}");
    // without compensation the arm falls
    plant.reset(&Q0, &[0.0; 7]).unwrap();
    for _ in 0..500 {
        plant.step(&[0.0; 7]).unwrap();
    }
    assert!(max_abs_diff(plant.q(), &Q0) > 1e-2);
}

/// RK4 free fall converges: dt = 1 ms agrees with dt = 0.1 ms.
#[test]
fn rk4_free_fall_converges() {
    let model = panda();
    let run = |dt: f64, steps: usize| {
        let cfg = PlantConfig {
            dt,
            integrator: PlantIntegrator::Rk4,
            ..Default::default()
        };
        let mut plant = Plant::new(&model, &cfg, &Q0, &[0.0; 7]).unwrap();
        for _ in 0..steps {
            plant.step(&[0.0; 7]).unwrap();
        }
        assert!((plant.time() - 0.3).abs() < 1e-12);
        plant.q().to_vec()
    };
    let coarse = run(1e-3, 300);
    let fine = run(1e-4, 3000);
    let err = max_abs_diff(&coarse, &fine);
    assert!(err < 1e-6, "dt=1e-3 vs 1e-4: {err:e}");
    assert!(
        max_abs_diff(&fine, &Q0) > 1e-2,
        "the arm should have fallen"
    );
}
