//! Criterion bench of one warm MPC call (Scenario 1's scene: a reach past a ball), replaying
//! the measured states of a recorded closed-loop run rather than one fixed state: the warm
//! start, the active set and the linearised rows change from call to call as in the loop.
//! Each horizon's sequence is recorded once (3 s at 20 Hz against the simulated plant, the
//! linearized ADMM in the loop); the timed region is the `Mpc<TompcMpc>::step` of each warm
//! call, the cold first call is excluded. After each group it prints the mean time split of a
//! call (linearisation, re-factorisations, inner LQ re-solves, z-steps, nonlinear steps).
//! Run: `cargo bench -p tompc-problems --bench mpc_replay`.

mod common;

use common::{scenario_one, Scene};
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use std::hint::black_box;
use std::time::{Duration, Instant};
use tompc_admm::AdmmMode;
use tompc_mpc::{
    run_closed_loop, ClosedLoopSettings, ControllerSettings, Mpc, PlantController, TompcMpc,
};
use tompc_problems::panda::{TompcConfig, Variant, PANDA_Q0};
use tompc_sim::{Plant, PlantConfig};

const PERIOD: f64 = 0.05;

fn config(variant: Variant, horizon: usize, mode: AdmmMode) -> TompcConfig {
    let mut c = TompcConfig::default();
    c.task.variant = variant;
    c.task.horizon = horizon;
    c.task.avoidance.margin = 0.002;
    c.solver.admm.mode = mode;
    if mode == AdmmMode::Paper {
        c.solver.admm.max_iterations = 20;
    }
    c
}

fn controller(s: &Scene, c: &TompcConfig) -> Mpc<TompcMpc> {
    Mpc::tompc(
        s.model.clone(),
        c,
        vec![s.ball.clone()],
        Box::new(s.goal),
        &s.x0,
    )
    .expect("controller")
}

/// The measured states (t, x) the closed loop fed its MPC calls.
fn record(s: &Scene, horizon: usize) -> Vec<(f64, Vec<f64>)> {
    let c = config(Variant::Oampc, horizon, AdmmMode::Linearized);
    let mpc = controller(s, &c);
    let mut plant =
        Plant::new(&s.model, &PlantConfig::default(), &PANDA_Q0, &[0.0; 7]).expect("plant");
    let settings = ClosedLoopSettings {
        duration: 3.0,
        log_every: (PERIOD / 1e-3).round() as usize,
    };
    let rate = ControllerSettings {
        mpc_period: PERIOD,
        ..Default::default()
    };
    let mut controller = PlantController::new(mpc, rate).expect("controller");
    let log = run_closed_loop(&mut controller, &mut plant, None, &settings).expect("closed loop");
    log.rows
        .iter()
        .map(|r| (r.t, r.q.iter().chain(&r.qd).copied().collect()))
        .collect()
}

fn bench(c: &mut Criterion) {
    let s = scenario_one();
    let mut group = c.benchmark_group("mpc_replay");
    for horizon in [10usize, 30, 50] {
        let states = record(&s, horizon);
        let runs = [
            ("linearized", Variant::Oampc, AdmmMode::Linearized),
            ("paper", Variant::Oampc, AdmmMode::Paper),
            ("fddp-barrier", Variant::FddpBarrier, AdmmMode::Linearized),
        ];
        for (name, variant, mode) in runs {
            if variant == Variant::FddpBarrier && horizon != 10 {
                continue;
            }
            let cfg = config(variant, horizon, mode);
            let mut split = [0.0f64; 5];
            let mut calls = 0usize;
            group.bench_with_input(BenchmarkId::new(name, horizon), &horizon, |b, _| {
                b.iter_custom(|iters| {
                    let mut total = Duration::ZERO;
                    let mut mpc = controller(&s, &cfg);
                    let mut k = 0usize;
                    for _ in 0..iters {
                        if k == 0 {
                            // a fresh controller and its cold call, untimed
                            mpc = controller(&s, &cfg);
                            mpc.step(states[0].0, &states[0].1).expect("cold call");
                            k = 1;
                        }
                        let (t, x) = &states[k];
                        let start = Instant::now();
                        let out = mpc.step(*t, x).expect("warm call");
                        total += start.elapsed();
                        let tm = out.solve.timing;
                        for (acc, v) in split.iter_mut().zip([
                            tm.linearize,
                            tm.refactor,
                            tm.inner,
                            tm.z_step,
                            tm.nonlinear_step,
                        ]) {
                            *acc += v;
                        }
                        calls += 1;
                        black_box(out);
                        k = (k + 1) % states.len();
                    }
                    total
                })
            });
            if calls > 0 && variant != Variant::FddpBarrier {
                let us = |v: f64| v / calls as f64 * 1e6;
                println!(
                    "  {name} T={horizon}: split per call [µs]: linearise {:.0}, refactor {:.0}, inner LQ {:.0}, z-step {:.0}, nonlinear step {:.0}",
                    us(split[0]),
                    us(split[1]),
                    us(split[2]),
                    us(split[3]),
                    us(split[4])
                );
            }
        }
    }
    group.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20).measurement_time(Duration::from_secs(4));
    targets = bench
}
criterion_main!(benches);
