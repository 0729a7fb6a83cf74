//! Finite-difference checks of a model's derivatives, for a user to run on their own model:
//! [`DynamicsCheck`] compares the `f_x`, `f_u` of a [`Dynamics`] and [`ResidualCheck`] the
//! `r_x`, `r_u` of a [`Residual`] with central differences at a given `(x, u)`.
//!
//! States are perturbed and compared through the dynamics' own state space: column `j` of the
//! numeric `f_x` is `[f(x ⊕ h e_j, u) ⊖ f(x, u) − f(x ⊕ (−h e_j), u) ⊖ f(x, u)] / 2h` with
//! [`Dynamics::state_integrate`] for ⊕ and [`Dynamics::state_diff`] for ⊖, so a Lie-group state
//! (`nx ≠ ndx`) is checked in its tangent space; controls and residuals are Euclidean.
//!
//! A check evaluates the model in the order a [`Problem`](crate::Problem) does (`calc`, the
//! residual's `calc`, `calc_diff`, the residual's `calc_diff`; `calc_terminal` at the terminal
//! knot), so a residual that reads what the dynamics stored in their data is checked as it is
//! used. The check structs allocate when they are created only; [`DynamicsCheck::check`] and
//! [`ResidualCheck::check`] allocate nothing (except to describe an error).
//!
//! # What passes
//!
//! Every entry is compared as `e = |a − n|` (`a` analytic, `n` numeric) and as the relative
//! error `e / (1 + ‖N‖)`, relative to the scale of its derivative: `‖N‖` is the largest
//! magnitude in the entry's block of finite differences (all of `f_x`, say), since the
//! rounding and truncation errors of finite differences grow with the model's scale, not with
//! the entry's own size. For a derivative of entries below one the relative error is about
//! the absolute one. The [`DerivativeReport`] names the largest of both and where they are; its
//! [`max_error`](DerivativeReport::max_error) is the largest relative error, and
//! [`check(tol)`](DerivativeReport::check) passes when it is at most `tol`. The tolerance is the
//! caller's: central differences with step `h` are off by about `h² |f'''|` (truncation) plus
//! `ε |f| / h` (rounding, ε ≈ 2.2e-16), so with the default `h = 1e-6` a correct derivative of
//! a model of moderate scale (values, derivatives and their curvature of order one to a
//! hundred) gives relative errors of 1e-10 to 1e-8, while a wrong sign, factor or missing term gives an
//! error of the size of the term. `1e-6` separates them; a stiff or badly scaled model (a
//! sharp smoothing, a large gain) may need a looser tolerance or another
//! [`NumdiffSettings::with_step`]. A kink (`abs`, a
//! clamp, a contact switch) within `h` of the point gives a large error that is not a bug:
//! check away from kinks.
//!
//! ```
//! use faer::MatMut;
//! use tompc_core::numdiff::DynamicsCheck;
//! use tompc_core::{Dynamics, ModelError};
//!
//! /// x' = x + 0.1 sin(x) u
//! struct Scalar;
//! impl Dynamics for Scalar {
//!     type Data = ();
//!     fn nx(&self) -> usize { 1 }
//!     fn nu(&self) -> usize { 1 }
//!     fn create_data(&self) {}
//!     fn calc(&self, _: &mut (), x: &[f64], u: &[f64], xn: &mut [f64]) -> Result<(), ModelError> {
//!         xn[0] = x[0] + 0.1 * x[0].sin() * u[0];
//!         Ok(())
//!     }
//!     fn calc_diff(
//!         &self, _: &mut (), x: &[f64], u: &[f64],
//!         mut fx: MatMut<'_, f64>, mut fu: MatMut<'_, f64>,
//!     ) -> Result<(), ModelError> {
//!         fx[(0, 0)] = 1.0 + 0.1 * x[0].cos() * u[0];
//!         fu[(0, 0)] = 0.1 * x[0].sin();
//!         Ok(())
//!     }
//! }
//!
//! let mut check = DynamicsCheck::new(&Scalar); // the workspace, made once
//! let report = check.check(&[0.3], &[2.0]).unwrap();
//! assert!(report.max_error() < 1e-8);
//! report.check(1e-6).unwrap();
//! ```

#![warn(missing_docs)]

mod report;
#[cfg(test)]
mod tests;

pub use report::{Block, DerivativeMismatch, DerivativeReport, Entry};

use crate::cost::Residual;
use crate::dynamics::Dynamics;
use crate::error::{check_len, ModelError};
use faer::{Mat, MatMut, MatRef};
use report::compare;

/// The step of the central differences. The default step, `1e-6`, suits models whose states
/// and controls are of order one; it is an absolute step in the tangent coordinates of the
/// state and in the control.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NumdiffSettings {
    step: f64,
}

impl Default for NumdiffSettings {
    fn default() -> Self {
        Self { step: 1e-6 }
    }
}

impl NumdiffSettings {
    /// Settings with the step `h` (finite and positive; `1e-4` to `1e-8` are sensible).
    pub fn with_step(step: f64) -> Result<Self, ModelError> {
        if step.is_finite() && step > 0.0 {
            Ok(Self { step })
        } else {
            Err(ModelError::Invalid {
                what: "finite-difference step".into(),
                why: format!("{step} is not a finite positive number"),
            })
        }
    }

    /// The step `h`.
    pub fn step(&self) -> f64 {
        self.step
    }
}

/// Checks `calc_diff` of a [`Dynamics`] against central differences of its `calc`. Holds the
/// dynamics' data and every buffer: create it once, call [`DynamicsCheck::check`] at as many
/// points as wanted.
pub struct DynamicsCheck<'m, D: Dynamics> {
    dynamics: &'m D,
    data: D::Data,
    central: Central,
    next: Vec<f64>,
    next_perturbed: Vec<f64>,
    fx: Mat<f64>,
    fu: Mat<f64>,
    fx_fd: Mat<f64>,
    fu_fd: Mat<f64>,
}

impl<'m, D: Dynamics> DynamicsCheck<'m, D> {
    /// The check of `dynamics` with the default step.
    pub fn new(dynamics: &'m D) -> Self {
        Self::with_settings(dynamics, NumdiffSettings::default())
    }

    /// The check of `dynamics` with `settings`.
    pub fn with_settings(dynamics: &'m D, settings: NumdiffSettings) -> Self {
        let (nx, ndx, nu) = (dynamics.nx(), dynamics.ndx(), dynamics.nu());
        Self {
            dynamics,
            data: dynamics.create_data(),
            central: Central::new(settings, nx, ndx, nu, ndx),
            next: vec![0.0; nx],
            next_perturbed: vec![0.0; nx],
            fx: Mat::zeros(ndx, ndx),
            fu: Mat::zeros(ndx, nu),
            fx_fd: Mat::zeros(ndx, ndx),
            fu_fd: Mat::zeros(ndx, nu),
        }
    }

    /// Compares `f_x`, `f_u` at `(x, u)` with central differences. Errors: a wrong length of `x`
    /// or `u`, a non-finite input, `f(x, u)` or derivative, or the model's own error.
    pub fn check(&mut self, x: &[f64], u: &[f64]) -> Result<DerivativeReport, ModelError> {
        let d = self.dynamics;
        check_point(d, x, Some(u))?;
        d.calc(&mut self.data, x, u, &mut self.next)?;
        if !self.next.iter().all(|v| v.is_finite()) {
            return Err(ModelError::NonFinite("f(x, u)".into()));
        }
        d.calc_diff(&mut self.data, x, u, self.fx.as_mut(), self.fu.as_mut())?;
        let (data, next, perturbed) = (&mut self.data, &self.next, &mut self.next_perturbed);
        self.central.run(
            d,
            x,
            u,
            |xp, up, out| {
                d.calc(data, xp, up, perturbed)?;
                d.state_diff(next, perturbed, out);
                Ok(())
            },
            self.fx_fd.as_mut(),
            self.fu_fd.as_mut(),
        )?;
        compare([
            (Block::Fx, self.fx.as_ref(), self.fx_fd.as_ref()),
            (Block::Fu, self.fu.as_ref(), self.fu_fd.as_ref()),
        ])
    }

    /// `f_x` as the model wrote it at the last check.
    pub fn fx(&self) -> MatRef<'_, f64> {
        self.fx.as_ref()
    }
    /// `f_u` as the model wrote it at the last check.
    pub fn fu(&self) -> MatRef<'_, f64> {
        self.fu.as_ref()
    }
    /// The central-difference `f_x` of the last check.
    pub fn fx_numeric(&self) -> MatRef<'_, f64> {
        self.fx_fd.as_ref()
    }
    /// The central-difference `f_u` of the last check.
    pub fn fu_numeric(&self) -> MatRef<'_, f64> {
        self.fu_fd.as_ref()
    }
}

/// Checks `calc_diff` of a [`Residual`] against central differences of its `calc`, the
/// `dynamics` evaluated first at every point (the residual may read their data). Create it
/// once, call [`ResidualCheck::check`] (running knots) or [`ResidualCheck::check_terminal`]
/// (the terminal knot: no control) at as many points as wanted.
pub struct ResidualCheck<'m, D: Dynamics, R: Residual<D::Data> + ?Sized> {
    dynamics: &'m D,
    residual: &'m R,
    data: D::Data,
    central: Central,
    next: Vec<f64>,
    fx: Mat<f64>,
    fu: Mat<f64>,
    r: Vec<f64>,
    rx: Mat<f64>,
    ru: Mat<f64>,
    rx_fd: Mat<f64>,
    ru_fd: Mat<f64>,
    terminal: bool,
}

impl<'m, D: Dynamics, R: Residual<D::Data> + ?Sized> ResidualCheck<'m, D, R> {
    /// The check of `residual` on the knot data of `dynamics`, with the default step.
    pub fn new(dynamics: &'m D, residual: &'m R) -> Self {
        Self::with_settings(dynamics, residual, NumdiffSettings::default())
    }

    /// The check of `residual` on the knot data of `dynamics`, with `settings`.
    pub fn with_settings(dynamics: &'m D, residual: &'m R, settings: NumdiffSettings) -> Self {
        let (nx, ndx, nu, dim) = (dynamics.nx(), dynamics.ndx(), dynamics.nu(), residual.dim());
        Self {
            dynamics,
            residual,
            data: dynamics.create_data(),
            central: Central::new(settings, nx, ndx, nu, dim),
            next: vec![0.0; nx],
            fx: Mat::zeros(ndx, ndx),
            fu: Mat::zeros(ndx, nu),
            r: vec![0.0; dim],
            rx: Mat::zeros(dim, ndx),
            ru: Mat::zeros(dim, nu),
            rx_fd: Mat::zeros(dim, ndx),
            ru_fd: Mat::zeros(dim, nu),
            terminal: false,
        }
    }

    /// Compares `r_x`, `r_u` at a running knot's `(x, u)` with central differences (the
    /// dynamics' `calc` runs before the residual's at every point, their `calc_diff` before the
    /// residual's). Errors as [`DynamicsCheck::check`].
    pub fn check(&mut self, x: &[f64], u: &[f64]) -> Result<DerivativeReport, ModelError> {
        self.run(x, u, false)
    }

    /// Compares `r_x` at a terminal knot's `x` (no control: the dynamics' `calc_terminal` runs
    /// before the residual at every point, which gets an empty `u`).
    pub fn check_terminal(&mut self, x: &[f64]) -> Result<DerivativeReport, ModelError> {
        self.run(x, &[], true)
    }

    fn run(
        &mut self,
        x: &[f64],
        u: &[f64],
        terminal: bool,
    ) -> Result<DerivativeReport, ModelError> {
        let (d, res) = (self.dynamics, self.residual);
        check_point(d, x, (!terminal).then_some(u))?;
        self.terminal = terminal;
        let (data, next) = (&mut self.data, &mut self.next);
        evaluate(d, res, terminal, data, next, x, u, &mut self.r)?;
        if !self.r.iter().all(|v| v.is_finite()) {
            return Err(ModelError::NonFinite("r(x, u)".into()));
        }
        if !terminal {
            d.calc_diff(data, x, u, self.fx.as_mut(), self.fu.as_mut())?;
        }
        let nu = u.len();
        let ru = self.ru.as_mut().subcols_mut(0, nu);
        res.calc_diff(data, x, u, self.rx.as_mut(), ru)?;
        self.central.run(
            d,
            x,
            u,
            |xp, up, r| evaluate(d, res, terminal, data, next, xp, up, r),
            self.rx_fd.as_mut(),
            self.ru_fd.as_mut().subcols_mut(0, nu),
        )?;
        compare([
            (Block::Rx, self.rx.as_ref(), self.rx_fd.as_ref()),
            (Block::Ru, self.ru(), self.ru_numeric()),
        ])
    }

    /// `r_x` as the residual wrote it at the last check.
    pub fn rx(&self) -> MatRef<'_, f64> {
        self.rx.as_ref()
    }
    /// `r_u` as the residual wrote it at the last check (no column after a terminal check).
    pub fn ru(&self) -> MatRef<'_, f64> {
        self.ru.as_ref().subcols(0, self.nu_checked())
    }
    /// The central-difference `r_x` of the last check.
    pub fn rx_numeric(&self) -> MatRef<'_, f64> {
        self.rx_fd.as_ref()
    }
    /// The central-difference `r_u` of the last check.
    pub fn ru_numeric(&self) -> MatRef<'_, f64> {
        self.ru_fd.as_ref().subcols(0, self.nu_checked())
    }

    fn nu_checked(&self) -> usize {
        if self.terminal {
            0
        } else {
            self.ru.ncols()
        }
    }
}

/// [`DynamicsCheck::check`] with a workspace made for this one call.
pub fn check_dynamics<D: Dynamics>(
    dynamics: &D,
    x: &[f64],
    u: &[f64],
) -> Result<DerivativeReport, ModelError> {
    DynamicsCheck::new(dynamics).check(x, u)
}

/// [`ResidualCheck::check`] with a workspace made for this one call.
pub fn check_residual<D: Dynamics, R: Residual<D::Data> + ?Sized>(
    dynamics: &D,
    residual: &R,
    x: &[f64],
    u: &[f64],
) -> Result<DerivativeReport, ModelError> {
    ResidualCheck::new(dynamics, residual).check(x, u)
}

/// [`ResidualCheck::check_terminal`] with a workspace made for this one call.
pub fn check_terminal_residual<D: Dynamics, R: Residual<D::Data> + ?Sized>(
    dynamics: &D,
    residual: &R,
    x: &[f64],
) -> Result<DerivativeReport, ModelError> {
    ResidualCheck::new(dynamics, residual).check_terminal(x)
}

/// The residual at `(x, u)` after the dynamics at the same point (`calc_terminal` at the
/// terminal knot, `calc` else).
#[allow(clippy::too_many_arguments)]
fn evaluate<D: Dynamics, R: Residual<D::Data> + ?Sized>(
    dynamics: &D,
    residual: &R,
    terminal: bool,
    data: &mut D::Data,
    next: &mut [f64],
    x: &[f64],
    u: &[f64],
    r: &mut [f64],
) -> Result<(), ModelError> {
    if terminal {
        dynamics.calc_terminal(data, x)?;
    } else {
        dynamics.calc(data, x, u, next)?;
    }
    residual.calc(data, x, u, r)
}

/// Lengths and finiteness of a point (`u` is `None` at a terminal knot).
fn check_point<D: Dynamics>(d: &D, x: &[f64], u: Option<&[f64]>) -> Result<(), ModelError> {
    check_len("x", d.nx(), x.len())?;
    if !x.iter().all(|v| v.is_finite()) {
        return Err(ModelError::NonFinite("x".into()));
    }
    if let Some(u) = u {
        check_len("u", d.nu(), u.len())?;
        if !u.iter().all(|v| v.is_finite()) {
            return Err(ModelError::NonFinite("u".into()));
        }
    }
    Ok(())
}

/// The central differences of a function of `(x, u)` with values in `R^m`: the perturbed
/// points and the two values of each column.
struct Central {
    step: f64,
    dx: Vec<f64>,
    x: Vec<f64>,
    u: Vec<f64>,
    plus: Vec<f64>,
    minus: Vec<f64>,
}

impl Central {
    fn new(settings: NumdiffSettings, nx: usize, ndx: usize, nu: usize, m: usize) -> Self {
        Self {
            step: settings.step,
            dx: vec![0.0; ndx],
            x: vec![0.0; nx],
            u: vec![0.0; nu],
            plus: vec![0.0; m],
            minus: vec![0.0; m],
        }
    }

    /// Fills `by_x` (m × ndx) and `by_u` (m × u.len()) with `(g(z + h e_j) − g(z − h e_j)) / 2h`,
    /// `x` moved along its tangent by `dynamics.state_integrate`, where `g(x, u, out)` writes
    /// the function's value.
    fn run<D: Dynamics>(
        &mut self,
        dynamics: &D,
        x: &[f64],
        u: &[f64],
        mut g: impl FnMut(&[f64], &[f64], &mut [f64]) -> Result<(), ModelError>,
        mut by_x: MatMut<'_, f64>,
        mut by_u: MatMut<'_, f64>,
    ) -> Result<(), ModelError> {
        let (ndx, h) = (self.dx.len(), self.step);
        let up = &mut self.u[..u.len()];
        for j in 0..ndx + u.len() {
            for (sign, out) in [(1.0, &mut self.plus), (-1.0, &mut self.minus)] {
                up.copy_from_slice(u);
                if j < ndx {
                    self.dx.fill(0.0);
                    self.dx[j] = sign * h;
                    dynamics.state_integrate(x, &self.dx, &mut self.x);
                } else {
                    self.x.copy_from_slice(x);
                    up[j - ndx] += sign * h;
                }
                g(&self.x, up, out)?;
            }
            for (i, (p, m)) in self.plus.iter().zip(&self.minus).enumerate() {
                let v = (p - m) / (2.0 * h);
                if j < ndx {
                    by_x[(i, j)] = v;
                } else {
                    by_u[(i, j - ndx)] = v;
                }
            }
        }
        Ok(())
    }
}
