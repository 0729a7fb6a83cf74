//! QP backends for tompc: a dense dual active-set solver of our own ([`DenseActiveSet`]),
//! Clarabel ([`ClarabelBackend`]) and OSQP (`OsqpBackend`, cargo feature `osqp`), all behind
//! [`tompc_core::qp::QpBackend`] and chosen at run time by a [`QpBackendKind`] through
//! [`make_backend`].
//!
//! The dense backend is the one for ADMM's z-step (tens of variables, re-solved with hot start);
//! Clarabel and OSQP are references and fallbacks for larger or harder problems.

#![warn(missing_docs)]

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};
use tompc_core::qp::{QpBackend, QpError, QpProblem, QpSettings, QpSolution};

pub mod clarabel_backend;
pub mod dense;
#[cfg(feature = "osqp")]
pub mod osqp_backend;

pub use clarabel_backend::ClarabelBackend;
pub use dense::{DenseActiveSet, DenseSettings};
#[cfg(feature = "osqp")]
pub use osqp_backend::OsqpBackend;

/// Which QP backend to use; the config value of `qp_backend` (`"dense" | "clarabel" | "osqp"`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum QpBackendKind {
    /// [`DenseActiveSet`]: our dense dual active-set solver with hot start (default).
    #[default]
    Dense,
    /// [`ClarabelBackend`]: Clarabel's interior-point method.
    Clarabel,
    /// `OsqpBackend`: OSQP's ADMM (needs the cargo feature `osqp`).
    Osqp,
}

impl QpBackendKind {
    /// Every kind, in documentation order.
    pub const ALL: [QpBackendKind; 3] = [
        QpBackendKind::Dense,
        QpBackendKind::Clarabel,
        QpBackendKind::Osqp,
    ];

    /// The config name (`"dense"`, `"clarabel"`, `"osqp"`).
    pub fn name(self) -> &'static str {
        match self {
            QpBackendKind::Dense => "dense",
            QpBackendKind::Clarabel => "clarabel",
            QpBackendKind::Osqp => "osqp",
        }
    }

    /// Whether this build can make the backend (OSQP needs the cargo feature `osqp`).
    pub fn is_available(self) -> bool {
        match self {
            QpBackendKind::Dense | QpBackendKind::Clarabel => true,
            QpBackendKind::Osqp => cfg!(feature = "osqp"),
        }
    }
}

impl fmt::Display for QpBackendKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.pad(self.name())
    }
}

/// Error of parsing a [`QpBackendKind`] from a string.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("unknown QP backend `{0}` (expected \"dense\", \"clarabel\" or \"osqp\")")]
pub struct UnknownBackend(pub String);

impl FromStr for QpBackendKind {
    type Err = UnknownBackend;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "dense" => Ok(QpBackendKind::Dense),
            "clarabel" => Ok(QpBackendKind::Clarabel),
            "osqp" => Ok(QpBackendKind::Osqp),
            other => Err(UnknownBackend(other.to_string())),
        }
    }
}

/// Makes a backend of `kind` configured by `settings` (validated here). Call
/// [`QpBackend::setup`] on it before use.
///
/// Asking for [`QpBackendKind::Osqp`] in a build without the cargo feature `osqp` is
/// [`QpError::Unavailable`] naming the feature.
pub fn make_backend(
    kind: QpBackendKind,
    settings: &QpSettings,
) -> Result<Box<dyn QpBackend>, QpError> {
    settings.validate()?;
    match kind {
        QpBackendKind::Dense => Ok(Box::new(DenseActiveSet::with_settings(
            DenseSettings::from_common(settings),
        ))),
        QpBackendKind::Clarabel => Ok(Box::new(ClarabelBackend::new(settings.clone()))),
        QpBackendKind::Osqp => make_osqp(settings),
    }
}

#[cfg(feature = "osqp")]
fn make_osqp(settings: &QpSettings) -> Result<Box<dyn QpBackend>, QpError> {
    Ok(Box::new(OsqpBackend::new(settings.clone())))
}

#[cfg(not(feature = "osqp"))]
fn make_osqp(_settings: &QpSettings) -> Result<Box<dyn QpBackend>, QpError> {
    Err(QpError::Unavailable {
        backend: "osqp",
        reason: "tompc-qp-backends was built without its cargo feature `osqp` \
                 (build with `--features osqp`; it compiles OSQP's C sources and needs cmake)"
            .to_string(),
    })
}

/// Independent feasibility check of a third-party "solved" answer: the largest bound violation of
/// `Ax` must be below `max(1e-6, 1e3 eps_abs) (1 + max finite |bound|)`.
/// The backend's copy of the problem, for an update (`NotSetUp` before `setup`).
pub(crate) fn set_up(prob: &mut Option<QpProblem>) -> Result<&mut QpProblem, QpError> {
    prob.as_mut().ok_or(QpError::NotSetUp)
}

pub(crate) fn primal_feasible(prob: &QpProblem, sol: &QpSolution, eps_abs: f64) -> bool {
    let kkt = prob.kkt_residuals(sol.x.as_ref(), sol.y.as_ref());
    let bmax = (0..prob.m()).fold(0.0f64, |a, i| {
        let l = if prob.l[i].is_finite() {
            prob.l[i].abs()
        } else {
            0.0
        };
        let u = if prob.u[i].is_finite() {
            prob.u[i].abs()
        } else {
            0.0
        };
        a.max(l).max(u)
    });
    kkt.primal <= (1e3 * eps_abs).max(1e-6) * (1.0 + bmax)
}
