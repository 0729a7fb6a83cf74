//! The constraints as the interior point sees them: every row of every knot's set that has a
//! finite bound, as one scaled linear row `lo ≤ e·(x, u) ≤ hi`, with its slacks and
//! multipliers. A box row is `G_i / s_i`; a general row `C_j z` of a polytope is `C_j G`
//! divided by the norm of `C_j` in the rows' units, so every row is of order one.
//!
//! The rows' maps live in a [`Penalty`] whose per-row weights are the barrier's Σ and whose
//! targets carry the Newton step's linear terms: the LQ of an interior-point step is the
//! problem's LQ plus `½ Σ_i Σ_i (e_i y − c_i)²`, which the Riccati solver already takes.

use faer::Mat;
use tompc_core::{KnotConstraint, KnotPenalty, Penalty, ProblemError, Trajectory};

/// Where a row comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Origin {
    /// Row i of z (a box row, or the box part of a polytope).
    Z(usize),
    /// General row j of a polytope (`C_j z`).
    General(usize),
}

/// One knot's rows and their interior-point variables (absent sides hold 0).
pub(super) struct RowKnot {
    origin: Vec<Origin>,
    /// What divides row r's map and bounds.
    unit: Vec<f64>,
    /// The bounds of the current QP: the set's, or nearer to `gy` where a restoration
    /// relaxes them ([`Rows::relax`]).
    pub lo: Vec<f64>,
    pub hi: Vec<f64>,
    /// The set's own bounds (row units).
    pub set_lo: Vec<f64>,
    pub set_hi: Vec<f64>,
    /// e·y at the linearisation point.
    pub gy: Vec<f64>,
    /// e·δ of the current QP iterate, and of the last LQ solution δ⁺.
    pub ed: Vec<f64>,
    pub ed_plus: Vec<f64>,
    pub s_lo: Vec<f64>,
    pub s_hi: Vec<f64>,
    pub l_lo: Vec<f64>,
    pub l_hi: Vec<f64>,
    /// The last step's directions (the predictor's, until the corrector overwrites them).
    pub ds_lo: Vec<f64>,
    pub ds_hi: Vec<f64>,
    pub dl_lo: Vec<f64>,
    pub dl_hi: Vec<f64>,
    /// Barrier weights Σ_r = λ_lo/s_lo + λ_hi/s_hi.
    pub sigma: Vec<f64>,
    /// Net multipliers ν = λ_hi − λ_lo of the last solved QP (the certificate's).
    pub nu: Vec<f64>,
    /// ν before a polish (restored if it fails).
    pub nu_saved: Vec<f64>,
    /// The bound a polished row is held at.
    pub bound: Vec<f64>,
    /// The side each row was held at by the last settled polish (+1 upper, −1 lower, 0
    /// free): the next linearisation's polish starts from it.
    pub held: Vec<i8>,
    /// Scratch for e·(x, u) of a trial.
    pub scratch: Vec<f64>,
    /// The maps before scaling, refilled each linearisation.
    gx: Mat<f64>,
    gu: Mat<f64>,
}

impl RowKnot {
    fn new(origin: Vec<Origin>, nx: usize, nu: usize) -> Self {
        let p = origin.len();
        let zeros = || vec![0.0; p];
        Self {
            origin,
            unit: vec![1.0; p],
            lo: zeros(),
            hi: zeros(),
            set_lo: zeros(),
            set_hi: zeros(),
            gy: zeros(),
            ed: zeros(),
            ed_plus: zeros(),
            s_lo: zeros(),
            s_hi: zeros(),
            l_lo: zeros(),
            l_hi: zeros(),
            ds_lo: zeros(),
            ds_hi: zeros(),
            dl_lo: zeros(),
            dl_hi: zeros(),
            sigma: zeros(),
            nu: zeros(),
            nu_saved: zeros(),
            bound: zeros(),
            held: vec![0; p],
            scratch: zeros(),
            gx: Mat::zeros(p, nx),
            gu: Mat::zeros(p, nu),
        }
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.origin.len()
    }
}

/// The rows of a set into `out`; false if the interior point cannot take the set (a set
/// with a cost, or neither a box nor a polytope).
fn origins(c: &mut KnotConstraint, out: &mut Vec<Origin>) -> bool {
    let finite = |l: f64, u: f64| l.is_finite() || u.is_finite();
    out.clear();
    if let Some((lower, upper)) = c.set.box_bounds() {
        out.extend(
            (0..lower.len())
                .filter(|&i| finite(lower[i], upper[i]))
                .map(Origin::Z),
        );
        return true;
    }
    let Some(p) = c.set.as_polytope_mut() else {
        return false;
    };
    if p.cost.is_some() {
        return false;
    }
    out.extend(
        (0..p.lower.len())
            .filter(|&i| finite(p.lower[i], p.upper[i]))
            .map(Origin::Z),
    );
    out.extend(
        (0..p.rows.nrows())
            .filter(|&j| finite(p.row_lower[j], p.row_upper[j]))
            .map(Origin::General),
    );
    true
}

/// Every knot's rows and the penalty that carries them into the LQ.
pub(crate) struct Rows {
    pub(super) knots: Vec<Option<RowKnot>>,
    pub(super) penalty: Penalty,
    /// The factor by which the current QP's dual residual fell since its start.
    pub(super) dual_factor: f64,
    /// The last QP was settled by the polish, so `held` is its active set.
    pub(super) resumable: bool,
    /// The costates λ_t (t = 0..=T) of the last QP's solution, for the certificate's
    /// multiple-shooting stationarity; `has_costates` once a QP of this solve was solved.
    pub(super) costates: Vec<Vec<f64>>,
    pub(super) has_costates: bool,
    /// The fraction of each row's violation at the linearisation point that the QP must
    /// remove (1: the set's bounds; less while a restoration relaxes an infeasible QP).
    pub(super) relaxation: f64,
    /// A restoration is under way: a QP of this solve was infeasible and no linearisation
    /// point since held the sets (steps go along δ itself, [`Rows::relax`]).
    pub(super) restoring: bool,
    /// One knot's rows while [`Rows::prepare`] compares them with the kept ones.
    scratch: Vec<Origin>,
}

impl Rows {
    /// The rows of `constraints`, reusing `old` when its rows are the same (then nothing is
    /// allocated); `None` if a set has no row form.
    pub(super) fn prepare(
        old: Option<Rows>,
        constraints: &mut [Option<KnotConstraint>],
        nx: usize,
        nu: usize,
    ) -> Result<Option<Rows>, ProblemError> {
        if let Some(mut rows) = old.filter(|o| o.knots.len() == constraints.len()) {
            let mut scratch = std::mem::take(&mut rows.scratch);
            let mut same = true;
            for (k, c) in rows.knots.iter().zip(constraints.iter_mut()) {
                match (k, c.as_mut()) {
                    (None, None) => {}
                    (k, Some(c)) => {
                        if !origins(c, &mut scratch) {
                            return Ok(None);
                        }
                        same &= k.as_ref().is_some_and(|k| k.origin == scratch);
                    }
                    (Some(_), None) => same = false,
                }
            }
            rows.scratch = scratch;
            if same {
                rows.fill(constraints)?;
                return Ok(Some(rows));
            }
        }
        Self::build(constraints, nx, nu)
    }

    /// Fresh rows for `constraints` (allocates; `None` if a set has no row form).
    fn build(
        constraints: &mut [Option<KnotConstraint>],
        nx: usize,
        nu: usize,
    ) -> Result<Option<Rows>, ProblemError> {
        let horizon = constraints.len().saturating_sub(1);
        let mut knots = Vec::with_capacity(constraints.len());
        let mut penalty = Penalty::default();
        let mut scratch = Vec::new();
        for (t, c) in constraints.iter_mut().enumerate() {
            let Some(c) = c.as_mut() else {
                knots.push(None);
                penalty.knots.push(None);
                continue;
            };
            if !origins(c, &mut scratch) {
                return Ok(None);
            }
            let nu_t = if t < horizon { nu } else { 0 };
            let k = RowKnot::new(scratch.clone(), nx, nu_t);
            let p = k.len();
            penalty.knots.push(Some(KnotPenalty::new(
                Mat::zeros(p, nx),
                Mat::zeros(p, nu_t),
                vec![0.0; p],
            )?));
            knots.push(Some(k));
        }
        let mut rows = Rows {
            knots,
            penalty,
            dual_factor: 1.0,
            resumable: false,
            costates: vec![vec![0.0; nx]; horizon + 1],
            has_costates: false,
            relaxation: 1.0,
            restoring: false,
            scratch,
        };
        rows.fill(constraints)?;
        Ok(Some(rows))
    }

    /// The rows' maps and bounds from the sets and maps as they are now (the sets may have
    /// been edited, nonlinear rows re-linearised).
    pub(super) fn fill(
        &mut self,
        constraints: &mut [Option<KnotConstraint>],
    ) -> Result<(), ProblemError> {
        for ((k, p), c) in self
            .knots
            .iter_mut()
            .zip(self.penalty.knots.iter_mut())
            .zip(constraints.iter_mut())
        {
            let (Some(k), Some(p), Some(c)) = (k.as_mut(), p.as_mut(), c.as_mut()) else {
                continue;
            };
            fill_knot(k, c);
            k.lo.copy_from_slice(&k.set_lo);
            k.hi.copy_from_slice(&k.set_hi);
            p.set_map(&k.gx, &k.gu)?;
        }
        Ok(())
    }

    /// e·y of every row at `y` into `gy`.
    pub(super) fn measure(&mut self, y: &Trajectory) {
        let horizon = y.horizon();
        for (t, (k, p)) in self.knots.iter_mut().zip(&self.penalty.knots).enumerate() {
            if let (Some(k), Some(p)) = (k.as_mut(), p.as_ref()) {
                let u: &[f64] = if t < horizon { &y.us[t] } else { &[] };
                p.apply(&y.xs[t], u, &mut k.gy);
            }
        }
    }

    /// The largest violation of the rows by `y`, in row units.
    pub(super) fn violation(&mut self, y: &Trajectory) -> f64 {
        let horizon = y.horizon();
        let mut worst = 0.0f64;
        for (t, (k, p)) in self.knots.iter_mut().zip(&self.penalty.knots).enumerate() {
            if let (Some(k), Some(p)) = (k.as_mut(), p.as_ref()) {
                let u: &[f64] = if t < horizon { &y.us[t] } else { &[] };
                p.apply(&y.xs[t], u, &mut k.scratch);
                for ((v, lo), hi) in k.scratch.iter().zip(&k.set_lo).zip(&k.set_hi) {
                    worst = worst.max(lo - v).max(v - hi);
                }
            }
        }
        worst
    }

    /// The QP's bounds for `relaxation` κ at the rows' values `gy` ([`Rows::measure`]): a
    /// row that `gy` violates must come the fraction κ of the way to its bound, the others
    /// keep the set's. With κ small the QP of a point whose gaps are closed is feasible (the
    /// zero step nearly holds it), so an infeasible linearisation still gives a step that
    /// lowers the violation: the restoration of the interior-point mode.
    pub(super) fn relax(&mut self, relaxation: f64) {
        self.relaxation = relaxation;
        for k in self.knots.iter_mut().flatten() {
            if relaxation >= 1.0 {
                k.lo.copy_from_slice(&k.set_lo);
                k.hi.copy_from_slice(&k.set_hi);
                continue;
            }
            for r in 0..k.len() {
                let (v, lo, hi) = (k.gy[r], k.set_lo[r], k.set_hi[r]);
                k.lo[r] = if v < lo {
                    v + relaxation * (lo - v)
                } else {
                    lo
                };
                k.hi[r] = if v > hi {
                    v + relaxation * (hi - v)
                } else {
                    hi
                };
            }
        }
    }

    /// Writes the multipliers ν into the sets' own row space (z of each knot): `lambda` of
    /// the knot at t.
    pub(super) fn set_multipliers(
        &self,
        t: usize,
        constraint: &mut KnotConstraint,
        lambda: &mut [f64],
    ) {
        lambda.fill(0.0);
        let Some(k) = self.knots.get(t).and_then(|k| k.as_ref()) else {
            return;
        };
        let poly = constraint.set.as_polytope_mut();
        for (r, o) in k.origin.iter().enumerate() {
            let v = k.nu[r] / k.unit[r];
            match (*o, &poly) {
                (Origin::Z(i), _) => lambda[i] += v,
                (Origin::General(j), Some(p)) => {
                    for (i, l) in lambda.iter_mut().enumerate() {
                        *l += p.rows[(j, i)] * v;
                    }
                }
                (Origin::General(_), None) => {}
            }
        }
    }
}

/// One knot's scaled maps and bounds from its constraint.
fn fill_knot(k: &mut RowKnot, c: &mut KnotConstraint) {
    let scale = &c.row_scale;
    let (gx, gu) = (&c.gx, &c.gu);
    let (nx, nu) = (gx.ncols(), gu.ncols());
    if let Some((lower, upper)) = c.set.box_bounds() {
        for (r, o) in k.origin.iter().enumerate() {
            let Origin::Z(i) = *o else { continue };
            let s = scale[i];
            k.unit[r] = s;
            k.set_lo[r] = lower[i] / s;
            k.set_hi[r] = upper[i] / s;
            for j in 0..nx {
                k.gx[(r, j)] = gx[(i, j)] / s;
            }
            for j in 0..nu {
                k.gu[(r, j)] = gu[(i, j)] / s;
            }
        }
        return;
    }
    let Some(p) = c.set.as_polytope_mut() else {
        return;
    };
    let m = p.lower.len();
    for (r, o) in k.origin.iter().enumerate() {
        match *o {
            Origin::Z(i) => {
                let s = scale[i];
                k.unit[r] = s;
                k.set_lo[r] = p.lower[i] / s;
                k.set_hi[r] = p.upper[i] / s;
                for j in 0..nx {
                    k.gx[(r, j)] = gx[(i, j)] / s;
                }
                for j in 0..nu {
                    k.gu[(r, j)] = gu[(i, j)] / s;
                }
            }
            Origin::General(row) => {
                // the row's norm in the rows' units (z_i / s_i), so it is of order one
                let norm = (0..m)
                    .map(|i| (p.rows[(row, i)] * scale[i]).powi(2))
                    .sum::<f64>()
                    .sqrt();
                let s = if norm > 0.0 && norm.is_finite() {
                    norm
                } else {
                    1.0
                };
                k.unit[r] = s;
                k.set_lo[r] = p.row_lower[row] / s;
                k.set_hi[r] = p.row_upper[row] / s;
                for j in 0..nx {
                    k.gx[(r, j)] = (0..m).map(|i| p.rows[(row, i)] * gx[(i, j)]).sum::<f64>() / s;
                }
                for j in 0..nu {
                    k.gu[(r, j)] = (0..m).map(|i| p.rows[(row, i)] * gu[(i, j)]).sum::<f64>() / s;
                }
            }
        }
    }
}
