//! Property tests of every available backend on random convex QPs: agreement with the known
//! optimum (and so with each other), KKT conditions checked directly, infeasibility reported.

mod common;

use common::{feasible_qp, infeasible_qp};
use proptest::prelude::*;
use tompc_core::qp::{QpBackend, QpProblem, QpSettings, QpSolution, QpStatus};
use tompc_qp_backends::{make_backend, QpBackendKind};

/// Every backend of this build, with the tolerances used by the tests and the KKT tolerance
/// its answers are held to.
fn backends() -> Vec<(QpBackendKind, Box<dyn QpBackend>, f64)> {
    let mut out = Vec::new();
    for kind in QpBackendKind::ALL {
        if !kind.is_available() {
            continue;
        }
        let (settings, kkt_tol) = match kind {
            QpBackendKind::Dense => (QpSettings::default(), 1e-7),
            QpBackendKind::Clarabel => (
                QpSettings {
                    // The IPM's primal error is ~sqrt(gap / λmin(P)): a tight gap is needed for
                    // 1e-5 agreement on degenerate problems.
                    eps_abs: 1e-11,
                    eps_rel: 1e-11,
                    ..QpSettings::default()
                },
                1e-6,
            ),
            QpBackendKind::Osqp => (
                QpSettings {
                    // OSQP's termination test does not bound the primal error; at 1e-8 about one
                    // degenerate problem in 1500 ended 5e-5 away from the optimum.
                    eps_abs: 1e-9,
                    eps_rel: 1e-9,
                    max_iterations: Some(20_000),
                    ..QpSettings::default()
                },
                1e-5,
            ),
        };
        let backend = make_backend(kind, &settings).expect("available backend");
        out.push((kind, backend, kkt_tol));
    }
    out
}

fn solve(backend: &mut dyn QpBackend, qp: &QpProblem) -> QpSolution {
    backend.setup(qp).expect("valid problem");
    backend.solve().expect("backend runs").clone()
}

fn max_abs_diff(a: &faer::Col<f64>, b: &faer::Col<f64>) -> f64 {
    (0..a.nrows()).fold(0.0f64, |acc, i| acc.max((a[i] - b[i]).abs()))
}

proptest! {
    // A fixed seed keeps CI reproducible (a rare Clarabel stall on an infeasible draw, below,
    // once failed an unrelated CI run with a random seed).
    #![proptest_config(ProptestConfig {
        cases: 96,
        failure_persistence: None,
        rng_seed: proptest::test_runner::RngSeed::Fixed(0x7170_6261_636b),
        ..ProptestConfig::default()
    })]

    /// Random feasible convex QPs (SPD or PSD P, mixed equalities, one-sided, two-sided,
    /// infinite and redundant rows): each backend solves to the known optimum, backends agree,
    /// KKT holds.
    #[test]
    fn backends_agree_and_satisfy_kkt(seed in any::<u64>(), n in 1usize..=40, m in 0usize..=80, spd in any::<bool>()) {
        let g = feasible_qp(seed, n, m, spd);
        let scale = 1.0 + (0..n).fold(0.0f64, |a, j| a.max(g.qp.q[j].abs()));
        let mut objectives = Vec::new();
        let mut primals = Vec::new();
        for (kind, mut backend, kkt_tol) in backends() {
            let sol = solve(backend.as_mut(), &g.qp);
            if sol.status != QpStatus::Solved {
                // A reduced-accuracy answer (Clarabel's verified last iterate after it stalls at
                // its tight tolerance, OSQP's "inaccurate", the dense backend's slow proximal
                // convergence) must be close; only OSQP may stop at its iteration limit (ADMM
                // converges slowly on degenerate problems: weakly active or duplicated rows).
                // No backend may claim infeasibility or fail.
                let allowed = sol.status == QpStatus::SolvedInaccurate
                    || (kind == QpBackendKind::Osqp && sol.status == QpStatus::MaxIterations);
                prop_assert!(allowed, "{kind}: status {:?}", sol.status);
                if sol.status == QpStatus::SolvedInaccurate {
                    let rel = (sol.objective - g.f_opt).abs() / (1.0 + g.f_opt.abs());
                    prop_assert!(rel <= 1e-4, "{kind} inaccurate: objective rel error {rel:e}");
                }
                continue;
            }
            prop_assert!(sol.status.is_solved(), "{kind}: status {:?}", sol.status);
            let rel = (sol.objective - g.f_opt).abs() / (1.0 + g.f_opt.abs());
            prop_assert!(rel <= 1e-6, "{kind}: objective {} vs {} (rel {rel:e})", sol.objective, g.f_opt);
            if g.unique {
                // OSQP's residual-based termination does not bound the primal error on
                // degenerate problems: about one case in 4000 ends 4e-5 away at eps 1e-9 (its
                // objective and KKT residuals still pass), so OSQP is held to 1e-4 here.
                let primal_tol = if kind == QpBackendKind::Osqp { 1e-4 } else { 1e-5 };
                let dx = max_abs_diff(&sol.x, &g.x_opt);
                prop_assert!(dx <= primal_tol, "{kind}: primal off by {dx:e}");
            }
            let kkt = g.qp.kkt_residuals(sol.x.as_ref(), sol.y.as_ref());
            prop_assert!(kkt.primal <= kkt_tol * scale, "{kind}: primal residual {kkt:?}");
            prop_assert!(kkt.dual <= kkt_tol * scale * 10.0, "{kind}: dual residual {kkt:?}");
            prop_assert!(kkt.complementarity <= kkt_tol * scale * 10.0, "{kind}: complementarity {kkt:?}");
            objectives.push((kind, sol.objective));
            primals.push((kind, sol.x.clone()));
        }
        for w in objectives.windows(2) {
            let rel = (w[0].1 - w[1].1).abs() / (1.0 + w[0].1.abs());
            prop_assert!(rel <= 1e-6, "{} vs {}: objectives {} {}", w[0].0, w[1].0, w[0].1, w[1].1);
        }
        if g.unique {
            for w in primals.windows(2) {
                let osqp = w[0].0 == QpBackendKind::Osqp || w[1].0 == QpBackendKind::Osqp;
                let tol = if osqp { 1e-4 } else { 1e-5 };
                let dx = max_abs_diff(&w[0].1, &w[1].1);
                prop_assert!(dx <= tol, "{} vs {}: primal differ by {dx:e}", w[0].0, w[1].0);
            }
        }
    }

    /// Random primal-infeasible QPs are reported infeasible by every backend, never "solved".
    #[test]
    fn infeasible_problems_are_reported(seed in any::<u64>(), n in 1usize..=40, m in 0usize..=80, spd in any::<bool>()) {
        let qp = infeasible_qp(seed, n, m, spd);
        for (kind, mut backend, _) in backends() {
            let sol = solve(backend.as_mut(), &qp);
            prop_assert!(!sol.status.is_solved(), "{kind}: wrongly solved");
            if kind == QpBackendKind::Clarabel
                && matches!(sol.status, QpStatus::NumericalError | QpStatus::MaxIterations)
            {
                // About one PSD case in 5000: Clarabel diverges along a nearly flat direction
                // and stops "solved" far outside the feasible set; the backend's own
                // feasibility check turns that into NumericalError. Rarer still (seed
                // 6981981515424753404, n = 19, m = 2, PSD), it runs out of iterations before
                // its infeasibility certificate converges. Not solved, but no certificate.
                continue;
            }
            prop_assert_eq!(sol.status, QpStatus::PrimalInfeasible, "{}", kind);
        }
    }

    /// The dense backend's hot start across data updates gives the same answer as a fresh solve.
    #[test]
    fn dense_updates_match_fresh_setup(seed in any::<u64>(), n in 1usize..=20, m in 0usize..=40, spd in any::<bool>()) {
        let first = feasible_qp(seed, n, m, spd);
        let second = feasible_qp(seed.wrapping_add(1), n, m, spd);
        let mut hot = make_backend(QpBackendKind::Dense, &QpSettings::default()).expect("dense");
        hot.setup(&first.qp).expect("setup");
        prop_assert!(hot.solve().expect("solve").status.is_solved());
        hot.update(&second.qp).expect("update");
        let sol = hot.solve().expect("solve").clone();
        prop_assert!(sol.status.is_solved(), "status {:?}", sol.status);
        let rel = (sol.objective - second.f_opt).abs() / (1.0 + second.f_opt.abs());
        prop_assert!(rel <= 1e-6, "objective rel error {rel:e}");
    }
}
