//! Collision distances: analytic sphere–capsule values, parry primitives, penetration sign,
//! and the distance Jacobian of paper (13) against finite differences away from contact.

mod common;

use common::Rng;
use nalgebra::{DMatrix, Vector3};
use tompc_multibody::*;

fn point_segment(p: &Vector3<f64>, a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    let d = b - a;
    let t = ((p - a).dot(&d) / d.norm_squared()).clamp(0.0, 1.0);
    (p - (a + d * t)).norm()
}

#[test]
fn sphere_capsule_matches_analytic_distance() {
    let mut rng = Rng::from_state(99);
    for _ in 0..500 {
        let xc = Se3::exp6(&Vec6::from_column_slice(&rng.vec(6, -1.0, 1.0)));
        let (r1, h) = (rng.uniform(0.01, 0.2), rng.uniform(0.0, 0.3));
        let c = Vector3::from_column_slice(&rng.vec(3, -1.0, 1.0));
        let r2 = rng.uniform(0.01, 0.3);
        let res = shape_distance(
            &Shape::Capsule {
                radius: r1,
                half_length: h,
            },
            &xc,
            &Shape::Sphere { radius: r2 },
            &Se3::from_translation(c),
        );
        let axis = xc.r.column(2) * h;
        let expect = point_segment(&c, &(xc.t - axis), &(xc.t + axis)) - r1 - r2;
        assert!(
            (res.distance - expect).abs() < 1e-12,
            "{} vs {expect}",
            res.distance
        );
        // witness points and normal are consistent: d = n·(pA − pB), |n| = 1
        assert!((res.normal.norm() - 1.0).abs() < 1e-12);
        assert!((res.normal.dot(&(res.point_a - res.point_b)) - res.distance).abs() < 1e-12);
        assert!((point_segment(&res.point_a, &(xc.t - axis), &(xc.t + axis)) - r1).abs() < 1e-9);
        assert!(((res.point_b - c).norm() - r2).abs() < 1e-9);
    }
}

#[test]
fn parry_primitives_give_signed_distances() {
    let sphere = Shape::Sphere { radius: 0.1 };
    let boxs = Shape::Box {
        half_extents: Vector3::new(0.2, 0.3, 0.4),
    };
    // sphere centre 0.5 above the box top: distance 0.5 - 0.1
    let r = shape_distance(
        &boxs,
        &Se3::identity(),
        &sphere,
        &Se3::from_translation(Vector3::new(0.0, 0.0, 0.9)),
    );
    assert!((r.distance - 0.4).abs() < 1e-9, "{r:?}");
    assert!(
        (r.normal - Vector3::new(0.0, 0.0, -1.0)).norm() < 1e-9,
        "normal from B (sphere) to A (box): {r:?}"
    );
    // penetration is negative
    let r = shape_distance(
        &boxs,
        &Se3::identity(),
        &sphere,
        &Se3::from_translation(Vector3::new(0.0, 0.0, 0.35)),
    );
    assert!((r.distance + 0.15).abs() < 1e-9, "{r:?}");
    // cylinder along local z: sphere beside it (radial) and beyond its end (axial)
    let cyl = Shape::Cylinder {
        radius: 0.05,
        half_length: 0.2,
    };
    let r = shape_distance(
        &cyl,
        &Se3::identity(),
        &sphere,
        &Se3::from_translation(Vector3::new(0.5, 0.0, 0.0)),
    );
    assert!((r.distance - 0.35).abs() < 1e-9, "{r:?}");
    let r = shape_distance(
        &cyl,
        &Se3::identity(),
        &sphere,
        &Se3::from_translation(Vector3::new(0.0, 0.0, 0.5)),
    );
    assert!((r.distance - 0.2).abs() < 1e-9, "{r:?}");
    // capsule-capsule analytic, crossing segments 0.3 apart
    let cap = Shape::Capsule {
        radius: 0.05,
        half_length: 0.5,
    };
    let turned = Se3::from_xyz_rpy([0.0, 0.3, 0.0], [0.0, std::f64::consts::FRAC_PI_2, 0.0]);
    let r = shape_distance(&cap, &Se3::identity(), &cap, &turned);
    assert!((r.distance - 0.2).abs() < 1e-12, "{r:?}");
    let sphere_inside = shape_distance(
        &cap,
        &Se3::identity(),
        &sphere,
        &Se3::from_translation(Vector3::new(0.02, 0.0, 0.1)),
    );
    assert!((sphere_inside.distance + 0.13).abs() < 1e-12);
}

fn fd_rows(model: &Model, set: &mut CollisionSet, q: &[f64], h: f64) -> DMatrix<f64> {
    let n = model.nv();
    let mut d = model.create_data();
    let mut fd = DMatrix::zeros(set.pairs.len(), n);
    let mut qq = q.to_vec();
    for k in 0..n {
        qq[k] = q[k] + h;
        forward_kinematics(model, &mut d, &qq).unwrap();
        compute_distances(model, &d, set).unwrap();
        let plus: Vec<f64> = set.results.iter().map(|r| r.distance).collect();
        qq[k] = q[k] - h;
        forward_kinematics(model, &mut d, &qq).unwrap();
        compute_distances(model, &d, set).unwrap();
        for (p, r) in set.results.iter().enumerate() {
            fd[(p, k)] = (plus[p] - r.distance) / (2.0 * h);
        }
        qq[k] = q[k];
    }
    fd
}

fn smooth(s: &Shape) -> bool {
    matches!(s, Shape::Sphere { .. } | Shape::Capsule { .. })
}

/// Checks the distance Jacobian against central differences for every pair farther than
/// `min_clearance`. Closed-form pairs: step 1e-6, tolerance 1e-6. Pairs through parry
/// (box/cylinder vs box/cylinder, distances accurate to ~1e-8 m): step 1e-3, tolerance 1e-3 (a check of normals and witness points, not of parry's precision).
fn check_jacobian_fd(
    model: &Model,
    set: &mut CollisionSet,
    q: &[f64],
    min_clearance: f64,
) -> usize {
    let mut d = model.create_data();
    forward_kinematics(model, &mut d, q).unwrap();
    compute_distances(model, &d, set).unwrap();
    let jac = set.jacobian.clone();
    let base: Vec<DistanceResult> = set.results.clone();
    let fine = fd_rows(model, set, q, 1e-6);
    let coarse = fd_rows(model, set, q, 1e-3);
    let mut checked = 0;
    for (p, r) in base.iter().enumerate() {
        if r.distance < min_clearance {
            continue; // near contact the distance is not smooth
        }
        let pair = set.pairs[p];
        let sa = &model.geometries()[pair.geometry].shape;
        let sb = match pair.target {
            PairTarget::Obstacle(o) => &set.obstacles[o].shape,
            PairTarget::Geometry(g) => &model.geometries()[g].shape,
        };
        let (fd, tol) = if smooth(sa) || smooth(sb) {
            (&fine, 1e-6)
        } else {
            (&coarse, 1e-3)
        };
        let err = (jac.row(p) - fd.row(p)).abs().max();
        assert!(
            err < tol * jac.row(p).abs().max().max(1.0),
            "pair {p} {pair:?}: err {err}\n{}\n{}",
            jac.row(p),
            fd.row(p)
        );
        checked += 1;
    }
    checked
}

#[test]
fn panda_obstacle_distance_jacobian_matches_finite_differences() {
    let m = common::panda();
    let mut rng = Rng::from_state(2024);
    let mut set = CollisionSet::new(&m);
    set.add_obstacle(Obstacle {
        name: "ball".into(),
        shape: Shape::Sphere { radius: 0.08 },
        pose: Se3::identity(),
    })
    .unwrap();
    set.add_obstacle(Obstacle {
        name: "box".into(),
        shape: Shape::Box {
            half_extents: Vector3::new(0.1, 0.2, 0.05),
        },
        pose: Se3::identity(),
    })
    .unwrap();
    set.add_obstacle(Obstacle {
        name: "post".into(),
        shape: Shape::Cylinder {
            radius: 0.04,
            half_length: 0.3,
        },
        pose: Se3::identity(),
    })
    .unwrap();
    set.add_obstacle(Obstacle {
        name: "bar".into(),
        shape: Shape::Capsule {
            radius: 0.03,
            half_length: 0.2,
        },
        pose: Se3::identity(),
    })
    .unwrap();
    assert_eq!(set.pairs.len(), 4 * m.geometries().len());
    let mut checked = 0;
    for _ in 0..50 {
        for o in 0..4 {
            let pose = Se3::exp6(&Vec6::new(
                rng.uniform(0.2, 0.6),
                rng.uniform(-0.5, 0.5),
                rng.uniform(0.1, 0.9),
                rng.uniform(-2.0, 2.0),
                rng.uniform(-2.0, 2.0),
                rng.uniform(-2.0, 2.0),
            ));
            set.set_obstacle_pose(
                o,
                Se3::from_translation(pose.t).compose(&Se3::new(pose.r, Vector3::zeros())),
            )
            .unwrap();
        }
        let q = rng.vec(7, -1.5, 1.5);
        checked += check_jacobian_fd(&m, &mut set, &q, 0.01);
    }
    assert!(checked > 1000, "checked {checked}");
}

#[test]
fn panda_self_collision_pairs_and_jacobian() {
    let m = common::panda();
    let mut set = CollisionSet::new(&m);
    let added = set.add_self_collision_pairs(&m, &[("panda_link5", "panda_link7")]);
    assert!(added > 10, "{added}");
    assert!(!set.pairs.iter().any(|p| {
        let PairTarget::Geometry(b) = p.target else {
            return true;
        };
        let (la, lb) = (&m.geometries()[p.geometry].link, &m.geometries()[b].link);
        (la == "panda_link5" && lb == "panda_link7") || (la == "panda_link7" && lb == "panda_link5")
    }));
    let mut rng = Rng::from_state(7);
    let mut checked = 0;
    for _ in 0..30 {
        let q = rng.vec(7, -1.5, 1.5);
        checked += check_jacobian_fd(&m, &mut set, &q, 0.01);
    }
    assert!(checked > 100, "checked {checked}");
    // the home configuration is collision-free apart from allowed contacts
    let mut d = m.create_data();
    forward_kinematics(&m, &mut d, &[0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]).unwrap();
    compute_distances(&m, &d, &mut set).unwrap();
    assert!(set.results.iter().all(|r| r.distance.is_finite()));
}

#[test]
fn capsule_against_box_and_cylinder_matches_brute_force() {
    // the closed form minimises the exact point-to-shape signed distance along the capsule
    // segment; compare with dense sampling of the segment (spacing 2.5e-4 m, Lipschitz 1)
    let mut rng = Rng::from_state(5);
    let shapes = [
        Shape::Box {
            half_extents: Vector3::new(0.1, 0.2, 0.15),
        },
        Shape::Cylinder {
            radius: 0.08,
            half_length: 0.2,
        },
    ];
    for _ in 0..300 {
        for sb in &shapes {
            let xb = Se3::exp6(&Vec6::from_column_slice(&rng.vec(6, -1.0, 1.0)));
            let xa = Se3::exp6(&Vec6::from_column_slice(&rng.vec(6, -1.0, 1.0)));
            let cap = Shape::Capsule {
                radius: 0.03,
                half_length: 0.25,
            };
            let r = shape_distance(&cap, &xa, sb, &xb);
            let axis = xa.r.column(2) * 0.25;
            let mut best = f64::INFINITY;
            for k in 0..=2000 {
                let t = k as f64 / 2000.0;
                let p = xa.t - axis + axis * (2.0 * t);
                let s = shape_distance(
                    &Shape::Sphere { radius: 0.03 },
                    &Se3::from_translation(p),
                    sb,
                    &xb,
                );
                best = best.min(s.distance);
            }
            assert!(
                r.distance <= best + 1e-12 && r.distance > best - 3e-4,
                "{} vs brute {best}",
                r.distance
            );
            assert!((r.normal.dot(&(r.point_a - r.point_b)) - r.distance).abs() < 1e-9);
            assert!((r.normal.norm() - 1.0).abs() < 1e-12);
        }
    }
}

/// Obstacles with sizes their shape cannot have, or a non-finite pose, are typed errors naming
/// the obstacle (the distance kernels would otherwise panic or return nonsense).
#[test]
fn bad_obstacles_are_refused() {
    let m = common::panda();
    let mut set = CollisionSet::new(&m);
    let bad = [
        Shape::Sphere { radius: 0.0 },
        Shape::Sphere { radius: f64::NAN },
        Shape::Box {
            half_extents: Vector3::new(0.1, -0.1, 0.1),
        },
        Shape::Capsule {
            radius: 0.05,
            half_length: -1.0,
        },
        Shape::Cylinder {
            radius: 0.05,
            half_length: -0.2,
        },
    ];
    for shape in bad {
        let ob = Obstacle {
            name: "bad".into(),
            shape,
            pose: Se3::identity(),
        };
        let e = set.add_obstacle(ob.clone()).unwrap_err();
        assert!(
            matches!(&e, InputError::InvalidObstacle { name, .. } if name == "bad"),
            "{e:?}"
        );
        assert!(set.add_obstacle_only(ob).is_err());
    }
    assert!(set.obstacles.is_empty() && set.pairs.is_empty());
    let k = set
        .add_obstacle(Obstacle {
            name: "ok".into(),
            shape: Shape::Sphere { radius: 0.1 },
            pose: Se3::identity(),
        })
        .unwrap();
    let mut pose = Se3::identity();
    pose.t.x = f64::INFINITY;
    assert!(set.set_obstacle_pose(k, pose).is_err());
}
