//! `Plant::step` allocates nothing (this file owns the counting global allocator).

mod common;

use common::*;
use tompc_sim::{Plant, PlantConfig, PlantIntegrator, SurfaceConfig};

/// Counts the heap allocations of the current thread (tests run on parallel threads).
struct CountingAllocator;

thread_local! {
    static ALLOCATIONS: std::cell::Cell<usize> = const { std::cell::Cell::new(0) };
}

unsafe impl std::alloc::GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: std::alloc::Layout) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
        unsafe { std::alloc::System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: std::alloc::Layout) {
        unsafe { std::alloc::System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

fn allocations() -> usize {
    ALLOCATIONS.with(|c| c.get())
}

/// `step` allocates nothing, with every force active (friction, noise, surface contact).
#[test]
fn step_does_not_allocate() {
    // the counter sees allocations of this thread
    let start = allocations();
    let probe_vec = std::hint::black_box(vec![1u8; 16]);
    assert!(allocations() > start);
    drop(probe_vec);
    let model = panda();
    let tcp = model.frame_id("panda_tcp").unwrap();
    let probe = Plant::new(&model, &PlantConfig::default(), &Q0, &[0.0; 7]).unwrap();
    let p = probe.frame_pose(tcp).unwrap().t;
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
        let before = allocations();
        for _ in 0..100 {
            plant.step(&tau).unwrap();
            in_contact += usize::from(plant.contact_force().is_some());
        }
        let during = allocations() - before;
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
