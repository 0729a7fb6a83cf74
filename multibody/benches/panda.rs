//! Criterion benchmarks of the multibody algorithms on our Panda (7 DoF, fingers fixed).
//! Run: `cargo bench -p tompc-multibody --bench panda`. Figures go to BENCHMARKS.md.
//!
//! Two groups: `panda` (wall-clock time, criterion's default) and `panda_cpu` (CPU time of the
//! benchmarking thread, `CLOCK_THREAD_CPUTIME_ID`), which is not inflated when other processes
//! share the cores, as they do on our shared 2-core machines.

use criterion::measurement::{Measurement, ValueFormatter, WallTime};
use criterion::{criterion_group, criterion_main, BenchmarkGroup, Criterion};
use nalgebra::{DMatrix, Vector3};
use std::hint::black_box;
use tompc_multibody::*;

const NSTATES: usize = 64;

struct States {
    q: Vec<[f64; 7]>,
    v: Vec<[f64; 7]>,
    a: Vec<[f64; 7]>,
}

fn states() -> States {
    let mut x: u64 = 0x9e37_79b9_7f4a_7c15;
    let mut next = move || {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        (x >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    let mut s = States {
        q: vec![],
        v: vec![],
        a: vec![],
    };
    for _ in 0..NSTATES {
        s.q.push(std::array::from_fn(|_| 2.0 * next()));
        s.v.push(std::array::from_fn(|_| next()));
        s.a.push(std::array::from_fn(|_| next()));
    }
    s
}

/// CPU time of the calling thread, in nanoseconds.
struct ThreadCpu {
    wall: WallTime,
}

fn thread_cpu_ns() -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime writes into the valid timespec we pass.
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

impl Measurement for ThreadCpu {
    type Intermediate = u64;
    type Value = f64;
    fn start(&self) -> u64 {
        thread_cpu_ns()
    }
    fn end(&self, i: u64) -> f64 {
        (thread_cpu_ns() - i) as f64
    }
    fn add(&self, a: &f64, b: &f64) -> f64 {
        a + b
    }
    fn zero(&self) -> f64 {
        0.0
    }
    fn to_f64(&self, v: &f64) -> f64 {
        *v
    }
    fn formatter(&self) -> &dyn ValueFormatter {
        self.wall.formatter()
    }
}

fn bench_wall(c: &mut Criterion) {
    bench(c, "panda");
}

fn bench_cpu(c: &mut Criterion<ThreadCpu>) {
    bench(c, "panda_cpu");
}

fn bench<M: Measurement>(c: &mut Criterion<M>, group: &str) {
    let mut f = Fixture::new();
    let mut g = c.benchmark_group(group);
    bench_dynamics(&mut g, &mut f);
    bench_jacobian_and_derivatives(&mut g, &mut f);
    bench_distances(&mut g, &mut f);
    g.finish();
}

/// The Panda, its data and the states the benchmarks cycle through (one shared cursor, so
/// successive calls see different states).
struct Fixture {
    model: Model,
    d: Data,
    s: States,
    hand: usize,
    jac: DMatrix<f64>,
    k: usize,
}

impl Fixture {
    fn new() -> Self {
        let path =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../problems/assets/panda.urdf");
        let model = Model::from_urdf_file(path).expect("panda urdf");
        let d = model.create_data();
        let hand = model.frame_id("panda_hand").expect("hand frame");
        let jac = DMatrix::zeros(6, model.nv());
        Fixture {
            model,
            d,
            s: states(),
            hand,
            jac,
            k: 0,
        }
    }

    /// The index of the next state.
    #[inline]
    fn idx(&mut self) -> usize {
        self.k = (self.k + 1) % NSTATES;
        self.k
    }
}

/// RNEA, ABA, CRBA, gravity and nonlinear effects.
fn bench_dynamics<M: Measurement>(g: &mut BenchmarkGroup<'_, M>, f: &mut Fixture) {
    g.bench_function("rnea", |b| {
        b.iter(|| {
            let i = f.idx();
            black_box(rnea(&f.model, &mut f.d, &f.s.q[i], &f.s.v[i], &f.s.a[i], &[]).is_ok())
        })
    });
    g.bench_function("aba", |b| {
        b.iter(|| {
            let i = f.idx();
            black_box(aba(&f.model, &mut f.d, &f.s.q[i], &f.s.v[i], &f.s.a[i], &[]).is_ok())
        })
    });
    g.bench_function("crba", |b| {
        b.iter(|| {
            let i = f.idx();
            black_box(crba(&f.model, &mut f.d, &f.s.q[i]).is_ok())
        })
    });
    g.bench_function("gravity", |b| {
        b.iter(|| {
            let i = f.idx();
            black_box(generalized_gravity(&f.model, &mut f.d, &f.s.q[i]).is_ok())
        })
    });
    g.bench_function("nle", |b| {
        b.iter(|| {
            let i = f.idx();
            black_box(nonlinear_effects(&f.model, &mut f.d, &f.s.q[i], &f.s.v[i]).is_ok())
        })
    });
}

/// The hand Jacobian (with forward kinematics), the RNEA and ABA derivatives and M⁻¹.
fn bench_jacobian_and_derivatives<M: Measurement>(g: &mut BenchmarkGroup<'_, M>, f: &mut Fixture) {
    g.bench_function("fk_hand_jacobian", |b| {
        b.iter(|| {
            let i = f.idx();
            black_box(
                compute_frame_jacobian(
                    &f.model,
                    &mut f.d,
                    &f.s.q[i],
                    f.hand,
                    ReferenceFrame::Local,
                    &mut f.jac,
                )
                .is_ok(),
            )
        })
    });
    g.bench_function("rnea_derivatives", |b| {
        b.iter(|| {
            let i = f.idx();
            let s = &f.s;
            black_box(rnea_derivatives(&f.model, &mut f.d, &s.q[i], &s.v[i], &s.a[i], &[]).is_ok())
        })
    });
    g.bench_function("aba_derivatives", |b| {
        b.iter(|| {
            let i = f.idx();
            let s = &f.s;
            black_box(aba_derivatives(&f.model, &mut f.d, &s.q[i], &s.v[i], &s.a[i], &[]).is_ok())
        })
    });
    g.bench_function("minverse", |b| {
        b.iter(|| {
            let i = f.idx();
            black_box(compute_minverse(&f.model, &mut f.d, &f.s.q[i]).is_ok())
        })
    });
}

/// Forward kinematics then the distances of every robot primitive to one sphere.
fn bench_distances<M: Measurement>(g: &mut BenchmarkGroup<'_, M>, f: &mut Fixture) {
    let mut set = CollisionSet::new(&f.model);
    set.add_obstacle(Obstacle {
        name: "ball".into(),
        shape: Shape::Sphere { radius: 0.1 },
        pose: Se3::from_translation(Vector3::new(0.5, 0.1, 0.4)),
    })
    .unwrap();
    g.bench_function("fk_distances_one_sphere", |b| {
        b.iter(|| {
            let i = f.idx();
            let ok = forward_kinematics(&f.model, &mut f.d, &f.s.q[i]).is_ok()
                && compute_distances(&f.model, &f.d, &mut set).is_ok();
            black_box(ok)
        })
    });
}

criterion_group!(wall, bench_wall);
criterion_group! {
    name = cpu;
    config = Criterion::default().with_measurement(ThreadCpu { wall: WallTime });
    targets = bench_cpu
}
criterion_main!(wall, cpu);
