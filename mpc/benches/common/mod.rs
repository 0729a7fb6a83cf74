//! Scenario 1's scene for the MPC benches: our Panda, a goal 0.3 m along y and 0.1 m down
//! from the tool's start, a 5 cm ball beside the path, the robot at rest in `PANDA_Q0`.

use nalgebra::{Matrix3, Vector3};
use std::sync::Arc;
use tompc_multibody::{forward_kinematics, frame_placement, Model, Obstacle, Se3, Shape};
use tompc_problems::panda::{load_panda_model, PANDA_Q0};

/// The model, the goal, the ball and the start state x₀ = (PANDA_Q0, 0).
pub struct Scene {
    pub model: Arc<Model>,
    pub goal: Se3,
    pub ball: Obstacle,
    pub x0: Vec<f64>,
}

pub fn scenario_one() -> Scene {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../problems/assets/panda.urdf");
    let model = Arc::new(load_panda_model(path).expect("our Panda URDF"));
    let mut data = model.create_data();
    forward_kinematics(&model, &mut data, &PANDA_Q0).expect("fk");
    let tcp = model.require_frame("panda_tcp").expect("tcp frame");
    let start = frame_placement(&model, &data, tcp).expect("placement");
    let mut goal = start;
    goal.t += Vector3::new(0.0, 0.3, -0.1);
    let ball = Obstacle {
        name: "ball".into(),
        shape: Shape::Sphere { radius: 0.05 },
        pose: Se3::new(Matrix3::identity(), start.t + Vector3::new(0.1, 0.25, 0.1)),
    };
    let x0 = PANDA_Q0.iter().copied().chain([0.0; 7]).collect();
    Scene {
        model,
        goal,
        ball,
        x0,
    }
}
