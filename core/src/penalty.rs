//! The per-knot quadratic penalty `½ Σ_i ρ_i (G_t y_t − c_t)_i²` that a shooting solver adds to
//! its cost: the hook through which ADMM passes its augmented Lagrangian (paper eq. (29)-(30),
//! with `c_t = z_t − λ_t/ρ`). A solver folds it into each knot's quadratic model and knows
//! nothing else about ADMM.

use crate::error::ProblemError;
use crate::linalg::gemm;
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
    scaled_gx: Mat<f64>,
    scaled_gu: Mat<f64>,
}

impl KnotPenalty {
    /// A penalty with selection/linear map `gx` (m × nx), `gu` (m × nu), weights `rho` (m) and a
    /// zero target.
    pub fn new(gx: Mat<f64>, gu: Mat<f64>, rho: Vec<f64>) -> Result<Self, ProblemError> {
        let m = gx.nrows();
        if gu.nrows() != m || rho.len() != m {
            return Err(ProblemError::Dimension {
                what: "penalty rows (gu rows / rho length)".into(),
                expected: m,
                got: if gu.nrows() != m {
                    gu.nrows()
                } else {
                    rho.len()
                },
            });
        }
        if rho.iter().any(|r| !r.is_finite() || *r < 0.0) {
            return Err(ProblemError::InvalidSetting {
                name: "rho",
                why: "penalty weights must be finite and non-negative".into(),
            });
        }
        let (nx, nu) = (gx.ncols(), gu.ncols());
        let mut p = Self {
            scaled_gx: Mat::zeros(m, nx),
            scaled_gu: Mat::zeros(m, nu),
            hxx: Mat::zeros(nx, nx),
            hux: Mat::zeros(nu, nx),
            huu: Mat::zeros(nu, nu),
            gx,
            gu,
            target: vec![0.0; m],
            rho,
        };
        p.refresh();
        Ok(p)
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

    fn refresh(&mut self) {
        let m = self.rows();
        for i in 0..m {
            for j in 0..self.gx.ncols() {
                self.scaled_gx[(i, j)] = self.rho[i] * self.gx[(i, j)];
            }
            for j in 0..self.gu.ncols() {
                self.scaled_gu[(i, j)] = self.rho[i] * self.gu[(i, j)];
            }
        }
        gemm(
            self.hxx.as_mut(),
            false,
            self.gx.transpose(),
            self.scaled_gx.as_ref(),
            1.0,
        );
        gemm(
            self.hux.as_mut(),
            false,
            self.gu.transpose(),
            self.scaled_gx.as_ref(),
            1.0,
        );
        gemm(
            self.huu.as_mut(),
            false,
            self.gu.transpose(),
            self.scaled_gu.as_ref(),
            1.0,
        );
    }

    fn row_residual(&self, i: usize, x: &[f64], u: &[f64]) -> f64 {
        let mut r = -self.target[i];
        for (j, xj) in x.iter().enumerate() {
            r += self.gx[(i, j)] * xj;
        }
        for (j, uj) in u.iter().enumerate() {
            r += self.gu[(i, j)] * uj;
        }
        r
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
    #[allow(clippy::too_many_arguments)]
    pub fn add_to_model(
        &self,
        x: &[f64],
        u: &[f64],
        lx: &mut [f64],
        lu: &mut [f64],
        lxx: &mut Mat<f64>,
        lux: &mut Mat<f64>,
        luu: &mut Mat<f64>,
    ) {
        for i in 0..self.rows() {
            let r = self.row_residual(i, x, u);
            for (j, l) in lx.iter_mut().enumerate() {
                *l += self.scaled_gx[(i, j)] * r;
            }
            for (j, l) in lu.iter_mut().enumerate() {
                *l += self.scaled_gu[(i, j)] * r;
            }
        }
        *lxx += &self.hxx;
        if !lu.is_empty() {
            *lux += &self.hux;
            *luu += &self.huu;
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
