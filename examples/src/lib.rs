//! Runnable examples of tompc (`cargo run --release -p tompc-examples --example NAME`): a
//! problem of your own (`custom_problem`), every shooting solver × QP backend from one TOML
//! (`swap_backends`), the constrained Panda reach against CSQP (`constrained_reach`), the
//! comparison with Crocoddyl (`compare`), per-call MPC reports (`call_reports`) and the protocol
//! round trip (`protocol_round_trip`). The application they use is the `tompc-app` crate.

#![warn(missing_docs)]
