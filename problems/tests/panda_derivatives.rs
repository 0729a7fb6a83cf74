//! Finite-difference checks of the Panda dynamics derivatives (both integrators) and of the
//! Panda residual Jacobians, at random states of `problems/assets/panda.urdf`.

use faer::Mat;
use std::sync::Arc;
use tompc_core::{Dynamics, Residual};
use tompc_multibody::{Model, Se3};
use tompc_problems::panda::{
    FramePlacementResidual, GravityCompensatedControlResidual, Integrator, JointVelocityResidual,
    PandaDynamics,
};

fn model() -> Arc<Model> {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/panda.urdf");
    Arc::new(Model::from_urdf_file(path).expect("our Panda URDF loads"))
}

/// Small deterministic generator (no extra dependency).
struct Lcg(u64);
impl Lcg {
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        lo + (hi - lo) * ((self.0 >> 11) as f64 / (1u64 << 53) as f64)
    }
}

fn random_point(model: &Model, rng: &mut Lcg) -> (Vec<f64>, Vec<f64>) {
    let mut x: Vec<f64> = model
        .joints
        .iter()
        .map(|j| {
            let (lo, hi) = (j.limits.lower.max(-3.0), j.limits.upper.min(3.0));
            rng.uniform(lo, hi)
        })
        .collect();
    for _ in 0..model.nv() {
        x.push(rng.uniform(-1.5, 1.5));
    }
    let u = (0..model.nv()).map(|_| rng.uniform(-20.0, 20.0)).collect();
    (x, u)
}

fn max_abs(m: &Mat<f64>) -> f64 {
    m.norm_max()
}

fn dynamics(integrator: Integrator) -> PandaDynamics {
    let m = model();
    let hand = m.require_frame("panda_hand").unwrap();
    let mut d = PandaDynamics::new(m, 0.05, integrator)
        .unwrap()
        .with_gravity_terms(true);
    d.track_frame(hand).unwrap();
    d
}

#[test]
fn dynamics_derivatives_match_finite_differences() {
    for integrator in [Integrator::ExplicitEuler, Integrator::SemiImplicitEuler] {
        let dynm = dynamics(integrator);
        let (nx, nu) = (dynm.nx(), dynm.nu());
        let mut data = dynm.create_data();
        let mut rng = Lcg(7);
        for _ in 0..20 {
            let (x, u) = random_point(dynm.model(), &mut rng);
            let mut xn = vec![0.0; nx];
            dynm.calc(&mut data, &x, &u, &mut xn).unwrap();
            let (mut fx, mut fu) = (Mat::<f64>::zeros(nx, nx), Mat::<f64>::zeros(nx, nu));
            dynm.calc_diff(&mut data, &x, &u, fx.as_mut(), fu.as_mut())
                .unwrap();
            let (mut fx_fd, mut fu_fd) = (Mat::<f64>::zeros(nx, nx), Mat::<f64>::zeros(nx, nu));
            let (mut xp, mut xm) = (vec![0.0; nx], vec![0.0; nx]);
            for j in 0..nx + nu {
                let h = 1e-6;
                let (mut x1, mut u1) = (x.clone(), u.clone());
                let (mut x2, mut u2) = (x.clone(), u.clone());
                if j < nx {
                    x1[j] += h;
                    x2[j] -= h;
                } else {
                    u1[j - nx] += h;
                    u2[j - nx] -= h;
                }
                dynm.calc(&mut data, &x1, &u1, &mut xp).unwrap();
                dynm.calc(&mut data, &x2, &u2, &mut xm).unwrap();
                for i in 0..nx {
                    let d = (xp[i] - xm[i]) / (2.0 * h);
                    if j < nx {
                        fx_fd[(i, j)] = d;
                    } else {
                        fu_fd[(i, j - nx)] = d;
                    }
                }
            }
            let ex = max_abs(&(&fx - &fx_fd)) / (1.0 + max_abs(&fx));
            let eu = max_abs(&(&fu - &fu_fd)) / (1.0 + max_abs(&fu));
            assert!(
                ex < 1e-6 && eu < 1e-6,
                "{integrator:?}: fx err {ex:.2e}, fu err {eu:.2e}"
            );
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
        }
    }
}

#[test]
fn semi_implicit_step_is_crocoddyls() {
    let explicit = dynamics(Integrator::ExplicitEuler);
    let semi = dynamics(Integrator::SemiImplicitEuler);
    let (mut de, mut ds) = (explicit.create_data(), semi.create_data());
    let (x, u) = random_point(explicit.model(), &mut Lcg(3));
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

fn residual_jacobian_check<R: Residual<tompc_problems::panda::PandaData>>(
    dynm: &PandaDynamics,
    residual: &R,
    terminal: bool,
    seed: u64,
) {
    let (nx, nu) = (dynm.nx(), if terminal { 0 } else { dynm.nu() });
    let m = residual.dim();
    let mut data = dynm.create_data();
    let mut rng = Lcg(seed);
    let eval =
        |data: &mut tompc_problems::panda::PandaData, x: &[f64], u: &[f64], r: &mut [f64]| {
            if terminal {
                dynm.calc_terminal(data, x).unwrap();
            } else {
                let mut xn = vec![0.0; nx];
                dynm.calc(data, x, u, &mut xn).unwrap();
            }
            residual.calc(data, x, u, r).unwrap();
        };
    for _ in 0..20 {
        let (x, u_full) = random_point(dynm.model(), &mut rng);
        let u: Vec<f64> = if terminal { Vec::new() } else { u_full };
        let mut r = vec![0.0; m];
        eval(&mut data, &x, &u, &mut r);
        if terminal {
            dynm.calc_terminal(&mut data, &x).unwrap();
        } else {
            let (mut fx, mut fu) = (Mat::<f64>::zeros(nx, nx), Mat::<f64>::zeros(nx, nu));
            dynm.calc_diff(&mut data, &x, &u, fx.as_mut(), fu.as_mut())
                .unwrap();
        }
        let (mut rx, mut ru) = (Mat::<f64>::zeros(m, nx), Mat::<f64>::zeros(m, nu));
        residual
            .calc_diff(&data, &x, &u, rx.as_mut(), ru.as_mut())
            .unwrap();
        let (mut rx_fd, mut ru_fd) = (Mat::<f64>::zeros(m, nx), Mat::<f64>::zeros(m, nu));
        let (mut rp, mut rm) = (vec![0.0; m], vec![0.0; m]);
        let h = 1e-6;
        for j in 0..nx + nu {
            let (mut x1, mut u1, mut x2, mut u2) = (x.clone(), u.clone(), x.clone(), u.clone());
            if j < nx {
                x1[j] += h;
                x2[j] -= h;
            } else {
                u1[j - nx] += h;
                u2[j - nx] -= h;
            }
            eval(&mut data, &x1, &u1, &mut rp);
            eval(&mut data, &x2, &u2, &mut rm);
            for i in 0..m {
                let d = (rp[i] - rm[i]) / (2.0 * h);
                if j < nx {
                    rx_fd[(i, j)] = d;
                } else {
                    ru_fd[(i, j - nx)] = d;
                }
            }
        }
        let ex = max_abs(&(&rx - &rx_fd)) / (1.0 + max_abs(&rx));
        let eu = if nu > 0 {
            max_abs(&(&ru - &ru_fd)) / (1.0 + max_abs(&ru))
        } else {
            0.0
        };
        assert!(ex < 1e-6 && eu < 1e-6, "rx err {ex:.2e}, ru err {eu:.2e}");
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
    let mut reference = vec![m.t.x, m.t.y, m.t.z];
    for i in 0..3 {
        for j in 0..3 {
            reference.push(m.r[(i, j)]);
        }
    }
    r.set_reference(&reference).unwrap();
    let mut e = [0.0; 6];
    r.calc(&data, &x, &[], &mut e).unwrap();
    assert!(e.iter().all(|v| v.abs() < 1e-12), "{e:?}");
    // not a rotation, wrong length, NaN
    let mut bad = reference.clone();
    bad[3] = 2.0;
    assert!(r.set_reference(&bad).is_err());
    assert!(r.set_reference(&reference[..11]).is_err());
    bad = reference.clone();
    bad[0] = f64::NAN;
    assert!(r.set_reference(&bad).is_err());
    // gravity residual needs gravity terms
    let plain = PandaDynamics::new(model, 0.05, Integrator::ExplicitEuler).unwrap();
    assert!(GravityCompensatedControlResidual::new(&plain).is_err());
    // bad state length is a typed error
    let mut xn = vec![0.0; 14];
    assert!(dynm.calc(&mut data, &x[..13], &[0.0; 7], &mut xn).is_err());
    let mut xnan = x.clone();
    xnan[2] = f64::NAN;
    assert!(dynm.calc(&mut data, &xnan, &[0.0; 7], &mut xn).is_err());
}
