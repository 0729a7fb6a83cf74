//! Costs built from residuals: `ℓ(x, u) = Σ_terms weight · a(r(x, u))`, with Gauss-Newton Hessians.

use crate::error::ModelError;
use faer::reborrow::ReborrowMut;
use faer::{Mat, MatMut};
use serde::{Deserialize, Serialize};

/// A residual `r(x, u) ∈ R^dim` with its Jacobians. `S` is the knot's shared data (the
/// dynamics data), from which a residual may read precomputed kinematics.
pub trait Residual<S>: Send + Sync {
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

    /// Replaces the residual's reference (target state, pose, force...) in place, for
    /// time-varying tasks. The default reports that the residual has none.
    fn set_reference(&mut self, _reference: &[f64]) -> Result<(), ModelError> {
        Err(ModelError::NoReference)
    }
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

/// One named term of a [`CostSum`]: `weight · activation(residual(x, u))`.
pub struct CostTerm<S> {
    /// Name used to find and switch the term.
    pub name: String,
    /// The residual.
    pub residual: Box<dyn Residual<S>>,
    /// The activation applied to it.
    pub activation: Activation,
    /// Overall scalar weight.
    pub weight: f64,
    /// Inactive terms are skipped (value and derivatives zero).
    pub active: bool,
}

/// A sum of named cost terms. The model half of the split; its workspace is [`CostSumData`].
pub struct CostSum<S> {
    terms: Vec<CostTerm<S>>,
    ndx: usize,
    nu: usize,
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
    /// `rx` row-major (dim × ndx): row i of `rx` contiguous.
    rx_rows: Vec<f64>,
    /// `ru` row-major (dim × nu).
    ru_rows: Vec<f64>,
}

/// Workspace of a [`CostSum`] at one knot.
#[derive(Debug, Clone)]
pub struct CostSumData {
    /// One entry per term, in the order of [`CostSum::terms`].
    pub terms: Vec<TermData>,
}

impl<S> CostSum<S> {
    /// An empty sum for a knot with tangent dimension `ndx` and control dimension `nu`
    /// (`nu = 0` for a terminal cost).
    pub fn new(ndx: usize, nu: usize) -> Self {
        Self {
            terms: Vec::new(),
            ndx,
            nu,
        }
    }

    /// Adds a term `weight · ½Σ w_i r_i²` (or another activation). Checks the activation size.
    pub fn add(
        &mut self,
        name: impl Into<String>,
        residual: impl Residual<S> + 'static,
        activation: Activation,
        weight: f64,
    ) -> Result<&mut Self, ModelError> {
        let name = name.into();
        activation.check(&name, residual.dim())?;
        if !weight.is_finite() {
            return Err(ModelError::NonFinite(format!("weight of cost `{name}`")));
        }
        self.terms.push(CostTerm {
            name,
            residual: Box::new(residual),
            activation,
            weight,
            active: true,
        });
        Ok(self)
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

    /// Mutable access to a term by name (to change its weight, reference or switch it).
    pub fn term_mut(&mut self, name: &str) -> Option<&mut CostTerm<S>> {
        self.terms.iter_mut().find(|t| t.name == name)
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
                        rx_rows: vec![0.0; m * self.ndx],
                        ru_rows: vec![0.0; m * self.nu],
                    }
                })
                .collect(),
        }
    }

    fn check_data(&self, data: &CostSumData) -> Result<(), ModelError> {
        if data.terms.len() == self.terms.len() {
            Ok(())
        } else {
            Err(ModelError::Other(format!(
                "the cost has {} terms but its workspace {}: terms were added after the problem \
                 was built; rebuild it (Problem::into_parts, Problem::new)",
                self.terms.len(),
                data.terms.len()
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

    /// Adds the gradient and Gauss-Newton Hessian of the cost at `(x, u)` into `lx, lu, lxx,
    /// lux, luu` (the caller zeroes them first). Called after [`CostSum::calc`].
    #[allow(clippy::too_many_arguments)]
    pub fn calc_diff(
        &self,
        data: &mut CostSumData,
        shared: &S,
        x: &[f64],
        u: &[f64],
        lx: &mut [f64],
        lu: &mut [f64],
        mut lxx: MatMut<'_, f64>,
        mut lux: MatMut<'_, f64>,
        mut luu: MatMut<'_, f64>,
    ) -> Result<(), ModelError> {
        self.check_data(data)?;
        for (t, d) in self.terms.iter().zip(data.terms.iter_mut()) {
            if !t.active {
                continue;
            }
            t.residual
                .calc_diff(shared, x, u, d.rx.as_mut(), d.ru.as_mut())?;
            t.activation
                .eval(&d.r, Some((&mut d.ar[..], &mut d.arr[..])));
            // Gauss-Newton products row by row of the Jacobians, each row restricted to the
            // span of its nonzero entries: residual Jacobians are mostly structurally zero
            // (no u-columns for state residuals, no q̇-columns for kinematic ones, one entry
            // per row for joint/control regularisation), so the dense rxᵀ·W·rx products would
            // mostly multiply zeros. Same products as the dense form, summed in another order.
            to_row_major(&d.rx, &mut d.rx_rows);
            to_row_major(&d.ru, &mut d.ru_rows);
            let (ndx, nu) = (self.ndx, self.nu);
            let w = t.weight;
            for i in 0..d.r.len() {
                let (g, h) = (w * d.ar[i], w * d.arr[i]);
                let rxi = &d.rx_rows[i * ndx..(i + 1) * ndx];
                let rui = &d.ru_rows[i * nu..(i + 1) * nu];
                let (xa, xb) = nonzero_span(rxi);
                let (ua, ub) = nonzero_span(rui);
                for j in xa..xb {
                    lx[j] += rxi[j] * g;
                }
                for j in ua..ub {
                    lu[j] += rui[j] * g;
                }
                if h == 0.0 {
                    // a zero curvature row adds nothing to the Hessians (a non-finite entry
                    // of the row reaches lx or lu above, and is reported from there)
                    continue;
                }
                for k in xa..xb {
                    let hk = h * rxi[k];
                    add_scaled(&mut lxx, k, &rxi[xa..xb], xa, hk);
                    if ub > ua {
                        add_scaled(&mut lux, k, &rui[ua..ub], ua, hk);
                    }
                }
                for k in ua..ub {
                    let hk = h * rui[k];
                    add_scaled(&mut luu, k, &rui[ua..ub], ua, hk);
                }
            }
        }
        Ok(())
    }
}

/// Copies the column-major `m` into `rows` (row-major, same shape).
fn to_row_major(m: &Mat<f64>, rows: &mut [f64]) {
    let n = m.ncols();
    for j in 0..n {
        for (i, v) in m.col_as_slice(j).iter().enumerate() {
            rows[i * n + j] = *v;
        }
    }
}

/// Half-open range of the entries of `row` that are not zero (`(n, n)` for an all-zero row;
/// NaN counts as nonzero).
#[inline]
fn nonzero_span(row: &[f64]) -> (usize, usize) {
    let Some(a) = row.iter().position(|v| *v != 0.0) else {
        return (row.len(), row.len());
    };
    let b = row.iter().rposition(|v| *v != 0.0).map_or(a, |b| b + 1);
    (a, b)
}

/// `m[row0 + j, col] += alpha · x[j]` for the entries of `x`.
#[inline]
fn add_scaled(m: &mut MatMut<'_, f64>, col: usize, x: &[f64], row0: usize, alpha: f64) {
    let mut c = m.rb_mut().col_mut(col);
    match c.rb_mut().try_as_col_major_mut() {
        Some(c) => {
            for (o, v) in c.as_slice_mut()[row0..row0 + x.len()].iter_mut().zip(x) {
                *o += v * alpha;
            }
        }
        None => {
            for (j, v) in x.iter().enumerate() {
                c[row0 + j] += v * alpha;
            }
        }
    }
}
