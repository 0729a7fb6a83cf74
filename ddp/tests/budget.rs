//! No setting makes a shooting solve run past its wall-clock budget: settings chosen to run
//! for ever (a billion iterations, zero tolerances, a regularisation that grows by 1e-4 per
//! raise, line searches down to steps of 1e-300) still return with status `Deadline` soon
//! after the budget. Not a timing test in the fragile sense: the margin (2 s on a 50 ms
//! budget) only separates a solve that honours its budget from one that ignores it.

use std::time::{Duration, Instant};
use tompc_core::{ShootingSettings, ShootingSolver, Status, Trajectory};
use tompc_ddp::Shooting;
use tompc_toy_problems::{cartpole_swing_up, CartPole};

const T: usize = 60;
const BUDGET_MS: f64 = 50.0;
const MARGIN: Duration = Duration::from_secs(2);

/// BUDGET: the assertion on elapsed time is against budget + a 2 s margin, not a tight bound.
#[test]
fn runaway_settings_end_by_the_deadline() {
    let settings = ShootingSettings {
        max_iterations: 1_000_000_000,
        stop_tolerance: 0.0,
        gap_tolerance: 0.0,
        reg_factor: 1.0001,
        reg_max: 1e300,
        min_step: 1e-300,
        deadline_ms: Some(BUDGET_MS),
        ..ShootingSettings::default()
    };
    for solver_of in [Shooting::fddp, Shooting::ddp, Shooting::ilqr] {
        let mut problem = cartpole_swing_up(CartPole::default(), T).expect("builds");
        let mut solver = solver_of(settings);
        let mut warm = Trajectory::constant(problem.x0(), &[0.0], T);
        let start = Instant::now();
        let report = solver
            .solve(&mut problem, None, &mut warm)
            .expect("runs")
            .report;
        let elapsed = start.elapsed();
        let name = solver.name();
        assert_eq!(report.status, Status::Deadline, "{name}: {report:?}");
        assert!(
            elapsed < Duration::from_secs_f64(BUDGET_MS / 1e3) + MARGIN,
            "{name}: {elapsed:?} for a budget of {BUDGET_MS} ms"
        );
        assert!(warm.is_finite(), "{name}");
    }
}
