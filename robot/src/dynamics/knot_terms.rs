//! What the dynamics computes into a knot's [`RobotData`] besides q̈: tracked frames,
//! gravity terms, the interaction wrench and obstacle distances.

use super::{RobotData, RobotDynamics};
use crate::error::input_error;
use crate::interaction;
use nalgebra::Vector3;
use tompc_core::ModelError;
use tompc_multibody::spatial::vec6;
use tompc_multibody::{
    compute_distances, forward_kinematics, frame_jacobian, frame_placement, generalized_gravity,
    rnea_derivatives, Data, FrameWrench, ReferenceFrame,
};

impl RobotDynamics {
    pub(super) fn update_placements(
        &self,
        mb: &Data,
        data: &mut RobotData,
    ) -> Result<(), ModelError> {
        for fk in &mut data.frames {
            fk.placement = frame_placement(&self.model, mb, fk.frame).map_err(input_error)?;
        }
        Ok(())
    }

    pub(super) fn update_jacobians(
        &self,
        mb: &Data,
        data: &mut RobotData,
    ) -> Result<(), ModelError> {
        for fk in &mut data.frames {
            frame_jacobian(
                &self.model,
                mb,
                fk.frame,
                ReferenceFrame::Local,
                &mut fk.jacobian_local,
            )
            .map_err(input_error)?;
        }
        Ok(())
    }

    /// Gravity terms at `q` (overwrites the multibody workspace `mb`).
    pub(super) fn update_gravity(
        &self,
        mb: &mut Data,
        data: &mut RobotData,
        q: &[f64],
        diff: bool,
    ) -> Result<(), ModelError> {
        let Some(gt) = data.gravity.as_mut() else {
            return Ok(());
        };
        let frozen = match self.frozen_dg_dq.read() {
            Ok(slot) => slot.as_ref().map(|m| gt.dg_dq.copy_from(m)).is_some(),
            Err(_) => false,
        };
        if diff && frozen {
            // g(q) still at this knot's q
            generalized_gravity(&self.model, mb, q).map_err(input_error)?;
            gt.g.copy_from(&mb.g);
        } else if diff {
            // ∂τ/∂q of RNEA at q̇ = q̈ = 0 is ∂g/∂q; τ is g(q).
            rnea_derivatives(&self.model, mb, q, &data.zeros, &data.zeros, &[])
                .map_err(input_error)?;
            gt.dg_dq.copy_from(&mb.drnea_dq);
            gt.g.copy_from(&mb.tau);
        } else {
            generalized_gravity(&self.model, mb, q).map_err(input_error)?;
            gt.g.copy_from(&mb.g);
        }
        Ok(())
    }

    /// The wrench of the interaction model at the kinematics in `mb` (computes the force into
    /// `data.interaction`), or `None` without a model.
    pub(super) fn interaction_wrench(
        &self,
        mb: &mut Data,
        data: &mut RobotData,
        q: &[f64],
        v: &[f64],
        diff: bool,
    ) -> Result<Option<FrameWrench>, ModelError> {
        let (Some(im), Some(terms)) = (&self.interaction, data.interaction.as_mut()) else {
            return Ok(None);
        };
        forward_kinematics(&self.model, mb, q).map_err(input_error)?;
        interaction::evaluate(&self.model, mb, im, v, terms, diff)?;
        Ok(Some(FrameWrench {
            frame: im.frame,
            wrench: vec6(&terms.force, &Vector3::zeros()),
            reference: ReferenceFrame::LocalWorldAligned,
        }))
    }

    /// Distances at the kinematics in `mb` into `data.distances` (obstacle poses synced first).
    ///
    /// `reuse`: the knot's last `calc` ran at this state, so its distances stand unless an
    /// obstacle moved since (the distance query is the most expensive part of a knot).
    pub(super) fn update_distances(
        &self,
        mb: &Data,
        data: &mut RobotData,
        reuse: bool,
    ) -> Result<(), ModelError> {
        let (Some(scene), Some(set)) = (&self.collision, data.distances.as_mut()) else {
            return Ok(());
        };
        let mut moved = false;
        {
            let scene = scene.read().map_err(|_| {
                ModelError::MissingData("distance scene (poisoned by a panic)".into())
            })?;
            for (mine, theirs) in set.obstacles.iter_mut().zip(&scene.obstacles) {
                moved |= mine.pose != theirs.pose;
                mine.pose = theirs.pose;
            }
        }
        if reuse && !moved {
            return Ok(());
        }
        compute_distances(&self.model, mb, set).map_err(input_error)
    }
}
