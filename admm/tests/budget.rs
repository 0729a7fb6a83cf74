//! No setting makes an ADMM solve run past its wall-clock budget: settings chosen to run for
//! ever (iteration caps of a billion, tolerances at the floor of their range, ρ at either edge
//! of its range) still return with status `Deadline` soon after the budget. This is not a
//! timing test in the fragile sense: the margin (2 s on a 50 ms budget) only separates a solve
//! that honours its budget from one that ignores it (which runs for hours), so a loaded
//! machine does not make it fail.

use faer::Mat;
use std::time::{Duration, Instant};
use tompc_admm::{Admm, AdmmMode, AdmmSettings, KnotConstraint, Status};
use tompc_core::qp::QpSettings;
use tompc_core::{PolytopeSet, ShootingSettings, Trajectory};
use tompc_ddp::Shooting;
use tompc_qp_backends::{make_backend, QpBackendKind};
use tompc_toy_problems::{pendulum_swing_up, Pendulum};

const T: usize = 60;
/// The solve's wall-clock budget.
const BUDGET_MS: f64 = 50.0;
/// What the test allows past it: generous, so that only a solve that ignores its budget fails.
const MARGIN: Duration = Duration::from_secs(2);

/// |θ̇| ≤ 6 and |u| ≤ 3 at every knot, as polytopes: every z-step calls the QP backend.
fn constraints() -> Vec<Option<KnotConstraint>> {
    (0..=T)
        .map(|t| {
            let nu = usize::from(t < T);
            let mut gx = Mat::zeros(1 + nu, 2);
            let mut gu = Mat::zeros(1 + nu, nu);
            gx[(0, 1)] = 1.0;
            if nu == 1 {
                gu[(1, 0)] = 1.0;
            }
            let n = 1 + nu;
            Some(KnotConstraint::new(
                gx,
                gu,
                Box::new(PolytopeSet {
                    lower: vec![f64::NEG_INFINITY; n],
                    upper: vec![f64::INFINITY; n],
                    rows: Mat::identity(n, n),
                    row_lower: [-6.0, -3.0][..n].to_vec(),
                    row_upper: [6.0, 3.0][..n].to_vec(),
                    cost: None,
                }),
            ))
        })
        .collect()
}

/// Settings meant to run for ever, within the ranges a solve accepts.
fn runaway(mode: AdmmMode, rho: f64) -> AdmmSettings {
    AdmmSettings {
        mode,
        rho,
        max_iterations: 1_000_000_000,
        max_linearizations: 1_000_000_000,
        max_inner_iterations: 1_000_000_000,
        shooting_iterations: 1_000_000_000,
        primal_tolerance: 1e-15,
        dual_tolerance: 1e-15,
        stationarity_tolerance: 1e-15,
        deadline_ms: Some(BUDGET_MS),
        ..AdmmSettings::default()
    }
}

/// BUDGET: the assertion on elapsed time is against budget + a 2 s margin, not a tight bound.
#[test]
fn runaway_settings_end_by_the_deadline_in_both_modes() {
    let shooting = ShootingSettings {
        max_iterations: 1_000_000_000,
        stop_tolerance: 0.0,
        gap_tolerance: 0.0,
        ..ShootingSettings::default()
    };
    for mode in [
        AdmmMode::Paper,
        AdmmMode::Linearized,
        AdmmMode::InteriorPoint,
    ] {
        for rho in [1e-8, 1e8] {
            let mut problem = pendulum_swing_up(Pendulum::default(), T).expect("builds");
            problem
                .set_constraints(constraints())
                .expect("one per knot");
            let mut admm = Admm::new(
                Shooting::fddp(shooting),
                || make_backend(QpBackendKind::Dense, &QpSettings::default()),
                &problem,
                runaway(mode, rho),
            )
            .expect("legal settings");
            let mut y = Trajectory::constant(problem.x0(), &[0.0], T);
            let start = Instant::now();
            let report = admm.solve(&mut problem, &mut y).expect("runs").report;
            let elapsed = start.elapsed();
            assert_eq!(
                report.status,
                Status::Deadline,
                "{mode} ρ = {rho}: {report:?}"
            );
            assert!(
                elapsed < Duration::from_secs_f64(BUDGET_MS / 1e3) + MARGIN,
                "{mode} ρ = {rho}: {elapsed:?} for a budget of {BUDGET_MS} ms"
            );
            assert!(y.is_finite(), "{mode} ρ = {rho}");
        }
    }
}
