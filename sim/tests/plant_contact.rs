//! The compliant surface: settling under a push, the normal's normalisation, and the
//! spring–damper and friction law of the contact force.

mod common;

use common::*;
use nalgebra::{DMatrix, Vector3};
use tompc_multibody::{Model, ReferenceFrame};
use tompc_sim::{Plant, PlantConfig, PlantIntegrator, SurfaceConfig};

/// The tcp frame and its position at `Q0`, checking on the way that a plant without a
/// surface reports no contact.
fn tcp_without_a_surface(model: &Model) -> (usize, Vector3<f64>) {
    let tcp = model.frame_id("panda_tcp").expect("panda_tcp exists");
    let mut probe = Plant::new(model, &PlantConfig::default(), &Q0, &[0.0; 7]).unwrap();
    let p0 = probe.frame_pose(tcp).unwrap().t;
    probe.step(&gravity(model, &Q0)).unwrap();
    assert!(probe.contact_force().is_none(), "no surface, no contact");
    (tcp, p0)
}

/// A plant at `Q0` with `surface` below its tcp and some viscous friction, checked free of
/// contact at the start and after holding still for 50 steps.
fn plant_above(model: &Model, integrator: PlantIntegrator, surface: &SurfaceConfig) -> Plant {
    let cfg = PlantConfig {
        integrator,
        surface: Some(surface.clone()),
        mismatch: tompc_sim::Mismatch {
            viscous_friction: vec![1.0],
            ..Default::default()
        },
        ..Default::default()
    };
    let mut plant = Plant::new(model, &cfg, &Q0, &[0.0; 7]).unwrap();
    assert!(plant.contact_force().is_none(), "1 cm above the surface");
    // holding still above the surface: still no contact
    let g0 = gravity(model, &Q0);
    for _ in 0..50 {
        plant.step(&g0).unwrap();
    }
    assert!(plant.contact_force().is_none());
    plant
}

/// Pushes the tcp down with 10 N (on top of gravity compensation) for `steps` steps, checking
/// the contact's sign and friction cone at each; returns whether it touched.
fn push_down(model: &Model, tcp: usize, plant: &mut Plant, steps: usize) -> bool {
    let mut data = model.create_data();
    let mut jac = DMatrix::zeros(6, 7);
    let mut tau = [0.0; 7];
    let mut touched = false;
    for _ in 0..steps {
        tompc_multibody::compute_frame_jacobian(
            model,
            &mut data,
            plant.q(),
            tcp,
            ReferenceFrame::LocalWorldAligned,
            &mut jac,
        )
        .unwrap();
        let g = gravity(model, plant.q());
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
    touched
}

/// Pushing down on a horizontal surface with 10 N settles at a 10 N normal force and a
/// 10/k penetration; above the surface there is no contact.
#[test]
fn contact_with_a_surface_settles_at_the_pushed_force() {
    let model = panda();
    let (tcp, p0) = tcp_without_a_surface(&model);
    let stiffness = 5000.0;
    let surface = SurfaceConfig {
        point: [p0.x, p0.y, p0.z - 0.01],
        normal: [0.0, 0.0, 1.0],
        stiffness,
        ..Default::default()
    };
    for integrator in [PlantIntegrator::SemiImplicitEuler, PlantIntegrator::Rk4] {
        let mut plant = plant_above(&model, integrator, &surface);
        assert!(push_down(&model, tcp, &mut plant, 3000));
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
    let p = tcp_at_q0(&model);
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
