//! Linear dynamics `x' = A x + B u + c`, the LQR building block, and the double integrator.

use faer::{Mat, MatMut};
use tompc_core::linalg::affine;
use tompc_core::{DimensionError, Dynamics, ModelError};

/// Discrete linear dynamics `x' = A x + B u + c`. Its second-order term is zero (analytic).
#[derive(Debug, Clone)]
pub struct LinearDynamics {
    a: Mat<f64>,
    b: Mat<f64>,
    c: Vec<f64>,
}

impl LinearDynamics {
    /// `x' = A x + B u + c`; A must be square and B, c must have as many rows as A.
    pub fn new(a: Mat<f64>, b: Mat<f64>, c: Vec<f64>) -> Result<Self, ModelError> {
        let n = a.nrows();
        for (what, got) in [
            ("A columns", a.ncols()),
            ("B rows", b.nrows()),
            ("c length", c.len()),
        ] {
            if got != n {
                return Err(ModelError::Dimension(DimensionError::new(
                    format!("linear dynamics {what}"),
                    n,
                    got,
                )));
            }
        }
        Ok(Self { a, b, c })
    }

    /// The matrix A.
    pub fn a(&self) -> &Mat<f64> {
        &self.a
    }
    /// The matrix B.
    pub fn b(&self) -> &Mat<f64> {
        &self.b
    }
}

impl Dynamics for LinearDynamics {
    type Data = ();
    fn nx(&self) -> usize {
        self.a.nrows()
    }
    fn nu(&self) -> usize {
        self.b.ncols()
    }
    fn create_data(&self) {}
    fn calc(&self, _: &mut (), x: &[f64], u: &[f64], x_next: &mut [f64]) -> Result<(), ModelError> {
        affine(self.a.as_ref(), self.b.as_ref(), &self.c, x, u, x_next);
        Ok(())
    }
    fn calc_diff(
        &self,
        _: &mut (),
        _x: &[f64],
        _u: &[f64],
        mut fx: MatMut<'_, f64>,
        mut fu: MatMut<'_, f64>,
    ) -> Result<(), ModelError> {
        fx.copy_from(&self.a);
        fu.copy_from(&self.b);
        Ok(())
    }
    fn has_analytic_second_order(&self) -> bool {
        true
    }
    #[allow(clippy::too_many_arguments)]
    fn second_order_contraction(
        &self,
        _: &mut (),
        _x: &[f64],
        _u: &[f64],
        _w: &[f64],
        _scratch: &mut tompc_core::SecondOrderScratch,
        _hxx: MatMut<'_, f64>,
        _hux: MatMut<'_, f64>,
        _huu: MatMut<'_, f64>,
    ) -> Result<(), ModelError> {
        Ok(())
    }
}

/// A unit-mass point in `dim` dimensions, state (position, velocity), explicit Euler with `dt`.
pub fn double_integrator(dim: usize, dt: f64) -> LinearDynamics {
    let n = 2 * dim;
    let a = Mat::from_fn(n, n, |i, j| {
        if i == j {
            1.0
        } else if j == i + dim && i < dim {
            dt
        } else {
            0.0
        }
    });
    let b = Mat::from_fn(n, dim, |i, j| if i == j + dim { dt } else { 0.0 });
    // Shapes are consistent by construction.
    LinearDynamics {
        a,
        b,
        c: vec![0.0; n],
    }
}
