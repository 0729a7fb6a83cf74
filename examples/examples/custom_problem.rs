//! Defining your own optimal-control problem through the traits: a unicycle driven to a goal.
//! Run with `cargo run --release --example custom_problem`.

use faer::MatMut;
use std::sync::Arc;
use tompc_core::*;
use tompc_ddp::Shooting;

/// x = (px, py, heading), u = (speed, turn rate), explicit Euler with dt.
struct Unicycle {
    dt: f64,
}

impl Dynamics for Unicycle {
    type Data = ();
    fn nx(&self) -> usize {
        3
    }
    fn nu(&self) -> usize {
        2
    }
    fn create_data(&self) {}
    fn calc(&self, _: &mut (), x: &[f64], u: &[f64], xn: &mut [f64]) -> Result<(), ModelError> {
        let (s, c) = x[2].sin_cos();
        xn[0] = x[0] + self.dt * u[0] * c;
        xn[1] = x[1] + self.dt * u[0] * s;
        xn[2] = x[2] + self.dt * u[1];
        Ok(())
    }
    fn calc_diff(
        &self,
        _: &mut (),
        x: &[f64],
        u: &[f64],
        mut fx: MatMut<'_, f64>,
        mut fu: MatMut<'_, f64>,
    ) -> Result<(), ModelError> {
        let (s, c) = x[2].sin_cos();
        fx.fill(0.0);
        fu.fill(0.0);
        for i in 0..3 {
            fx[(i, i)] = 1.0;
        }
        fx[(0, 2)] = -self.dt * u[0] * s;
        fx[(1, 2)] = self.dt * u[0] * c;
        fu[(0, 0)] = self.dt * c;
        fu[(1, 0)] = self.dt * s;
        fu[(2, 1)] = self.dt;
        Ok(())
    }
}

fn main() -> std::process::ExitCode {
    tompc_examples::exit_code(run())
}

fn run() -> Result<(), Box<dyn std::error::Error>> {
    let (horizon, goal) = (40, vec![2.0, 1.0, 0.0]);
    let model = Arc::new(Unicycle { dt: 0.05 });
    let stages = (0..horizon)
        .map(|_| {
            let cost =
                CostSum::new(3, 2).with("effort", ControlResidual::new(vec![0.0; 2]), 1e-2)?;
            Ok(Stage::new(model.clone(), cost))
        })
        .collect::<Result<Vec<_>, ModelError>>()?;
    let terminal = CostSum::new(3, 0).with("goal", StateResidual::new(goal), 1e3)?;
    let mut problem = Problem::new(vec![0.0; 3], stages, TerminalStage::new(model, terminal))?;
    let mut traj = Trajectory::constant(problem.x0(), &[0.0, 0.0], horizon);
    let report = Shooting::default().solve(&mut problem, None, &mut traj)?; // FDDP
    println!(
        "{:?} in {} iterations, final state {:.3?}",
        report.status, report.iterations, traj.xs[horizon]
    );
    Ok(())
}
