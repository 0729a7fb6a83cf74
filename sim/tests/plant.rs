//! The closed-loop plant (`tompc_sim`) on our Panda: energy conservation of the
//! integrators, gravity compensation, convergence, mass mismatch, friction, the compliant
//! surface, the seeded torque noise, the config file format and rejection of bad input.

use nalgebra::DMatrix;
use tompc_multibody::{crba, generalized_gravity, kinetic_energy, Model, ReferenceFrame};
use tompc_sim::{
    Plant, PlantConfig, PlantIntegrator, SimError, SurfaceConfig, COULOMB_VELOCITY_SCALE,
};

const Q0: [f64; 7] = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785];
const V0: [f64; 7] = [0.5, -0.4, 0.3, 0.6, -0.5, 0.7, -0.8];

fn panda() -> Model {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../problems/assets/panda.urdf");
    tompc_multibody::Model::from_urdf_file(path).expect("our Panda URDF loads")
}

fn zero_gravity(model: &Model) -> Model {
    let mut m = model.clone();
    m.set_gravity([0.0; 3]).expect("zero gravity is finite");
    m
}

fn config(integrator: PlantIntegrator) -> PlantConfig {
    PlantConfig {
        integrator,
        ..Default::default()
    }
}

fn gravity(model: &Model, q: &[f64]) -> Vec<f64> {
    let mut data = model.create_data();
    generalized_gravity(model, &mut data, q)
        .expect("valid q")
        .as_slice()
        .to_vec()
}

fn energy(model: &Model, q: &[f64], v: &[f64]) -> f64 {
    let mut data = model.create_data();
    kinetic_energy(model, &mut data, q, v).expect("valid state")
}

fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// Zero gravity, no torque, no friction: kinetic energy is a constant of the motion.
#[test]
fn integrators_conserve_kinetic_energy_without_forces() {
    let model = zero_gravity(&panda());
    let e0 = energy(&model, &Q0, &V0);
    for (integrator, tolerance) in [
        (PlantIntegrator::Rk4, 1e-6),
        (PlantIntegrator::SemiImplicitEuler, 1e-2),
    ] {
        let mut plant = Plant::new(&model, &config(integrator), &Q0, &V0).unwrap();
        let mut worst = 0.0f64;
        for _ in 0..1000 {
            plant.step(&[0.0; 7]).unwrap();
            let e = energy(plant.model(), plant.q(), plant.v());
            worst = worst.max((e - e0).abs() / e0);
        }
        assert!((plant.time() - 1.0).abs() < 1e-12);
        assert!(
            worst < tolerance,
            "{integrator:?}: relative energy error {worst:e} ≥ {tolerance:e}"
        );
        // the arm really moved (an integrator that froze would pass the energy check)
        assert!(max_abs_diff(plant.q(), &Q0) > 0.3);
    }
}

/// τ = g(q) at rest holds the arm still.
#[test]
fn gravity_compensation_holds_the_arm() {
    let model = panda();
    let g = gravity(&model, &Q0);
    let mut plant = Plant::new(&model, &config(PlantIntegrator::Rk4), &Q0, &[0.0; 7]).unwrap();
    for _ in 0..500 {
        plant.step(&g).unwrap();
    }
    let dq = max_abs_diff(plant.q(), &Q0);
    assert!(dq < 1e-9, "drift {dq:e}");
    // without compensation the arm falls
    plant.reset(&Q0, &[0.0; 7]).unwrap();
    for _ in 0..500 {
        plant.step(&[0.0; 7]).unwrap();
    }
    assert!(max_abs_diff(plant.q(), &Q0) > 1e-2);
}

/// RK4 free fall converges: dt = 1 ms agrees with dt = 0.1 ms.
#[test]
fn rk4_free_fall_converges() {
    let model = panda();
    let run = |dt: f64, steps: usize| {
        let cfg = PlantConfig {
            dt,
            integrator: PlantIntegrator::Rk4,
            ..Default::default()
        };
        let mut plant = Plant::new(&model, &cfg, &Q0, &[0.0; 7]).unwrap();
        for _ in 0..steps {
            plant.step(&[0.0; 7]).unwrap();
        }
        assert!((plant.time() - 0.3).abs() < 1e-12);
        plant.q().to_vec()
    };
    let coarse = run(1e-3, 300);
    let fine = run(1e-4, 3000);
    let err = max_abs_diff(&coarse, &fine);
    assert!(err < 1e-6, "dt=1e-3 vs 1e-4: {err:e}");
    assert!(
        max_abs_diff(&fine, &Q0) > 1e-2,
        "the arm should have fallen"
    );
}

/// mass_scale = 1.1 scales g(q) and M(q) of the plant model by 1.1; the nominal is untouched.
#[test]
fn mass_scaling_scales_gravity_and_mass_matrix() {
    let model = panda();
    let cfg = PlantConfig {
        mismatch: tompc_sim::Mismatch {
            mass_scale: vec![1.1],
            ..Default::default()
        },
        ..Default::default()
    };
    let plant = Plant::new(&model, &cfg, &Q0, &[0.0; 7]).unwrap();
    let (g_nom, g_plant) = (gravity(&model, &Q0), gravity(plant.model(), &Q0));
    for i in 0..7 {
        assert!(
            (g_plant[i] - 1.1 * g_nom[i]).abs() < 1e-12,
            "g[{i}]: {} vs 1.1 × {}",
            g_plant[i],
            g_nom[i]
        );
    }
    let mut data = model.create_data();
    let m_nom = crba(&model, &mut data, &Q0).unwrap().clone();
    let mut data = plant.model().create_data();
    let m_plant = crba(plant.model(), &mut data, &Q0).unwrap().clone();
    let diff = (&m_plant - &m_nom * 1.1).abs().max();
    assert!(diff < 1e-12, "M: {diff:e}");
    assert!((plant.model().total_mass() - 1.1 * model.total_mass()).abs() < 1e-12);

    // per-body scales: only the last body heavier changes only what it loads
    let mut scale = vec![1.0; 7];
    scale[6] = 2.0;
    let heavy = tompc_sim::perturbed_model(&model, &scale).unwrap();
    let g_heavy = gravity(&heavy, &Q0);
    assert!(
        (g_heavy[0] - g_nom[0]).abs() < 1e-12,
        "joint 1 axis is vertical"
    );
    assert!(max_abs_diff(&g_heavy, &g_nom) > 1e-3);
}

/// Viscous friction dissipates energy at every step.
#[test]
fn viscous_friction_dissipates_monotonically() {
    let model = zero_gravity(&panda());
    let mut cfg = config(PlantIntegrator::Rk4);
    cfg.mismatch.viscous_friction = vec![0.5];
    let mut plant = Plant::new(&model, &cfg, &Q0, &V0).unwrap();
    let e0 = energy(plant.model(), plant.q(), plant.v());
    let mut previous = e0;
    for k in 0..1000 {
        plant.step(&[0.0; 7]).unwrap();
        let e = energy(plant.model(), plant.q(), plant.v());
        assert!(e < previous, "energy rose at step {k}: {previous} → {e}");
        previous = e;
    }
    assert!(previous < 0.9 * e0, "{previous} vs {e0}");
}

/// The applied torque is τ_cmd − b v − c tanh(v / 0.01) at the step's initial velocity.
#[test]
fn friction_torque_matches_the_model() {
    let model = panda();
    let b = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7];
    let c = [1.0, 0.8, 0.6, 0.4, 0.3, 0.2, 0.1];
    let mut cfg = PlantConfig::default();
    cfg.mismatch.viscous_friction = b.to_vec();
    cfg.mismatch.coulomb_friction = c.to_vec();
    let mut plant = Plant::new(&model, &cfg, &Q0, &[0.0; 7]).unwrap();
    let v = [0.004, -0.004, 0.5, -1.2, 0.0, 0.02, -0.015];
    let tau_cmd = [1.0, -2.0, 3.0, -4.0, 5.0, -6.0, 7.0];
    plant.reset(&Q0, &v).unwrap();
    plant.step(&tau_cmd).unwrap();
    let mut friction = [0.0; 7];
    plant.friction_torque(&v, &mut friction).unwrap();
    for i in 0..7 {
        let expected = -b[i] * v[i] - c[i] * (v[i] / 0.01).tanh();
        assert!((friction[i] - expected).abs() < 1e-14, "joint {i}");
        let applied = plant.tau_applied()[i];
        assert!(
            (applied - (tau_cmd[i] + expected)).abs() < 1e-14,
            "joint {i}: applied {applied}, expected {}",
            tau_cmd[i] + expected
        );
    }
    assert_eq!(plant.tau_commanded(), &tau_cmd);
    assert_eq!(COULOMB_VELOCITY_SCALE, 0.01);
    // smooth: at v = 0.004 rad/s the Coulomb term is tanh(0.4) ≈ 0.38 of its full level
    assert!(friction[0].abs() < 0.9 * c[0] && friction[0].abs() > 0.3 * c[0]);
}

/// Pushing down on a horizontal surface with 10 N settles at a 10 N normal force and a
/// 10/k penetration; above the surface there is no contact.
#[test]
fn contact_with_a_surface_settles_at_the_pushed_force() {
    let model = panda();
    let tcp = model.frame_id("panda_tcp").expect("panda_tcp exists");
    let mut probe = Plant::new(&model, &PlantConfig::default(), &Q0, &[0.0; 7]).unwrap();
    let p0 = probe.frame_pose(tcp).unwrap().t;
    probe.step(&gravity(&model, &Q0)).unwrap();
    assert!(probe.contact_force().is_none(), "no surface, no contact");

    let stiffness = 5000.0;
    let surface = SurfaceConfig {
        point: [p0.x, p0.y, p0.z - 0.01],
        normal: [0.0, 0.0, 1.0],
        stiffness,
        ..Default::default()
    };
    for integrator in [PlantIntegrator::SemiImplicitEuler, PlantIntegrator::Rk4] {
        let cfg = PlantConfig {
            integrator,
            surface: Some(surface.clone()),
            mismatch: tompc_sim::Mismatch {
                viscous_friction: vec![1.0],
                ..Default::default()
            },
            ..Default::default()
        };
        let mut plant = Plant::new(&model, &cfg, &Q0, &[0.0; 7]).unwrap();
        assert!(plant.contact_force().is_none(), "1 cm above the surface");
        // holding still above the surface: still no contact
        let g0 = gravity(&model, &Q0);
        for _ in 0..50 {
            plant.step(&g0).unwrap();
        }
        assert!(plant.contact_force().is_none());

        let mut data = model.create_data();
        let mut jac = DMatrix::zeros(6, 7);
        let mut tau = [0.0; 7];
        let mut touched = false;
        for _ in 0..3000 {
            tompc_multibody::compute_frame_jacobian(
                &model,
                &mut data,
                plant.q(),
                tcp,
                ReferenceFrame::LocalWorldAligned,
                &mut jac,
            )
            .unwrap();
            let g = gravity(&model, plant.q());
            for i in 0..7 {
                tau[i] = g[i] - 10.0 * jac[(2, i)];
            }
            plant.step(&tau).unwrap();
            if let Some(c) = plant.contact_force() {
                touched = true;
                let f = c.force_world;
                assert!(c.normal_force >= 0.0 && c.penetration > 0.0);
                assert!((f[2] - c.normal_force).abs() < 1e-12, "F·n = f_n");
                let ft = f[0].hypot(f[1]);
                assert!(ft <= 0.3 * c.normal_force + 1e-12, "|f_t| ≤ μ f_n");
            }
        }
        assert!(touched);
        let c = plant
            .contact_force()
            .expect("in contact after 3 s of pushing");
        assert!(
            (c.normal_force - 10.0).abs() < 0.5,
            "{integrator:?}: normal force {}",
            c.normal_force
        );
        assert!(
            (c.penetration - 10.0 / stiffness).abs() < 0.1 * 10.0 / stiffness,
            "{integrator:?}: penetration {}",
            c.penetration
        );
        // at rest no tangential load remains (an unstable friction regularisation chatters and
        // leaves newtons here)
        let tangential = c.force_world[0].hypot(c.force_world[1]);
        assert!(
            tangential < 0.05,
            "{integrator:?}: tangential force {tangential}"
        );
        assert!(c.friction_velocity_scale >= 1e-3);
        assert!(max_abs_diff(plant.v(), &[0.0; 7]) < 1e-3, "settled");
        let p = plant.frame_pose(tcp).unwrap().t;
        assert!((p.z - (p0.z - 0.01 - c.penetration)).abs() < 1e-12);
        assert!((c.point[2] - p.z).abs() < 1e-15);
    }
}

/// A tilted, unnormalised normal is normalised: the contact is the same as with a unit one.
#[test]
fn surface_normal_is_normalised() {
    let model = panda();
    let tcp = model.frame_id("panda_tcp").unwrap();
    let probe = Plant::new(&model, &PlantConfig::default(), &Q0, &[0.0; 7]).unwrap();
    let p = probe.frame_pose(tcp).unwrap().t;
    let n = nalgebra::Vector3::new(0.3, -0.2, 1.0).normalize();
    // plane 3 mm "above" the tcp along n: the tcp penetrates by 3 mm
    let point = p + n * 0.003;
    let contact = |scale: f64| {
        let cfg = PlantConfig {
            surface: Some(SurfaceConfig {
                point: [point.x, point.y, point.z],
                normal: [n.x * scale, n.y * scale, n.z * scale],
                ..Default::default()
            }),
            ..Default::default()
        };
        Plant::new(&model, &cfg, &Q0, &[0.0; 7])
            .unwrap()
            .contact_force()
            .expect("penetrating")
    };
    let (unit, long) = (contact(1.0), contact(7.0));
    assert!((unit.penetration - 0.003).abs() < 1e-12);
    assert!(
        (unit.normal_force - 5000.0 * 0.003).abs() < 1e-9,
        "at rest: k δ"
    );
    assert!((unit.penetration - long.penetration).abs() < 1e-15);
    assert!((unit.normal_force - long.normal_force).abs() < 1e-10);
    assert!(max_abs_diff(&unit.force_world, &long.force_world) < 1e-10);
    for k in 0..3 {
        assert!((unit.force_world[k] - unit.normal_force * n[k]).abs() < 1e-12);
    }
}

/// The noise is reproducible per seed, differs between seeds, and has the configured spread.
#[test]
fn torque_noise_is_seeded_and_has_the_configured_std() {
    let model = zero_gravity(&panda());
    let std = 0.3;
    let make = |seed: u64| {
        let mut cfg = PlantConfig::default();
        cfg.mismatch.torque_noise_std = std;
        cfg.mismatch.seed = seed;
        Plant::new(&model, &cfg, &Q0, &[0.0; 7]).unwrap()
    };
    let run = |plant: &mut Plant, steps: usize| {
        for _ in 0..steps {
            plant.step(&[0.0; 7]).unwrap();
            // no friction: the applied torque is the commanded one plus the noise
            assert_eq!(plant.tau_applied(), plant.torque_noise());
        }
        plant.state()
    };
    let (mut a, mut b, mut c) = (make(42), make(42), make(43));
    let (xa, xb, xc) = (run(&mut a, 300), run(&mut b, 300), run(&mut c, 300));
    assert_eq!(xa, xb, "same seed, bit-identical trajectory");
    assert!(max_abs_diff(&xa, &xc) > 1e-6, "different seeds must differ");
    assert!(max_abs_diff(&xa, &Q0) > 1e-6, "the noise moves the arm");
    // reset restarts the noise stream
    a.reset(&Q0, &[0.0; 7]).unwrap();
    assert_eq!(run(&mut a, 300), xb);

    let mut plant = make(7);
    let n = 10_000;
    let (mut s1, mut s2) = ([0.0; 7], [0.0; 7]);
    for _ in 0..n {
        plant.step(&[0.0; 7]).unwrap();
        for (i, &e) in plant.torque_noise().iter().enumerate() {
            s1[i] += e;
            s2[i] += e * e;
        }
    }
    for i in 0..7 {
        let mean = s1[i] / n as f64;
        let sample_std = ((s2[i] - n as f64 * mean * mean) / (n - 1) as f64).sqrt();
        assert!(
            (sample_std - std).abs() < 0.05 * std,
            "joint {i}: std {sample_std}"
        );
        assert!(mean.abs() < 0.05 * std, "joint {i}: mean {mean}");
    }
    // noise off: exactly zero
    let mut quiet = Plant::new(&model, &PlantConfig::default(), &Q0, &V0).unwrap();
    quiet.step(&[0.0; 7]).unwrap();
    assert!(quiet.torque_noise().iter().all(|&e| e == 0.0));
}

/// Sensor noise: the measured state is the truth without noise, and with noise it scatters
/// around the truth with the configured spreads, reproducibly, while the true trajectory stays
/// exactly what it is without sensor noise.
#[test]
fn measurement_noise_leaves_the_truth_alone() {
    let model = zero_gravity(&panda());
    let make = |sq: f64, sv: f64| {
        let mut cfg = PlantConfig::default();
        cfg.mismatch.torque_noise_std = 0.1;
        cfg.mismatch.position_noise_std = sq;
        cfg.mismatch.velocity_noise_std = sv;
        cfg.mismatch.seed = 3;
        Plant::new(&model, &cfg, &Q0, &V0).unwrap()
    };
    let mut clean = make(0.0, 0.0);
    assert_eq!(clean.measured_state(), clean.state().as_slice());
    let (sq, sv) = (1e-4, 5e-3);
    let (mut noisy, mut again) = (make(sq, sv), make(sq, sv));
    let n = 5000;
    let (mut s2q, mut s2v) = (0.0, 0.0);
    for _ in 0..n {
        for p in [&mut clean, &mut noisy, &mut again] {
            p.step(&[0.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]).unwrap();
        }
        assert_eq!(
            noisy.state(),
            clean.state(),
            "sensor noise never reaches the plant"
        );
        assert_eq!(noisy.measured_state(), again.measured_state(), "seeded");
        assert_eq!(clean.measured_state(), clean.state().as_slice());
        let (m, x) = (noisy.measured_state(), noisy.state());
        s2q += (0..7).map(|i| (m[i] - x[i]).powi(2)).sum::<f64>();
        s2v += (7..14).map(|i| (m[i] - x[i]).powi(2)).sum::<f64>();
    }
    let (std_q, std_v) = ((s2q / (7 * n) as f64).sqrt(), (s2v / (7 * n) as f64).sqrt());
    assert!((std_q - sq).abs() < 0.05 * sq, "position noise std {std_q}");
    assert!((std_v - sv).abs() < 0.05 * sv, "velocity noise std {std_v}");
    let mut cfg = PlantConfig::default();
    cfg.mismatch.velocity_noise_std = -1.0;
    assert!(Plant::new(&model, &cfg, &Q0, &V0).is_err());
}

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
        SimError::InvalidConfig { name, .. } => name,
        other => panic!("expected InvalidConfig, got {other:?}"),
    }
}

/// Bad input is a typed error, never a panic, and leaves the plant unchanged.
#[test]
fn bad_input_is_rejected() {
    let model = panda();
    let base = PlantConfig::default();
    let mut plant = Plant::new(&model, &base, &Q0, &V0).unwrap();
    plant.step(&[0.0; 7]).unwrap();
    let (q, v, t) = (plant.q().to_vec(), plant.v().to_vec(), plant.time());

    let mut tau = [0.0; 7];
    tau[3] = f64::NAN;
    assert!(matches!(
        plant.step(&tau),
        Err(SimError::NonFinite { index: 3, .. })
    ));
    tau[3] = f64::INFINITY;
    assert!(plant.step(&tau).is_err());
    assert!(matches!(
        plant.step(&[0.0; 6]),
        Err(SimError::Dimension {
            expected: 7,
            got: 6,
            ..
        })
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

    assert!(matches!(
        Plant::new(&model, &base, &Q0[..6], &V0),
        Err(SimError::Dimension { .. })
    ));
    assert!(Plant::new(&model, &base, &Q0, &V0[..5]).is_err());
    assert!(Plant::new(&model, &base, &nan_q, &V0).is_err());

    let with = |f: &dyn Fn(&mut PlantConfig)| {
        let mut cfg = base.clone();
        f(&mut cfg);
        cfg
    };
    let zero_normal = with(&|c| {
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
    let negative_dt = with(&|c| c.dt = -1e-3);
    assert_eq!(invalid_name(negative_dt.validate().unwrap_err()), "dt");
    assert!(Plant::new(&model, &negative_dt, &Q0, &V0).is_err());
    assert!(with(&|c| c.dt = f64::NAN).validate().is_err());
    let unknown_frame = with(&|c| {
        c.surface = Some(SurfaceConfig {
            frame: "panda_nose".into(),
            ..Default::default()
        })
    });
    assert!(matches!(
        Plant::new(&model, &unknown_frame, &Q0, &V0),
        Err(SimError::UnknownFrame { name }) if name == "panda_nose"
    ));
    for bad in [0.0, -1.0, f64::NAN] {
        let cfg = with(&|c| c.mismatch.mass_scale = vec![1.0, 1.0, bad, 1.0, 1.0, 1.0, 1.0]);
        assert_eq!(
            invalid_name(Plant::new(&model, &cfg, &Q0, &V0).unwrap_err()),
            "mismatch.mass_scale[2]"
        );
    }
    assert!(tompc_sim::perturbed_model(&model, &[0.0]).is_err());
    assert!(matches!(
        Plant::new(
            &model,
            &with(&|c| c.mismatch.mass_scale = vec![1.0; 3]),
            &Q0,
            &V0
        ),
        Err(SimError::Dimension { .. })
    ));
    assert!(Plant::new(
        &model,
        &with(&|c| c.mismatch.viscous_friction = vec![-0.1]),
        &Q0,
        &V0
    )
    .is_err());
    assert!(Plant::new(
        &model,
        &with(&|c| c.mismatch.coulomb_friction = vec![0.1; 8]),
        &Q0,
        &V0
    )
    .is_err());
    assert!(with(&|c| c.mismatch.torque_noise_std = -0.1)
        .validate()
        .is_err());
    let soft = with(&|c| {
        c.surface = Some(SurfaceConfig {
            stiffness: 0.0,
            ..Default::default()
        })
    });
    assert!(soft.validate().is_err());
}

/// Counts the heap allocations of the current thread (tests run on parallel threads).
struct CountingAllocator;

thread_local! {
    static ALLOCATIONS: std::cell::Cell<usize> = const { std::cell::Cell::new(0) };
}

unsafe impl std::alloc::GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: std::alloc::Layout) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
        unsafe { std::alloc::System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: std::alloc::Layout) {
        unsafe { std::alloc::System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

fn allocations() -> usize {
    ALLOCATIONS.with(|c| c.get())
}

/// `step` allocates nothing, with every force active (friction, noise, surface contact).
#[test]
fn step_does_not_allocate() {
    // the counter sees allocations of this thread
    let start = allocations();
    let probe_vec = std::hint::black_box(vec![1u8; 16]);
    assert!(allocations() > start);
    drop(probe_vec);
    let model = panda();
    let tcp = model.frame_id("panda_tcp").unwrap();
    let probe = Plant::new(&model, &PlantConfig::default(), &Q0, &[0.0; 7]).unwrap();
    let p = probe.frame_pose(tcp).unwrap().t;
    for integrator in [PlantIntegrator::SemiImplicitEuler, PlantIntegrator::Rk4] {
        let mut cfg = config(integrator);
        cfg.mismatch.viscous_friction = vec![0.5];
        cfg.mismatch.coulomb_friction = vec![0.2];
        cfg.mismatch.torque_noise_std = 0.1;
        cfg.mismatch.mass_scale = vec![1.05];
        cfg.surface = Some(SurfaceConfig {
            point: [p.x, p.y, p.z + 0.002],
            ..Default::default()
        });
        let mut plant = Plant::new(&model, &cfg, &Q0, &[0.0; 7]).unwrap();
        assert!(plant.contact_force().is_some(), "starts penetrating");
        let tau = gravity(&model, &Q0);
        let mut in_contact = 0;
        let before = allocations();
        for _ in 0..100 {
            plant.step(&tau).unwrap();
            in_contact += usize::from(plant.contact_force().is_some());
        }
        let during = allocations() - before;
        assert!(
            in_contact > 5,
            "{integrator:?}: {in_contact} steps in contact"
        );
        assert_eq!(
            during, 0,
            "{integrator:?}: {during} allocations in 100 steps"
        );
    }
}

/// At a state sliding along the surface and moving into it, the contact force is the
/// spring–damper normal force plus friction opposing the slip at (nearly) μ f_n.
#[test]
fn contact_force_follows_the_spring_damper_and_friction_law() {
    let model = panda();
    let tcp = model.frame_id("panda_tcp").unwrap();
    let mut data = model.create_data();
    let mut jac = DMatrix::zeros(6, 7);
    let p = tompc_multibody::compute_frame_jacobian(
        &model,
        &mut data,
        &Q0,
        tcp,
        ReferenceFrame::LocalWorldAligned,
        &mut jac,
    )
    .unwrap()
    .t;
    // joint velocity giving the tcp a linear velocity (0.05, 0, −0.01) m/s
    let j_lin = jac.rows(0, 3).into_owned();
    let wanted = nalgebra::DVector::from_vec(vec![0.05, 0.0, -0.01]);
    let pinv = j_lin.clone().pseudo_inverse(1e-12).unwrap();
    let v0 = &pinv * &wanted;
    assert!((&j_lin * &v0 - &wanted).norm() < 1e-12);
    let (k, d, mu, depth) = (4000.0, 30.0, 0.4, 0.003);
    let cfg = PlantConfig {
        surface: Some(SurfaceConfig {
            point: [p.x, p.y, p.z + depth],
            stiffness: k,
            damping: d,
            friction: mu,
            ..Default::default()
        }),
        ..Default::default()
    };
    let plant = Plant::new(&model, &cfg, &Q0, v0.as_slice()).unwrap();
    let c = plant.contact_force().expect("penetrating by 3 mm");
    assert!((c.penetration - depth).abs() < 1e-12);
    let f_n = k * depth + d * 0.01;
    assert!(
        (c.normal_force - f_n).abs() < 1e-9,
        "{} vs {f_n}",
        c.normal_force
    );
    let eps = c.friction_velocity_scale;
    assert!((1e-3..0.05).contains(&eps), "ε = {eps}");
    let f_t = -mu * f_n * 0.05 / (0.05f64.powi(2) + eps * eps).sqrt();
    assert!((c.force_world[0] - f_t).abs() < 1e-9, "{:?}", c.force_world);
    assert!(c.force_world[1].abs() < 1e-9);
    assert!((c.force_world[2] - f_n).abs() < 1e-9);
    assert!(
        c.force_world[0] < -0.8 * mu * f_n,
        "sliding: close to μ f_n"
    );
    // leaving the surface fast: the damper would pull, the force is clamped at zero
    let v_out = &pinv * nalgebra::DVector::from_vec(vec![0.0, 0.0, 1.0]);
    let leaving = Plant::new(&model, &cfg, &Q0, v_out.as_slice()).unwrap();
    let c = leaving.contact_force().expect("still penetrating");
    assert_eq!(c.normal_force, 0.0);
    assert!(c.force_world.iter().all(|f| f.abs() < 1e-12));
}

/// `mismatch.armature` gives the plant the rotor inertia of a model that has it: the same
/// trajectory as a plant built on such a model, and a slower one than without (same torque).
#[test]
fn plant_armature_is_the_models_armature() {
    let model = panda();
    let mut cfg = config(PlantIntegrator::SemiImplicitEuler);
    cfg.mismatch.armature = vec![0.1];
    let mut with = Plant::new(&model, &cfg, &Q0, &V0).unwrap();
    let mut geared = model.clone();
    geared.set_armature(&[0.1; 7]).unwrap();
    let plain_cfg = config(PlantIntegrator::SemiImplicitEuler);
    let mut reference = Plant::new(&geared, &plain_cfg, &Q0, &V0).unwrap();
    let mut without = Plant::new(&model, &plain_cfg, &Q0, &V0).unwrap();
    let tau = [5.0, -3.0, 2.0, 4.0, 1.0, -1.0, 0.5];
    for _ in 0..200 {
        for p in [&mut with, &mut reference, &mut without] {
            let g = gravity(&model, p.q());
            let cmd: Vec<f64> = g.iter().zip(&tau).map(|(g, t)| g + t).collect();
            p.step(&cmd).unwrap();
        }
    }
    assert!(max_abs_diff(with.q(), reference.q()) < 1e-9);
    assert!(
        max_abs_diff(with.q(), without.q()) > 1e-3,
        "armature changes the motion"
    );
    cfg.mismatch.armature = vec![-0.1];
    assert!(Plant::new(&model, &cfg, &Q0, &V0).is_err());
    cfg.mismatch.armature = vec![0.1; 3];
    assert!(Plant::new(&model, &cfg, &Q0, &V0).is_err());
}
