//! Constraints on the stages: a problem built with `Stage::with_constraint` is solved by the
//! ADMM exactly as the same problem given its constraints by `Problem::set_constraints`; the
//! problem keeps them (edits between solves reach the next solve), a problem of another shape
//! is refused, and a shooting solver alone refuses it instead of ignoring its constraints.

use tompc_admm::{Admm, AdmmMode, AdmmSettings};
use tompc_core::qp::QpSettings;
use tompc_core::{Problem, ShootingSolver, SolveError, Trajectory};
use tompc_ddp::Shooting;
use tompc_qp_backends::{make_backend, QpBackendKind};
use tompc_toy_problems::constrained::pendulum_with_limits;

const HORIZON: usize = 40;

fn settings() -> AdmmSettings {
    AdmmSettings {
        mode: AdmmMode::Linearized,
        max_iterations: 400,
        ..AdmmSettings::paper()
    }
}

/// The pendulum swing-up with |θ̇| ≤ 4 and |u| ≤ 2, the constraints put on its stages.
fn constrained_on_stages() -> Problem<tompc_toy_problems::Pendulum> {
    let (problem, constraints) = pendulum_with_limits(HORIZON, 4.0, 2.0, false).unwrap();
    let x0 = problem.x0().to_vec();
    let (mut stages, mut terminal) = problem.into_parts();
    let mut constraints = constraints.into_iter();
    for stage in &mut stages {
        stage.constraint = constraints.next().flatten();
    }
    terminal.constraint = constraints.next().flatten();
    Problem::new(x0, stages, terminal).unwrap()
}

#[test]
fn stage_constraints_solve_like_constraints_set_on_the_problem() {
    let backend = || make_backend(QpBackendKind::Dense, &QpSettings::default());
    let mut on_stages = constrained_on_stages();
    assert!(on_stages.has_constraints());
    let mut admm = Admm::new(Shooting::default(), backend, &on_stages, settings()).expect("builds");
    let mut y = Trajectory::constant(on_stages.x0(), &[0.0], HORIZON);
    let a = admm.solve(&mut on_stages, &mut y).expect("solves").report;
    assert!(
        on_stages.has_constraints(),
        "the problem keeps its constraints"
    );

    let (mut set, constraints) = pendulum_with_limits(HORIZON, 4.0, 2.0, false).unwrap();
    set.set_constraints(constraints).unwrap();
    let mut admm = Admm::new(Shooting::default(), backend, &set, settings()).unwrap();
    let mut z = Trajectory::constant(set.x0(), &[0.0], HORIZON);
    let b = admm.solve(&mut set, &mut z).expect("solves").report;

    assert_eq!(a.status, b.status);
    assert_eq!(a.iterations, b.iterations);
    assert_eq!(a.cost, b.cost);
    assert_eq!(y.us, z.us);
    assert!(
        y.us.iter().all(|u| u[0].abs() <= 2.0 + 1e-3),
        "the torque bound holds"
    );
    assert!(on_stages.constraint_violation(&y) <= 1e-3);
}

#[test]
fn an_edit_on_the_problem_reaches_the_next_solve() {
    let backend = || make_backend(QpBackendKind::Dense, &QpSettings::default());
    let mut problem = constrained_on_stages();
    let mut admm = Admm::new(Shooting::default(), backend, &problem, settings()).unwrap();
    let mut y = Trajectory::constant(problem.x0(), &[0.0], HORIZON);
    admm.solve(&mut problem, &mut y).expect("solves");
    let widest = y.us.iter().map(|u| u[0].abs()).fold(0.0, f64::max);
    assert!(widest > 1.5, "the 2 N·m bound is used: {widest}");
    // tighten the torque bound of every running knot to 1 N·m, in place on the problem
    for t in 0..HORIZON {
        let c = problem
            .constraint_mut(t)
            .expect("every running knot has one");
        let set = c.set.as_box_mut().expect("a box");
        let last = set.lower.len() - 1;
        set.lower[last] = -1.0;
        set.upper[last] = 1.0;
    }
    admm.reset_duals();
    admm.solve(&mut problem, &mut y).expect("solves");
    let widest = y.us.iter().map(|u| u[0].abs()).fold(0.0, f64::max);
    assert!(widest <= 1.0 + 1e-3, "the tightened bound holds: {widest}");
}

#[test]
fn a_problem_of_another_shape_is_refused() {
    let backend = || make_backend(QpBackendKind::Dense, &QpSettings::default());
    let problem = constrained_on_stages();
    let mut admm = Admm::new(Shooting::default(), backend, &problem, settings()).unwrap();
    let (mut shorter, constraints) = pendulum_with_limits(HORIZON - 1, 4.0, 2.0, false).unwrap();
    shorter.set_constraints(constraints).unwrap();
    let mut y = Trajectory::constant(shorter.x0(), &[0.0], HORIZON - 1);
    let err = admm.solve(&mut shorter, &mut y).unwrap_err();
    assert!(err.to_string().contains("knots"), "{err}");
    assert!(
        shorter.has_constraints(),
        "a refused solve leaves the constraints in place"
    );
    // same horizon, knot 3 without its constraint
    let mut missing = constrained_on_stages();
    *missing.constraint_slot(3).unwrap() = None;
    let mut y = Trajectory::constant(missing.x0(), &[0.0], HORIZON);
    let err = admm.solve(&mut missing, &mut y).unwrap_err();
    assert!(err.to_string().contains("constraint 3"), "{err}");
    assert!(
        missing.constraint(4).is_some(),
        "given back after the refusal"
    );
}

#[test]
fn a_shooting_solver_refuses_a_problem_with_stage_constraints() {
    let mut problem = constrained_on_stages();
    let mut y = Trajectory::constant(problem.x0(), &[0.0], HORIZON);
    let err = Shooting::default()
        .solve(&mut problem, None, &mut y)
        .unwrap_err();
    assert!(matches!(err, SolveError::Unsupported(_)), "{err}");
    assert!(err.to_string().contains("Admm::new"), "{err}");
}
