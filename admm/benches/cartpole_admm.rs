//! Cart-pole swing-up with track and force limits, T = 30: time of 50 ADMM iterations (5 FDDP
//! iterations each), per iteration, and the share of the y-step and z-step, for each QP backend
//! (z-step through the backend) and for the closed-form box projection.

use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;
use tompc_admm::{Admm, AdmmSettings};
use tompc_core::qp::{QpBackend, QpSettings};
use tompc_core::{ShootingSettings, ShootingSolver, Trajectory};
use tompc_ddp::Shooting;
use tompc_qp_backends::{make_backend, QpBackendKind};
use tompc_toy_problems::constrained::cartpole_with_limits;

const T: usize = 30;

fn settings() -> AdmmSettings {
    AdmmSettings {
        rho: 10.0,
        // A fixed budget of 50 iterations (tolerances out of reach), so every variant does the
        // same work: the figure is the time of 50 ADMM iterations.
        max_iterations: 50,
        primal_tolerance: 1e-12,
        dual_tolerance: 1e-12,
        shooting_iterations: 5,
        ..AdmmSettings::paper()
    }
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("cartpole_admm_T30");
    let variants: Vec<(String, Option<QpBackendKind>)> =
        std::iter::once(("box-closed-form".to_string(), None))
            .chain(
                QpBackendKind::ALL
                    .into_iter()
                    .filter(|k| k.is_available())
                    .map(|k| (k.name().to_string(), Some(k))),
            )
            .collect();
    for (label, kind) in variants {
        let (mut problem, constraints) =
            cartpole_with_limits(T, 0.5, 8.0, kind.is_some()).expect("builds");
        // Warm start: the unconstrained optimum.
        let mut warm = Trajectory::constant(problem.x0(), &[0.0], T);
        Shooting::fddp(ShootingSettings {
            max_iterations: 300,
            ..ShootingSettings::default()
        })
        .solve(&mut problem, None, &mut warm)
        .expect("unconstrained solve");
        let backend_kind = kind.unwrap_or(QpBackendKind::Dense);
        problem
            .set_constraints(constraints)
            .expect("one constraint entry per knot");
        let mut admm = Admm::<Shooting, Box<dyn QpBackend>>::new(
            Shooting::fddp(Default::default()),
            || make_backend(backend_kind, &QpSettings::default()),
            &problem,
            settings(),
        )
        .expect("valid");
        let mut y = warm.clone();
        group.bench_function(format!("50_iterations/{label}"), |b| {
            b.iter(|| {
                y.copy_from(&warm);
                black_box(admm.solve(&mut problem, &mut y).map(|s| s.report).ok())
            })
        });
        y.copy_from(&warm);
        let start = std::time::Instant::now();
        if let Ok(r) = admm.solve(&mut problem, &mut y).map(|s| s.report) {
            let total = start.elapsed().as_secs_f64();
            let ys: f64 = admm.log().iter().map(|l| l.y_step_seconds).sum();
            let zs: f64 = admm.log().iter().map(|l| l.z_step_seconds).sum();
            eprintln!(
                "{label}: {:?}, {} ADMM iterations, {:.1} µs/iteration, y-step {:.0} %, z-step {:.0} %",
                r.status,
                r.iterations,
                total / r.iterations as f64 * 1e6,
                100.0 * ys / total,
                100.0 * zs / total
            );
        }
    }
    group.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20).measurement_time(std::time::Duration::from_secs(3)).warm_up_time(std::time::Duration::from_millis(500));
    targets = bench
}
criterion_main!(benches);
