//! Generic residuals usable with any dynamics: state and control tracking, and affine maps.

use crate::cost::Residual;
use crate::error::ModelError;
use faer::{Mat, MatMut};

fn check(what: &str, expected: usize, got: usize) -> Result<(), ModelError> {
    if expected == got {
        Ok(())
    } else {
        Err(ModelError::Dimension {
            what: what.into(),
            expected,
            got,
        })
    }
}

/// `r = x − x_ref` (Euclidean states).
#[derive(Debug, Clone)]
pub struct StateResidual {
    /// The reference state.
    pub reference: Vec<f64>,
}

impl StateResidual {
    /// Tracks `reference`.
    pub fn new(reference: Vec<f64>) -> Self {
        Self { reference }
    }

    pub fn set_reference(&mut self, reference: &[f64]) -> Result<(), ModelError> {
        check("state reference", self.reference.len(), reference.len())?;
        self.reference.copy_from_slice(reference);
        Ok(())
    }
}

impl<S: 'static> Residual<S> for StateResidual {
    fn dim(&self) -> usize {
        self.reference.len()
    }
    fn calc(&self, _: &S, x: &[f64], _u: &[f64], r: &mut [f64]) -> Result<(), ModelError> {
        check("state residual x", self.reference.len(), x.len())?;
        for ((ri, xi), xr) in r.iter_mut().zip(x).zip(&self.reference) {
            *ri = xi - xr;
        }
        Ok(())
    }
    fn calc_diff(
        &self,
        _: &S,
        _x: &[f64],
        _u: &[f64],
        mut rx: MatMut<'_, f64>,
        mut ru: MatMut<'_, f64>,
    ) -> Result<(), ModelError> {
        rx.fill(0.0);
        ru.fill(0.0);
        for i in 0..self.reference.len() {
            rx[(i, i)] = 1.0;
        }
        Ok(())
    }
}

/// `r = u − u_ref`.
#[derive(Debug, Clone)]
pub struct ControlResidual {
    /// The reference control.
    pub reference: Vec<f64>,
}

impl ControlResidual {
    /// Tracks `reference` (zeros for plain control regularisation).
    pub fn new(reference: Vec<f64>) -> Self {
        Self { reference }
    }

    pub fn set_reference(&mut self, reference: &[f64]) -> Result<(), ModelError> {
        check("control reference", self.reference.len(), reference.len())?;
        self.reference.copy_from_slice(reference);
        Ok(())
    }
}

impl<S: 'static> Residual<S> for ControlResidual {
    fn dim(&self) -> usize {
        self.reference.len()
    }
    fn calc(&self, _: &S, _x: &[f64], u: &[f64], r: &mut [f64]) -> Result<(), ModelError> {
        check("control residual u", self.reference.len(), u.len())?;
        for ((ri, ui), ur) in r.iter_mut().zip(u).zip(&self.reference) {
            *ri = ui - ur;
        }
        Ok(())
    }
    fn calc_diff(
        &self,
        _: &S,
        _x: &[f64],
        _u: &[f64],
        mut rx: MatMut<'_, f64>,
        mut ru: MatMut<'_, f64>,
    ) -> Result<(), ModelError> {
        rx.fill(0.0);
        ru.fill(0.0);
        for i in 0..self.reference.len() {
            ru[(i, i)] = 1.0;
        }
        Ok(())
    }
}

/// `r = A x + B u + c`: with `A = Lᵀ` for `Q = L Lᵀ` this gives any quadratic `½ xᵀ Q x`.
#[derive(Debug, Clone)]
pub struct AffineResidual {
    a: Mat<f64>,
    b: Mat<f64>,
    /// The offset `c` (settable as the reference).
    pub c: Vec<f64>,
}

impl AffineResidual {
    /// `r = A x + B u + c`; `A` is m × nx, `B` m × nu (nu = 0 at the terminal knot).
    pub fn new(a: Mat<f64>, b: Mat<f64>, c: Vec<f64>) -> Result<Self, ModelError> {
        check("affine residual B rows", a.nrows(), b.nrows())?;
        check("affine residual c", a.nrows(), c.len())?;
        Ok(Self { a, b, c })
    }

    pub fn set_reference(&mut self, reference: &[f64]) -> Result<(), ModelError> {
        check("affine offset", self.c.len(), reference.len())?;
        self.c.copy_from_slice(reference);
        Ok(())
    }
}

impl<S: 'static> Residual<S> for AffineResidual {
    fn dim(&self) -> usize {
        self.c.len()
    }
    fn calc(&self, _: &S, x: &[f64], u: &[f64], r: &mut [f64]) -> Result<(), ModelError> {
        check("affine residual x", self.a.ncols(), x.len())?;
        check("affine residual u", self.b.ncols(), u.len())?;
        for (i, ri) in r.iter_mut().enumerate() {
            let mut v = self.c[i];
            for (j, xj) in x.iter().enumerate() {
                v += self.a[(i, j)] * xj;
            }
            for (j, uj) in u.iter().enumerate() {
                v += self.b[(i, j)] * uj;
            }
            *ri = v;
        }
        Ok(())
    }
    fn calc_diff(
        &self,
        _: &S,
        _x: &[f64],
        _u: &[f64],
        mut rx: MatMut<'_, f64>,
        mut ru: MatMut<'_, f64>,
    ) -> Result<(), ModelError> {
        rx.copy_from(&self.a);
        ru.copy_from(&self.b);
        Ok(())
    }
}
