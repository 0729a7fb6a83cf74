//! CPU time per QP solve (the thread's CPU clock), less disturbed than wall time by other
//! processes sharing the cores, on the z-step shape (14 variables, 14 boxes + 8 half-spaces).
//!
//! Run: `cargo run --release -p tompc-qp-backends --example qp_cpu_time [--features osqp]`.

use std::hint::black_box;
use std::time::Instant;

use faer::Col;
use tompc_core::qp::{QpBackend, QpProblem, QpSettings};
use tompc_qp_backends::{make_backend, QpBackendKind};

/// The z-step problem of the tests and the benchmark.
#[path = "../tests/common/zstep.rs"]
mod zstep;
use zstep::zstep_qp;

#[repr(C)]
struct Timespec {
    tv_sec: i64,
    tv_nsec: i64,
}

extern "C" {
    fn clock_gettime(clock: i32, tp: *mut Timespec) -> i32;
}

/// Linux `CLOCK_THREAD_CPUTIME_ID`.
const CLOCK_THREAD_CPUTIME_ID: i32 = 3;

fn thread_cpu_ns() -> Option<u64> {
    let mut ts = Timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec (64-bit Linux layout).
    let rc = unsafe { clock_gettime(CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    (rc == 0).then(|| ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64)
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
    // Seven batches: the minimum is the least disturbed by other processes, the median typical.
    let batch = (reps / 7).max(1);
    let mut cpu = Vec::new();
    let mut wall = Vec::new();
    for _ in 0..7 {
        let (c0, t0) = (thread_cpu_ns(), Instant::now());
        for k in 0..batch {
            f(k);
        }
        wall.push(t0.elapsed().as_secs_f64() * 1e6 / batch as f64);
        if let (Some(a), Some(b)) = (c0, thread_cpu_ns()) {
            cpu.push((b - a) as f64 / 1e3 / batch as f64);
        }
    }
    let stats = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        (
            v.first().copied().unwrap_or(f64::NAN),
            v.get(v.len() / 2).copied().unwrap_or(f64::NAN),
        )
    };
    let (cmin, cmed) = stats(&mut cpu);
    let (wmin, wmed) = stats(&mut wall);
    println!(
        "{label:<52} cpu min {cmin:>8.2} µs med {cmed:>8.2} µs | wall min {wmin:>8.2} µs med {wmed:>8.2} µs"
    );
}

/// The z-step QP, a perturbed copy (P and q changed) and a slowly changing sequence of q.
struct Inputs {
    qp: QpProblem,
    other: QpProblem,
    qs: Vec<Col<f64>>,
}

fn inputs() -> Inputs {
    let qp = zstep_qp(1, 14, 8);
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
    Inputs { qp, other, qs }
}

fn main() {
    let inp = inputs();
    #[cfg(feature = "osqp")]
    osqp_fast(&inp);
    dense_bulk_adds(&inp);
    every_backend(&inp);
}

/// OSQP at its own default accuracy (1e-3) without polishing: its fastest usual setting.
#[cfg(feature = "osqp")]
fn osqp_fast(inp: &Inputs) {
    let fast = QpSettings {
        eps_abs: 1e-3,
        eps_rel: 1e-3,
        ..QpSettings::default()
    };
    let mut b = tompc_qp_backends::OsqpBackend::new(fast.clone()).with_polish(false);
    measure(
        "osqp (1e-3, no polish): cold (new + setup + solve)",
        1000,
        |_| {
            let mut c = tompc_qp_backends::OsqpBackend::new(fast.clone()).with_polish(false);
            c.setup(&inp.qp).unwrap_or_else(|e| panic!("{e}"));
            black_box(c.solve().map(|s| s.objective).ok());
        },
    );
    b.setup(&inp.qp).unwrap_or_else(|e| panic!("{e}"));
    measure("osqp (1e-3, no polish): warm (update q)", 1000, |k| {
        b.update_q(inp.qs[k % inp.qs.len()].as_ref())
            .unwrap_or_else(|e| panic!("{e}"));
        black_box(b.solve().map(|s| s.objective).ok());
    });
    if let Ok(s) = b.solve() {
        println!("  (last: {}, {} iterations)", s.status, s.iterations);
    }
}

/// The dense backend's cold start with one add per iteration vs all violated rows at once.
fn dense_bulk_adds(inp: &Inputs) {
    for bulk in [false, true, false, true] {
        let settings = tompc_qp_backends::DenseSettings {
            add_all_violated: bulk,
            ..Default::default()
        };
        let mut b = tompc_qp_backends::DenseActiveSet::with_settings(settings);
        b.setup(&inp.qp).unwrap_or_else(|e| panic!("{e}"));
        measure(
            &format!("dense add_all_violated={bulk}: cold, no alloc"),
            20_000,
            |k| {
                b.update(if k % 2 == 0 { &inp.other } else { &inp.qp })
                    .unwrap_or_else(|e| panic!("{e}"));
                b.cold_start();
                black_box(b.solve().map(|s| s.objective).ok());
            },
        );
        if let Ok(s) = b.solve() {
            println!("  (hot re-solve: {} iterations)", s.iterations);
        }
        b.cold_start();
        if let Ok(s) = b.solve() {
            println!("  (cold: {} iterations)", s.iterations);
        }
    }
}

/// Cold, cold without allocation and warm solves of every available backend.
fn every_backend(inp: &Inputs) {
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
            b.setup(&inp.qp).unwrap_or_else(|e| panic!("{e}"));
            black_box(b.solve().map(|s| s.objective).ok());
        });
        let mut b = new();
        b.setup(&inp.qp).unwrap_or_else(|e| panic!("{e}"));
        measure(&format!("{kind}: cold, no alloc (update all)"), reps, |k| {
            b.update(if k % 2 == 0 { &inp.other } else { &inp.qp })
                .unwrap_or_else(|e| panic!("{e}"));
            b.cold_start();
            black_box(b.solve().map(|s| s.objective).ok());
        });
        measure(&format!("{kind}: warm (update q)"), reps, |k| {
            b.update_q(inp.qs[k % inp.qs.len()].as_ref())
                .unwrap_or_else(|e| panic!("{e}"));
            black_box(b.solve().map(|s| s.objective).ok());
        });
        if let Ok(s) = b.solve() {
            println!("  (last: {}, {} iterations)", s.status, s.iterations);
        }
        measure(&format!("{kind}: warm (update all)"), reps, |k| {
            b.update(if k % 2 == 0 { &inp.other } else { &inp.qp })
                .unwrap_or_else(|e| panic!("{e}"));
            black_box(b.solve().map(|s| s.objective).ok());
        });
    }
}
