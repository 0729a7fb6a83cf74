//! `Plant::step` allocates nothing (this file owns the counting global allocator).

mod common;

use common::*;
use tompc_sim::{Plant, PlantIntegrator, SurfaceConfig};
use tompc_test_kit::thread_allocations_in;

tompc_test_kit::install_counting_allocator!();

/// `step` allocates nothing, with every force active (friction, noise, surface contact).
#[test]
fn step_does_not_allocate() {
    let model = panda();
    let p = tcp_at_q0(&model);
    for integrator in [PlantIntegrator::SemiImplicitEuler, PlantIntegrator::Rk4] {
        let mut cfg = config(integrator);
        cfg.mismatch.viscous_friction = vec![0.5];
        cfg.mismatch.coulomb_friction = vec![0.2];
        cfg.mismatch.torque_noise_std = 0.1;
        cfg.mismatch.mass_scale = vec![1.05];
        cfg.surface = Some(SurfaceConfig {
            point: [p.x, p.y, p.z + 0.002],
            ..Default::default()
        });
        let mut plant = Plant::new(&model, &cfg, &Q0, &[0.0; 7]).unwrap();
        assert!(plant.contact_force().is_some(), "starts penetrating");
        let tau = gravity(&model, &Q0);
        let mut in_contact = 0;
        let (during, ()) = thread_allocations_in(|| {
            for _ in 0..100 {
                plant.step(&tau).unwrap();
                in_contact += usize::from(plant.contact_force().is_some());
            }
        });
        assert!(
            in_contact > 5,
            "{integrator:?}: {in_contact} steps in contact"
        );
        assert_eq!(
            during, 0,
            "{integrator:?}: {during} allocations in 100 steps"
        );
    }
}
