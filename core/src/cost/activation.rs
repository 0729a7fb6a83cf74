//! Activations: how a residual becomes a scalar, with its derivatives.

use crate::error::{DimensionError, ModelError};
use serde::{Deserialize, Serialize};

/// How a residual is turned into a scalar. All activations have a diagonal Hessian in `r`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Activation {
    /// `½ Σ w_i r_i²`.
    Quadratic {
        /// Per-component weights (length = residual dimension).
        weights: Vec<f64>,
    },
    /// `½ Σ w_i (max(0, lb_i − r_i)² + max(0, r_i − ub_i)²)`: zero inside `[lb, ub]`.
    QuadraticBarrier {
        /// Lower bounds (may be −∞).
        lower: Vec<f64>,
        /// Upper bounds (may be +∞).
        upper: Vec<f64>,
        /// Per-component weights.
        weights: Vec<f64>,
    },
}

impl Activation {
    /// `½‖r‖²` with unit weights.
    pub fn unit(dim: usize) -> Self {
        Activation::Quadratic {
            weights: vec![1.0; dim],
        }
    }

    /// Length the activation expects.
    pub fn dim(&self) -> usize {
        match self {
            Activation::Quadratic { weights } => weights.len(),
            Activation::QuadraticBarrier { weights, .. } => weights.len(),
        }
    }

    pub(super) fn check(&self, name: &str, dim: usize) -> Result<(), ModelError> {
        let bad = |what: &str, got: usize| {
            ModelError::Dimension(DimensionError::new(
                format!("activation {what} of cost `{name}`"),
                dim,
                got,
            ))
        };
        match self {
            Activation::Quadratic { weights } if weights.len() != dim => {
                Err(bad("weights", weights.len()))
            }
            Activation::QuadraticBarrier {
                lower,
                upper,
                weights,
            } => {
                for (what, v) in [("lower", lower), ("upper", upper), ("weights", weights)] {
                    if v.len() != dim {
                        return Err(bad(what, v.len()));
                    }
                }
                Ok(())
            }
            _ => Ok(()),
        }
    }

    /// Value of the activation at `r`; fills `ar = ∂a/∂r` and `arr = diag ∂²a/∂r²` when asked.
    pub(super) fn eval(&self, r: &[f64], mut grad: Option<(&mut [f64], &mut [f64])>) -> f64 {
        let mut value = 0.0;
        match self {
            Activation::Quadratic { weights } => {
                for (i, (&ri, &w)) in r.iter().zip(weights).enumerate() {
                    value += 0.5 * w * ri * ri;
                    if let Some((ar, arr)) = grad.as_mut() {
                        ar[i] = w * ri;
                        arr[i] = w;
                    }
                }
            }
            Activation::QuadraticBarrier {
                lower,
                upper,
                weights,
            } => {
                for i in 0..r.len() {
                    let e = if r[i] < lower[i] {
                        r[i] - lower[i]
                    } else if r[i] > upper[i] {
                        r[i] - upper[i]
                    } else {
                        0.0
                    };
                    value += 0.5 * weights[i] * e * e;
                    if let Some((ar, arr)) = grad.as_mut() {
                        ar[i] = weights[i] * e;
                        arr[i] = if e != 0.0 { weights[i] } else { 0.0 };
                    }
                }
            }
        }
        value
    }
}
