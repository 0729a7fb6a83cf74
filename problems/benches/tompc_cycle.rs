//! Criterion bench of one ToMPC MPC cycle on the Panda (Scenario 1's scene: a ball beside the
//! path of a reach), warm-started as in closed loop: every iteration advances the time by Δt,
//! so the warm start is shifted and the linearised constraints are rebuilt at the same
//! measured state. Variants: `tompc` / `oampc` (ADMM with `TompcConfig`'s defaults: since
//! issue 14 the linearized mode, ρ = 2, ≤ 80 inner iterations) and `fddp-barrier` (10 FDDP
//! iterations), T = 10, 30, 50. `mpc_replay` replays a recorded closed loop instead.
//! Run: `cargo bench -p tompc-problems --bench tompc_cycle`.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use nalgebra::{Matrix3, Vector3};
use std::hint::black_box;
use std::sync::Arc;
use tompc_multibody::{forward_kinematics, frame_placement, Obstacle, Se3, Shape};
use tompc_problems::mpc::MpcController;
use tompc_problems::panda::{load_panda_model, TompcConfig, Variant, PANDA_Q0};

fn bench(c: &mut Criterion) {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/panda.urdf");
    let model = Arc::new(load_panda_model(path).expect("our Panda URDF"));
    let mut data = model.create_data();
    forward_kinematics(&model, &mut data, &PANDA_Q0).expect("fk");
    let tcp = model.require_frame("panda_tcp").expect("tcp frame");
    let start = frame_placement(&model, &data, tcp).expect("placement");
    let mut goal = start;
    goal.t += Vector3::new(0.0, 0.3, -0.1);
    let ball = Obstacle {
        name: "ball".into(),
        shape: Shape::Sphere { radius: 0.05 },
        pose: Se3::new(Matrix3::identity(), start.t + Vector3::new(0.1, 0.25, 0.1)),
    };
    let x0: Vec<f64> = PANDA_Q0.iter().copied().chain([0.0; 7]).collect();
    let mut group = c.benchmark_group("tompc_cycle");
    for variant in [Variant::Tompc, Variant::Oampc, Variant::FddpBarrier] {
        for horizon in [10usize, 30, 50] {
            let mut config = TompcConfig::default();
            config.task.variant = variant;
            config.task.horizon = horizon;
            config.task.avoidance.margin = 0.002;
            let mut mpc = MpcController::new(
                model.clone(),
                &config,
                vec![ball.clone()],
                Box::new(goal),
                &x0,
            )
            .expect("controller");
            mpc.step(0.0, &x0).expect("first (cold) call");
            let mut t = 0.0;
            group.bench_with_input(
                BenchmarkId::new(variant.name(), horizon),
                &horizon,
                |b, _| {
                    b.iter(|| {
                        t += config.task.dt;
                        black_box(mpc.step(t, &x0).expect("cycle"));
                    })
                },
            );
        }
    }
    group.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20);
    targets = bench
}
criterion_main!(benches);
