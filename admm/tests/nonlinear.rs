//! ADMM on nonlinear problems: hard limits hold where the unconstrained optimum breaks them.

use faer::Mat;
use std::ops::ControlFlow;
use tompc_admm::{Admm, AdmmError, AdmmMode, AdmmSettings, KnotConstraint, SolveReport, Status};
use tompc_core::qp::QpBackend;
use tompc_core::qp::QpSettings;
use tompc_core::{
    BoxSet, Iteration, KnotPolicies, Observer, PolytopeSet, Problem, ProblemError,
    ShootingSettings, ShootingSolver, SolveStart, Trajectory,
};
use tompc_ddp::Shooting;
use tompc_qp_backends::{make_backend, QpBackendKind};
use tompc_toy_problems::{cartpole_swing_up, pendulum_swing_up, CartPole, Pendulum};

const T: usize = 60;
const TORQUE: f64 = 3.0;
const SPEED: f64 = 6.0;

/// |u| ≤ TORQUE at every running knot (closed form) and |θ̇| ≤ SPEED at every knot as a polytope
/// (through the QP backend).
fn pendulum_constraints() -> Vec<Option<KnotConstraint>> {
    let mut c = Vec::new();
    for t in 0..=T {
        let nu = if t < T { 1 } else { 0 };
        let mut gx = Mat::zeros(1 + nu, 2);
        let mut gu = Mat::zeros(1 + nu, nu);
        gx[(0, 1)] = 1.0;
        if nu == 1 {
            gu[(1, 0)] = 1.0;
        }
        let mut lower = vec![-SPEED];
        let mut upper = vec![SPEED];
        if nu == 1 {
            lower.push(-TORQUE);
            upper.push(TORQUE);
        }
        let n = lower.len();
        c.push(Some(KnotConstraint::new(
            gx,
            gu,
            Box::new(PolytopeSet {
                lower: vec![f64::NEG_INFINITY; n],
                upper: vec![f64::INFINITY; n],
                rows: Mat::identity(n, n),
                row_lower: lower,
                row_upper: upper,
                cost: None,
            }),
        )));
    }
    c
}

fn violation(traj: &Trajectory) -> f64 {
    let u = traj
        .us
        .iter()
        .map(|u| u[0].abs() - TORQUE)
        .fold(0.0, f64::max);
    let v = traj
        .xs
        .iter()
        .map(|x| x[1].abs() - SPEED)
        .fold(0.0, f64::max);
    u.max(v)
}

fn settings() -> AdmmSettings {
    AdmmSettings {
        max_iterations: 1000,
        primal_tolerance: 1e-5,
        // Hard-constraint satisfaction is asserted directly on y; the dual residual only has
        // to show that z has settled.
        dual_tolerance: 1e-1,
        shooting_iterations: 20,
        rho: 10.0,
        adaptive_rho: false,
        ..AdmmSettings::paper()
    }
}

fn run<S: ShootingSolver>(shooting: S, kind: QpBackendKind) -> Trajectory {
    let mut problem = pendulum_swing_up(Pendulum::default(), T).expect("builds");
    let mut y = Trajectory::constant(problem.x0(), &[0.0], T);
    problem
        .set_constraints(pendulum_constraints())
        .expect("one constraint entry per knot");
    let mut admm = Admm::new(
        shooting,
        || make_backend(kind, &QpSettings::default()),
        &problem,
        settings(),
    )
    .expect("valid constraints");
    let report = admm.solve(&mut problem, &mut y).expect("ADMM runs").report;
    assert!(report.status.is_feasible(), "{report:?}");
    assert!(y.is_finite());
    y
}

#[test]
fn pendulum_limits_hold_with_admm_and_break_without() {
    let mut problem = pendulum_swing_up(Pendulum::default(), T).expect("builds");
    let mut free = Trajectory::constant(problem.x0(), &[0.0], T);
    Shooting::fddp(Default::default())
        .solve(&mut problem, None, &mut free)
        .expect("solves");
    assert!(
        violation(&free) > 0.1,
        "the unconstrained swing-up should break the limits"
    );
    let s = ShootingSettings::default();
    for kind in [QpBackendKind::Dense, QpBackendKind::Clarabel] {
        let y = run(Shooting::fddp(s), kind);
        assert!(
            violation(&y) <= 1e-4,
            "fddp/{kind:?}: violation {}",
            violation(&y)
        );
        let y = run(Shooting::ddp(s), kind);
        assert!(
            violation(&y) <= 1e-4,
            "ddp/{kind:?}: violation {}",
            violation(&y)
        );
        let y = run(Shooting::ilqr(s), kind);
        assert!(
            violation(&y) <= 1e-4,
            "ilqr/{kind:?}: violation {}",
            violation(&y)
        );
    }
}

#[test]
fn cartpole_track_and_force_limits_hold() {
    const H: usize = 50;
    let (track, force) = (0.5, 8.0);
    let constraints = (0..=H)
        .map(|t| {
            let nu = usize::from(t < H);
            let mut gx = Mat::zeros(1 + nu, 4);
            let mut gu = Mat::zeros(1 + nu, nu);
            gx[(0, 0)] = 1.0;
            if nu == 1 {
                gu[(1, 0)] = 1.0;
            }
            let (mut lower, mut upper) = (vec![-track], vec![track]);
            if nu == 1 {
                lower.push(-force);
                upper.push(force);
            }
            Some(KnotConstraint::new(
                gx,
                gu,
                Box::new(BoxSet { lower, upper }),
            ))
        })
        .collect();
    let mut problem = cartpole_swing_up(CartPole::default(), H).expect("builds");
    let mut free = Trajectory::constant(problem.x0(), &[0.0], H);
    Shooting::fddp(Default::default())
        .solve(&mut problem, None, &mut free)
        .expect("solves");
    let viol = |t: &Trajectory| {
        let p = t.xs.iter().map(|x| x[0].abs() - track).fold(0.0, f64::max);
        let f = t.us.iter().map(|u| u[0].abs() - force).fold(0.0, f64::max);
        p.max(f)
    };
    assert!(
        viol(&free) > 0.05,
        "unconstrained optimum should break the limits"
    );
    let mut y = free.clone();
    let mut admm = dense_admm(&mut problem, constraints, settings());
    let report = admm.solve(&mut problem, &mut y).expect("runs").report;
    assert!(report.status.is_feasible(), "{report:?}");
    assert!(viol(&y) <= 1e-4, "violation {}", viol(&y));
}

/// The linearized mode from the same infeasible warm start (the unconstrained optimum): its
/// first linearisations cannot meet the bounds, the filter line search rejects their steps,
/// and the solve falls back to inexact ADMM iterations: the limits held, the fallback
/// reported as a y-step failure.
#[test]
fn cartpole_linearized_mode_falls_back_and_holds_the_limits() {
    let (track, force) = (0.5, 8.0);
    let (mut problem, constraints) =
        tompc_toy_problems::constrained::cartpole_with_limits(50, track, force, false)
            .expect("builds");
    let mut y = Trajectory::constant(problem.x0(), &[0.0], 50);
    Shooting::fddp(Default::default())
        .solve(&mut problem, None, &mut y)
        .expect("solves");
    let mut admm = dense_admm(
        &mut problem,
        constraints,
        AdmmSettings {
            mode: tompc_admm::AdmmMode::Linearized,
            max_iterations: 2000,
            shooting_iterations: 1,
            dual_tolerance: 1e-4,
            ..settings()
        },
    );
    let report = admm.solve(&mut problem, &mut y).expect("runs").report;
    let p = y.xs.iter().map(|x| x[0].abs() - track).fold(0.0, f64::max);
    let f = y.us.iter().map(|u| u[0].abs() - force).fold(0.0, f64::max);
    assert!(p.max(f) <= 1e-4, "violation {} ({report:?})", p.max(f));
    assert!(report.y_step_failures >= 1, "{report:?}");
    assert!(report.linearizations >= 1);
}

#[test]
fn empty_sets_are_rejected_before_solving() {
    let mut c = pendulum_constraints();
    c[3] = Some(KnotConstraint::new(
        Mat::zeros(1, 2),
        Mat::zeros(1, 1),
        Box::new(BoxSet {
            lower: vec![1.0],
            upper: vec![-1.0],
        }),
    ));
    let mut problem = pendulum_swing_up(Pendulum::default(), T).expect("builds");
    problem.set_constraints(c).expect("one entry per knot");
    let err = Admm::<Shooting, Box<dyn QpBackend>>::new(
        Shooting::fddp(Default::default()),
        || make_backend(QpBackendKind::Dense, &QpSettings::default()),
        &problem,
        settings(),
    )
    .err()
    .expect("empty box rejected");
    assert!(
        matches!(err, AdmmError::Problem(ProblemError::InvalidSetting { .. })),
        "{err}"
    );
}

#[test]
fn a_tiny_deadline_returns_a_finite_iterate() {
    let mut problem = pendulum_swing_up(Pendulum::default(), T).expect("builds");
    let mut y = Trajectory::constant(problem.x0(), &[0.0], T);
    let mut admm = dense_admm(
        &mut problem,
        pendulum_constraints(),
        AdmmSettings {
            deadline_ms: Some(1e-3),
            ..settings()
        },
    );
    let report = admm.solve(&mut problem, &mut y).expect("runs").report;
    assert_eq!(report.status, Status::Deadline);
    assert_eq!(report.iterations, 1);
    assert!(y.is_finite());
}

/// The deadline of `solve_with`'s options is the one that counts, in both directions: a tiny
/// one stops a solver whose own settings have none, and none lets a solver whose own settings
/// have a tiny one run to its end.
#[test]
fn solve_with_honours_the_options_deadline() {
    for mode in [
        tompc_admm::AdmmMode::Linearized,
        tompc_admm::AdmmMode::Paper,
    ] {
        let mut problem = pendulum_swing_up(Pendulum::default(), T).expect("builds");
        let base = AdmmSettings { mode, ..settings() };
        problem
            .set_constraints(pendulum_constraints())
            .expect("one constraint entry per knot");
        let build = |problem: &Problem<Pendulum>, deadline_ms| {
            Admm::new(
                Shooting::fddp(Default::default()),
                || make_backend(QpBackendKind::Dense, &QpSettings::default()),
                problem,
                AdmmSettings {
                    deadline_ms,
                    ..base
                },
            )
            .expect("valid")
        };
        let mut y = Trajectory::constant(problem.x0(), &[0.0], T);
        let mut relaxed = build(&problem, None);
        let tight = AdmmSettings {
            deadline_ms: Some(1e-6),
            ..base
        };
        let report = relaxed
            .solve_with(&mut problem, &mut y, &tight, &mut ())
            .expect("runs")
            .report;
        assert_eq!(report.status, Status::Deadline, "{mode:?}");
        assert!(y.is_finite());
        let mut y = Trajectory::constant(problem.x0(), &[0.0], T);
        let mut hurried = build(&problem, Some(1e-6));
        let free = AdmmSettings {
            deadline_ms: None,
            ..base
        };
        let report = hurried
            .solve_with(&mut problem, &mut y, &free, &mut ())
            .expect("runs")
            .report;
        assert_ne!(report.status, Status::Deadline, "{mode:?}");
        assert!(report.iterations > 1, "{mode:?}: {report:?}");
    }
}

#[test]
fn x0_outside_the_state_box_ends_unconverged_and_finite() {
    let mut problem = pendulum_swing_up(Pendulum::default(), T).expect("builds");
    problem.set_x0(&[0.0, 2.0 * SPEED]).expect("finite x0");
    let mut y = Trajectory::constant(problem.x0(), &[0.0], T);
    let mut admm = dense_admm(
        &mut problem,
        pendulum_constraints(),
        AdmmSettings {
            max_iterations: 30,
            ..settings()
        },
    );
    let report = admm.solve(&mut problem, &mut y).expect("runs").report;
    assert_eq!(report.status, Status::MaxIterations);
    assert!(report.primal_residual > 1.0, "{report:?}");
    assert!(y.is_finite());
}

#[test]
fn adaptive_rho_beats_a_badly_scaled_fixed_rho() {
    let count = |adaptive: bool| {
        let mut problem = pendulum_swing_up(Pendulum::default(), T).expect("builds");
        let mut y = Trajectory::constant(problem.x0(), &[0.0], T);
        let mut admm = dense_admm(
            &mut problem,
            pendulum_constraints(),
            AdmmSettings {
                rho: 1e-3,
                adaptive_rho: adaptive,
                max_iterations: 1000,
                ..settings()
            },
        );
        let r = admm.solve(&mut problem, &mut y).expect("runs").report;
        (r.status, r.iterations)
    };
    let (s_fixed, fixed) = count(false);
    let (s_adapt, adapt) = count(true);
    assert_eq!(s_adapt, Status::Converged);
    assert!(
        adapt < fixed,
        "adaptive {adapt} ({s_adapt:?}) vs fixed {fixed} ({s_fixed:?})"
    );
}

#[test]
fn parallel_z_step_gives_the_same_answer_and_shift_keeps_shapes() {
    let solve = |parallel: bool| {
        let mut problem = pendulum_swing_up(Pendulum::default(), T).expect("builds");
        let mut y = Trajectory::constant(problem.x0(), &[0.0], T);
        let mut admm = dense_admm(
            &mut problem,
            pendulum_constraints(),
            AdmmSettings {
                parallel_z_step: parallel,
                max_iterations: 50,
                ..settings()
            },
        );
        let report = admm.solve(&mut problem, &mut y).expect("runs").report;
        // The MPC warm start moves z and λ one knot earlier without changing their shapes.
        let before = admm.z(5).map(|z| z.to_vec());
        admm.shift_warm_start();
        assert_eq!(admm.z(4).map(|z| z.to_vec()), before);
        (report, y)
    };
    let (mut r_seq, y_seq) = solve(false);
    let (mut r_par, y_par) = solve(true);
    // wall-clock times differ; everything else must not
    r_seq.timing = Default::default();
    r_par.timing = Default::default();
    assert_eq!(r_seq, r_par);
    assert_eq!(y_seq, y_par);
}

/// The public builder gives the same pendulum limits as the hand-built sets, in closed form:
/// the solve holds them (the builder bounds θ̇ from knot 1 on and u at knots 0..T).
#[test]
fn builder_bounds_hold_on_the_pendulum() {
    use tompc_admm::{state_and_control_bounds, Bound};
    let mut problem = pendulum_swing_up(Pendulum::default(), T).expect("builds");
    let mut y = Trajectory::constant(problem.x0(), &[0.0], T);
    let constraints = state_and_control_bounds(
        2,
        1,
        T,
        &[Bound::symmetric(1, SPEED)],
        &[Bound::symmetric(0, TORQUE)],
    )
    .expect("valid bounds");
    let mut admm = dense_admm(&mut problem, constraints, settings());
    let report = admm.solve(&mut problem, &mut y).expect("runs").report;
    assert!(report.status.is_feasible(), "{report:?}");
    assert!(violation(&y) <= 1e-4, "violation {}", violation(&y));
}

/// Records what an ADMM's observer is told ('a' an ADMM iteration, 'y' a y-step
/// iteration), and stops the solve at its `stop_at`-th ADMM iteration.
#[derive(Default)]
struct Recorder {
    starts: Vec<SolveStart>,
    events: Vec<(char, usize)>,
    ends: Vec<SolveReport>,
    stop_at: Option<usize>,
}

impl Observer for Recorder {
    fn start(&mut self, start: &SolveStart) {
        self.starts.push(*start);
    }
    fn iteration(&mut self, iteration: Iteration<'_>) -> ControlFlow<()> {
        match iteration {
            Iteration::Admm(line) => {
                self.events.push(('a', line.iteration));
                if self.stop_at == Some(line.iteration) {
                    return ControlFlow::Break(());
                }
            }
            Iteration::YStep(line) => self.events.push(('y', line.iteration)),
            Iteration::Shooting(_) => panic!("an ADMM's y-step is shown as a y-step"),
        }
        ControlFlow::Continue(())
    }
    fn end(&mut self, report: &SolveReport) {
        self.ends.push(*report);
    }
}

/// `constraints` on `problem`'s knots and an ADMM over FDDP and the dense QP backend for them.
fn dense_admm<D: tompc_core::Dynamics>(
    problem: &mut Problem<D>,
    constraints: Vec<Option<KnotConstraint>>,
    settings: AdmmSettings,
) -> DenseAdmm {
    problem
        .set_constraints(constraints)
        .expect("one constraint entry per knot");
    Admm::new(
        Shooting::fddp(Default::default()),
        || make_backend(QpBackendKind::Dense, &QpSettings::default()),
        problem,
        settings,
    )
    .expect("valid")
}

fn pendulum_admm(problem: &mut Problem<Pendulum>, settings: AdmmSettings) -> DenseAdmm {
    dense_admm(problem, pendulum_constraints(), settings)
}

type DenseAdmm = Admm<Shooting, Box<dyn QpBackend>>;

/// The observer is told of the start, of every ADMM log line as it is written, in order, of
/// every y-step iteration in paper mode (before its ADMM line), and of the end.
#[test]
fn the_observer_sees_every_iteration() {
    for settings in [AdmmSettings::linearized(), AdmmSettings::paper()] {
        let mode = settings.mode;
        let mut problem = pendulum_swing_up(Pendulum::default(), T).expect("builds");
        let mut y = Trajectory::constant(problem.x0(), &[0.0], T);
        let mut admm = pendulum_admm(&mut problem, settings);
        let mut seen = Recorder::default();
        let report = admm
            .solve_with(&mut problem, &mut y, &settings, &mut seen)
            .expect("runs")
            .report;
        let admm_lines: Vec<usize> = seen
            .events
            .iter()
            .filter(|(kind, _)| *kind == 'a')
            .map(|(_, it)| *it)
            .collect();
        let logged: Vec<usize> = admm.log().iter().map(|l| l.iteration).collect();
        assert_eq!(admm_lines, logged, "{mode:?}");
        assert_eq!(seen.starts.len(), 1);
        assert_eq!(seen.starts[0].solver, "admm");
        assert_eq!(
            format!("{:?}", seen.ends),
            format!("{:?}", [report]),
            "{mode:?}"
        );
        let y_steps = seen.events.iter().filter(|(k, _)| *k == 'y').count();
        match mode {
            AdmmMode::Linearized | AdmmMode::InteriorPoint => assert_eq!(y_steps, 0),
            AdmmMode::Paper => {
                assert!(y_steps >= logged.len(), "{y_steps} y-step lines");
                assert_eq!(
                    seen.events[0].0, 'y',
                    "the first y-step runs before its z-step"
                );
            }
        }
    }
}

/// An observer's `Break` ends an interior-point solve `Stopped` at every iteration it may
/// choose: interior-point steps and the polishes that start from the last active set alike.
#[test]
fn an_observer_stops_an_interior_point_solve_anywhere() {
    let settings = AdmmSettings::default();
    let mut problem = pendulum_swing_up(Pendulum::default(), T).expect("builds");
    let mut y = Trajectory::constant(problem.x0(), &[0.0], T);
    let mut admm = pendulum_admm(&mut problem, settings);
    let full_status = admm
        .solve_with(&mut problem, &mut y, &settings, &mut Recorder::default())
        .expect("runs")
        .status;
    let lines = admm.log().len();
    assert!(lines >= 3, "{lines} iterations");
    for stop_at in 1..=lines {
        let mut problem = pendulum_swing_up(Pendulum::default(), T).expect("builds");
        let mut y = Trajectory::constant(problem.x0(), &[0.0], T);
        let mut admm = pendulum_admm(&mut problem, settings);
        let mut stopper = Recorder {
            stop_at: Some(stop_at),
            ..Recorder::default()
        };
        let solution = admm
            .solve_with(&mut problem, &mut y, &settings, &mut stopper)
            .expect("runs");
        let (status, finite) = (solution.status, solution.trajectory.is_finite());
        if stop_at < lines || full_status != Status::Converged {
            assert_eq!(status, Status::Stopped, "stop at {stop_at}");
        }
        assert!(finite, "stop at {stop_at}");
        assert_eq!(admm.log().len(), stop_at, "stop at {stop_at}");
    }
}

/// An observer's `Break` ends an ADMM solve `Stopped` at that iteration, in both modes, from
/// its ADMM lines and (paper mode) from inside a y-step.
#[test]
fn an_observer_stops_an_admm_solve() {
    for settings in [AdmmSettings::linearized(), AdmmSettings::paper()] {
        let mode = settings.mode;
        let mut problem = pendulum_swing_up(Pendulum::default(), T).expect("builds");
        let mut y = Trajectory::constant(problem.x0(), &[0.0], T);
        let mut admm = pendulum_admm(&mut problem, settings);
        let mut stopper = Recorder {
            stop_at: Some(3),
            ..Recorder::default()
        };
        let solution = admm
            .solve_with(&mut problem, &mut y, &settings, &mut stopper)
            .expect("runs");
        assert_eq!(solution.status, Status::Stopped, "{mode:?}");
        assert!(solution.trajectory.is_finite());
        assert_eq!(admm.log().len(), 3, "{mode:?}");
        assert_eq!(stopper.ends.len(), 1);
    }
    // a y-step that is stopped stops the ADMM
    let settings = AdmmSettings::paper();
    let mut problem = pendulum_swing_up(Pendulum::default(), T).expect("builds");
    let mut y = Trajectory::constant(problem.x0(), &[0.0], T);
    let mut admm = pendulum_admm(&mut problem, settings);
    let mut y_steps = 0;
    let mut at_second_y_step = |it: Iteration<'_>| {
        y_steps += usize::from(matches!(it, Iteration::YStep(_)));
        if y_steps == 2 {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    };
    let report = admm
        .solve_with(&mut problem, &mut y, &settings, &mut at_second_y_step)
        .expect("runs")
        .report;
    assert_eq!(report.status, Status::Stopped);
}

/// The solution borrows y, the shooting solver's gains, and z and λ per knot in place: the
/// same values as the solver's own accessors; λ is nonzero only where z sits on the bound.
#[test]
fn the_solution_holds_z_and_the_multipliers() {
    for settings in [AdmmSettings::linearized(), AdmmSettings::paper()] {
        let mode = settings.mode;
        let mut problem = pendulum_swing_up(Pendulum::default(), T).expect("builds");
        let mut y = Trajectory::constant(problem.x0(), &[0.0], T);
        let mut admm = torque_box_admm(&mut problem, settings);
        let solution = admm.solve(&mut problem, &mut y).expect("runs");
        let z: Vec<Vec<f64>> = (0..T)
            .map(|t| solution.z(t).expect("a z").to_vec())
            .collect();
        let lambda: Vec<Vec<f64>> = (0..T)
            .map(|t| solution.multipliers(t).expect("a λ").to_vec())
            .collect();
        assert!(
            solution.z(T).is_none(),
            "the terminal knot has no constraint"
        );
        let active = lambda.iter().flatten().filter(|l| **l != 0.0).count();
        assert!(active > 0, "{mode:?}: the torque bound binds");
        let gain = solution.gain(0).cloned();
        let us = solution.us().to_vec();
        assert_eq!(us, y.us);
        assert_eq!(gain.as_ref(), admm.shooting().feedback_gain(0), "{mode:?}");
        for t in 0..T {
            assert_eq!(admm.z(t), Some(&z[t][..]));
            assert_eq!(admm.multipliers(t), Some(&lambda[t][..]));
            if lambda[t][0] != 0.0 {
                assert!(
                    (z[t][0].abs() - TORQUE).abs() < 1e-12,
                    "knot {t}: z {:?}",
                    z[t]
                );
            }
        }
    }
}

/// |u| ≤ TORQUE as a closed-form box at every running knot.
fn pendulum_torque_box() -> Vec<Option<KnotConstraint>> {
    (0..=T)
        .map(|t| {
            (t < T).then(|| {
                let mut gu = Mat::zeros(1, 1);
                gu[(0, 0)] = 1.0;
                KnotConstraint::new(
                    Mat::zeros(1, 2),
                    gu,
                    Box::new(BoxSet {
                        lower: vec![-TORQUE],
                        upper: vec![TORQUE],
                    }),
                )
            })
        })
        .collect()
}

/// FDDP + the dense backend over [`pendulum_torque_box`].
fn torque_box_admm(problem: &mut Problem<Pendulum>, settings: AdmmSettings) -> DenseAdmm {
    dense_admm(problem, pendulum_torque_box(), settings)
}

/// A real-time iteration with a back-off keeps the plan that many tolerances inside the box
/// (the margin that absorbs the linearisation error of its nonlinear step); without it the
/// plan rides the bound.
#[test]
fn real_time_back_off_keeps_the_plan_inside_the_bounds() {
    let largest_torque = |back_off: f64| {
        let mut problem = pendulum_swing_up(Pendulum::default(), T).expect("builds");
        let mut y = Trajectory::constant(problem.x0(), &[0.0], T);
        let settings = AdmmSettings {
            real_time_iteration: true,
            back_off,
            primal_tolerance: 1e-3,
            dual_tolerance: 1e-3,
            ..AdmmSettings::linearized()
        };
        let mut admm = torque_box_admm(&mut problem, settings);
        // a few MPC-like calls on the same problem: each continues the last
        for _ in 0..20 {
            admm.solve(&mut problem, &mut y).expect("ADMM runs");
        }
        y.us.iter().map(|u| u[0].abs()).fold(0.0, f64::max)
    };
    let (at_bound, backed_off) = (largest_torque(0.0), largest_torque(5.0));
    assert!(
        at_bound > TORQUE - 1e-3,
        "without a back-off the swing-up uses the full torque: {at_bound}"
    );
    assert!(
        backed_off <= TORQUE - 5e-3 + 1e-3,
        "with a back-off of 5 tolerances the plan stays inside: {backed_off}"
    );
    let bad = AdmmSettings {
        back_off: -1.0,
        ..AdmmSettings::linearized()
    };
    assert!(bad.validate().is_err());
}

/// Options for one solve (`solve_with`) are used for that solve only: the budget binds, the
/// solver's own settings are as they were, and invalid options are refused before solving.
#[test]
fn solve_with_options_leaves_the_settings_alone() {
    let mut problem = pendulum_swing_up(Pendulum::default(), T).expect("builds");
    let mut y = Trajectory::constant(problem.x0(), &[0.0], T);
    let mut admm = torque_box_admm(&mut problem, AdmmSettings::linearized());
    let before = *admm.settings();
    let options = AdmmSettings {
        max_iterations: 3,
        ..before
    };
    let report = admm
        .solve_with(&mut problem, &mut y, &options, &mut ())
        .expect("runs")
        .report;
    assert!(report.iterations <= 3, "{report:?}");
    assert_eq!(*admm.settings(), before);
    let bad = AdmmSettings {
        max_iterations: 0,
        ..before
    };
    assert!(admm
        .solve_with(&mut problem, &mut y, &bad, &mut ())
        .is_err());
    let report = admm.solve(&mut problem, &mut y).expect("runs").report;
    assert!(
        report.iterations > 3,
        "the settings' budget again: {report:?}"
    );
}

/// A paper-mode y-step ends by the ADMM's deadline too: with a budget of a million shooting
/// iterations per y-step and no time, the solve stops after one y-step of one iteration.
#[test]
fn a_long_y_step_does_not_overrun_the_deadline() {
    let mut problem = pendulum_swing_up(Pendulum::default(), T).expect("builds");
    let mut y = Trajectory::constant(problem.x0(), &[0.0], T);
    let settings = AdmmSettings {
        shooting_iterations: 1_000_000,
        deadline_ms: Some(1e-6),
        ..AdmmSettings::paper()
    };
    let mut admm = torque_box_admm(&mut problem, settings);
    let report = admm.solve(&mut problem, &mut y).expect("runs").report;
    assert_eq!(report.status, Status::Deadline, "{report:?}");
    assert_eq!(report.iterations, 1);
    assert_eq!(
        admm.shooting().log().len(),
        1,
        "the y-step stopped at its first iteration"
    );
    assert!(y.is_finite());
}

/// Settings that would make a solve run away or accept anything are refused, naming the key.
#[test]
fn absurd_settings_are_refused_by_name() {
    let base = AdmmSettings::paper();
    for (bad, key) in [
        (AdmmSettings { rho: 1e300, ..base }, "rho"),
        (
            AdmmSettings {
                rho: 1e-300,
                ..base
            },
            "rho",
        ),
        (
            AdmmSettings {
                primal_tolerance: 1e-300,
                ..base
            },
            "primal_tolerance",
        ),
        (
            AdmmSettings {
                dual_tolerance: f64::INFINITY,
                ..base
            },
            "dual_tolerance",
        ),
        (
            AdmmSettings {
                stationarity_tolerance: 1e9,
                ..base
            },
            "stationarity_tolerance",
        ),
    ] {
        match bad.validate() {
            Err(ProblemError::InvalidSetting { name, .. }) => assert_eq!(name, key),
            other => panic!("{key}: {other:?}"),
        }
    }
    for (bad, key) in [
        (
            ShootingSettings {
                stop_tolerance: f64::INFINITY,
                ..Default::default()
            },
            "stop_tolerance",
        ),
        (
            ShootingSettings {
                gap_tolerance: f64::INFINITY,
                ..Default::default()
            },
            "gap_tolerance",
        ),
    ] {
        match bad.validate() {
            Err(ProblemError::InvalidSetting { name, .. }) => assert_eq!(name, key),
            other => panic!("{key}: {other:?}"),
        }
    }
}
