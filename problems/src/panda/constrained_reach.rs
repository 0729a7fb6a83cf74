//! The Crocoddyl comparison's reach with bounds that are active at its optimum: the benchmark
//! of constrained solves against mim-solvers' CSQP and Crocoddyl's BoxFDDP (the reference optima
//! are `problems/tests/fixtures/constrained_reach.json`, written by
//! `bench/constrained/run.sh`).

use super::reach::{reach_problem_with, ReachProblem, ReachTask};
use std::sync::Arc;
use std::time::Instant;
use tompc_admm::{
    state_and_control_bounds, through_backend, Admm, AdmmSettings, Bound, KnotConstraint,
    SolveReport,
};
use tompc_core::kkt::{max_gap, KktScratch};
use tompc_core::qp::{QpBackend, QpSettings};
use tompc_core::{ShootingSettings, Trajectory};
use tompc_ddp::{Shooting, ShootingKind};
use tompc_multibody::Model;
use tompc_qp_backends::{make_backend, QpBackendKind};
use tompc_robot::RobotError;

/// Which bounds the reach carries (the generator script's variants, by the same names).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ReachBounds {
    /// |q̇ᵢ| ≤ 0.5 rad/s on every joint.
    Speed,
    /// |τ| ≤ (6, 6, 6, 25, 3, 3, 3) N·m.
    Torque,
    /// q₃ ≤ 0.8 rad (joint 3, index 2).
    Position,
    /// |q̇ᵢ| ≤ 0.8, |τ| ≤ (10, 10, 10, 25, 5, 5, 5), q₃ ≤ 0.8.
    Mixed,
}

impl ReachBounds {
    /// Every variant.
    pub const ALL: [ReachBounds; 4] = [Self::Speed, Self::Torque, Self::Position, Self::Mixed];

    /// The name the fixture file uses.
    pub fn name(self) -> &'static str {
        match self {
            Self::Speed => "speed",
            Self::Torque => "torque",
            Self::Position => "position",
            Self::Mixed => "mixed",
        }
    }

    /// (state bounds on x = (q, q̇), control bounds on τ) for a 7-joint arm.
    pub fn bounds(self) -> (Vec<Bound>, Vec<Bound>) {
        let speed = |v: f64| {
            (0..7)
                .map(|i| Bound::symmetric(7 + i, v))
                .collect::<Vec<_>>()
        };
        let torque = |l: [f64; 7]| {
            l.iter()
                .enumerate()
                .map(|(i, l)| Bound::symmetric(i, *l))
                .collect::<Vec<_>>()
        };
        let q3 = Bound::new(2, f64::NEG_INFINITY, 0.8);
        match self {
            Self::Speed => (speed(0.5), vec![]),
            Self::Torque => (vec![], torque([6.0, 6.0, 6.0, 25.0, 3.0, 3.0, 3.0])),
            Self::Position => (vec![q3], vec![]),
            Self::Mixed => {
                let mut s = vec![q3];
                s.extend(speed(0.8));
                (s, torque([10.0, 10.0, 10.0, 25.0, 5.0, 5.0, 5.0]))
            }
        }
    }
}

impl ReachBounds {
    /// The largest bound violation of `y` in the bounds' own units (rad, rad/s, N·m):
    /// state bounds at knots 1..=T, control bounds at 0..T.
    pub fn violation(self, y: &Trajectory) -> f64 {
        let (state, control) = self.bounds();
        let out = |v: f64, b: &Bound| (b.lower - v).max(v - b.upper).max(0.0);
        let xs =
            y.xs.iter()
                .skip(1)
                .flat_map(|x| state.iter().map(|b| out(x[b.index], b)));
        let us =
            y.us.iter()
                .flat_map(|u| control.iter().map(|b| out(u[b.index], b)));
        xs.chain(us).fold(0.0, f64::max)
    }
}

/// The reach of horizon `horizon` on `model` with the variant's bounds, one constraint per
/// knot (boxes: closed-form z-steps; `through_qp_backend` restates them as polytopes so the
/// configured QP backend solves every z-step).
pub fn constrained_reach(
    model: Arc<Model>,
    horizon: usize,
    bounds: ReachBounds,
    through_qp_backend: bool,
) -> Result<(ReachProblem, Vec<Option<KnotConstraint>>), RobotError> {
    let reach = reach_problem_with(model, &ReachTask::issue5(horizon))?;
    let (state, control) = bounds.bounds();
    let (nx, nu) = (reach.problem.nx(), reach.problem.nu());
    let constraints = state_and_control_bounds(nx, nu, horizon, &state, &control)?;
    let constraints = if through_qp_backend {
        through_backend(constraints)
    } else {
        constraints
    };
    Ok((reach, constraints))
}

/// How a solve of the constrained reach ended, measured the same way by the tests and the
/// benchmark example.
#[derive(Debug, Clone)]
pub struct ReachSolve {
    /// The ADMM's report.
    pub report: SolveReport,
    /// The model cost of the returned plan.
    pub cost: f64,
    /// Its largest bound violation, in the bounds' units ([`ReachBounds::violation`]).
    pub violation: f64,
    /// Its largest dynamics gap.
    pub gap: f64,
    /// Wall-clock time of the solve (s).
    pub seconds: f64,
}

/// Solves the reach of [`constrained_reach`] from its warm start with `shooting` and, for
/// `route = Some(kind)`, every z-step through that QP backend (tolerances 1e-10; `None`: the
/// closed-form clamp).
pub fn solve_constrained_reach(
    model: Arc<Model>,
    horizon: usize,
    bounds: ReachBounds,
    shooting: ShootingKind,
    route: Option<QpBackendKind>,
    settings: AdmmSettings,
) -> Result<ReachSolve, Box<dyn std::error::Error + Send + Sync>> {
    solve_constrained_reach_with(model, horizon, bounds, shooting, route, settings, true)
}

/// [`solve_constrained_reach`] with the linearized mode's active-set guess of the z-step on
/// or off (`Admm::set_active_set_guess`; off, every z-step whose input leaves the set goes
/// through the backend).
pub fn solve_constrained_reach_with(
    model: Arc<Model>,
    horizon: usize,
    bounds: ReachBounds,
    shooting: ShootingKind,
    route: Option<QpBackendKind>,
    settings: AdmmSettings,
    active_set_guess: bool,
) -> Result<ReachSolve, Box<dyn std::error::Error + Send + Sync>> {
    let (mut reach, constraints) = constrained_reach(model, horizon, bounds, route.is_some())?;
    let qp = QpSettings {
        eps_abs: 1e-10,
        eps_rel: 1e-10,
        ..QpSettings::default()
    };
    let kind = route.unwrap_or_default();
    reach.problem.set_constraints(constraints)?;
    let mut admm = Admm::<Shooting, Box<dyn QpBackend>>::new(
        Shooting::new(shooting, ShootingSettings::default()),
        || make_backend(kind, &qp),
        &reach.problem,
        settings,
    )?;
    admm.set_active_set_guess(active_set_guess);
    let mut y = reach.warm_start.clone();
    let start = Instant::now();
    let report = admm.solve(&mut reach.problem, &mut y)?.report;
    let seconds = start.elapsed().as_secs_f64();
    let cost = reach.problem.calc(&y)?;
    let gap = max_gap(&reach.problem, &y, &mut KktScratch::default());
    Ok(ReachSolve {
        violation: bounds.violation(&y),
        report,
        cost,
        gap,
        seconds,
    })
}

/// CSQP's optimal cost of the variant at T = 30, from the fixture
/// `problems/tests/fixtures/constrained_reach.json`.
pub fn reference_cost(
    bounds: ReachBounds,
) -> Result<f64, Box<dyn std::error::Error + Send + Sync>> {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/constrained_reach.json"
    );
    let text = std::fs::read_to_string(path).map_err(|e| format!("reading {path}: {e}"))?;
    let v: serde_json::Value = serde_json::from_str(&text)?;
    v["variants"][bounds.name()]["csqp"]["cost"]
        .as_f64()
        .ok_or_else(|| format!("{path}: no CSQP cost for {}", bounds.name()).into())
}
