//! The README's custom problem (examples/src/lib.rs) under MPC in closed loop: a goal moving at
//! 0.2 m/s, FDDP planning every 50 ms to reach it at the horizon's end; the plant, the same
//! unicycle at 1 ms, follows with the FDDP gains. Run: `cargo run --release --example custom_mpc`.

use tompc_core::*;
use tompc_ddp::Shooting;
use tompc_examples::{Goal, Unicycle};
use tompc_mpc::{ControllerSettings, Mpc, PlantController, ProblemMpc, Unconstrained};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let (horizon, model) = (20, std::sync::Arc::new(Unicycle { dt: 0.05 }));
    let effort = || CostSum::new(3, 2).with("effort", ControlResidual::new(vec![0.0; 2]), 1e-2);
    let stages = (0..horizon).map(|_| Ok(Stage::new(model.clone(), effort()?)));
    let stages = stages.collect::<Result<Vec<_>, ModelError>>()?;
    let mut terminal = CostSum::new(3, 0);
    let goal = terminal.add("goal", Goal([0.0; 3]), Activation::unit(3), 1e3)?; // a typed handle
    let problem = Problem::new(vec![0.0; 3], stages, TerminalStage::new(model, terminal))?;
    let target = |t: f64| [0.5 + 0.2 * t, 0.5, 0.0];
    let references = move |t, k, cost: &mut CostSum<()>| match k == horizon {
        true => cost.residual_mut(goal).map(|g| g.0 = target(t)), // the terminal goal, at t + TΔt
        false => Ok(()),
    };
    let mpc = ProblemMpc::new(problem, Unconstrained(Shooting::default()), 0.05)?;
    let mpc = Mpc::new(mpc.with_references(references));
    let mut controller = PlantController::new(mpc, ControllerSettings::default())?; // 1 ms ticks
    let (plant, mut x, mut next) = (Unicycle { dt: 1e-3 }, [0.0; 3], [0.0; 3]);
    for step in 0..=6000 {
        let t = step as f64 * 1e-3;
        let d = (x[0] - target(t)[0]).hypot(x[1] - target(t)[1]);
        if step % 500 == 0 {
            println!("t = {t:.1} s: {d:.3} m to the goal");
        }
        plant.calc(&mut (), &x, &controller.tick(t, &x)?.u, &mut next)?;
        x = next;
    }
    let s = controller.stats();
    println!("{} MPC calls, {} capped", s.mpc_calls, s.capped_calls);
    Ok(())
}
