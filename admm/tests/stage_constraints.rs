//! Constraints on the stages: a problem built with `Stage::with_constraint` is solved by
//! `Admm::for_problem` exactly as `Admm::new` solves it with the same constraints beside it,
//! and a shooting solver alone refuses it instead of ignoring its constraints.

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
        ..AdmmSettings::default()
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
fn stage_constraints_solve_like_constraints_beside_the_problem() {
    let backend = || make_backend(QpBackendKind::Dense, &QpSettings::default());
    let mut on_stages = constrained_on_stages();
    assert!(on_stages.has_constraints());
    let mut admm = Admm::for_problem(Shooting::default(), backend, &mut on_stages, settings())
        .expect("builds");
    assert!(!on_stages.has_constraints(), "the ADMM owns them now");
    let mut y = Trajectory::constant(on_stages.x0(), &[0.0], HORIZON);
    let a = admm.solve(&mut on_stages, &mut y).expect("solves");

    let (mut beside, constraints) = pendulum_with_limits(HORIZON, 4.0, 2.0, false).unwrap();
    let mut admm = Admm::new(Shooting::default(), backend, constraints, settings()).unwrap();
    let mut z = Trajectory::constant(beside.x0(), &[0.0], HORIZON);
    let b = admm.solve(&mut beside, &mut z).expect("solves");

    assert_eq!(a.status, b.status);
    assert_eq!(a.iterations, b.iterations);
    assert_eq!(a.cost, b.cost);
    assert_eq!(y.us, z.us);
    assert!(
        y.us.iter().all(|u| u[0].abs() <= 2.0 + 1e-3),
        "the torque bound holds"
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
    assert!(err.to_string().contains("Admm::for_problem"), "{err}");
}
