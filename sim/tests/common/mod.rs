//! What the plant test files share: our Panda, its start state and small helpers.
#![allow(dead_code)] // each test file uses only some of the helpers

use tompc_multibody::{generalized_gravity, kinetic_energy, Model};
use tompc_sim::{Plant, PlantConfig, PlantIntegrator};

pub const Q0: [f64; 7] = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785];

pub const V0: [f64; 7] = [0.5, -0.4, 0.3, 0.6, -0.5, 0.7, -0.8];

pub fn panda() -> Model {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../problems/assets/panda.urdf");
    tompc_multibody::Model::from_urdf_file(path).expect("our Panda URDF loads")
}

pub fn zero_gravity(model: &Model) -> Model {
    let mut m = model.clone();
    m.set_gravity([0.0; 3]).expect("zero gravity is finite");
    m
}

pub fn config(integrator: PlantIntegrator) -> PlantConfig {
    PlantConfig {
        integrator,
        ..Default::default()
    }
}

pub fn gravity(model: &Model, q: &[f64]) -> Vec<f64> {
    let mut data = model.create_data();
    generalized_gravity(model, &mut data, q)
        .expect("valid q")
        .as_slice()
        .to_vec()
}

pub fn energy(model: &Model, q: &[f64], v: &[f64]) -> f64 {
    let mut data = model.create_data();
    kinetic_energy(model, &mut data, q, v).expect("valid state")
}

pub fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// Where the tool centre point `panda_tcp` is at `Q0` (the frame pose of a default plant).
pub fn tcp_at_q0(model: &Model) -> nalgebra::Vector3<f64> {
    let tcp = model.frame_id("panda_tcp").unwrap();
    let probe = Plant::new(model, &PlantConfig::default(), &Q0, &[0.0; 7]).unwrap();
    probe.frame_pose(tcp).unwrap().t
}
