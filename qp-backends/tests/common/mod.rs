//! Random QP generators for the backend tests: feasible problems with a known optimum (built from
//! the KKT conditions) and primal-infeasible problems (with a Farkas-certified contradictory row).
#![allow(dead_code)]

use faer::{Col, Mat};
use tompc_core::qp::QpProblem;

/// The seeded generator of the QPs (xorshift64*, [`Rng::new`]).
pub use tompc_test_kit::Rng;

mod zstep;
#[allow(unused_imports)] // not every test binary builds z-steps
pub use zstep::zstep_qp;

/// A feasible random QP with a known optimal point.
pub struct Generated {
    pub qp: QpProblem,
    pub x_opt: Col<f64>,
    pub f_opt: f64,
    /// P is positive definite, so the primal solution is unique.
    pub unique: bool,
}

/// Random convex QP with `n` variables and `m` rows; `spd` picks P ≻ 0, else P ⪰ 0 of lower
/// rank. Rows mix equalities, active/inactive one- and two-sided bounds, free rows and
/// duplicated (redundant) rows; x_opt is optimal by construction (q = −P x − Aᵀy with y of the
/// right signs).
pub fn feasible_qp(seed: u64, n: usize, m: usize, spd: bool) -> Generated {
    let mut rng = Rng::new(seed);
    // PSD case: rank(P) + m ≥ n and the first min(n, m) rows are two-sided boxes on single
    // variables, so P's null space meets no unbounded direction (the problem is bounded robustly,
    // not just because q lies exactly in a subspace).
    let rank = if spd {
        n
    } else {
        rng.below(n).max(n.saturating_sub(m))
    };
    let boxed = if spd { 0 } else { n.min(m) };
    let p = random_hessian(&mut rng, n, rank, spd);
    let x0 = Col::from_fn(n, |_| rng.uniform(-1.0, 1.0));
    let mut rows = Rows {
        a: Mat::zeros(m, n),
        l: Col::full(m, f64::NEG_INFINITY),
        u: Col::full(m, f64::INFINITY),
        y: Col::zeros(m),
    };
    for i in 0..m {
        rows.random_row(&mut rng, i, boxed);
        let mut ax = 0.0;
        for j in 0..n {
            ax += rows.a[(i, j)] * x0[j];
        }
        rows.random_bounds(&mut rng, i, boxed, ax);
    }
    let q = stationary_q(&p, &rows, &x0);
    let Rows { a, l, u, .. } = rows;
    let qp = QpProblem { p, q, a, l, u };
    let f_opt = qp.objective(x0.as_ref());
    Generated {
        qp,
        x_opt: x0,
        f_opt,
        unique: spd,
    }
}

/// P = B Bᵀ / rank (+ a random shift of the diagonal when `spd`), B random n × rank.
fn random_hessian(rng: &mut Rng, n: usize, rank: usize, spd: bool) -> Mat<f64> {
    let b = Mat::from_fn(n, rank.max(1), |_, _| rng.uniform(-1.0, 1.0));
    let shift = if spd { rng.uniform(0.2, 1.0) } else { 0.0 };
    let mut p = Mat::<f64>::zeros(n, n);
    if rank > 0 {
        for i in 0..n {
            for j in 0..n {
                let mut s = 0.0;
                for k in 0..rank {
                    s += b[(i, k)] * b[(j, k)];
                }
                p[(i, j)] = s / rank as f64;
            }
        }
    }
    for i in 0..n {
        p[(i, i)] += shift;
    }
    p
}

/// The rows of a generated QP and the multipliers that make its optimum known.
struct Rows {
    a: Mat<f64>,
    l: Col<f64>,
    u: Col<f64>,
    y: Col<f64>,
}

impl Rows {
    /// Row `i` of A: a unit row for the first `boxed`, sometimes a positive multiple of an
    /// earlier row (redundant), otherwise random.
    fn random_row(&mut self, rng: &mut Rng, i: usize, boxed: usize) {
        let a = &mut self.a;
        let n = a.ncols();
        if i < boxed {
            a[(i, i)] = 1.0;
        } else if i > 0 && rng.chance(0.1) {
            // Redundant: a positive multiple of an earlier row.
            let src = rng.below(i);
            let c = rng.uniform(0.5, 2.0);
            for j in 0..n {
                a[(i, j)] = c * a[(src, j)];
            }
        } else {
            for j in 0..n {
                a[(i, j)] = rng.uniform(-1.0, 1.0);
            }
        }
    }

    /// Bounds of row `i` about its value `ax` at the optimum (equality, active upper or
    /// lower side, inactive box or one-sided bound, or free) and its multiplier's sign.
    fn random_bounds(&mut self, rng: &mut Rng, i: usize, boxed: usize, ax: f64) {
        let (l, u, y) = (&mut self.l, &mut self.u, &mut self.y);
        let slack = rng.uniform(0.1, 1.0);
        let mult = if rng.chance(0.2) {
            0.0
        } else {
            rng.uniform(0.1, 1.0)
        };
        let kind = if i < boxed {
            [0, 1, 3, 5][rng.below(4)]
        } else {
            rng.below(10)
        };
        match kind {
            0 => {
                l[i] = ax;
                u[i] = ax;
                y[i] = rng.uniform(-1.0, 1.0);
            }
            1 | 2 => {
                u[i] = ax;
                if i < boxed || rng.chance(0.5) {
                    l[i] = ax - slack;
                }
                y[i] = mult;
            }
            3 | 4 => {
                l[i] = ax;
                if i < boxed || rng.chance(0.5) {
                    u[i] = ax + slack;
                }
                y[i] = -mult;
            }
            5 | 6 => {
                l[i] = ax - slack;
                u[i] = ax + rng.uniform(0.1, 1.0);
            }
            7 => u[i] = ax + slack,
            8 => l[i] = ax - slack,
            _ => {}
        }
    }
}

/// q = −P x0 − Aᵀy: x0 and y then meet the KKT conditions.
fn stationary_q(p: &Mat<f64>, rows: &Rows, x0: &Col<f64>) -> Col<f64> {
    let (n, m) = (p.nrows(), rows.a.nrows());
    let mut q = Col::<f64>::zeros(n);
    for j in 0..n {
        let mut s = 0.0;
        for k in 0..n {
            s += p[(j, k)] * x0[k];
        }
        for i in 0..m {
            s += rows.a[(i, j)] * rows.y[i];
        }
        q[j] = -s;
    }
    q
}

/// A primal-infeasible QP: a feasible random QP plus a row contradicting a non-negative
/// combination of its bounded rows (Farkas), or, when it has none, a contradictory pair.
pub fn infeasible_qp(seed: u64, n: usize, m: usize, spd: bool) -> QpProblem {
    let base = feasible_qp(seed, n, m, spd).qp;
    let mut rng = Rng::new(seed ^ 0xDEAD_BEEF);
    let mut r = vec![0.0; n];
    let mut beta = 0.0;
    let mut used = 0;
    for _ in 0..3 {
        if m == 0 {
            break;
        }
        let i = rng.below(m);
        let c = rng.uniform(0.2, 1.0);
        if base.u[i].is_finite() {
            for (j, rj) in r.iter_mut().enumerate() {
                *rj += c * base.a[(i, j)];
            }
            beta += c * base.u[i];
            used += 1;
        } else if base.l[i].is_finite() {
            for (j, rj) in r.iter_mut().enumerate() {
                *rj -= c * base.a[(i, j)];
            }
            beta -= c * base.l[i];
            used += 1;
        }
    }
    let norm = r.iter().fold(0.0f64, |s, v| s.max(v.abs()));
    let extra = if used > 0 && norm > 1e-3 { 1 } else { 2 };
    let mm = m + extra;
    let mut qp = QpProblem::new(n, mm);
    qp.p.as_mut().copy_from(base.p.as_ref());
    qp.q.as_mut().copy_from(base.q.as_ref());
    for i in 0..m {
        for j in 0..n {
            qp.a[(i, j)] = base.a[(i, j)];
        }
        qp.l[i] = base.l[i];
        qp.u[i] = base.u[i];
    }
    let margin = rng.uniform(0.5, 2.0);
    if extra == 1 {
        for (j, rj) in r.iter().enumerate() {
            qp.a[(m, j)] = *rj;
        }
        qp.l[m] = beta + margin;
        if rng.chance(0.5) {
            qp.u[m] = beta + margin + 1.0;
        }
    } else {
        let c = rng.uniform(0.5, 2.0);
        for j in 0..n {
            let v = rng.uniform(-1.0, 1.0);
            qp.a[(m, j)] = v;
            qp.a[(m + 1, j)] = c * v;
        }
        qp.u[m] = 0.0;
        qp.l[m + 1] = c * margin;
    }
    qp
}
