//! Discrete-time dynamics `x' = f(x, u)` with the model/data split.

use crate::error::ModelError;
use faer::{Mat, MatMut};

/// Discrete dynamics `x_{t+1} = f(x_t, u_t)`.
///
/// The model is immutable and may be shared by many knots; everything a evaluation writes lives in
/// [`Dynamics::Data`], created once per knot by [`Dynamics::create_data`]. The data doubles as the
/// knot's "data collector": cost residuals read it (e.g. frame placements computed by the
/// dynamics), so heavy shared work is done once per knot.
///
/// Solvers never subtract states directly: they use [`Dynamics::state_diff`] and
/// [`Dynamics::state_integrate`], so a Lie-group state (nx ≠ ndx) can be added without touching
/// the solvers. The defaults are Euclidean.
pub trait Dynamics: Send + Sync {
    /// Per-knot workspace and results (`'static`: owned, so costs can be typed handles).
    type Data: Send + 'static;

    /// Dimension of the state representation.
    fn nx(&self) -> usize;
    /// Dimension of the state tangent space (= `nx` for Euclidean states).
    fn ndx(&self) -> usize {
        self.nx()
    }
    /// Dimension of the control.
    fn nu(&self) -> usize;

    /// Creates the workspace of one knot. Called once per knot when a problem is built.
    fn create_data(&self) -> Self::Data;

    /// Evaluates `x_next = f(x, u)`. Must not allocate.
    fn calc(
        &self,
        data: &mut Self::Data,
        x: &[f64],
        u: &[f64],
        x_next: &mut [f64],
    ) -> Result<(), ModelError>;

    /// Fills `fx` (ndx × ndx) and `fu` (ndx × nu). Called after [`Dynamics::calc`] at the same
    /// `(x, u)`, so it may reuse what `calc` stored in `data`.
    fn calc_diff(
        &self,
        data: &mut Self::Data,
        x: &[f64],
        u: &[f64],
        fx: MatMut<'_, f64>,
        fu: MatMut<'_, f64>,
    ) -> Result<(), ModelError>;

    /// Prepares `data` at a terminal state (no control), for terminal costs that read it.
    /// The default does nothing.
    fn calc_terminal(&self, _data: &mut Self::Data, _x: &[f64]) -> Result<(), ModelError> {
        Ok(())
    }

    /// True if [`Dynamics::second_order_contraction`] is analytic. When false, DDP uses the
    /// finite-difference fallback of the default implementation.
    fn has_analytic_second_order(&self) -> bool {
        false
    }

    /// Adds the contraction `Σ_i w_i ∇² f_i(x, u)` to `hxx` (ndx × ndx), `hux` (nu × ndx) and
    /// `huu` (nu × nu): the second-order dynamics term of DDP with `w = V_x'`.
    ///
    /// The default obtains it by central finite differences of [`Dynamics::calc_diff`], so DDP is
    /// real DDP for every dynamics. It may overwrite `data`; solvers call `calc` again before
    /// reading it. Requires Euclidean states.
    #[allow(clippy::too_many_arguments)]
    fn second_order_contraction(
        &self,
        data: &mut Self::Data,
        x: &[f64],
        u: &[f64],
        w: &[f64],
        scratch: &mut SecondOrderScratch,
        mut hxx: MatMut<'_, f64>,
        mut hux: MatMut<'_, f64>,
        mut huu: MatMut<'_, f64>,
    ) -> Result<(), ModelError> {
        let (nx, nu) = (self.nx(), self.nu());
        scratch.ensure(nx, nu);
        let s = scratch;
        s.x.copy_from_slice(x);
        s.u.copy_from_slice(u);
        // Column j of the contraction is d/dz_j (wᵀ [fx fu]) = wᵀ d[fx fu]/dz_j.
        for j in 0..nx + nu {
            let z = if j < nx { s.x[j] } else { s.u[j - nx] };
            let h = 1e-6 * (1.0 + z.abs());
            for plus in [true, false] {
                let zz = if plus { z + h } else { z - h };
                if j < nx {
                    s.x[j] = zz;
                } else {
                    s.u[j - nx] = zz;
                }
                self.calc(data, &s.x, &s.u, &mut s.xn)?;
                let (fx, fu) = if plus {
                    (&mut s.fx_p, &mut s.fu_p)
                } else {
                    (&mut s.fx_m, &mut s.fu_m)
                };
                self.calc_diff(data, &s.x, &s.u, fx.as_mut(), fu.as_mut())?;
            }
            if j < nx {
                s.x[j] = z;
            } else {
                s.u[j - nx] = z;
            }
            let inv = 1.0 / (2.0 * h);
            // d(wᵀ fx)/dz_j: a row over x; d(wᵀ fu)/dz_j: a row over u.
            for c in 0..nx {
                let mut v = 0.0;
                for (r, wr) in w.iter().enumerate() {
                    v += wr * (s.fx_p[(r, c)] - s.fx_m[(r, c)]);
                }
                v *= inv;
                if j < nx {
                    hxx[(c, j)] += v; // ∂²/∂x_c∂x_j
                } else {
                    hux[(j - nx, c)] += v; // ∂²/∂u_{j}∂x_c
                }
            }
            if j >= nx {
                for c in 0..nu {
                    let mut v = 0.0;
                    for (r, wr) in w.iter().enumerate() {
                        v += wr * (s.fu_p[(r, c)] - s.fu_m[(r, c)]);
                    }
                    huu[(c, j - nx)] += v * inv;
                }
            }
        }
        Ok(())
    }

    /// `dx = x1 ⊖ x0`, written into `dx` (length ndx).
    fn state_diff(&self, x0: &[f64], x1: &[f64], dx: &mut [f64]) {
        for ((d, a), b) in dx.iter_mut().zip(x0).zip(x1) {
            *d = b - a;
        }
    }

    /// `out = x ⊕ dx`.
    fn state_integrate(&self, x: &[f64], dx: &[f64], out: &mut [f64]) {
        for ((o, a), d) in out.iter_mut().zip(x).zip(dx) {
            *o = a + d;
        }
    }
}

/// Buffers for the finite-difference second-order fallback; allocated on first use only.
#[derive(Debug, Clone)]
pub struct SecondOrderScratch {
    x: Vec<f64>,
    u: Vec<f64>,
    xn: Vec<f64>,
    fx_p: Mat<f64>,
    fx_m: Mat<f64>,
    fu_p: Mat<f64>,
    fu_m: Mat<f64>,
}

impl Default for SecondOrderScratch {
    fn default() -> Self {
        Self {
            x: Vec::new(),
            u: Vec::new(),
            xn: Vec::new(),
            fx_p: Mat::zeros(0, 0),
            fx_m: Mat::zeros(0, 0),
            fu_p: Mat::zeros(0, 0),
            fu_m: Mat::zeros(0, 0),
        }
    }
}

impl SecondOrderScratch {
    fn ensure(&mut self, nx: usize, nu: usize) {
        if self.x.len() != nx || self.u.len() != nu || self.fx_p.nrows() != nx {
            self.x = vec![0.0; nx];
            self.u = vec![0.0; nu];
            self.xn = vec![0.0; nx];
            self.fx_p = Mat::zeros(nx, nx);
            self.fx_m = Mat::zeros(nx, nx);
            self.fu_p = Mat::zeros(nx, nu);
            self.fu_m = Mat::zeros(nx, nu);
        }
    }
}
