//! Stages: the dynamics, cost and hard constraint of one knot.

use crate::cost::CostSum;
use crate::dynamics::Dynamics;
use crate::knot_constraint::KnotConstraint;
use std::sync::Arc;

/// A running knot: dynamics (shared between knots through an `Arc`), its own cost and,
/// optionally, its hard constraint `G (x, u) ∈ Z`. The stage keeps the constraint; a
/// constrained solver such as the ADMM reads it (see [`Problem::constraint`](crate::Problem::constraint)),
/// a shooting solver alone refuses a problem that has one.
pub struct Stage<D: Dynamics> {
    /// The knot's dynamics model.
    pub dynamics: Arc<D>,
    /// The knot's running cost ℓ_t(x, u).
    pub cost: CostSum<D::Data>,
    /// The knot's hard constraint, if any.
    pub constraint: Option<KnotConstraint>,
}

impl<D: Dynamics> Stage<D> {
    /// A stage of `dynamics` with `cost` and no constraint.
    pub fn new(dynamics: Arc<D>, cost: CostSum<D::Data>) -> Self {
        Self {
            dynamics,
            cost,
            constraint: None,
        }
    }

    /// The same stage with the hard constraint `constraint`.
    pub fn with_constraint(mut self, constraint: KnotConstraint) -> Self {
        self.constraint = Some(constraint);
        self
    }
}

/// The terminal knot: a cost of the state only, ℓ_T(x). Its shared data is prepared by the
/// dynamics' [`Dynamics::calc_terminal`].
pub struct TerminalStage<D: Dynamics> {
    /// The dynamics whose data the terminal cost reads.
    pub dynamics: Arc<D>,
    /// The terminal cost (built with `nu = 0`).
    pub cost: CostSum<D::Data>,
    /// The terminal hard constraint `G x ∈ Z` (`gu` with 0 columns), if any.
    pub constraint: Option<KnotConstraint>,
}

impl<D: Dynamics> TerminalStage<D> {
    /// A terminal stage reading `dynamics`' data, with no constraint.
    pub fn new(dynamics: Arc<D>, cost: CostSum<D::Data>) -> Self {
        Self {
            dynamics,
            cost,
            constraint: None,
        }
    }

    /// The same stage with the hard constraint `constraint`.
    pub fn with_constraint(mut self, constraint: KnotConstraint) -> Self {
        self.constraint = Some(constraint);
        self
    }
}
