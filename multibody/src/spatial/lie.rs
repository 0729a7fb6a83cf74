//! Exponential and logarithm maps of SO(3) and SE(3), and the Jacobians of the logs (the
//! pose errors of the kinematics and their derivatives).

use super::se3::Se3;
use super::vector::{ang, lin, skew, vec6, Mat6, Vec6};
use nalgebra::{Matrix3, Vector3};

impl Se3 {
    /// Exponential map of a twist `(v, ω)` (the displacement after unit time).
    pub fn exp6(xi: &Vec6) -> Se3 {
        let (v, w) = (lin(xi), ang(xi));
        let th2 = w.norm_squared();
        let th = th2.sqrt();
        let k = skew(&w);
        let k2 = k * k;
        let (a, b, c) = if th < 1e-6 {
            (1.0 - th2 / 6.0, 0.5 - th2 / 24.0, 1.0 / 6.0 - th2 / 120.0)
        } else {
            let (s, co) = th.sin_cos();
            (s / th, (1.0 - co) / th2, (th - s) / (th2 * th))
        };
        let r = Matrix3::identity() + k * a + k2 * b;
        let vm = Matrix3::identity() + k * b + k2 * c;
        Se3 { r, t: vm * v }
    }
}

/// log of a rotation matrix: the rotation vector ω with `exp([ω]ₓ) = R`, |ω| ≤ π.
pub fn log3(r: &Matrix3<f64>) -> Vector3<f64> {
    let tr = r.trace();
    let cos = ((tr - 1.0) * 0.5).clamp(-1.0, 1.0);
    let axis_raw = Vector3::new(
        r[(2, 1)] - r[(1, 2)],
        r[(0, 2)] - r[(2, 0)],
        r[(1, 0)] - r[(0, 1)],
    );
    // atan2 of (sin θ, cos θ) is well conditioned for every θ (acos is not near 0 and π)
    let th = (0.5 * axis_raw.norm()).atan2(cos);
    if th < 1e-5 {
        // sin θ ≈ θ: ω ≈ vee(R - Rᵀ)/2 · (1 + θ²/6)
        axis_raw * (0.5 * (1.0 + th * th / 6.0))
    } else if th > std::f64::consts::PI - 1e-4 {
        // near π: use the symmetric part, R ≈ 2 a aᵀ - I (+ sin part for the sign).
        let b = (r + r.transpose()) * 0.5 - Matrix3::identity() * cos;
        let den = 1.0 - cos;
        let mut a = Vector3::new(
            (b[(0, 0)] / den).max(0.0).sqrt(),
            (b[(1, 1)] / den).max(0.0).sqrt(),
            (b[(2, 2)] / den).max(0.0).sqrt(),
        );
        // fix signs relative to the largest component
        let i = a.imax();
        for j in 0..3 {
            if j != i && b[(i, j)] < 0.0 {
                a[j] = -a[j];
            }
        }
        if a.dot(&axis_raw) < 0.0 {
            a = -a;
        }
        a.normalize() * th
    } else {
        axis_raw * (th / (2.0 * th.sin()))
    }
}

/// Inverse right Jacobian of SO(3) at ω (Pinocchio's `Jlog3`): `d log(R exp(δ)) = Jlog3(ω) δ`.
pub fn jlog3(w: &Vector3<f64>) -> Matrix3<f64> {
    let th2 = w.norm_squared();
    let th = th2.sqrt();
    let k = skew(w);
    let c = if th < 1e-2 {
        1.0 / 12.0 + th2 / 720.0 + th2 * th2 / 30240.0
    } else {
        // (1 + cos θ)/sin θ = cot(θ/2): finite up to θ = π
        let (s, co) = (0.5 * th).sin_cos();
        1.0 / th2 - co / (2.0 * th * s)
    };
    Matrix3::identity() + k * 0.5 + (k * k) * c
}

/// log of a placement: the twist ξ = (v, ω) with `exp6(ξ) = M`.
pub fn log6(m: &Se3) -> Vec6 {
    let w = log3(&m.r);
    let th2 = w.norm_squared();
    let th = th2.sqrt();
    let k = skew(&w);
    // V⁻¹ = I - ½[ω] + (1/θ² - (1+cos θ)/(2θ sin θ)) [ω]²
    let c = if th < 1e-2 {
        1.0 / 12.0 + th2 / 720.0 + th2 * th2 / 30240.0
    } else {
        // (1 + cos θ)/sin θ = cot(θ/2): finite up to θ = π
        let (s, co) = (0.5 * th).sin_cos();
        1.0 / th2 - co / (2.0 * th * s)
    };
    let vinv = Matrix3::identity() - k * 0.5 + (k * k) * c;
    vec6(&(vinv * m.t), &w)
}

/// Inverse right Jacobian of SE(3) at ξ = log6(M) (Pinocchio's `Jlog6`):
/// `log6(M exp6(δ)) ≈ log6(M) + Jlog6(ξ) δ`, rows/columns ordered (linear, angular).
pub fn jlog6(xi: &Vec6) -> Mat6 {
    let (rho, phi) = (lin(xi), ang(xi));
    let j3 = jlog3(&phi);
    let q = se3_q(&(-rho), &(-phi));
    let off = -(j3 * q * j3);
    let mut out = Mat6::zeros();
    out.fixed_view_mut::<3, 3>(0, 0).copy_from(&j3);
    out.fixed_view_mut::<3, 3>(0, 3).copy_from(&off);
    out.fixed_view_mut::<3, 3>(3, 3).copy_from(&j3);
    out
}

/// The coupling block Q(ρ, φ) of the left Jacobian of SE(3) (Barfoot's notation).
fn se3_q(rho: &Vector3<f64>, phi: &Vector3<f64>) -> Matrix3<f64> {
    let th2 = phi.norm_squared();
    let th = th2.sqrt();
    let (rx, px) = (skew(rho), skew(phi));
    let (c1, c2, c3) = if th < 0.05 {
        // series expansions of the coefficients below (they cancel badly for small θ)
        (
            1.0 / 6.0 - th2 / 120.0,
            1.0 / 24.0 - th2 / 720.0,
            1.0 / 30.0 - th2 / 1008.0,
        )
    } else {
        let (s, co) = th.sin_cos();
        let th3 = th2 * th;
        let th4 = th2 * th2;
        let th5 = th4 * th;
        (
            (th - s) / th3,
            (th2 / 2.0 + co - 1.0) / th4,
            -0.5 * ((1.0 - th2 / 2.0 - co) / th4 - 3.0 * (th - s - th3 / 6.0) / th5),
        )
    };
    // Q = ½ρ× + c1 (φρ + ρφ + φρφ) + c2 (φφρ + ρφφ − 3φρφ) + c3' (φρφφ + φφρφ),
    // with c3' = −½[(1 − θ²/2 − cosθ)/θ⁴ − 3(θ − sinθ − θ³/6)/θ⁵]  (= c3 computed above).
    let pr = px * rx;
    let rp = rx * px;
    let prp = pr * px;
    rx * 0.5
        + (pr + rp + prp) * c1
        + (px * pr + rp * px - prp * 3.0) * c2
        + (prp * px + px * prp) * c3
}
