//! Signed distances between the robot's collision primitives and obstacles (or other robot
//! primitives), with witness points, normals and the 1×nv distance Jacobian of paper (13):
//! `∂d/∂q = n̂ᵀ (J_A(p_A) − J_B(p_B))`, where `n̂` points from B to A, `J_A` is the linear
//! Jacobian of the robot point `p_A`, and `J_B = 0` for an obstacle (it is not attached to the
//! robot; a moving obstacle's pose is set by [`CollisionSet::set_obstacle_pose`]).
//!
//! Pairs involving a sphere or a capsule are computed in closed form (segment–segment closest
//! points; the exact signed distance of a box or cylinder minimised along a capsule's segment);
//! box/cylinder against box/cylinder goes through parry3d (`parry3d-f64` 0.25, the last parry on
//! nalgebra 0.34: placements are passed in f64 without conversion to glam types; its GJK/EPA
//! results are accurate to about 1e-8 m, which is why the common pairs avoid it).

use crate::data::Data;
use crate::error::InputError;
use crate::kinematics::joint_placement;
use crate::model::{Model, Shape};
use crate::spatial::{vec6, Se3, Vec6};
use nalgebra::{DMatrix, Isometry3, Rotation3, Translation3, UnitQuaternion, Vector3};
use parry3d_f64::shape as ps;

/// Separation up to which parry reports closest points (m; beyond any robot workspace).
const PARRY_PREDICTION: f64 = 1.0e3;

/// An obstacle in the world: a primitive at a world pose (updated in place if it moves).
#[derive(Clone, Debug, PartialEq)]
pub struct Obstacle {
    /// Name (for reports).
    pub name: String,
    /// Primitive.
    pub shape: Shape,
    /// World pose of the primitive.
    pub pose: Se3,
}

/// Sizes its shape can have and a finite pose: the distance kernels assume both.
fn check_obstacle(o: &Obstacle) -> Result<(), InputError> {
    let invalid = |reason: String| InputError::InvalidObstacle {
        name: o.name.clone(),
        reason,
    };
    o.shape.check().map_err(invalid)?;
    let finite = o
        .pose
        .t
        .iter()
        .chain(o.pose.r.iter())
        .all(|v| v.is_finite());
    if !finite {
        return Err(invalid("the pose is not finite".into()));
    }
    Ok(())
}

/// The second member of a collision pair.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PairTarget {
    /// An obstacle index in [`CollisionSet::obstacles`] (`J_B = 0`).
    Obstacle(usize),
    /// Another robot geometry index in [`Model::geometries`] (self-collision, `J_B ≠ 0`).
    Geometry(usize),
}

/// A pair whose distance is computed: robot geometry A against a target B.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct CollisionPair {
    /// Robot geometry index (A) in [`Model::geometries`].
    pub geometry: usize,
    /// The other member (B).
    pub target: PairTarget,
}

/// Result for one pair (world frame).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct DistanceResult {
    /// Signed distance (m; negative when penetrating).
    pub distance: f64,
    /// Witness point on A.
    pub point_a: Vector3<f64>,
    /// Witness point on B.
    pub point_b: Vector3<f64>,
    /// Unit normal from B to A (`d = n̂ᵀ (p_A − p_B)`).
    pub normal: Vector3<f64>,
}

/// Obstacles, the pairs to evaluate, and the outputs: one [`DistanceResult`] per pair and the
/// `npairs × nv` distance Jacobian (row `k` belongs to pair `k`). Preallocated; evaluation
/// allocates nothing.
#[derive(Clone, Debug)]
pub struct CollisionSet {
    /// The obstacles.
    pub obstacles: Vec<Obstacle>,
    /// The pairs, evaluated in this order.
    pub pairs: Vec<CollisionPair>,
    /// Per-pair results of the last [`compute_distances`].
    pub results: Vec<DistanceResult>,
    /// Distance Jacobian (`npairs × nv`) of the last [`compute_distances`].
    pub jacobian: DMatrix<f64>,
    ngeom: usize,
    nv: usize,
}

impl CollisionSet {
    /// An empty set for `model` (no obstacles, no pairs).
    pub fn new(model: &Model) -> Self {
        Self {
            obstacles: Vec::new(),
            pairs: Vec::new(),
            results: Vec::new(),
            jacobian: DMatrix::zeros(0, model.nv()),
            ngeom: model.geometries.len(),
            nv: model.nv(),
        }
    }

    fn resize(&mut self) {
        self.results
            .resize(self.pairs.len(), DistanceResult::default());
        self.jacobian = DMatrix::zeros(self.pairs.len(), self.nv);
    }

    /// Adds an obstacle and a pair with every robot geometry; returns the obstacle index.
    pub fn add_obstacle(&mut self, obstacle: Obstacle) -> Result<usize, InputError> {
        check_obstacle(&obstacle)?;
        let k = self.obstacles.len();
        self.obstacles.push(obstacle);
        for g in 0..self.ngeom {
            self.pairs.push(CollisionPair {
                geometry: g,
                target: PairTarget::Obstacle(k),
            });
        }
        self.resize();
        Ok(k)
    }

    /// Adds an obstacle without pairs (add them with [`add_pair`](Self::add_pair)).
    pub fn add_obstacle_only(&mut self, obstacle: Obstacle) -> Result<usize, InputError> {
        check_obstacle(&obstacle)?;
        self.obstacles.push(obstacle);
        Ok(self.obstacles.len() - 1)
    }

    /// Adds one pair (checked).
    pub fn add_pair(&mut self, pair: CollisionPair) -> Result<(), InputError> {
        if pair.geometry >= self.ngeom {
            return Err(InputError::Index {
                what: "geometry",
                index: pair.geometry,
                len: self.ngeom,
            });
        }
        match pair.target {
            PairTarget::Obstacle(o) if o >= self.obstacles.len() => {
                return Err(InputError::Index {
                    what: "obstacle",
                    index: o,
                    len: self.obstacles.len(),
                })
            }
            PairTarget::Geometry(g) if g >= self.ngeom => {
                return Err(InputError::Index {
                    what: "geometry",
                    index: g,
                    len: self.ngeom,
                })
            }
            _ => {}
        }
        self.pairs.push(pair);
        self.resize();
        Ok(())
    }

    /// Adds self-collision pairs between geometries of different bodies, except pairs on the
    /// same or adjacent (parent–child) joints and the link-name pairs listed in `allowed`
    /// (pairs allowed to touch, e.g. from an SRDF). Returns the number of pairs added.
    pub fn add_self_collision_pairs(&mut self, model: &Model, allowed: &[(&str, &str)]) -> usize {
        let gs = &model.geometries;
        let mut added = 0;
        for a in 0..gs.len() {
            for b in (a + 1)..gs.len() {
                let (ja, jb) = (gs[a].parent, gs[b].parent);
                let parent_of = |j: Option<usize>| j.and_then(|j| model.joints[j].parent);
                let adjacent = ja == jb || parent_of(ja) == jb || parent_of(jb) == ja;
                let listed = allowed.iter().any(|&(x, y)| {
                    (x == gs[a].link && y == gs[b].link) || (y == gs[a].link && x == gs[b].link)
                });
                if !adjacent && !listed {
                    self.pairs.push(CollisionPair {
                        geometry: a,
                        target: PairTarget::Geometry(b),
                    });
                    added += 1;
                }
            }
        }
        self.resize();
        added
    }

    /// Moves an obstacle.
    pub fn set_obstacle_pose(&mut self, obstacle: usize, pose: Se3) -> Result<(), InputError> {
        let len = self.obstacles.len();
        let o = self.obstacles.get_mut(obstacle).ok_or(InputError::Index {
            what: "obstacle",
            index: obstacle,
            len,
        })?;
        if !pose.t.iter().chain(pose.r.iter()).all(|v| v.is_finite()) {
            return Err(InputError::InvalidObstacle {
                name: o.name.clone(),
                reason: "the pose is not finite".into(),
            });
        }
        o.pose = pose;
        Ok(())
    }

    /// Smallest distance over all pairs of the last evaluation (∞ without pairs).
    pub fn min_distance(&self) -> f64 {
        self.results
            .iter()
            .map(|r| r.distance)
            .fold(f64::INFINITY, f64::min)
    }
}

/// Segment (a, b) swept by a ball of `radius`, for the analytic fast path.
#[derive(Clone, Copy)]
struct Swept {
    a: Vector3<f64>,
    b: Vector3<f64>,
    radius: f64,
}

fn swept(shape: &Shape, pose: &Se3) -> Option<Swept> {
    match *shape {
        Shape::Sphere { radius } => Some(Swept {
            a: pose.t,
            b: pose.t,
            radius,
        }),
        Shape::Capsule {
            radius,
            half_length,
        } => {
            let axis = pose.r.column(2) * half_length;
            Some(Swept {
                a: pose.t - axis,
                b: pose.t + axis,
                radius,
            })
        }
        _ => None,
    }
}

/// Closest points of segments [p1, q1] and [p2, q2] (clamped parametric minimisation).
fn closest_segment_segment(
    p1: &Vector3<f64>,
    q1: &Vector3<f64>,
    p2: &Vector3<f64>,
    q2: &Vector3<f64>,
) -> (Vector3<f64>, Vector3<f64>) {
    let d1 = q1 - p1;
    let d2 = q2 - p2;
    let r = p1 - p2;
    let a = d1.norm_squared();
    let e = d2.norm_squared();
    let f = d2.dot(&r);
    let eps = 1e-14;
    let (s, t);
    if a <= eps && e <= eps {
        return (*p1, *p2);
    }
    if a <= eps {
        s = 0.0;
        t = (f / e).clamp(0.0, 1.0);
    } else {
        let c = d1.dot(&r);
        if e <= eps {
            t = 0.0;
            s = (-c / a).clamp(0.0, 1.0);
        } else {
            let b = d1.dot(&d2);
            let denom = a * e - b * b;
            let mut s0 = if denom > eps * a * e {
                ((b * f - c * e) / denom).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let mut t0 = (b * s0 + f) / e;
            if t0 < 0.0 {
                t0 = 0.0;
                s0 = (-c / a).clamp(0.0, 1.0);
            } else if t0 > 1.0 {
                t0 = 1.0;
                s0 = ((b - c) / a).clamp(0.0, 1.0);
            }
            s = s0;
            t = t0;
        }
    }
    (p1 + d1 * s, p2 + d2 * t)
}

fn analytic(a: &Swept, b: &Swept) -> DistanceResult {
    let (pa, pb) = closest_segment_segment(&a.a, &a.b, &b.a, &b.b);
    let diff = pa - pb;
    let dist = diff.norm();
    let normal = if dist > 1e-12 {
        diff / dist
    } else {
        Vector3::z()
    };
    DistanceResult {
        distance: dist - a.radius - b.radius,
        point_a: pa - normal * a.radius,
        point_b: pb + normal * b.radius,
        normal,
    }
}

fn isometry(pose: &Se3) -> Isometry3<f64> {
    let rot = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(pose.r));
    Isometry3::from_parts(Translation3::from(pose.t), rot)
}

/// Runs `f` with the parry shape of `shape` and its world isometry (cylinders are y-aligned in
/// parry, so their pose is turned by +90° about x).
fn with_parry<R>(
    shape: &Shape,
    pose: &Se3,
    f: impl FnOnce(&dyn ps::Shape, &Isometry3<f64>) -> R,
) -> R {
    match *shape {
        Shape::Sphere { radius } => f(&ps::Ball::new(radius), &isometry(pose)),
        Shape::Box { half_extents } => f(&ps::Cuboid::new(half_extents), &isometry(pose)),
        Shape::Capsule {
            radius,
            half_length,
        } => f(&ps::Capsule::new_z(half_length, radius), &isometry(pose)),
        Shape::Cylinder {
            radius,
            half_length,
        } => {
            let turn = Se3::new(
                Rotation3::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2)
                    .into_inner(),
                Vector3::zeros(),
            );
            f(
                &ps::Cylinder::new(half_length, radius),
                &isometry(&pose.compose(&turn)),
            )
        }
    }
}

fn parry_distance(sa: &Shape, xa: &Se3, sb: &Shape, xb: &Se3) -> DistanceResult {
    let res = with_parry(sa, xa, |ga, ia| {
        with_parry(sb, xb, |gb, ib| {
            parry3d_f64::query::contact(ia, ga, ib, gb, PARRY_PREDICTION)
        })
    });
    match res {
        Ok(Some(c)) => DistanceResult {
            distance: c.dist,
            point_a: c.point1.coords,
            point_b: c.point2.coords,
            normal: -c.normal1.into_inner(),
        },
        // every pair of our convex primitives is supported by parry; keep a defined value anyway
        _ => DistanceResult {
            distance: f64::INFINITY,
            ..Default::default()
        },
    }
}

/// Signed distance from a point to a primitive: (distance, closest surface point, unit
/// outward direction from the shape towards the point). Exact for spheres, capsules, boxes and
/// cylinders; for a point inside, the nearest face is used.
fn point_sdf(shape: &Shape, pose: &Se3, p: &Vector3<f64>) -> (f64, Vector3<f64>, Vector3<f64>) {
    let l = pose.inverse().act_point(p);
    let (d, q, n) = match *shape {
        Shape::Sphere { radius } => {
            let r = l.norm();
            let n = if r > 1e-12 { l / r } else { Vector3::z() };
            (r - radius, n * radius, n)
        }
        Shape::Capsule {
            radius,
            half_length,
        } => {
            let c = Vector3::new(0.0, 0.0, l.z.clamp(-half_length, half_length));
            let v = l - c;
            let r = v.norm();
            let n = if r > 1e-12 { v / r } else { Vector3::x() };
            (r - radius, c + n * radius, n)
        }
        Shape::Box { half_extents: h } => {
            let q = Vector3::new(
                l.x.clamp(-h.x, h.x),
                l.y.clamp(-h.y, h.y),
                l.z.clamp(-h.z, h.z),
            );
            let v = l - q;
            let r = v.norm();
            if r > 1e-12 {
                (r, q, v / r)
            } else {
                // inside: nearest face
                let depth = h - l.abs();
                let i = depth.imin();
                let mut n = Vector3::zeros();
                n[i] = if l[i] >= 0.0 { 1.0 } else { -1.0 };
                let mut q = l;
                q[i] = n[i] * h[i];
                (-depth[i], q, n)
            }
        }
        Shape::Cylinder {
            radius,
            half_length,
        } => {
            let rho = (l.x * l.x + l.y * l.y).sqrt();
            let radial = if rho > 1e-12 {
                Vector3::new(l.x / rho, l.y / rho, 0.0)
            } else {
                Vector3::x()
            };
            let sz = if l.z >= 0.0 { 1.0 } else { -1.0 };
            let (dr, dz) = (rho - radius, l.z.abs() - half_length);
            if dr <= 0.0 && dz <= 0.0 {
                if -dr < -dz {
                    (
                        dr,
                        Vector3::new(radial.x * radius, radial.y * radius, l.z),
                        radial,
                    )
                } else {
                    (
                        dz,
                        Vector3::new(l.x, l.y, sz * half_length),
                        Vector3::new(0.0, 0.0, sz),
                    )
                }
            } else {
                let q = Vector3::new(
                    if dr > 0.0 { radial.x * radius } else { l.x },
                    if dr > 0.0 { radial.y * radius } else { l.y },
                    if dz > 0.0 { sz * half_length } else { l.z },
                );
                let v = l - q;
                let r = v.norm();
                (r, q, v / r)
            }
        }
    };
    (d, pose.act_point(&q), pose.r * n)
}

/// Distance from a swept ball (sphere/capsule) A to any primitive B, via the convex
/// point-SDF of B along A's segment (golden-section search; exact for a sphere).
fn swept_vs_shape(a: &Swept, sb: &Shape, xb: &Se3) -> DistanceResult {
    let f = |t: f64| point_sdf(sb, xb, &(a.a + (a.b - a.a) * t));
    let t = if (a.b - a.a).norm_squared() < 1e-24 {
        0.0
    } else {
        let g = 0.618_033_988_749_894_8;
        let (mut lo, mut hi) = (0.0f64, 1.0f64);
        let mut x1 = hi - g * (hi - lo);
        let mut x2 = lo + g * (hi - lo);
        let (mut f1, mut f2) = (f(x1).0, f(x2).0);
        for _ in 0..60 {
            if f1 <= f2 {
                hi = x2;
                x2 = x1;
                f2 = f1;
                x1 = hi - g * (hi - lo);
                f1 = f(x1).0;
            } else {
                lo = x1;
                x1 = x2;
                f1 = f2;
                x2 = lo + g * (hi - lo);
                f2 = f(x2).0;
            }
        }
        // the minimum may sit at an end of the segment
        let mid = 0.5 * (lo + hi);
        [0.0, mid, 1.0]
            .into_iter()
            .fold((mid, f(mid).0), |best, t| {
                let v = f(t).0;
                if v < best.1 {
                    (t, v)
                } else {
                    best
                }
            })
            .0
    };
    let c = a.a + (a.b - a.a) * t;
    let (d, q, out) = point_sdf(sb, xb, &c);
    // normal from B to A is the outward direction of B towards the segment point
    DistanceResult {
        distance: d - a.radius,
        point_a: c - out * a.radius,
        point_b: q,
        normal: out,
    }
}

fn flip(r: DistanceResult) -> DistanceResult {
    DistanceResult {
        distance: r.distance,
        point_a: r.point_b,
        point_b: r.point_a,
        normal: -r.normal,
    }
}

/// Distance between two placed primitives A and B. Exact closed forms for sphere/capsule
/// pairs and for a sphere or capsule against a box or cylinder (a penetrating capsule then
/// reports the depth of its deepest segment point); parry3d (GJK/EPA, accurate to about 1e-8 m)
/// for box/cylinder against box/cylinder.
pub fn shape_distance(sa: &Shape, xa: &Se3, sb: &Shape, xb: &Se3) -> DistanceResult {
    match (swept(sa, xa), swept(sb, xb)) {
        (Some(a), Some(b)) => analytic(&a, &b),
        (Some(a), None) => swept_vs_shape(&a, sb, xb),
        (None, Some(b)) => flip(swept_vs_shape(&b, sa, xa)),
        (None, None) => parry_distance(sa, xa, sb, xb),
    }
}

/// Evaluates every pair of `set` at the configuration of the last kinematics pass in `data`
/// (e.g. [`forward_kinematics`](crate::forward_kinematics)): results into `set.results`, the
/// distance Jacobian `n̂ᵀ(J_A − J_B)` into the rows of `set.jacobian`.
pub fn compute_distances(
    model: &Model,
    data: &Data,
    set: &mut CollisionSet,
) -> Result<(), InputError> {
    if set.ngeom != model.geometries.len() || set.nv != model.nv() {
        return Err(InputError::Shape {
            what: "collision set (made for another model)",
            expected: (model.geometries.len(), model.nv()),
            got: (set.ngeom, set.nv),
        });
    }
    set.jacobian.fill(0.0);
    for (k, pair) in set.pairs.iter().enumerate() {
        let ga = &model.geometries[pair.geometry];
        let xa = joint_placement(data, ga.parent).compose(&ga.placement);
        let (res, other) = match pair.target {
            PairTarget::Obstacle(o) => {
                let ob = &set.obstacles[o];
                (shape_distance(&ga.shape, &xa, &ob.shape, &ob.pose), None)
            }
            PairTarget::Geometry(g) => {
                let gb = &model.geometries[g];
                let xb = joint_placement(data, gb.parent).compose(&gb.placement);
                (shape_distance(&ga.shape, &xa, &gb.shape, &xb), gb.parent)
            }
        };
        set.results[k] = res;
        let n = res.normal;
        // n̂ᵀ J_point(p) column j = S_j · (n̂, p × n̂)
        let wa: Vec6 = vec6(&n, &res.point_a.cross(&n));
        let mut j = ga.parent;
        while let Some(i) = j {
            set.jacobian[(k, i)] += data.s[i].dot(&wa);
            j = model.joints[i].parent;
        }
        let wb: Vec6 = vec6(&n, &res.point_b.cross(&n));
        let mut j = other;
        while let Some(i) = j {
            set.jacobian[(k, i)] -= data.s[i].dot(&wb);
            j = model.joints[i].parent;
        }
    }
    Ok(())
}
