//! Inertia-check levels (strict / warn / regularise), massless moving subtrees (they load;
//! RNEA, CRBA, kinematics work; ABA and M⁻¹ refuse with a typed error), typed warnings and the
//! link-frame lookup.

mod common;

use common::Rng;
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};
use tompc_multibody::*;

/// A three-link arm; `middle` is the inertia of its second link.
fn arm(middle: Inertia, check: InertiaCheck) -> Result<Model, ModelBuildError> {
    let body = Inertia::new(1.0, Vector3::new(0.0, 0.0, 0.2), Matrix3::identity() * 0.02);
    let mut b = ModelBuilder::new("arm");
    b.add_link("base", Inertia::zero())
        .add_link("l1", body)
        .add_link("l2", middle)
        .add_link("l3", body);
    let up = Se3::from_translation(Vector3::new(0.0, 0.0, 0.4));
    b.add_joint(
        "j1",
        JointSpecKind::Revolute,
        "base",
        "l1",
        up,
        Vector3::z(),
    )
    .add_joint("j2", JointSpecKind::Revolute, "l1", "l2", up, Vector3::y())
    .add_joint("j3", JointSpecKind::Revolute, "l2", "l3", up, Vector3::x());
    b.set_inertia_check(check);
    b.build()
}

/// Principal moments 0.01, 0.01, 0.05: 0.01 + 0.01 < 0.05.
fn triangle_violating() -> Inertia {
    Inertia::new(
        1.0,
        Vector3::zeros(),
        Matrix3::from_diagonal(&Vector3::new(0.01, 0.01, 0.05)),
    )
}

#[test]
fn strict_refuses_inconsistent_inertias() {
    let err = arm(triangle_violating(), InertiaCheck::Strict).unwrap_err();
    assert!(
        matches!(&err, ModelBuildError::InvalidInertia { link, reason } if link == "l2" && reason.contains("triangle")),
        "{err}"
    );
    let not_pd = Inertia::new(
        1.0,
        Vector3::zeros(),
        Matrix3::from_diagonal(&Vector3::new(0.02, 0.02, -0.001)),
    );
    let err = arm(not_pd, InertiaCheck::Strict).unwrap_err();
    assert!(
        matches!(&err, ModelBuildError::InvalidInertia { reason, .. } if reason.contains("positive definite")),
        "{err}"
    );
    // a consistent one loads without a warning
    let ok = Inertia::new(1.0, Vector3::zeros(), Matrix3::identity() * 0.01);
    assert!(arm(ok, InertiaCheck::Strict).unwrap().warnings().is_empty());
}

#[test]
fn warn_is_the_default_and_keeps_the_inertia() {
    let bad = triangle_violating();
    let m = arm(bad, InertiaCheck::default()).unwrap();
    assert_eq!(InertiaCheck::default(), InertiaCheck::Warn);
    assert_eq!(m.warnings().len(), 1, "{:?}", m.warnings());
    let w = &m.warnings()[0];
    assert!(
        matches!(w, ModelWarning::InconsistentInertia { link, reason } if link == "l2" && reason.contains("triangle")),
        "{w}"
    );
    assert_eq!(w.element(), "l2");
    assert!(w.to_string().contains("link 'l2'"), "{w}");
    assert!(m.summary().contains("link 'l2'"));
    // the inertia is used as given: M matches the strict model of the same numbers + ε → 0
    assert_eq!(m.joints()[1].inertia, bad);
    let mut d = m.create_data();
    let q = [0.3, -0.7, 1.1];
    let mm = crba(&m, &mut d, &q).unwrap().clone();
    let ddq = aba(&m, &mut d, &q, &[0.1, 0.2, 0.3], &[1.0, -2.0, 0.5], &[])
        .unwrap()
        .clone();
    let nle = nonlinear_effects(&m, &mut d, &q, &[0.1, 0.2, 0.3]).unwrap();
    let res = &mm * &ddq + nle - DVector::from_column_slice(&[1.0, -2.0, 0.5]);
    assert!(res.abs().max() < 1e-12);
    // URDF: the same triangle-violating link loads by default, with the warning
    let urdf = r#"<robot name="r"><link name="base"/>
      <link name="a"><inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.05"/></inertial></link>
      <joint name="j" type="revolute"><parent link="base"/><child link="a"/><axis xyz="0 0 1"/>
        <limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>"#;
    let m = Model::from_urdf_str(urdf).unwrap();
    assert!(
        matches!(m.warnings(), [ModelWarning::InconsistentInertia { link, .. }] if link == "a")
    );
    assert!(matches!(
        Model::from_urdf_str_with_check(urdf, InertiaCheck::Strict),
        Err(ModelBuildError::InvalidInertia { .. })
    ));
}

#[test]
fn regularise_adds_epsilon_identity() {
    let bad = triangle_violating();
    // 0.01 + 0.01 + 2ε ≥ 0.05 + ε needs ε ≥ 0.03
    let m = arm(bad, InertiaCheck::Regularise { epsilon: 0.04 }).unwrap();
    assert!(
        matches!(m.warnings(), [ModelWarning::RegularisedInertia { link, epsilon, .. }] if link == "l2" && *epsilon == 0.04),
        "{:?}",
        m.warnings()
    );
    let want = bad.inertia + Matrix3::identity() * 0.04;
    assert!((m.joints()[1].inertia.inertia - want).abs().max() < 1e-15);
    assert_eq!(m.joints()[1].inertia.mass, 1.0);
    // consistent links are untouched
    assert_eq!(m.joints()[0].inertia.inertia, Matrix3::identity() * 0.02);
    // too small an ε is an error that says so
    let err = arm(bad, InertiaCheck::Regularise { epsilon: 0.01 }).unwrap_err();
    assert!(
        matches!(&err, ModelBuildError::InvalidInertia { link, reason } if link == "l2" && reason.contains("larger epsilon")),
        "{err}"
    );
    for epsilon in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        assert!(
            matches!(
                arm(bad, InertiaCheck::Regularise { epsilon }),
                Err(ModelBuildError::InvalidOption { .. })
            ),
            "epsilon {epsilon}"
        );
    }
}

/// A chain with a massless two-finger gripper: joints f1, f2 move links without mass.
fn gripper(check: InertiaCheck) -> Result<ModelBuilder, ModelBuildError> {
    let xml = std::fs::read_to_string(common::panda_path()).unwrap();
    let mut b = builder_from_urdf_str(&xml)?;
    for f in ["finger_a", "finger_b"] {
        b.add_link(f, Inertia::zero());
    }
    let at = Se3::from_translation(Vector3::new(0.0, 0.0, 0.06));
    b.add_joint(
        "f1",
        JointSpecKind::Prismatic,
        "panda_hand",
        "finger_a",
        at,
        Vector3::y(),
    );
    b.add_joint(
        "f2",
        JointSpecKind::Revolute,
        "panda_hand",
        "finger_b",
        at,
        -Vector3::x(),
    );
    b.set_inertia_check(check);
    Ok(b)
}

#[test]
fn massless_subtrees_load_and_aba_refuses() {
    assert_eq!(
        gripper(InertiaCheck::Strict).unwrap().build().unwrap_err(),
        ModelBuildError::MasslessSubtree { joint: "f1".into() }
    );
    let m = gripper(InertiaCheck::Warn).unwrap().build().unwrap();
    assert_eq!(m.nv(), 9);
    let massless: Vec<&str> = m
        .warnings()
        .iter()
        .filter(|w| matches!(w, ModelWarning::MasslessSubtree { .. }))
        .map(|w| w.element())
        .collect();
    assert_eq!(massless, ["f1", "f2"]);
    // the arm alone, for reference: the fingers do not change its dynamics
    let panda = common::panda();
    let (mut d, mut dp) = (m.create_data(), panda.create_data());
    let mut rng = Rng::from_state(99);
    for _ in 0..10 {
        let q = rng.vec(9, -1.5, 1.5);
        let v = rng.vec(9, -1.0, 1.0);
        let a = rng.vec(9, -2.0, 2.0);
        let tau = rng.vec(9, -3.0, 3.0);
        let tq = rnea(&m, &mut d, &q, &v, &a, &[]).unwrap().clone();
        let tp = rnea(&panda, &mut dp, &q[..7], &v[..7], &a[..7], &[]).unwrap();
        assert!((tq.rows(0, 7) - tp).abs().max() < 1e-12);
        assert_eq!(
            (tq[7], tq[8]),
            (0.0, 0.0),
            "massless fingers need no torque"
        );
        let mm = crba(&m, &mut d, &q).unwrap().clone();
        let mp = crba(&panda, &mut dp, &q[..7]).unwrap();
        assert!((mm.view((0, 0), (7, 7)) - mp).abs().max() < 1e-12);
        assert!(mm.rows(7, 2).iter().all(|&x| x == 0.0));
        rnea_derivatives(&m, &mut d, &q, &v, &a, &[]).unwrap();
        assert!(d.drnea_dq.iter().all(|x| x.is_finite()));
        let hand = m.link_frame_id("finger_a").unwrap();
        let mut jac = DMatrix::zeros(6, 9);
        compute_frame_jacobian(&m, &mut d, &q, hand, ReferenceFrame::World, &mut jac).unwrap();
        assert!(jac.iter().all(|x| x.is_finite()));
        assert!(jac[(1, 7)].abs() > 0.0, "the finger moves its frame");
        // ABA, M⁻¹ and the ABA derivatives: typed errors naming a finger joint, never NaN
        for err in [
            aba(&m, &mut d, &q, &v, &tau, &[]).unwrap_err(),
            compute_minverse(&m, &mut d, &q).unwrap_err(),
            aba_derivatives(&m, &mut d, &q, &v, &tau, &[]).unwrap_err(),
        ] {
            assert!(
                matches!(&err, InputError::NotPositiveDefinite { joint, pivot }
                    if (joint == "f1" && *pivot == 7) || (joint == "f2" && *pivot == 8)),
                "{err}"
            );
        }
    }
}

#[test]
fn armature_makes_a_massless_subtree_invertible() {
    let mut b = gripper(InertiaCheck::Strict).unwrap();
    b.set_armature("f1", 0.01).unwrap();
    b.set_armature("f2", 0.02).unwrap();
    let m = b.build().unwrap();
    assert!(m.warnings().is_empty(), "{:?}", m.warnings());
    let mut d = m.create_data();
    let mut rng = Rng::from_state(7);
    for _ in 0..10 {
        let q = rng.vec(9, -1.5, 1.5);
        let v = rng.vec(9, -1.0, 1.0);
        let tau = rng.vec(9, -3.0, 3.0);
        let ddq = aba(&m, &mut d, &q, &v, &tau, &[]).unwrap().clone();
        let minv = compute_minverse(&m, &mut d, &q).unwrap().clone();
        let nle = nonlinear_effects(&m, &mut d, &q, &v).unwrap().clone();
        let want = &minv * (DVector::from_column_slice(&tau) - nle);
        assert!((&ddq - &want).abs().max() < 1e-9);
        // a finger with only its rotor: q̈ = τ / armature
        assert!((ddq[7] - tau[7] / 0.01).abs() < 1e-9);
        assert!((ddq[8] - tau[8] / 0.02).abs() < 1e-9);
    }
}

#[test]
fn link_and_joint_lookups() {
    // a joint and a link of the same name: frame_id finds the joint's frame, link_frame_id
    // the link's
    let mut b = ModelBuilder::new("same");
    b.add_link("base", Inertia::zero()).add_link(
        "wrist",
        Inertia::new(1.0, Vector3::zeros(), Matrix3::identity() * 0.01),
    );
    b.add_link("tool", Inertia::zero());
    b.add_joint(
        "wrist",
        JointSpecKind::Revolute,
        "base",
        "wrist",
        Se3::identity(),
        Vector3::z(),
    );
    let off = Se3::from_translation(Vector3::new(0.1, 0.0, 0.0));
    b.add_joint(
        "tool_joint",
        JointSpecKind::Fixed,
        "wrist",
        "tool",
        off,
        Vector3::z(),
    );
    let m = b.build().unwrap();
    let j = m.frame_id("wrist").unwrap();
    let l = m.link_frame_id("wrist").unwrap();
    assert_ne!(j, l);
    assert_eq!(m.frames()[j].kind, FrameKind::Joint);
    assert_eq!(m.frames()[l].kind, FrameKind::Link);
    assert_eq!(m.joint_id("wrist"), Some(0));
    assert_eq!(
        m.joint_id("tool_joint"),
        None,
        "fixed joints are not joints of the model"
    );
    assert_eq!(m.link_frame_id("tool_joint"), None);
    let t = m.link_frame_id("tool").unwrap();
    assert_eq!(m.frames()[t].placement, off);
}
