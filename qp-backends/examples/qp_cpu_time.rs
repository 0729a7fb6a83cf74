//! CPU time per QP solve (thread CPU time from /proc/thread-self/schedstat), robust to other
//! processes sharing the cores, for the dense backend's hot loop on the z-step shape.
//!
//! Run: `cargo run --release -p tompc-qp-backends --example qp_cpu_time [--features osqp]`.

use std::fs;
use std::hint::black_box;
use std::time::Instant;

use faer::Col;
use tompc_core::qp::{QpBackend, QpProblem, QpSettings};
use tompc_qp_backends::{make_backend, QpBackendKind};

fn thread_cpu_ns() -> Option<u64> {
    let s = fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    s.split_whitespace().next()?.parse().ok()
}

struct Rng(u64);
impl Rng {
    fn uniform(&mut self, a: f64, b: f64) -> f64 {
        let mut x = self.0;
        x ^= x >> 12;
        x ^= x << 25;
        x ^= x >> 27;
        self.0 = x;
        a + (b - a) * ((x.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64)
    }
}

fn zstep(seed: u64) -> QpProblem {
    let (n, h) = (14, 8);
    let mut rng = Rng(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1);
    let mut qp = QpProblem::new(n, n + h);
    let g: Vec<f64> = (0..n * 3).map(|_| rng.uniform(-1.0, 1.0)).collect();
    for i in 0..n {
        for j in 0..n {
            let mut s = if i == j { 2.0 } else { 0.0 };
            for k in 0..3 {
                s += g[i * 3 + k] * g[j * 3 + k];
            }
            qp.p[(i, j)] = s;
        }
        qp.q[i] = rng.uniform(-6.0, 6.0);
        qp.a[(i, i)] = 1.0;
        qp.l[i] = -1.0;
        qp.u[i] = 1.0;
    }
    for k in 0..h {
        for j in 0..n {
            qp.a[(n + k, j)] = rng.uniform(-1.0, 1.0);
        }
        qp.u[n + k] = rng.uniform(0.2, 1.0);
    }
    qp
}

fn measure(label: &str, reps: usize, mut f: impl FnMut(usize)) {
    // Optional filter: `qp_cpu_time dense:\ warm` runs only matching lines (for profiling).
    if let Some(filter) = std::env::args().nth(1) {
        if !label.contains(&filter) {
            return;
        }
    }
    for k in 0..reps / 10 {
        f(k);
    }
    let (c0, t0) = (thread_cpu_ns(), Instant::now());
    for k in 0..reps {
        f(k);
    }
    let wall = t0.elapsed().as_secs_f64() * 1e6 / reps as f64;
    match (c0, thread_cpu_ns()) {
        (Some(a), Some(b)) => println!(
            "{label:<40} cpu {:>9.2} µs   wall {wall:>9.2} µs",
            (b - a) as f64 / 1e3 / reps as f64
        ),
        _ => println!("{label:<40} wall {wall:>9.2} µs"),
    }
}

fn main() {
    let qp = zstep(1);
    let mut other = qp.clone();
    for j in 0..qp.n() {
        other.q[j] += 0.03;
        other.p[(j, j)] += 0.01;
    }
    let d: Vec<f64> = (0..qp.n())
        .map(|j| ((j * 7) % 5) as f64 / 5.0 - 0.4)
        .collect();
    let qs: Vec<Col<f64>> = (0..32)
        .map(|k| {
            let t = (k as f64 - 16.0).abs();
            Col::from_fn(qp.n(), |j| qp.q[j] + 0.01 * t * d[j])
        })
        .collect();
    for kind in QpBackendKind::ALL {
        if !kind.is_available() {
            continue;
        }
        let settings = if kind == QpBackendKind::Osqp {
            QpSettings {
                eps_abs: 1e-5,
                eps_rel: 1e-5,
                ..QpSettings::default()
            }
        } else {
            QpSettings::default()
        };
        let reps = if kind == QpBackendKind::Dense {
            20_000
        } else {
            1_000
        };
        let new = || make_backend(kind, &settings).unwrap_or_else(|e| panic!("{e}"));
        measure(&format!("{kind}: cold (new + setup + solve)"), reps, |_| {
            let mut b = new();
            b.setup(&qp).unwrap_or_else(|e| panic!("{e}"));
            black_box(b.solve().map(|s| s.objective).ok());
        });
        let mut b = new();
        b.setup(&qp).unwrap_or_else(|e| panic!("{e}"));
        measure(&format!("{kind}: cold, no alloc (update all)"), reps, |k| {
            b.update(if k % 2 == 0 { &other } else { &qp })
                .unwrap_or_else(|e| panic!("{e}"));
            b.cold_start();
            black_box(b.solve().map(|s| s.objective).ok());
        });
        measure(&format!("{kind}: warm (update q)"), reps, |k| {
            b.update_q(qs[k % qs.len()].as_ref())
                .unwrap_or_else(|e| panic!("{e}"));
            black_box(b.solve().map(|s| s.objective).ok());
        });
        measure(&format!("{kind}: warm (update all)"), reps, |k| {
            b.update(if k % 2 == 0 { &other } else { &qp })
                .unwrap_or_else(|e| panic!("{e}"));
            black_box(b.solve().map(|s| s.objective).ok());
        });
    }
}
