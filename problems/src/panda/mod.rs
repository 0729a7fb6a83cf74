//! The Franka Panda: dynamics over `tompc-multibody`, task residuals, and the ToMPC problem.
