//! The plant's config file format and its rejection of bad input (typed errors, never a
//! panic).

mod common;

use common::*;
use tompc_multibody::{DimensionError, NonFiniteError};
use tompc_sim::{Plant, PlantConfig, PlantIntegrator, SimError, SurfaceConfig};

/// The config reads from TOML with defaults filled in, rejects unknown keys, round-trips.
#[test]
fn config_reads_from_toml() {
    let text = r#"
        dt = 0.002
        integrator = "rk4"
        [mismatch]
        mass_scale = [1.1]
        viscous_friction = [0.5]
        torque_noise_std = 0.1
        seed = 3
        [surface]
        point = [0.4, 0.0, 0.1]
        normal = [0.0, 0.0, 2.0]
    "#;
    let cfg: PlantConfig = toml::from_str(text).unwrap();
    cfg.validate().unwrap();
    assert_eq!(cfg.dt, 0.002);
    assert_eq!(cfg.integrator, PlantIntegrator::Rk4);
    assert_eq!(cfg.mismatch.seed, 3);
    assert!(cfg.mismatch.coulomb_friction.is_empty());
    let s = cfg.surface.clone().unwrap();
    assert_eq!((s.stiffness, s.damping, s.friction), (5000.0, 50.0, 0.3));
    assert_eq!(s.frame, "panda_tcp");
    let default: PlantConfig = toml::from_str("").unwrap();
    assert_eq!(default, PlantConfig::default());
    assert_eq!(default.dt, 1e-3);
    assert_eq!(default.integrator, PlantIntegrator::SemiImplicitEuler);
    assert!(toml::from_str::<PlantConfig>("dtt = 0.1").is_err());
    assert!(toml::from_str::<PlantConfig>("[surface]\nstifness = 1.0").is_err());
    assert!(toml::from_str::<PlantConfig>("integrator = \"euler\"").is_err());
    let json = serde_json::to_string(&cfg).unwrap();
    assert!(json.contains("\"rk4\""));
    assert_eq!(serde_json::from_str::<PlantConfig>(&json).unwrap(), cfg);
    Plant::new(&panda(), &cfg, &Q0, &[0.0; 7]).unwrap();
}

fn invalid_name(e: SimError) -> String {
    match e {
        SimError::InvalidConfig { name, .. } | SimError::Model { name, .. } => name,
        other => panic!("expected InvalidConfig, got {other:?}"),
    }
}

/// Bad commands are typed errors, never a panic, and leave the plant unchanged.
#[test]
fn bad_input_is_rejected() {
    let model = panda();
    let mut plant = Plant::new(&model, &PlantConfig::default(), &Q0, &V0).unwrap();
    plant.step(&[0.0; 7]).unwrap();
    let (q, v, t) = (plant.q().to_vec(), plant.v().to_vec(), plant.time());

    let mut tau = [0.0; 7];
    tau[3] = f64::NAN;
    assert!(matches!(
        plant.step(&tau),
        Err(SimError::NonFinite(NonFiniteError { index: 3, .. }))
    ));
    tau[3] = f64::INFINITY;
    assert!(plant.step(&tau).is_err());
    assert!(matches!(
        plant.step(&[0.0; 6]),
        Err(SimError::Dimension(DimensionError {
            expected: 7,
            got: 6,
            ..
        }))
    ));
    assert_eq!((plant.q(), plant.v(), plant.time()), (&q[..], &v[..], t));
    let mut nan_q = Q0;
    nan_q[0] = f64::NAN;
    assert!(plant.reset(&nan_q, &V0).is_err());
    assert!(plant.frame_pose(10_000).is_err());
    assert!(matches!(
        plant.frame_id("no_such_frame"),
        Err(SimError::UnknownFrame { .. })
    ));
}

/// A start state of the wrong length or with a NaN builds no plant.
#[test]
fn bad_start_states_are_rejected() {
    let model = panda();
    let base = PlantConfig::default();
    let mut nan_q = Q0;
    nan_q[0] = f64::NAN;
    assert!(matches!(
        Plant::new(&model, &base, &Q0[..6], &V0),
        Err(SimError::Dimension(_))
    ));
    assert!(Plant::new(&model, &base, &Q0, &V0[..5]).is_err());
    assert!(Plant::new(&model, &base, &nan_q, &V0).is_err());
}

/// The default config changed by `f`.
fn with(f: impl Fn(&mut PlantConfig)) -> PlantConfig {
    let mut cfg = PlantConfig::default();
    f(&mut cfg);
    cfg
}

/// A bad time step or surface is refused by `validate` and by `Plant::new`, naming the key.
#[test]
fn bad_step_and_surface_configs_are_rejected() {
    let model = panda();
    let zero_normal = with(|c| {
        c.surface = Some(SurfaceConfig {
            normal: [0.0; 3],
            ..Default::default()
        })
    });
    assert_eq!(
        invalid_name(zero_normal.validate().unwrap_err()),
        "surface.normal"
    );
    assert!(Plant::new(&model, &zero_normal, &Q0, &V0).is_err());
    let negative_dt = with(|c| c.dt = -1e-3);
    assert_eq!(invalid_name(negative_dt.validate().unwrap_err()), "dt");
    assert!(Plant::new(&model, &negative_dt, &Q0, &V0).is_err());
    assert!(with(|c| c.dt = f64::NAN).validate().is_err());
    let unknown_frame = with(|c| {
        c.surface = Some(SurfaceConfig {
            frame: "panda_nose".into(),
            ..Default::default()
        })
    });
    assert!(matches!(
        Plant::new(&model, &unknown_frame, &Q0, &V0),
        Err(SimError::UnknownFrame { name }) if name == "panda_nose"
    ));
    let soft = with(|c| {
        c.surface = Some(SurfaceConfig {
            stiffness: 0.0,
            ..Default::default()
        })
    });
    assert!(soft.validate().is_err());
}

/// Mismatch lists of the wrong length or with bad values are refused.
#[test]
fn bad_mismatch_configs_are_rejected() {
    let model = panda();
    for bad in [0.0, -1.0, f64::NAN] {
        let cfg = with(|c| c.mismatch.mass_scale = vec![1.0, 1.0, bad, 1.0, 1.0, 1.0, 1.0]);
        assert_eq!(
            invalid_name(Plant::new(&model, &cfg, &Q0, &V0).unwrap_err()),
            "mismatch.mass_scale[2]"
        );
    }
    assert!(tompc_sim::perturbed_model(&model, &[0.0]).is_err());
    assert!(matches!(
        Plant::new(
            &model,
            &with(|c| c.mismatch.mass_scale = vec![1.0; 3]),
            &Q0,
            &V0
        ),
        Err(SimError::Dimension(_))
    ));
    assert!(Plant::new(
        &model,
        &with(|c| c.mismatch.viscous_friction = vec![-0.1]),
        &Q0,
        &V0
    )
    .is_err());
    assert!(Plant::new(
        &model,
        &with(|c| c.mismatch.coulomb_friction = vec![0.1; 8]),
        &Q0,
        &V0
    )
    .is_err());
    assert!(with(|c| c.mismatch.torque_noise_std = -0.1)
        .validate()
        .is_err());
}
