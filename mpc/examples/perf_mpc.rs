//! Profiling driver: `perf_mpc T CALLS [paper]` builds Scenario 1's ToMPC controller (the
//! bench scene: a ball beside the reach), makes its cold first call, then `CALLS` warm calls
//! inside `measured_calls` (for `callgrind --toggle-collect='*measured_calls*'`), each one knot
//! later from the same measured state, as the `tompc_cycle` bench does. `paper` selects the
//! ADMM's paper mode instead of the linearized one. Prints the last call's iterations.

#[path = "../benches/common/mod.rs"]
mod common;

use common::{scenario_one, Scene};
use std::hint::black_box;
use tompc_admm::AdmmMode;
use tompc_mpc::{Mpc, TompcMpc};
use tompc_problems::panda::TompcConfig;

#[inline(never)]
fn measured_calls(mpc: &mut Mpc<TompcMpc>, x0: &[f64], dt: f64, calls: usize) -> usize {
    let mut iterations = 0;
    for k in 1..=calls {
        let out = mpc.step(k as f64 * dt, x0).expect("warm call");
        iterations = black_box(out.solve.iterations);
    }
    iterations
}

fn main() {
    let mut args = std::env::args().skip(1);
    let horizon: usize = args.next().map_or(30, |a| a.parse().expect("T"));
    let calls: usize = args.next().map_or(20, |a| a.parse().expect("CALLS"));
    let paper = args.next().is_some_and(|a| a == "paper");
    let scene: Scene = scenario_one();
    let mut config = TompcConfig::default();
    config.task.horizon = horizon;
    config.task.avoidance.margin = 0.002;
    if paper {
        config.solver.admm.mode = AdmmMode::Paper;
    }
    let (ball, goal, x0) = (scene.ball, Box::new(scene.goal), scene.x0);
    let mut mpc = Mpc::tompc(scene.model, &config, vec![ball], goal, &x0).expect("controller");
    mpc.step(0.0, &x0).expect("first (cold) call");
    let iterations = measured_calls(&mut mpc, &x0, config.task.dt, calls);
    println!("T = {horizon}, {calls} warm calls, last call {iterations} iterations");
}
