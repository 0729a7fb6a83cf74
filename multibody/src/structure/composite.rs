//! The axes in which the CRBA accumulates composite inertias.
//!
//! Moving an aligned joint's composite to its parent rotates it by `P Rₖ(q)`: a plane rotation
//! and a relabelling of the axes by the placement `P`. Done at run time the relabelling is a
//! gather of the first moment and of the 3×3 inertia, a third of the transform. Expressed
//! instead in axes relabelled once per model, `Bᵢ = B_λ Pᵢ` down the tree from `B = I` at the
//! base, the same motion is a bare rotation about a coordinate axis: only the joint's own
//! column `Iᶜᵢ Sᵢ` is relabelled back, one gather of six numbers per joint.

use super::{rotate_inertia, shift_origin, AlignedRevolute, SignedPerm};
use crate::model::Joint;
use crate::spatial::{ang, lin, vec6, OriginInertia, Vec6};
use nalgebra::Vector3;

/// Joint i's composite axes: the joint frame's axes relabelled by the constant signed
/// permutation `basis` (`Bᵢ`, so that a vector `x` in joint axes reads `Bᵢ x` here).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct CompositeAxes {
    basis: SignedPerm,
    /// The joint's motion in these axes (`None`: a joint without the aligned structure, which
    /// keeps its own axes, `Bᵢ = I`).
    pub(crate) turn: Option<AxisTurn>,
}

/// An aligned joint in its composite axes: a rotation about `sign · e_k`, the joint origin at
/// `t` in its parent's composite axes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct AxisTurn {
    k: usize,
    sign: f64,
    t: Vector3<f64>,
}

impl CompositeAxes {
    /// The composite axes of `joint` (with its aligned structure, if any), given its parent's.
    pub(crate) fn new(
        joint: &Joint,
        aligned: Option<&AlignedRevolute>,
        parent: Option<&CompositeAxes>,
    ) -> CompositeAxes {
        let parent_basis = parent.map_or(SignedPerm::IDENTITY, |p| p.basis);
        let Some(al) = aligned else {
            return CompositeAxes {
                basis: SignedPerm::IDENTITY,
                turn: None,
            };
        };
        let basis = parent_basis.compose(&al.perm);
        // Bᵢ (sign e_k) = sign · (column k of Bᵢ)
        let (k, s) = basis.column(al.k);
        CompositeAxes {
            basis,
            turn: Some(AxisTurn {
                k,
                sign: al.sign * s,
                t: parent_basis.apply(&joint.placement.t),
            }),
        }
    }

    /// An inertia given in joint axes, in these axes.
    pub(crate) fn inertia_from_joint_axes(&self, y: &OriginInertia) -> OriginInertia {
        OriginInertia {
            m: y.m,
            h: self.basis.apply(&y.h),
            io: self.basis.congruence(&y.io),
        }
    }

    /// A wrench given in these axes, in joint axes.
    #[inline]
    pub(crate) fn force_to_joint_axes(&self, f: &Vec6) -> Vec6 {
        let b = &self.basis;
        vec6(&b.apply_transpose(&lin(f)), &b.apply_transpose(&ang(f)))
    }
}

impl AxisTurn {
    /// `(Iᶜ S, Sᵀ Iᶜ S)` for the joint's motion subspace `S = sign · e_k` (angular). Every
    /// entry is picked by a `match` (fixed indices), not by `k`: an indexed read of a composite
    /// just computed goes through memory and waits for its stores.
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

    /// `base` plus the composite `y` (these axes, about the joint origin) moved to the parent's
    /// composite axes and origin, with the joint at `(sin q, cos q) = (s, c)`.
    #[inline]
    pub(crate) fn inertia_to_parent(
        &self,
        y: &OriginInertia,
        s: f64,
        c: f64,
        base: &OriginInertia,
    ) -> OriginInertia {
        let s = s * self.sign;
        let (h, io) = match self.k {
            0 => rotate_inertia::<0>(y, s, c),
            1 => rotate_inertia::<1>(y, s, c),
            _ => rotate_inertia::<2>(y, s, c),
        };
        shift_origin(y.m, &h, &io, &self.t, base)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{JointLimits, JointType};
    use crate::spatial::{Inertia, Se3};
    use nalgebra::Matrix3;
    use std::f64::consts::{FRAC_PI_2, PI};

    fn joint(rpy: [f64; 3], axis: Vector3<f64>, t: Vector3<f64>, inertia: Inertia) -> Joint {
        Joint {
            name: "j".into(),
            link: "l".into(),
            parent: None,
            kind: JointType::Revolute,
            continuous: false,
            axis,
            placement: Se3::new(Se3::from_xyz_rpy([0.0; 3], rpy).r, t),
            inertia,
            limits: JointLimits::default(),
        }
    }

    /// A two-joint chain: the composite of the child moved to the parent in composite axes is
    /// the parent-axes composite of the general transform, relabelled by the parent's basis;
    /// the child's own column comes back to joint axes.
    #[test]
    fn composite_axes_match_the_general_transforms() {
        let inertia = Inertia::new(
            1.7,
            Vector3::new(0.1, -0.3, 0.2),
            Matrix3::new(0.3, 0.01, -0.02, 0.01, 0.2, 0.03, -0.02, 0.03, 0.1),
        );
        let rpys = [
            [0.0, 0.0, 0.0],
            [-FRAC_PI_2, 0.0, 0.0],
            [FRAC_PI_2, 0.0, PI],
            [0.0, FRAC_PI_2, FRAC_PI_2],
        ];
        let axes = [Vector3::x(), -Vector3::y(), Vector3::z(), -Vector3::z()];
        let t = Vector3::new(0.2, -0.1, 0.4);
        for (rpy_p, axis_p) in rpys.iter().zip(axes.iter().rev()) {
            let parent = joint(*rpy_p, *axis_p, Vector3::zeros(), inertia);
            let ap = AlignedRevolute::detect(&parent).expect("aligned");
            let cp = CompositeAxes::new(&parent, Some(&ap), None);
            for rpy in rpys {
                for axis in axes {
                    let child = joint(rpy, axis, t, inertia);
                    let al = AlignedRevolute::detect(&child).expect("aligned");
                    let cc = CompositeAxes::new(&child, Some(&al), Some(&cp));
                    let turn = cc.turn.expect("aligned");
                    let q: f64 = 0.7;
                    let (s, c) = q.sin_cos();
                    let y = OriginInertia::from_placed(&inertia, &Se3::identity());
                    let expect = cp.inertia_from_joint_axes(&OriginInertia::from_placed(
                        &inertia,
                        &child.transform(q),
                    ));
                    let rep = cc.inertia_from_joint_axes(&y);
                    let got = turn.inertia_to_parent(&rep, s, c, &OriginInertia::zero());
                    assert!((got.h - expect.h).norm() < 1e-14);
                    assert!((got.io - expect.io).abs().max() < 1e-14);
                    let (f, d) = turn.inertia_times_axis(&rep);
                    let sl = vec6(&Vector3::zeros(), &axis);
                    let own = y.mul_motion(&sl);
                    assert!((cc.force_to_joint_axes(&f) - own).norm() < 1e-15);
                    assert!((d - sl.dot(&own)).abs() < 1e-15);
                }
            }
        }
    }
}
