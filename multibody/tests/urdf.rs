//! URDF reading: supported content, warnings for unsupported content, changes to a loaded
//! model, and the summary. Refused content is in `urdf_errors.rs`.

mod common;
mod urdf_text;

use tompc_multibody::*;
use urdf_text::{joint, link, robot};

#[test]
fn reads_joints_limits_fixed_merge_and_collisions() {
    let xml = robot(&format!(
        r#"<link name="base"/>{}{}<link name="tool"><inertial><mass value="0.5"/>
        <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
        <collision><origin xyz="0 0 0.05"/><geometry><sphere radius="0.03"/></geometry></collision>
        <collision name="box1"><geometry><box size="0.1 0.2 0.3"/></geometry></collision>
        <collision><geometry><cylinder radius="0.02" length="0.1"/></geometry></collision>
        </link>{}{}{}"#,
        link("a"),
        link("b"),
        joint("j1", "revolute", "base", "a"),
        joint("j2", "continuous", "a", "b"),
        joint("tool_joint", "fixed", "b", "tool"),
    ));
    let m = Model::from_urdf_str(&xml).unwrap();
    assert_eq!(m.nq(), 2);
    assert_eq!(
        m.joints()[0].limits,
        JointLimits {
            lower: -1.0,
            upper: 1.0,
            velocity: 2.0,
            effort: 10.0
        }
    );
    assert!(m.joints()[1].continuous && m.joints()[1].limits.upper.is_infinite());
    // tool merged into b: mass 1.5, CoM between
    assert!((m.joints()[1].inertia.mass - 1.5).abs() < 1e-12);
    let tool = m.frame_id("tool").unwrap();
    assert_eq!(m.frames()[tool].parent, Some(1));
    assert!((m.frames()[tool].placement.t.z - 0.2).abs() < 1e-12);
    assert_eq!(m.geometries().len(), 3);
    assert!(m.geometries().iter().all(|g| g.parent == Some(1)));
    assert!(
        matches!(m.geometries()[1].shape, Shape::Box { half_extents } if (half_extents.z - 0.15).abs() < 1e-12)
    );
    assert!(m.warnings().is_empty(), "{:?}", m.warnings());
}

#[test]
fn panda_capsules_are_recognised_and_summary_renders() {
    let m = common::panda();
    let caps = m
        .geometries()
        .iter()
        .filter(|g| matches!(g.shape, Shape::Capsule { .. }))
        .count();
    assert!(caps >= 9, "capsules: {caps}");
    assert!(
        !m.geometries().iter().any(|g| g.name.ends_with(":cap_a")),
        "capsule ends left as spheres"
    );
    let s = m.summary();
    for needle in [
        "panda_joint1",
        "panda_joint7",
        "panda_hand",
        "capsule:link1",
        "warnings:",
        "87.0000",
    ] {
        assert!(s.contains(needle), "summary lacks {needle}:\n{s}");
    }
    assert!(
        (m.total_mass() - 16.822).abs() < 0.001,
        "mass {}",
        m.total_mass()
    );
}

#[test]
fn unsupported_content_is_reported() {
    let xml = robot(&format!(
        r#"<link name="base"/>{}{}<joint name="m" type="revolute"><parent link="a"/><child link="b"/>
        <axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/><mimic joint="j1" multiplier="2"/></joint>"#,
        r#"<link name="a"><inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
        <collision><geometry><mesh filename="package://x/a.stl"/></geometry></collision></link>"#,
        link("b") + &joint("j1", "revolute", "base", "a"),
    ));
    let m = Model::from_urdf_str(&xml).unwrap();
    assert_eq!(m.warnings().len(), 2, "{:?}", m.warnings());
    assert!(m.warnings().iter().any(|w| matches!(w,
        ModelWarning::MeshSkipped { link, filename, .. } if link == "a" && filename == "package://x/a.stl")));
    assert!(m.warnings().iter().any(|w| matches!(w,
        ModelWarning::Mimic { joint, mimicked, multiplier: Some(k), .. } if joint == "m" && mimicked == "j1" && *k == 2.0)));
    // the Display reads as the plain strings did, and names the element
    let text: Vec<String> = m.warnings().iter().map(|w| w.to_string()).collect();
    assert!(text
        .iter()
        .any(|w| w.contains("mesh") && w.contains("'a'") && w.contains("skipped")));
    assert!(text
        .iter()
        .any(|w| w.contains("mimics 'j1'") && w.contains("'m'")));
    let mut elements: Vec<&str> = m.warnings().iter().map(|w| w.element()).collect();
    elements.sort();
    assert_eq!(elements, ["a", "m"]);
    assert!(m.summary().contains("mesh"));
    for kind in ["floating", "planar"] {
        let xml = robot(&format!(
            "<link name=\"base\"/>{}{}",
            link("a"),
            joint("free", kind, "base", "a")
        ));
        let err = Model::from_urdf_str(&xml).unwrap_err();
        assert_eq!(
            err,
            ModelBuildError::UnsupportedJoint {
                joint: "free".into(),
                kind: kind.into()
            }
        );
    }
}

#[test]
fn frames_can_be_added_to_a_loaded_model() {
    let mut m = common::panda();
    let hand = m.frame_id("panda_hand").unwrap();
    let tip = m
        .add_frame(
            "contact",
            hand,
            Se3::from_xyz_rpy([0.0, 0.0, 0.1034], [0.0; 3]),
        )
        .unwrap();
    assert!(matches!(
        m.add_frame("contact", hand, Se3::identity()),
        Err(ModelBuildError::DuplicateName { .. })
    ));
    let mut d = m.create_data();
    forward_kinematics(&m, &mut d, &[0.1, -0.5, 0.2, -2.0, 0.3, 1.5, 0.7]).unwrap();
    let a = frame_placement(&m, &d, tip).unwrap();
    let b = frame_placement(&m, &d, m.frame_id("panda_tcp").unwrap()).unwrap();
    assert!((a.t - b.t).norm() < 1e-12 && (a.r - b.r).norm() < 1e-12);
}

#[test]
fn builder_locks_joints() {
    let xml = robot(&format!(
        "<link name=\"base\"/>{}{}{}{}",
        link("a"),
        link("b"),
        joint("j1", "revolute", "base", "a"),
        joint("j2", "prismatic", "a", "b")
    ));
    let mut b = builder_from_urdf_str(&xml).unwrap();
    b.lock_joint("j2", 0.3).unwrap();
    let m = b.build().unwrap();
    assert_eq!(m.nq(), 1);
    let fb = m.frame_id("b").unwrap();
    assert!((m.frames()[fb].placement.t.y - 0.3).abs() < 1e-12);
    assert!(matches!(
        b.lock_joint("nope", 0.0),
        Err(ModelBuildError::UnknownName { .. })
    ));
}

#[test]
fn panda_summary_names_every_arm_joint() {
    let summary = common::panda().summary();
    for j in 1..=7 {
        let name = format!("panda_joint{j}");
        assert!(summary.contains(&name), "{name} missing from:\n{summary}");
    }
}

/// The joint tree stops indenting at a fixed depth (and prints the depth instead), so a long
/// chain's summary grows linearly: about 300 bytes per link here (a joint line and two frame
/// lines), where indenting all 20 000 levels made ~20 kB per link.
#[test]
fn long_chain_summary_is_linear() {
    let n = 20_000;
    let mut b = ModelBuilder::new("chain");
    b.add_link("l0", Inertia::zero());
    let body = Inertia::new(
        1.0,
        nalgebra::Vector3::new(0.0, 0.0, 0.05),
        nalgebra::Matrix3::identity() * 0.01,
    );
    for i in 1..=n {
        b.add_link(&format!("l{i}"), body);
        b.add_joint(
            &format!("j{i}"),
            JointSpecKind::Revolute,
            &format!("l{}", i - 1),
            &format!("l{i}"),
            Se3::from_xyz_rpy([0.0, 0.0, 0.1], [0.0; 3]),
            nalgebra::Vector3::z(),
        );
    }
    let m = b.build().unwrap();
    let s = m.summary();
    assert!(
        s.len() < 400 * n,
        "{} bytes for {n} links ({} per link)",
        s.len(),
        s.len() / n
    );
    let last = s
        .lines()
        .find(|l| l.contains(&format!("[{}] j{n} ", n - 1)))
        .unwrap();
    assert!(last.contains(&format!("(depth {n})")), "{last}");
    assert!(last.len() < 250, "{last}");
}
