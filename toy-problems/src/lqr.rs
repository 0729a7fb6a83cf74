//! Linear-quadratic regulators: the problem builder and an independent Riccati reference.
//!
//! `min Σ_t ½ x_tᵀ Q x_t + ½ u_tᵀ R u_t + ½ x_Tᵀ Q_f x_T  s.t.  x_{t+1} = A x_t + B u_t`.

use crate::linear::LinearDynamics;
use faer::Mat;
use std::sync::Arc;
use tompc_core::linalg::cholesky_in_place;
use tompc_core::{
    AffineResidual, CostSum, ModelError, Problem, ProblemError, Stage, TerminalStage,
};

/// The data of an LQR problem.
#[derive(Debug, Clone)]
pub struct Lqr {
    /// State matrix (nx × nx).
    pub a: Mat<f64>,
    /// Input matrix (nx × nu).
    pub b: Mat<f64>,
    /// Running state weight, SPD.
    pub q: Mat<f64>,
    /// Control weight, SPD.
    pub r: Mat<f64>,
    /// Terminal state weight, SPD.
    pub qf: Mat<f64>,
    /// Initial state.
    pub x0: Vec<f64>,
    /// Horizon T.
    pub horizon: usize,
}

/// Errors building an LQR problem.
#[derive(Debug, thiserror::Error)]
pub enum LqrError {
    /// A weight matrix is not symmetric positive definite.
    #[error("weight {0} is not symmetric positive definite")]
    NotSpd(&'static str),
    /// Bad shapes.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// Problem assembly failed.
    #[error(transparent)]
    Problem(#[from] ProblemError),
}

/// `Lᵀ` with `M = L Lᵀ`, so that `½‖Lᵀ z‖² = ½ zᵀ M z`.
fn sqrt_t(m: &Mat<f64>, name: &'static str) -> Result<Mat<f64>, LqrError> {
    let n = m.nrows();
    if m.ncols() != n {
        return Err(LqrError::NotSpd(name));
    }
    let mut l = m.clone();
    if !cholesky_in_place(l.as_mut()) {
        return Err(LqrError::NotSpd(name));
    }
    Ok(Mat::from_fn(
        n,
        n,
        |i, j| if j >= i { l[(j, i)] } else { 0.0 },
    ))
}

impl Lqr {
    /// Builds the shooting problem (costs as affine residuals `Lᵀx`, `Lᵀu`).
    pub fn problem(&self) -> Result<Problem<LinearDynamics>, LqrError> {
        let nx = self.a.nrows();
        let nu = self.b.ncols();
        let dynamics = Arc::new(LinearDynamics::new(
            self.a.clone(),
            self.b.clone(),
            vec![0.0; nx],
        )?);
        let lq = sqrt_t(&self.q, "Q")?;
        let lr = sqrt_t(&self.r, "R")?;
        let lf = sqrt_t(&self.qf, "Qf")?;
        let mut stages = Vec::with_capacity(self.horizon);
        for _ in 0..self.horizon {
            let cost = CostSum::new(nx, nu)
                .with(
                    "state",
                    AffineResidual::new(lq.clone(), Mat::zeros(nx, nu), vec![0.0; nx])?,
                    1.0,
                )?
                .with(
                    "control",
                    AffineResidual::new(Mat::zeros(nu, nx), lr.clone(), vec![0.0; nu])?,
                    1.0,
                )?;
            stages.push(Stage::new(dynamics.clone(), cost));
        }
        let terminal = CostSum::new(nx, 0).with(
            "terminal",
            AffineResidual::new(lf, Mat::zeros(nx, 0), vec![0.0; nx])?,
            1.0,
        )?;
        Ok(Problem::new(
            self.x0.clone(),
            stages,
            TerminalStage::new(dynamics, terminal),
        )?)
    }

    /// The Riccati recursion's gains K_t (u_t = −K_t x_t) and value Hessians P_t
    /// (V_t(x) = ½ xᵀ P_t x, knot 0 first, the terminal P_T = Q_f last), computed with plain
    /// dense Gaussian elimination: a reference independent of the shooting solvers.
    pub fn riccati_policy(&self) -> (Vec<Mat<f64>>, Vec<Mat<f64>>) {
        let (a, b) = (&self.a, &self.b);
        let mut p = self.qf.clone();
        let mut gains = Vec::with_capacity(self.horizon);
        let mut values = vec![p.clone()];
        for _ in 0..self.horizon {
            let pb = &p * b;
            let s = &self.r + b.transpose() * &pb;
            let rhs = pb.transpose() * a;
            let k = solve_dense(&s, &rhs);
            let pa = &p * a;
            let p_new = &self.q + a.transpose() * &pa - a.transpose() * &pb * &k;
            p = Mat::from_fn(p.nrows(), p.ncols(), |i, j| {
                0.5 * (p_new[(i, j)] + p_new[(j, i)])
            });
            gains.push(k);
            values.push(p.clone());
        }
        gains.reverse();
        values.reverse();
        (gains, values)
    }

    /// The optimal controls and states by the discrete Riccati recursion
    /// ([`Lqr::riccati_policy`]'s gains rolled out from x0).
    pub fn riccati_solution(&self) -> (Vec<Vec<f64>>, Vec<Vec<f64>>, f64) {
        let (a, b) = (&self.a, &self.b);
        let (gains, _) = self.riccati_policy();
        let mut xs = vec![self.x0.clone()];
        let mut us = Vec::new();
        let mut cost = 0.0;
        let quad = |m: &Mat<f64>, v: &[f64]| {
            let mut s = 0.0;
            for i in 0..v.len() {
                for j in 0..v.len() {
                    s += v[i] * m[(i, j)] * v[j];
                }
            }
            0.5 * s
        };
        for k in &gains {
            let x = xs.last().cloned().unwrap_or_default();
            let u: Vec<f64> = (0..k.nrows())
                .map(|i| -(0..x.len()).map(|j| k[(i, j)] * x[j]).sum::<f64>())
                .collect();
            cost += quad(&self.q, &x) + quad(&self.r, &u);
            let xn: Vec<f64> = (0..x.len())
                .map(|i| {
                    (0..x.len()).map(|j| a[(i, j)] * x[j]).sum::<f64>()
                        + (0..u.len()).map(|j| b[(i, j)] * u[j]).sum::<f64>()
                })
                .collect();
            us.push(u);
            xs.push(xn);
        }
        cost += quad(&self.qf, xs.last().map(|v| v.as_slice()).unwrap_or(&[]));
        (xs, us, cost)
    }
}

/// Solves `S X = R` by Gaussian elimination with partial pivoting (S square, non-singular).
fn solve_dense(s: &Mat<f64>, r: &Mat<f64>) -> Mat<f64> {
    let n = s.nrows();
    let mut m = s.clone();
    let mut x = r.clone();
    for col in 0..n {
        let piv = (col..n)
            .max_by(|&i, &j| m[(i, col)].abs().total_cmp(&m[(j, col)].abs()))
            .unwrap_or(col);
        for c in 0..n {
            let t = m[(col, c)];
            m[(col, c)] = m[(piv, c)];
            m[(piv, c)] = t;
        }
        for c in 0..x.ncols() {
            let t = x[(col, c)];
            x[(col, c)] = x[(piv, c)];
            x[(piv, c)] = t;
        }
        for i in col + 1..n {
            let f = m[(i, col)] / m[(col, col)];
            for c in col..n {
                m[(i, c)] -= f * m[(col, c)];
            }
            for c in 0..x.ncols() {
                x[(i, c)] -= f * x[(col, c)];
            }
        }
    }
    for c in 0..x.ncols() {
        for i in (0..n).rev() {
            let mut v = x[(i, c)];
            for k in i + 1..n {
                v -= m[(i, k)] * x[(k, c)];
            }
            x[(i, c)] = v / m[(i, i)];
        }
    }
    x
}
