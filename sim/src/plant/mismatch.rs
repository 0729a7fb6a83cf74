//! How the plant's model differs from the controller's: scaled body inertias and the per-joint
//! lists of the mismatch config.

use crate::error::SimError;
use tompc_multibody::{DimensionError, Model};

/// Copy of `model` whose moving bodies have their mass, first moment and rotational inertia
/// scaled (the centre of mass stays put: the same geometry made of a denser material), so
/// `g(q)` and `M(q)` of body `i` scale by `mass_scale[i]`. `mass_scale` has one entry per
/// joint of the model (each joint carries one body), a single entry for all, or none (an
/// unchanged copy). The plant runs on this copy while the controller keeps the nominal model.
pub fn perturbed_model(model: &Model, mass_scale: &[f64]) -> Result<Model, SimError> {
    let scale = expand("mismatch.mass_scale", mass_scale, model.joints().len(), 1.0)?;
    let mut out = model.clone();
    for (i, &s) in scale.iter().enumerate() {
        if !(s.is_finite() && s > 0.0) {
            return Err(SimError::InvalidConfig {
                name: format!("mismatch.mass_scale[{i}]"),
                why: format!("{s} must be finite and > 0"),
            });
        }
        out.scale_body_inertia(i, s)
            .map_err(|source| SimError::Model {
                name: format!("mismatch.mass_scale[{i}]"),
                source,
            })?;
    }
    Ok(out)
}

/// A per-joint list from a config: empty = `default` everywhere, one value = that value
/// everywhere, otherwise exactly `n` values.
pub(super) fn expand(
    what: &'static str,
    values: &[f64],
    n: usize,
    default: f64,
) -> Result<Vec<f64>, SimError> {
    match values.len() {
        0 => Ok(vec![default; n]),
        1 => Ok(vec![values[0]; n]),
        len if len == n => Ok(values.to_vec()),
        len => Err(DimensionError::new(
            format!("{what} (no value, one value, or one per joint)"),
            n,
            len,
        )
        .into()),
    }
}
