//! Dynamics: Panda reference numbers, energy conservation, input errors, armature, gravity and
//! inertia scaling. The derivative and identity checks at random states are in
//! `derivatives.rs`.

mod common;

use common::Rng;
use common::*;
use nalgebra::{DMatrix, DVector};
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
            InputError::NonFinite(NonFiniteError {
                what: "q",
                index: 3,
                ..
            })
        ),
        "{err}"
    );
    assert!(err.to_string().contains("q[3]"));
    let err = aba(&m, &mut d, &Q0, &V0[..5], &T0, &[]).unwrap_err();
    assert_eq!(err, InputError::Dimension(DimensionError::new("v", 7, 5)));
    assert_eq!(err.to_string(), "v: expected dimension 7, got 5");
    let err = forward_kinematics(&m, &mut d, &[f64::INFINITY; 7]).unwrap_err();
    assert!(matches!(
        err,
        InputError::NonFinite(NonFiniteError {
            what: "q",
            index: 0,
            ..
        })
    ));
    let mut j = DMatrix::zeros(6, 6);
    forward_kinematics(&m, &mut d, &Q0).unwrap();
    let err = frame_jacobian(&m, &d, 0, ReferenceFrame::World, &mut j).unwrap_err();
    assert!(matches!(err, InputError::Shape { .. }), "{err}");
    assert_eq!(err.to_string(), "jacobian: expected a 6×7 matrix, got 6×6");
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
    let mut rng = Rng::from_state(0xa7a7);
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
fn armature_is_validated() {
    let mut m = panda();
    let before = m.clone();
    assert_eq!(
        m.set_armature(&[0.1; 6]).unwrap_err(),
        ModelBuildError::Dimension(DimensionError::new(
            "armature (one entry per movable joint)",
            7,
            6
        ))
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

/// The result is the refusal of a gravity vector.
fn assert_refused_gravity(result: Result<(), ModelBuildError>) {
    let err = result.unwrap_err();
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
fn set_gravity_is_validated_and_used() {
    let mut m = panda();
    let q = [0.3, -0.5, 0.2, -1.9, 0.1, 1.4, 0.7];
    let mut d = m.create_data();
    let g0 = generalized_gravity(&m, &mut d, &q).unwrap().clone();
    assert!(g0.amax() > 1.0);
    for bad in [[f64::NAN, 0.0, 0.0], [0.0, f64::INFINITY, 0.0]] {
        assert_refused_gravity(m.set_gravity(bad));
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
    assert_refused_gravity(b.build().map(drop));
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
