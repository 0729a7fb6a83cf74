//! The Panda scene of the MPC tests: our URDF, the start state (PANDA_Q0 at rest) and the tool's
//! start pose. Each test binary uses part of it.
#![allow(dead_code)]

use std::sync::Arc;
use tompc_multibody::{forward_kinematics, frame_placement, Model, Se3};
use tompc_problems::panda::{load_panda_model, PANDA_Q0};

/// Our Panda.
pub fn panda() -> Arc<Model> {
    Arc::new(
        load_panda_model(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../problems/assets/panda.urdf"
        ))
        .unwrap(),
    )
}

/// The start state (PANDA_Q0, 0).
pub fn x0() -> Vec<f64> {
    PANDA_Q0.iter().copied().chain([0.0; 7]).collect()
}

/// The tool frame's (`panda_tcp`) pose at PANDA_Q0.
pub fn tool_start(model: &Model) -> Se3 {
    let mut data = model.create_data();
    forward_kinematics(model, &mut data, &PANDA_Q0).unwrap();
    frame_placement(model, &data, model.require_frame("panda_tcp").unwrap()).unwrap()
}
