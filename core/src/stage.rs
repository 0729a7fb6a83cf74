//! Stages: the dynamics and cost of one knot.

use crate::cost::CostSum;
use crate::dynamics::Dynamics;
use std::sync::Arc;

/// A running knot: dynamics (shared between knots through an `Arc`) and its own cost.
pub struct Stage<D: Dynamics> {
    /// The knot's dynamics model.
    pub dynamics: Arc<D>,
    /// The knot's running cost ℓ_t(x, u).
    pub cost: CostSum<D::Data>,
}

impl<D: Dynamics> Stage<D> {
    /// A stage of `dynamics` with `cost`.
    pub fn new(dynamics: Arc<D>, cost: CostSum<D::Data>) -> Self {
        Self { dynamics, cost }
    }
}

/// The terminal knot: a cost of the state only, ℓ_T(x). Its shared data is prepared by the
/// dynamics' [`Dynamics::calc_terminal`].
pub struct TerminalStage<D: Dynamics> {
    /// The dynamics whose data the terminal cost reads.
    pub dynamics: Arc<D>,
    /// The terminal cost (built with `nu = 0`).
    pub cost: CostSum<D::Data>,
}

impl<D: Dynamics> TerminalStage<D> {
    /// A terminal stage reading `dynamics`' data.
    pub fn new(dynamics: Arc<D>, cost: CostSum<D::Data>) -> Self {
        Self { dynamics, cost }
    }
}
