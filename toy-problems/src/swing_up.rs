//! Ready nonlinear test problems: pendulum and cart-pole swing-up.

use crate::cartpole::CartPole;
use crate::pendulum::Pendulum;
use std::f64::consts::PI;
use std::sync::Arc;
use tompc_core::{
    Activation, ControlResidual, CostSum, Dynamics, ModelError, Problem, ProblemError, Stage,
    StateResidual, TerminalStage,
};

/// Errors building a ready problem.
#[derive(Debug, thiserror::Error)]
pub enum BuildError {
    /// A cost could not be built.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// The problem could not be assembled.
    #[error(transparent)]
    Problem(#[from] ProblemError),
}

/// Longest horizon of the ready problems (each knot holds its own workspace: a larger one is a
/// typo, not a problem to allocate for).
pub const MAX_HORIZON: usize = 100_000;

/// Weights of a swing-up: running state/control weights and terminal state weights.
fn swing_up<D: Dynamics + 'static>(
    dynamics: D,
    x0: Vec<f64>,
    goal: Vec<f64>,
    horizon: usize,
    running_state: Vec<f64>,
    control: f64,
    terminal_state: Vec<f64>,
) -> Result<Problem<D>, BuildError> {
    if !(1..=MAX_HORIZON).contains(&horizon) {
        return Err(ProblemError::InvalidSetting {
            name: "horizon",
            why: format!("{horizon} is outside 1..={MAX_HORIZON}"),
        }
        .into());
    }
    let nx = dynamics.nx();
    let nu = dynamics.nu();
    let dynamics = Arc::new(dynamics);
    let mut stages = Vec::with_capacity(horizon);
    for _ in 0..horizon {
        let mut cost = CostSum::new(nx, nu);
        cost.add(
            "state",
            StateResidual::new(goal.clone()),
            Activation::Quadratic {
                weights: running_state.clone(),
            },
            1.0,
        )?;
        cost.add(
            "control",
            ControlResidual::new(vec![0.0; nu]),
            Activation::unit(nu),
            control,
        )?;
        stages.push(Stage::new(dynamics.clone(), cost));
    }
    let mut terminal = CostSum::new(nx, 0);
    terminal.add(
        "goal",
        StateResidual::new(goal),
        Activation::Quadratic {
            weights: terminal_state,
        },
        1.0,
    )?;
    Ok(Problem::new(
        x0,
        stages,
        TerminalStage::new(dynamics, terminal),
    )?)
}

/// Pendulum from hanging down at rest to upright, over `horizon` knots of `pendulum.dt`.
pub fn pendulum_swing_up(
    pendulum: Pendulum,
    horizon: usize,
) -> Result<Problem<Pendulum>, BuildError> {
    swing_up(
        pendulum,
        vec![0.0, 0.0],
        vec![PI, 0.0],
        horizon,
        vec![0.01, 0.01],
        0.01,
        vec![100.0, 10.0],
    )
}

/// Cart-pole from hanging down at rest to upright above the origin.
pub fn cartpole_swing_up(
    cartpole: CartPole,
    horizon: usize,
) -> Result<Problem<CartPole>, BuildError> {
    swing_up(
        cartpole,
        vec![0.0, 0.0, 0.0, 0.0],
        vec![0.0, PI, 0.0, 0.0],
        horizon,
        vec![0.1, 0.1, 0.01, 0.01],
        0.001,
        vec![100.0, 100.0, 10.0, 10.0],
    )
}
