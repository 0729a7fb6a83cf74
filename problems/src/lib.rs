//! Ready optimal-control problems for tompc: LQR, double integrator, pendulum, cart-pole, and the Panda ToMPC.
