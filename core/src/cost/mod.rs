//! Costs built from residuals: `ℓ(x, u) = Σ_terms weight · a(r(x, u))`, with Gauss-Newton Hessians.

mod activation;
mod evaluation;

pub use activation::Activation;
pub use evaluation::{CostSumData, TermData};

use crate::error::{DimensionError, ModelError};
use faer::MatMut;
use std::any::Any;
use std::marker::PhantomData;

/// Upcasts to [`Any`], so that a [`CostHandle`] can give back its residual with its own type.
/// Implemented for every `'static` type.
pub trait AsAny: Any {
    /// `self` as `&dyn Any`.
    fn as_any(&self) -> &dyn Any;
    /// `self` as `&mut dyn Any`.
    fn as_any_mut(&mut self) -> &mut dyn Any;
}

impl<T: Any> AsAny for T {
    fn as_any(&self) -> &dyn Any {
        self
    }
    fn as_any_mut(&mut self) -> &mut dyn Any {
        self
    }
}

/// A residual `r(x, u) ∈ R^dim` with its Jacobians. `S` is the knot's shared data (the
/// dynamics data), from which a residual may read precomputed kinematics.
///
/// A residual with a time-varying reference (target pose, force, state) says so with its own
/// typed setter (e.g. a placement residual takes an SE(3)); the cost reaches it through the
/// [`CostHandle`] that [`CostSum::add`] returned.
pub trait Residual<S>: AsAny + Send + Sync {
    /// Length of the residual.
    fn dim(&self) -> usize;

    /// Writes `r(x, u)` into `r`. `u` is empty at the terminal knot.
    fn calc(&self, shared: &S, x: &[f64], u: &[f64], r: &mut [f64]) -> Result<(), ModelError>;

    /// Writes `∂r/∂x` (dim × ndx) and `∂r/∂u` (dim × nu). Called after [`Residual::calc`].
    fn calc_diff(
        &self,
        shared: &S,
        x: &[f64],
        u: &[f64],
        rx: MatMut<'_, f64>,
        ru: MatMut<'_, f64>,
    ) -> Result<(), ModelError>;
}

/// One named term of a [`CostSum`]: `weight · activation(residual(x, u))`. Its fields change
/// only through the [`CostSum`]'s checked setters.
pub struct CostTerm<S> {
    name: String,
    residual: Box<dyn Residual<S>>,
    activation: Activation,
    weight: f64,
    active: bool,
}

impl<S> CostTerm<S> {
    /// The name given at [`CostSum::add`] (for reports).
    pub fn name(&self) -> &str {
        &self.name
    }
    /// The residual.
    pub fn residual(&self) -> &dyn Residual<S> {
        self.residual.as_ref()
    }
    /// The activation applied to it.
    pub fn activation(&self) -> &Activation {
        &self.activation
    }
    /// The overall scalar weight.
    pub fn weight(&self) -> f64 {
        self.weight
    }
    /// Inactive terms are skipped (value and derivatives zero).
    pub fn is_active(&self) -> bool {
        self.active
    }
}

/// A typed handle to one term of a [`CostSum`], returned by [`CostSum::add`]: it gives back
/// the residual with its own type (e.g. to set a placement target) without a lookup by name.
pub struct CostHandle<R> {
    index: usize,
    residual: PhantomData<fn() -> R>,
}

impl<R> Clone for CostHandle<R> {
    fn clone(&self) -> Self {
        *self
    }
}
impl<R> Copy for CostHandle<R> {}
impl<R> std::fmt::Debug for CostHandle<R> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "CostHandle({})", self.index)
    }
}

impl<R> CostHandle<R> {
    /// The term's position in [`CostSum::terms`].
    pub fn index(self) -> usize {
        self.index
    }
}

/// A sum of named cost terms. The model half of the split; its workspace is [`CostSumData`].
pub struct CostSum<S> {
    terms: Vec<CostTerm<S>>,
    ndx: usize,
    nu: usize,
}

/// Access through handles (`S: 'static`: the residuals are `Any` trait objects).
impl<S: 'static> CostSum<S> {
    /// The term of `handle`, if it is one of this sum's terms with residual type `R`.
    fn term_of<R: 'static>(&self, handle: CostHandle<R>) -> Result<&CostTerm<S>, ModelError> {
        self.terms
            .get(handle.index)
            .filter(|t| t.residual.as_ref().as_any().is::<R>())
            .ok_or_else(|| wrong_handle::<R>(handle.index))
    }

    fn term_of_mut<R: 'static>(
        &mut self,
        handle: CostHandle<R>,
    ) -> Result<&mut CostTerm<S>, ModelError> {
        self.terms
            .get_mut(handle.index)
            .filter(|t| t.residual.as_ref().as_any().is::<R>())
            .ok_or_else(|| wrong_handle::<R>(handle.index))
    }

    /// The residual of `handle`, with its type.
    pub fn residual<R: 'static>(&self, handle: CostHandle<R>) -> Result<&R, ModelError> {
        let term = self.term_of(handle)?;
        term.residual
            .as_ref()
            .as_any()
            .downcast_ref::<R>()
            .ok_or_else(|| wrong_handle::<R>(handle.index))
    }

    /// The residual of `handle`, with its type, to change its reference.
    pub fn residual_mut<R: 'static>(
        &mut self,
        handle: CostHandle<R>,
    ) -> Result<&mut R, ModelError> {
        let term = self.term_of_mut(handle)?;
        term.residual
            .as_mut()
            .as_any_mut()
            .downcast_mut::<R>()
            .ok_or_else(|| wrong_handle::<R>(handle.index))
    }

    /// Sets the term's overall weight (finite, ≥ 0).
    pub fn set_weight<R: 'static>(
        &mut self,
        handle: CostHandle<R>,
        weight: f64,
    ) -> Result<(), ModelError> {
        let term = self.term_of_mut(handle)?;
        check_weight(&term.name, weight)?;
        term.weight = weight;
        Ok(())
    }

    /// Switches the term on or off.
    pub fn set_active<R: 'static>(
        &mut self,
        handle: CostHandle<R>,
        active: bool,
    ) -> Result<(), ModelError> {
        self.term_of_mut(handle)?.active = active;
        Ok(())
    }

    /// Replaces the term's activation (checked against the residual like [`CostSum::add`]).
    pub fn set_activation<R: 'static>(
        &mut self,
        handle: CostHandle<R>,
        activation: Activation,
    ) -> Result<(), ModelError> {
        let term = self.term_of_mut(handle)?;
        activation.check(&term.name, term.residual.dim())?;
        term.activation = activation;
        Ok(())
    }

    /// Writes the per-component weights of the term's activation in place (same length,
    /// finite, ≥ 0): no allocation, for weights that change every MPC cycle.
    pub fn set_activation_weights<R: 'static>(
        &mut self,
        handle: CostHandle<R>,
        weights: &[f64],
    ) -> Result<(), ModelError> {
        let term = self.term_of_mut(handle)?;
        let current = match &mut term.activation {
            Activation::Quadratic { weights } => weights,
            Activation::QuadraticBarrier { weights, .. } => weights,
        };
        if current.len() != weights.len() {
            return Err(ModelError::Dimension(DimensionError::new(
                format!("activation weights of cost `{}`", term.name),
                current.len(),
                weights.len(),
            )));
        }
        if let Some(w) = weights.iter().find(|w| !(**w >= 0.0 && w.is_finite())) {
            return Err(ModelError::Invalid {
                what: format!("activation weight of cost `{}`", term.name),
                why: format!("{w} must be finite and ≥ 0"),
            });
        }
        current.copy_from_slice(weights);
        Ok(())
    }
}

fn check_weight(name: &str, weight: f64) -> Result<(), ModelError> {
    if weight >= 0.0 && weight.is_finite() {
        Ok(())
    } else {
        Err(ModelError::Invalid {
            what: format!("weight of cost `{name}`"),
            why: format!("{weight} must be finite and ≥ 0"),
        })
    }
}

fn wrong_handle<R>(index: usize) -> ModelError {
    ModelError::InvalidHandle(format!(
        "term {index} of this cost is not a `{}` (a handle from another cost?)",
        std::any::type_name::<R>()
    ))
}

impl<S: 'static> CostSum<S> {
    /// An empty sum for a knot with tangent dimension `ndx` and control dimension `nu`
    /// (`nu = 0` for a terminal cost).
    pub fn new(ndx: usize, nu: usize) -> Self {
        Self {
            terms: Vec::new(),
            ndx,
            nu,
        }
    }

    /// Adds a term `weight · ½Σ w_i r_i²` (or another activation) and returns its handle.
    /// Checks the activation's size and values and the weight (finite, ≥ 0).
    pub fn add<R: Residual<S> + 'static>(
        &mut self,
        name: impl Into<String>,
        residual: R,
        activation: Activation,
        weight: f64,
    ) -> Result<CostHandle<R>, ModelError> {
        let name = name.into();
        activation.check(&name, residual.dim())?;
        check_weight(&name, weight)?;
        self.terms.push(CostTerm {
            name,
            residual: Box::new(residual),
            activation,
            weight,
            active: true,
        });
        Ok(CostHandle {
            index: self.terms.len() - 1,
            residual: PhantomData,
        })
    }

    /// Builder-style [`CostSum::add`] with a quadratic activation of unit weights.
    pub fn with(
        mut self,
        name: impl Into<String>,
        residual: impl Residual<S> + 'static,
        weight: f64,
    ) -> Result<Self, ModelError> {
        let dim = residual.dim();
        self.add(name, residual, Activation::unit(dim), weight)?;
        Ok(self)
    }

    /// The terms, in evaluation order.
    pub fn terms(&self) -> &[CostTerm<S>] {
        &self.terms
    }

    /// Tangent dimension of the state.
    pub fn ndx(&self) -> usize {
        self.ndx
    }

    /// Control dimension (0 for terminal costs).
    pub fn nu(&self) -> usize {
        self.nu
    }
}
