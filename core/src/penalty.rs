//! The per-knot quadratic penalty `½ Σ_i ρ_i (G_t y_t − c_t)_i²` that a shooting solver adds to
//! its cost: the hook through which ADMM passes its augmented Lagrangian (paper eq. (29)-(30),
//! with `c_t = z_t − λ_t/ρ`). A solver folds it into each knot's quadratic model and knows
//! nothing else about ADMM.

use crate::error::{DimensionError, ProblemError};
use crate::quadratic::QuadraticModel;
use faer::Mat;

/// Penalty of one knot: `½ Σ_i ρ_i (gx_i·x + gu_i·u − target_i)²`.
#[derive(Debug, Clone)]
pub struct KnotPenalty {
    gx: Mat<f64>,
    gu: Mat<f64>,
    /// The target `c = z − λ/ρ`, updated by the caller between solves.
    pub target: Vec<f64>,
    rho: Vec<f64>,
    // Cached Gᵀ diag(ρ) G blocks, refreshed when G or ρ change.
    hxx: Mat<f64>,
    hux: Mat<f64>,
    huu: Mat<f64>,
    // The nonzeros of [G_x G_u] by row (ADMM's maps are mostly selections and scalings, so the
    // residuals and gradients cost O(nonzeros) instead of O(m (nx + nu))), and the nonzero
    // positions of the cached Hessian blocks.
    row_start: Vec<usize>,
    /// Per row, the first nonzero of its G_u part (a row lists G_x's nonzeros, then G_u's):
    /// the hot loops read x and u without a branch per entry.
    row_split: Vec<usize>,
    row_col: Vec<usize>,
    row_val: Vec<f64>,
    // The same nonzeros as flat (row, column, value) lists of G_x and G_u, for `apply`'s two
    // tight loops (most of ADMM's rows are single selections: per-row loops cost more than
    // their one product).
    x_entries: Vec<(usize, usize, f64)>,
    u_entries: Vec<(usize, usize, f64)>,
    /// Scratch of `index_rows`: per-row write positions (G_x part, then G_u part).
    cursor: Vec<usize>,
    hxx_nz: Vec<(usize, usize)>,
    hux_nz: Vec<(usize, usize)>,
    huu_nz: Vec<(usize, usize)>,
}

impl KnotPenalty {
    /// A penalty with selection/linear map `gx` (m × nx), `gu` (m × nu), weights `rho` (m) and a
    /// zero target.
    pub fn new(gx: Mat<f64>, gu: Mat<f64>, rho: Vec<f64>) -> Result<Self, ProblemError> {
        let m = gx.nrows();
        DimensionError::check(|| "penalty rows of gu (one per row of gx)", m, gu.nrows())?;
        DimensionError::check(|| "penalty weights rho (one per row of gx)", m, rho.len())?;
        if rho.iter().any(|r| !r.is_finite() || *r < 0.0) {
            return Err(ProblemError::InvalidSetting {
                name: "rho",
                why: "penalty weights must be finite and non-negative".into(),
            });
        }
        let (nx, nu) = (gx.ncols(), gu.ncols());
        let mut p = Self {
            hxx: Mat::zeros(nx, nx),
            hux: Mat::zeros(nu, nx),
            huu: Mat::zeros(nu, nu),
            // capacities for a dense G, so later map updates never allocate
            row_start: Vec::with_capacity(m + 1),
            row_split: Vec::with_capacity(m),
            x_entries: Vec::with_capacity(m * nx),
            u_entries: Vec::with_capacity(m * nu),
            cursor: Vec::with_capacity(2 * m),
            row_col: Vec::with_capacity(m * (nx + nu)),
            row_val: Vec::with_capacity(m * (nx + nu)),
            hxx_nz: Vec::with_capacity(nx * nx),
            hux_nz: Vec::with_capacity(nu * nx),
            huu_nz: Vec::with_capacity(nu * nu),
            gx,
            gu,
            target: vec![0.0; m],
            rho,
        };
        p.index_rows();
        p.refresh();
        Ok(p)
    }

    /// Rebuilds the by-row nonzero lists of G (within the capacity reserved by `new`), reading
    /// G by columns (contiguous in faer): a count per row, then each row's entries in column
    /// order, G_x's before G_u's. The flat lists come out in column order; every row and every
    /// column still sees its terms in the same order as a row-by-row scan, so the sums are the
    /// same to the bit.
    fn index_rows(&mut self) {
        let (m, nx, nu) = (self.rows(), self.gx.ncols(), self.gu.ncols());
        self.x_entries.clear();
        self.u_entries.clear();
        // counts: G_x nonzeros of row i in row_split[i], G_u nonzeros in row_start[i + 1]
        self.row_start.clear();
        self.row_start.resize(m + 1, 0);
        self.row_split.clear();
        self.row_split.resize(m, 0);
        for j in 0..nx {
            for (i, g) in self.gx.col_as_slice(j).iter().enumerate() {
                if *g != 0.0 {
                    self.row_split[i] += 1;
                }
            }
        }
        for j in 0..nu {
            for (i, g) in self.gu.col_as_slice(j).iter().enumerate() {
                if *g != 0.0 {
                    self.row_start[i + 1] += 1;
                }
            }
        }
        let mut total = 0;
        for i in 0..m {
            let (x_count, u_count) = (self.row_split[i], self.row_start[i + 1]);
            self.row_start[i] = total;
            self.row_split[i] = total + x_count;
            total += x_count + u_count;
        }
        self.row_start[m] = total;
        self.row_col.clear();
        self.row_col.resize(total, 0);
        self.row_val.clear();
        self.row_val.resize(total, 0.0);
        // write cursors: G_x entries from row_start[i], G_u entries from row_split[i]
        self.cursor.clear();
        self.cursor.extend_from_slice(&self.row_start[..m]);
        self.cursor.extend_from_slice(&self.row_split);
        for j in 0..nx {
            for (i, g) in self.gx.col_as_slice(j).iter().enumerate() {
                if *g != 0.0 {
                    let p = self.cursor[i];
                    self.row_col[p] = j;
                    self.row_val[p] = *g;
                    self.cursor[i] += 1;
                    self.x_entries.push((i, j, *g));
                }
            }
        }
        for j in 0..nu {
            for (i, g) in self.gu.col_as_slice(j).iter().enumerate() {
                if *g != 0.0 {
                    let p = self.cursor[m + i];
                    self.row_col[p] = nx + j;
                    self.row_val[p] = *g;
                    self.cursor[m + i] += 1;
                    self.u_entries.push((i, j, *g));
                }
            }
        }
    }

    /// Replaces G by `gx`, `gu` of the same shape (a linearised constraint that moved) and
    /// refreshes the cache (nothing to do when G is unchanged); allocates nothing.
    pub fn set_map(&mut self, gx: &Mat<f64>, gu: &Mat<f64>) -> Result<(), ProblemError> {
        let same = |what: &'static str, before: usize, now: usize| {
            DimensionError::check(|| format!("penalty map G: {what} (as before)"), before, now)
        };
        same("rows of gx", self.gx.nrows(), gx.nrows())?;
        same("columns of gx", self.gx.ncols(), gx.ncols())?;
        same("rows of gu", self.gu.nrows(), gu.nrows())?;
        same("columns of gu", self.gu.ncols(), gu.ncols())?;
        // constant rows (boxes) are refilled at every linearisation: the cache still holds
        if (0..gx.ncols()).all(|j| self.gx.col_as_slice(j) == gx.col_as_slice(j))
            && (0..gu.ncols()).all(|j| self.gu.col_as_slice(j) == gu.col_as_slice(j))
        {
            return Ok(());
        }
        for j in 0..gx.ncols() {
            self.gx
                .col_as_slice_mut(j)
                .copy_from_slice(gx.col_as_slice(j));
        }
        for j in 0..gu.ncols() {
            self.gu
                .col_as_slice_mut(j)
                .copy_from_slice(gu.col_as_slice(j));
        }
        self.index_rows();
        self.refresh();
        Ok(())
    }

    /// Number of penalised rows m.
    pub fn rows(&self) -> usize {
        self.target.len()
    }

    /// The state map G_x.
    pub fn gx(&self) -> &Mat<f64> {
        &self.gx
    }

    /// The control map G_u.
    pub fn gu(&self) -> &Mat<f64> {
        &self.gu
    }

    /// Per-row weights ρ.
    pub fn rho(&self) -> &[f64] {
        &self.rho
    }

    /// Sets every row's weight to `rho` (adaptive-ρ schemes call this) and refreshes the cache.
    pub fn set_rho(&mut self, rho: f64) {
        self.rho.iter_mut().for_each(|r| *r = rho);
        self.refresh();
    }

    /// Sets one weight per row (row scaling; 0 leaves a row out) and refreshes the cache.
    /// Weights must be finite and ≥ 0, one per row.
    pub fn set_rho_rows(&mut self, rho: &[f64]) -> Result<(), ProblemError> {
        if rho == self.rho.as_slice() {
            return Ok(());
        }
        if rho.len() != self.rows() {
            return Err(ProblemError::Dimension(DimensionError::new(
                "penalty weights",
                self.rows(),
                rho.len(),
            )));
        }
        if rho.iter().any(|r| !r.is_finite() || *r < 0.0) {
            return Err(ProblemError::InvalidSetting {
                name: "rho",
                why: "penalty weights must be finite and non-negative".into(),
            });
        }
        self.rho.copy_from_slice(rho);
        self.refresh();
        Ok(())
    }

    /// Rebuilds `Gᵀ diag(ρ) G` from the rows' nonzeros (sparse outer products: a selection
    /// row costs one entry, a distance row its 7 × 7) and the blocks' nonzero positions.
    fn refresh(&mut self) {
        let nx = self.gx.ncols();
        self.hxx.fill(0.0);
        self.hux.fill(0.0);
        self.huu.fill(0.0);
        for i in 0..self.rows() {
            let rho = self.rho[i];
            if rho == 0.0 {
                continue;
            }
            let (start, end) = (self.row_start[i], self.row_start[i + 1]);
            for p in start..end {
                let (a, ga) = (self.row_col[p], rho * self.row_val[p]);
                for q in start..end {
                    let (b, gb) = (self.row_col[q], self.row_val[q]);
                    match (a < nx, b < nx) {
                        (true, true) => self.hxx[(a, b)] += ga * gb,
                        (false, true) => self.hux[(a - nx, b)] += ga * gb,
                        (false, false) => self.huu[(a - nx, b - nx)] += ga * gb,
                        (true, false) => {}
                    }
                }
            }
        }
        let nonzeros = |h: &Mat<f64>, out: &mut Vec<(usize, usize)>| {
            out.clear();
            for j in 0..h.ncols() {
                for i in 0..h.nrows() {
                    if h[(i, j)] != 0.0 {
                        out.push((i, j));
                    }
                }
            }
        };
        nonzeros(&self.hxx, &mut self.hxx_nz);
        nonzeros(&self.hux, &mut self.hux_nz);
        nonzeros(&self.huu, &mut self.huu_nz);
    }

    /// `start + G_i (x, u)` over row i's nonzeros.
    #[inline]
    fn row_product(&self, i: usize, x: &[f64], u: &[f64], start_value: f64) -> f64 {
        let nx = self.gx.ncols();
        let (start, split, end) = (self.row_start[i], self.row_split[i], self.row_start[i + 1]);
        let mut v = start_value;
        for (j, g) in self.row_col[start..split]
            .iter()
            .zip(&self.row_val[start..split])
        {
            v += g * x[*j];
        }
        for (j, g) in self.row_col[split..end]
            .iter()
            .zip(&self.row_val[split..end])
        {
            v += g * u[*j - nx];
        }
        v
    }

    fn row_residual(&self, i: usize, x: &[f64], u: &[f64]) -> f64 {
        self.row_product(i, x, u, -self.target[i])
    }

    /// `out = G_x x + G_u u` (the target not subtracted), over the nonzeros of G.
    pub fn apply(&self, x: &[f64], u: &[f64], out: &mut [f64]) {
        // per row: the G_x terms in column order, then the G_u terms, as `row_product` sums
        let m = self.rows();
        out[..m].fill(0.0);
        for &(i, j, g) in &self.x_entries {
            out[i] += g * x[j];
        }
        for &(i, j, g) in &self.u_entries {
            out[i] += g * u[j];
        }
    }

    /// Value at `(x, u)`.
    pub fn value(&self, x: &[f64], u: &[f64]) -> f64 {
        (0..self.rows())
            .map(|i| {
                let r = self.row_residual(i, x, u);
                0.5 * self.rho[i] * r * r
            })
            .sum()
    }

    /// Adds gradient and Hessian at `(x, u)` to a knot's quadratic model.
    pub fn add_to_model(&self, x: &[f64], u: &[f64], model: &mut QuadraticModel) {
        self.add_gradient(x, u, &mut model.lx, &mut model.lu);
        self.add_hessian(model);
    }

    /// Adds the Hessian `Gᵀ diag(ρ) G` (independent of the point and the target).
    pub fn add_hessian(&self, model: &mut QuadraticModel) {
        let QuadraticModel { lxx, lux, luu, .. } = model;
        for &(i, j) in &self.hxx_nz {
            lxx[(i, j)] += self.hxx[(i, j)];
        }
        if luu.nrows() > 0 {
            for &(i, j) in &self.hux_nz {
                lux[(i, j)] += self.hux[(i, j)];
            }
            for &(i, j) in &self.huu_nz {
                luu[(i, j)] += self.huu[(i, j)];
            }
        }
    }

    /// Adds `Gᵀ v` (e.g. the constraint term `Gᵀ λ` of a Lagrangian's gradient) to `lx`, `lu`.
    pub fn add_transpose(&self, v: &[f64], lx: &mut [f64], lu: &mut [f64]) {
        for &(i, j, g) in &self.x_entries {
            lx[j] += g * v[i];
        }
        for &(i, j, g) in &self.u_entries {
            lu[j] += g * v[i];
        }
    }

    /// Adds the gradient `Gᵀ diag(ρ) (G y − c)` at `(x, u)`: all that changes when only the
    /// target moves (ADMM's inner iterations on a fixed linearisation).
    pub fn add_gradient(&self, x: &[f64], u: &[f64], lx: &mut [f64], lu: &mut [f64]) {
        let nx = self.gx.ncols();
        for i in 0..self.rows() {
            if self.rho[i] == 0.0 {
                continue;
            }
            let rr = self.rho[i] * self.row_residual(i, x, u);
            let (start, split, end) = (self.row_start[i], self.row_split[i], self.row_start[i + 1]);
            for (j, g) in self.row_col[start..split]
                .iter()
                .zip(&self.row_val[start..split])
            {
                lx[*j] += g * rr;
            }
            for (j, g) in self.row_col[split..end]
                .iter()
                .zip(&self.row_val[split..end])
            {
                lu[*j - nx] += g * rr;
            }
        }
    }
}

/// Penalties of a whole horizon: `knots[t]` for t in 0..=T (`None` = no penalty at that knot).
/// The terminal entry's `gu` has zero columns.
#[derive(Debug, Clone, Default)]
pub struct Penalty {
    /// One entry per knot, T + 1 in all.
    pub knots: Vec<Option<KnotPenalty>>,
}

impl Penalty {
    /// Checks that the penalty fits `problem`: T + 1 entries, maps G of the right widths,
    /// finite targets, Euclidean states.
    pub fn check<D: crate::dynamics::Dynamics>(
        &self,
        problem: &crate::problem::Problem<D>,
    ) -> Result<(), ProblemError> {
        let horizon = problem.horizon();
        // the message is formatted only on failure: a warm solve allocates nothing
        let dim = |what: &dyn Fn() -> String, expected: usize, got: usize| {
            crate::error::DimensionError::check(what, expected, got).map_err(ProblemError::from)
        };
        dim(&|| "penalty knots".into(), horizon + 1, self.knots.len())?;
        if problem.nx() != problem.ndx() {
            return Err(ProblemError::InvalidSetting {
                name: "penalty",
                why: "penalties need Euclidean states (nx = ndx)".into(),
            });
        }
        for (t, k) in self.knots.iter().enumerate() {
            if let Some(k) = k {
                let nu = if t < horizon { problem.nu() } else { 0 };
                dim(
                    &|| format!("penalty[{t}] gx columns"),
                    problem.nx(),
                    k.gx().ncols(),
                )?;
                dim(&|| format!("penalty[{t}] gu columns"), nu, k.gu().ncols())?;
                if k.target.iter().any(|v| !v.is_finite()) {
                    return Err(ProblemError::NonFinite(format!("penalty[{t}] target")));
                }
            }
        }
        Ok(())
    }

    /// Total value along `traj` for the current targets.
    pub fn value(&self, traj: &crate::trajectory::Trajectory) -> f64 {
        let horizon = traj.horizon();
        self.knots
            .iter()
            .enumerate()
            .filter_map(|(t, k)| {
                k.as_ref().map(|k| {
                    let u: &[f64] = if t < horizon { &traj.us[t] } else { &[] };
                    k.value(&traj.xs[t], u)
                })
            })
            .sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Value, gradient and Hessian against a plain dense evaluation, with a map that mixes
    /// zero and nonzero entries (the sparse row lists must skip exactly the zeros).
    #[test]
    fn matches_the_dense_formula() {
        let (m, nx, nu) = (5, 4, 2);
        let entry = |i: usize, j: usize| {
            if (i + 2 * j) % 3 == 0 {
                0.0
            } else {
                ((i * 7 + j * 3) as f64 * 0.61).sin()
            }
        };
        let gx = Mat::from_fn(m, nx, entry);
        let gu = Mat::from_fn(m, nu, |i, j| entry(i, nx + j));
        let rho: Vec<f64> = (0..m).map(|i| 0.5 + i as f64).collect();
        let mut p = KnotPenalty::new(gx.clone(), gu.clone(), rho.clone()).unwrap();
        p.target = (0..m).map(|i| 0.3 * i as f64 - 0.4).collect();
        let x: Vec<f64> = (0..nx).map(|j| (j as f64 * 1.3).cos()).collect();
        let u: Vec<f64> = (0..nu).map(|j| 0.2 - j as f64).collect();
        let r: Vec<f64> = (0..m)
            .map(|i| {
                (0..nx).map(|j| gx[(i, j)] * x[j]).sum::<f64>()
                    + (0..nu).map(|j| gu[(i, j)] * u[j]).sum::<f64>()
                    - p.target[i]
            })
            .collect();
        let value: f64 = (0..m).map(|i| 0.5 * rho[i] * r[i] * r[i]).sum();
        assert!((p.value(&x, &u) - value).abs() < 1e-12);
        let mut gy = vec![0.0; m];
        p.apply(&x, &u, &mut gy);
        for i in 0..m {
            assert!((gy[i] - p.target[i] - r[i]).abs() < 1e-12, "G y row {i}");
        }
        let mut model = QuadraticModel::zeros(nx, nu);
        p.add_to_model(&x, &u, &mut model);
        let QuadraticModel {
            lx,
            lu,
            lxx,
            lux,
            luu,
        } = model;
        let col = |j: usize, i: usize| if j < nx { gx[(i, j)] } else { gu[(i, j - nx)] };
        for a in 0..nx + nu {
            let grad: f64 = (0..m).map(|i| rho[i] * col(a, i) * r[i]).sum();
            let got = if a < nx { lx[a] } else { lu[a - nx] };
            assert!((got - grad).abs() < 1e-12, "gradient {a}");
            for b in 0..nx + nu {
                let h: f64 = (0..m).map(|i| rho[i] * col(a, i) * col(b, i)).sum();
                let got = match (a < nx, b < nx) {
                    (true, true) => lxx[(a, b)],
                    (false, true) => lux[(a - nx, b)],
                    (false, false) => luu[(a - nx, b - nx)],
                    (true, false) => continue,
                };
                assert!((got - h).abs() < 1e-12, "Hessian ({a}, {b})");
            }
        }
    }
}
