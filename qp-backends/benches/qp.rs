//! Time per QP solve of every backend, cold and warm, on three shapes:
//! (a) the ToMPC z-step (14 variables, 14 boxes + 8 half-spaces, P = ρI + low rank),
//! (b) box-only with 7 variables, (c) a medium QP (100 variables, 200 constraints).
//!
//! * `cold`: `setup` (allocates, factorises) + `solve` from scratch on the problem.
//! * `cold_noalloc` (dense only): all data updated in place + `cold_start` + `solve`.
//! * `warm`: `update_q` with a slowly drifting `q` (the ADMM z-step case) + hot-started `solve`.
//! * `warm_full` (shape a): P, q, A and bounds all updated (a new MPC cycle) + hot `solve`.
//!
//! Run: `cargo bench -p tompc-qp-backends --features osqp --bench qp`.

use std::hint::black_box;
use std::time::Duration;

use criterion::measurement::WallTime;
use criterion::{criterion_group, criterion_main, BenchmarkGroup, BenchmarkId, Criterion};
use faer::{Col, Mat};
use tompc_core::qp::{QpBackend, QpProblem, QpSettings};
use tompc_qp_backends::{make_backend, QpBackendKind};
use tompc_test_kit::Rng;

/// (a) The z-step shape: boxes on all variables and `h` half-spaces (the tests' problem).
#[path = "../tests/common/zstep.rs"]
mod zstep;
use zstep::zstep_qp;

/// P = ρI + G Gᵀ with G n×r.
fn diag_plus_low_rank(rng: &mut Rng, n: usize, rho: f64, r: usize) -> Mat<f64> {
    let g = Mat::from_fn(n, r, |_, _| rng.uniform(-1.0, 1.0));
    Mat::from_fn(n, n, |i, j| {
        let mut s = if i == j { rho } else { 0.0 };
        for k in 0..r {
            s += g[(i, k)] * g[(j, k)];
        }
        s
    })
}

/// (b) Box-only, 7 variables.
fn box7(seed: u64) -> QpProblem {
    let n = 7;
    let mut rng = Rng::new(seed);
    let p = diag_plus_low_rank(&mut rng, n, 1.0, 2);
    let q = Col::from_fn(n, |_| rng.uniform(-4.0, 4.0));
    let lo = Col::full(n, -1.0);
    let hi = Col::full(n, 1.0);
    QpProblem::with_box(p.as_ref(), q.as_ref(), lo.as_ref(), hi.as_ref()).unwrap_or_else(|e| {
        panic!("bench problem invalid: {e}");
    })
}

/// (c) Medium: 100 variables, 200 two-sided/one-sided constraints around a random point.
fn medium(seed: u64) -> QpProblem {
    let (n, m) = (100, 200);
    let mut rng = Rng::new(seed);
    let mut qp = QpProblem::new(n, m);
    qp.p = diag_plus_low_rank(&mut rng, n, 0.5, 20);
    qp.q = Col::from_fn(n, |_| rng.uniform(-5.0, 5.0));
    for i in 0..m {
        for j in 0..n {
            qp.a[(i, j)] = rng.uniform(-1.0, 1.0);
        }
        let w = rng.uniform(1.0, 5.0);
        qp.u[i] = w;
        if i % 2 == 0 {
            qp.l[i] = -w;
        }
    }
    qp
}

fn settings_for(kind: QpBackendKind) -> QpSettings {
    match kind {
        // The accuracy ADMM's z-step needs is far below these; the defaults are kept so the
        // comparison is at each solver's usual high-accuracy setting.
        QpBackendKind::Dense => QpSettings::default(),
        QpBackendKind::Clarabel => QpSettings::default(),
        QpBackendKind::Osqp => QpSettings {
            eps_abs: 1e-5,
            eps_rel: 1e-5,
            ..QpSettings::default()
        },
    }
}

fn drift(qp: &QpProblem, count: usize, step: f64) -> Vec<Col<f64>> {
    let mut rng = Rng::new(4242);
    let n = qp.n();
    let d = Col::from_fn(n, |_| rng.uniform(-1.0, 1.0));
    (0..count)
        .map(|k| {
            // Triangle wave so the sequence keeps drifting back and forth.
            let t = (k as f64 - count as f64 / 2.0).abs();
            Col::from_fn(n, |j| qp.q[j] + step * t * d[j])
        })
        .collect()
}

/// What is being timed: status, iterations, objective of a cold solve of `qp` and a hot one
/// after its q drifted to `q`.
fn describe_solves(
    backend: &mut dyn QpBackend,
    shape: &str,
    kind: QpBackendKind,
    qp: &QpProblem,
    q: &Col<f64>,
) {
    backend.setup(qp).unwrap_or_else(|e| panic!("{e}"));
    if let Ok(s) = backend.solve() {
        eprintln!(
            "{shape} {kind}: cold {:?}, {} iterations, objective {:.9}",
            s.status, s.iterations, s.objective
        );
    }
    backend
        .update_q(q.as_ref())
        .unwrap_or_else(|e| panic!("{e}"));
    if let Ok(s) = backend.solve() {
        eprintln!(
            "{shape} {kind}: hot after a q drift {:?}, {} iterations",
            s.status, s.iterations
        );
    }
}

/// Every iteration replaces all the data (`update`), alternating between the two problems, and
/// solves: hot-started, or from scratch when `cold` (then nothing allocates on the dense side).
fn bench_full_updates(
    group: &mut BenchmarkGroup<'_, WallTime>,
    id: BenchmarkId,
    backend: &mut dyn QpBackend,
    problems: [&QpProblem; 2],
    cold: bool,
) {
    let mut k = 0;
    group.bench_function(id, |b| {
        b.iter(|| {
            k = 1 - k;
            backend
                .update(black_box(problems[k]))
                .unwrap_or_else(|e| panic!("{e}"));
            if cold {
                backend.cold_start();
            }
            black_box(backend.solve().map(|s| s.objective).unwrap_or(f64::NAN))
        })
    });
}

fn bench_shape(c: &mut Criterion, shape: &str, qp: &QpProblem, second: &QpProblem) {
    let mut group = c.benchmark_group(format!("qp/{shape}"));
    group
        .sample_size(30)
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_millis(1500));
    let qs = drift(qp, 32, 0.01);
    for kind in QpBackendKind::ALL {
        if !kind.is_available() {
            continue;
        }
        let settings = settings_for(kind);
        let Ok(mut backend) = make_backend(kind, &settings) else {
            continue;
        };
        describe_solves(backend.as_mut(), shape, kind, qp, &qs[1]);
        group.bench_function(BenchmarkId::new("cold", kind.name()), |b| {
            b.iter(|| {
                let mut fresh = make_backend(kind, &settings).unwrap_or_else(|e| panic!("{e}"));
                fresh.setup(black_box(qp)).unwrap_or_else(|e| panic!("{e}"));
                black_box(fresh.solve().map(|s| s.objective).unwrap_or(f64::NAN))
            })
        });
        if kind == QpBackendKind::Dense {
            backend.setup(qp).unwrap_or_else(|e| panic!("{e}"));
            let id = BenchmarkId::new("cold_noalloc", kind.name());
            bench_full_updates(&mut group, id, backend.as_mut(), [qp, second], true);
        }
        backend.setup(qp).unwrap_or_else(|e| panic!("{e}"));
        let _ = backend.solve();
        let mut k = 0;
        group.bench_function(BenchmarkId::new("warm", kind.name()), |b| {
            b.iter(|| {
                k = (k + 1) % qs.len();
                backend
                    .update_q(black_box(qs[k].as_ref()))
                    .unwrap_or_else(|e| panic!("{e}"));
                black_box(backend.solve().map(|s| s.objective).unwrap_or(f64::NAN))
            })
        });
        if shape == "a_zstep_14x22" {
            let id = BenchmarkId::new("warm_full", kind.name());
            bench_full_updates(&mut group, id, backend.as_mut(), [qp, second], false);
        }
    }
    group.finish();
}

/// A nearby problem (a perturbed copy) for the full-update benchmarks.
fn nearby(qp: &QpProblem, seed: u64) -> QpProblem {
    let mut rng = Rng::new(seed);
    let mut out = qp.clone();
    let n = qp.n();
    for j in 0..n {
        out.q[j] += rng.uniform(-0.05, 0.05);
        for i in 0..=j {
            let d = if i == j { rng.uniform(0.0, 0.02) } else { 0.0 };
            out.p[(i, j)] += d;
        }
    }
    for i in 0..qp.m() {
        for j in 0..n {
            if qp.a[(i, j)] != 0.0 && qp.a[(i, j)] != 1.0 {
                out.a[(i, j)] += rng.uniform(-0.01, 0.01);
            }
        }
    }
    out
}

fn benches(c: &mut Criterion) {
    let a = zstep_qp(1, 14, 8);
    bench_shape(c, "a_zstep_14x22", &a, &nearby(&a, 2));
    let b = box7(3);
    bench_shape(c, "b_box_7", &b, &nearby(&b, 4));
    let m = medium(5);
    bench_shape(c, "c_medium_100x200", &m, &nearby(&m, 6));
}

criterion_group!(qp_benches, benches);
criterion_main!(qp_benches);
