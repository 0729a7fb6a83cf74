//! `tompc`: the command-line program of the tompc framework.
//!
//! Today it solves the small built-in problems with any shooting solver (`tompc solve`) and
//! inspects URDF files (`tompc inspect-urdf`). The ToMPC scenarios join as they land.

use anyhow::{Context, Result};
use clap::{Parser, Subcommand, ValueEnum};
use std::time::Instant;
use tompc_core::{Dynamics, Problem, ShootingSettings, ShootingSolver, Trajectory};
use tompc_ddp::{AnyShooting, ShootingKind};
use tompc_problems::{cartpole_swing_up, pendulum_swing_up, CartPole, Pendulum};

#[derive(Parser)]
#[command(
    name = "tompc",
    version,
    about = "Constrained optimal control and MPC for robots"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Solve a built-in swing-up problem and print the per-iteration log.
    Solve {
        /// Which problem.
        #[arg(long, value_enum, default_value_t = DemoProblem::Cartpole)]
        problem: DemoProblem,
        /// Which shooting solver.
        #[arg(long, value_enum, default_value_t = Solver::Fddp)]
        solver: Solver,
        /// Number of knots T (Δt = 0.05 s).
        #[arg(long, default_value_t = 60)]
        horizon: usize,
        /// Iteration budget.
        #[arg(long, default_value_t = 200)]
        max_iterations: usize,
    },
    /// Print a URDF's joint tree, masses, limits, collision primitives and warnings.
    InspectUrdf {
        /// Path of the URDF file.
        file: std::path::PathBuf,
    },
}

#[derive(Clone, Copy, ValueEnum)]
enum DemoProblem {
    Pendulum,
    Cartpole,
}

#[derive(Clone, Copy, ValueEnum)]
enum Solver {
    Fddp,
    Ddp,
    Ilqr,
}

impl From<Solver> for ShootingKind {
    fn from(s: Solver) -> Self {
        match s {
            Solver::Fddp => ShootingKind::Fddp,
            Solver::Ddp => ShootingKind::Ddp,
            Solver::Ilqr => ShootingKind::Ilqr,
        }
    }
}

fn run_solve<D: Dynamics>(
    mut problem: Problem<D>,
    solver: Solver,
    max_iterations: usize,
) -> Result<()> {
    let settings = ShootingSettings {
        max_iterations,
        ..ShootingSettings::default()
    };
    let mut solver = AnyShooting::new(solver.into(), settings);
    let u0 = vec![0.0; problem.nu()];
    let mut traj = Trajectory::constant(problem.x0(), &u0, problem.horizon());
    let start = Instant::now();
    let report = solver.solve(&mut problem, None, &mut traj)?;
    let elapsed = start.elapsed();
    println!(
        "{:>5} {:>14} {:>10} {:>10} {:>8} {:>9}",
        "iter", "cost", "gap", "stop", "step", "reg"
    );
    for l in solver.log() {
        println!(
            "{:>5} {:>14.6e} {:>10.2e} {:>10.2e} {:>8.4} {:>9.1e}",
            l.iteration, l.cost, l.gap, l.stop, l.step, l.regularization
        );
    }
    println!(
        "{}: {:?} after {} iterations, cost {:.6e}, {:.3} ms",
        solver.name(),
        report.status,
        report.iterations,
        report.cost,
        elapsed.as_secs_f64() * 1e3
    );
    if let Some(x) = traj.xs.last() {
        println!("final state: {x:.4?}");
    }
    Ok(())
}

fn main() -> Result<()> {
    let cli = Cli::parse();
    match cli.command {
        Command::Solve {
            problem,
            solver,
            horizon,
            max_iterations,
        } => {
            anyhow::ensure!(horizon > 0, "the horizon must be at least 1");
            match problem {
                DemoProblem::Pendulum => run_solve(
                    pendulum_swing_up(Pendulum::default(), horizon)?,
                    solver,
                    max_iterations,
                ),
                DemoProblem::Cartpole => run_solve(
                    cartpole_swing_up(CartPole::default(), horizon)?,
                    solver,
                    max_iterations,
                ),
            }
        }
        Command::InspectUrdf { file } => {
            let model = tompc_multibody::Model::from_urdf_file(&file)
                .with_context(|| format!("reading {}", file.display()))?;
            print!("{}", model.summary());
            Ok(())
        }
    }
}
