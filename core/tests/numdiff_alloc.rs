//! `numdiff`'s checks allocate when their workspace is made only: checking a model's
//! derivatives again and again (at many points, every solve) costs no allocation.

use faer::MatMut;
use tompc_core::numdiff::{DynamicsCheck, ResidualCheck};
use tompc_core::{Dynamics, ModelError, StateResidual};
use tompc_test_kit::thread_allocations_in;

tompc_test_kit::install_counting_allocator!();

/// A damped pendulum, x = (θ, ω), explicit Euler.
struct Pendulum;

impl Dynamics for Pendulum {
    type Data = ();
    fn nx(&self) -> usize {
        2
    }
    fn nu(&self) -> usize {
        1
    }
    fn create_data(&self) {}
    fn calc(&self, _: &mut (), x: &[f64], u: &[f64], xn: &mut [f64]) -> Result<(), ModelError> {
        xn[0] = x[0] + 0.01 * x[1];
        xn[1] = x[1] + 0.01 * (u[0] - 9.81 * x[0].sin() - 0.1 * x[1]);
        Ok(())
    }
    fn calc_diff(
        &self,
        _: &mut (),
        x: &[f64],
        _: &[f64],
        mut fx: MatMut<'_, f64>,
        mut fu: MatMut<'_, f64>,
    ) -> Result<(), ModelError> {
        fx[(0, 0)] = 1.0;
        fx[(0, 1)] = 0.01;
        fx[(1, 0)] = -0.0981 * x[0].cos();
        fx[(1, 1)] = 1.0 - 0.001;
        fu[(0, 0)] = 0.0;
        fu[(1, 0)] = 0.01;
        Ok(())
    }
}

#[test]
fn checks_allocate_nothing_after_setup() {
    let goal = StateResidual::new(vec![3.0, 0.0]);
    let mut dynamics = DynamicsCheck::new(&Pendulum);
    let mut residual = ResidualCheck::new(&Pendulum, &goal);
    let (allocations, worst) = thread_allocations_in(|| {
        let mut worst = 0.0f64;
        for k in 0..50 {
            let x = [0.1 * k as f64, -0.5];
            for report in [
                dynamics.check(&x, &[0.3]).unwrap(),
                residual.check(&x, &[0.3]).unwrap(),
                residual.check_terminal(&x).unwrap(),
            ] {
                report.check(1e-6).unwrap();
                worst = worst.max(report.max_error());
            }
        }
        worst
    });
    assert!(worst < 1e-8, "{worst:e}");
    assert_eq!(allocations, 0, "allocations in 150 checks");
}
