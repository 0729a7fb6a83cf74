//! Builders for constraints a robot's description implies or a task commonly asks:
//! the URDF's joint limits as state and control bounds, and a half-space on a frame's
//! position linearised about a plan. Both give what `tompc_core::state_and_control_bounds`
//! and `tompc_core::stack_boxes` combine into one constraint per knot.

use crate::RobotError;
use faer::Mat;
use nalgebra::{DMatrix, Vector3};
use std::sync::Arc;
use tompc_core::{Bound, KnotConstraint, RowLinearization};
use tompc_core::{BoxSet, ProblemError, Trajectory};
use tompc_multibody::{compute_frame_jacobian, Data, Model, ReferenceFrame};

/// Which of the URDF's limits become bounds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LimitKinds {
    /// Joint positions (state entries q).
    pub position: bool,
    /// Joint speeds (state entries q̇).
    pub velocity: bool,
    /// Joint efforts (the controls τ).
    pub effort: bool,
}

impl LimitKinds {
    /// Every kind.
    pub const ALL: LimitKinds = LimitKinds {
        position: true,
        velocity: true,
        effort: true,
    };
}

/// The model's joint limits as (state bounds on x = (q, q̇), control bounds on u = τ); a limit
/// the URDF leaves open (±∞) gives no bound. Needs one configuration entry per joint speed
/// (nq = nv, revolute and prismatic joints), as the state x = (q, q̇) of `RobotDynamics`.
pub fn joint_limit_bounds(
    model: &Model,
    kinds: LimitKinds,
) -> Result<(Vec<Bound>, Vec<Bound>), RobotError> {
    let (nq, nv) = (model.nq(), model.nv());
    if nq != nv {
        return Err(RobotError::Invalid {
            name: "model",
            why: format!("joint limits as state bounds need nq = nv (got {nq} and {nv})"),
        });
    }
    let (lower, upper) = (model.lower_limits(), model.upper_limits());
    let (speed, effort) = (model.velocity_limits(), model.effort_limits());
    let mut state = Vec::new();
    let mut control = Vec::new();
    for i in 0..nv {
        if kinds.position && (lower[i].is_finite() || upper[i].is_finite()) {
            state.push(Bound::new(i, lower[i], upper[i]));
        }
        if kinds.velocity && speed[i].is_finite() {
            state.push(Bound::symmetric(nq + i, speed[i]));
        }
        if kinds.effort && effort[i].is_finite() {
            control.push(Bound::symmetric(i, effort[i]));
        }
    }
    Ok((state, control))
}

/// `normalᵀ p_frame(q) ≤ offset`: the frame's origin on one side of a plane (a table, a wall).
#[derive(Debug, Clone, PartialEq)]
pub struct FrameHalfSpace {
    /// The frame's name.
    pub frame: String,
    /// Outward normal of the forbidden side (any length > 0).
    pub normal: [f64; 3],
    /// `normalᵀ p ≤ offset` in world coordinates (metres × |normal|).
    pub offset: f64,
}

/// The half-space as one row per knot, and the [`RowLinearization`] that keeps it the
/// linearisation of the true constraint: `nᵀ J(q̄) q ≤ b − nᵀ p(q̄) + nᵀ J(q̄) q̄` about the
/// current iterate q̄. Returns one constraint per knot (T + 1 entries; knot 0 gets `None`, x₀
/// is given), linearised about `plan`, and the re-lineariser to hand to
/// `Problem::set_row_linearization`: the linearized mode then solves the nonlinear constraint.
/// The half-space row must stay the last row of its knot (stack it after other rows with
/// `tompc_core::stack_boxes`). Rows are in metres, judged in units of `row_scale`.
pub fn frame_half_space(
    model: Arc<Model>,
    half_space: &FrameHalfSpace,
    plan: &Trajectory,
    row_scale: f64,
) -> Result<(Vec<Option<KnotConstraint>>, FrameHalfSpaceRows), RobotError> {
    let invalid = |why: String| RobotError::Invalid {
        name: "frame half-space",
        why,
    };
    let frame = model
        .frame_id(&half_space.frame)
        .ok_or_else(|| invalid(format!("no frame named '{}'", half_space.frame)))?;
    let n = Vector3::from(half_space.normal);
    if !(n.norm() > 0.0 && n.iter().all(|v| v.is_finite()) && half_space.offset.is_finite()) {
        return Err(invalid(
            "need a finite, nonzero normal and a finite offset".into(),
        ));
    }
    if !(row_scale > 0.0 && row_scale.is_finite()) {
        return Err(invalid("row scale must be positive and finite".into()));
    }
    let nx = model.nq() + model.nv();
    if plan.xs.iter().any(|x| x.len() != nx) {
        return Err(invalid(format!("plan states must have {nx} entries")));
    }
    let mut rows = FrameHalfSpaceRows {
        data: Data::new(&model),
        jac: DMatrix::zeros(6, model.nv()),
        model,
        frame,
        normal: n,
        offset: half_space.offset,
    };
    let horizon = plan.horizon();
    let mut out = Vec::with_capacity(horizon + 1);
    out.push(None);
    for t in 1..=horizon {
        let nu = if t < horizon { plan.us[t].len() } else { 0 };
        let set = BoxSet {
            lower: vec![f64::NEG_INFINITY],
            upper: vec![0.0],
        };
        let mut c = KnotConstraint::new(Mat::zeros(1, nx), Mat::zeros(1, nu), Box::new(set))
            .with_row_scale(vec![row_scale]);
        rows.write_row(&plan.xs[t], &mut c)?;
        out.push(Some(c));
    }
    Ok((out, rows))
}

/// Re-linearises a [`FrameHalfSpace`]'s rows (the last row of every knot from 1 on) about
/// each linearisation point; holds its own kinematics workspace (no allocation per call).
pub struct FrameHalfSpaceRows {
    model: Arc<Model>,
    data: Data,
    jac: DMatrix<f64>,
    frame: usize,
    normal: Vector3<f64>,
    offset: f64,
}

impl FrameHalfSpaceRows {
    fn write_row(&mut self, x: &[f64], c: &mut KnotConstraint) -> Result<(), ProblemError> {
        let (nq, nv) = (self.model.nq(), self.model.nv());
        let bad = |why: String| ProblemError::InvalidSetting {
            name: "frame half-space",
            why,
        };
        if x.len() < nq || c.gx.ncols() < nq || c.gx.nrows() == 0 {
            return Err(bad(
                "state or constraint shape does not fit the model".into()
            ));
        }
        let q = &x[..nq];
        let pose = compute_frame_jacobian(
            &self.model,
            &mut self.data,
            q,
            self.frame,
            ReferenceFrame::LocalWorldAligned,
            &mut self.jac,
        )
        .map_err(|e| bad(e.to_string()))?;
        let row = c.gx.nrows() - 1;
        let mut jq = 0.0;
        for j in 0..c.gx.ncols() {
            let g = if j < nv {
                (0..3)
                    .map(|r| self.normal[r] * self.jac[(r, j)])
                    .sum::<f64>()
            } else {
                0.0
            };
            c.gx[(row, j)] = g;
            if j < nq {
                jq += g * q[j];
            }
        }
        for j in 0..c.gu.ncols() {
            c.gu[(row, j)] = 0.0;
        }
        let upper = self.offset - self.normal.dot(&pose.t) + jq;
        let set = c
            .set
            .as_box_mut()
            .ok_or_else(|| bad("the half-space row must be in a box set".into()))?;
        set.lower[row] = f64::NEG_INFINITY;
        set.upper[row] = upper;
        Ok(())
    }
}

impl RowLinearization for FrameHalfSpaceRows {
    fn linearize(
        &mut self,
        t: usize,
        x: &[f64],
        _u: &[f64],
        c: &mut KnotConstraint,
    ) -> Result<bool, ProblemError> {
        if t == 0 {
            return Ok(false);
        }
        self.write_row(x, c)?;
        Ok(true)
    }
}
