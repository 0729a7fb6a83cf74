//! Costs built from residuals: `ℓ(x, u) = Σ_terms weight · a(r(x, u))`, with Gauss-Newton Hessians.

use crate::error::ModelError;
use crate::linalg::dot;
use crate::quadratic::QuadraticModel;
use faer::{Mat, MatMut};
use serde::{Deserialize, Serialize};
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

    fn check(&self, name: &str, dim: usize) -> Result<(), ModelError> {
        let bad = |what: &str, got: usize| ModelError::Dimension {
            what: format!("activation {what} of cost `{name}`"),
            expected: dim,
            got,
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
    fn eval(&self, r: &[f64], mut grad: Option<(&mut [f64], &mut [f64])>) -> f64 {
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
            return Err(ModelError::Dimension {
                what: format!("activation weights of cost `{}`", term.name),
                expected: current.len(),
                got: weights.len(),
            });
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

/// Workspace of one term: residual, its Jacobians and activation derivatives.
#[derive(Debug, Clone)]
pub struct TermData {
    /// Last residual value.
    pub r: Vec<f64>,
    /// Last `∂r/∂x`.
    pub rx: Mat<f64>,
    /// Last `∂r/∂u`.
    pub ru: Mat<f64>,
    /// Last term value (weight included).
    pub value: f64,
    ar: Vec<f64>,
    arr: Vec<f64>,
    /// Row span `[a, b)` of the nonzero entries of each column of `rx`, then of `ru`.
    spans: Vec<(usize, usize)>,
}

/// Workspace of a [`CostSum`] at one knot.
#[derive(Debug, Clone)]
pub struct CostSumData {
    /// One entry per term, in the order of [`CostSum::terms`].
    pub terms: Vec<TermData>,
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

    /// Creates the workspace, once per knot.
    pub fn create_data(&self) -> CostSumData {
        CostSumData {
            terms: self
                .terms
                .iter()
                .map(|t| {
                    let m = t.residual.dim();
                    TermData {
                        r: vec![0.0; m],
                        rx: Mat::zeros(m, self.ndx),
                        ru: Mat::zeros(m, self.nu),
                        value: 0.0,
                        ar: vec![0.0; m],
                        arr: vec![0.0; m],
                        spans: vec![(0, 0); self.ndx + self.nu],
                    }
                })
                .collect(),
        }
    }

    fn check_data(&self, data: &CostSumData) -> Result<(), ModelError> {
        if data.terms.len() == self.terms.len() {
            Ok(())
        } else {
            Err(ModelError::MissingData(format!(
                "workspace for {} of the cost's {} terms: terms were added after the problem \
                 was built; rebuild it (Problem::into_parts, Problem::new)",
                self.terms.len() - data.terms.len().min(self.terms.len()),
                self.terms.len()
            )))
        }
    }

    /// Evaluates the total cost at `(x, u)`.
    pub fn calc(
        &self,
        data: &mut CostSumData,
        shared: &S,
        x: &[f64],
        u: &[f64],
    ) -> Result<f64, ModelError> {
        self.check_data(data)?;
        let mut total = 0.0;
        for (t, d) in self.terms.iter().zip(data.terms.iter_mut()) {
            d.value = 0.0;
            if !t.active {
                continue;
            }
            t.residual.calc(shared, x, u, &mut d.r)?;
            d.value = t.weight * t.activation.eval(&d.r, None);
            total += d.value;
        }
        Ok(total)
    }

    /// Adds the gradient and Gauss-Newton Hessian of the cost at `(x, u)` into `model` (the
    /// caller zeroes it first). Called after [`CostSum::calc`].
    pub fn calc_diff(
        &self,
        data: &mut CostSumData,
        shared: &S,
        x: &[f64],
        u: &[f64],
        model: &mut QuadraticModel,
    ) -> Result<(), ModelError> {
        self.check_data(data)?;
        let QuadraticModel {
            lx,
            lu,
            lxx,
            lux,
            luu,
        } = model;
        for (t, d) in self.terms.iter().zip(data.terms.iter_mut()) {
            if !t.active {
                continue;
            }
            t.residual
                .calc_diff(shared, x, u, d.rx.as_mut(), d.ru.as_mut())?;
            t.activation
                .eval(&d.r, Some((&mut d.ar[..], &mut d.arr[..])));
            // Gauss-Newton products column pair by column pair of the Jacobians, each dot
            // product restricted to the rows where both columns can be nonzero: residual
            // Jacobians are mostly structurally zero (no u-columns for state residuals, no
            // q̇-columns for kinematic ones, one entry per row for joint/control
            // regularisation), so the dense rxᵀ·W·rx products would mostly multiply zeros.
            // The Hessian blocks come out exactly symmetric.
            let w = t.weight;
            for v in d.ar.iter_mut().chain(d.arr.iter_mut()) {
                *v *= w;
            }
            let (xs, us) = d.spans.split_at_mut(self.ndx);
            for (j, sp) in xs.iter_mut().enumerate() {
                *sp = nonzero_span(d.rx.col_as_slice(j));
            }
            for (j, sp) in us.iter_mut().enumerate() {
                *sp = nonzero_span(d.ru.col_as_slice(j));
            }
            let (g, h) = (&d.ar[..], &d.arr[..]);
            for (j, &(a, b)) in xs.iter().enumerate() {
                if a < b {
                    lx[j] += dot(&d.rx.col_as_slice(j)[a..b], &g[a..b]);
                }
            }
            for (j, &(a, b)) in us.iter().enumerate() {
                if a < b {
                    lu[j] += dot(&d.ru.col_as_slice(j)[a..b], &g[a..b]);
                }
            }
            for (k, &sk) in xs.iter().enumerate() {
                if sk.0 >= sk.1 {
                    continue;
                }
                let ck = d.rx.col_as_slice(k);
                for (j, &sj) in xs.iter().enumerate().skip(k) {
                    if let Some(s) = weighted_dot(&d.rx, j, sj, h, ck, sk) {
                        lxx[(j, k)] += s;
                        if j != k {
                            lxx[(k, j)] += s;
                        }
                    }
                }
                for (j, &sj) in us.iter().enumerate() {
                    if let Some(s) = weighted_dot(&d.ru, j, sj, h, ck, sk) {
                        lux[(j, k)] += s;
                    }
                }
            }
            for (k, &sk) in us.iter().enumerate() {
                if sk.0 >= sk.1 {
                    continue;
                }
                let ck = d.ru.col_as_slice(k);
                for (j, &sj) in us.iter().enumerate().skip(k) {
                    if let Some(s) = weighted_dot(&d.ru, j, sj, h, ck, sk) {
                        luu[(j, k)] += s;
                        if j != k {
                            luu[(k, j)] += s;
                        }
                    }
                }
            }
        }
        Ok(())
    }
}

/// Half-open range of the entries of `col` that are not zero (`(n, n)` for an all-zero column;
/// NaN counts as nonzero).
#[inline]
fn nonzero_span(col: &[f64]) -> (usize, usize) {
    let Some(a) = col.iter().position(|v| *v != 0.0) else {
        return (col.len(), col.len());
    };
    let b = col.iter().rposition(|v| *v != 0.0).map_or(a, |b| b + 1);
    (a, b)
}

/// `Σ_i m[i, j] · (h[i] · ck[i])` over the overlap of the spans `sj` (of column j of `m`) and
/// `sk` (of `ck`), or `None` if they do not overlap.
#[inline]
fn weighted_dot(
    m: &Mat<f64>,
    j: usize,
    sj: (usize, usize),
    h: &[f64],
    ck: &[f64],
    sk: (usize, usize),
) -> Option<f64> {
    let (a, b) = (sj.0.max(sk.0), sj.1.min(sk.1));
    if a >= b {
        return None;
    }
    let cj = m.col_as_slice(j);
    Some(
        cj[a..b]
            .iter()
            .zip(&h[a..b])
            .zip(&ck[a..b])
            .map(|((x, hi), y)| x * (hi * y))
            .sum(),
    )
}
