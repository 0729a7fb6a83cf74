//! URDF reader (through `urdf-rs`) producing a [`ModelBuilder`] or a [`Model`].
//!
//! Supported: `revolute`, `continuous`, `prismatic` and `fixed` joints with origins, axes and
//! limits; link inertials (origin with rpy); `<collision>` spheres, boxes, cylinders and capsules.
//! Capsules written as a cylinder plus two end spheres named `capsule:LABEL:cylinder`,
//! `capsule:LABEL:cap_a`, `capsule:LABEL:cap_b` (our Panda's encoding) are recognised and read
//! as one capsule. Reported, never dropped silently: `floating`, `planar` and `spherical` joints
//! are typed errors; `mimic` tags and mesh collision geometry are warnings (mimic joints become
//! independent joints, meshes are skipped).

use crate::error::ModelError;
use crate::model::{
    inertia_tensor, JointLimits, JointSpec, JointSpecKind, Model, ModelBuilder, Shape,
};
use crate::spatial::{Inertia, Se3};
use nalgebra::Vector3;
use std::path::Path;

fn pose(p: &urdf_rs::Pose) -> Se3 {
    Se3::from_xyz_rpy(p.xyz.0, p.rpy.0)
}

impl Model {
    /// Reads a URDF string into a model (see [`builder_from_urdf_str`] to modify it first,
    /// e.g. to lock joints).
    pub fn from_urdf_str(xml: &str) -> Result<Model, ModelError> {
        builder_from_urdf_str(xml)?.build()
    }

    /// Reads a URDF file into a model.
    pub fn from_urdf_file(path: impl AsRef<Path>) -> Result<Model, ModelError> {
        let p = path.as_ref();
        let xml = std::fs::read_to_string(p).map_err(|e| ModelError::Io {
            path: p.display().to_string(),
            message: e.to_string(),
        })?;
        Model::from_urdf_str(&xml)
    }
}

/// Parses URDF text into a [`ModelBuilder`] (validation happens in `build`).
pub fn builder_from_urdf_str(xml: &str) -> Result<ModelBuilder, ModelError> {
    let robot = urdf_rs::read_from_string(xml).map_err(|e| ModelError::Xml {
        // the parser's message names no line; where the nesting is wrong, say where
        message: match nesting_error(xml) {
            Some(place) => format!("{e} ({place})"),
            None => e.to_string(),
        },
    })?;
    let mut b = ModelBuilder::new(&robot.name);
    for link in &robot.links {
        let inl = &link.inertial;
        let x = pose(&inl.origin);
        let i = &inl.inertia;
        let tensor = inertia_tensor(i.ixx, i.ixy, i.ixz, i.iyy, i.iyz, i.izz);
        let inertia = Inertia::new(inl.mass.value, x.t, x.r * tensor * x.r.transpose());
        b.add_link(&link.name, inertia);
        add_collisions(&mut b, link);
    }
    for j in &robot.joints {
        let kind = match j.joint_type {
            urdf_rs::JointType::Revolute => JointSpecKind::Revolute,
            urdf_rs::JointType::Continuous => JointSpecKind::Continuous,
            urdf_rs::JointType::Prismatic => JointSpecKind::Prismatic,
            urdf_rs::JointType::Fixed => JointSpecKind::Fixed,
            ref other => {
                return Err(ModelError::UnsupportedJoint {
                    joint: j.name.clone(),
                    kind: format!("{other:?}").to_lowercase(),
                })
            }
        };
        if let Some(m) = &j.mimic {
            b.warn(format!(
                "joint '{}' mimics '{}' (multiplier {:?}, offset {:?}): mimic is not supported, the joint is an independent DoF",
                j.name, m.joint, m.multiplier, m.offset
            ));
        }
        let l = &j.limit;
        let bad = |reason: String| ModelError::InvalidJoint {
            joint: j.name.clone(),
            reason,
        };
        let moving = !matches!(kind, JointSpecKind::Fixed);
        if moving {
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
                    b.warn(format!(
                        "joint '{}' has no {what} limit (0 or missing): treated as unlimited",
                        j.name
                    ));
                }
            }
        }
        // 0 (urdf-rs's value for a missing attribute) and +∞ mean "no limit"
        let opt = |x: f64| if x > 0.0 { x } else { f64::INFINITY };
        let limits = match kind {
            JointSpecKind::Revolute | JointSpecKind::Prismatic => {
                let (lo, hi) = if l.lower == 0.0 && l.upper == 0.0 {
                    b.warn(format!("joint '{}' has no position limits (lower = upper = 0): treated as unlimited", j.name));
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
        };
        b.add_joint_spec(JointSpec {
            name: j.name.clone(),
            kind,
            parent: j.parent.link.clone(),
            child: j.child.link.clone(),
            origin: pose(&j.origin),
            axis: Vector3::from(j.axis.xyz.0),
            limits,
            locked_at: None,
        });
    }
    Ok(b)
}

/// The first place where the element nesting of `xml` is broken ("line 12: `</link>` closes
/// `<joint>` opened at line 9"), or `None` if the tags nest. A scan of tags only (comments,
/// processing instructions, quoted attribute values and self-closing tags skipped): it
/// locates what the URDF parser reports without a position.
fn nesting_error(xml: &str) -> Option<String> {
    let bytes = xml.as_bytes();
    let mut open: Vec<(&str, usize)> = Vec::new();
    let (mut i, mut line) = (0usize, 1usize);
    while i < bytes.len() {
        match bytes[i] {
            b'\n' => line += 1,
            b'<' => {
                let rest = &xml[i..];
                let skip_to = |end: &str| rest.find(end).map(|k| k + end.len());
                let len = if rest.starts_with("<!--") {
                    skip_to("-->")
                } else if rest.starts_with("<?") {
                    skip_to("?>")
                } else if rest.starts_with("<!") {
                    skip_to(">")
                } else {
                    // a tag: find its '>' outside quotes
                    let mut quote = None;
                    rest.char_indices()
                        .skip(1)
                        .find_map(|(k, c)| match (quote, c) {
                            (None, '"' | '\'') => {
                                quote = Some(c);
                                None
                            }
                            (Some(q), c) if c == q => {
                                quote = None;
                                None
                            }
                            (None, '>') => Some(k + 1),
                            _ => None,
                        })
                };
                let Some(len) = len else {
                    return Some(format!("line {line}: a `<` is never closed"));
                };
                let tag = &rest[..len];
                let start_line = line;
                line += tag.matches('\n').count();
                if let Some(name) = tag.strip_prefix("</") {
                    let name = name.trim_end_matches('>').trim();
                    match open.pop() {
                        Some((o, _)) if o == name => {}
                        Some((o, at)) => {
                            return Some(format!(
                                "line {start_line}: `</{name}>` closes `<{o}>` opened at line {at}"
                            ))
                        }
                        None => {
                            return Some(format!("line {start_line}: `</{name}>` closes nothing"))
                        }
                    }
                } else if !tag.starts_with("<!") && !tag.starts_with("<?") && !tag.ends_with("/>") {
                    let name = tag[1..]
                        .split(|c: char| c.is_whitespace() || c == '>' || c == '/')
                        .next()
                        .unwrap_or("");
                    open.push((name, start_line));
                }
                i += len;
                continue;
            }
            _ => {}
        }
        i += 1;
    }
    open.last()
        .map(|(o, at)| format!("`<{o}>` opened at line {at} is never closed"))
}

fn add_collisions(b: &mut ModelBuilder, link: &urdf_rs::Link) {
    let mut used = vec![false; link.collision.len()];
    // capsules encoded as cylinder + two spheres
    for (k, c) in link.collision.iter().enumerate() {
        let Some(name) = &c.name else { continue };
        let Some(label) = name
            .strip_prefix("capsule:")
            .and_then(|s| s.strip_suffix(":cylinder"))
        else {
            continue;
        };
        let urdf_rs::Geometry::Cylinder { radius, length } = c.geometry else {
            continue;
        };
        let find = |suffix: &str| {
            let want = format!("capsule:{label}:{suffix}");
            link.collision
                .iter()
                .position(|o| o.name.as_deref() == Some(want.as_str()))
        };
        let (Some(a), Some(bb)) = (find("cap_a"), find("cap_b")) else {
            continue;
        };
        let x = pose(&c.origin);
        let caps_ok = [a, bb].iter().all(|&i| {
            let o = &link.collision[i];
            matches!(o.geometry, urdf_rs::Geometry::Sphere { radius: r } if (r - radius).abs() < 1e-9)
                && {
                    let p = x.inverse().act_point(&pose(&o.origin).t);
                    (p.x.abs() < 1e-6) && (p.y.abs() < 1e-6) && ((p.z.abs() - length / 2.0).abs() < 1e-6)
                }
        });
        if caps_ok {
            used[k] = true;
            used[a] = true;
            used[bb] = true;
            b.add_collision(
                &link.name,
                &format!("capsule:{label}"),
                x,
                Shape::Capsule {
                    radius,
                    half_length: length / 2.0,
                },
            );
        }
    }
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
                b.warn(format!(
                    "link '{}': collision '{name}' is a mesh ({filename}): meshes are not supported, skipped",
                    link.name
                ));
                continue;
            }
        };
        b.add_collision(&link.name, &name, x, shape);
    }
}
