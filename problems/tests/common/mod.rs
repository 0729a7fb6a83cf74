//! Helpers shared by the Panda test files: the model, a deterministic generator, random
//! states, and the finite-difference checks (`core::numdiff`) of dynamics and residual
//! Jacobians at random states.
#![allow(dead_code)]

use faer::MatRef;
use std::sync::Arc;
use tompc_core::numdiff::{DynamicsCheck, ResidualCheck};
use tompc_core::Residual;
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

/// `numdiff`'s check of `dynm`'s `f_x`, `f_u` at `points` random points drawn from `seed`:
/// every entry within 1e-6 (`what` names the case in a failure). `also(x, u, fx)` runs after
/// each point's check, with the analytic `f_x`.
pub fn dynamics_jacobian_check(
    dynm: &RobotDynamics,
    what: &str,
    seed: u64,
    points: usize,
    mut also: impl FnMut(&[f64], &[f64], MatRef<'_, f64>),
) {
    let mut check = DynamicsCheck::new(dynm);
    let mut rng = Rng::lcg(seed);
    for _ in 0..points {
        let (x, u) = random_point(dynm.model(), &mut rng);
        let report = check.check(&x, &u).unwrap();
        assert!(report.max_error() < 1e-6, "{what}: {report}");
        also(&x, &u, check.fx());
    }
}

/// `numdiff`'s check of `residual`'s Jacobians on the data of `dynm`, at 20 random points
/// drawn from `seed` (at the terminal knot when `terminal`): every entry within 1e-6.
pub fn residual_jacobian_check<R: Residual<RobotData>>(
    dynm: &RobotDynamics,
    residual: &R,
    terminal: bool,
    seed: u64,
) {
    let mut check = ResidualCheck::new(dynm, residual);
    let mut rng = Rng::lcg(seed);
    for _ in 0..20 {
        let (x, u) = random_point(dynm.model(), &mut rng);
        let report = if terminal {
            check.check_terminal(&x)
        } else {
            check.check(&x, &u)
        };
        let report = report.unwrap();
        assert!(report.max_error() < 1e-6, "terminal {terminal}: {report}");
    }
}
