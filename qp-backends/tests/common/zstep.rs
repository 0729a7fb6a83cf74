//! The z-step QP of the tests, the benchmark and the CPU-time example (benches and examples
//! include this file by path, so all three solve the same problems).

use faer::Mat;
use tompc_core::qp::QpProblem;
use tompc_test_kit::Rng;

/// The ToMPC z-step shape (paper (32)): `n` joint-space variables with a box on each, `h`
/// half-spaces (linearised collision distances), P = ρI + low rank (the ℓ_rep term).
pub fn zstep_qp(seed: u64, n: usize, h: usize) -> QpProblem {
    let mut rng = Rng::new(seed);
    let m = n + h;
    let mut qp = QpProblem::new(n, m);
    let rho = 2.0;
    let r = 3;
    let g = Mat::from_fn(n, r, |_, _| rng.uniform(-1.0, 1.0));
    for i in 0..n {
        for j in 0..n {
            let mut s = 0.0;
            for k in 0..r {
                s += g[(i, k)] * g[(j, k)];
            }
            qp.p[(i, j)] = s + if i == j { rho } else { 0.0 };
        }
    }
    for j in 0..n {
        qp.q[j] = rng.uniform(-6.0, 6.0);
    }
    for i in 0..n {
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
