//! Rigid-body inertias: [`Inertia`] about the centre of mass (what a model stores) and
//! [`OriginInertia`] about a frame origin (what the recursions sum).

use super::se3::Se3;
use super::vector::{ang, lin, skew, vec6, Mat6, Vec6};
use nalgebra::{Matrix3, Vector3};

/// Rigid-body inertia: mass, centre of mass and rotational inertia about the CoM, all in the
/// body (joint) frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Inertia {
    /// Mass (kg).
    pub mass: f64,
    /// Centre of mass in the body frame (m).
    pub com: Vector3<f64>,
    /// Rotational inertia about the centre of mass, body-frame axes (kg m²).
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
        write_inertia_blocks(out, self.mass, &mc, &(self.inertia - mc * c));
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
        write_inertia_blocks(out, self.m, &skew(&self.h), &self.io);
    }
}

/// The spatial inertia matrix `[[m I, −[h]], [[h], I_o]]` from its blocks (`[h]` the skew matrix
/// of the first moment, `I_o` the rotational inertia about the frame origin): every entry of
/// `out` is written.
#[inline]
fn write_inertia_blocks(out: &mut Mat6, m: f64, sh: &Matrix3<f64>, io: &Matrix3<f64>) {
    out.fixed_view_mut::<3, 3>(0, 0)
        .copy_from(&(Matrix3::identity() * m));
    out.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-sh));
    out.fixed_view_mut::<3, 3>(3, 0).copy_from(sh);
    out.fixed_view_mut::<3, 3>(3, 3).copy_from(io);
}
