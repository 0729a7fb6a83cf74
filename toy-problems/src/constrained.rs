//! Constrained versions of the small problems, for ADMM demos, tests and benches.

use crate::cartpole::CartPole;
use crate::pendulum::Pendulum;
use crate::swing_up::{cartpole_swing_up, pendulum_swing_up, BuildError};
use faer::Mat;
use tompc_core::KnotConstraint;
use tompc_core::{BoxSet, PolytopeSet, Problem};

/// Constraints `lo ≤ x[state_index] ≤ hi` at every knot and `|u| ≤ u_max` at every running
/// knot, as one set per knot; `as_polytope` sends them through the QP backend instead of the
/// closed-form projection.
fn state_and_control_limits(
    horizon: usize,
    nx: usize,
    state_index: usize,
    state_limit: f64,
    u_max: f64,
    as_polytope: bool,
) -> Vec<Option<KnotConstraint>> {
    (0..=horizon)
        .map(|t| {
            let nu = usize::from(t < horizon);
            let mut gx = Mat::zeros(1 + nu, nx);
            let mut gu = Mat::zeros(1 + nu, nu);
            gx[(0, state_index)] = 1.0;
            let (mut lower, mut upper) = (vec![-state_limit], vec![state_limit]);
            if nu == 1 {
                gu[(1, 0)] = 1.0;
                lower.push(-u_max);
                upper.push(u_max);
            }
            let n = lower.len();
            let set: Box<dyn tompc_core::ConstraintSet> = if as_polytope {
                Box::new(PolytopeSet {
                    lower: vec![f64::NEG_INFINITY; n],
                    upper: vec![f64::INFINITY; n],
                    rows: Mat::identity(n, n),
                    row_lower: lower,
                    row_upper: upper,
                    cost: None,
                })
            } else {
                Box::new(BoxSet { lower, upper })
            };
            Some(KnotConstraint::new(gx, gu, set))
        })
        .collect()
}

/// Pendulum swing-up with `|θ̇| ≤ speed` and `|u| ≤ torque`.
pub fn pendulum_with_limits(
    horizon: usize,
    speed: f64,
    torque: f64,
    as_polytope: bool,
) -> Result<(Problem<Pendulum>, Vec<Option<KnotConstraint>>), BuildError> {
    Ok((
        pendulum_swing_up(Pendulum::default(), horizon)?,
        state_and_control_limits(horizon, 2, 1, speed, torque, as_polytope),
    ))
}

/// Cart-pole swing-up with `|p| ≤ track` and `|f| ≤ force`.
pub fn cartpole_with_limits(
    horizon: usize,
    track: f64,
    force: f64,
    as_polytope: bool,
) -> Result<(Problem<CartPole>, Vec<Option<KnotConstraint>>), BuildError> {
    Ok((
        cartpole_swing_up(CartPole::default(), horizon)?,
        state_and_control_limits(horizon, 4, 0, track, force, as_polytope),
    ))
}
