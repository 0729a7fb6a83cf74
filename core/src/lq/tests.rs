//! The Riccati solver on small random LQs: against a dense KKT solve, the affine sweep against a
//! fresh factorisation, the restarted backward pass against the full one, the regularisation.

use super::*;
use crate::problem::KnotModel;
use tompc_test_kit::Rng;

const T: usize = 6;
const NX: usize = 3;
const NU: usize = 2;

fn random_mat(rng: &mut Rng, r: usize, c: usize, scale: f64) -> Mat<f64> {
    Mat::from_fn(r, c, |_, _| rng.uniform(-scale, scale))
}

/// T + 1 knot models: random A, B, and a positive definite cost Hessian [Q Sᵀ; S R] = MᵀM + I.
fn random_models(rng: &mut Rng) -> Vec<KnotModel> {
    (0..=T)
        .map(|t| {
            let nu = if t < T { NU } else { 0 };
            let nf = if t < T { NX } else { 0 };
            let n = NX + nu;
            let m = random_mat(rng, n, n, 1.0);
            let h = Mat::from_fn(n, n, |i, j| {
                (0..n).map(|k| m[(k, i)] * m[(k, j)]).sum::<f64>() + if i == j { 1.0 } else { 0.0 }
            });
            let mut cost = QuadraticModel::zeros(NX, nu);
            cost.lxx = Mat::from_fn(NX, NX, |i, j| h[(i, j)]);
            cost.lux = Mat::from_fn(nu, NX, |i, j| h[(NX + i, j)]);
            cost.luu = Mat::from_fn(nu, nu, |i, j| h[(NX + i, NX + j)]);
            cost.lx = rng.vec(NX, -1.0, 1.0);
            cost.lu = rng.vec(nu, -1.0, 1.0);
            KnotModel {
                fx: random_mat(rng, nf, nf, 0.8),
                fu: random_mat(rng, nf, nu, 1.0),
                cost,
            }
        })
        .collect()
}

fn random_lq(rng: &mut Rng) -> (Vec<KnotModel>, LqProblem) {
    let models = random_models(rng);
    let mut lq = LqProblem::new(T, NX, NU);
    lq.set_gaps(|_, g| g.iter_mut().for_each(|v| *v = rng.uniform(-0.5, 0.5)));
    (models, lq)
}

/// Solves `a z = b` by Gaussian elimination with partial pivoting.
fn dense_solve(mut a: Vec<Vec<f64>>, mut b: Vec<f64>) -> Vec<f64> {
    let n = b.len();
    for c in 0..n {
        let p = (c..n)
            .max_by(|&i, &j| a[i][c].abs().total_cmp(&a[j][c].abs()))
            .unwrap();
        a.swap(c, p);
        b.swap(c, p);
        for r in c + 1..n {
            let f = a[r][c] / a[c][c];
            for k in c..n {
                a[r][k] -= f * a[c][k];
            }
            b[r] -= f * b[c];
        }
    }
    let mut z = vec![0.0; n];
    for r in (0..n).rev() {
        let s: f64 = (r + 1..n).map(|k| a[r][k] * z[k]).sum();
        z[r] = (b[r] - s) / a[r][r];
    }
    z
}

/// The LQ's minimiser (δx_0..δx_T, δu_0..δu_{T−1}) from its dense KKT system, and the
/// objective's value there.
fn dense_kkt(models: &[KnotModel], lq: &LqProblem) -> (Vec<Vec<f64>>, Vec<Vec<f64>>, f64) {
    let nz = (T + 1) * NX + T * NU;
    let (xi, ui) = (|t: usize| t * NX, |t: usize| (T + 1) * NX + t * NU);
    let nc = (T + 1) * NX;
    let n = nz + nc;
    let mut a = vec![vec![0.0; n]; n];
    let mut b = vec![0.0; n];
    for (t, m) in models.iter().enumerate() {
        let c = &m.cost;
        for i in 0..NX {
            b[xi(t) + i] = -c.lx[i];
            for j in 0..NX {
                a[xi(t) + i][xi(t) + j] = c.lxx[(i, j)];
            }
        }
        if t < T {
            for i in 0..NU {
                b[ui(t) + i] = -c.lu[i];
                for j in 0..NU {
                    a[ui(t) + i][ui(t) + j] = c.luu[(i, j)];
                }
                for j in 0..NX {
                    a[ui(t) + i][xi(t) + j] = c.lux[(i, j)];
                    a[xi(t) + j][ui(t) + i] = c.lux[(i, j)];
                }
            }
        }
    }
    // constraints: δx_0 = f_0; δx_{t+1} − A δx_t − B δu_t = f_{t+1}
    let mut put = |row: usize, col: usize, v: f64| {
        a[nz + row][col] = v;
        a[col][nz + row] = v;
    };
    for i in 0..NX {
        put(i, xi(0) + i, 1.0);
    }
    for t in 0..T {
        let m = &models[t];
        for i in 0..NX {
            let row = (t + 1) * NX + i;
            put(row, xi(t + 1) + i, 1.0);
            for j in 0..NX {
                put(row, xi(t) + j, -m.fx[(i, j)]);
            }
            for j in 0..NU {
                put(row, ui(t) + j, -m.fu[(i, j)]);
            }
        }
    }
    for t in 0..=T {
        for i in 0..NX {
            b[nz + t * NX + i] = lq.gap(t)[i];
        }
    }
    let z = dense_solve(a.clone(), b.clone());
    let dx: Vec<Vec<f64>> = (0..=T).map(|t| z[xi(t)..xi(t) + NX].to_vec()).collect();
    let du: Vec<Vec<f64>> = (0..T).map(|t| z[ui(t)..ui(t) + NU].to_vec()).collect();
    // objective ½zᵀHz + gᵀz (H and −g in the first nz rows and columns)
    let value: f64 = (0..nz)
        .map(|i| -b[i] * z[i] + 0.5 * z[i] * (0..nz).map(|j| a[i][j] * z[j]).sum::<f64>())
        .sum();
    (dx, du, value)
}

fn close(a: &[f64], b: &[f64], tol: f64) -> bool {
    a.iter()
        .zip(b)
        .all(|(x, y)| (x - y).abs() <= tol * (1.0 + y.abs()))
}

#[test]
fn the_riccati_solution_is_the_dense_kkt_solution() {
    let mut rng = Rng::new(7);
    for _ in 0..5 {
        let (mut models, lq) = random_lq(&mut rng);
        let mut riccati = Riccati::new(T, NX, NX, NU);
        riccati
            .factorize(&mut models[..], &lq, 0.0, None)
            .expect("positive definite");
        let (d1, d2) = riccati.expected_change(&models[..], &lq);
        let (dx, du, value) = dense_kkt(&models, &lq);
        for t in 0..=T {
            assert!(close(riccati.dx(t), &dx[t], 1e-9), "δx_{t}");
        }
        for t in 0..T {
            assert!(close(riccati.du(t), &du[t], 1e-9), "δu_{t}");
        }
        // the predicted change at α = 1 is the LQ objective at its minimiser
        assert!(
            (d1 + 0.5 * d2 - value).abs() <= 1e-9 * (1.0 + value.abs()),
            "{} vs {value}",
            d1 + 0.5 * d2
        );
    }
}

#[test]
fn the_affine_sweep_equals_a_fresh_factorisation_for_new_linear_terms() {
    let mut rng = Rng::new(11);
    let (mut models, mut lq) = random_lq(&mut rng);
    let reg = 1e-3;
    let mut swept = Riccati::new(T, NX, NX, NU);
    swept
        .factorize(&mut models[..], &lq, reg, None)
        .expect("factorises");
    let before: Vec<f64> = swept.policy(0).expect("knot 0").feedforward.to_vec();
    // new linear terms q, r and gaps only
    for m in &mut models {
        m.cost
            .lx
            .iter_mut()
            .for_each(|v| *v = rng.uniform(-2.0, 2.0));
        m.cost
            .lu
            .iter_mut()
            .for_each(|v| *v = rng.uniform(-2.0, 2.0));
    }
    lq.set_gaps(|_, g| g.iter_mut().for_each(|v| *v = rng.uniform(-0.5, 0.5)));
    let stop = swept.affine_sweep(&models[..], &lq);
    swept.linear_rollout(&models[..], &lq);
    let mut fresh = Riccati::new(T, NX, NX, NU);
    let stop_fresh = fresh
        .factorize(&mut models[..], &lq, reg, None)
        .expect("factorises");
    fresh.linear_rollout(&models[..], &lq);
    assert!(
        (stop - stop_fresh).abs() <= 1e-10 * stop_fresh,
        "{stop} vs {stop_fresh}"
    );
    for t in 0..T {
        let (a, b) = (
            swept.policy(t).expect("knot"),
            fresh.policy(t).expect("knot"),
        );
        assert!(close(a.feedforward, b.feedforward, 1e-10), "k_{t}");
        assert!(
            close(a.value_gradient, b.value_gradient, 1e-10),
            "V_x at {t}"
        );
        assert!(close(swept.du(t), fresh.du(t), 1e-10), "δu_{t}");
    }
    assert!(
        !close(&before, fresh.policy(0).expect("knot 0").feedforward, 1e-3),
        "the new terms move the feed-forward"
    );
}

#[test]
fn a_restart_through_a_knot_equals_the_full_refactorisation() {
    let mut rng = Rng::new(5);
    let (mut models, mut lq) = random_lq(&mut rng);
    let reg = 1e-6;
    let through = 2;
    let mut restarted = Riccati::new(T, NX, NX, NU);
    restarted
        .factorize(&mut models[..], &lq, reg, None)
        .expect("factorises");
    let gain_before = restarted.policy(0).expect("knot 0").gain.clone();
    // knots ≤ `through` get a heavier cost of their own (a penalty entering there)
    for t in 0..=through {
        let c = lq.own_hessian(t, &models[t].cost);
        for i in 0..NU {
            c.luu[(i, i)] += 5.0;
        }
        c.lxx[(0, 0)] += 3.0;
        lq.own_gradient(t, &models[t].cost);
    }
    restarted
        .refactorize_through(&models[..], &lq, reg, through)
        .expect("factorises");
    let mut full = Riccati::new(T, NX, NX, NU);
    full.factorize(&mut models[..], &lq, reg, None)
        .expect("factorises");
    for t in 0..T {
        let (a, b) = (
            restarted.policy(t).expect("knot"),
            full.policy(t).expect("knot"),
        );
        assert_eq!(a.gain, b.gain, "K_{t}");
        assert_eq!(a.feedforward, b.feedforward, "k_{t}");
        assert_eq!(a.value_hessian, b.value_hessian, "V_xx at {t}");
        assert_eq!(a.value_gradient, b.value_gradient, "V_x at {t}");
    }
    assert_ne!(
        &gain_before,
        full.policy(0).expect("knot 0").gain,
        "the new cost moves the gains"
    );
}

#[test]
fn an_indefinite_control_hessian_needs_regularisation() {
    let mut rng = Rng::new(3);
    let (mut models, lq) = random_lq(&mut rng);
    // R = −I at knot 4 with B = 0 there: Q_uu = −I + reg·I
    models[4].cost.luu = Mat::from_fn(NU, NU, |i, j| if i == j { -1.0 } else { 0.0 });
    models[4].cost.lux.fill(0.0);
    models[4].fu.fill(0.0);
    let mut riccati = Riccati::new(T, NX, NX, NU);
    match riccati.factorize(&mut models[..], &lq, 0.0, None) {
        Err(RiccatiFailure::NotPositiveDefinite { knot }) => assert_eq!(knot, 4),
        other => panic!("expected a failure at knot 4, got {other:?}"),
    }
    let settings = ShootingSettings::default();
    let mut reg = 0.0;
    riccati
        .factorize_regularized(&mut models[..], &lq, &mut reg, &settings, None)
        .expect("a regularisation above 1 makes it definite");
    assert!(reg > 1.0 && reg < 11.0, "reg {reg}");
}

#[test]
fn a_penalty_loaded_into_the_lq_equals_the_penalty_added_to_the_models() {
    use crate::penalty::KnotPenalty;
    let mut rng = Rng::new(9);
    let (models, mut lq) = random_lq(&mut rng);
    let y = Trajectory {
        xs: (0..=T).map(|_| rng.vec(NX, -1.0, 1.0)).collect(),
        us: (0..T).map(|_| rng.vec(NU, -1.0, 1.0)).collect(),
    };
    let penalty = Penalty {
        knots: (0..=T)
            .map(|t| {
                (t % 2 == 1).then(|| {
                    let nu = if t < T { NU } else { 0 };
                    let mut p = KnotPenalty::new(
                        random_mat(&mut rng, 2, NX, 1.0),
                        random_mat(&mut rng, 2, nu, 1.0),
                        vec![3.0, 0.5],
                    )
                    .expect("a penalty");
                    p.target = rng.vec(2, -1.0, 1.0);
                    p
                })
            })
            .collect(),
    };
    lq.load_penalty(&models[..], &penalty, &y, usize::MAX);
    for t in 0..=T {
        let mut expected = models[t].cost.clone();
        match &penalty.knots[t] {
            Some(p) => {
                assert!(lq.has_own_cost(t));
                let u: &[f64] = if t < T { &y.us[t] } else { &[] };
                p.add_to_model(&y.xs[t], u, &mut expected);
            }
            None => assert!(!lq.has_own_cost(t)),
        }
        let got = lq.cost(&models[..], t);
        assert!(close(&got.lx, &expected.lx, 1e-14), "q at {t}");
        assert!(close(&got.lu, &expected.lu, 1e-14), "r at {t}");
        assert_eq!(got.lxx, expected.lxx, "Q at {t}");
        assert_eq!(got.luu, expected.luu, "R at {t}");
    }
    lq.use_model_costs();
    assert!((0..=T).all(|t| !lq.has_own_cost(t)));
}
