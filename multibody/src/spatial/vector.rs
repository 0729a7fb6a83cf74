//! Spatial vectors: twists and wrenches as 6-vectors, their parts and their cross products.

use nalgebra::{Matrix3, Matrix6, Vector3, Vector6};

/// 6-vector: spatial motion (twist) or force (wrench), ordered (linear, angular).
pub type Vec6 = Vector6<f64>;
/// 6x6 matrix acting on [`Vec6`] (e.g. a spatial inertia), blocks ordered (linear, angular).
pub type Mat6 = Matrix6<f64>;

/// Skew-symmetric matrix `[x]` with `[x] y = x × y`.
#[inline]
pub fn skew(x: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -x.z, x.y, x.z, 0.0, -x.x, -x.y, x.x, 0.0)
}

/// Linear part (first three entries) of a spatial vector.
#[inline]
pub fn lin(v: &Vec6) -> Vector3<f64> {
    Vector3::new(v[0], v[1], v[2])
}

/// Angular part (last three entries) of a spatial vector.
#[inline]
pub fn ang(v: &Vec6) -> Vector3<f64> {
    Vector3::new(v[3], v[4], v[5])
}

/// Builds a spatial vector from its linear and angular parts.
#[inline]
pub fn vec6(l: &Vector3<f64>, a: &Vector3<f64>) -> Vec6 {
    Vec6::new(l.x, l.y, l.z, a.x, a.y, a.z)
}

/// Motion cross product `m1 × m2` (Lie bracket of twists).
#[inline]
pub fn cross_motion(m1: &Vec6, m2: &Vec6) -> Vec6 {
    let (v1, w1, v2, w2) = (lin(m1), ang(m1), lin(m2), ang(m2));
    vec6(&(w1.cross(&v2) + v1.cross(&w2)), &w1.cross(&w2))
}

/// Dual cross product `m ×* f` of a twist with a wrench.
#[inline]
pub fn cross_force(m: &Vec6, f: &Vec6) -> Vec6 {
    let (v, w, fl, fa) = (lin(m), ang(m), lin(f), ang(f));
    vec6(&w.cross(&fl), &(w.cross(&fa) + v.cross(&fl)))
}

/// Matrix of `u ↦ m × u` (6x6), blocks `[[ω]ₓ, [v]ₓ], [0, [ω]ₓ]]`.
#[inline]
pub fn cross_motion_matrix(m: &Vec6) -> Mat6 {
    let (sv, sw) = (skew(&lin(m)), skew(&ang(m)));
    let mut out = Mat6::zeros();
    out.fixed_view_mut::<3, 3>(0, 0).copy_from(&sw);
    out.fixed_view_mut::<3, 3>(0, 3).copy_from(&sv);
    out.fixed_view_mut::<3, 3>(3, 3).copy_from(&sw);
    out
}

/// Matrix of `u ↦ u ×* h` for a fixed wrench `h = (f, n)`: `[[0, -[f]], [-[f], -[n]]]`.
#[inline]
pub fn force_bar_matrix(h: &Vec6) -> Mat6 {
    let (sf, sn) = (skew(&lin(h)), skew(&ang(h)));
    let mut out = Mat6::zeros();
    out.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-sf));
    out.fixed_view_mut::<3, 3>(3, 0).copy_from(&(-sf));
    out.fixed_view_mut::<3, 3>(3, 3).copy_from(&(-sn));
    out
}
