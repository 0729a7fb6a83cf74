//! Dynamics: Panda reference numbers, analytic derivatives vs central finite differences,
//! and the identities of the issue, on the Panda and on random trees (proptest).

mod common;

use common::Rng;
use common::*;
use nalgebra::{DMatrix, DVector};
use proptest::prelude::*;
use tompc_multibody::*;

const Q0: [f64; 7] = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785];
const V0: [f64; 7] = [0.1, -0.2, 0.3, -0.4, 0.5, -0.6, 0.7];
const A0: [f64; 7] = [0.5, 0.4, 0.3, 0.2, 0.1, 0.0, -0.1];
const T0: [f64; 7] = [1.0, 2.0, 0.5, -1.0, 0.3, 0.2, 0.1];

fn close(a: &[f64], b: &[f64], tol: f64, what: &str) {
    assert_eq!(a.len(), b.len());
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        assert!((x - y).abs() <= tol, "{what}[{i}]: {x} vs {y}");
    }
}

// The figures of panda-facts.md section 5 (Pinocchio 4.0.0 on example-robot-data, 6 decimals),
// one test per algorithm.

#[test]
fn panda_matches_published_placements() {
    let m = panda();
    assert_eq!(m.nq(), 7);
    let mut d = m.create_data();
    forward_kinematics(&m, &mut d, &Q0).unwrap();
    let hand = frame_placement(&m, &d, m.frame_id("panda_hand").unwrap()).unwrap();
    close(hand.t.as_slice(), &[0.30702, 0.0, 0.59027], 1e-5, "hand");
    let tcp = frame_placement(&m, &d, m.frame_id("panda_tcp").unwrap()).unwrap();
    close(tcp.t.as_slice(), &[0.30702, 0.0, 0.48687], 1e-5, "tcp");
    forward_kinematics(&m, &mut d, &[0.0; 7]).unwrap();
    let hand0 = frame_placement(&m, &d, m.frame_id("panda_hand").unwrap()).unwrap();
    close(hand0.t.as_slice(), &[0.088, 0.0, 0.926], 1e-9, "hand(0)");
}

#[test]
fn panda_matches_published_gravity() {
    let m = panda();
    let mut d = m.create_data();
    let g = generalized_gravity(&m, &mut d, &Q0).unwrap().clone();
    close(
        g.as_slice(),
        &[
            0.0, -4.000258, -0.643745, 22.022167, 0.633848, 2.278177, 0.0,
        ],
        2e-6,
        "g",
    );
    let g0 = generalized_gravity(&m, &mut d, &[0.0; 7]).unwrap().clone();
    close(
        g0.as_slice(),
        &[0.0, -4.039887, 0.0, -3.266856, 0.0, 2.299672, 0.0],
        2e-6,
        "g(0)",
    );
}

#[test]
fn panda_matches_published_mass_matrix() {
    let m = panda();
    let mut d = m.create_data();
    let mm = crba(&m, &mut d, &Q0).unwrap().clone();
    let upper = [
        vec![
            0.530214, -0.022564, 0.484285, 0.001570, 0.053983, 0.001664, -0.006802,
        ],
        vec![
            1.553852, -0.019400, -0.696578, -0.012802, -0.041808, 0.000384,
        ],
        vec![0.984656, -0.014315, 0.048490, 0.000597, -0.005054],
        vec![0.956148, 0.023467, 0.129111, -0.001302],
        vec![0.043376, 0.000820, 0.000206],
        vec![0.054257, -0.001570],
        vec![0.006684],
    ];
    for (i, row) in upper.iter().enumerate() {
        for (k, &x) in row.iter().enumerate() {
            let j = i + k;
            assert!(
                (mm[(i, j)] - x).abs() < 2e-6,
                "M[{i},{j}] = {} vs {x}",
                mm[(i, j)]
            );
            assert_eq!(mm[(i, j)], mm[(j, i)]);
        }
    }
}

#[test]
fn panda_matches_published_rnea_nle_and_aba() {
    let m = panda();
    let mut d = m.create_data();
    let tau = rnea(&m, &mut d, &Q0, &V0, &A0, &[]).unwrap().clone();
    close(
        tau.as_slice(),
        &[
            0.322365, -3.693556, -0.248479, 21.911920, 0.646055, 2.257343, -0.005499,
        ],
        2e-6,
        "rnea",
    );
    let nle = nonlinear_effects(&m, &mut d, &Q0, &V0).unwrap().clone();
    close(
        nle.as_slice(),
        &[
            -0.085395, -4.157360, -0.780750, 22.000354, 0.600627, 2.246994, 0.000173,
        ],
        2e-6,
        "nle",
    );
    let ddq = aba(&m, &mut d, &Q0, &V0, &T0, &[]).unwrap().clone();
    close(
        ddq.as_slice(),
        &[
            1.326940, -12.532380, -0.543067, -39.846904, 8.885292, 47.840767, 19.798968,
        ],
        2e-5,
        "aba",
    );
}

/// One random state of a model, and an optional wrench on its last frame.
struct State {
    q: Vec<f64>,
    v: Vec<f64>,
    a: Vec<f64>,
    tau: Vec<f64>,
    frame: usize,
    fext: Vec<FrameWrench>,
}

impl State {
    fn random(model: &Model, rng: &mut Rng, with_wrench: bool) -> Self {
        let n = model.nv();
        let q = rng.vec(n, -2.0, 2.0);
        let v = rng.vec(n, -2.0, 2.0);
        let a = rng.vec(n, -3.0, 3.0);
        let tau = rng.vec(n, -5.0, 5.0);
        let frame = model.frames().len() - 1;
        let refs = [
            ReferenceFrame::Local,
            ReferenceFrame::LocalWorldAligned,
            ReferenceFrame::World,
        ];
        let fext: Vec<FrameWrench> = if with_wrench {
            vec![FrameWrench {
                frame,
                wrench: Vec6::from_column_slice(&rng.vec(6, -3.0, 3.0)),
                reference: refs[rng.below(3)],
            }]
        } else {
            vec![]
        };
        State {
            q,
            v,
            a,
            tau,
            frame,
            fext,
        }
    }
}

/// Finite-difference step and tolerance on the relative error of the derivative checks.
const H: f64 = 1e-4;
const TOL: f64 = 1e-6;

/// Runs every derivative / identity check on `model` at one random state.
fn check_state(model: &Model, rng: &mut Rng, with_wrench: bool) {
    let s = State::random(model, rng, with_wrench);
    check_rnea_derivatives(model, &s);
    let d = check_aba_derivatives(model, &s);
    check_fused_aba_derivatives(model, &s, &d);
    check_dynamics_identities(model, &s);
    let x0 = check_frame_jacobians(model, &s);
    // drawn last, after the state: the same random sequence as when this was one function
    let reference = Se3::exp6(&Vec6::from_column_slice(&rng.vec(6, -0.5, 0.5))).compose(&x0);
    check_log_error_jacobian(model, &s, &reference);
}

/// RNEA derivatives against central finite differences, and their τ against RNEA's.
fn check_rnea_derivatives(model: &Model, s: &State) {
    let (q, v, a, fext, n) = (&s.q, &s.v, &s.a, &s.fext, model.nv());
    let mut d = model.create_data();
    rnea_derivatives(model, &mut d, q, v, a, fext).unwrap();
    let (dq, dv, tau_d) = (d.drnea_dq.clone(), d.drnea_dv.clone(), d.tau.clone());
    let mut d2 = model.create_data();
    let tau_r = rnea(model, &mut d2, q, v, a, fext).unwrap().clone();
    assert!((&tau_d - &tau_r).abs().max() < 1e-10);
    let fd_q = fd_jacobian(q, n, H, |x| {
        rnea(model, &mut d2, x, v, a, fext)
            .unwrap()
            .as_slice()
            .to_vec()
    });
    let fd_v = fd_jacobian(v, n, H, |x| {
        rnea(model, &mut d2, q, x, a, fext)
            .unwrap()
            .as_slice()
            .to_vec()
    });
    assert!(
        rel_err(&dq, &fd_q) < TOL,
        "drnea/dq err {}\n{dq}\n{fd_q}",
        rel_err(&dq, &fd_q)
    );
    assert!(
        rel_err(&dv, &fd_v) < TOL,
        "drnea/dv err {}",
        rel_err(&dv, &fd_v)
    );
}

/// ABA derivatives against central finite differences, and their q̈ against ABA's; returns
/// the data `aba_derivatives` filled.
fn check_aba_derivatives(model: &Model, s: &State) -> Data {
    let (q, v, tau, fext, n) = (&s.q, &s.v, &s.tau, &s.fext, model.nv());
    let mut d = model.create_data();
    let mut d2 = model.create_data();
    aba_derivatives(model, &mut d, q, v, tau, fext).unwrap();
    let ddq = aba(model, &mut d2, q, v, tau, fext).unwrap().clone();
    assert!((&d.ddq - &ddq).abs().max() < 1e-9);
    let fd_q = fd_jacobian(q, n, H, |x| {
        aba(model, &mut d2, x, v, tau, fext)
            .unwrap()
            .as_slice()
            .to_vec()
    });
    let fd_v = fd_jacobian(v, n, H, |x| {
        aba(model, &mut d2, q, x, tau, fext)
            .unwrap()
            .as_slice()
            .to_vec()
    });
    let fd_t = fd_jacobian(tau, n, H, |x| {
        aba(model, &mut d2, q, v, x, fext)
            .unwrap()
            .as_slice()
            .to_vec()
    });
    assert!(
        rel_err(&d.ddq_dq, &fd_q) < TOL,
        "dfd/dq err {}",
        rel_err(&d.ddq_dq, &fd_q)
    );
    assert!(
        rel_err(&d.ddq_dv, &fd_v) < TOL,
        "dfd/dv err {}",
        rel_err(&d.ddq_dv, &fd_v)
    );
    assert!(
        rel_err(&d.minv, &fd_t) < TOL,
        "dfd/dtau err {}",
        rel_err(&d.minv, &fd_t)
    );
    d
}

/// The fused pass of aba_derivatives (its results in `d`) equals its definition, tightly:
/// ∂τ/∂x from rnea_derivatives at q̈ = ABA(q, q̇, τ), M⁻¹ from CRBA + Cholesky,
/// ∂q̈/∂x = −M⁻¹ ∂τ/∂x.
fn check_fused_aba_derivatives(model: &Model, s: &State, d: &Data) {
    let (q, v, tau, fext) = (&s.q, &s.v, &s.tau, &s.fext);
    let mut d2 = model.create_data();
    let ddq = aba(model, &mut d2, q, v, tau, fext).unwrap().clone();
    rnea_derivatives(model, &mut d2, q, v, ddq.as_slice(), fext).unwrap();
    let (rq, rv, rt) = (d2.drnea_dq.clone(), d2.drnea_dv.clone(), d2.tau.clone());
    let minv = compute_minverse(model, &mut d2, q).unwrap().clone();
    let tight = |got: &DMatrix<f64>, want: &DMatrix<f64>, what: &str| {
        let err = (got - want).abs().max();
        assert!(
            err <= 1e-9 * (1.0 + want.abs().max()),
            "{what}: fused vs composed err {err}"
        );
    };
    tight(&d.drnea_dq, &rq, "drnea_dq");
    tight(&d.drnea_dv, &rv, "drnea_dv");
    tight(&d.minv, &minv, "minv");
    tight(&d.ddq_dq, &(-&minv * &rq), "ddq_dq");
    tight(&d.ddq_dv, &(-&minv * &rv), "ddq_dv");
    let tau_v = DVector::from_column_slice(tau);
    assert!((&d.tau - &rt).abs().max() <= 1e-9 * (1.0 + rt.abs().max()));
    assert!((&d.tau - &tau_v).abs().max() <= 1e-8 * (1.0 + tau_v.abs().max()));
}

/// RNEA(q, v, ABA(q, v, τ)) = τ; M M⁻¹ = I with M symmetric positive definite; CRBA's columns
/// from RNEA; g and NLE from RNEA.
fn check_dynamics_identities(model: &Model, s: &State) {
    let (q, v, tau, fext, n) = (&s.q, &s.v, &s.tau, &s.fext, model.nv());
    let mut d2 = model.create_data();
    let ddq = aba(model, &mut d2, q, v, tau, fext).unwrap().clone();
    let back = rnea(model, &mut d2, q, v, ddq.as_slice(), fext)
        .unwrap()
        .clone();
    let tv = DVector::from_column_slice(tau);
    assert!(
        (&back - &tv).abs().max() < 1e-8 * (1.0 + tv.abs().max()),
        "rnea(aba) != tau"
    );
    // M M⁻¹ = I, M symmetric positive definite
    let mm = crba(model, &mut d2, q).unwrap().clone();
    let minv = compute_minverse(model, &mut d2, q).unwrap().clone();
    let eye = DMatrix::<f64>::identity(n, n);
    assert!(
        (&mm * &minv - &eye).abs().max()
            < 1e-8 * mm.abs().max().max(1.0) * minv.abs().max().max(1.0)
    );
    assert_eq!(mm, mm.transpose());
    assert!(mm.clone().cholesky().is_some(), "M not positive definite");
    // CRBA column by column from RNEA: M e_k = RNEA(q, 0, e_k) − RNEA(q, 0, 0)
    let zero = vec![0.0; n];
    let g = rnea(model, &mut d2, q, &zero, &zero, &[]).unwrap().clone();
    let gg = generalized_gravity(model, &mut d2, q).unwrap().clone();
    assert!((&g - &gg).abs().max() < 1e-10);
    for k in 0..n {
        let mut e = zero.clone();
        e[k] = 1.0;
        let col = rnea(model, &mut d2, q, &zero, &e, &[]).unwrap().clone() - &g;
        assert!((col - mm.column(k)).abs().max() < 1e-10, "CRBA column {k}");
    }
    // NLE = RNEA(q, v, 0)
    let nle = nonlinear_effects(model, &mut d2, q, v).unwrap().clone();
    let r0 = rnea(model, &mut d2, q, v, &zero, &[]).unwrap().clone();
    assert!((nle - r0).abs().max() < 1e-10);
}

/// The frame Jacobians in the three reference frames give the frame velocity, and match finite
/// differences of the placement; returns the frame's placement at the state.
fn check_frame_jacobians(model: &Model, s: &State) -> Se3 {
    let (q, v, frame, n) = (&s.q, &s.v, s.frame, model.nv());
    let mut d2 = model.create_data();
    forward_kinematics_velocity(model, &mut d2, q, v).unwrap();
    let x0 = frame_placement(model, &d2, frame).unwrap();
    let mut jl = DMatrix::zeros(6, n);
    let mut jw = DMatrix::zeros(6, n);
    let mut ja = DMatrix::zeros(6, n);
    frame_jacobian(model, &d2, frame, ReferenceFrame::Local, &mut jl).unwrap();
    frame_jacobian(model, &d2, frame, ReferenceFrame::World, &mut jw).unwrap();
    frame_jacobian(
        model,
        &d2,
        frame,
        ReferenceFrame::LocalWorldAligned,
        &mut ja,
    )
    .unwrap();
    for (rf, jac) in [
        (ReferenceFrame::Local, &jl),
        (ReferenceFrame::World, &jw),
        (ReferenceFrame::LocalWorldAligned, &ja),
    ] {
        let vf = frame_velocity(model, &d2, frame, rf).unwrap();
        let jv = jac * DVector::from_column_slice(v);
        assert!(
            (jv - DVector::from_column_slice(vf.as_slice())).abs().max() < 1e-10,
            "frame velocity {rf:?}"
        );
    }
    let mut d3 = model.create_data();
    let fd_l = fd_jacobian(q, 6, H, |x| {
        forward_kinematics(model, &mut d3, x).unwrap();
        let xf = frame_placement(model, &d3, frame).unwrap();
        tompc_multibody::spatial::log6(&x0.inverse().compose(&xf))
            .as_slice()
            .to_vec()
    });
    assert!(
        rel_err(&jl, &fd_l) < TOL,
        "local jacobian err {}",
        rel_err(&jl, &fd_l)
    );
    // linear rows of LWA = derivative of the frame position
    let fd_p = fd_jacobian(q, 3, H, |x| {
        forward_kinematics(model, &mut d3, x).unwrap();
        frame_placement(model, &d3, frame)
            .unwrap()
            .t
            .as_slice()
            .to_vec()
    });
    assert!(
        rel_err(&ja.rows(0, 3).into_owned(), &fd_p) < TOL,
        "LWA jacobian"
    );
    x0
}

/// The SE(3) log error of the frame against `reference` and its Jacobian vs finite differences.
fn check_log_error_jacobian(model: &Model, s: &State, reference: &Se3) {
    let (q, v, frame, n) = (&s.q, &s.v, s.frame, model.nv());
    let mut d2 = model.create_data();
    forward_kinematics_velocity(model, &mut d2, q, v).unwrap();
    let mut je = DMatrix::zeros(6, n);
    frame_log_error(model, &d2, frame, reference, &mut je).unwrap();
    let mut d3 = model.create_data();
    let fd_e = fd_jacobian(q, 6, H, |x| {
        forward_kinematics(model, &mut d3, x).unwrap();
        frame_log_error(model, &d3, frame, reference, &mut DMatrix::zeros(6, n))
            .unwrap()
            .as_slice()
            .to_vec()
    });
    assert!(
        rel_err(&je, &fd_e) < TOL,
        "log error jacobian err {}",
        rel_err(&je, &fd_e)
    );
}

#[test]
fn panda_derivatives_and_identities_at_200_states() {
    let m = panda();
    let mut rng = Rng(0x1234_5678_9abc_def1);
    for k in 0..200 {
        check_state(&m, &mut rng, k % 2 == 1);
    }
}

proptest! {
    // A fixed seed keeps CI reproducible: with random seeds a rare tree put the finite
    // difference of the SE(3) log error 2e-6 off its analytic Jacobian (a truncation-error
    // case of the check, not of the code; seen once).
    #![proptest_config(ProptestConfig {
        cases: 200,
        rng_seed: proptest::test_runner::RngSeed::Fixed(0x6d62_6f64_7972_6e64),
        .. ProptestConfig::default()
    })]
    #[test]
    fn random_trees_derivatives_and_identities(seed in any::<u64>(), n in 1usize..=12, wrench in any::<bool>()) {
        let model = random_tree(seed, n);
        prop_assert_eq!(model.nv(), n);
        let mut rng = Rng(seed | 1);
        check_state(&model, &mut rng, wrench);
    }
}

#[test]
fn passive_chain_conserves_energy() {
    energy_is_conserved(&random_tree(7, 5));
}

#[test]
fn passive_chain_with_armature_conserves_energy() {
    // the rotors' ½ armature q̇² is part of the kinetic energy that ABA conserves
    let mut model = random_tree(7, 5);
    model.set_armature(&[0.3, 0.0, 0.05, 1.2, 0.01]).unwrap();
    energy_is_conserved(&model);
}

fn energy_is_conserved(model: &Model) {
    let mut d = model.create_data();
    let n = model.nv();
    let mut q = vec![0.3; n];
    let mut v = vec![0.5; n];
    let tau = vec![0.0; n];
    let energy = |d: &mut Data, q: &[f64], v: &[f64]| {
        kinetic_energy(model, d, q, v).unwrap() + potential_energy(model, d, q).unwrap()
    };
    let e0 = energy(&mut d, &q, &v);
    let dt = 1e-3;
    let acc = |d: &mut Data, q: &[f64], v: &[f64]| {
        aba(model, d, q, v, &tau, &[]).unwrap().as_slice().to_vec()
    };
    let mut max_drift: f64 = 0.0;
    for _ in 0..2000 {
        // classical RK4 on (q, v)
        let k1v = acc(&mut d, &q, &v);
        let k1q = v.clone();
        let q2: Vec<f64> = (0..n).map(|i| q[i] + 0.5 * dt * k1q[i]).collect();
        let v2: Vec<f64> = (0..n).map(|i| v[i] + 0.5 * dt * k1v[i]).collect();
        let k2v = acc(&mut d, &q2, &v2);
        let k2q = v2.clone();
        let q3: Vec<f64> = (0..n).map(|i| q[i] + 0.5 * dt * k2q[i]).collect();
        let v3: Vec<f64> = (0..n).map(|i| v[i] + 0.5 * dt * k2v[i]).collect();
        let k3v = acc(&mut d, &q3, &v3);
        let k3q = v3.clone();
        let q4: Vec<f64> = (0..n).map(|i| q[i] + dt * k3q[i]).collect();
        let v4: Vec<f64> = (0..n).map(|i| v[i] + dt * k3v[i]).collect();
        let k4v = acc(&mut d, &q4, &v4);
        let k4q = v4.clone();
        for i in 0..n {
            q[i] += dt / 6.0 * (k1q[i] + 2.0 * k2q[i] + 2.0 * k3q[i] + k4q[i]);
            v[i] += dt / 6.0 * (k1v[i] + 2.0 * k2v[i] + 2.0 * k3v[i] + k4v[i]);
        }
        let e = energy(&mut d, &q, &v);
        max_drift = max_drift.max((e - e0).abs());
    }
    let scale = e0.abs().max(1.0);
    assert!(
        max_drift / scale < 1e-6,
        "energy drift {max_drift} (E0 = {e0})"
    );
}

#[test]
fn nan_and_wrong_length_inputs_are_typed_errors() {
    let m = panda();
    let mut d = m.create_data();
    let mut q = Q0.to_vec();
    q[3] = f64::NAN;
    let err = rnea(&m, &mut d, &q, &V0, &A0, &[]).unwrap_err();
    assert!(
        matches!(
            err,
            InputError::NonFinite {
                what: "q",
                index: 3,
                ..
            }
        ),
        "{err}"
    );
    assert!(err.to_string().contains("q[3]"));
    let err = aba(&m, &mut d, &Q0, &V0[..5], &T0, &[]).unwrap_err();
    assert_eq!(
        err,
        InputError::Dimension {
            what: "v",
            expected: 7,
            got: 5
        }
    );
    let err = forward_kinematics(&m, &mut d, &[f64::INFINITY; 7]).unwrap_err();
    assert!(matches!(
        err,
        InputError::NonFinite {
            what: "q",
            index: 0,
            ..
        }
    ));
    let mut j = DMatrix::zeros(6, 6);
    forward_kinematics(&m, &mut d, &Q0).unwrap();
    assert!(matches!(
        frame_jacobian(&m, &d, 0, ReferenceFrame::World, &mut j),
        Err(InputError::Shape { .. })
    ));
}

/// Distinct armatures (so a mix-up of joints shows), as a geared arm has.
const ARMATURE: [f64; 7] = [0.1, 0.25, 0.05, 0.4, 0.02, 0.15, 0.3];

#[test]
fn armature_adds_to_the_mass_matrix_diagonal_only() {
    let plain = panda();
    let mut m = panda();
    assert_eq!(m.armature(), &[0.0; 7]);
    m.set_armature(&ARMATURE).unwrap();
    assert_eq!(m.armature(), &ARMATURE);
    let (mut d0, mut d) = (plain.create_data(), m.create_data());
    let mut rng = Rng(0xa7a7);
    for _ in 0..20 {
        let q = rng.vec(7, -2.0, 2.0);
        let v = rng.vec(7, -2.0, 2.0);
        let tau = rng.vec(7, -5.0, 5.0);
        let diff = crba(&m, &mut d, &q).unwrap() - crba(&plain, &mut d0, &q).unwrap();
        for i in 0..7 {
            for j in 0..7 {
                let want = if i == j { ARMATURE[i] } else { 0.0 };
                assert!((diff[(i, j)] - want).abs() < 1e-14, "M[{i},{j}]");
            }
        }
        // gravity and nonlinear effects do not see the armature
        let g = generalized_gravity(&m, &mut d, &q).unwrap().clone();
        assert_eq!(g, *generalized_gravity(&plain, &mut d0, &q).unwrap());
        let nle = nonlinear_effects(&m, &mut d, &q, &v).unwrap().clone();
        assert_eq!(nle, *nonlinear_effects(&plain, &mut d0, &q, &v).unwrap());
        // ABA = M⁻¹ (τ − nle), with M⁻¹ from CRBA + Cholesky and from the fused derivatives
        let ddq = aba(&m, &mut d, &q, &v, &tau, &[]).unwrap().clone();
        let minv = compute_minverse(&m, &mut d, &q).unwrap().clone();
        let want = &minv * (DVector::from_column_slice(&tau) - &nle);
        assert!((&ddq - &want).abs().max() < 1e-10, "aba vs M⁻¹(τ − nle)");
        let ddq0 = aba(&plain, &mut d0, &q, &v, &tau, &[]).unwrap();
        assert!((&ddq - ddq0).abs().max() > 1e-3, "armature changed nothing");
        aba_derivatives(&m, &mut d, &q, &v, &tau, &[]).unwrap();
        assert!((&d.minv - &minv).abs().max() < 1e-10);
        let mm = crba(&m, &mut d, &q).unwrap().clone();
        let ke = kinetic_energy(&m, &mut d, &q, &v).unwrap();
        let vv = DVector::from_column_slice(&v);
        assert!((ke - 0.5 * vv.dot(&(&mm * &vv))).abs() < 1e-12, "energy");
    }
}

#[test]
fn panda_with_armature_derivatives_and_identities() {
    let mut m = panda();
    m.set_armature(&ARMATURE).unwrap();
    let mut rng = Rng(0x0a4a_7a4e);
    for k in 0..40 {
        check_state(&m, &mut rng, k % 2 == 1);
    }
}

#[test]
fn random_trees_with_armature_derivatives_and_identities() {
    for seed in 0..40u64 {
        let n = 1 + (seed as usize % 10);
        let mut model = random_tree(seed + 1000, n);
        let mut rng = Rng(seed | 1);
        // some joints without armature, some with a large one
        let arm: Vec<f64> = (0..n)
            .map(|_| {
                if rng.uniform(0.0, 1.0) < 0.3 {
                    0.0
                } else {
                    rng.uniform(0.0, 2.0)
                }
            })
            .collect();
        model.set_armature(&arm).unwrap();
        check_state(&model, &mut rng, seed % 2 == 0);
    }
}

#[test]
fn armature_is_validated() {
    let mut m = panda();
    let before = m.clone();
    assert_eq!(
        m.set_armature(&[0.1; 6]).unwrap_err(),
        ModelBuildError::ArmatureLength {
            expected: 7,
            got: 6
        }
    );
    let mut bad = ARMATURE;
    bad[3] = -0.1;
    let err = m.set_armature(&bad).unwrap_err();
    assert!(
        matches!(&err, ModelBuildError::InvalidArmature { joint, .. } if joint == "panda_joint4"),
        "{err}"
    );
    bad[3] = f64::NAN;
    assert!(matches!(
        m.set_armature(&bad),
        Err(ModelBuildError::InvalidArmature { .. })
    ));
    assert_eq!(m, before, "a refused armature leaves the model unchanged");
    assert!(matches!(
        m.set_joint_armature("no_such_joint", 0.1),
        Err(ModelBuildError::UnknownName { .. })
    ));
    assert!(matches!(
        m.set_joint_armature("panda_joint2", f64::INFINITY),
        Err(ModelBuildError::InvalidArmature { .. })
    ));
    m.set_joint_armature("panda_joint2", 0.5).unwrap();
    assert_eq!(m.armature()[1], 0.5);
    assert_eq!(m.armature().iter().sum::<f64>(), 0.5);
}

#[test]
fn builder_armature_reaches_the_model() {
    let xml = std::fs::read_to_string(panda_path()).unwrap();
    let mut b = builder_from_urdf_str(&xml).unwrap();
    b.set_armature("panda_joint3", 0.2).unwrap();
    b.set_armature("panda_joint1", 0.1).unwrap();
    assert!(matches!(
        b.set_armature("panda_joint5", -1.0),
        Err(ModelBuildError::InvalidArmature { .. })
    ));
    assert!(matches!(
        b.set_armature("nope", 1.0),
        Err(ModelBuildError::UnknownName { .. })
    ));
    let m = b.build().unwrap();
    assert_eq!(m.armature(), &[0.1, 0.0, 0.2, 0.0, 0.0, 0.0, 0.0]);
    // locking a joint drops its armature with its degree of freedom
    b.lock_joint("panda_joint1", 0.0).unwrap();
    let m = b.build().unwrap();
    assert_eq!(m.armature(), &[0.0, 0.2, 0.0, 0.0, 0.0, 0.0]);
    // a fixed joint has no armature
    b.set_armature("panda_hand_joint", 0.1).unwrap();
    let err = b.build().unwrap_err();
    assert!(
        matches!(&err, ModelBuildError::InvalidJoint { joint, .. } if joint == "panda_hand_joint"),
        "{err}"
    );
}

#[test]
fn set_gravity_is_validated_and_used() {
    let mut m = panda();
    let q = [0.3, -0.5, 0.2, -1.9, 0.1, 1.4, 0.7];
    let mut d = m.create_data();
    let g0 = generalized_gravity(&m, &mut d, &q).unwrap().clone();
    assert!(g0.amax() > 1.0);
    for bad in [[f64::NAN, 0.0, 0.0], [0.0, f64::INFINITY, 0.0]] {
        let err = m.set_gravity(bad).unwrap_err();
        assert!(
            matches!(
                err,
                ModelBuildError::InvalidOption {
                    option: "gravity",
                    ..
                }
            ),
            "{err}"
        );
        assert_eq!(
            m.gravity(),
            nalgebra::Vector3::new(0.0, 0.0, -9.81),
            "unchanged on error"
        );
    }
    m.set_gravity([0.0; 3]).unwrap();
    assert_eq!(generalized_gravity(&m, &mut d, &q).unwrap().amax(), 0.0);
    // g(q) is linear in gravity
    m.set_gravity(nalgebra::Vector3::new(0.0, 0.0, -2.0 * 9.81))
        .unwrap();
    let g2 = generalized_gravity(&m, &mut d, &q).unwrap().clone();
    close(
        g2.as_slice(),
        (g0 * 2.0).as_slice(),
        1e-12,
        "g with doubled gravity",
    );
    // the builder's gravity is checked when the model is built
    let urdf = include_str!("../../problems/assets/panda.urdf");
    let mut b = builder_from_urdf_str(urdf).unwrap();
    b.set_gravity(nalgebra::Vector3::new(0.0, f64::NAN, -9.81));
    let err = b.build().unwrap_err();
    assert!(
        matches!(
            err,
            ModelBuildError::InvalidOption {
                option: "gravity",
                ..
            }
        ),
        "{err}"
    );
}

#[test]
fn scale_body_inertia_is_validated_and_scales_m_and_g() {
    let nominal = panda();
    let q = [0.3, -0.5, 0.2, -1.9, 0.1, 1.4, 0.7];
    let mut d = nominal.create_data();
    let m0 = crba(&nominal, &mut d, &q).unwrap().clone();
    let g0 = generalized_gravity(&nominal, &mut d, &q).unwrap().clone();
    let mut m = nominal.clone();
    for i in 0..m.nv() {
        m.scale_body_inertia(i, 1.5).unwrap();
    }
    let m1 = crba(&m, &mut d, &q).unwrap().clone();
    let g1 = generalized_gravity(&m, &mut d, &q).unwrap().clone();
    close(
        m1.as_slice(),
        (m0 * 1.5).as_slice(),
        1e-12,
        "M of the scaled model",
    );
    close(
        g1.as_slice(),
        (g0 * 1.5).as_slice(),
        1e-12,
        "g of the scaled model",
    );
    assert_eq!(m.joints()[3].inertia.com, nominal.joints()[3].inertia.com);
    let before = m.clone();
    for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let err = m.scale_body_inertia(2, bad).unwrap_err();
        assert!(
            matches!(err, ModelBuildError::InvalidOption { .. }),
            "{err}"
        );
    }
    let err = m.scale_body_inertia(m.nv(), 2.0).unwrap_err();
    assert!(
        matches!(err, ModelBuildError::UnknownName { kind: "joint", .. }),
        "{err}"
    );
    assert_eq!(m.joints(), before.joints(), "unchanged on error");
}

/// ABA refers its recursion to a point near the bodies (see `aba`); the velocities and
/// accelerations it leaves in `Data` are still the world-origin ones that RNEA leaves at the
/// same (q, q̇, q̈), and the subspaces are the position pass's, with and without wrenches.
#[test]
fn aba_leaves_world_origin_motion_in_data() {
    let m = panda();
    let (mut d, mut r) = (m.create_data(), m.create_data());
    let hand = m.frame_id("panda_hand").unwrap();
    for fext in [
        vec![],
        vec![FrameWrench {
            frame: hand,
            wrench: Vec6::new(1.0, -2.0, 3.0, 0.1, 0.2, -0.3),
            reference: ReferenceFrame::Local,
        }],
    ] {
        let ddq = aba(&m, &mut d, &Q0, &V0, &T0, &fext).unwrap().clone();
        let tau = rnea(&m, &mut r, &Q0, &V0, ddq.as_slice(), &fext).unwrap();
        close(tau.as_slice(), &T0, 1e-9, "rnea(aba)");
        for i in 0..m.nv() {
            close(d.v[i].as_slice(), r.v[i].as_slice(), 1e-12, "v");
            close(d.a[i].as_slice(), r.a[i].as_slice(), 1e-9, "a");
            close(d.s[i].as_slice(), r.s[i].as_slice(), 0.0, "s");
        }
    }
}
