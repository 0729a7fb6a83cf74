//! The two stationarity measures of `tompc_core::kkt` on the cart-pole swing-up: with the
//! costates of the reduced gradient's own adjoint recursion, the multiple-shooting residual is
//! the reduced gradient; a costate off by ε shows as a residual of at least ε.

use proptest::prelude::*;
use tompc_core::kkt::{multiple_shooting_stationarity, stationarity, KktScratch};
use tompc_core::{Dynamics, Problem, Trajectory};
use tompc_toy_problems::{cartpole_swing_up, CartPole};

const HORIZON: usize = 20;

/// The problem's derivatives at the rollout of `us` from x0.
fn linearised(us: &[f64]) -> Problem<CartPole> {
    let mut problem = cartpole_swing_up(CartPole::default(), HORIZON).expect("builds");
    let (nx, nu) = (problem.nx(), problem.nu());
    let mut y = Trajectory::zeros(nx, nu, HORIZON);
    for (t, u) in y.us.iter_mut().enumerate() {
        u[0] = us[t];
    }
    problem.rollout(&mut y).expect("rolls out");
    problem.calc_diff(&y).expect("derivatives");
    problem
}

/// p_t = ℓ_x + f_xᵀ p_{t+1}, p_T = ℓ_x,T: the costates the reduced gradient uses.
fn adjoint_costates<D: Dynamics>(problem: &Problem<D>) -> Vec<Vec<f64>> {
    let ndx = problem.ndx();
    let mut p = vec![vec![0.0; ndx]; HORIZON + 1];
    p[HORIZON].copy_from_slice(&problem.knot_data(HORIZON).model.cost.lx);
    for t in (0..HORIZON).rev() {
        let m = &problem.knot_data(t).model;
        let (now, next) = p.split_at_mut(t + 1);
        for (j, out) in now[t].iter_mut().enumerate() {
            *out = m.cost.lx[j]
                + next[0]
                    .iter()
                    .enumerate()
                    .map(|(i, v)| m.fx[(i, j)] * v)
                    .sum::<f64>();
        }
    }
    p
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, .. ProptestConfig::default() })]

    #[test]
    fn with_the_adjoint_costates_both_measures_agree(
        us in prop::collection::vec(-5.0f64..5.0, HORIZON),
    ) {
        let problem = linearised(&us);
        let mut scratch = KktScratch::default();
        let reduced = stationarity(&problem, &mut scratch, |_, _, _| {});
        let costates = adjoint_costates(&problem);
        let local = multiple_shooting_stationarity(&problem, &mut scratch, &costates, |_, _, _| {});
        prop_assert!(reduced > 0.0);
        prop_assert!((local - reduced).abs() <= 1e-10 * reduced.max(1.0), "{local:e} vs {reduced:e}");
    }

    #[test]
    fn a_wrong_costate_is_seen(
        us in prop::collection::vec(-5.0f64..5.0, HORIZON),
        t in 1usize..=HORIZON,
        i in 0usize..4,
        eps in 1e-3f64..1.0,
    ) {
        let problem = linearised(&us);
        let mut scratch = KktScratch::default();
        let mut costates = adjoint_costates(&problem);
        costates[t][i] += eps;
        let local = multiple_shooting_stationarity(&problem, &mut scratch, &costates, |_, _, _| {});
        // the state residual of knot t is −ε in coordinate i
        prop_assert!(local >= eps * (1.0 - 1e-9), "{local:e} < {eps:e}");
    }
}

#[test]
fn costates_of_the_wrong_shape_are_refused() {
    let problem = linearised(&[0.5; HORIZON]);
    let mut scratch = KktScratch::default();
    let short = vec![vec![0.0; problem.ndx()]; HORIZON];
    let s = multiple_shooting_stationarity(&problem, &mut scratch, &short, |_, _, _| {});
    assert_eq!(s, f64::INFINITY);
}
