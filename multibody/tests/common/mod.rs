//! Shared helpers of the integration tests: the Panda, random trees, a tiny RNG, finite differences.
#![allow(dead_code)]

use nalgebra::{DMatrix, Matrix3, Vector3};
use tompc_multibody::*;

/// Path of our Panda URDF.
pub fn panda_path() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../problems/assets/panda.urdf")
}

/// Our Panda model.
pub fn panda() -> Model {
    Model::from_urdf_file(panda_path()).expect("panda urdf")
}

/// The seeded generator of the tests (xorshift64*, started at the seed: [`Rng::from_state`]).
pub use tompc_test_kit::Rng;

/// A random unit vector: a draw in the cube [−1, 1)³ kept if its norm is in (0.2, 1], scaled.
pub fn unit3(rng: &mut Rng) -> Vector3<f64> {
    loop {
        let v = Vector3::new(
            rng.uniform(-1.0, 1.0),
            rng.uniform(-1.0, 1.0),
            rng.uniform(-1.0, 1.0),
        );
        let n = v.norm();
        if n > 0.2 && n <= 1.0 {
            return v / n;
        }
    }
}

/// A random physical inertia (PD, triangle inequality holds by construction).
pub fn random_inertia(rng: &mut Rng) -> Inertia {
    let m = rng.uniform(0.2, 3.0);
    let c = Vector3::new(
        rng.uniform(-0.2, 0.2),
        rng.uniform(-0.2, 0.2),
        rng.uniform(-0.2, 0.2),
    );
    // principal moments from a random solid box
    let (a, b, cc) = (
        rng.uniform(0.05, 0.4),
        rng.uniform(0.05, 0.4),
        rng.uniform(0.05, 0.4),
    );
    let d = Matrix3::from_diagonal(&Vector3::new(
        b * b + cc * cc,
        a * a + cc * cc,
        a * a + b * b,
    )) * (m / 12.0);
    let r = Se3::exp6(&Vec6::new(
        0.0,
        0.0,
        0.0,
        rng.uniform(-2.0, 2.0),
        rng.uniform(-2.0, 2.0),
        rng.uniform(-2.0, 2.0),
    ))
    .r;
    Inertia::new(m, c, r * d * r.transpose())
}

/// A random tree with `n` movable joints (revolute/prismatic, random axes/offsets/inertias),
/// random fixed joints in between, random branching, and a frame "tip" on the last body.
pub fn random_tree(seed: u64, n: usize) -> Model {
    tree(seed, n, 0.0)
}

/// [`random_tree`] where about half of the joints have the structure the recursions exploit
/// (an axis along ±x, ±y or ±z and a placement rotation of multiples of π/2), mixed with
/// general ones in any order along the branches.
pub fn random_mixed_tree(seed: u64, n: usize) -> Model {
    tree(seed, n, 0.5)
}

fn tree(seed: u64, n: usize, aligned_share: f64) -> Model {
    let mut rng = Rng::from_state(
        seed.wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407)
            | 1,
    );
    let mut b = ModelBuilder::new("random");
    b.add_link("base", Inertia::zero());
    let mut links = vec!["base".to_string()];
    let mut movable = 0;
    let mut k = 0;
    while movable < n {
        let fixed = rng.uniform(0.0, 1.0) < 0.25;
        // prefer extending the last link (chains), sometimes branch
        let parent = if rng.uniform(0.0, 1.0) < 0.7 {
            links.len() - 1
        } else {
            rng.below(links.len())
        };
        let name = format!("l{k}");
        let inertia = if fixed && rng.uniform(0.0, 1.0) < 0.5 {
            Inertia::zero()
        } else {
            random_inertia(&mut rng)
        };
        b.add_link(&name, inertia);
        let origin = Se3::exp6(&Vec6::new(
            rng.uniform(-0.3, 0.3),
            rng.uniform(-0.3, 0.3),
            rng.uniform(-0.3, 0.3),
            rng.uniform(-1.5, 1.5),
            rng.uniform(-1.5, 1.5),
            rng.uniform(-1.5, 1.5),
        ));
        let kind = if fixed {
            JointSpecKind::Fixed
        } else {
            movable += 1;
            if rng.uniform(0.0, 1.0) < 0.3 {
                JointSpecKind::Prismatic
            } else {
                JointSpecKind::Revolute
            }
        };
        let mut axis = unit3(&mut rng);
        let mut origin = origin;
        if aligned_share > 0.0 && rng.uniform(0.0, 1.0) < aligned_share {
            let quarter = |rng: &mut Rng| (rng.below(4) as f64 - 1.0) * std::f64::consts::FRAC_PI_2;
            let rpy = [quarter(&mut rng), quarter(&mut rng), quarter(&mut rng)];
            origin = Se3::new(Se3::from_xyz_rpy([0.0; 3], rpy).r, origin.t);
            let k = rng.below(3);
            axis = Vector3::zeros();
            axis[k] = if rng.uniform(0.0, 1.0) < 0.5 {
                -1.0
            } else {
                1.0
            };
        }
        b.add_joint(
            &format!("j{k}"),
            kind,
            &links[parent].clone(),
            &name,
            origin,
            axis,
        );
        links.push(name);
        k += 1;
    }
    let last = links.last().cloned().unwrap_or_default();
    b.add_link("tip", Inertia::zero());
    b.add_joint(
        "tip_joint",
        JointSpecKind::Fixed,
        &last,
        "tip",
        Se3::from_xyz_rpy([0.05, -0.02, 0.1], [0.3, -0.2, 0.1]),
        Vector3::z(),
    );
    b.build().expect("random tree")
}

/// Max-norm relative error `max|a − b| / max(1, max|b|)`.
pub fn rel_err(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    let scale = b.abs().max().max(1.0);
    (a - b).abs().max() / scale
}

/// Central finite-difference Jacobian of `f: R^n → R^m` at `x`, with one Richardson
/// extrapolation step (steps `h` and `h/2`, error O(h⁴)) so that round-off stays small.
pub fn fd_jacobian(
    x: &[f64],
    m: usize,
    h: f64,
    mut f: impl FnMut(&[f64]) -> Vec<f64>,
) -> DMatrix<f64> {
    let n = x.len();
    let mut out = DMatrix::zeros(m, n);
    let mut xp = x.to_vec();
    let mut central = |k: usize, h: f64, xp: &mut Vec<f64>| {
        xp[k] = x[k] + h;
        let fp = f(xp);
        xp[k] = x[k] - h;
        let fm = f(xp);
        xp[k] = x[k];
        (0..m)
            .map(|i| (fp[i] - fm[i]) / (2.0 * h))
            .collect::<Vec<f64>>()
    };
    for k in 0..n {
        let d1 = central(k, h, &mut xp);
        let d2 = central(k, h / 2.0, &mut xp);
        for i in 0..m {
            out[(i, k)] = (4.0 * d2[i] - d1[i]) / 3.0;
        }
    }
    out
}
