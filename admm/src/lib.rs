//! ADMM for tompc: pairs any shooting solver with any QP backend to enforce hard constraints.
