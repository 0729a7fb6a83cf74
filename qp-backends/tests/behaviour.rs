//! Warm start, bad input and the factory.

mod common;

use common::{zstep_qp, Rng};
use faer::{Col, Mat};
use tompc_core::qp::{ActiveBound, QpBackend, QpError, QpProblem, QpSettings, QpStatus, WarmStart};
use tompc_core::DimensionError;
use tompc_qp_backends::{make_backend, DenseActiveSet, QpBackendKind};

fn available() -> Vec<Box<dyn QpBackend>> {
    QpBackendKind::ALL
        .iter()
        .filter(|k| k.is_available())
        .map(|&k| make_backend(k, &QpSettings::default()).expect("available"))
        .collect()
}

/// A slowly changing sequence (consecutive MPC knots / ADMM iterations): the dense backend's
/// hot start needs fewer active-set iterations than cold starts, with the same answers.
#[test]
fn dense_hot_start_beats_cold_start_on_a_slowly_changing_sequence() {
    let base = zstep_qp(7, 14, 8);
    let mut rng = Rng::new(99);
    let drift: Vec<f64> = (0..14).map(|_| rng.uniform(-1.0, 1.0)).collect();
    let mut hot = DenseActiveSet::new();
    let mut cold = DenseActiveSet::new();
    hot.setup(&base).expect("setup");
    cold.setup(&base).expect("setup");
    let (mut hot_iters, mut cold_iters) = (0, 0);
    let mut active_total = 0;
    for step in 0..60 {
        let mut q = base.q.clone();
        for (j, d) in drift.iter().enumerate() {
            q[j] += 0.02 * step as f64 * d;
        }
        hot.update_q(q.as_ref()).expect("update");
        cold.update_q(q.as_ref()).expect("update");
        cold.cold_start();
        let h = hot.solve().expect("solve").clone();
        let c = cold.solve().expect("solve").clone();
        assert_eq!(h.status, QpStatus::Solved);
        assert_eq!(c.status, QpStatus::Solved);
        assert!((h.objective - c.objective).abs() <= 1e-9 * (1.0 + c.objective.abs()));
        hot_iters += h.iterations;
        cold_iters += c.iterations;
        active_total += c
            .active_set
            .iter()
            .filter(|a| **a != ActiveBound::Inactive)
            .count();
    }
    eprintln!("hot {hot_iters} vs cold {cold_iters} active-set changes over 60 solves");
    assert!(
        active_total > 60,
        "the sequence should keep constraints active"
    );
    assert!(
        2 * hot_iters < cold_iters,
        "hot start {hot_iters} iterations vs cold {cold_iters}"
    );
}

/// An explicit warm start with the optimal active set solves with (almost) no iterations.
#[test]
fn dense_warm_start_from_an_active_set() {
    let qp = zstep_qp(3, 14, 8);
    let mut first = DenseActiveSet::new();
    first.setup(&qp).expect("setup");
    let reference = first.solve().expect("solve").clone();
    assert!(reference.iterations > 0);
    let mut fresh = DenseActiveSet::new();
    fresh.setup(&qp).expect("setup");
    fresh
        .warm_start(WarmStart {
            active_set: Some(&reference.active_set),
            ..WarmStart::default()
        })
        .expect("warm start");
    let sol = fresh.solve().expect("solve");
    assert_eq!(sol.status, QpStatus::Solved);
    assert!(sol.iterations < reference.iterations);
    assert!((sol.objective - reference.objective).abs() < 1e-10);
    // Same from the duals alone.
    let mut fresh = DenseActiveSet::new();
    fresh.setup(&qp).expect("setup");
    fresh
        .warm_start(WarmStart {
            y: Some(reference.y.as_ref()),
            ..WarmStart::default()
        })
        .expect("warm start");
    let sol = fresh.solve().expect("solve");
    assert!(sol.iterations < reference.iterations);
}

/// OSQP/Clarabel accept warm starts too (and every backend solves the z-step shape alike).
#[test]
fn every_backend_solves_the_zstep_shape_and_accepts_warm_starts() {
    let qp = zstep_qp(11, 14, 8);
    let mut reference = None;
    for mut b in available() {
        b.setup(&qp).expect("setup");
        let sol = b.solve().expect("solve").clone();
        assert!(sol.status.is_solved(), "{}: {:?}", b.name(), sol.status);
        let obj = *reference.get_or_insert(sol.objective);
        assert!(
            (sol.objective - obj).abs() <= 1e-5 * (1.0 + obj.abs()),
            "{}",
            b.name()
        );
        b.warm_start(WarmStart {
            x: Some(sol.x.as_ref()),
            y: Some(sol.y.as_ref()),
            active_set: Some(&sol.active_set),
        })
        .expect("warm start");
        let again = b.solve().expect("solve");
        assert!(again.status.is_solved());
    }
}

fn expect_err(result: Result<(), QpError>, what: &str) -> QpError {
    match result {
        Err(e) => e,
        Ok(()) => panic!("{what}: expected an error"),
    }
}

/// Bad input is a typed error before any solve, for every backend.
#[test]
fn bad_input_is_a_typed_error() {
    let good = zstep_qp(1, 4, 2);
    for mut b in available() {
        let name = b.name();
        assert!(matches!(b.solve(), Err(QpError::NotSetUp)), "{name}");
        assert!(matches!(
            b.update_q(good.q.as_ref()),
            Err(QpError::NotSetUp)
        ));
        bad_setups_are_rejected(b.as_mut(), &good);
        // After a good setup, updates are checked against the set-up size and values.
        b.setup(&good).expect("setup");
        bad_updates_are_rejected(b.as_mut(), &good);
        // The data are unchanged by rejected updates: it still solves.
        assert!(b.solve().expect("solve").status.is_solved(), "{name}");
    }
}

/// Each kind of bad problem data is its own error at setup.
fn bad_setups_are_rejected(b: &mut dyn QpBackend, good: &QpProblem) {
    let name = b.name();
    let mut bad = good.clone();
    bad.p = Mat::zeros(4, 3);
    assert!(
        matches!(
            expect_err(b.setup(&bad), name),
            QpError::NonSquareP { rows: 4, cols: 3 }
        ),
        "{name}"
    );

    let mut bad = good.clone();
    bad.p[(0, 1)] += 1.0;
    assert!(
        matches!(
            expect_err(b.setup(&bad), name),
            QpError::NonSymmetricP { row: 0, col: 1, .. }
        ),
        "{name}"
    );

    let mut bad = good.clone();
    bad.l[2] = 2.0;
    bad.u[2] = 1.0;
    assert!(
        matches!(
            expect_err(b.setup(&bad), name),
            QpError::InvalidBounds { index: 2, .. }
        ),
        "{name}"
    );

    let mut bad = good.clone();
    bad.a[(5, 3)] = f64::NAN;
    assert!(
        matches!(
            expect_err(b.setup(&bad), name),
            QpError::NotFinite {
                what: "A",
                row: 5,
                col: 3,
                ..
            }
        ),
        "{name}"
    );

    let mut bad = good.clone();
    bad.u[0] = f64::NAN;
    assert!(matches!(
        expect_err(b.setup(&bad), name),
        QpError::NotFinite { what: "u", .. }
    ));

    let mut bad = good.clone();
    bad.q = Col::zeros(5);
    let e = expect_err(b.setup(&bad), name);
    let named = match &e {
        QpError::Shape { what, .. } => *what == "P",
        QpError::Dimension(d) => d.what == "q",
        _ => false,
    };
    assert!(named, "{name}: {e}");
}

/// Updates of the wrong size or with bad values are errors after a good setup.
fn bad_updates_are_rejected(b: &mut dyn QpBackend, good: &QpProblem) {
    let name = b.name();
    let e = expect_err(b.update_q(Col::zeros(3).as_ref()), name);
    assert_eq!(
        e,
        QpError::Dimension(DimensionError::new("q", 4, 3)),
        "{name}"
    );
    assert_eq!(e.to_string(), "q: expected dimension 4, got 3");
    let e = expect_err(b.update_a(Mat::zeros(6, 5).as_ref()), name);
    assert!(
        matches!(
            e,
            QpError::Shape {
                what: "A",
                got: (6, 5),
                ..
            }
        ),
        "{name}: {e}"
    );
    assert!(e.to_string().starts_with("A: expected a "), "{name}: {e}");
    assert!(e.to_string().ends_with(" matrix, got 6×5"), "{name}: {e}");
    let mut q = good.q.clone();
    q[1] = f64::INFINITY;
    assert!(matches!(
        expect_err(b.update_q(q.as_ref()), name),
        QpError::NotFinite {
            what: "q",
            row: 1,
            ..
        }
    ));
    let l = Col::full(6, 1.0);
    let u = Col::full(6, 0.0);
    assert!(matches!(
        expect_err(b.update_bounds(l.as_ref(), u.as_ref()), name),
        QpError::InvalidBounds { index: 0, .. }
    ));
    let wrong = QpProblem::new(5, 6);
    assert!(matches!(
        expect_err(b.update(&wrong), name),
        QpError::Dimension(_)
    ));
    let y = Col::full(5, 0.0);
    assert!(matches!(
        expect_err(
            b.warm_start(WarmStart {
                y: Some(y.as_ref()),
                ..WarmStart::default()
            }),
            name
        ),
        QpError::Dimension(DimensionError { ref what, .. }) if what == "y"
    ));
}

#[test]
fn backend_kind_is_configured_by_name() {
    for (text, kind) in [
        ("\"dense\"", QpBackendKind::Dense),
        ("\"clarabel\"", QpBackendKind::Clarabel),
        ("\"osqp\"", QpBackendKind::Osqp),
    ] {
        let parsed: QpBackendKind = serde_json::from_str(text).expect("parses");
        assert_eq!(parsed, kind);
        assert_eq!(serde_json::to_string(&kind).expect("serialises"), text);
        assert_eq!(kind.name().parse::<QpBackendKind>(), Ok(kind));
    }
    assert!(serde_json::from_str::<QpBackendKind>("\"qpoases\"").is_err());
    assert!("Dense".parse::<QpBackendKind>().is_err());
    assert_eq!(QpBackendKind::default(), QpBackendKind::Dense);
}

#[test]
fn factory_makes_available_backends_and_names_the_missing_feature() {
    for kind in QpBackendKind::ALL {
        match make_backend(kind, &QpSettings::default()) {
            Ok(b) => {
                assert!(kind.is_available());
                assert_eq!(b.name(), kind.name());
            }
            Err(e) => {
                assert!(!kind.is_available());
                assert_eq!(kind, QpBackendKind::Osqp);
                assert!(matches!(
                    e,
                    QpError::Unavailable {
                        backend: "osqp",
                        ..
                    }
                ));
                assert!(e.to_string().contains("feature `osqp`"), "{e}");
            }
        }
    }
    let bad = QpSettings {
        eps_abs: -1.0,
        ..QpSettings::default()
    };
    assert!(matches!(
        make_backend(QpBackendKind::Dense, &bad),
        Err(QpError::InvalidSettings(_))
    ));
}

/// A box-only problem through the helper, and a QP with no constraints at all.
#[test]
fn box_helper_and_unconstrained() {
    let p = Mat::from_fn(3, 3, |i, j| if i == j { 2.0 } else { 0.0 });
    let q = Col::from_fn(3, |j| [-4.0, 4.0, 0.5][j]);
    let lo = Col::full(3, -1.0);
    let hi = Col::full(3, 1.0);
    let qp = QpProblem::with_box(p.as_ref(), q.as_ref(), lo.as_ref(), hi.as_ref()).expect("valid");
    for mut b in available() {
        b.setup(&qp).expect("setup");
        let sol = b.solve().expect("solve").clone();
        assert!(sol.status.is_solved());
        let want = [1.0, -1.0, -0.25];
        for (j, w) in want.iter().enumerate() {
            assert!((sol.x[j] - w).abs() < 1e-6, "{}: x = {:?}", b.name(), sol.x);
        }
        // x0 sits on its upper bound: a positive dual.
        assert!(sol.y[0] > 1.0, "{}: y = {:?}", b.name(), sol.y);
    }
    let mut free = QpProblem::new(2, 0);
    free.p[(0, 0)] = 1.0;
    free.p[(1, 1)] = 4.0;
    free.q[0] = 1.0;
    free.q[1] = -8.0;
    for mut b in available() {
        b.setup(&free).expect("setup");
        let sol = b.solve().expect("solve");
        assert!(sol.status.is_solved(), "{}", b.name());
        assert!((sol.x[0] + 1.0).abs() < 1e-6 && (sol.x[1] - 2.0).abs() < 1e-6);
    }
}

/// Unbounded below: a linear objective on a half-line.
#[test]
fn dual_infeasible_is_reported() {
    let mut qp = QpProblem::new(2, 1);
    qp.p[(0, 0)] = 1.0;
    qp.q[1] = -1.0;
    qp.a[(0, 0)] = 1.0;
    qp.a[(0, 1)] = 1.0;
    qp.l[0] = 0.0;
    for mut b in available() {
        b.setup(&qp).expect("setup");
        let status = b.solve().expect("solve").status;
        assert_eq!(status, QpStatus::DualInfeasible, "{}", b.name());
    }
}

/// Boxed backends are usable as the generic parameter of a solver (ADMM's `Q: QpBackend`).
#[test]
fn boxed_backend_is_a_backend() {
    fn solve_generic<Q: QpBackend>(q: &mut Q, qp: &QpProblem) -> QpStatus {
        q.setup(qp).expect("setup");
        q.solve().expect("solve").status
    }
    fn assert_send<T: Send>(_: &T) {}
    let mut b = make_backend(QpBackendKind::Dense, &QpSettings::default()).expect("dense");
    assert_send(&b);
    assert_eq!(solve_generic(&mut b, &zstep_qp(2, 14, 8)), QpStatus::Solved);
}
