//! Shooting solvers for tompc: iLQR, DDP and FDDP over one backward/forward machinery.
