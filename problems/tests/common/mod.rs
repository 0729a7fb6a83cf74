//! Helpers shared by the Panda test files: the model, a deterministic generator, random
//! states, and finite-difference checks of dynamics and residual Jacobians.
#![allow(dead_code)]

use faer::Mat;
use std::sync::Arc;
use tompc_core::{Dynamics, Residual};
use tompc_multibody::Model;
use tompc_robot::{RobotData, RobotDynamics};

pub fn model() -> Arc<Model> {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/panda.urdf");
    Arc::new(Model::from_urdf_file(path).expect("our Panda URDF loads"))
}

/// The seeded generator of the tests (the 64-bit LCG: [`Rng::lcg`]).
pub use tompc_test_kit::Rng;

pub fn random_point(model: &Model, rng: &mut Rng) -> (Vec<f64>, Vec<f64>) {
    let mut x: Vec<f64> = model
        .joints()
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

pub fn max_abs(m: &Mat<f64>) -> f64 {
    m.norm_max()
}

/// Central-difference `f_x`, `f_u` of `dynm` at (x, u), compared with the analytic ones:
/// returns the relative errors (fx, fu).
pub fn dynamics_fd_errors(dynm: &RobotDynamics, x: &[f64], u: &[f64]) -> (f64, f64, Mat<f64>) {
    let (nx, nu) = (dynm.nx(), dynm.nu());
    let mut data = dynm.create_data();
    let mut xn = vec![0.0; nx];
    dynm.calc(&mut data, x, u, &mut xn).unwrap();
    let (mut fx, mut fu) = (Mat::<f64>::zeros(nx, nx), Mat::<f64>::zeros(nx, nu));
    dynm.calc_diff(&mut data, x, u, fx.as_mut(), fu.as_mut())
        .unwrap();
    let (mut fx_fd, mut fu_fd) = (Mat::<f64>::zeros(nx, nx), Mat::<f64>::zeros(nx, nu));
    let (mut xp, mut xm) = (vec![0.0; nx], vec![0.0; nx]);
    for j in 0..nx + nu {
        let h = 1e-6;
        let (mut x1, mut u1) = (x.to_vec(), u.to_vec());
        let (mut x2, mut u2) = (x.to_vec(), u.to_vec());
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
    (ex, eu, fx)
}

pub fn residual_jacobian_check<R: Residual<RobotData>>(
    dynm: &RobotDynamics,
    residual: &R,
    terminal: bool,
    seed: u64,
) {
    let (nx, nu) = (dynm.nx(), if terminal { 0 } else { dynm.nu() });
    let m = residual.dim();
    let mut data = dynm.create_data();
    let mut rng = Rng::lcg(seed);
    let eval = |data: &mut RobotData, x: &[f64], u: &[f64], r: &mut [f64]| {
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
