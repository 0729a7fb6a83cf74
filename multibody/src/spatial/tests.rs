//! Checks of the spatial algebra against its definitions and finite differences.

use super::*;
use nalgebra::{Matrix3, Vector3};

fn rnd_twist(k: f64) -> Vec6 {
    Vec6::new(0.3 * k, -0.2, 0.5 * k, 0.7, -0.4 * k, 1.1)
}

#[test]
fn exp_log_roundtrip() {
    for k in [0.0, 0.1, 0.5, 1.0, 2.0] {
        let xi = rnd_twist(k);
        let m = Se3::exp6(&xi);
        let back = log6(&m);
        assert!((back - xi).norm() < 1e-10, "{k}: {back} vs {xi}");
    }
}

#[test]
fn log3_near_pi_and_zero() {
    for axis in [
        Vector3::new(1.0, 2.0, -0.5),
        Vector3::new(-0.3, 0.1, 0.9),
        Vector3::x(),
    ] {
        let a = axis.normalize();
        for th in [
            0.0,
            1e-9,
            1e-5,
            1.0,
            std::f64::consts::PI - 1e-3,
            std::f64::consts::PI - 1e-7,
            std::f64::consts::PI,
        ] {
            let r = axis_rotation(&a, th);
            let w = log3(&r);
            let err = if w.norm() < 1e-12 {
                (r - Matrix3::identity()).norm()
            } else {
                (axis_rotation_sc(&w.normalize(), w.norm().sin(), w.norm().cos()) - r).norm()
            };
            assert!(
                err < 1e-9,
                "th {th}: err {err}, dth {}, dir {}",
                w.norm() - th,
                (w.normalize() - a).norm()
            );
            assert!((w.norm() - th).abs() < 1e-9, "th {th}: |w| = {}", w.norm());
            assert!(jlog3(&w).iter().all(|x| x.is_finite()), "jlog3 at th {th}");
            assert!(jlog6(&vec6(&Vector3::new(0.1, 0.2, 0.3), &w))
                .iter()
                .all(|x| x.is_finite()));
        }
    }
}

#[test]
fn jlog6_matches_fd() {
    for k in [0.05, 0.5, 1.0, 2.0] {
        let xi = rnd_twist(k);
        let m = Se3::exp6(&xi);
        let j = jlog6(&xi);
        let h = 1e-6;
        for c in 0..6 {
            let mut d = Vec6::zeros();
            d[c] = h;
            let plus = log6(&m.compose(&Se3::exp6(&d)));
            let minus = log6(&m.compose(&Se3::exp6(&(-d))));
            let fd = (plus - minus) / (2.0 * h);
            let err = (fd - j.column(c)).norm();
            assert!(err < 1e-7, "k={k} col {c}: fd {fd} vs {}", j.column(c));
        }
    }
}

#[test]
fn actions_are_consistent() {
    let m = Se3::exp6(&rnd_twist(0.7));
    let v = rnd_twist(0.3);
    let f = rnd_twist(-1.2);
    assert!((m.act_inv_motion(&m.act_motion(&v)) - v).norm() < 1e-12);
    assert!((m.act_inv_force(&m.act_force(&f)) - f).norm() < 1e-12);
    // power is frame invariant
    assert!((m.act_motion(&v).dot(&m.act_force(&f)) - v.dot(&f)).abs() < 1e-12);
    // cross product matrices
    assert!((cross_motion_matrix(&v) * f - cross_motion(&v, &f)).norm() < 1e-12);
    assert!((force_bar_matrix(&f) * v - cross_force(&v, &f)).norm() < 1e-12);
    let i = Inertia::new(
        2.0,
        Vector3::new(0.1, -0.2, 0.3),
        Matrix3::new(0.3, 0.01, 0.0, 0.01, 0.2, 0.02, 0.0, 0.02, 0.1),
    );
    assert!((i.matrix() * v - i.mul_motion(&v)).norm() < 1e-12);
    let iw = i.transformed(&m);
    let oi = OriginInertia::from_placed(&i, &m);
    assert!((oi.mul_motion(&v) - iw.mul_motion(&v)).norm() < 1e-12);
    assert!((oi.matrix() - iw.matrix()).norm() < 1e-12);
    assert!((oi.mul_cross_matrix(&f) - oi.matrix() * cross_motion_matrix(&f)).norm() < 1e-12);
    let lhs = iw.mul_motion(&m.act_motion(&v));
    let rhs = m.act_force(&i.mul_motion(&v));
    assert!((lhs - rhs).norm() < 1e-12);
    // the in-place forms overwrite every entry (here of a NaN-filled matrix) with exactly
    // the entries of the value forms, and the value forms are the explicit block matrices
    let fresh = |fill: &dyn Fn(&mut Mat6)| {
        let mut out = Mat6::from_element(f64::NAN);
        fill(&mut out);
        out
    };
    assert_eq!(fresh(&|o| oi.matrix_into(o)), oi.matrix());
    assert_eq!(fresh(&|o| iw.matrix_into(o)), iw.matrix());
    assert_eq!(
        fresh(&|o| oi.mul_cross_matrix_into(&f, o)),
        oi.mul_cross_matrix(&f)
    );
    let sh = skew(&oi.h);
    let mut blocks = Mat6::zeros();
    blocks.fixed_view_mut::<3, 3>(0, 0).fill_diagonal(oi.m);
    blocks.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-sh));
    blocks.fixed_view_mut::<3, 3>(3, 0).copy_from(&sh);
    blocks.fixed_view_mut::<3, 3>(3, 3).copy_from(&oi.io);
    assert_eq!(oi.matrix(), blocks);
}
