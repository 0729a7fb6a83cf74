//! Criterion bench of one ToMPC MPC cycle on the Panda (Scenario 1's scene: a ball beside the
//! path of a reach), warm-started as in closed loop: every iteration advances the time by Δt,
//! so the warm start is shifted and the linearised constraints are rebuilt at the same
//! measured state. Variants: `tompc` / `oampc` (ADMM with `TompcConfig`'s defaults: the
//! linearized mode, ρ = 2, ≤ 80 inner iterations) and `fddp-barrier` (10 FDDP
//! iterations), T = 10, 30, 50. `mpc_replay` replays a recorded closed loop instead.
//! Run: `cargo bench -p tompc-problems --bench tompc_cycle`.

mod common;

use common::{scenario_one, Scene};
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use std::hint::black_box;
use tompc_mpc::Mpc;
use tompc_problems::panda::{TompcConfig, Variant};

fn bench(c: &mut Criterion) {
    let Scene {
        model,
        goal,
        ball,
        x0,
    } = scenario_one();
    let mut group = c.benchmark_group("tompc_cycle");
    for variant in [Variant::Tompc, Variant::Oampc, Variant::FddpBarrier] {
        for horizon in [10usize, 30, 50] {
            let mut config = TompcConfig::default();
            config.task.variant = variant;
            config.task.horizon = horizon;
            config.task.avoidance.margin = 0.002;
            let mut mpc = Mpc::tompc(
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
