//! Quadratic programs and the `QpBackend` trait (filled by the QP-backends work).
