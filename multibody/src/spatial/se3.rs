//! Placements (SE(3)): composition, inverse, and how they carry points, twists and wrenches
//! between frames; rotations about an axis.

use super::vector::{ang, lin, skew, vec6, Vec6};
use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};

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
