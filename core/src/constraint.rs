//! Constraint sets for ADMM's z-step: `z = argmin h(z) + ρ/2‖z − v‖² s.t. z ∈ Z`, per knot.
//! Boxes project in closed form; coupled polytopes (and sets with a cost h) become a small QP.

use crate::error::{DimensionError, ProblemError};
use crate::qp::QpProblem;
use faer::Mat;

/// A set Z (optionally with a convex quadratic cost h) in which a knot's `z = G y` must lie.
pub trait ConstraintSet: Send + Sync {
    /// Dimension of z.
    fn dim(&self) -> usize;
    /// Rejects empty or malformed sets (e.g. `lower > upper`) before any solve.
    fn validate(&self) -> Result<(), ProblemError>;
    /// True if the set's z-step has a closed form, [`project`](Self::project); otherwise the
    /// z-step is the QP that [`fill_qp`](Self::fill_qp) fills (through a `QpBackend`).
    fn has_closed_form(&self) -> bool {
        false
    }
    /// The closed-form z-step (called only when [`has_closed_form`](Self::has_closed_form)):
    /// writes z. `rho` holds one penalty weight per row of z.
    fn project(&self, _v: &[f64], _rho: &[f64], _z: &mut [f64]) {}
    /// The per-row bounds `(lower, upper)` if the set is a plain box: ADMM then leaves rows far
    /// from both bounds out of the split (`AdmmSettings::row_window`). `None`: every row stays in.
    fn box_bounds(&self) -> Option<(&[f64], &[f64])> {
        None
    }
    /// Whether the z-step carries a cost h besides the proximal term `½ Σ ρ_i (z_i − v_i)²`:
    /// without one, a point `v` inside the set is its own z-step (the ADMM's linearized mode
    /// then skips the QP). The default says yes, which is right for any set.
    fn has_cost(&self) -> bool {
        true
    }
    /// Number of constraint rows of the QP form (0 if the set always projects in closed form).
    fn qp_rows(&self) -> usize;
    /// Fills the z-step QP `min h(z) + ½ Σ ρ_i (z_i − v_i)²` for `v` and the per-row `ρ` (same
    /// shape on every call).
    fn fill_qp(&self, v: &[f64], rho: &[f64], qp: &mut QpProblem);
    /// Refreshes only the linear term `q` of a QP that [`fill_qp`](Self::fill_qp) filled for
    /// the same `ρ` and set data, for a new `v`: between ADMM iterations only `v` changes, so a
    /// backend can keep its factorisation (`QpBackend::update_q`). The default refills the whole
    /// problem, which is correct for any set.
    fn fill_qp_q(&self, v: &[f64], rho: &[f64], qp: &mut QpProblem) {
        self.fill_qp(v, rho, qp);
    }
    /// Largest violation of `z ∈ Z` (0 inside).
    fn violation(&self, z: &[f64]) -> f64;
    /// The set as a [`BoxSet`] if it is one, so an owner (e.g. an MPC loop) can update its
    /// bounds in place between solves. The dimension must not change.
    fn as_box_mut(&mut self) -> Option<&mut BoxSet> {
        None
    }
    /// The set as a [`PolytopeSet`] if it is one, to update its rows, bounds and cost in place
    /// between solves. The QP shape (`dim`, `qp_rows`) must not change.
    fn as_polytope_mut(&mut self) -> Option<&mut PolytopeSet> {
        None
    }
}

fn check_bounds(what: &str, lower: &[f64], upper: &[f64]) -> Result<(), ProblemError> {
    if lower.len() != upper.len() {
        return Err(ProblemError::Dimension(DimensionError::new(
            format!("{what} upper bounds"),
            lower.len(),
            upper.len(),
        )));
    }
    for (i, (l, u)) in lower.iter().zip(upper).enumerate() {
        if l.is_nan() || u.is_nan() {
            return Err(ProblemError::NonFinite(format!("{what} bound {i}")));
        }
        if l > u {
            return Err(ProblemError::InvalidSetting {
                name: "constraint bounds",
                why: format!("{what} row {i} is empty: lower {l} > upper {u}"),
            });
        }
    }
    Ok(())
}

fn box_violation(z: &[f64], lower: &[f64], upper: &[f64]) -> f64 {
    z.iter()
        .zip(lower.iter().zip(upper))
        .map(|(zi, (l, u))| (l - zi).max(zi - u).max(0.0))
        .fold(0.0, f64::max)
}

/// `lower ≤ z ≤ upper` (bounds may be infinite): closed-form projection (e.g. torque limits).
#[derive(Debug, Clone)]
pub struct BoxSet {
    /// Lower bounds.
    pub lower: Vec<f64>,
    /// Upper bounds.
    pub upper: Vec<f64>,
}

impl ConstraintSet for BoxSet {
    fn dim(&self) -> usize {
        self.lower.len()
    }
    fn validate(&self) -> Result<(), ProblemError> {
        check_bounds("box", &self.lower, &self.upper)
    }
    fn has_closed_form(&self) -> bool {
        true
    }
    fn project(&self, v: &[f64], _rho: &[f64], z: &mut [f64]) {
        for ((zi, vi), (l, u)) in z.iter_mut().zip(v).zip(self.lower.iter().zip(&self.upper)) {
            // max/min rather than clamp: bounds were validated, and this never panics
            *zi = vi.max(*l).min(*u);
        }
    }
    fn box_bounds(&self) -> Option<(&[f64], &[f64])> {
        Some((&self.lower, &self.upper))
    }
    fn has_cost(&self) -> bool {
        false
    }
    fn qp_rows(&self) -> usize {
        self.lower.len()
    }
    fn fill_qp(&self, v: &[f64], rho: &[f64], qp: &mut QpProblem) {
        let n = self.dim();
        for i in 0..n {
            for j in 0..n {
                qp.p[(i, j)] = if i == j { rho[i] } else { 0.0 };
                qp.a[(i, j)] = if i == j { 1.0 } else { 0.0 };
            }
            qp.q[i] = -rho[i] * v[i];
            qp.l[i] = self.lower[i];
            qp.u[i] = self.upper[i];
        }
    }
    fn violation(&self, z: &[f64]) -> f64 {
        box_violation(z, &self.lower, &self.upper)
    }
    fn as_box_mut(&mut self) -> Option<&mut BoxSet> {
        Some(self)
    }
}

/// `lower ≤ z ≤ upper` and `row_lower ≤ C z ≤ row_upper`, with an optional convex cost
/// `h(z) = ½ zᵀ H z + gᵀ z`: the coupled sets of the paper's (32) (joint boxes plus linearised
/// distances, with ℓ_rep as h). Solved as a QP by the ADMM's backend.
#[derive(Debug, Clone)]
pub struct PolytopeSet {
    /// Box lower bounds on z.
    pub lower: Vec<f64>,
    /// Box upper bounds on z.
    pub upper: Vec<f64>,
    /// General rows C (r × dim).
    pub rows: Mat<f64>,
    /// Lower bounds of C z.
    pub row_lower: Vec<f64>,
    /// Upper bounds of C z.
    pub row_upper: Vec<f64>,
    /// Optional cost Hessian H (dim × dim, PSD) and gradient g.
    pub cost: Option<(Mat<f64>, Vec<f64>)>,
}

impl ConstraintSet for PolytopeSet {
    fn dim(&self) -> usize {
        self.lower.len()
    }
    fn validate(&self) -> Result<(), ProblemError> {
        check_bounds("polytope box", &self.lower, &self.upper)?;
        check_bounds("polytope rows", &self.row_lower, &self.row_upper)?;
        let n = self.dim();
        if self.rows.ncols() != n || self.rows.nrows() != self.row_lower.len() {
            return Err(ProblemError::Dimension(DimensionError::new(
                "polytope rows",
                n,
                self.rows.ncols(),
            )));
        }
        if let Some((h, g)) = &self.cost {
            if h.nrows() != n || h.ncols() != n || g.len() != n {
                return Err(ProblemError::Dimension(DimensionError::new(
                    "polytope cost",
                    n,
                    g.len(),
                )));
            }
        }
        Ok(())
    }
    fn has_cost(&self) -> bool {
        self.cost.is_some()
    }
    fn qp_rows(&self) -> usize {
        self.dim() + self.rows.nrows()
    }
    fn fill_qp(&self, v: &[f64], rho: &[f64], qp: &mut QpProblem) {
        let n = self.dim();
        for i in 0..n {
            for j in 0..n {
                let h = self.cost.as_ref().map_or(0.0, |(h, _)| h[(i, j)]);
                qp.p[(i, j)] = h + if i == j { rho[i] } else { 0.0 };
                qp.a[(i, j)] = if i == j { 1.0 } else { 0.0 };
            }
            qp.q[i] = -rho[i] * v[i] + self.cost.as_ref().map_or(0.0, |(_, g)| g[i]);
            qp.l[i] = self.lower[i];
            qp.u[i] = self.upper[i];
        }
        for r in 0..self.rows.nrows() {
            for j in 0..n {
                qp.a[(n + r, j)] = self.rows[(r, j)];
            }
            qp.l[n + r] = self.row_lower[r];
            qp.u[n + r] = self.row_upper[r];
        }
    }
    fn fill_qp_q(&self, v: &[f64], rho: &[f64], qp: &mut QpProblem) {
        for (i, vi) in v.iter().enumerate().take(self.dim()) {
            qp.q[i] = -rho[i] * vi + self.cost.as_ref().map_or(0.0, |(_, g)| g[i]);
        }
    }
    fn violation(&self, z: &[f64]) -> f64 {
        let mut worst = box_violation(z, &self.lower, &self.upper);
        for r in 0..self.rows.nrows() {
            let cz: f64 = (0..self.dim()).map(|j| self.rows[(r, j)] * z[j]).sum();
            worst = worst
                .max(self.row_lower[r] - cz)
                .max(cz - self.row_upper[r]);
        }
        worst.max(0.0)
    }
    fn as_polytope_mut(&mut self) -> Option<&mut PolytopeSet> {
        Some(self)
    }
}
