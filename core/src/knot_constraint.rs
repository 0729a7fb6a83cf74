//! [`KnotConstraint`]: the hard constraint of one knot, `z = gx·x_t + gu·u_t ∈ set`. It is
//! plain data over a [`ConstraintSet`]; the ADMM (`tompc-admm`) splits it off the shooting
//! problem, and problem builders create it without depending on any solver.

use crate::constraint::ConstraintSet;
use faer::Mat;

/// The constraint of one knot: `z = gx·x_t + gu·u_t ∈ set`.
pub struct KnotConstraint {
    /// State map (m × nx).
    pub gx: Mat<f64>,
    /// Control map (m × nu; 0 columns at the terminal knot).
    pub gu: Mat<f64>,
    /// The set z must lie in.
    pub set: Box<dyn ConstraintSet>,
    /// Natural unit of each row (m entries, positive): the linearized mode measures residuals
    /// in these units and weighs row i by ρ/s_i², so one ρ serves rows in radians, metres and
    /// newton-metres. [`KnotConstraint::new`] takes half the bound range of box rows bounded
    /// on both sides, 1 for the others; [`KnotConstraint::with_row_scale`] sets them.
    pub row_scale: Vec<f64>,
}

impl KnotConstraint {
    /// `z = gx·x + gu·u ∈ set`. Rows of a box bounded on both sides get the scale
    /// `(upper − lower)/2`, all others 1 (see [`KnotConstraint::row_scale`]).
    pub fn new(gx: Mat<f64>, gu: Mat<f64>, set: Box<dyn ConstraintSet>) -> Self {
        let m = gx.nrows();
        let row_scale = match set.box_bounds() {
            Some((lower, upper)) if lower.len() == m && upper.len() == m => lower
                .iter()
                .zip(upper)
                .map(|(l, u)| {
                    let half = 0.5 * (u - l);
                    if half.is_finite() && half > 0.0 {
                        half
                    } else {
                        1.0
                    }
                })
                .collect(),
            _ => vec![1.0; m],
        };
        Self {
            gx,
            gu,
            set,
            row_scale,
        }
    }

    /// The same constraint with row scales `s` (see [`KnotConstraint::row_scale`]).
    pub fn with_row_scale(mut self, s: Vec<f64>) -> Self {
        self.row_scale = s;
        self
    }

    /// `out = gx·x + gu·u` (`u` empty at the terminal knot).
    pub fn apply(&self, x: &[f64], u: &[f64], out: &mut [f64]) {
        for (i, o) in out.iter_mut().enumerate() {
            let mut v = 0.0;
            for (j, xj) in x.iter().enumerate() {
                v += self.gx[(i, j)] * xj;
            }
            for (j, uj) in u.iter().enumerate() {
                v += self.gu[(i, j)] * uj;
            }
            *o = v;
        }
    }
}

/// Rows of the knots' constraints that linearise nonlinear functions of (x, u) (e.g. obstacle
/// distances): a solver that re-linearises (the ADMM's `set_row_linearization`) asks it to
/// rewrite them about each new iterate.
pub trait RowLinearization: Send {
    /// Rewrites the rows it owns in knot `t`'s constraint `c` (G and the set's data, shapes
    /// unchanged) as their linearisation about `(x, u)`. Returns whether it changed anything.
    fn linearize(
        &mut self,
        t: usize,
        x: &[f64],
        u: &[f64],
        c: &mut KnotConstraint,
    ) -> Result<bool, crate::ProblemError>;
}
