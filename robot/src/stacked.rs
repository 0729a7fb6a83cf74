//! [`StackedResidual`]: several residuals evaluated as one (one cost term instead of many, so
//! the cost sum forms one Gauss-Newton product per knot instead of one per term).

use faer::reborrow::ReborrowMut;
use faer::MatMut;
use tompc_core::{DimensionError, ModelError, Residual};

/// The concatenation `r = (r₁, r₂, …)` of residuals over the same knot data `S`. With an
/// `Activation::Quadratic` whose weights repeat each part's weight over its rows, the term
/// equals the sum of the separate terms.
pub struct StackedResidual<S> {
    parts: Vec<Box<dyn Residual<S>>>,
    dim: usize,
}

impl<S> Default for StackedResidual<S> {
    fn default() -> Self {
        Self {
            parts: Vec::new(),
            dim: 0,
        }
    }
}

impl<S: 'static> StackedResidual<S> {
    /// An empty stack.
    pub fn new() -> Self {
        Self::default()
    }

    /// Appends a residual (its rows follow the previous ones).
    pub fn with(mut self, residual: impl Residual<S> + 'static) -> Self {
        self.dim += residual.dim();
        self.parts.push(Box::new(residual));
        self
    }

    /// Number of parts.
    pub fn len(&self) -> usize {
        self.parts.len()
    }

    /// True if there is no part.
    pub fn is_empty(&self) -> bool {
        self.parts.is_empty()
    }

    /// Mutable access to part `i` (e.g. to set its reference).
    pub fn part_mut(&mut self, i: usize) -> Option<&mut (dyn Residual<S> + 'static)> {
        self.parts.get_mut(i).map(|b| b.as_mut())
    }
}

impl<S: 'static> Residual<S> for StackedResidual<S> {
    fn dim(&self) -> usize {
        self.dim
    }

    fn calc(&self, shared: &S, x: &[f64], u: &[f64], r: &mut [f64]) -> Result<(), ModelError> {
        if r.len() != self.dim {
            return Err(ModelError::Dimension(DimensionError::new(
                "stacked residual",
                self.dim,
                r.len(),
            )));
        }
        let mut off = 0;
        for p in &self.parts {
            let m = p.dim();
            p.calc(shared, x, u, &mut r[off..off + m])?;
            off += m;
        }
        Ok(())
    }

    fn calc_diff(
        &self,
        shared: &S,
        x: &[f64],
        u: &[f64],
        mut rx: MatMut<'_, f64>,
        mut ru: MatMut<'_, f64>,
    ) -> Result<(), ModelError> {
        let mut off = 0;
        for p in &self.parts {
            let m = p.dim();
            p.calc_diff(
                shared,
                x,
                u,
                rx.rb_mut().subrows_mut(off, m),
                ru.rb_mut().subrows_mut(off, m),
            )?;
            off += m;
        }
        Ok(())
    }
}
