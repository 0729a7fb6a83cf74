//! QP backends for tompc: a dense active-set solver of our own ([`DenseActiveSet`]), Clarabel
//! ([`ClarabelBackend`]) and OSQP ([`OsqpBackend`], cargo feature `osqp`), all behind
//! [`tompc_core::qp::QpBackend`] and chosen at run time by [`QpBackendKind`] through
//! [`make_backend`].

pub mod dense;

pub use dense::{DenseActiveSet, DenseSettings};
