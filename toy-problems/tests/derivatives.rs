//! Finite-difference checks of every analytic derivative in `tompc-toy-problems`: dynamics
//! Jacobians (by `tompc_core::numdiff`), DDP's second-order contraction, cost gradients and
//! Gauss-Newton Hessians.
#![allow(clippy::type_complexity)]

use faer::{Mat, MatMut};
use proptest::prelude::*;
use tompc_core::{numdiff, Dynamics, ModelError, Problem, SecondOrderScratch};
use tompc_toy_problems::{
    cartpole_swing_up, double_integrator, pendulum_swing_up, CartPole, Pendulum,
};

const H: f64 = 1e-6;

fn assert_close(what: &str, a: &Mat<f64>, b: &Mat<f64>, tol: f64) {
    let scale = 1.0 + b.norm_max();
    let err = (a - b).norm_max();
    assert!(
        err <= tol * scale,
        "{what}: error {err:e}\nanalytic {a:?}\nfd {b:?}"
    );
}

/// `numdiff`'s check of `f_x`, `f_u` at `(x, u)`: every entry within 1e-7.
fn check_dynamics<D: Dynamics>(name: &str, d: &D, x: &[f64], u: &[f64]) {
    let report = numdiff::check_dynamics(d, x, u).expect("check");
    assert!(report.max_error() <= 1e-7, "{name}: {report}");
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, .. ProptestConfig::default() })]

    #[test]
    fn pendulum_jacobians_match_fd(th in -4.0f64..4.0, om in -5.0f64..5.0, u in -5.0f64..5.0) {
        check_dynamics("pendulum", &Pendulum::default(), &[th, om], &[u]);
    }

    #[test]
    fn cartpole_jacobians_match_fd(
        p in -2.0f64..2.0, th in -4.0f64..4.0, v in -3.0f64..3.0, om in -6.0f64..6.0, f in -20.0f64..20.0
    ) {
        check_dynamics("cartpole", &CartPole::default(), &[p, th, v, om], &[f]);
    }

    #[test]
    fn double_integrator_jacobians_match_fd(x in prop::collection::vec(-3.0f64..3.0, 6), u in prop::collection::vec(-3.0f64..3.0, 3)) {
        check_dynamics("double integrator", &double_integrator(3, 0.1), &x, &u);
    }

    #[test]
    fn pendulum_second_order_matches_the_fd_fallback(th in -4.0f64..4.0, om in -5.0f64..5.0, u in -5.0f64..5.0, w0 in -3.0f64..3.0, w1 in -3.0f64..3.0) {
        let p = Pendulum::default();
        let (x, uu, w) = ([th, om], [u], [w0, w1]);
        let contraction = |d: &dyn Fn(&mut Mat<f64>, &mut Mat<f64>, &mut Mat<f64>)| {
            let (mut hxx, mut hux, mut huu) = (Mat::zeros(2, 2), Mat::zeros(1, 2), Mat::zeros(1, 1));
            d(&mut hxx, &mut hux, &mut huu);
            (hxx, hux, huu)
        };
        let analytic = contraction(&|a, b, c| {
            p.second_order_contraction(&mut (), &x, &uu, &w, &mut SecondOrderScratch::default(), a.as_mut(), b.as_mut(), c.as_mut()).expect("analytic");
        });
        let fd = contraction(&|a, b, c| {
            let wrapped = FdOnly(p);
            wrapped.second_order_contraction(&mut (), &x, &uu, &w, &mut SecondOrderScratch::default(), a.as_mut(), b.as_mut(), c.as_mut()).expect("fd");
        });
        assert_close("hxx", &analytic.0, &fd.0, 1e-6);
        assert_close("hux", &analytic.1, &fd.1, 1e-6);
        assert_close("huu", &analytic.2, &fd.2, 1e-6);
    }
}

/// The pendulum without its analytic second-order term: exercises the default fallback.
struct FdOnly(Pendulum);

impl Dynamics for FdOnly {
    type Data = ();
    fn nx(&self) -> usize {
        2
    }
    fn nu(&self) -> usize {
        1
    }
    fn create_data(&self) {}
    fn calc(&self, d: &mut (), x: &[f64], u: &[f64], xn: &mut [f64]) -> Result<(), ModelError> {
        self.0.calc(d, x, u, xn)
    }
    fn calc_diff(
        &self,
        d: &mut (),
        x: &[f64],
        u: &[f64],
        fx: MatMut<'_, f64>,
        fu: MatMut<'_, f64>,
    ) -> Result<(), ModelError> {
        self.0.calc_diff(d, x, u, fx, fu)
    }
}

/// Gradient and Hessian of the knot cost against finite differences of the cost value and of
/// the gradient (the residuals here are affine, so Gauss-Newton is the exact Hessian).
fn check_cost_derivatives<D: Dynamics>(problem: &mut Problem<D>, t: usize, x: &[f64], u: &[f64]) {
    let (nx, nu) = (x.len(), u.len());
    let value_at = |p: &mut Problem<D>, x: &[f64], u: &[f64]| p.calc_knot(t, x, u).expect("calc");
    let grad_at = |p: &mut Problem<D>, x: &[f64], u: &[f64]| {
        p.calc_knot(t, x, u).expect("calc");
        p.calc_diff_knot(t, x, u).expect("calc_diff");
        let m = &p.knot_data(t).model;
        let mut g = m.cost.lx.clone();
        g.extend_from_slice(&m.cost.lu);
        g
    };
    let g = grad_at(problem, x, u);
    let m = problem.knot_data(t).model.clone();
    for j in 0..nx + nu {
        let (mut xp, mut up, mut xm, mut um) = (x.to_vec(), u.to_vec(), x.to_vec(), u.to_vec());
        if j < nx {
            xp[j] += H;
            xm[j] -= H;
        } else {
            up[j - nx] += H;
            um[j - nx] -= H;
        }
        let fd = (value_at(problem, &xp, &up) - value_at(problem, &xm, &um)) / (2.0 * H);
        assert!(
            (fd - g[j]).abs() <= 1e-6 * (1.0 + g[j].abs()),
            "gradient {j}: {} vs fd {fd}",
            g[j]
        );
        let gp = grad_at(problem, &xp, &up);
        let gm = grad_at(problem, &xm, &um);
        for i in 0..nx + nu {
            let fd = (gp[i] - gm[i]) / (2.0 * H);
            let an = match (i < nx, j < nx) {
                (true, true) => m.cost.lxx[(i, j)],
                (false, true) => m.cost.lux[(i - nx, j)],
                (true, false) => m.cost.lux[(j - nx, i)],
                (false, false) => m.cost.luu[(i - nx, j - nx)],
            };
            assert!(
                (fd - an).abs() <= 1e-6 * (1.0 + an.abs()),
                "hessian ({i},{j}): {an} vs fd {fd}"
            );
        }
    }
}

#[test]
fn swing_up_cost_derivatives_match_fd() {
    let mut p = pendulum_swing_up(Pendulum::default(), 5).expect("builds");
    check_cost_derivatives(&mut p, 2, &[0.3, -1.2], &[0.7]);
    let mut c = cartpole_swing_up(CartPole::default(), 5).expect("builds");
    check_cost_derivatives(&mut c, 4, &[0.1, 2.0, -0.5, 1.5], &[3.0]);
}
