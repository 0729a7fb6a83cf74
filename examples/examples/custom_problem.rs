//! Defining your own optimal-control problem through the traits: a unicycle driven to a goal,
//! its speed bounded by a hard constraint on every stage, solved by ADMM over FDDP. The
//! hand-written derivatives of the dynamics and of the goal residual are checked against
//! finite differences (`core::numdiff`) first.
//! Run with `cargo run --release --example custom_problem`.

use faer::{Mat, MatMut};
use std::f64::consts::TAU;
use std::sync::Arc;
use tompc_admm::{Admm, AdmmMode, AdmmSettings};
use tompc_core::qp::QpSettings;
use tompc_core::*;
use tompc_ddp::Shooting;
use tompc_qp_backends::ClarabelBackend;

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

/// The goal (px, py, heading), the heading error wrapped to (−π, π]: a full turn is no error.
struct Goal([f64; 3]);

impl Residual<()> for Goal {
    fn dim(&self) -> usize {
        3
    }
    fn calc(&self, _: &(), x: &[f64], _: &[f64], r: &mut [f64]) -> Result<(), ModelError> {
        for ((r, x), g) in r.iter_mut().zip(x).zip(&self.0) {
            *r = x - g;
        }
        r[2] -= TAU * (r[2] / TAU).round();
        Ok(())
    }
    fn calc_diff(
        &self,
        _: &(),
        _: &[f64],
        _: &[f64],
        mut rx: MatMut<'_, f64>,
        _: MatMut<'_, f64>,
    ) -> Result<(), ModelError> {
        rx.fill(0.0);
        for i in 0..3 {
            rx[(i, i)] = 1.0;
        }
        Ok(())
    }
}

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
        ..AdmmSettings::default()
    };
    let backend = || Ok(ClarabelBackend::new(QpSettings::default())); // sets without a closed form
    let mut admm = Admm::new(Shooting::default(), backend, &problem, settings)?;
    let mut traj = Trajectory::constant(problem.x0(), &[0.5, 0.0], horizon); // rolling forward
    let report = admm.solve(&mut problem, &mut traj)?;
    let top = traj.us.iter().fold(0.0f64, |m, u| m.max(u[0].abs()));
    let last: Vec<String> = traj.xs[horizon].iter().map(|v| format!("{v:.3}")).collect();
    println!(
        "{} in {} ADMM iterations, top speed {top:.3} (limit {max_speed}), final state [{}]",
        report.status,
        report.iterations,
        last.join(", ")
    );
    Ok(())
}
