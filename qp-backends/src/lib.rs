//! QP backends for tompc: a dense active-set solver, Clarabel and OSQP.
