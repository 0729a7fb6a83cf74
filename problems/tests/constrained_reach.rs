//! The constrained Panda reach (T = 30, bounds active at the optimum) against the
//! optima of mim-solvers' CSQP (tolerance 1e-8) and Crocoddyl's BoxFDDP stored in
//! `tests/fixtures/constrained_reach.json` (written by `bench/constrained/run.sh`; no Python
//! here). In the linearized mode every shooting solver through the closed-form clamp and the
//! dense backend, and FDDP through Clarabel and OSQP (boxes restated as polytopes), ends
//! `Converged` at the reference cost to 1e-9 (relative) with violation and gaps ≤ 1e-7; any
//! other solve here either reaches the reference cost to 1e-6 with violation and gaps ≤ 1e-6
//! or reports a status other than `Converged`.

use std::sync::Arc;
use tompc_admm::{AdmmSettings, Status};
use tompc_core::kkt::{max_gap, KktScratch};
use tompc_core::Trajectory;
use tompc_ddp::ShootingKind;
use tompc_multibody::Model;
use tompc_problems::panda::{
    constrained_reach, reference_cost, solve_constrained_reach_with, ReachBounds,
};
use tompc_qp_backends::QpBackendKind;

const HORIZON: usize = 30;
const SOLVERS: [ShootingKind; 3] = [ShootingKind::Fddp, ShootingKind::Ddp, ShootingKind::Ilqr];

fn fixture() -> serde_json::Value {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/constrained_reach.json"
    );
    serde_json::from_str(&std::fs::read_to_string(path).expect("fixture file")).expect("JSON")
}

fn model() -> Arc<Model> {
    Arc::new(
        Model::from_urdf_file(concat!(env!("CARGO_MANIFEST_DIR"), "/assets/panda.urdf")).unwrap(),
    )
}

fn trajectory(v: &serde_json::Value) -> Trajectory {
    let rows = |key: &str| -> Vec<Vec<f64>> {
        v[key]
            .as_array()
            .unwrap()
            .iter()
            .map(|r| {
                r.as_array()
                    .unwrap()
                    .iter()
                    .map(|x| x.as_f64().unwrap())
                    .collect()
            })
            .collect()
    };
    Trajectory {
        xs: rows("xs"),
        us: rows("us"),
    }
}

/// The tolerances asked of every solve here; ρ and everything else are the defaults.
fn tight() -> AdmmSettings {
    AdmmSettings {
        primal_tolerance: 1e-7,
        dual_tolerance: 1e-7,
        stationarity_tolerance: 1e-7,
        max_iterations: 20_000,
        max_linearizations: 500,
        ..AdmmSettings::linearized()
    }
}

struct Outcome {
    status: Status,
    rel: f64,
    violation: f64,
    gap: f64,
}

fn solve(
    variant: ReachBounds,
    shooting: ShootingKind,
    route: Option<QpBackendKind>,
    settings: AdmmSettings,
) -> Outcome {
    solve_guessing(variant, shooting, route, settings, true)
}

/// [`solve`] with the z-step's active-set guess on or off (off: the backend answers every
/// z-step whose input leaves the set).
fn solve_guessing(
    variant: ReachBounds,
    shooting: ShootingKind,
    route: Option<QpBackendKind>,
    settings: AdmmSettings,
    guess: bool,
) -> Outcome {
    let o =
        solve_constrained_reach_with(model(), HORIZON, variant, shooting, route, settings, guess)
            .expect("the constrained reach solves");
    let reference = reference_cost(variant).unwrap();
    let rel = (o.cost - reference).abs() / reference;
    eprintln!(
        "{} {shooting:?} {}: {:?} after {} iterations / {} linearisations, cost rel {rel:.1e}, \
         violation {:.1e}, gap {:.1e}, stationarity {:.1e}",
        variant.name(),
        route.map_or("box", |k| k.name()),
        o.report.status,
        o.report.iterations,
        o.report.linearizations,
        o.violation,
        o.gap,
        o.report.kkt.map_or(f64::NAN, |k| k.stationarity)
    );
    Outcome {
        status: o.report.status,
        rel,
        violation: o.violation,
        gap: o.gap,
    }
}

/// `Converged` means the reference optimum.
fn assert_honest(o: &Outcome, what: &str) {
    if o.status == Status::Converged {
        assert!(
            o.rel <= 1e-6 && o.violation <= 1e-6 && o.gap <= 1e-6,
            "{what}: Converged at cost rel {:e}, violation {:e}, gap {:e}",
            o.rel,
            o.violation,
            o.gap
        );
    }
}

/// `Converged`, at the reference optimum: cost to 1e-9, violation and gap ≤ 1e-7.
fn assert_optimum(o: &Outcome, what: &str) {
    assert_honest(o, what);
    assert_eq!(o.status, Status::Converged, "{what}");
    assert!(
        o.rel <= 1e-9 && o.violation <= 1e-7 && o.gap <= 1e-7,
        "{what}: cost rel {:e}, violation {:e}, gap {:e}",
        o.rel,
        o.violation,
        o.gap
    );
}

/// Every solver through the closed-form clamp and the dense backend, and FDDP through
/// Clarabel and OSQP (when built), reach the optimum: the polytopes' rows far from their
/// bounds leave the split as the boxes' do, and a z-step whose input holds the set, or whose
/// active set the last one predicts, needs no backend call.
fn every_solver_and_route(variant: ReachBounds) {
    for shooting in SOLVERS {
        for route in [None, Some(QpBackendKind::Dense)] {
            let o = solve(variant, shooting, route, tight());
            assert_optimum(&o, &format!("{} {shooting:?} {route:?}", variant.name()));
        }
    }
    for kind in [QpBackendKind::Clarabel, QpBackendKind::Osqp] {
        if !kind.is_available() {
            continue;
        }
        let o = solve(variant, ShootingKind::Fddp, Some(kind), tight());
        assert_optimum(&o, &format!("{} Fddp {kind:?}", variant.name()));
    }
}

#[test]
fn the_fixture_is_this_problem() {
    let f = fixture();
    assert_eq!(f["horizon"].as_u64(), Some(HORIZON as u64));
    for variant in ReachBounds::ALL {
        let v = &f["variants"][variant.name()];
        let (mut reach, _) = constrained_reach(model(), HORIZON, variant, false).unwrap();
        let y = trajectory(&v["csqp"]);
        let ours = reach.problem.calc(&y).unwrap();
        let theirs = v["csqp"]["cost"].as_f64().unwrap();
        assert!(
            (ours - theirs).abs() <= 1e-9 * theirs,
            "{}: our cost of CSQP's optimum {ours} vs theirs {theirs}",
            variant.name()
        );
        // the same bounds: CSQP's optimum satisfies ours and lies on them
        assert!(variant.violation(&y) <= 1e-8, "{}", variant.name());
        assert!(v["csqp"]["active_bounds"].as_u64().unwrap() > 0);
        assert!(max_gap(&reach.problem, &y, &mut KktScratch::default()) <= 1e-8);
    }
    // BoxFDDP and CSQP agree where both apply (control bounds)
    let t = &f["variants"]["torque"];
    let (a, b) = (
        t["csqp"]["cost"].as_f64().unwrap(),
        t["boxfddp"]["cost"].as_f64().unwrap(),
    );
    assert!((a - b).abs() <= 1e-8 * a, "CSQP {a} vs BoxFDDP {b}");
}

#[test]
fn speed_bounds_reach_the_optimum() {
    // before polytope rows left the split, every row stayed in through a backend: ADMM's
    // slow tail on the inactive rows left stationarity at 4e-2 after 500 linearisations
    every_solver_and_route(ReachBounds::Speed);
}

#[test]
fn torque_bounds_reach_the_optimum() {
    every_solver_and_route(ReachBounds::Torque);
}

#[test]
fn position_bounds_reach_the_optimum() {
    every_solver_and_route(ReachBounds::Position);
}

#[test]
fn mixed_bounds_reach_the_optimum() {
    every_solver_and_route(ReachBounds::Mixed);
}

/// Without the active-set guess every z-step whose input leaves its polytope is the
/// backend's answer: each backend inside the ADMM reaches the optimum too (on the variants
/// where that is quick: Clarabel's interior point costs ~0.1 ms per call).
#[test]
fn every_backend_reaches_the_optimum_without_the_guess() {
    for kind in QpBackendKind::ALL {
        if !kind.is_available() {
            continue;
        }
        let o = solve_guessing(
            ReachBounds::Position,
            ShootingKind::Fddp,
            Some(kind),
            tight(),
            false,
        );
        assert_optimum(&o, &format!("position Fddp {kind:?} without the guess"));
    }
    let o = solve_guessing(
        ReachBounds::Torque,
        ShootingKind::Fddp,
        Some(QpBackendKind::Dense),
        tight(),
        false,
    );
    assert_optimum(&o, "torque Fddp Dense without the guess");
}

/// The paper's scheme stops on its residuals: never `Converged` away from the optimum.
#[test]
fn the_paper_mode_is_honest() {
    for variant in [ReachBounds::Torque, ReachBounds::Position] {
        let settings = AdmmSettings {
            max_iterations: 600,
            ..AdmmSettings {
                mode: tompc_admm::AdmmMode::Paper,
                ..tight()
            }
        };
        let o = solve(variant, ShootingKind::Fddp, None, settings);
        assert_honest(&o, &format!("paper {}", variant.name()));
    }
}

/// The library's default settings (the interior-point mode, nothing chosen): every shooting
/// solver through every set route (closed-form boxes, or the boxes restated as polytopes for
/// each QP backend in the build) ends `Converged` at CSQP's optimum on every variant.
#[test]
fn the_defaults_reach_the_optimum_on_every_route() {
    let routes = [
        None,
        Some(QpBackendKind::Dense),
        Some(QpBackendKind::Clarabel),
        Some(QpBackendKind::Osqp),
    ];
    for variant in ReachBounds::ALL {
        for shooting in SOLVERS {
            for route in routes
                .into_iter()
                .filter(|r| r.is_none_or(|k| k.is_available()))
            {
                let o = solve(variant, shooting, route, AdmmSettings::default());
                let what = format!("{} {shooting:?} {route:?}", variant.name());
                assert_eq!(o.status, Status::Converged, "{what}");
                assert!(o.rel <= 1e-9, "{what}: cost rel {:e}", o.rel);
                assert!(
                    o.violation <= 1e-7 && o.gap <= 1e-7,
                    "{what}: {:e} {:e}",
                    o.violation,
                    o.gap
                );
            }
        }
    }
}

/// The linearized mode's own defaults (only the mode chosen): loose tolerances, so a
/// `Converged` is an optimum to about their size.
#[test]
fn linearized_defaults_are_honest_too() {
    for variant in ReachBounds::ALL {
        let o = solve(
            variant,
            ShootingKind::Fddp,
            None,
            AdmmSettings::linearized(),
        );
        assert!(o.status.is_feasible(), "{}: {:?}", variant.name(), o.status);
        if o.status == Status::Converged {
            assert!(o.rel <= 1e-5, "{}: cost rel {:e}", variant.name(), o.rel);
        }
        assert!(
            o.violation <= 1e-2,
            "{}: violation {:e}",
            variant.name(),
            o.violation
        );
    }
}

/// The held-out cases (other horizons up to 50, tighter bounds, another start; CSQP's results
/// in `tests/fixtures/constrained_reach_unseen.json`) with the defaults, FDDP, closed-form and
/// dense routes. Measured: `position-q0b`, `speed-T50` and `speed-q0b-T40` end `Converged` at
/// CSQP's optimum; `mixed-T50`, whose warm start violates a torque bound so that its first
/// QPs are infeasible, ends `Converged` after the restoration, 1.2e-4 below CSQP's end
/// (CSQP stopped at its iteration cap); `torque-T40` reaches a feasible cost below CSQP's
/// (which also stops at its cap) but its stationarity converges slowly (`QpConverged`).
/// Every `Converged` is the optimum, every feasible end at least as good as CSQP's.
#[test]
fn the_defaults_on_the_held_out_cases() {
    let cases = tompc_problems::panda::unseen_cases().expect("the held-out fixture");
    assert!(cases.len() >= 5);
    let must_converge = ["position-q0b", "speed-T50", "speed-q0b-T40", "mixed-T50"];
    for c in &cases {
        for route in [None, Some(QpBackendKind::Dense)] {
            let o = tompc_problems::panda::solve_reach_case(
                model(),
                &c.case,
                ShootingKind::Fddp,
                route,
                AdmmSettings::default(),
            )
            .expect("solves");
            let name = &c.name;
            let rel = (o.cost - c.csqp_cost) / c.csqp_cost;
            if must_converge.contains(&name.as_str()) {
                assert_eq!(o.report.status, Status::Converged, "{name} {route:?}");
            }
            let feasible = o.violation <= 1e-7 && o.gap <= 1e-7;
            if o.report.status == Status::Converged {
                assert!(feasible, "{name} {route:?}: Converged but infeasible");
                if c.csqp_converged {
                    assert!(rel.abs() <= 1e-9, "{name} {route:?}: cost rel {rel:e}");
                }
            }
            if feasible {
                assert!(
                    rel <= 1e-9,
                    "{name} {route:?}: cost rel {rel:e} above CSQP's"
                );
            } else {
                // an end that holds neither the sets nor a certificate says why: its QPs
                // were not solved (mixed-T50's first linearisations are infeasible)
                assert!(
                    o.report.z_step_failures > 0,
                    "{name} {route:?}: {} with violation {:e} and no failed QP",
                    o.report.status,
                    o.violation
                );
            }
            if o.report.status == Status::Converged {
                assert_eq!(o.report.z_step_failures, 0, "{name} {route:?}");
            }
            // its first QPs are infeasible: the restoration solved them relaxed
            assert_eq!(
                o.report.relaxed_qps > 0,
                name == "mixed-T50",
                "{name} {route:?}: {} relaxed QPs",
                o.report.relaxed_qps
            );
        }
    }
}

/// A reach no plan can satisfy (torques of 2 N·m cannot hold the arm against gravity, and
/// speeds of 0.05 rad/s forbid falling): the solve returns within its budget, reports an
/// infeasible status (`Stalled`: the least-violating point it found), and says why (its
/// QPs were relaxed or not solved).
#[test]
fn an_infeasible_reach_says_so() {
    let case = tompc_problems::panda::ReachCase {
        horizon: 20,
        q0: None,
        speed: Some(vec![0.05; 7]),
        torque: Some(vec![2.0; 7]),
        q_upper: vec![],
    };
    let settings = AdmmSettings {
        max_iterations: 600,
        ..AdmmSettings::default()
    };
    let o =
        tompc_problems::panda::solve_reach_case(model(), &case, ShootingKind::Fddp, None, settings)
            .expect("an infeasible problem is a status, not an error");
    eprintln!(
        "{} after {} linearisations: violation {:e}, {} relaxed, {} failed",
        o.report.status,
        o.report.linearizations,
        o.violation,
        o.report.relaxed_qps,
        o.report.z_step_failures
    );
    assert!(!o.report.status.is_feasible(), "{}", o.report.status);
    assert!(o.violation > 1e-3, "violation {:e}", o.violation);
    assert!(o.report.relaxed_qps + o.report.z_step_failures > 0);
    // the restoration ends at the point where no step lowers the violation, not in inexact
    // ADMM iterations that wander off (they ended at 269 N·m, 13× the start's violation)
    assert_eq!(o.report.status, Status::Stalled);
    let (reach, _) =
        tompc_problems::panda::constrained_reach_case(model(), &case, false).expect("builds");
    let start = case.violation(&reach.warm_start);
    assert!(
        o.violation <= 1.1 * start,
        "violation {:e} against the start's {start:e}",
        o.violation
    );
}
