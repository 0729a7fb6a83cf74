//! The checks [`ModelBuilder::build`](super::ModelBuilder::build) runs on every joint and link
//! inertia, and the number formatting of their messages.

use super::*;

/// Checks a joint's data before it is used: a finite origin within [`MAX_OFFSET`] of the parent
/// frame, a finite non-zero axis, ordered limits and a finite lock value.
pub(super) fn check_joint(j: &JointSpec) -> Result<(), ModelBuildError> {
    let bad = |reason: String| {
        Err(ModelBuildError::InvalidJoint {
            joint: j.name.clone(),
            reason,
        })
    };
    let o = &j.origin;
    if !o.r.iter().chain(o.t.iter()).all(|x| x.is_finite()) {
        return bad(format!("origin is not finite (offset {})", vec3(&o.t)));
    }
    if o.t.norm() > MAX_OFFSET {
        return bad(format!(
            "origin offset {} is farther than {} m (MAX_OFFSET) from the parent link frame",
            vec3(&o.t),
            num(MAX_OFFSET)
        ));
    }
    if j.kind != JointSpecKind::Fixed {
        let n = j.axis.norm();
        if !n.is_finite() || n < 1e-12 {
            return bad(format!("axis {} is zero or not finite", vec3(&j.axis)));
        }
        if j.kind != JointSpecKind::Continuous && j.limits.lower > j.limits.upper {
            return bad(format!(
                "lower limit {} > upper limit {}",
                j.limits.lower, j.limits.upper
            ));
        }
    }
    if let Some(v) = j.locked_at.filter(|v| !v.is_finite()) {
        return bad(format!("locked at {v}, which is not finite"));
    }
    check_armature(&j.name, j.armature)?;
    if j.kind == JointSpecKind::Fixed && j.armature != 0.0 {
        return bad(format!(
            "armature {} on a fixed joint (it has no motion to resist)",
            num(j.armature)
        ));
    }
    Ok(())
}

/// An armature is finite and ≥ 0.
pub(in crate::model) fn check_armature(joint: &str, armature: f64) -> Result<(), ModelBuildError> {
    if armature.is_finite() && armature >= 0.0 {
        Ok(())
    } else {
        Err(ModelBuildError::InvalidArmature {
            joint: joint.to_string(),
            value: armature,
        })
    }
}

/// How a finite, bounded link inertia fails to be physically consistent.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Inconsistency {
    /// Rotational inertia with a negative eigenvalue.
    NotPositive([f64; 3]),
    /// Principal moments violating the triangle inequality.
    Triangle([f64; 3]),
    /// Zero mass with a non-zero rotational inertia.
    RotationWithoutMass,
}

impl std::fmt::Display for Inconsistency {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Inconsistency::NotPositive([a, b, c]) => write!(
                f,
                "inertia tensor is not positive definite (eigenvalues {a:.3e}, {b:.3e}, {c:.3e})"
            ),
            Inconsistency::Triangle([a, b, c]) => write!(
                f,
                "principal moments {a:.3e}, {b:.3e}, {c:.3e} violate the triangle inequality"
            ),
            Inconsistency::RotationWithoutMass => {
                write!(f, "zero mass with a non-zero rotational inertia")
            }
        }
    }
}

/// Checks a link inertia: an error if it is not finite, has a negative mass or one above
/// [`MAX_LINK_MASS`], a centre of mass farther than [`MAX_OFFSET`] from the link frame, an
/// entry above [`MAX_LINK_INERTIA`] or an asymmetric tensor; `Some` inconsistency if the
/// rotational inertia is not positive semi-definite, violates the triangle inequality, or is
/// non-zero without mass; `None` if it is physical.
pub(super) fn check_inertia(
    link: &str,
    i: &Inertia,
) -> Result<Option<Inconsistency>, ModelBuildError> {
    let bad = |reason: String| {
        Err(ModelBuildError::InvalidInertia {
            link: link.to_string(),
            reason,
        })
    };
    if !i.mass.is_finite() || i.mass < 0.0 {
        return bad(format!("mass {} is negative or not finite", num(i.mass)));
    }
    if !i.com.iter().chain(i.inertia.iter()).all(|x| x.is_finite()) {
        return bad("centre of mass or inertia tensor is not finite".into());
    }
    if i.mass > MAX_LINK_MASS {
        return bad(format!(
            "mass {} kg is above the bound of {} kg (MAX_LINK_MASS)",
            num(i.mass),
            num(MAX_LINK_MASS)
        ));
    }
    if i.com.norm() > MAX_OFFSET {
        return bad(format!(
            "centre of mass {} is farther than {} m (MAX_OFFSET) from the link frame",
            vec3(&i.com),
            num(MAX_OFFSET)
        ));
    }
    let m: Matrix3<f64> = i.inertia;
    let largest = m.abs().max();
    if largest > MAX_LINK_INERTIA {
        return bad(format!(
            "inertia tensor entry of magnitude {} kg m² is above the bound of {} kg m² (MAX_LINK_INERTIA)",
            num(largest),
            num(MAX_LINK_INERTIA)
        ));
    }
    let scale = largest.max(1e-300);
    if (m - m.transpose()).abs().max() > 1e-9 * scale {
        return bad("inertia tensor is not symmetric".into());
    }
    if i.mass == 0.0 {
        return Ok((largest > 0.0).then_some(Inconsistency::RotationWithoutMass));
    }
    let eig = SymmetricEigen::new(m).eigenvalues;
    let (a, b, c) = (eig[0], eig[1], eig[2]);
    let tol = 1e-12 * scale;
    if eig.iter().any(|&e| e < -tol) {
        return Ok(Some(Inconsistency::NotPositive([a, b, c])));
    }
    if a + b < c - tol || a + c < b - tol || b + c < a - tol {
        return Ok(Some(Inconsistency::Triangle([a, b, c])));
    }
    Ok(None)
}

/// `x` for a message: plain when moderate, in exponent form when huge or tiny (`1e308`, not 309
/// digits).
pub(in crate::model) fn num(x: f64) -> String {
    if x != 0.0 && x.is_finite() && !(1e-4..1e6).contains(&x.abs()) {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}

/// A vector for a message: `(x, y, z)` with [`num`] entries.
fn vec3(v: &Vector3<f64>) -> String {
    format!("({}, {}, {})", num(v.x), num(v.y), num(v.z))
}
