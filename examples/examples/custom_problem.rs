//! Defining your own optimal-control problem through the traits: a unicycle driven to a goal,
//! its speed bounded by a hard constraint on every stage, solved by ADMM over FDDP. The model
//! and the goal residual (the README's custom problem) are in this crate's library
//! (`examples/src/lib.rs`); their hand-written derivatives are checked against finite
//! differences (`core::numdiff`) first.
//! Run with `cargo run --release --example custom_problem`.

use faer::Mat;
use std::sync::Arc;
use tompc_admm::{Admm, AdmmMode, AdmmSettings};
use tompc_core::qp::QpSettings;
use tompc_core::*;
use tompc_ddp::Shooting;
use tompc_examples::{Goal, Unicycle};
use tompc_qp_backends::ClarabelBackend;

fn main() -> std::process::ExitCode {
    tompc_app::exit_code(run())
}

fn run() -> Result<(), Box<dyn std::error::Error>> {
    let (horizon, goal, max_speed) = (40, [1.2, 0.6, 0.0], 0.8);
    let model = Arc::new(Unicycle { dt: 0.05 });
    // the hand-written derivatives against central differences, before solving
    let (x, u) = ([0.3, -0.2, 0.7], [0.5, 0.1]);
    let f = numdiff::check_dynamics(model.as_ref(), &x, &u)?;
    let r = numdiff::check_terminal_residual(model.as_ref(), &Goal(goal), &x)?;
    f.check(1e-6)?;
    r.check(1e-6)?;
    let (f, r) = (f.max_error(), r.max_error());
    println!("derivatives match finite differences: dynamics to {f:.0e}, goal to {r:.0e}");
    // |speed| ≤ 0.8 at every stage: z = G (x, u) = u₀ in a box
    let speed_limit = || {
        let gu = Mat::from_fn(1, 2, |_, j| if j == 0 { 1.0 } else { 0.0 });
        let bounds = BoxSet {
            lower: vec![-max_speed],
            upper: vec![max_speed],
        };
        KnotConstraint::new(Mat::zeros(1, 3), gu, Box::new(bounds))
    };
    let stages = (0..horizon)
        .map(|_| {
            let cost =
                CostSum::new(3, 2).with("effort", ControlResidual::new(vec![0.0; 2]), 1e-2)?;
            Ok(Stage::new(model.clone(), cost).with_constraint(speed_limit()))
        })
        .collect::<Result<Vec<_>, ModelError>>()?;
    let terminal = CostSum::new(3, 0).with("goal", Goal(goal), 1e3)?;
    let mut problem = Problem::new(vec![0.0; 3], stages, TerminalStage::new(model, terminal))?;
    let settings = AdmmSettings {
        mode: AdmmMode::Linearized,
        max_iterations: 1000,
        stationarity_tolerance: 1e-3,
        ..AdmmSettings::paper()
    };
    let backend = || Ok(ClarabelBackend::new(QpSettings::default())); // sets without a closed form
    let mut admm = Admm::new(Shooting::default(), backend, &problem, settings)?;
    let mut traj = Trajectory::constant(problem.x0(), &[0.5, 0.0], horizon); // rolling forward
                                                                             // the solution borrows the plan, the gains, z and the multipliers in place
    let solution = admm.solve(&mut problem, &mut traj)?;
    let top = solution.us().iter().fold(0.0f64, |m, u| m.max(u[0].abs()));
    let last: Vec<String> = solution.xs()[horizon]
        .iter()
        .map(|v| format!("{v:.3}"))
        .collect();
    let at_limit = (0..horizon)
        .filter(|&t| {
            solution
                .multipliers(t)
                .is_some_and(|l| l.iter().any(|v| *v != 0.0))
        })
        .count();
    println!(
        "{} in {} ADMM iterations, top speed {top:.3} (limit {max_speed}, held at {at_limit} \
         knots), final state [{}]",
        solution.status,
        solution.iterations,
        last.join(", ")
    );
    Ok(())
}
