//! The model mismatch of the plant: scaled masses, joint friction and armature.

mod common;

use common::*;
use tompc_multibody::crba;
use tompc_sim::{Plant, PlantConfig, PlantIntegrator, COULOMB_VELOCITY_SCALE};

/// mass_scale = 1.1 scales g(q) and M(q) of the plant model by 1.1; the nominal is untouched.
#[test]
fn mass_scaling_scales_gravity_and_mass_matrix() {
    let model = panda();
    let cfg = PlantConfig {
        mismatch: tompc_sim::Mismatch {
            mass_scale: vec![1.1],
            ..Default::default()
        },
        ..Default::default()
    };
    let plant = Plant::new(&model, &cfg, &Q0, &[0.0; 7]).unwrap();
    let (g_nom, g_plant) = (gravity(&model, &Q0), gravity(plant.model(), &Q0));
    for i in 0..7 {
        assert!(
            (g_plant[i] - 1.1 * g_nom[i]).abs() < 1e-12,
            "g[{i}]: {} vs 1.1 × {}",
            g_plant[i],
            g_nom[i]
        );
    }
    let mut data = model.create_data();
    let m_nom = crba(&model, &mut data, &Q0).unwrap().clone();
    let mut data = plant.model().create_data();
    let m_plant = crba(plant.model(), &mut data, &Q0).unwrap().clone();
    let diff = (&m_plant - &m_nom * 1.1).abs().max();
    assert!(diff < 1e-12, "M: {diff:e}");
    assert!((plant.model().total_mass() - 1.1 * model.total_mass()).abs() < 1e-12);

    // per-body scales: only the last body heavier changes only what it loads
    let mut scale = vec![1.0; 7];
    scale[6] = 2.0;
    let heavy = tompc_sim::perturbed_model(&model, &scale).unwrap();
    let g_heavy = gravity(&heavy, &Q0);
    assert!(
        (g_heavy[0] - g_nom[0]).abs() < 1e-12,
        "joint 1 axis is vertical"
    );
    assert!(max_abs_diff(&g_heavy, &g_nom) > 1e-3);
}

/// Viscous friction dissipates energy at every step.
#[test]
fn viscous_friction_dissipates_monotonically() {
    let model = zero_gravity(&panda());
    let mut cfg = config(PlantIntegrator::Rk4);
    cfg.mismatch.viscous_friction = vec![0.5];
    let mut plant = Plant::new(&model, &cfg, &Q0, &V0).unwrap();
    let e0 = energy(plant.model(), plant.q(), plant.v());
    let mut previous = e0;
    for k in 0..1000 {
        plant.step(&[0.0; 7]).unwrap();
        let e = energy(plant.model(), plant.q(), plant.v());
        assert!(e < previous, "energy rose at step {k}: {previous} → {e}");
        previous = e;
    }
    assert!(previous < 0.9 * e0, "{previous} vs {e0}");
}

/// The applied torque is τ_cmd − b v − c tanh(v / 0.01) at the step's initial velocity.
#[test]
fn friction_torque_matches_the_model() {
    let model = panda();
    let b = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7];
    let c = [1.0, 0.8, 0.6, 0.4, 0.3, 0.2, 0.1];
    let mut cfg = PlantConfig::default();
    cfg.mismatch.viscous_friction = b.to_vec();
    cfg.mismatch.coulomb_friction = c.to_vec();
    let mut plant = Plant::new(&model, &cfg, &Q0, &[0.0; 7]).unwrap();
    let v = [0.004, -0.004, 0.5, -1.2, 0.0, 0.02, -0.015];
    let tau_cmd = [1.0, -2.0, 3.0, -4.0, 5.0, -6.0, 7.0];
    plant.reset(&Q0, &v).unwrap();
    plant.step(&tau_cmd).unwrap();
    let mut friction = [0.0; 7];
    plant.friction_torque(&v, &mut friction).unwrap();
    for i in 0..7 {
        let expected = -b[i] * v[i] - c[i] * (v[i] / 0.01).tanh();
        assert!((friction[i] - expected).abs() < 1e-14, "joint {i}");
        let applied = plant.tau_applied()[i];
        assert!(
            (applied - (tau_cmd[i] + expected)).abs() < 1e-14,
            "joint {i}: applied {applied}, expected {}",
            tau_cmd[i] + expected
        );
    }
    assert_eq!(plant.tau_commanded(), &tau_cmd);
    assert_eq!(COULOMB_VELOCITY_SCALE, 0.01);
    // smooth: at v = 0.004 rad/s the Coulomb term is tanh(0.4) ≈ 0.38 of its full level
    assert!(friction[0].abs() < 0.9 * c[0] && friction[0].abs() > 0.3 * c[0]);
}

/// `mismatch.armature` gives the plant the rotor inertia of a model that has it: the same
/// trajectory as a plant built on such a model, and a slower one than without (same torque).
#[test]
fn plant_armature_is_the_models_armature() {
    let model = panda();
    let mut cfg = config(PlantIntegrator::SemiImplicitEuler);
    cfg.mismatch.armature = vec![0.1];
    let mut with = Plant::new(&model, &cfg, &Q0, &V0).unwrap();
    let mut geared = model.clone();
    geared.set_armature(&[0.1; 7]).unwrap();
    let plain_cfg = config(PlantIntegrator::SemiImplicitEuler);
    let mut reference = Plant::new(&geared, &plain_cfg, &Q0, &V0).unwrap();
    let mut without = Plant::new(&model, &plain_cfg, &Q0, &V0).unwrap();
    let tau = [5.0, -3.0, 2.0, 4.0, 1.0, -1.0, 0.5];
    for _ in 0..200 {
        for p in [&mut with, &mut reference, &mut without] {
            let g = gravity(&model, p.q());
            let cmd: Vec<f64> = g.iter().zip(&tau).map(|(g, t)| g + t).collect();
            p.step(&cmd).unwrap();
        }
    }
    assert!(max_abs_diff(with.q(), reference.q()) < 1e-9);
    assert!(
        max_abs_diff(with.q(), without.q()) > 1e-3,
        "armature changes the motion"
    );
    cfg.mismatch.armature = vec![-0.1];
    assert!(Plant::new(&model, &cfg, &Q0, &V0).is_err());
    cfg.mismatch.armature = vec![0.1; 3];
    assert!(Plant::new(&model, &cfg, &Q0, &V0).is_err());
}
