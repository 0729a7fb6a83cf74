//! The line search never buys progress with a cost increase where nothing excuses it:
//! single-shooting solvers (iLQR, DDP) accept no step that raises the cost, and FDDP accepts
//! one only while gaps are open (closing them may cost). Checked on the swing-ups, with and
//! without an ADMM-like penalty whose targets pull away from the unconstrained optimum.

use faer::Mat;
use tompc_core::{
    Dynamics, KnotPenalty, Penalty, Problem, ShootingSettings, ShootingSolver, Trajectory,
};
use tompc_ddp::Shooting;
use tompc_toy_problems::{cartpole_swing_up, pendulum_swing_up};

/// A penalty on every knot's first state and (if any) control with targets that move along
/// the horizon, as ADMM's `z − w` would.
fn penalty<D: Dynamics>(problem: &Problem<D>) -> Penalty {
    let (nx, nu, horizon) = (problem.nx(), problem.nu(), problem.horizon());
    let knots = (0..=horizon)
        .map(|t| {
            let nuk = if t < horizon { nu } else { 0 };
            let m = 1 + nuk;
            let gx = Mat::from_fn(m, nx, |i, j| f64::from(u8::from(i == 0 && j == 0)));
            let gu = Mat::from_fn(m, nuk, |i, j| f64::from(u8::from(i == 1 + j)));
            let mut p = KnotPenalty::new(gx, gu, vec![5.0; m]).expect("penalty");
            for (i, c) in p.target.iter_mut().enumerate() {
                *c = 0.3 * ((t + i) as f64 * 0.4).sin();
            }
            Some(p)
        })
        .collect();
    Penalty { knots }
}

fn check<S: ShootingSolver, D: Dynamics>(
    mut solver: S,
    mut problem: Problem<D>,
    with_penalty: bool,
    gaps_excuse: bool,
) {
    let p = with_penalty.then(|| penalty(&problem));
    let mut y = Trajectory::constant(problem.x0(), &vec![0.0; problem.nu()], problem.horizon());
    solver
        .solve(&mut problem, p.as_ref(), &mut y)
        .expect("solves");
    let log = solver.log();
    assert!(
        log.len() > 2,
        "{}: the solve must take several steps",
        solver.name()
    );
    for w in log.windows(2) {
        let (before, after) = (&w[0], &w[1]);
        if after.step == 0.0 {
            continue; // no step accepted in this iteration
        }
        let open = gaps_excuse && before.gap > 0.0;
        let slack = 1e-12 * before.cost.abs().max(1.0);
        assert!(
            open || after.cost <= before.cost + slack,
            "{}: iteration {} raised the cost {} → {} (gaps {:e})",
            solver.name(),
            after.iteration,
            before.cost,
            after.cost,
            before.gap
        );
    }
}

#[test]
fn single_shooting_never_accepts_a_cost_increase() {
    let s = ShootingSettings {
        max_iterations: 60,
        ..ShootingSettings::default()
    };
    for with_penalty in [false, true] {
        check(
            Shooting::ilqr(s),
            cartpole_swing_up(Default::default(), 40).unwrap(),
            with_penalty,
            false,
        );
        check(
            Shooting::ddp(s),
            pendulum_swing_up(Default::default(), 40).unwrap(),
            with_penalty,
            false,
        );
        check(
            Shooting::ilqr(s),
            pendulum_swing_up(Default::default(), 40).unwrap(),
            with_penalty,
            false,
        );
    }
}

#[test]
fn fddp_raises_the_cost_only_while_gaps_are_open() {
    let s = ShootingSettings {
        max_iterations: 60,
        ..ShootingSettings::default()
    };
    for with_penalty in [false, true] {
        check(
            Shooting::fddp(s),
            cartpole_swing_up(Default::default(), 40).unwrap(),
            with_penalty,
            true,
        );
    }
}
