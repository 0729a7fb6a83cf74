//! Generic residuals usable with any dynamics: state and control tracking, and affine maps.

use crate::cost::Residual;
use crate::error::{check_len, ModelError};
use crate::linalg::affine;
use faer::{Mat, MatMut};

/// `r = x − x_ref` (Euclidean states): [`Tracking`] of the state.
pub type StateResidual = Tracking<false>;

/// `r = u − u_ref`: [`Tracking`] of the control.
pub type ControlResidual = Tracking<true>;

/// `r = v − v_ref` where v is the state x (`CONTROL = false`, [`StateResidual`]) or the
/// control u (`CONTROL = true`, [`ControlResidual`]). One type for both, so that their
/// residual and Jacobian are written once.
#[derive(Debug, Clone)]
pub struct Tracking<const CONTROL: bool> {
    /// The reference state or control.
    pub reference: Vec<f64>,
}

impl<const CONTROL: bool> Tracking<CONTROL> {
    const WHAT: &'static str = if CONTROL { "control" } else { "state" };

    /// Tracks `reference` (zeros for plain state or control regularisation).
    pub fn new(reference: Vec<f64>) -> Self {
        Self { reference }
    }

    /// Replaces the reference (same length).
    pub fn set_reference(&mut self, reference: &[f64]) -> Result<(), ModelError> {
        check_len(Self::WHAT, self.reference.len(), reference.len())?;
        if reference.iter().any(|v| !v.is_finite()) {
            return Err(ModelError::NonFinite(format!("{} reference", Self::WHAT)));
        }
        self.reference.copy_from_slice(reference);
        Ok(())
    }
}

impl<S: 'static, const CONTROL: bool> Residual<S> for Tracking<CONTROL> {
    fn dim(&self) -> usize {
        self.reference.len()
    }
    fn calc(&self, _: &S, x: &[f64], u: &[f64], r: &mut [f64]) -> Result<(), ModelError> {
        let v = if CONTROL { u } else { x };
        check_len(Self::WHAT, self.reference.len(), v.len())?;
        for ((ri, vi), vr) in r.iter_mut().zip(v).zip(&self.reference) {
            *ri = vi - vr;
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
        let mut jacobian = if CONTROL { ru } else { rx };
        for i in 0..self.reference.len() {
            jacobian[(i, i)] = 1.0;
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
        check_len("affine residual B rows", a.nrows(), b.nrows())?;
        check_len("affine residual c", a.nrows(), c.len())?;
        Ok(Self { a, b, c })
    }

    /// Replaces the offset `c` (length m), e.g. a new reference for an MPC cycle.
    pub fn set_reference(&mut self, reference: &[f64]) -> Result<(), ModelError> {
        check_len("affine offset", self.c.len(), reference.len())?;
        self.c.copy_from_slice(reference);
        Ok(())
    }
}

impl<S: 'static> Residual<S> for AffineResidual {
    fn dim(&self) -> usize {
        self.c.len()
    }
    fn calc(&self, _: &S, x: &[f64], u: &[f64], r: &mut [f64]) -> Result<(), ModelError> {
        check_len("affine residual x", self.a.ncols(), x.len())?;
        check_len("affine residual u", self.b.ncols(), u.len())?;
        affine(self.a.as_ref(), self.b.as_ref(), &self.c, x, u, r);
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
