//! URDF reader (through `urdf-rs`) producing a [`ModelBuilder`] or a [`Model`].
//!
//! Supported: `revolute`, `continuous`, `prismatic` and `fixed` joints with origins, axes and
//! limits; link inertials (origin with rpy; checked per [`InertiaCheck`]: inconsistent ones are
//! kept with a warning by default, as Pinocchio keeps them); `<collision>` spheres, boxes, cylinders and capsules.
//! Capsules written as a cylinder plus two end spheres named `capsule:LABEL:cylinder`,
//! `capsule:LABEL:cap_a`, `capsule:LABEL:cap_b` (our Panda's encoding) are recognised and read
//! as one capsule. Reported, never dropped silently: `floating`, `planar` and `spherical` joints
//! are typed errors; `mimic` tags and mesh collision geometry are warnings (mimic joints become
//! independent joints, meshes are skipped).

use crate::error::ModelBuildError;
use crate::model::{
    inertia_tensor, InertiaCheck, JointLimits, JointSpec, JointSpecKind, Model, ModelBuilder, Shape,
};
use crate::spatial::{Inertia, Se3};
use crate::warning::ModelWarning;
use nalgebra::Vector3;
use std::path::Path;

fn pose(p: &urdf_rs::Pose) -> Se3 {
    Se3::from_xyz_rpy(p.xyz.0, p.rpy.0)
}

impl Model {
    /// Reads a URDF string into a model (see [`builder_from_urdf_str`] to modify it first,
    /// e.g. to lock joints).
    pub fn from_urdf_str(xml: &str) -> Result<Model, ModelBuildError> {
        builder_from_urdf_str(xml)?.build()
    }

    /// Reads a URDF file into a model.
    pub fn from_urdf_file(path: impl AsRef<Path>) -> Result<Model, ModelBuildError> {
        Model::from_urdf_file_with_check(path, InertiaCheck::default())
    }

    /// Reads a URDF string into a model, treating inconsistent inertias and massless moving
    /// subtrees as `check` says ([`from_urdf_str`](Self::from_urdf_str) uses
    /// [`InertiaCheck::Warn`]).
    pub fn from_urdf_str_with_check(
        xml: &str,
        check: InertiaCheck,
    ) -> Result<Model, ModelBuildError> {
        builder_from_urdf_str(xml)?.set_inertia_check(check).build()
    }

    /// Reads a URDF file into a model with the given [`InertiaCheck`].
    pub fn from_urdf_file_with_check(
        path: impl AsRef<Path>,
        check: InertiaCheck,
    ) -> Result<Model, ModelBuildError> {
        let p = path.as_ref();
        let xml = std::fs::read_to_string(p).map_err(|e| ModelBuildError::Io {
            path: p.display().to_string(),
            message: e.to_string(),
        })?;
        Model::from_urdf_str_with_check(&xml, check)
    }
}

/// Parses URDF text into a [`ModelBuilder`] (validation happens in `build`).
pub fn builder_from_urdf_str(xml: &str) -> Result<ModelBuilder, ModelBuildError> {
    let robot = urdf_rs::read_from_string(xml).map_err(|e| ModelBuildError::Xml {
        // the parser's message names no line: say where, when the place can be found
        message: match locate(xml) {
            Some(place) => format!("{e} ({place})"),
            None => e.to_string(),
        },
    })?;
    let mut b = ModelBuilder::new(&robot.name);
    for link in &robot.links {
        b.add_link(&link.name, link_inertia(&link.inertial));
        add_collisions(&mut b, link);
    }
    for j in &robot.joints {
        add_joint(&mut b, j)?;
    }
    Ok(b)
}

/// A link's inertia with its CoM and axes in the link frame (URDF gives them in the frame of
/// the inertial's origin).
fn link_inertia(inl: &urdf_rs::Inertial) -> Inertia {
    let x = pose(&inl.origin);
    let i = &inl.inertia;
    let tensor = inertia_tensor(i.ixx, i.ixy, i.ixz, i.iyy, i.iyz, i.izz);
    Inertia::new(inl.mass.value, x.t, x.r * tensor * x.r.transpose())
}

/// Adds one URDF joint: its kind (unsupported kinds are errors), a warning for a mimic tag,
/// and its limits as read by [`joint_limits`].
fn add_joint(b: &mut ModelBuilder, j: &urdf_rs::Joint) -> Result<(), ModelBuildError> {
    let kind = match j.joint_type {
        urdf_rs::JointType::Revolute => JointSpecKind::Revolute,
        urdf_rs::JointType::Continuous => JointSpecKind::Continuous,
        urdf_rs::JointType::Prismatic => JointSpecKind::Prismatic,
        urdf_rs::JointType::Fixed => JointSpecKind::Fixed,
        ref other => {
            let kind = match other {
                urdf_rs::JointType::Floating => "floating",
                urdf_rs::JointType::Planar => "planar",
                urdf_rs::JointType::Spherical => "spherical",
                _ => "unknown",
            };
            return Err(ModelBuildError::UnsupportedJoint {
                joint: j.name.clone(),
                kind: kind.into(),
            });
        }
    };
    if let Some(m) = &j.mimic {
        b.warn(ModelWarning::Mimic {
            joint: j.name.clone(),
            mimicked: m.joint.clone(),
            multiplier: m.multiplier,
            offset: m.offset,
        });
    }
    let limits = joint_limits(b, j, kind)?;
    b.add_joint_spec(JointSpec {
        name: j.name.clone(),
        kind,
        parent: j.parent.link.clone(),
        child: j.child.link.clone(),
        origin: pose(&j.origin),
        axis: Vector3::from(j.axis.xyz.0),
        limits,
        locked_at: None,
        armature: 0.0,
    });
    Ok(())
}

/// The limits of a joint as the model keeps them: those the file states are kept or refused
/// (see [`check_limit_values`]); a missing one (0) is unlimited, with a warning.
fn joint_limits(
    b: &mut ModelBuilder,
    j: &urdf_rs::Joint,
    kind: JointSpecKind,
) -> Result<JointLimits, ModelBuildError> {
    let l = &j.limit;
    if !matches!(kind, JointSpecKind::Fixed) {
        check_limit_values(b, j)?;
    }
    // 0 (urdf-rs's value for a missing attribute) and +∞ mean "no limit"
    let opt = |x: f64| if x > 0.0 { x } else { f64::INFINITY };
    Ok(match kind {
        JointSpecKind::Revolute | JointSpecKind::Prismatic => {
            let (lo, hi) = if l.lower == 0.0 && l.upper == 0.0 {
                b.warn(ModelWarning::NoPositionLimits {
                    joint: j.name.clone(),
                });
                (f64::NEG_INFINITY, f64::INFINITY)
            } else {
                (l.lower, l.upper)
            };
            JointLimits {
                lower: lo,
                upper: hi,
                velocity: opt(l.velocity),
                effort: opt(l.effort),
            }
        }
        JointSpecKind::Continuous => JointLimits {
            lower: f64::NEG_INFINITY,
            upper: f64::INFINITY,
            velocity: opt(l.velocity),
            effort: opt(l.effort),
        },
        JointSpecKind::Fixed => JointLimits::default(),
    })
}

/// A moving joint's `<limit>`: NaN or crossed position limits and a NaN or negative velocity or
/// effort are errors naming the joint; a zero velocity or effort (missing) is a warning.
fn check_limit_values(b: &mut ModelBuilder, j: &urdf_rs::Joint) -> Result<(), ModelBuildError> {
    let l = &j.limit;
    let bad = |reason: String| ModelBuildError::InvalidJoint {
        joint: j.name.clone(),
        reason,
    };
    for (what, v) in [("lower", l.lower), ("upper", l.upper)] {
        if v.is_nan() {
            return Err(bad(format!("<limit {what}> is not a number")));
        }
    }
    if l.lower > l.upper {
        return Err(bad(format!(
            "<limit> lower = {} is above upper = {}",
            l.lower, l.upper
        )));
    }
    for (what, v) in [("velocity", l.velocity), ("effort", l.effort)] {
        if v.is_nan() || v < 0.0 {
            return Err(bad(format!(
                "<limit {what}> = {v} must be ≥ 0 (0 or missing: unlimited)"
            )));
        }
        if v == 0.0 {
            b.warn(ModelWarning::NoLimit {
                joint: j.name.clone(),
                what,
            });
        }
    }
    Ok(())
}

/// Where the parser's complaint is, for the messages urdf-rs gives without a position: broken
/// nesting first (it hides everything after it), else the first number that does not read.
fn locate(xml: &str) -> Option<String> {
    nesting_error(xml).or_else(|| number_error(xml))
}

/// The first place where the element nesting of `xml` is broken ("line 12: `</link>` closes
/// `<joint>` opened at line 9"), or `None` if the tags nest.
fn nesting_error(xml: &str) -> Option<String> {
    let mut open: Vec<(&str, usize)> = Vec::new();
    for item in markup(xml) {
        let (line, tag) = match item {
            Ok(found) => found,
            Err(line) => return Some(format!("line {line}: a `<` is never closed")),
        };
        if let Some(name) = tag.strip_prefix("</") {
            let name = name.trim_end_matches('>').trim();
            match open.pop() {
                Some((o, _)) if o == name => {}
                Some((o, at)) => {
                    return Some(format!(
                        "line {line}: `</{name}>` closes `<{o}>` opened at line {at}"
                    ))
                }
                None => return Some(format!("line {line}: `</{name}>` closes nothing")),
            }
        } else if is_start_tag(tag) && !tag.ends_with("/>") {
            open.push((tag_name(tag), line));
        }
    }
    open.last()
        .map(|(o, at)| format!("`<{o}>` opened at line {at} is never closed"))
}

/// The first number-valued URDF attribute inside a link, joint or material whose value does not
/// read as urdf-rs reads it ("line 12: joint 'j2': <limit lower=\"abc\">: `abc` is not a
/// number"), or `None`. urdf-rs reports these as "invalid float literal" or "Wrong vector element
/// count" without saying where. Other elements (`<gazebo>`, `<transmission>`) are not read by
/// urdf-rs, so their attributes are not judged.
fn number_error(xml: &str) -> Option<String> {
    // the enclosing <link>, <joint> or top-level <material>: (element, name); they do not nest
    let mut owner: Option<(&str, &str)> = None;
    for item in markup(xml) {
        let (line, tag) = item.ok()?;
        if let Some(name) = tag.strip_prefix("</") {
            if owner.is_some_and(|(kind, _)| kind == name.trim_end_matches('>').trim()) {
                owner = None;
            }
            continue;
        }
        if !is_start_tag(tag) {
            continue;
        }
        let element = tag_name(tag);
        if owner.is_none() && matches!(element, "link" | "joint" | "material") {
            let name = attributes(tag).find(|a| a.1 == "name").map_or("", |a| a.2);
            owner = Some((element, name));
            if tag.ends_with("/>") {
                owner = None;
                continue;
            }
        }
        let Some((kind, name)) = owner else { continue };
        for (at, attr, value) in attributes(tag) {
            let Some(count) = numbers_in(element, attr) else {
                continue;
            };
            if let Some(problem) = not_numbers(value, count) {
                let line = line + tag[..at].matches('\n').count();
                return Some(format!(
                    "line {line}: {kind} '{name}': <{element} {attr}=\"{}\">: {problem}",
                    shorten(value)
                ));
            }
        }
    }
    None
}

/// How many numbers the attribute `attr` of a URDF `<element>` holds, `None` if it is not
/// numeric (or urdf-rs checks it itself with a message that names it, as `quat_xyzw`).
fn numbers_in(element: &str, attr: &str) -> Option<usize> {
    match (element, attr) {
        ("origin" | "axis", "xyz") | ("origin", "rpy") | ("box", "size") | ("mesh", "scale") => {
            Some(3)
        }
        ("color", "rgba") => Some(4),
        ("mass", "value")
        | ("inertia", "ixx" | "ixy" | "ixz" | "iyy" | "iyz" | "izz")
        | ("limit", "lower" | "upper" | "effort" | "velocity")
        | ("sphere" | "cylinder" | "capsule", "radius")
        | ("cylinder" | "capsule", "length")
        | ("mimic", "multiplier" | "offset")
        | ("dynamics", "damping" | "friction")
        | ("calibration", "rising" | "falling")
        | (
            "safety_controller",
            "soft_lower_limit" | "soft_upper_limit" | "k_position" | "k_velocity",
        ) => Some(1),
        _ => None,
    }
}

/// What is wrong with `value` as `count` space-separated numbers (read as urdf-rs reads them:
/// `f64` syntax, surrounding spaces allowed), `None` if nothing. Values with an entity (`&...;`)
/// are not judged: the parser sees them unescaped.
fn not_numbers(value: &str, count: usize) -> Option<String> {
    if value.contains('&') {
        return None;
    }
    if count == 1 {
        let v = value.trim();
        return v
            .parse::<f64>()
            .is_err()
            .then(|| format!("`{}` is not a number", shorten(v)));
    }
    let mut found = 0;
    for word in value.split_whitespace() {
        if word.parse::<f64>().is_err() {
            return Some(format!("`{}` is not a number", shorten(word)));
        }
        found += 1;
    }
    (found != count).then(|| format!("{count} numbers expected, found {found}"))
}

/// `text` cut to 40 characters for a message (a pasted megabyte should not be echoed back).
fn shorten(text: &str) -> String {
    match text.char_indices().nth(40) {
        Some((cut, _)) => format!("{}...", &text[..cut]),
        None => text.to_string(),
    }
}

/// The markup of `xml` in order, each item as (line of its `<`, its text through its `>`): tags,
/// comments, CDATA sections, processing instructions, declarations. `Err(line)` for a `<` that
/// is never closed, where the scan ends. Linear time: each byte is passed over once.
fn markup(xml: &str) -> impl Iterator<Item = Result<(usize, &str), usize>> + '_ {
    let (mut i, mut line, mut done) = (0usize, 1usize, false);
    std::iter::from_fn(move || {
        if done {
            return None;
        }
        let start = i + xml[i..].find('<')?;
        line += newlines(&xml[i..start]);
        let rest = &xml[start..];
        let Some(len) = markup_len(rest) else {
            done = true;
            return Some(Err(line));
        };
        let item = (line, &rest[..len]);
        line += newlines(item.1);
        i = start + len;
        Some(Ok(item))
    })
}

/// Length of the markup item that starts `rest` (at a `<`), `None` if it never ends. A tag ends
/// at the first `>` outside quoted attribute values.
fn markup_len(rest: &str) -> Option<usize> {
    let through = |end: &str| rest.find(end).map(|k| k + end.len());
    if rest.starts_with("<!--") {
        through("-->")
    } else if rest.starts_with("<![CDATA[") {
        through("]]>")
    } else if rest.starts_with("<?") {
        through("?>")
    } else if rest.starts_with("<!") {
        through(">")
    } else {
        let mut quote = None;
        // quotes and '>' are ASCII: a byte scan is safe in UTF-8
        rest.bytes()
            .enumerate()
            .skip(1)
            .find_map(|(k, c)| match (quote, c) {
                (None, b'"' | b'\'') => {
                    quote = Some(c);
                    None
                }
                (Some(q), c) if c == q => {
                    quote = None;
                    None
                }
                (None, b'>') => Some(k + 1),
                _ => None,
            })
    }
}

fn newlines(text: &str) -> usize {
    text.bytes().filter(|&c| c == b'\n').count()
}

/// `true` for an element's start (or self-closing) tag, `false` for end tags, comments, CDATA,
/// processing instructions and declarations.
fn is_start_tag(tag: &str) -> bool {
    !(tag.starts_with("</") || tag.starts_with("<!") || tag.starts_with("<?"))
}

/// The element name of a start or self-closing tag (`<limit lower="0"/>` → `limit`).
fn tag_name(tag: &str) -> &str {
    tag[1..]
        .split(|c: char| c.is_whitespace() || c == '>' || c == '/')
        .next()
        .unwrap_or("")
}

/// The `name="value"` attributes of a start tag as (byte offset of the name in the tag, name,
/// raw value), in order; ends at the first thing that is not an attribute.
fn attributes(tag: &str) -> impl Iterator<Item = (usize, &str, &str)> + '_ {
    let mut at = 1 + tag_name(tag).len();
    std::iter::from_fn(move || {
        let rest = tag[at..].trim_start();
        let start = tag.len() - rest.len();
        let eq = rest.find('=')?;
        let name = rest[..eq].trim_end();
        if name.is_empty() || name.contains(|c: char| c.is_whitespace() || "<>/\"'".contains(c)) {
            return None;
        }
        let value = rest[eq + 1..].trim_start();
        let quote = value.chars().next().filter(|&c| c == '"' || c == '\'')?;
        let body = &value[1..];
        let close = body.find(quote)?;
        at = tag.len() - body.len() + close + 1;
        Some((start, name, &body[..close]))
    })
}

/// Adds a link's collision primitives: the capsules encoded as a cylinder and two spheres
/// first, then every other primitive in file order (meshes are skipped with a warning).
fn add_collisions(b: &mut ModelBuilder, link: &urdf_rs::Link) {
    let used = add_encoded_capsules(b, link);
    add_primitives(b, link, &used);
}

/// A capsule written as the cylinder `capsule:LABEL:cylinder` and the spheres
/// `capsule:LABEL:cap_a`, `capsule:LABEL:cap_b` (indices into the link's collisions).
struct EncodedCapsule<'a> {
    label: &'a str,
    cylinder: usize,
    caps: [usize; 2],
    placement: Se3,
    radius: f64,
    length: f64,
}

/// Adds each encoded capsule of the link as one capsule; returns which collisions it used.
fn add_encoded_capsules(b: &mut ModelBuilder, link: &urdf_rs::Link) -> Vec<bool> {
    let mut used = vec![false; link.collision.len()];
    for k in 0..link.collision.len() {
        let Some(cap) = encoded_capsule(link, k) else {
            continue;
        };
        used[cap.cylinder] = true;
        used[cap.caps[0]] = true;
        used[cap.caps[1]] = true;
        b.add_collision(
            &link.name,
            &format!("capsule:{}", cap.label),
            cap.placement,
            Shape::Capsule {
                radius: cap.radius,
                half_length: cap.length / 2.0,
            },
        );
    }
    used
}

/// The capsule whose cylinder is collision `k`, if its two end spheres exist, have the
/// cylinder's radius and sit at its two ends.
fn encoded_capsule(link: &urdf_rs::Link, k: usize) -> Option<EncodedCapsule<'_>> {
    let c = &link.collision[k];
    let label = c
        .name
        .as_ref()?
        .strip_prefix("capsule:")
        .and_then(|s| s.strip_suffix(":cylinder"))?;
    let urdf_rs::Geometry::Cylinder { radius, length } = c.geometry else {
        return None;
    };
    let find = |suffix: &str| {
        let want = format!("capsule:{label}:{suffix}");
        link.collision
            .iter()
            .position(|o| o.name.as_deref() == Some(want.as_str()))
    };
    let (Some(a), Some(bb)) = (find("cap_a"), find("cap_b")) else {
        return None;
    };
    let x = pose(&c.origin);
    let caps_ok = [a, bb].iter().all(|&i| {
        let o = &link.collision[i];
        matches!(o.geometry, urdf_rs::Geometry::Sphere { radius: r } if (r - radius).abs() < 1e-9)
            && {
                let p = x.inverse().act_point(&pose(&o.origin).t);
                (p.x.abs() < 1e-6)
                    && (p.y.abs() < 1e-6)
                    && ((p.z.abs() - length / 2.0).abs() < 1e-6)
            }
    });
    caps_ok.then_some(EncodedCapsule {
        label,
        cylinder: k,
        caps: [a, bb],
        placement: x,
        radius,
        length,
    })
}

/// Adds the collisions not `used` by a capsule, in file order; an unnamed one is called
/// `LINK_collision_K`, a mesh is skipped with a warning.
fn add_primitives(b: &mut ModelBuilder, link: &urdf_rs::Link, used: &[bool]) {
    for (k, c) in link.collision.iter().enumerate() {
        if used[k] {
            continue;
        }
        let name = c
            .name
            .clone()
            .unwrap_or_else(|| format!("{}_collision_{k}", link.name));
        let x = pose(&c.origin);
        let shape = match &c.geometry {
            urdf_rs::Geometry::Sphere { radius } => Shape::Sphere { radius: *radius },
            urdf_rs::Geometry::Box { size } => Shape::Box {
                half_extents: Vector3::from(size.0) / 2.0,
            },
            urdf_rs::Geometry::Cylinder { radius, length } => Shape::Cylinder {
                radius: *radius,
                half_length: length / 2.0,
            },
            urdf_rs::Geometry::Capsule { radius, length } => Shape::Capsule {
                radius: *radius,
                half_length: length / 2.0,
            },
            urdf_rs::Geometry::Mesh { filename, .. } => {
                b.warn(ModelWarning::MeshSkipped {
                    link: link.name.clone(),
                    collision: name,
                    filename: filename.clone(),
                });
                continue;
            }
        };
        b.add_collision(&link.name, &name, x, shape);
    }
}
