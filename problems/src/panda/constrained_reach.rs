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
        self.case(30).bounds()
    }

    /// The largest bound violation of `y` in the bounds' own units (rad, rad/s, N·m):
    /// state bounds at knots 1..=T, control bounds at 0..T.
    pub fn violation(self, y: &Trajectory) -> f64 {
        self.case(30).violation(y)
    }

    /// The variant as a [`ReachCase`] of horizon `horizon` from the comparison's q0.
    pub fn case(self, horizon: usize) -> ReachCase {
        let q3 = vec![(2, 0.8)];
        let (speed, torque, q_upper) = match self {
            Self::Speed => (Some(vec![0.5; 7]), None, vec![]),
            Self::Torque => (None, Some(vec![6.0, 6.0, 6.0, 25.0, 3.0, 3.0, 3.0]), vec![]),
            Self::Position => (None, None, q3),
            Self::Mixed => (
                Some(vec![0.8; 7]),
                Some(vec![10.0, 10.0, 10.0, 25.0, 5.0, 5.0, 5.0]),
                q3,
            ),
        };
        ReachCase {
            horizon,
            q0: None,
            speed,
            torque,
            q_upper,
        }
    }
}

/// A constrained reach: its horizon, start configuration and bounds, as the generator script
/// states them (`bench/constrained/generate_fixtures.py`): |q̇ᵢ| ≤ speed_i, |τᵢ| ≤ torque_i,
/// q_j ≤ upper for each (j, upper) of `q_upper`.
#[derive(Debug, Clone, PartialEq)]
pub struct ReachCase {
    /// Running knots T.
    pub horizon: usize,
    /// Start configuration (`None`: the comparison's q0).
    pub q0: Option<Vec<f64>>,
    /// Joint speed limits (rad/s), one per joint.
    pub speed: Option<Vec<f64>>,
    /// Torque limits (N·m), one per joint.
    pub torque: Option<Vec<f64>>,
    /// Upper position bounds (joint index, rad).
    pub q_upper: Vec<(usize, f64)>,
}

impl ReachCase {
    /// (state bounds on x = (q, q̇), control bounds on τ): the position bounds, then the speeds.
    pub fn bounds(&self) -> (Vec<Bound>, Vec<Bound>) {
        let mut state: Vec<Bound> = self
            .q_upper
            .iter()
            .map(|&(j, u)| Bound::new(j, f64::NEG_INFINITY, u))
            .collect();
        if let Some(speed) = &self.speed {
            state.extend(
                speed
                    .iter()
                    .enumerate()
                    .map(|(i, v)| Bound::symmetric(7 + i, *v)),
            );
        }
        let control = self.torque.as_ref().map_or_else(Vec::new, |l| {
            l.iter()
                .enumerate()
                .map(|(i, l)| Bound::symmetric(i, *l))
                .collect()
        });
        (state, control)
    }

    /// The largest bound violation of `y` in the bounds' own units: state bounds at knots
    /// 1..=T, control bounds at 0..T.
    pub fn violation(&self, y: &Trajectory) -> f64 {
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

    /// A case as the generator writes its `bounds` entry.
    pub fn from_json(v: &serde_json::Value) -> Result<Self, String> {
        let list = |key: &str| -> Result<Option<Vec<f64>>, String> {
            match &v[key] {
                serde_json::Value::Null => Ok(None),
                serde_json::Value::Array(a) => a
                    .iter()
                    .map(|x| x.as_f64().ok_or(format!("{key}: not a number")))
                    .collect::<Result<Vec<_>, _>>()
                    .map(Some),
                _ => Err(format!("{key}: not a list")),
            }
        };
        let q_upper = match &v["q_upper"] {
            serde_json::Value::Array(a) => a
                .iter()
                .map(|p| match (p[0].as_u64(), p[1].as_f64()) {
                    (Some(j), Some(u)) => Ok((j as usize, u)),
                    _ => Err("q_upper: need [joint, bound] pairs".to_string()),
                })
                .collect::<Result<Vec<_>, _>>()?,
            _ => vec![],
        };
        Ok(Self {
            horizon: v["horizon"].as_u64().map_or(30, |h| h as usize),
            q0: list("q0")?,
            speed: list("speed")?,
            torque: list("torque")?,
            q_upper,
        })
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
    constrained_reach_case(model, &bounds.case(horizon), through_qp_backend)
}

/// [`constrained_reach`] of any [`ReachCase`].
pub fn constrained_reach_case(
    model: Arc<Model>,
    case: &ReachCase,
    through_qp_backend: bool,
) -> Result<(ReachProblem, Vec<Option<KnotConstraint>>), RobotError> {
    let horizon = case.horizon;
    let mut task = ReachTask::issue5(horizon);
    if let Some(q0) = &case.q0 {
        task.q0.clone_from(q0);
    }
    let reach = reach_problem_with(model, &task)?;
    let (state, control) = case.bounds();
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
    /// The returned plan.
    pub plan: Trajectory,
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
    solve_reach_case_with(
        model,
        &bounds.case(horizon),
        shooting,
        route,
        settings,
        true,
    )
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
    solve_reach_case_with(
        model,
        &bounds.case(horizon),
        shooting,
        route,
        settings,
        active_set_guess,
    )
}

/// [`solve_constrained_reach`] of any [`ReachCase`].
pub fn solve_reach_case(
    model: Arc<Model>,
    case: &ReachCase,
    shooting: ShootingKind,
    route: Option<QpBackendKind>,
    settings: AdmmSettings,
) -> Result<ReachSolve, Box<dyn std::error::Error + Send + Sync>> {
    solve_reach_case_with(model, case, shooting, route, settings, true)
}

/// [`solve_reach_case`] with the active-set guess on or off.
pub fn solve_reach_case_with(
    model: Arc<Model>,
    case: &ReachCase,
    shooting: ShootingKind,
    route: Option<QpBackendKind>,
    settings: AdmmSettings,
    active_set_guess: bool,
) -> Result<ReachSolve, Box<dyn std::error::Error + Send + Sync>> {
    let (mut reach, constraints) = constrained_reach_case(model, case, route.is_some())?;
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
        violation: case.violation(&y),
        plan: y,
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

/// CSQP's termination tolerance in the fixtures' generator (`TOL`).
const CSQP_TOLERANCE: f64 = 1e-8;

/// A held-out case and CSQP's result on it.
#[derive(Debug, Clone)]
pub struct UnseenCase {
    /// The generator's name of the case.
    pub name: String,
    /// The problem.
    pub case: ReachCase,
    /// CSQP's final cost (tolerance 1e-8, QP 1e-10, at most 200 iterations).
    pub csqp_cost: f64,
    /// CSQP met its termination tolerance (its KKT measure ≤ 1e-8, the generator's): the
    /// cost is an optimum. Otherwise CSQP stopped at its iteration cap and the cost is only
    /// an upper bound (mixed-T50 stopped at KKT 4.6e-7, 1.2e-4 above the KKT point tompc
    /// finds, from which CSQP itself takes no step: `bench/constrained/run.sh --check-plan`).
    pub csqp_converged: bool,
}

/// The held-out cases of `problems/tests/fixtures/constrained_reach_unseen.json` (written by
/// `bench/constrained/run.sh --unseen`).
pub fn unseen_cases() -> Result<Vec<UnseenCase>, Box<dyn std::error::Error + Send + Sync>> {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/constrained_reach_unseen.json"
    );
    let text = std::fs::read_to_string(path).map_err(|e| format!("reading {path}: {e}"))?;
    let v: serde_json::Value = serde_json::from_str(&text)?;
    let cases = v["cases"]
        .as_object()
        .ok_or_else(|| format!("{path}: no cases"))?;
    cases
        .iter()
        .map(|(name, c)| {
            let case = ReachCase::from_json(&c["bounds"]).map_err(|e| format!("{name}: {e}"))?;
            let cost = c["csqp"]["cost"]
                .as_f64()
                .ok_or_else(|| format!("{path}: no CSQP cost for {name}"))?;
            let kkt = c["csqp"]["kkt"].as_f64().unwrap_or(f64::INFINITY);
            Ok(UnseenCase {
                name: name.clone(),
                case,
                csqp_cost: cost,
                csqp_converged: kkt <= CSQP_TOLERANCE,
            })
        })
        .collect()
}
