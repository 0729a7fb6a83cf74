//! Fixed-size spatial algebra (Featherstone's notation, Pinocchio's ordering).
//!
//! Spatial motion vectors (twists) and force vectors (wrenches) are `Vector6<f64>` ordered
//! **(linear, angular)**, like Pinocchio. A placement [`Se3`] maps coordinates of a child frame into
//! its parent frame: `p_parent = R p_child + t`.

use nalgebra::{Matrix3, Matrix6, Rotation3, UnitQuaternion, Vector3, Vector6};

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

/// Rigid transform (element of SE(3)): rotation `r` and translation `t`, child → parent.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Se3 {
    /// Rotation matrix (orthonormal, det +1).
    pub r: Matrix3<f64>,
    /// Translation (position of the child origin in the parent frame).
    pub t: Vector3<f64>,
}

impl Default for Se3 {
    fn default() -> Self {
        Self::identity()
    }
}

impl Se3 {
    /// The identity placement.
    pub fn identity() -> Self {
        Self {
            r: Matrix3::identity(),
            t: Vector3::zeros(),
        }
    }

    /// Placement from a rotation matrix and a translation.
    pub fn new(r: Matrix3<f64>, t: Vector3<f64>) -> Self {
        Self { r, t }
    }

    /// Placement from URDF-style `xyz` and `rpy` (fixed-axis roll-pitch-yaw: `R = Rz(y) Ry(p) Rx(r)`).
    pub fn from_xyz_rpy(xyz: [f64; 3], rpy: [f64; 3]) -> Self {
        let r = Rotation3::from_euler_angles(rpy[0], rpy[1], rpy[2]).into_inner();
        Self {
            r,
            t: Vector3::new(xyz[0], xyz[1], xyz[2]),
        }
    }

    /// Pure translation.
    pub fn from_translation(t: Vector3<f64>) -> Self {
        Self {
            r: Matrix3::identity(),
            t,
        }
    }

    /// Composition `self * other` (apply `other` first).
    #[inline]
    pub fn compose(&self, other: &Se3) -> Se3 {
        Se3 {
            r: self.r * other.r,
            t: self.r * other.t + self.t,
        }
    }

    /// Inverse placement.
    #[inline]
    pub fn inverse(&self) -> Se3 {
        let rt = self.r.transpose();
        Se3 {
            r: rt,
            t: -(rt * self.t),
        }
    }

    /// Maps a point from the child frame to the parent frame.
    #[inline]
    pub fn act_point(&self, p: &Vector3<f64>) -> Vector3<f64> {
        self.r * p + self.t
    }

    /// Expresses a child-frame twist in the parent frame.
    #[inline]
    pub fn act_motion(&self, m: &Vec6) -> Vec6 {
        let w = self.r * ang(m);
        let v = self.r * lin(m) + self.t.cross(&w);
        vec6(&v, &w)
    }

    /// Expresses a parent-frame twist in the child frame.
    #[inline]
    pub fn act_inv_motion(&self, m: &Vec6) -> Vec6 {
        let (v, w) = (lin(m), ang(m));
        let rt = self.r.transpose();
        vec6(&(rt * (v - self.t.cross(&w))), &(rt * w))
    }

    /// Expresses a child-frame wrench in the parent frame.
    #[inline]
    pub fn act_force(&self, f: &Vec6) -> Vec6 {
        let fl = self.r * lin(f);
        let n = self.r * ang(f) + self.t.cross(&fl);
        vec6(&fl, &n)
    }

    /// Expresses a parent-frame wrench in the child frame.
    #[inline]
    pub fn act_inv_force(&self, f: &Vec6) -> Vec6 {
        let (fl, n) = (lin(f), ang(f));
        let rt = self.r.transpose();
        vec6(&(rt * fl), &(rt * (n - self.t.cross(&fl))))
    }

    /// Unit quaternion of the rotation (re-orthonormalised).
    pub fn quaternion(&self) -> UnitQuaternion<f64> {
        UnitQuaternion::from_matrix(&self.r)
    }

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

/// Rotation about a unit axis by an angle (Rodrigues).
#[inline]
pub fn axis_rotation(axis: &Vector3<f64>, angle: f64) -> Matrix3<f64> {
    let (s, c) = angle.sin_cos();
    axis_rotation_sc(axis, s, c)
}

/// Rotation about a unit axis given the sine and cosine of the angle (Rodrigues).
#[inline]
pub fn axis_rotation_sc(axis: &Vector3<f64>, s: f64, c: f64) -> Matrix3<f64> {
    let k = skew(axis);
    Matrix3::identity() + k * s + (k * k) * (1.0 - c)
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

/// Rigid-body inertia: mass, centre of mass and rotational inertia about the CoM, all in the
/// body (joint) frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Inertia {
    /// Mass [kg].
    pub mass: f64,
    /// Centre of mass in the body frame [m].
    pub com: Vector3<f64>,
    /// Rotational inertia about the centre of mass, body-frame axes [kg m²].
    pub inertia: Matrix3<f64>,
}

impl Default for Inertia {
    fn default() -> Self {
        Self::zero()
    }
}

impl Inertia {
    /// Massless body.
    pub fn zero() -> Self {
        Self {
            mass: 0.0,
            com: Vector3::zeros(),
            inertia: Matrix3::zeros(),
        }
    }

    /// Inertia from mass, CoM and rotational inertia about the CoM.
    pub fn new(mass: f64, com: Vector3<f64>, inertia: Matrix3<f64>) -> Self {
        Self { mass, com, inertia }
    }

    /// This inertia expressed in the parent frame of `m` (i.e. the body is placed at `m`).
    #[inline]
    pub fn transformed(&self, m: &Se3) -> Inertia {
        Inertia {
            mass: self.mass,
            com: m.act_point(&self.com),
            inertia: m.r * self.inertia * m.r.transpose(),
        }
    }

    /// Sum of two inertias expressed in the same frame (parallel-axis theorem).
    pub fn add(&self, o: &Inertia) -> Inertia {
        let m = self.mass + o.mass;
        if m <= 0.0 {
            return Inertia {
                mass: 0.0,
                com: Vector3::zeros(),
                inertia: self.inertia + o.inertia,
            };
        }
        let c = (self.com * self.mass + o.com * o.mass) / m;
        let d1 = skew(&(self.com - c));
        let d2 = skew(&(o.com - c));
        let inertia = self.inertia - d1 * d1 * self.mass + o.inertia - d2 * d2 * o.mass;
        Inertia {
            mass: m,
            com: c,
            inertia,
        }
    }

    /// Momentum `I v` of a twist `v` (both expressed in the frame of this inertia).
    #[inline]
    pub fn mul_motion(&self, v: &Vec6) -> Vec6 {
        let w = ang(v);
        let f = (lin(v) - self.com.cross(&w)) * self.mass;
        vec6(&f, &(self.inertia * w + self.com.cross(&f)))
    }

    /// 6x6 matrix `[[m I, −m[c]], [m[c], I_c − m[c]²]]`.
    pub fn matrix(&self) -> Mat6 {
        let mut out = Mat6::zeros();
        self.matrix_into(&mut out);
        out
    }

    /// [`matrix`](Self::matrix) written into `out` (every entry; no temporary to copy).
    #[inline]
    pub fn matrix_into(&self, out: &mut Mat6) {
        let c = skew(&self.com);
        let mc = c * self.mass;
        out.fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&(Matrix3::identity() * self.mass));
        out.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-mc));
        out.fixed_view_mut::<3, 3>(3, 0).copy_from(&mc);
        out.fixed_view_mut::<3, 3>(3, 3)
            .copy_from(&(self.inertia - mc * c));
    }
}

/// Rigid inertia about the origin of its frame, `(m, h = m c, I_o = I_c − m [c]²)`: sums of
/// these are plain sums (composite inertias), and applying one to a twist is cheap.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OriginInertia {
    /// Mass.
    pub m: f64,
    /// First moment `m c`.
    pub h: Vector3<f64>,
    /// Rotational inertia about the origin.
    pub io: Matrix3<f64>,
}

impl OriginInertia {
    /// Zero inertia.
    pub fn zero() -> Self {
        Self {
            m: 0.0,
            h: Vector3::zeros(),
            io: Matrix3::zeros(),
        }
    }

    /// From a body inertia placed at `x` (expressed in the parent frame of `x`).
    #[inline]
    pub fn from_placed(i: &Inertia, x: &Se3) -> Self {
        Self::with_com_at(i, &x.r, x.act_point(&i.com))
    }

    /// As [`from_placed`](Self::from_placed), but about the point `o` of the parent frame
    /// instead of its origin.
    #[inline]
    pub fn from_placed_about(i: &Inertia, x: &Se3, o: &Vector3<f64>) -> Self {
        Self::with_com_at(i, &x.r, x.act_point(&i.com) - o)
    }

    /// The body rotated by `r` with its centre of mass at `c`, about the origin.
    #[inline(always)]
    fn with_com_at(i: &Inertia, r: &Matrix3<f64>, c: Vector3<f64>) -> Self {
        let h = c * i.mass;
        // −m [c]² = m (|c|² I − c cᵀ)
        let mut io = r * i.inertia * r.transpose() - h * c.transpose();
        let d = h.dot(&c);
        io[(0, 0)] += d;
        io[(1, 1)] += d;
        io[(2, 2)] += d;
        Self { m: i.mass, h, io }
    }

    /// Adds another inertia expressed in the same frame.
    #[inline]
    pub fn add_assign(&mut self, o: &OriginInertia) {
        self.m += o.m;
        self.h += o.h;
        self.io += o.io;
    }

    /// Momentum of a twist: `(m v − h × ω, h × v + I_o ω)`.
    #[inline]
    pub fn mul_motion(&self, t: &Vec6) -> Vec6 {
        let (v, w) = (lin(t), ang(t));
        vec6(
            &(v * self.m - self.h.cross(&w)),
            &(self.h.cross(&v) + self.io * w),
        )
    }

    /// The product `Y [v×]` of this inertia's matrix with the motion cross matrix of `v`,
    /// by 3x3 blocks: `[[m Ω, m V − H Ω], [H Ω, H V + I_o Ω]]` with `Ω = [ω]ₓ`, `V = [v]ₓ`, `H = [h]ₓ`.
    #[inline]
    pub fn mul_cross_matrix(&self, t: &Vec6) -> Mat6 {
        let mut out = Mat6::zeros();
        self.mul_cross_matrix_into(t, &mut out);
        out
    }

    /// [`mul_cross_matrix`](Self::mul_cross_matrix) written into `out` (every entry).
    #[inline]
    pub fn mul_cross_matrix_into(&self, t: &Vec6, out: &mut Mat6) {
        let (w, v, h) = (ang(t), lin(t), self.h);
        let om = skew(&w);
        // [h]×[a]× = a hᵀ − (h·a) I: no 3×3 product of two skew matrices
        let skew_product = |a: &Vector3<f64>| {
            let mut p = a * h.transpose();
            let d = h.dot(a);
            p[(0, 0)] -= d;
            p[(1, 1)] -= d;
            p[(2, 2)] -= d;
            p
        };
        let ho = skew_product(&w);
        let vv = skew(&v);
        out.fixed_view_mut::<3, 3>(0, 0).copy_from(&(om * self.m));
        out.fixed_view_mut::<3, 3>(0, 3)
            .copy_from(&(vv * self.m - ho));
        out.fixed_view_mut::<3, 3>(3, 0).copy_from(&ho);
        out.fixed_view_mut::<3, 3>(3, 3)
            .copy_from(&(skew_product(&v) + self.io * om));
    }

    /// 6x6 matrix `[[m I, −[h]], [[h], I_o]]`.
    pub fn matrix(&self) -> Mat6 {
        let mut out = Mat6::zeros();
        self.matrix_into(&mut out);
        out
    }

    /// [`matrix`](Self::matrix) written into `out` (every entry).
    #[inline]
    pub fn matrix_into(&self, out: &mut Mat6) {
        let sh = skew(&self.h);
        out.fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&(Matrix3::identity() * self.m));
        out.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-sh));
        out.fixed_view_mut::<3, 3>(3, 0).copy_from(&sh);
        out.fixed_view_mut::<3, 3>(3, 3).copy_from(&self.io);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
}
