//! [`ModelBuilder`]: the URDF-like builder of a [`Model`] (links, joints, fixed joints merged
//! into their parent body, locked joints, inertia checks at three levels), and the checks
//! it runs on every joint and inertia.

use super::*;

/// Kind of a joint given to the builder.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JointSpecKind {
    /// Revolute with limits.
    Revolute,
    /// Revolute without position limits.
    Continuous,
    /// Prismatic.
    Prismatic,
    /// Rigid connection, merged into the parent body.
    Fixed,
}

/// A joint given to the builder (URDF semantics: `origin` places the joint/child-link frame in
/// the parent link frame; `axis` is expressed in the joint frame).
#[derive(Clone, Debug, PartialEq)]
pub struct JointSpec {
    /// Joint name.
    pub name: String,
    /// Kind.
    pub kind: JointSpecKind,
    /// Parent link name.
    pub parent: String,
    /// Child link name.
    pub child: String,
    /// Child link frame in the parent link frame at q = 0.
    pub origin: Se3,
    /// Axis (normalised on build; ignored for fixed joints).
    pub axis: Vector3<f64>,
    /// Limits.
    pub limits: JointLimits,
    /// If `Some(q)`, the joint is locked at `q` and treated as fixed.
    pub locked_at: Option<f64>,
    /// Armature (reflected rotor inertia) of the joint, ≥ 0 (see [`Model::armature`]); must be
    /// 0 on a fixed joint, ignored once the joint is locked.
    pub armature: f64,
}

#[derive(Clone, Debug, PartialEq)]
struct LinkSpec {
    name: String,
    inertia: Inertia,
    collisions: Vec<(String, Se3, Shape)>,
}

/// Builds a [`Model`] from links and joints, URDF-style. Used by the URDF reader, by tests and
/// by fixtures of robots described in code.
///
/// ```
/// use tompc_multibody::{ModelBuilder, JointSpecKind, Inertia, Se3};
/// use nalgebra::{Matrix3, Vector3};
/// let mut b = ModelBuilder::new("pendulum");
/// b.add_link("base", Inertia::zero());
/// b.add_link("arm", Inertia::new(1.0, Vector3::new(0.0, 0.0, -0.5), Matrix3::identity() * 1e-3));
/// b.add_joint("hinge", JointSpecKind::Revolute, "base", "arm", Se3::identity(), Vector3::y());
/// let model = b.build().unwrap();
/// assert_eq!(model.nq(), 1);
/// ```
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ModelBuilder {
    name: String,
    links: Vec<LinkSpec>,
    joints: Vec<JointSpec>,
    warnings: Vec<ModelWarning>,
    gravity: Option<Vector3<f64>>,
    inertia_check: InertiaCheck,
}

impl ModelBuilder {
    /// Empty builder for a robot called `name`.
    pub fn new(name: &str) -> Self {
        Self {
            name: name.to_string(),
            ..Default::default()
        }
    }

    /// Adds a link with its inertia (CoM in the link frame, inertia about the CoM, link axes).
    pub fn add_link(&mut self, name: &str, inertia: Inertia) -> &mut Self {
        self.links.push(LinkSpec {
            name: name.to_string(),
            inertia,
            collisions: Vec::new(),
        });
        self
    }

    /// Adds a collision primitive to a link (placement in the link frame). Unknown links are
    /// reported by [`build`](Self::build).
    pub fn add_collision(
        &mut self,
        link: &str,
        name: &str,
        placement: Se3,
        shape: Shape,
    ) -> &mut Self {
        // from the end: the link is usually the one just added (the URDF reader adds each
        // link's collisions after it), so reading a long chain stays linear
        match self.links.iter_mut().rev().find(|l| l.name == link) {
            Some(l) => l.collisions.push((name.to_string(), placement, shape)),
            None => self.warnings.push(ModelWarning::UnknownCollisionLink {
                collision: name.to_string(),
                link: link.to_string(),
            }),
        }
        self
    }

    /// Adds a joint with default (infinite) limits.
    pub fn add_joint(
        &mut self,
        name: &str,
        kind: JointSpecKind,
        parent: &str,
        child: &str,
        origin: Se3,
        axis: Vector3<f64>,
    ) -> &mut Self {
        self.add_joint_spec(JointSpec {
            name: name.to_string(),
            kind,
            parent: parent.to_string(),
            child: child.to_string(),
            origin,
            axis,
            limits: JointLimits::default(),
            locked_at: None,
            armature: 0.0,
        })
    }

    /// Adds a fully specified joint.
    pub fn add_joint_spec(&mut self, spec: JointSpec) -> &mut Self {
        self.joints.push(spec);
        self
    }

    /// Sets the limits of an already added joint.
    pub fn set_limits(
        &mut self,
        joint: &str,
        limits: JointLimits,
    ) -> Result<&mut Self, ModelBuildError> {
        let j = self.joint_mut(joint)?;
        j.limits = limits;
        Ok(self)
    }

    /// Sets the armature (reflected rotor inertia, ≥ 0) of an already added movable joint; see
    /// [`Model::armature`]. Checked here and again by [`build`](Self::build).
    pub fn set_armature(
        &mut self,
        joint: &str,
        armature: f64,
    ) -> Result<&mut Self, ModelBuildError> {
        check_armature(joint, armature)?;
        let j = self.joint_mut(joint)?;
        j.armature = armature;
        Ok(self)
    }

    /// Locks a movable joint at `value` (it becomes fixed; e.g. the Panda fingers).
    pub fn lock_joint(&mut self, joint: &str, value: f64) -> Result<&mut Self, ModelBuildError> {
        let j = self.joint_mut(joint)?;
        j.locked_at = Some(value);
        Ok(self)
    }

    /// Overrides gravity (default (0, 0, −9.81)); `build` refuses a non-finite component.
    pub fn set_gravity(&mut self, g: Vector3<f64>) -> &mut Self {
        self.gravity = Some(g);
        self
    }

    /// Records a warning that will be stored in the model.
    pub fn warn(&mut self, warning: ModelWarning) -> &mut Self {
        self.warnings.push(warning);
        self
    }

    /// Sets how inconsistent link inertias and massless moving subtrees are treated (default
    /// [`InertiaCheck::Warn`]).
    pub fn set_inertia_check(&mut self, check: InertiaCheck) -> &mut Self {
        self.inertia_check = check;
        self
    }

    fn joint_mut(&mut self, joint: &str) -> Result<&mut JointSpec, ModelBuildError> {
        self.joints
            .iter_mut()
            .find(|j| j.name == joint)
            .ok_or_else(|| ModelBuildError::UnknownName {
                kind: "joint",
                name: joint.to_string(),
            })
    }

    // Long (about 240 lines): the passes over the link graph in order (roots and cycles,
    // depth-first numbering, fixed joints merged into their parents, inertia checks, frames
    // and geometries); each pass fills tables the later ones index.
    /// Validates the graph and the physical data, merges fixed joints and returns the model.
    pub fn build(&self) -> Result<Model, ModelBuildError> {
        let nl = self.links.len();
        if let Some(x) = self.gravity.iter().flatten().find(|x| !x.is_finite()) {
            return Err(ModelBuildError::InvalidOption {
                option: "gravity",
                reason: format!("component {} is not finite", num(*x)),
            });
        }
        if let InertiaCheck::Regularise { epsilon } = self.inertia_check {
            if !(epsilon.is_finite() && epsilon > 0.0) {
                return Err(ModelBuildError::InvalidOption {
                    option: "InertiaCheck::Regularise epsilon",
                    reason: format!("{} must be finite and > 0", num(epsilon)),
                });
            }
        }
        let mut warnings = self.warnings.clone();
        // the inertias used: as given, or regularised
        let mut inertias: Vec<Inertia> = Vec::with_capacity(nl);
        // names to indices in one pass (the build is linear in the number of links and joints)
        let mut link_index: std::collections::HashMap<&str, usize> =
            std::collections::HashMap::with_capacity(nl);
        for (i, l) in self.links.iter().enumerate() {
            if link_index.insert(l.name.as_str(), i).is_some() {
                return Err(ModelBuildError::DuplicateName {
                    kind: "link",
                    name: l.name.clone(),
                });
            }
            inertias.push(self.accepted_inertia(&l.name, &l.inertia, &mut warnings)?);
            for (_, _, s) in &l.collisions {
                s.check()
                    .map_err(|reason| ModelBuildError::InvalidGeometry {
                        link: l.name.clone(),
                        reason,
                    })?;
            }
        }
        let link_idx = |name: &str| link_index.get(name).copied();
        let mut parent_joint: Vec<Option<usize>> = vec![None; nl];
        let mut children: Vec<Vec<usize>> = vec![Vec::new(); nl];
        let mut joint_names: std::collections::HashSet<&str> =
            std::collections::HashSet::with_capacity(self.joints.len());
        for (k, j) in self.joints.iter().enumerate() {
            if !joint_names.insert(j.name.as_str()) {
                return Err(ModelBuildError::DuplicateName {
                    kind: "joint",
                    name: j.name.clone(),
                });
            }
            let p = link_idx(&j.parent).ok_or_else(|| ModelBuildError::MissingLink {
                joint: j.name.clone(),
                link: j.parent.clone(),
                role: "parent",
            })?;
            let c = link_idx(&j.child).ok_or_else(|| ModelBuildError::MissingLink {
                joint: j.name.clone(),
                link: j.child.clone(),
                role: "child",
            })?;
            if let Some(prev) = parent_joint[c] {
                return Err(ModelBuildError::MultipleParents {
                    link: j.child.clone(),
                    first: self.joints[prev].name.clone(),
                    second: j.name.clone(),
                });
            }
            check_joint(j)?;
            parent_joint[c] = Some(k);
            children[p].push(k);
        }
        let roots: Vec<usize> = (0..nl).filter(|&l| parent_joint[l].is_none()).collect();
        let root = match roots.as_slice() {
            [r] => *r,
            [] => {
                let link = self
                    .links
                    .first()
                    .map(|l| l.name.clone())
                    .unwrap_or_default();
                return Err(if nl == 0 {
                    ModelBuildError::Root { roots: vec![] }
                } else {
                    ModelBuildError::Cycle { link }
                });
            }
            _ => {
                return Err(ModelBuildError::Root {
                    roots: roots.iter().map(|&r| self.links[r].name.clone()).collect(),
                })
            }
        };

        let mut model = Model {
            name: self.name.clone(),
            root_link: self.links[root].name.clone(),
            joints: Vec::new(),
            subtree_end: Vec::new(),
            frames: Vec::new(),
            geometries: Vec::new(),
            gravity: self.gravity.unwrap_or(Vector3::new(0.0, 0.0, -9.81)),
            warnings,
            armature: Vec::new(),
            aligned: Vec::new(),
            body: Vec::new(),
            side_child: Vec::new(),
            serial: true,
        };
        let mut visited = vec![false; nl];
        visited[root] = true;
        // each link: (supporting joint, placement of the link frame in that joint frame)
        let mut owner: Vec<(Option<usize>, Se3)> = vec![(None, Se3::identity()); nl];
        model.frames.push(Frame {
            name: self.links[root].name.clone(),
            parent: None,
            placement: Se3::identity(),
            kind: FrameKind::Link,
        });
        self.attach_collisions(&mut model, root, None, &Se3::identity());
        // depth-first, children in declaration order
        let mut stack: Vec<usize> = children[root].iter().rev().copied().collect();
        while let Some(k) = stack.pop() {
            let js = &self.joints[k];
            let p = link_idx(&js.parent).unwrap_or(root);
            let c = link_idx(&js.child).unwrap_or(root);
            visited[c] = true;
            let (o, xl) = owner[p];
            let child = &self.links[c];
            let movable = js.kind != JointSpecKind::Fixed && js.locked_at.is_none();
            if movable {
                let idx = model.joints.len();
                let axis = js.axis.normalize();
                let (kind, continuous) = match js.kind {
                    JointSpecKind::Prismatic => (JointType::Prismatic, false),
                    JointSpecKind::Continuous => (JointType::Revolute, true),
                    _ => (JointType::Revolute, false),
                };
                let mut limits = js.limits;
                if continuous {
                    limits.lower = f64::NEG_INFINITY;
                    limits.upper = f64::INFINITY;
                }
                model.joints.push(Joint {
                    name: js.name.clone(),
                    link: child.name.clone(),
                    parent: o,
                    kind,
                    continuous,
                    axis,
                    placement: xl.compose(&js.origin),
                    inertia: inertias[c],
                    limits,
                });
                model.armature.push(js.armature);
                owner[c] = (Some(idx), Se3::identity());
                model.frames.push(Frame {
                    name: js.name.clone(),
                    parent: Some(idx),
                    placement: Se3::identity(),
                    kind: FrameKind::Joint,
                });
                model.frames.push(Frame {
                    name: child.name.clone(),
                    parent: Some(idx),
                    placement: Se3::identity(),
                    kind: FrameKind::Link,
                });
            } else {
                let mut x = xl.compose(&js.origin);
                if let Some(v) = js.locked_at {
                    let motion = match js.kind {
                        JointSpecKind::Prismatic => Se3::from_translation(js.axis.normalize() * v),
                        _ => Se3::new(axis_rotation(&js.axis.normalize(), v), Vector3::zeros()),
                    };
                    x = x.compose(&motion);
                }
                if let Some(oj) = o {
                    let add = inertias[c].transformed(&x);
                    model.joints[oj].inertia = model.joints[oj].inertia.add(&add);
                }
                owner[c] = (o, x);
                model.frames.push(Frame {
                    name: js.name.clone(),
                    parent: o,
                    placement: x,
                    kind: FrameKind::FixedJoint,
                });
                model.frames.push(Frame {
                    name: child.name.clone(),
                    parent: o,
                    placement: x,
                    kind: FrameKind::Link,
                });
            }
            let (oc, xc) = owner[c];
            self.attach_collisions(&mut model, c, oc, &xc);
            for &kk in children[c].iter().rev() {
                stack.push(kk);
            }
        }
        if let Some(l) = (0..nl).find(|&l| !visited[l]) {
            return Err(ModelBuildError::Cycle {
                link: self.links[l].name.clone(),
            });
        }
        let n = model.joints.len();
        let mut end: Vec<usize> = (1..=n).collect();
        for i in (0..n).rev() {
            if let Some(p) = model.joints[i].parent {
                end[p] = end[p].max(end[i]);
            }
        }
        model.subtree_end = end;
        model.refresh_structure();
        // a movable joint must move some inertia, otherwise M is singular; the subtree sums are
        // accumulated leaves first (parents have smaller indices), linear even for long chains
        let mut moved: Vec<(f64, f64)> = model
            .joints
            .iter()
            .map(|j| (j.inertia.mass, j.inertia.inertia.trace()))
            .collect();
        for i in (0..n).rev() {
            if let Some(p) = model.joints[i].parent {
                moved[p].0 += moved[i].0;
                moved[p].1 += moved[i].1;
            }
        }
        for (i, (j, &(mass, rot))) in model.joints.iter().zip(&moved).enumerate() {
            let moves = match j.kind {
                JointType::Prismatic => mass > 0.0,
                JointType::Revolute => mass > 0.0 || rot > 0.0,
            };
            if !moves && model.armature[i] == 0.0 {
                if self.inertia_check == InertiaCheck::Strict {
                    return Err(ModelBuildError::MasslessSubtree {
                        joint: j.name.clone(),
                    });
                }
                model.warnings.push(ModelWarning::MasslessSubtree {
                    joint: j.name.clone(),
                });
            }
        }
        Ok(model)
    }

    /// The inertia of a link as the model will use it, per the [`InertiaCheck`] level: hard
    /// errors always fail; an inconsistency fails (`Strict`), is kept with a warning (`Warn`,
    /// and rotational inertia without mass under `Regularise`) or is regularised.
    fn accepted_inertia(
        &self,
        link: &str,
        inertia: &Inertia,
        warnings: &mut Vec<ModelWarning>,
    ) -> Result<Inertia, ModelBuildError> {
        let Some(problem) = check_inertia(link, inertia)? else {
            return Ok(*inertia);
        };
        let reason = problem.to_string();
        match (self.inertia_check, problem) {
            (InertiaCheck::Strict, _) => Err(ModelBuildError::InvalidInertia {
                link: link.to_string(),
                reason,
            }),
            (InertiaCheck::Warn, _)
            | (InertiaCheck::Regularise { .. }, Inconsistency::RotationWithoutMass) => {
                warnings.push(ModelWarning::InconsistentInertia {
                    link: link.to_string(),
                    reason,
                });
                Ok(*inertia)
            }
            (InertiaCheck::Regularise { epsilon }, _) => {
                let mut fixed = *inertia;
                fixed.inertia += Matrix3::identity() * epsilon;
                if let Some(still) = check_inertia(link, &fixed)? {
                    return Err(ModelBuildError::InvalidInertia {
                        link: link.to_string(),
                        reason: format!(
                            "{reason}, and still after adding {}·I ({still}): use a larger epsilon",
                            num(epsilon)
                        ),
                    });
                }
                warnings.push(ModelWarning::RegularisedInertia {
                    link: link.to_string(),
                    reason,
                    epsilon,
                });
                Ok(fixed)
            }
        }
    }

    fn attach_collisions(&self, model: &mut Model, link: usize, parent: Option<usize>, x: &Se3) {
        for (name, placement, shape) in &self.links[link].collisions {
            model.geometries.push(Geometry {
                name: name.clone(),
                link: self.links[link].name.clone(),
                parent,
                placement: x.compose(placement),
                shape: *shape,
            });
        }
    }
}

/// Checks a joint's data before it is used: a finite origin within [`MAX_OFFSET`] of the parent
/// frame, a finite non-zero axis, ordered limits and a finite lock value.
fn check_joint(j: &JointSpec) -> Result<(), ModelBuildError> {
    let bad = |reason: String| {
        Err(ModelBuildError::InvalidJoint {
            joint: j.name.clone(),
            reason,
        })
    };
    let o = &j.origin;
    if !o.r.iter().chain(o.t.iter()).all(|x| x.is_finite()) {
        return bad(format!("origin is not finite (offset {})", vec3(&o.t)));
    }
    if o.t.norm() > MAX_OFFSET {
        return bad(format!(
            "origin offset {} is farther than {} m (MAX_OFFSET) from the parent link frame",
            vec3(&o.t),
            num(MAX_OFFSET)
        ));
    }
    if j.kind != JointSpecKind::Fixed {
        let n = j.axis.norm();
        if !n.is_finite() || n < 1e-12 {
            return bad(format!("axis {} is zero or not finite", vec3(&j.axis)));
        }
        if j.kind != JointSpecKind::Continuous && j.limits.lower > j.limits.upper {
            return bad(format!(
                "lower limit {} > upper limit {}",
                j.limits.lower, j.limits.upper
            ));
        }
    }
    if let Some(v) = j.locked_at.filter(|v| !v.is_finite()) {
        return bad(format!("locked at {v}, which is not finite"));
    }
    check_armature(&j.name, j.armature)?;
    if j.kind == JointSpecKind::Fixed && j.armature != 0.0 {
        return bad(format!(
            "armature {} on a fixed joint (it has no motion to resist)",
            num(j.armature)
        ));
    }
    Ok(())
}

/// An armature is finite and ≥ 0.
pub(super) fn check_armature(joint: &str, armature: f64) -> Result<(), ModelBuildError> {
    if armature.is_finite() && armature >= 0.0 {
        Ok(())
    } else {
        Err(ModelBuildError::InvalidArmature {
            joint: joint.to_string(),
            value: armature,
        })
    }
}

/// How a finite, bounded link inertia fails to be physically consistent.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Inconsistency {
    /// Rotational inertia with a negative eigenvalue.
    NotPositive([f64; 3]),
    /// Principal moments violating the triangle inequality.
    Triangle([f64; 3]),
    /// Zero mass with a non-zero rotational inertia.
    RotationWithoutMass,
}

impl std::fmt::Display for Inconsistency {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Inconsistency::NotPositive([a, b, c]) => write!(
                f,
                "inertia tensor is not positive definite (eigenvalues {a:.3e}, {b:.3e}, {c:.3e})"
            ),
            Inconsistency::Triangle([a, b, c]) => write!(
                f,
                "principal moments {a:.3e}, {b:.3e}, {c:.3e} violate the triangle inequality"
            ),
            Inconsistency::RotationWithoutMass => {
                write!(f, "zero mass with a non-zero rotational inertia")
            }
        }
    }
}

/// Checks a link inertia: an error if it is not finite, has a negative mass or one above
/// [`MAX_LINK_MASS`], a centre of mass farther than [`MAX_OFFSET`] from the link frame, an
/// entry above [`MAX_LINK_INERTIA`] or an asymmetric tensor; `Some` inconsistency if the
/// rotational inertia is not positive semi-definite, violates the triangle inequality, or is
/// non-zero without mass; `None` if it is physical.
fn check_inertia(link: &str, i: &Inertia) -> Result<Option<Inconsistency>, ModelBuildError> {
    let bad = |reason: String| {
        Err(ModelBuildError::InvalidInertia {
            link: link.to_string(),
            reason,
        })
    };
    if !i.mass.is_finite() || i.mass < 0.0 {
        return bad(format!("mass {} is negative or not finite", num(i.mass)));
    }
    if !i.com.iter().chain(i.inertia.iter()).all(|x| x.is_finite()) {
        return bad("centre of mass or inertia tensor is not finite".into());
    }
    if i.mass > MAX_LINK_MASS {
        return bad(format!(
            "mass {} kg is above the bound of {} kg (MAX_LINK_MASS)",
            num(i.mass),
            num(MAX_LINK_MASS)
        ));
    }
    if i.com.norm() > MAX_OFFSET {
        return bad(format!(
            "centre of mass {} is farther than {} m (MAX_OFFSET) from the link frame",
            vec3(&i.com),
            num(MAX_OFFSET)
        ));
    }
    let m: Matrix3<f64> = i.inertia;
    let largest = m.abs().max();
    if largest > MAX_LINK_INERTIA {
        return bad(format!(
            "inertia tensor entry of magnitude {} kg m² is above the bound of {} kg m² (MAX_LINK_INERTIA)",
            num(largest),
            num(MAX_LINK_INERTIA)
        ));
    }
    let scale = largest.max(1e-300);
    if (m - m.transpose()).abs().max() > 1e-9 * scale {
        return bad("inertia tensor is not symmetric".into());
    }
    if i.mass == 0.0 {
        return Ok((largest > 0.0).then_some(Inconsistency::RotationWithoutMass));
    }
    let eig = SymmetricEigen::new(m).eigenvalues;
    let (a, b, c) = (eig[0], eig[1], eig[2]);
    let tol = 1e-12 * scale;
    if eig.iter().any(|&e| e < -tol) {
        return Ok(Some(Inconsistency::NotPositive([a, b, c])));
    }
    if a + b < c - tol || a + c < b - tol || b + c < a - tol {
        return Ok(Some(Inconsistency::Triangle([a, b, c])));
    }
    Ok(None)
}

/// `x` for a message: plain when moderate, in exponent form when huge or tiny (`1e308`, not 309
/// digits).
pub(super) fn num(x: f64) -> String {
    if x != 0.0 && x.is_finite() && !(1e-4..1e6).contains(&x.abs()) {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}

/// A vector for a message: `(x, y, z)` with [`num`] entries.
fn vec3(v: &Vector3<f64>) -> String {
    format!("({}, {}, {})", num(v.x), num(v.y), num(v.z))
}

/// Convenience: inertia tensor from URDF's six entries.
pub fn inertia_tensor(ixx: f64, ixy: f64, ixz: f64, iyy: f64, iyz: f64, izz: f64) -> Matrix3<f64> {
    Matrix3::new(ixx, ixy, ixz, ixy, iyy, iyz, ixz, iyz, izz)
}
