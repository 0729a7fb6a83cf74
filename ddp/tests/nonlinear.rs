//! Nonlinear problems: the three solvers agree on the pendulum and cart-pole swing-ups.

use tompc_core::{KnotPolicies, ShootingSettings, ShootingSolver, SolveReport, Status, Trajectory};
use tompc_ddp::Shooting;
use tompc_toy_problems::{cartpole_swing_up, pendulum_swing_up, CartPole, Pendulum};

fn settings() -> ShootingSettings {
    ShootingSettings {
        max_iterations: 500,
        ..ShootingSettings::default()
    }
}

fn solve_pendulum<S: ShootingSolver>(mut solver: S) -> (SolveReport, Trajectory) {
    let mut problem = pendulum_swing_up(Pendulum::default(), 60).expect("problem builds");
    let mut warm = Trajectory::constant(problem.x0(), &[0.0], 60);
    let report = solver
        .solve(&mut problem, None, &mut warm)
        .expect("pendulum solves")
        .report;
    (report, warm)
}

fn solve_cartpole<S: ShootingSolver>(mut solver: S) -> (SolveReport, Trajectory) {
    let mut problem = cartpole_swing_up(CartPole::default(), 50).expect("problem builds");
    let mut warm = Trajectory::constant(problem.x0(), &[0.0], 50);
    let report = solver
        .solve(&mut problem, None, &mut warm)
        .expect("cart-pole solves")
        .report;
    (report, warm)
}

fn assert_same_optimum(name: &str, reports: &[(&str, SolveReport)]) {
    let reference = reports[0].1.cost;
    for (solver, r) in reports {
        assert_eq!(r.status, Status::Converged, "{name}/{solver}: {r:?}");
        let rel = (r.cost - reference).abs() / reference.abs();
        assert!(
            rel <= 1e-6,
            "{name}/{solver}: cost {} vs {reference} (rel {rel:e})",
            r.cost
        );
    }
}

#[test]
fn pendulum_swing_up_same_optimum_and_ddp_not_slower() {
    let (ilqr, traj) = solve_pendulum(Shooting::ilqr(settings()));
    let (ddp, _) = solve_pendulum(Shooting::ddp(settings()));
    let (fddp, _) = solve_pendulum(Shooting::fddp(settings()));
    assert_same_optimum("pendulum", &[("ilqr", ilqr), ("ddp", ddp), ("fddp", fddp)]);
    assert!(
        ddp.iterations <= ilqr.iterations,
        "DDP took {} iterations, iLQR {}",
        ddp.iterations,
        ilqr.iterations
    );
    // The swing-up really swings up: the final angle is near π.
    let theta = traj.xs.last().map(|x| x[0]).unwrap_or(0.0);
    assert!(
        (theta - std::f64::consts::PI).abs() < 0.1,
        "final angle {theta}"
    );
}

#[test]
fn cartpole_swing_up_same_optimum() {
    let (ilqr, traj) = solve_cartpole(Shooting::ilqr(settings()));
    let (ddp, _) = solve_cartpole(Shooting::ddp(settings()));
    let (fddp, _) = solve_cartpole(Shooting::fddp(settings()));
    assert_same_optimum("cartpole", &[("ilqr", ilqr), ("ddp", ddp), ("fddp", fddp)]);
    let theta = traj.xs.last().map(|x| x[1]).unwrap_or(0.0);
    assert!(
        (theta - std::f64::consts::PI).abs() < 0.2,
        "final angle {theta}"
    );
}

#[test]
fn per_iteration_log_is_filled() {
    let mut solver = Shooting::fddp(settings());
    let (report, _) = {
        let mut problem = pendulum_swing_up(Pendulum::default(), 40).expect("problem builds");
        let mut warm = Trajectory::constant(problem.x0(), &[0.0], 40);
        let r = solver
            .solve(&mut problem, None, &mut warm)
            .expect("solves")
            .report;
        (r, warm)
    };
    let log = solver.log();
    assert_eq!(log.len(), report.iterations);
    assert!(log.iter().all(|l| l.cost.is_finite() && l.step >= 0.0));
    // Accepted steps never increase the cost of a feasible iterate by more than round-off.
    for w in log.windows(2) {
        if w[0].gap == 0.0 && w[1].step > 0.0 {
            assert!(w[1].cost <= w[0].cost + 1e-9 * w[0].cost.abs());
        }
    }
}

/// A penalty whose weights change at knot 5 only (a row entering ADMM's split there): on each
/// solver's lent LQ buffers, the backward pass restarted at knot 5 gives the LQ solution of a
/// full re-factorisation, to the bit (DDP with the exact second-order term refactors fully).
#[test]
fn a_refactor_through_one_knot_equals_the_full_refactor() {
    use faer::Mat;
    use tompc_core::{KnotPenalty, Penalty};
    let horizon = 30;
    let penalty = |rho_at_5: f64| Penalty {
        knots: (0..=horizon)
            .map(|t| {
                let nu = if t < horizon { 1 } else { 0 };
                let gx = Mat::from_fn(2, 4, |i, j| if i == j { 1.0 } else { 0.0 });
                let gu = Mat::<f64>::zeros(2, nu);
                let rho = if t == 5 { rho_at_5 } else { 0.5 };
                let mut p = KnotPenalty::new(gx, gu, vec![rho, 2.0 * rho]).unwrap();
                p.target.iter_mut().for_each(|c| *c = 0.1);
                Some(p)
            })
            .collect(),
    };
    let solvers: [Box<dyn Fn() -> tompc_ddp::Shooting>; 3] = [
        Box::new(|| tompc_ddp::Shooting::new(tompc_ddp::ShootingKind::Ilqr, settings())),
        Box::new(|| tompc_ddp::Shooting::new(tompc_ddp::ShootingKind::Ddp, settings())),
        Box::new(|| tompc_ddp::Shooting::new(tompc_ddp::ShootingKind::Fddp, settings())),
    ];
    for make in solvers {
        let mut problem = cartpole_swing_up(CartPole::default(), horizon).expect("builds");
        let y0 = Trajectory::constant(problem.x0(), &[0.3], horizon);
        let (before, after) = (penalty(0.5), penalty(8.0));
        let mut outs = Vec::new();
        for partial in [false, true] {
            let mut s = make();
            let settings = *s.settings();
            let (scheme, ws) = s.lq_workspace().expect("the solver lends its LQ buffers");
            let mut y = y0.clone();
            ws.ensure(&problem);
            // the linearisation, as the ADMM's linearized mode forms it
            if scheme.multiple_shooting {
                problem.calc(&y).expect("evaluates");
                ws.data.measure_gaps(&problem, &y);
            } else {
                problem.rollout(&mut y).expect("rolls out");
                ws.data.clear_gaps();
            }
            problem.calc_diff(&y).expect("differentiates");
            ws.data.load_penalty(&problem, &before, &y, usize::MAX);
            let mut reg = settings.reg_init;
            ws.factorize(&mut problem, &y, scheme, &settings, &mut reg)
                .expect("factorises");
            if partial && !scheme.uses_second_order(&problem, &settings) {
                ws.data.load_penalty(&problem, &after, &y, 5);
                ws.riccati
                    .refactorize_through(&problem, &ws.data, reg, 5)
                    .expect("refactors");
            } else {
                ws.data.load_penalty(&problem, &after, &y, usize::MAX);
                ws.factorize(&mut problem, &y, scheme, &settings, &mut reg)
                    .expect("refactors");
            }
            ws.data.load_penalty_gradients(&problem, &after, &y);
            ws.riccati.affine_sweep(&problem, &ws.data);
            ws.riccati.linear_rollout(&problem, &ws.data);
            let mut out = y.clone();
            ws.riccati
                .integrate_step(problem.state_space(), &y, 1.0, &mut out);
            // the solver's policy is the last LQ solve's
            let k0 = s.policy(0).expect("a policy").feedforward.to_vec();
            outs.push((out, k0));
        }
        assert_eq!(outs[0].0.xs, outs[1].0.xs);
        assert_eq!(outs[0].0.us, outs[1].0.us);
        assert_eq!(outs[0].1, outs[1].1);
        assert_ne!(outs[0].0.us, y0.us, "the penalty moves the LQ solution");
    }
}
