//! Structure of a joint that the recursions exploit: a revolute axis along ±x, ±y or ±z of the
//! joint frame, and a placement rotation that is a signed permutation (URDF `rpy` of multiples
//! of π/2, as in the Panda and most arms). With both, the joint's rotation `P Rₖ(q)` costs a
//! relabelling and one plane rotation instead of 3×3 products. Detected once per [`Model`];
//! joints without this structure take the general path.
//!
//! [`Model`]: crate::Model

use crate::model::{Joint, JointType};
use crate::spatial::{OriginInertia, Vec6};
use nalgebra::{Matrix3, Vector3};

/// Largest distance of a rotation entry from 0 or ±1 still read as exact: `cos(π/2)` rounds
/// to 6e-17 and products of such entries stay below 1e-15, far below any physical meaning.
const SNAP: f64 = 1e-15;

/// A signed permutation matrix `P`: column `j` is `sign[j] · e_{row[j]}`; row `i` is
/// `inv_sign[i] · e_{inv[i]}ᵀ`. Products with it are written as gathers (reads at run-time
/// indices, writes at fixed ones), which keeps the results in registers.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct SignedPerm {
    row: [usize; 3],
    sign: [f64; 3],
    inv: [usize; 3],
    inv_sign: [f64; 3],
}

impl SignedPerm {
    /// `Some` if `r` is a proper rotation within [`SNAP`] of a signed permutation.
    pub(crate) fn detect(r: &Matrix3<f64>) -> Option<SignedPerm> {
        let mut row = [0usize; 3];
        let mut sign = [0.0; 3];
        let mut inv = [usize::MAX; 3];
        let mut inv_sign = [0.0; 3];
        for j in 0..3 {
            let mut found = None;
            for i in 0..3 {
                let x = r[(i, j)];
                if (x.abs() - 1.0).abs() <= SNAP {
                    if found.is_some() {
                        return None;
                    }
                    found = Some((i, x.signum()));
                } else if x.abs() > SNAP {
                    return None;
                }
            }
            let (i, s) = found?;
            if inv[i] != usize::MAX {
                return None;
            }
            (row[j], sign[j], inv[i], inv_sign[i]) = (i, s, j, s);
        }
        let p = SignedPerm {
            row,
            sign,
            inv,
            inv_sign,
        };
        (p.matrix().determinant() > 0.0).then_some(p)
    }

    /// The exact matrix.
    pub(crate) fn matrix(&self) -> Matrix3<f64> {
        Matrix3::from_fn(|i, j| if self.row[j] == i { self.sign[j] } else { 0.0 })
    }

    /// `P x`.
    #[inline]
    pub(crate) fn apply(&self, x: &Vector3<f64>) -> Vector3<f64> {
        let (i, s) = (&self.inv, &self.inv_sign);
        Vector3::new(s[0] * x[i[0]], s[1] * x[i[1]], s[2] * x[i[2]])
    }

    /// Column `j` of `A P`. Selected by a `match`, not an index: `A` can then stay in
    /// registers (an indexed read from memory just stored by the previous joint stalls).
    #[inline]
    fn column_of(&self, a: &Matrix3<f64>, j: usize) -> Vector3<f64> {
        let col = match self.row[j] {
            0 => a.column(0),
            1 => a.column(1),
            _ => a.column(2),
        };
        col * self.sign[j]
    }

    /// `P S Pᵀ` of a symmetric matrix.
    #[inline]
    pub(crate) fn congruence(&self, m: &Matrix3<f64>) -> Matrix3<f64> {
        let (i, s) = (&self.inv, &self.inv_sign);
        let e = |r: usize, c: usize| s[r] * s[c] * m[(i[r], i[c])];
        let (xy, xz, yz) = (e(0, 1), e(0, 2), e(1, 2));
        Matrix3::new(e(0, 0), xy, xz, xy, e(1, 1), yz, xz, yz, e(2, 2))
    }
}

/// A revolute joint about `sign · e_k` of its frame whose placement rotation is `perm`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct AlignedRevolute {
    pub(crate) perm: SignedPerm,
    pub(crate) k: usize,
    pub(crate) sign: f64,
}

impl AlignedRevolute {
    /// `Some` for a revolute joint with a unit axis along a frame axis and a signed-permutation
    /// placement.
    pub(crate) fn detect(j: &Joint) -> Option<AlignedRevolute> {
        if j.kind != JointType::Revolute {
            return None;
        }
        let perm = SignedPerm::detect(&j.placement.r)?;
        let a = j.axis;
        let k = (0..3).find(|&k| a[k].abs() == 1.0)?;
        if (0..3).any(|i| i != k && a[i] != 0.0) {
            return None;
        }
        Some(AlignedRevolute {
            perm,
            k,
            sign: a[k],
        })
    }

    /// `(A P Rₖ(θ), its column k times the sign)`: the joint's world rotation and world axis
    /// for the parent's world rotation `A` (`None`: the base), given `s = sign · sin θ`, `c`.
    #[inline]
    pub(crate) fn world_rotation(
        &self,
        a: Option<&Matrix3<f64>>,
        s: f64,
        c: f64,
    ) -> (Matrix3<f64>, Vector3<f64>) {
        let id = Matrix3::identity();
        let a = a.unwrap_or(&id);
        let u = [
            self.perm.column_of(a, 0),
            self.perm.column_of(a, 1),
            self.perm.column_of(a, 2),
        ];
        match self.k {
            0 => rotate_columns::<0>(&u, s, c, self.sign),
            1 => rotate_columns::<1>(&u, s, c, self.sign),
            _ => rotate_columns::<2>(&u, s, c, self.sign),
        }
    }

    /// `base` plus a body inertia about the child frame's origin expressed about the parent
    /// frame's, with the joint at `(sin θ · sign, cos θ)` and the placement translation `t`.
    #[inline]
    pub(crate) fn inertia_to_parent(
        &self,
        y: &OriginInertia,
        s: f64,
        c: f64,
        t: &Vector3<f64>,
        base: &OriginInertia,
    ) -> OriginInertia {
        let (h, io) = match self.k {
            0 => rotate_inertia::<0>(y, s, c),
            1 => rotate_inertia::<1>(y, s, c),
            _ => rotate_inertia::<2>(y, s, c),
        };
        shift_origin(
            y.m,
            &self.perm.apply(&h),
            &self.perm.congruence(&io),
            t,
            base,
        )
    }

    /// `(Iᶜ S, Sᵀ Iᶜ S)` for the joint's own motion subspace `S = sign · e_k` (angular), in the
    /// joint frame. Every entry is picked by a `match` (fixed indices), not by `k`: an indexed
    /// read of a composite just computed goes through memory and waits for its stores.
    #[inline]
    pub(crate) fn inertia_times_axis(&self, y: &OriginInertia) -> (Vec6, f64) {
        let (h, io, s) = (&y.h, &y.io, self.sign);
        // (−h × e_k, I_o e_k) = (e_k × h, I_o e_k), times the sign
        let (l, col, d) = match self.k {
            0 => (Vector3::new(0.0, -h.z, h.y), io.column(0), io[(0, 0)]),
            1 => (Vector3::new(h.z, 0.0, -h.x), io.column(1), io[(1, 1)]),
            _ => (Vector3::new(-h.y, h.x, 0.0), io.column(2), io[(2, 2)]),
        };
        let f = Vec6::new(
            s * l.x,
            s * l.y,
            s * l.z,
            s * col[0],
            s * col[1],
            s * col[2],
        );
        (f, d)
    }
}

/// Columns `u` of `A P` rotated about their axis `K` (the plane `(a, b)` cyclic after `K`:
/// column a ← c u_a + s u_b, column b ← c u_b − s u_a), and column K times `sign`.
#[inline]
fn rotate_columns<const K: usize>(
    u: &[Vector3<f64>; 3],
    s: f64,
    c: f64,
    sign: f64,
) -> (Matrix3<f64>, Vector3<f64>) {
    let (a, b) = ((K + 1) % 3, (K + 2) % 3);
    let ra = u[a] * c + u[b] * s;
    let rb = u[b] * c - u[a] * s;
    let rk = u[K];
    let cols = match K {
        0 => [rk, ra, rb],
        1 => [rb, rk, ra],
        _ => [ra, rb, rk],
    };
    (Matrix3::from_columns(&cols), rk * sign)
}

/// `(Rₖ h, Rₖ I_o Rₖᵀ)` for the rotation about axis `K` (only the plane block and its coupling
/// to `K` change).
#[inline]
fn rotate_inertia<const K: usize>(
    y: &OriginInertia,
    s: f64,
    c: f64,
) -> (Vector3<f64>, Matrix3<f64>) {
    let (a, b) = ((K + 1) % 3, (K + 2) % 3);
    let (h, m) = (&y.h, &y.io);
    let mut hr = *h;
    hr[a] = c * h[a] - s * h[b];
    hr[b] = s * h[a] + c * h[b];
    let (xx, yy, xy) = (m[(a, a)], m[(b, b)], m[(a, b)]);
    let (cc, ss, cs) = (c * c, s * s, c * s);
    let t = 2.0 * cs * xy;
    let (xz, yz) = (m[(a, K)], m[(b, K)]);
    let mut out = *m;
    out[(a, a)] = cc * xx - t + ss * yy;
    out[(b, b)] = ss * xx + t + cc * yy;
    let ab = cs * (xx - yy) + (cc - ss) * xy;
    out[(a, b)] = ab;
    out[(b, a)] = ab;
    let az = c * xz - s * yz;
    let bz = s * xz + c * yz;
    out[(a, K)] = az;
    out[(K, a)] = az;
    out[(b, K)] = bz;
    out[(K, b)] = bz;
    (hr, out)
}

/// `base` plus an inertia `(m, h, I_o)` whose axes are already the parent's, moved from the
/// child origin to the parent origin, which is at `−t` from it (`t` = the child origin in the
/// parent frame): `h' = h + m t`, `I_o' = I_o + 2(w·t) I − (w tᵀ + t wᵀ)` with `w = h + m t/2`.
/// The sum with `base` (the parent's own body, in a chain) is formed entry by entry with the
/// shift, so that the result is written once.
#[inline]
pub(crate) fn shift_origin(
    m: f64,
    h: &Vector3<f64>,
    io: &Matrix3<f64>,
    t: &Vector3<f64>,
    base: &OriginInertia,
) -> OriginInertia {
    let w = h + t * (0.5 * m);
    let d = 2.0 * w.dot(t);
    let b = &base.io;
    // the six distinct entries of the symmetric result
    let xx = b[(0, 0)] + io[(0, 0)] + d - 2.0 * w.x * t.x;
    let yy = b[(1, 1)] + io[(1, 1)] + d - 2.0 * w.y * t.y;
    let zz = b[(2, 2)] + io[(2, 2)] + d - 2.0 * w.z * t.z;
    let xy = b[(0, 1)] + io[(0, 1)] - (w.x * t.y + t.x * w.y);
    let xz = b[(0, 2)] + io[(0, 2)] - (w.x * t.z + t.x * w.z);
    let yz = b[(1, 2)] + io[(1, 2)] - (w.y * t.z + t.y * w.z);
    OriginInertia {
        m: base.m + m,
        h: base.h + h + t * m,
        io: Matrix3::new(xx, xy, xz, xy, yy, yz, xz, yz, zz),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spatial::{Inertia, Se3};
    use std::f64::consts::{FRAC_PI_2, PI};

    #[test]
    fn aligned_transforms_match_the_general_ones() {
        let inertia = Inertia::new(
            1.7,
            Vector3::new(0.1, -0.3, 0.2),
            Matrix3::new(0.3, 0.01, -0.02, 0.01, 0.2, 0.03, -0.02, 0.03, 0.1),
        );
        let y = OriginInertia::from_placed(&inertia, &Se3::identity());
        let t = Vector3::new(0.2, -0.1, 0.4);
        for rpy in [
            [0.0, 0.0, 0.0],
            [-FRAC_PI_2, 0.0, 0.0],
            [FRAC_PI_2, 0.0, PI],
            [0.0, FRAC_PI_2, FRAC_PI_2],
        ] {
            for axis in [Vector3::x(), -Vector3::y(), Vector3::z(), -Vector3::z()] {
                let placement = Se3::new(Se3::from_xyz_rpy([0.0; 3], rpy).r, t);
                let j = Joint::test_revolute(axis, placement, inertia);
                let al = AlignedRevolute::detect(&j).expect("aligned");
                assert!((al.perm.matrix() - j.placement.r).abs().max() < 1e-15);
                let q: f64 = 0.7;
                let (s, c) = q.sin_cos();
                let x = j.transform(q);
                let expect = OriginInertia::from_placed(&inertia, &x);
                let got = al.inertia_to_parent(&y, s * al.sign, c, &t, &OriginInertia::zero());
                assert!((got.h - expect.h).norm() < 1e-14);
                assert!((got.io - expect.io).abs().max() < 1e-14);
                let (r, ax) = al.world_rotation(None, s * al.sign, c);
                assert!((r - x.r).abs().max() < 1e-15);
                assert!((ax - x.r * axis).norm() < 1e-15);
                let parent = Se3::from_xyz_rpy([0.1, 0.2, 0.3], [0.4, -0.5, 0.6]).r;
                let (r, _) = al.world_rotation(Some(&parent), s * al.sign, c);
                assert!((r - parent * x.r).abs().max() < 1e-15);
                let (f, d) = al.inertia_times_axis(&y);
                let sl = crate::spatial::vec6(&Vector3::zeros(), &axis);
                assert!((f - y.mul_motion(&sl)).norm() < 1e-15);
                assert!((d - sl.dot(&y.mul_motion(&sl))).abs() < 1e-15);
            }
        }
        let skewed = Se3::from_xyz_rpy([0.0; 3], [0.3, 0.0, 0.0]).r;
        assert!(SignedPerm::detect(&skewed).is_none());
        assert!(SignedPerm::detect(&-Matrix3::identity()).is_none());
    }
}
