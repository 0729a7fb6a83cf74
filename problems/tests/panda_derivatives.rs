//! Finite-difference checks of the Panda dynamics derivatives (both integrators) and of the
//! Panda residual Jacobians, at random states of `problems/assets/panda.urdf`.

mod common;

use common::*;
use tompc_core::{Dynamics, Residual};
use tompc_multibody::Se3;
use tompc_robot::{
    FramePlacementResidual, GravityCompensatedControlResidual, Integrator, JointVelocityResidual,
    RobotDynamics,
};

fn dynamics(integrator: Integrator) -> RobotDynamics {
    let m = model();
    let hand = m.require_frame("panda_hand").unwrap();
    let mut d = RobotDynamics::new(m, 0.05, integrator)
        .unwrap()
        .with_gravity_terms(true);
    d.track_frame(hand).unwrap();
    d
}

#[test]
fn dynamics_derivatives_match_finite_differences() {
    for integrator in [Integrator::ExplicitEuler, Integrator::SemiImplicitEuler] {
        let dynm = dynamics(integrator);
        dynamics_jacobian_check(&dynm, &format!("{integrator:?}"), 7, 20, |x, u, fx| {
            let mut fu = faer::Mat::<f64>::zeros(14, 7);
            let mut scratch_fx = faer::Mat::<f64>::zeros(14, 14);
            dynm.calc_diff(
                &mut dynm.create_data(),
                x,
                u,
                scratch_fx.as_mut(),
                fu.as_mut(),
            )
            .unwrap();
            // block structure
            let dt = dynm.dt();
            for i in 0..7 {
                for j in 0..7 {
                    let id = if i == j { 1.0 } else { 0.0 };
                    if integrator == Integrator::ExplicitEuler {
                        assert_eq!(fx[(i, j)], id);
                        assert_eq!(fx[(i, 7 + j)], dt * id);
                        assert_eq!(fu[(i, j)], 0.0);
                    }
                }
            }
        });
    }
}

#[test]
fn semi_implicit_step_is_crocoddyls() {
    let explicit = dynamics(Integrator::ExplicitEuler);
    let semi = dynamics(Integrator::SemiImplicitEuler);
    let (mut de, mut ds) = (explicit.create_data(), semi.create_data());
    let (x, u) = random_point(explicit.model(), &mut Rng::lcg(3));
    let (mut xe, mut xs) = (vec![0.0; 14], vec![0.0; 14]);
    explicit.calc(&mut de, &x, &u, &mut xe).unwrap();
    semi.calc(&mut ds, &x, &u, &mut xs).unwrap();
    let dt = 0.05;
    for i in 0..7 {
        let a = de.ddq[i];
        assert!((xe[i] - (x[i] + dt * x[7 + i])).abs() < 1e-14);
        assert!((xs[i] - (x[i] + dt * x[7 + i] + dt * dt * a)).abs() < 1e-13);
        assert!((xe[7 + i] - xs[7 + i]).abs() < 1e-14);
    }
}

#[test]
fn placement_residual_jacobian_matches_finite_differences() {
    let dynm = dynamics(Integrator::SemiImplicitEuler);
    let hand = dynm.model().require_frame("panda_hand").unwrap();
    for (k, target) in [
        Se3::from_xyz_rpy([0.5, 0.2, 0.4], [std::f64::consts::PI, 0.0, 0.0]),
        Se3::from_xyz_rpy([0.3, -0.4, 0.7], [0.3, -1.0, 2.0]),
    ]
    .into_iter()
    .enumerate()
    {
        let r = FramePlacementResidual::new(&dynm, hand, target).unwrap();
        residual_jacobian_check(&dynm, &r, false, 11 + k as u64);
        residual_jacobian_check(&dynm, &r, true, 21 + k as u64);
    }
}

#[test]
fn joint_residual_jacobians_match_finite_differences() {
    let dynm = dynamics(Integrator::ExplicitEuler);
    let g = GravityCompensatedControlResidual::new(&dynm).unwrap();
    residual_jacobian_check(&dynm, &g, false, 5);
    let v = JointVelocityResidual::tracking(vec![0.1, -0.2, 0.3, 0.0, 0.5, -0.6, 0.7]);
    residual_jacobian_check(&dynm, &v, false, 6);
    residual_jacobian_check(&dynm, &v, true, 8);
}

#[test]
fn placement_residual_reference_and_errors() {
    let dynm = dynamics(Integrator::ExplicitEuler);
    let model = dynm.model().clone();
    let hand = model.require_frame("panda_hand").unwrap();
    let link3 = model.require_frame("panda_link3").unwrap();
    assert!(FramePlacementResidual::new(&dynm, link3, Se3::identity()).is_err());
    let mut r = FramePlacementResidual::new(&dynm, hand, Se3::identity()).unwrap();
    let mut data = dynm.create_data();
    let x: Vec<f64> = tompc_problems::panda::PANDA_Q0
        .iter()
        .copied()
        .chain([0.0; 7])
        .collect();
    dynm.calc_terminal(&mut data, &x).unwrap();
    // reference = the current hand placement: zero residual
    let m = data.frames[0].placement;
    r.set_placement(m).unwrap();
    let mut e = [0.0; 6];
    r.calc(&data, &x, &[], &mut e).unwrap();
    assert!(e.iter().all(|v| v.abs() < 1e-12), "{e:?}");
    // not a rotation, NaN: refused, the reference unchanged
    let mut bad = m;
    bad.r[(0, 0)] = 2.0;
    assert!(r.set_placement(bad).is_err());
    bad = m;
    bad.t.x = f64::NAN;
    assert!(r.set_placement(bad).is_err());
    assert_eq!(*r.reference(), m);
    // gravity residual needs gravity terms
    let plain = RobotDynamics::new(model, 0.05, Integrator::ExplicitEuler).unwrap();
    assert!(GravityCompensatedControlResidual::new(&plain).is_err());
    // bad state length is a typed error
    let mut xn = vec![0.0; 14];
    assert!(dynm.calc(&mut data, &x[..13], &[0.0; 7], &mut xn).is_err());
    let mut xnan = x.clone();
    xnan[2] = f64::NAN;
    assert!(dynm.calc(&mut data, &xnan, &[0.0; 7], &mut xn).is_err());
}

/// With a rotor inertia in the model and viscous joint damping in the dynamics, the step is
/// `q̈ = (M + diag(armature))⁻¹ (u − D q̇ − h)` and its derivatives still match finite
/// differences (damping adds `−M⁻¹ D` to `∂q̈/∂q̇`).
#[test]
fn armature_and_joint_damping_derivatives_match_finite_differences() {
    let mut m = (*model()).clone();
    m.set_armature(&[0.1; 7]).unwrap();
    let m = std::sync::Arc::new(m);
    let damping = vec![1.0, 0.5, 1.0, 2.0, 0.0, 1.0, 0.3];
    for integrator in [Integrator::ExplicitEuler, Integrator::SemiImplicitEuler] {
        let damped = RobotDynamics::new(m.clone(), 0.05, integrator)
            .unwrap()
            .with_gravity_terms(true)
            .with_joint_damping(damping.clone())
            .unwrap();
        let plain = RobotDynamics::new(m.clone(), 0.05, integrator).unwrap();
        dynamics_jacobian_check(&damped, "damped", 11, 10, |x, u, _| {
            // damping is the torque −D q̇: the undamped model driven by u − D q̇ agrees
            let driven: Vec<f64> = (0..7).map(|i| u[i] - damping[i] * x[7 + i]).collect();
            let (mut a, mut b) = (vec![0.0; 14], vec![0.0; 14]);
            damped
                .calc(&mut damped.create_data(), x, u, &mut a)
                .unwrap();
            plain
                .calc(&mut plain.create_data(), x, &driven, &mut b)
                .unwrap();
            for (p, q) in a.iter().zip(&b) {
                assert!((p - q).abs() < 1e-12, "{p} vs {q}");
            }
        });
    }
    let bad = RobotDynamics::new(m, 0.05, Integrator::ExplicitEuler).unwrap();
    assert!(bad.clone().with_joint_damping(vec![1.0; 6]).is_err());
    assert!(bad.with_joint_damping(vec![-1.0; 7]).is_err());
}
