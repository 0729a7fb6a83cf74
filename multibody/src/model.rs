//! The immutable kinematic tree ([`Model`]) and the URDF-like [`ModelBuilder`] that makes it.
//!
//! A model has one degree of freedom per joint (revolute or prismatic), so `nq = nv = njoints`,
//! and the configuration entry of joint `i` is `q[i]`. Joints are numbered depth-first from the
//! root, so a joint's parent always has a smaller index and the subtree of joint `i` is the index
//! range `i..subtree_end[i]`. Fixed joints are merged into their parent body; their child links
//! stay available as named [`Frame`]s.

use crate::error::ModelBuildError;
use crate::spatial::{axis_rotation, axis_rotation_sc, Inertia, OriginInertia, Se3};
use crate::structure::AlignedRevolute;
use crate::warning::ModelWarning;
use nalgebra::{Matrix3, SymmetricEigen, Vector3};

/// Largest link mass a model accepts [kg]. Robot links weigh grams to a few tonnes; a larger
/// value is a typo or a unit mistake, and the dynamics would turn it into overflow (`1e308 kg`
/// times an acceleration is ∞) rather than into an error.
pub const MAX_LINK_MASS: f64 = 1e6;

/// Largest magnitude of an entry of a link's rotational inertia a model accepts [kg m²]. A
/// one-tonne link 2 m long has about 3e2 kg m², so larger entries are mistakes; same reason as
/// [`MAX_LINK_MASS`].
pub const MAX_LINK_INERTIA: f64 = 1e6;

/// Largest distance a model accepts between a link frame and its centre of mass, and between a
/// joint's parent frame and the joint origin [m]. No robot is a kilometre long; such a length
/// is a unit mistake (mm read as m) or a typo, and squared in the inertias it loses precision.
pub const MAX_OFFSET: f64 = 1e3;

/// How [`ModelBuilder::build`] treats a link inertia that is finite and within the magnitude
/// bounds but not physically consistent: not positive semi-definite, principal moments
/// violating the triangle inequality, or rotational inertia without mass. (Non-finite values,
/// negative masses, magnitudes above [`MAX_LINK_MASS`], [`MAX_LINK_INERTIA`] or
/// [`MAX_OFFSET`] and asymmetric tensors are errors at every level.)
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum InertiaCheck {
    /// Such an inertia is an error ([`ModelBuildError::InvalidInertia`]), and so is a movable joint
    /// that moves no inertia and has no armature ([`ModelBuildError::MasslessSubtree`]).
    Strict,
    /// The default, as Pinocchio: the model loads and each offending link is a
    /// [`ModelWarning::InconsistentInertia`]; a massless moving subtree is a
    /// [`ModelWarning::MasslessSubtree`].
    #[default]
    Warn,
    /// As `Warn`, but a non-positive-definite or triangle-violating rotational inertia gets
    /// `epsilon · I` added (a [`ModelWarning::RegularisedInertia`]); if that is not enough to
    /// make it consistent the build fails with [`ModelBuildError::InvalidInertia`]. `epsilon` must be
    /// finite and > 0 [kg m²].
    Regularise {
        /// The ε added to the diagonal of the rotational inertia [kg m²].
        epsilon: f64,
    },
}

/// Kind of a movable joint.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JointType {
    /// Rotation about `axis` (URDF `revolute` or `continuous`).
    Revolute,
    /// Translation along `axis`.
    Prismatic,
}

/// Position, velocity and effort limits of a joint (±∞ where none is given).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointLimits {
    /// Lower position limit [rad or m].
    pub lower: f64,
    /// Upper position limit [rad or m].
    pub upper: f64,
    /// Velocity limit (absolute value) [rad/s or m/s].
    pub velocity: f64,
    /// Effort limit (absolute value) [N m or N].
    pub effort: f64,
}

impl Default for JointLimits {
    fn default() -> Self {
        Self {
            lower: f64::NEG_INFINITY,
            upper: f64::INFINITY,
            velocity: f64::INFINITY,
            effort: f64::INFINITY,
        }
    }
}

/// A movable joint of the tree together with the rigid body it carries.
#[derive(Clone, Debug, PartialEq)]
pub struct Joint {
    /// Joint name (from URDF or the builder).
    pub name: String,
    /// Name of the child link whose frame is this joint's frame.
    pub link: String,
    /// Parent joint, `None` for the fixed base (universe).
    pub parent: Option<usize>,
    /// Revolute or prismatic.
    pub kind: JointType,
    /// `true` for a URDF `continuous` joint (revolute without position limits).
    pub continuous: bool,
    /// Unit axis in the joint frame.
    pub axis: Vector3<f64>,
    /// Joint frame in the parent joint frame at `q = 0`.
    pub placement: Se3,
    /// Inertia of the body moved by this joint (fixed children merged), in the joint frame.
    pub inertia: Inertia,
    /// Limits.
    pub limits: JointLimits,
}

impl Joint {
    /// Placement of the joint frame in the parent joint frame at configuration `qi`.
    #[inline]
    pub fn transform(&self, qi: f64) -> Se3 {
        let (s, c) = match self.kind {
            JointType::Revolute => qi.sin_cos(),
            JointType::Prismatic => (0.0, 1.0),
        };
        self.transform_sc(qi, s, c)
    }

    /// [`transform`](Self::transform) given `(sin qi, cos qi)` of a revolute joint (ignored for
    /// a prismatic one), so that one `sin_cos` per call serves several passes.
    #[inline]
    pub(crate) fn transform_sc(&self, qi: f64, s: f64, c: f64) -> Se3 {
        match self.kind {
            JointType::Revolute => {
                let p = &self.placement.r;
                let a = &self.axis;
                // axis-aligned axes (the common case): rotate two columns of the placement
                let r = if a.x == 0.0 && a.y == 0.0 {
                    let (c0, c1) = (p.column(0), p.column(1));
                    let s = s * a.z;
                    Matrix3::from_columns(&[
                        c0 * c + c1 * s,
                        c1 * c - c0 * s,
                        p.column(2).into_owned(),
                    ])
                } else if a.y == 0.0 && a.z == 0.0 {
                    let (c1, c2) = (p.column(1), p.column(2));
                    let s = s * a.x;
                    Matrix3::from_columns(&[
                        p.column(0).into_owned(),
                        c1 * c + c2 * s,
                        c2 * c - c1 * s,
                    ])
                } else if a.x == 0.0 && a.z == 0.0 {
                    let (c0, c2) = (p.column(0), p.column(2));
                    let s = s * a.y;
                    Matrix3::from_columns(&[
                        c0 * c - c2 * s,
                        p.column(1).into_owned(),
                        c2 * c + c0 * s,
                    ])
                } else {
                    p * axis_rotation_sc(a, s, c)
                };
                Se3 {
                    r,
                    t: self.placement.t,
                }
            }
            JointType::Prismatic => Se3 {
                r: self.placement.r,
                t: self.placement.t + self.placement.r * (self.axis * qi),
            },
        }
    }
}

/// What a frame stands for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FrameKind {
    /// A URDF link (the link frame).
    Link,
    /// The frame of a movable joint.
    Joint,
    /// The frame of a fixed (merged) joint.
    FixedJoint,
}

/// A named frame rigidly attached to a joint (or to the fixed base).
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    /// Frame name (link or joint name).
    pub name: String,
    /// Supporting joint, `None` for the fixed base.
    pub parent: Option<usize>,
    /// Placement in the supporting joint frame.
    pub placement: Se3,
    /// What this frame stands for.
    pub kind: FrameKind,
}

/// Collision primitive, centred at its placement. Capsules and cylinders are aligned with the
/// local z axis, as in URDF.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Shape {
    /// Ball.
    Sphere {
        /// Radius [m].
        radius: f64,
    },
    /// Box.
    Box {
        /// Half side lengths [m].
        half_extents: Vector3<f64>,
    },
    /// Segment from `-half_length z` to `+half_length z` swept by a ball.
    Capsule {
        /// Radius [m].
        radius: f64,
        /// Half of the segment length (between the two sphere centres) [m].
        half_length: f64,
    },
    /// Solid cylinder along z.
    Cylinder {
        /// Radius [m].
        radius: f64,
        /// Half height [m].
        half_length: f64,
    },
}

impl Shape {
    /// Positive, finite sizes (a capsule's half length may be 0: a ball).
    pub fn check(&self) -> Result<(), String> {
        let ok = |x: f64| x.is_finite() && x > 0.0;
        let good = match *self {
            Shape::Sphere { radius } => ok(radius),
            Shape::Box { half_extents } => half_extents.iter().all(|&x| ok(x)),
            Shape::Capsule {
                radius,
                half_length,
            } => ok(radius) && half_length.is_finite() && half_length >= 0.0,
            Shape::Cylinder {
                radius,
                half_length,
            } => ok(radius) && ok(half_length),
        };
        if good {
            Ok(())
        } else {
            Err(format!("non-positive or non-finite size in {self:?}"))
        }
    }
}

/// A collision primitive attached to a robot body.
#[derive(Clone, Debug, PartialEq)]
pub struct Geometry {
    /// Name (URDF `<collision name>` or generated `LINK_collision_K`).
    pub name: String,
    /// Link it came from.
    pub link: String,
    /// Supporting joint, `None` for the fixed base.
    pub parent: Option<usize>,
    /// Placement in the supporting joint frame.
    pub placement: Se3,
    /// The primitive.
    pub shape: Shape,
}

/// Immutable description of a fixed-base kinematic tree: joints with their bodies, frames,
/// collision primitives, gravity, and the warnings collected while building it.
#[derive(Clone, Debug, PartialEq)]
pub struct Model {
    /// Robot name.
    pub(crate) name: String,
    /// Name of the root link (the fixed base).
    pub(crate) root_link: String,
    /// Movable joints in depth-first order (parent index < child index).
    pub(crate) joints: Vec<Joint>,
    /// `subtree_end[i]`: joint `i`'s subtree is `i..subtree_end[i]`.
    pub(crate) subtree_end: Vec<usize>,
    /// Named frames: every link, every movable and fixed joint.
    pub(crate) frames: Vec<Frame>,
    /// Collision primitives of the robot.
    pub(crate) geometries: Vec<Geometry>,
    /// Gravity in the world frame, (0, 0, −9.81) by default.
    pub(crate) gravity: Vector3<f64>,
    /// Things that were read but could not be used as given (meshes, mimic tags,
    /// inconsistent inertias, massless subtrees, ...), one typed warning per element.
    pub(crate) warnings: Vec<ModelWarning>,
    /// Reflected rotor inertia of each joint (`nv` entries, ≥ 0), added to the diagonal of the
    /// mass matrix; set with [`set_armature`](Self::set_armature).
    armature: Vec<f64>,
    /// Per joint, the axis-aligned revolute structure the recursions exploit (`None`: general
    /// path); see [`crate::structure`].
    pub(crate) aligned: Vec<Option<AlignedRevolute>>,
    /// Per joint, its body inertia about the joint origin in joint axes: constant, so the
    /// local-frame recursions never rebuild it.
    pub(crate) body: Vec<OriginInertia>,
    /// Per joint, whether it has a child other than the next joint (a branch of the tree):
    /// only those accumulate children's quantities in memory; the backward passes carry the
    /// next joint's contribution in a local.
    pub(crate) side_child: Vec<bool>,
    /// Every joint's parent is the joint before it (a serial chain from the root): then every
    /// pair of joints is related and the CRBA writes all of M.
    pub(crate) serial: bool,
}

impl Model {
    /// Robot name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Name of the root link (the fixed base).
    pub fn root_link(&self) -> &str {
        &self.root_link
    }

    /// Movable joints in depth-first order (a joint's parent comes before it).
    pub fn joints(&self) -> &[Joint] {
        &self.joints
    }

    /// `subtree_end()[i]`: joint `i`'s subtree is the joints `i..subtree_end()[i]`.
    pub fn subtree_end(&self) -> &[usize] {
        &self.subtree_end
    }

    /// Named frames: every link, every movable and fixed joint, and those added with
    /// [`add_frame`](Self::add_frame).
    pub fn frames(&self) -> &[Frame] {
        &self.frames
    }

    /// Collision primitives of the robot.
    pub fn geometries(&self) -> &[Geometry] {
        &self.geometries
    }

    /// Gravity in the world frame, (0, 0, −9.81) by default.
    pub fn gravity(&self) -> Vector3<f64> {
        self.gravity
    }

    /// Sets gravity in the world frame (each component finite). On an error the model is
    /// unchanged. The [`Data`](crate::Data) does not depend on it.
    pub fn set_gravity(&mut self, gravity: impl Into<Vector3<f64>>) -> Result<(), ModelBuildError> {
        let g: Vector3<f64> = gravity.into();
        if let Some(x) = g.iter().find(|x| !x.is_finite()) {
            return Err(ModelBuildError::InvalidOption {
                option: "gravity",
                reason: format!("component {} is not finite", num(*x)),
            });
        }
        self.gravity = g;
        Ok(())
    }

    /// Things that were read but could not be used as given (meshes, mimic tags, inconsistent
    /// inertias, massless subtrees, ...), one typed warning per element.
    pub fn warnings(&self) -> &[ModelWarning] {
        &self.warnings
    }

    /// Scales the mass and the rotational inertia (about the CoM) of the body carried by joint
    /// `joint` (an index into [`joints`](Self::joints)) by `factor`, finite and > 0; the CoM
    /// stays where it is. A positive scale keeps a physical inertia physical and a massless
    /// body massless, so every check made at build time still holds. On an error the model is
    /// unchanged.
    pub fn scale_body_inertia(&mut self, joint: usize, factor: f64) -> Result<(), ModelBuildError> {
        let nv = self.nv();
        let j = self
            .joints
            .get_mut(joint)
            .ok_or_else(|| ModelBuildError::UnknownName {
                kind: "joint",
                name: format!("#{joint} (the model has {nv})"),
            })?;
        if !(factor.is_finite() && factor > 0.0) {
            return Err(ModelBuildError::InvalidOption {
                option: "body inertia scale",
                reason: format!("joint '{}': {} must be finite and > 0", j.name, num(factor)),
            });
        }
        j.inertia.mass *= factor;
        j.inertia.inertia *= factor;
        self.refresh_structure();
        Ok(())
    }

    /// Recomputes the per-joint caches ([`aligned`](Self::aligned), [`body`](Self::body)) from
    /// the joints; called whenever a joint changes.
    fn refresh_structure(&mut self) {
        self.aligned = self.joints.iter().map(AlignedRevolute::detect).collect();
        self.body = self
            .joints
            .iter()
            .map(|j| OriginInertia::from_placed(&j.inertia, &Se3::identity()))
            .collect();
        self.side_child = vec![false; self.joints.len()];
        for (i, j) in self.joints.iter().enumerate() {
            if let Some(p) = j.parent.filter(|&p| p + 1 != i) {
                self.side_child[p] = true;
            }
        }
        self.serial = (self.joints.iter().enumerate()).all(|(i, j)| j.parent == i.checked_sub(1));
    }

    /// Dimension of the configuration (= number of joints).
    pub fn nq(&self) -> usize {
        self.joints.len()
    }

    /// Dimension of the velocity (= `nq`: no free-flyer joints).
    pub fn nv(&self) -> usize {
        self.joints.len()
    }

    /// Armature (reflected rotor inertia, kg m² or kg) of each joint, `nv` entries. It is added
    /// to the diagonal of the mass matrix, so it enters CRBA, RNEA (`τ += armature ∘ q̈`), ABA,
    /// M⁻¹, their derivatives and the kinetic energy, as Pinocchio's `model.armature` does.
    pub fn armature(&self) -> &[f64] {
        &self.armature
    }

    /// Sets the armature of every joint (`nv` entries, in joint order; each finite and ≥ 0).
    /// On an error the model is unchanged. Create the [`Data`](crate::Data) before or after:
    /// it does not depend on the armature.
    pub fn set_armature(&mut self, armature: &[f64]) -> Result<(), ModelBuildError> {
        if armature.len() != self.nv() {
            return Err(ModelBuildError::ArmatureLength {
                expected: self.nv(),
                got: armature.len(),
            });
        }
        for (j, &a) in self.joints.iter().zip(armature) {
            check_armature(&j.name, a)?;
        }
        self.armature.copy_from_slice(armature);
        Ok(())
    }

    /// Sets the armature of the movable joint named `joint` (finite and ≥ 0).
    pub fn set_joint_armature(
        &mut self,
        joint: &str,
        armature: f64,
    ) -> Result<(), ModelBuildError> {
        let i = self
            .joint_id(joint)
            .ok_or_else(|| ModelBuildError::UnknownName {
                kind: "joint",
                name: joint.to_string(),
            })?;
        check_armature(joint, armature)?;
        self.armature[i] = armature;
        Ok(())
    }

    /// Index of the joint named `name`.
    pub fn joint_id(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }

    /// Index of the first frame named `name`. Joints and links share the frame namespace; a
    /// movable joint's frame comes before its child link's, so where a joint and a link have
    /// the same name this is the joint's: use [`link_frame_id`](Self::link_frame_id) for the
    /// link.
    pub fn frame_id(&self, name: &str) -> Option<usize> {
        self.frames.iter().position(|f| f.name == name)
    }

    /// Index of the frame of the link named `name` ([`FrameKind::Link`]).
    pub fn link_frame_id(&self, name: &str) -> Option<usize> {
        self.frames
            .iter()
            .position(|f| f.kind == FrameKind::Link && f.name == name)
    }

    /// Index of the frame named `name`, or a typed error naming it.
    pub fn require_frame(&self, name: &str) -> Result<usize, ModelBuildError> {
        self.frame_id(name)
            .ok_or_else(|| ModelBuildError::UnknownName {
                kind: "frame",
                name: name.to_string(),
            })
    }

    /// Adds a frame rigidly attached to an existing frame (e.g. a contact or tool frame at an
    /// offset from a link), placed at `placement` relative to `parent_frame`. Returns its
    /// index. Create the [`Data`](crate::Data) after adding frames.
    pub fn add_frame(
        &mut self,
        name: &str,
        parent_frame: usize,
        placement: Se3,
    ) -> Result<usize, ModelBuildError> {
        let parent = self
            .frames
            .get(parent_frame)
            .ok_or_else(|| ModelBuildError::UnknownName {
                kind: "frame",
                name: format!("#{parent_frame}"),
            })?;
        if self.frames.iter().any(|f| f.name == name) {
            return Err(ModelBuildError::DuplicateName {
                kind: "frame",
                name: name.to_string(),
            });
        }
        let frame = Frame {
            name: name.to_string(),
            parent: parent.parent,
            placement: parent.placement.compose(&placement),
            kind: FrameKind::FixedJoint,
        };
        self.frames.push(frame);
        Ok(self.frames.len() - 1)
    }

    /// `true` if joint `anc` is `j` or one of its ancestors.
    #[inline]
    pub fn is_ancestor(&self, anc: usize, j: usize) -> bool {
        anc <= j && j < self.subtree_end[anc]
    }

    /// Lower position limits as a vector.
    pub fn lower_limits(&self) -> Vec<f64> {
        self.joints.iter().map(|j| j.limits.lower).collect()
    }

    /// Upper position limits as a vector.
    pub fn upper_limits(&self) -> Vec<f64> {
        self.joints.iter().map(|j| j.limits.upper).collect()
    }

    /// Velocity limits as a vector.
    pub fn velocity_limits(&self) -> Vec<f64> {
        self.joints.iter().map(|j| j.limits.velocity).collect()
    }

    /// Effort limits as a vector.
    pub fn effort_limits(&self) -> Vec<f64> {
        self.joints.iter().map(|j| j.limits.effort).collect()
    }

    /// Total mass of the moving bodies (the fixed base excluded).
    pub fn total_mass(&self) -> f64 {
        self.joints.iter().map(|j| j.inertia.mass).sum()
    }
}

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
fn check_armature(joint: &str, armature: f64) -> Result<(), ModelBuildError> {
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
fn num(x: f64) -> String {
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axis_aligned_transforms_match_rodrigues() {
        let placement = Se3::exp6(&crate::spatial::Vec6::new(0.1, -0.2, 0.3, 0.4, -0.5, 0.6));
        for axis in [
            Vector3::x(),
            Vector3::y(),
            Vector3::z(),
            -Vector3::x(),
            -Vector3::y(),
            -Vector3::z(),
            Vector3::new(0.6, 0.0, 0.8),
        ] {
            let j = Joint {
                name: "j".into(),
                link: "l".into(),
                parent: None,
                kind: JointType::Revolute,
                continuous: false,
                axis,
                placement,
                inertia: Inertia::zero(),
                limits: JointLimits::default(),
            };
            for q in [-2.0, 0.3, 1.7] {
                let expect = placement.r * axis_rotation(&axis, q);
                assert!(
                    (j.transform(q).r - expect).abs().max() < 1e-15,
                    "axis {axis:?}"
                );
            }
        }
    }
}
