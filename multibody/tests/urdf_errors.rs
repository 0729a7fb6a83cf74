//! URDF content that is refused: typed errors naming the offending link, joint or line
//! (malformed text, broken graphs, bad inertias, limits, numbers, magnitudes, origins and axes).

mod urdf_text;

use tompc_multibody::*;
use urdf_text::{joint, link, robot};

#[test]
fn malformed_xml_is_an_error() {
    let err = Model::from_urdf_str("<robot name='x'><link name='a'>").unwrap_err();
    assert!(matches!(err, ModelBuildError::Xml { .. }), "{err}");
    let err = Model::from_urdf_file("/nonexistent/robot.urdf").unwrap_err();
    assert!(matches!(err, ModelBuildError::Io { .. }));
}

#[test]
fn missing_parent_link_names_the_joint() {
    let xml = robot(&format!(
        "<link name=\"base\"/>{}{}",
        link("a"),
        joint("j1", "revolute", "nowhere", "a")
    ));
    let err = Model::from_urdf_str(&xml).unwrap_err();
    assert_eq!(
        err,
        ModelBuildError::MissingLink {
            joint: "j1".into(),
            link: "nowhere".into(),
            role: "parent"
        }
    );
    assert!(err.to_string().contains("j1") && err.to_string().contains("nowhere"));
}

#[test]
fn cycles_are_errors() {
    // base is the root; b and c form a loop detached from it
    let xml = robot(&format!(
        "<link name=\"base\"/>{}{}{}{}{}",
        link("a"),
        link("b"),
        joint("j1", "revolute", "base", "a"),
        joint("j2", "revolute", "b", "c_"),
        joint("j3", "revolute", "c_", "b"),
    ))
    .replace("</robot>", &format!("{}</robot>", link("c_")));
    let err = Model::from_urdf_str(&xml).unwrap_err();
    assert!(
        matches!(&err, ModelBuildError::Cycle { link } if link == "b" || link == "c_"),
        "{err}"
    );
    // a link with two parents
    let xml = robot(&format!(
        "<link name=\"base\"/>{}{}{}{}",
        link("a"),
        joint("j1", "revolute", "base", "a"),
        joint("j2", "revolute", "base", "a"),
        ""
    ));
    let err = Model::from_urdf_str(&xml).unwrap_err();
    assert!(
        matches!(&err, ModelBuildError::MultipleParents { link, .. } if link == "a"),
        "{err}"
    );
}

#[test]
fn bad_inertias_name_the_link_or_joint() {
    let strict = InertiaCheck::Strict;
    let bad = r#"<link name="a"><inertial><mass value="1"/><inertia ixx="-0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>"#;
    let xml = robot(&format!(
        "<link name=\"base\"/>{bad}{}",
        joint("j1", "revolute", "base", "a")
    ));
    let err = Model::from_urdf_str_with_check(&xml, strict).unwrap_err();
    assert!(
        matches!(&err, ModelBuildError::InvalidInertia { link, .. } if link == "a"),
        "{err}"
    );
    let tri = r#"<link name="a"><inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.05"/></inertial></link>"#;
    let xml = robot(&format!(
        "<link name=\"base\"/>{tri}{}",
        joint("j1", "revolute", "base", "a")
    ));
    assert!(matches!(
        Model::from_urdf_str_with_check(&xml, strict).unwrap_err(),
        ModelBuildError::InvalidInertia { .. }
    ));
    let neg = r#"<link name="a"><inertial><mass value="-1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>"#;
    let xml = robot(&format!(
        "<link name=\"base\"/>{neg}{}",
        joint("j1", "revolute", "base", "a")
    ));
    assert!(matches!(
        Model::from_urdf_str(&xml).unwrap_err(),
        ModelBuildError::InvalidInertia { .. }
    ));
    // zero inertia on the only moving body: singular mass matrix
    let xml = robot(&format!(
        "<link name=\"base\"/><link name=\"a\"/>{}",
        joint("j1", "revolute", "base", "a")
    ));
    let err = Model::from_urdf_str_with_check(&xml, strict).unwrap_err();
    assert_eq!(err, ModelBuildError::MasslessSubtree { joint: "j1".into() });
    // a negative mass is an error at every level
    for check in [
        InertiaCheck::Warn,
        InertiaCheck::Regularise { epsilon: 1e-3 },
    ] {
        let xml = robot(&format!(
            "<link name=\"base\"/>{neg}{}",
            joint("j1", "revolute", "base", "a")
        ));
        assert!(matches!(
            Model::from_urdf_str_with_check(&xml, check).unwrap_err(),
            ModelBuildError::InvalidInertia { link, .. } if link == "a"
        ));
    }
}

/// Limits the file states are kept or refused, never silently turned into "unlimited": NaN or
/// crossed position limits and negative speeds or efforts are typed errors naming the joint;
/// 0 (the value of a missing attribute) is unlimited with a warning.
#[test]
fn bad_joint_limits_are_errors_naming_the_joint() {
    let with_limit = |limit: &str| {
        robot(&format!(
            r#"<link name="base"/>{}<joint name="j" type="revolute"><parent link="base"/>
            <child link="a"/><axis xyz="0 1 0"/>{limit}</joint>"#,
            link("a")
        ))
    };
    for limit in [
        r#"<limit lower="nan" upper="1" effort="10" velocity="2"/>"#,
        r#"<limit lower="1" upper="-1" effort="10" velocity="2"/>"#,
        r#"<limit lower="-1" upper="1" effort="10" velocity="-1"/>"#,
        r#"<limit lower="-1" upper="1" effort="-5" velocity="2"/>"#,
    ] {
        let err = Model::from_urdf_str(&with_limit(limit)).unwrap_err();
        assert!(
            matches!(&err, ModelBuildError::InvalidJoint { joint, .. } if joint == "j"),
            "{limit}: {err:?}"
        );
    }
    let m = Model::from_urdf_str(&with_limit(
        r#"<limit lower="-1" upper="1" effort="0" velocity="2"/>"#,
    ))
    .unwrap();
    assert_eq!(m.effort_limits(), vec![f64::INFINITY]);
    assert!(
        m.warnings().iter().any(|w| *w
            == ModelWarning::NoLimit {
                joint: "j".into(),
                what: "effort"
            }
            && w.to_string().contains("no effort limit")),
        "{:?}",
        m.warnings()
    );
}

/// The XML parser names no position for broken nesting; the error says where.
#[test]
fn broken_nesting_is_located() {
    let xml = "<?xml version=\"1.0\"?>\n<robot name=\"t\">\n<link name=\"a\">\n<!-- a <note> -->\n<visual>\n</link>\n</robot>\n";
    let err = Model::from_urdf_str(xml).unwrap_err().to_string();
    assert!(
        err.contains("line 6") && err.contains("`<visual>` opened at line 5"),
        "{err}"
    );
    let err = Model::from_urdf_str("<robot name='x'><link name='a'>")
        .unwrap_err()
        .to_string();
    assert!(err.contains("never closed"), "{err}");
    // attribute values with '>' and self-closing tags do not confuse it
    let ok = robot(&format!(
        r#"<link name="base"/><!-- <joint> -->{}<joint name="j&gt;" type="revolute"><parent link="base"/><child link="a"/><axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>"#,
        link("a")
    ));
    assert!(Model::from_urdf_str(&ok).is_ok());
}

/// urdf-rs says "invalid float literal" or "Wrong vector element count" without a position; the
/// error adds the line, the link or joint, the element and the attribute.
#[test]
fn bad_numbers_are_located() {
    let located = |xml: &str, needles: &[&str]| {
        let err = Model::from_urdf_str(xml).unwrap_err();
        assert!(matches!(err, ModelBuildError::Xml { .. }), "{err:?}");
        let text = err.to_string();
        for needle in needles {
            assert!(text.contains(needle), "{needle:?} missing from: {text}");
        }
    };
    let lines =
        |body: &str| format!("<?xml version=\"1.0\"?>\n<robot name=\"t\">\n{body}\n</robot>\n");
    let arm = |mass: &str, origin: &str, limit: &str| {
        lines(&format!(
            "<link name=\"base\"/>\n<link name=\"arm\">\n  <inertial>\n    <mass value=\"{mass}\"/>\n    \
             <inertia ixx=\"0.01\" ixy=\"0\" ixz=\"0\" iyy=\"0.01\" iyz=\"0\" izz=\"0.01\"/>\n  </inertial>\n</link>\n\
             <joint name=\"j1\" type=\"revolute\">\n  <parent link=\"base\"/>\n  <child link=\"arm\"/>\n  \
             <origin xyz=\"{origin}\"/>\n  <limit\n    lower=\"{limit}\" upper=\"1\" effort=\"1\" velocity=\"1\"/>\n</joint>"
        ))
    };
    assert!(Model::from_urdf_str(&arm("1", "0 0 0.1", "-1")).is_ok());
    located(
        &arm("1.0kg", "0 0 0.1", "-1"),
        &[
            "line 6:",
            "link 'arm'",
            "<mass value=\"1.0kg\">",
            "`1.0kg` is not a number",
        ],
    );
    // the attribute's own line, not the line where its tag starts
    located(
        &arm("1", "0 0 0.1", "abc"),
        &[
            "line 15:",
            "joint 'j1'",
            "<limit lower=\"abc\">",
            "`abc` is not a number",
        ],
    );
    located(
        &arm("1", "0 0.1", "-1"),
        &[
            "line 13:",
            "joint 'j1'",
            "<origin xyz=\"0 0.1\">",
            "3 numbers expected, found 2",
        ],
    );
    located(
        &arm("1", "0 x 0.1", "-1"),
        &[
            "line 13:",
            "<origin xyz=\"0 x 0.1\">",
            "`x` is not a number",
        ],
    );
    // elements urdf-rs does not read are not blamed; comments and self-closing links are skipped
    let xml = arm("?", "0 0 0.1", "-1").replace(
        "<link name=\"base\"/>",
        "<gazebo><origin xyz=\"not read\"/></gazebo><!-- <mass value=\"x\"/> -->\n<link name=\"base\"/>",
    );
    located(&xml, &["line 7:", "link 'arm'", "<mass value=\"?\">"]);
    // a geometry inside a link's visual material keeps the link as the place
    let xml = lines(
        "<link name=\"base\">\n<visual><geometry><box size=\"1 1\"/></geometry>\n\
         <material name=\"red\"><color rgba=\"1 0 0 1\"/></material></visual>\n\
         <collision><geometry><sphere radius=\"0,1\"/></geometry></collision></link>",
    );
    located(&xml, &["line 4:", "<box size=\"1 1\">", "link 'base'"]);
}

fn heavy(mass: &str, com: &str, ixx: &str) -> String {
    robot(&format!(
        r#"<link name="base"/><link name="a"><inertial><origin xyz="{com}"/><mass value="{mass}"/>
        <inertia ixx="{ixx}" ixy="0" ixz="0" iyy="{ixx}" iyz="0" izz="{ixx}"/></inertial></link>{}"#,
        joint("j1", "revolute", "base", "a")
    ))
}

/// Magnitudes no robot has (a typo, a unit mistake) are refused with the bound, not turned into
/// overflow by the dynamics.
#[test]
fn implausible_magnitudes_are_errors() {
    let refused = |xml: &str, needles: &[&str]| {
        let err = Model::from_urdf_str(xml).unwrap_err();
        assert!(
            matches!(&err, ModelBuildError::InvalidInertia { link, .. } if link == "a"),
            "{err:?}"
        );
        for needle in needles {
            assert!(
                err.to_string().contains(needle),
                "{needle:?} missing from: {err}"
            );
        }
    };
    assert!(Model::from_urdf_str(&heavy("1000", "0 0 0.1", "100")).is_ok());
    refused(
        &heavy("1e308", "0 0 0.1", "0.01"),
        &["mass 1e308 kg", "bound of 1e6 kg"],
    );
    refused(
        &heavy("1", "0 0 0.1", "1e9"),
        &["1e9 kg m²", "bound of 1e6 kg m²"],
    );
    refused(
        &heavy("1", "2000 0 0", "0.01"),
        &["centre of mass (2000, 0, 0) is farther than 1000 m"],
    );
    // the bounds themselves are accepted, just above them is not
    let link = |mass: f64, com: f64, rot: f64| {
        let mut b = ModelBuilder::new("bounds");
        b.add_link("base", Inertia::zero());
        b.add_link(
            "a",
            Inertia::new(
                mass,
                nalgebra::Vector3::new(com, 0.0, 0.0),
                nalgebra::Matrix3::identity() * rot,
            ),
        );
        b.add_joint(
            "j1",
            JointSpecKind::Revolute,
            "base",
            "a",
            Se3::identity(),
            nalgebra::Vector3::z(),
        );
        b.build()
    };
    assert!(link(MAX_LINK_MASS, MAX_OFFSET, MAX_LINK_INERTIA).is_ok());
    for (m, c, r) in [
        (MAX_LINK_MASS * 1.01, 0.0, 1.0),
        (1.0, MAX_OFFSET * 1.01, 1.0),
        (1.0, 0.0, MAX_LINK_INERTIA * 1.01),
    ] {
        assert!(
            matches!(link(m, c, r), Err(ModelBuildError::InvalidInertia { .. })),
            "{m} {c} {r}"
        );
    }
}

/// Joint origins far away, non-finite or zero axes and non-finite lock values are errors
/// naming the joint.
#[test]
fn joint_origins_and_axes_are_checked() {
    let refused = |xml: &str, needle: &str| {
        let err = Model::from_urdf_str(xml).unwrap_err();
        assert!(
            matches!(&err, ModelBuildError::InvalidJoint { joint, .. } if joint == "j1"),
            "{err:?}"
        );
        assert!(
            err.to_string().contains(needle),
            "{needle:?} missing from: {err}"
        );
    };
    let with = |origin: &str, axis: &str| {
        robot(&format!(
            "<link name=\"base\"/>{}{}",
            link("a"),
            joint("j1", "revolute", "base", "a")
        ))
        .replace("xyz=\"0 0 0.2\"", &format!("xyz=\"{origin}\""))
        .replace("xyz=\"0 1 0\"", &format!("xyz=\"{axis}\""))
    };
    assert!(Model::from_urdf_str(&with("0 0 999", "0 1 0")).is_ok());
    refused(
        &with("0 0 5000", "0 1 0"),
        "origin offset (0, 0, 5000) is farther than 1000 m (MAX_OFFSET) from the parent link frame",
    );
    refused(
        &with("0 0 1e300", "0 1 0"),
        "(0, 0, 1e300) is farther than 1000 m",
    );
    refused(&with("0 0 inf", "0 1 0"), "origin is not finite");
    refused(
        &with("0 0 0.2", "0 0 0"),
        "axis (0, 0, 0) is zero or not finite",
    );
    refused(
        &with("0 0 0.2", "0 nan 1"),
        "axis (0, NaN, 1) is zero or not finite",
    );
    let mut b = builder_from_urdf_str(&with("0 0 0.2", "0 1 0")).unwrap();
    b.lock_joint("j1", f64::INFINITY).unwrap();
    assert!(matches!(
        b.build(),
        Err(ModelBuildError::InvalidJoint { joint, .. }) if joint == "j1"
    ));
}
