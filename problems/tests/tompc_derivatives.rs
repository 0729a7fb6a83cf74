//! Finite-difference checks of the ToMPC additions on random Panda states: the dynamics with
//! the interaction model of paper (8)-(11), the force residual of (19), and the distance
//! residual of the FDDP-barrier baseline.

mod common;

use common::*;
use tompc_core::Dynamics;
use tompc_multibody::{CollisionSet, Obstacle, Se3, Shape};
use tompc_robot::{
    DistanceResidual, ForceResidual, Integrator, InteractionModel, RobotDynamics, Unilateral,
};

fn interaction_dynamics(integrator: Integrator) -> RobotDynamics {
    interaction_dynamics_with(integrator, None)
}

fn interaction_dynamics_with(
    integrator: Integrator,
    unilateral: Option<Unilateral>,
) -> RobotDynamics {
    let m = model();
    let tcp = m.require_frame("panda_tcp").unwrap();
    RobotDynamics::new(m, 0.05, integrator)
        .unwrap()
        .with_gravity_terms(true)
        .with_interaction(InteractionModel {
            frame: tcp,
            anchor: [0.5, 0.1, 0.2],
            stiffness: [300.0, 0.0, 2000.0],
            damping: [20.0, 5.0, 150.0],
            unilateral,
        })
        .unwrap()
}

/// A tilted push-only surface; the wide softplus puts random states in its curved part.
fn unilateral() -> Option<Unilateral> {
    Some(Unilateral {
        normal: [0.3, -0.2, 1.0],
        smoothing: 80.0,
    })
}

#[test]
fn unilateral_interaction_derivatives_match_finite_differences() {
    let dynm = interaction_dynamics_with(Integrator::ExplicitEuler, unilateral());
    dynamics_jacobian_check(&dynm, "unilateral", 23, 20, |_, _, _| {});
    let mut r = ForceResidual::new(&dynm).unwrap();
    r.set_target([0.0, 0.0, 10.0]).unwrap();
    residual_jacobian_check(&dynm, &r, false, 33);
}

#[test]
fn unilateral_surface_pushes_but_does_not_pull() {
    let bilateral = interaction_dynamics(Integrator::ExplicitEuler);
    let one_sided = interaction_dynamics_with(
        Integrator::ExplicitEuler,
        Some(Unilateral {
            normal: [0.0, 0.0, 1.0],
            smoothing: 0.5,
        }),
    );
    let mut xn = vec![0.0; 14];
    let (mut pulls, mut pushes) = (0, 0);
    let mut rng = Rng::lcg(41);
    for _ in 0..40 {
        let (x, u) = random_point(bilateral.model(), &mut rng);
        let (mut db, mut du) = (bilateral.create_data(), one_sided.create_data());
        bilateral.calc(&mut db, &x, &u, &mut xn).unwrap();
        one_sided.calc(&mut du, &x, &u, &mut xn).unwrap();
        let (fb, fu) = (
            db.interaction.as_ref().unwrap().force,
            du.interaction.as_ref().unwrap().force,
        );
        assert!(fu.z >= 0.0, "never pulls: {}", fu.z);
        assert_eq!((fb.x, fb.y), (fu.x, fu.y), "tangential components kept");
        if fb.z < -5.0 {
            pulls += 1;
            assert!(
                fu.z < 1e-3,
                "a pulling spring gives ~0: {} from {}",
                fu.z,
                fb.z
            );
        } else if fb.z > 5.0 {
            pushes += 1;
            assert!((fu.z - fb.z).abs() < 1e-3, "a pushing spring is kept");
        }
    }
    assert!(
        pulls > 0 && pushes > 0,
        "both sides sampled: {pulls} / {pushes}"
    );
}

#[test]
fn interaction_dynamics_derivatives_match_finite_differences() {
    for integrator in [Integrator::ExplicitEuler, Integrator::SemiImplicitEuler] {
        let dynm = interaction_dynamics(integrator);
        dynamics_jacobian_check(&dynm, &format!("{integrator:?}"), 17, 20, |_, _, _| {});
    }
}

#[test]
fn interaction_force_changes_the_dynamics() {
    // The same state and torque with and without the environment: q̈ differs by M⁻¹ J_cᵀ F.
    let with = interaction_dynamics(Integrator::ExplicitEuler);
    let without = RobotDynamics::new(model(), 0.05, Integrator::ExplicitEuler).unwrap();
    let (x, u) = random_point(with.model(), &mut Rng::lcg(5));
    let (mut dw, mut dn) = (with.create_data(), without.create_data());
    let mut xn = vec![0.0; 14];
    with.calc(&mut dw, &x, &u, &mut xn).unwrap();
    without.calc(&mut dn, &x, &u, &mut xn).unwrap();
    let f = dw.interaction.as_ref().unwrap().force;
    assert!(
        f.norm() > 1.0,
        "the test point should load the spring: |F| = {}",
        f.norm()
    );
    assert!((&dw.ddq - &dn.ddq).amax() > 1e-3);
}

#[test]
fn force_residual_jacobian_matches_finite_differences() {
    let dynm = interaction_dynamics(Integrator::ExplicitEuler);
    let mut r = ForceResidual::new(&dynm).unwrap();
    r.set_target([1.0, -2.0, 10.0]).unwrap();
    residual_jacobian_check(&dynm, &r, false, 31);
    residual_jacobian_check(&dynm, &r, true, 32);
    // without an interaction model the residual is refused
    let plain = RobotDynamics::new(model(), 0.05, Integrator::ExplicitEuler).unwrap();
    assert!(ForceResidual::new(&plain).is_err());
    assert!(r.set_target([f64::NAN, 0.0, 0.0]).is_err());
}

#[test]
fn distance_residual_jacobian_matches_finite_differences() {
    let m = model();
    let mut set = CollisionSet::new(&m);
    set.add_obstacle(Obstacle {
        name: "ball".into(),
        shape: Shape::Sphere { radius: 0.08 },
        pose: Se3::from_xyz_rpy([0.45, 0.15, 0.45], [0.0, 0.0, 0.0]),
    })
    .unwrap();
    let pairs = set.pairs.len();
    let dynm = RobotDynamics::new(m, 0.05, Integrator::ExplicitEuler)
        .unwrap()
        .with_distances(set);
    let r = DistanceResidual::new(&dynm, pairs).unwrap();
    residual_jacobian_check(&dynm, &r, false, 41);
    residual_jacobian_check(&dynm, &r, true, 42);
    assert!(DistanceResidual::new(&dynm, pairs + 1).is_err());
    // moving the obstacle is seen by every knot's data
    let mut data = dynm.create_data();
    let x = random_point(dynm.model(), &mut Rng::lcg(3)).0;
    dynm.calc_terminal(&mut data, &x).unwrap();
    let before = data.distances.as_ref().unwrap().min_distance();
    dynm.set_obstacle_pose(0, Se3::from_xyz_rpy([5.0, 5.0, 5.0], [0.0; 3]))
        .unwrap();
    dynm.calc_terminal(&mut data, &x).unwrap();
    assert!(data.distances.as_ref().unwrap().min_distance() > before + 1.0);
    // calc_diff at the state of the last calc reuses its distances, unless an obstacle moved
    let (u, nx) = (vec![0.0; 7], x.len());
    let (mut fx, mut fu) = (faer::Mat::zeros(nx, nx), faer::Mat::zeros(nx, 7));
    let mut next = vec![0.0; nx];
    let far = data.distances.as_ref().unwrap().min_distance();
    dynm.calc(&mut data, &x, &u, &mut next).unwrap();
    dynm.set_obstacle_pose(0, Se3::from_xyz_rpy([0.45, 0.15, 0.45], [0.0; 3]))
        .unwrap();
    dynm.calc_diff(&mut data, &x, &u, fx.as_mut(), fu.as_mut())
        .unwrap();
    let moved_back = data.distances.as_ref().unwrap().min_distance();
    assert!((moved_back - before).abs() < 1e-12 && moved_back < far - 1.0);
    dynm.calc(&mut data, &x, &u, &mut next).unwrap();
    let at_calc = data.distances.as_ref().unwrap().clone();
    dynm.calc_diff(&mut data, &x, &u, fx.as_mut(), fu.as_mut())
        .unwrap();
    let after_diff = data.distances.as_ref().unwrap();
    assert_eq!(at_calc.min_distance(), after_diff.min_distance());
}

#[test]
fn repulsion_residual_jacobian_matches_finite_differences() {
    use tompc_problems::panda::{RepulsionResidual, RepulsionTarget};
    let dynm = interaction_dynamics(Integrator::ExplicitEuler);
    let mut r = RepulsionResidual::new(7);
    let form = RepulsionTarget {
        l: nalgebra::DMatrix::from_fn(7, 7, |i, j| (((i * 7 + j) * 7 % 11) as f64 - 5.0) * 0.1),
        target: vec![0.3, -0.2, 0.1, 0.0, 0.5, -0.4, 0.2],
    };
    r.set_target(&form).unwrap();
    residual_jacobian_check(&dynm, &r, false, 51);
    let short = RepulsionTarget {
        l: nalgebra::DMatrix::zeros(3, 3),
        target: vec![0.0; 3],
    };
    assert!(r.set_target(&short).is_err());
    let nan = RepulsionTarget {
        target: vec![f64::NAN; 7],
        ..form
    };
    assert!(r.set_target(&nan).is_err());
}
