//! A cost sum's workspace and its evaluation: values, gradients and Gauss-Newton Hessians.

use super::CostSum;
use crate::error::ModelError;
use crate::linalg::{dot, nonzero_spans};
use crate::quadratic::QuadraticModel;
use faer::Mat;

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
    /// Per row, the columns (of `rx`, then of `ru`) whose span holds it (bit j: column j);
    /// empty if there are more than [`MASK_COLUMNS`] columns.
    row_columns: Vec<u128>,
    /// The overlapping column pairs of `pairs_spans`, column k's pairs together (see
    /// [`ColumnPair`]); empty and `pairs_spans` empty when not cached.
    pairs: Vec<ColumnPair>,
    /// The spans `pairs` was found for: a Jacobian of unchanged sparsity reuses the list.
    pairs_spans: Vec<(usize, usize)>,
    /// `h ∘ c_k` over column k's span, for the current column k of the pair loop.
    weighted: Vec<f64>,
}

/// Columns `k ≤ j` (of `rx`, then `ru`) whose spans overlap on rows `a..b`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct ColumnPair {
    k: u16,
    j: u16,
    a: u16,
    b: u16,
}

/// Most pairs a term keeps (64 KiB); a denser term finds its pairs on every call.
const PAIR_CACHE: usize = 8192;

/// Most columns (`ndx + nu`) the bit sets of [`TermData::row_columns`] hold.
const MASK_COLUMNS: usize = 128;

/// Workspace of a [`CostSum`] at one knot.
#[derive(Debug, Clone)]
pub struct CostSumData {
    /// One entry per term, in the order of [`CostSum::terms`].
    pub terms: Vec<TermData>,
}

impl<S: 'static> CostSum<S> {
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
                        row_columns: if self.ndx + self.nu <= MASK_COLUMNS {
                            vec![0; m]
                        } else {
                            Vec::new()
                        },
                        pairs: Vec::new(),
                        pairs_spans: Vec::new(),
                        weighted: vec![0.0; m],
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
        for (t, d) in self.terms.iter().zip(data.terms.iter_mut()) {
            if !t.active {
                continue;
            }
            t.residual
                .calc_diff(shared, x, u, d.rx.as_mut(), d.ru.as_mut())?;
            t.activation
                .eval(&d.r, Some((&mut d.ar[..], &mut d.arr[..])));
            d.add_gauss_newton(self.ndx, t.weight, model);
        }
        Ok(())
    }
}

// Gauss-Newton products column pair by column pair of the Jacobians, each dot product
// restricted to the rows where both columns can be nonzero: residual Jacobians are mostly
// structurally zero (no u-columns for state residuals, no q̇-columns for kinematic ones, one
// entry per row for joint/control regularisation), so the dense rxᵀ·W·rx products would
// mostly multiply zeros. The Hessian blocks come out exactly symmetric.
impl TermData {
    /// Adds this term's gradient and Gauss-Newton Hessian, with weight `w`, into `model`
    /// (`ndx` columns of `rx`); `ar`, `arr` hold the activation's derivatives.
    fn add_gauss_newton(&mut self, ndx: usize, w: f64, model: &mut QuadraticModel) {
        if w != 1.0 {
            // (a weight of 1 would leave every entry as it is)
            for v in self.ar.iter_mut().chain(self.arr.iter_mut()) {
                *v *= w;
            }
        }
        self.find_spans(ndx);
        let QuadraticModel {
            lx,
            lu,
            lxx,
            lux,
            luu,
        } = model;
        let (xs, us) = self.spans.split_at(ndx);
        let g = &self.ar[..];
        for (j, &(a, b)) in xs.iter().enumerate() {
            if a < b {
                lx[j] += dot(&self.rx.col_as_slice(j)[a..b], &g[a..b]);
            }
        }
        for (j, &(a, b)) in us.iter().enumerate() {
            if a < b {
                lu[j] += dot(&self.ru.col_as_slice(j)[a..b], &g[a..b]);
            }
        }
        if self.row_columns.len() == self.r.len() {
            self.add_hessian_overlapping(ndx, lxx, lux, luu);
        } else {
            self.add_state_hessian(xs, us, lxx, lux);
            self.add_control_hessian(us, luu);
        }
    }

    /// The Hessian blocks of [`TermData::add_state_hessian`] and
    /// [`TermData::add_control_hessian`], the same sums, visiting only the column pairs whose
    /// spans overlap instead of testing every pair: each entry still receives one sum per
    /// term, over the same rows in the same order. The pairs are found through
    /// [`TermData::row_columns`] when the spans change, and kept (a Jacobian's sparsity is
    /// usually the same at every call).
    fn add_hessian_overlapping(
        &mut self,
        ndx: usize,
        lxx: &mut Mat<f64>,
        lux: &mut Mat<f64>,
        luu: &mut Mat<f64>,
    ) {
        if self.pairs_spans != self.spans {
            self.find_pairs();
        }
        let mut current = usize::MAX;
        if !self.pairs_spans.is_empty() {
            for p in 0..self.pairs.len() {
                let pair = self.pairs[p];
                if usize::from(pair.k) != current {
                    current = usize::from(pair.k);
                    self.weigh_column(ndx, current);
                }
                let (j, k) = (usize::from(pair.j), current);
                let s = self.pair_sum(ndx, j, usize::from(pair.a), usize::from(pair.b));
                add_pair_entry(ndx, j, k, s, lxx, lux, luu);
            }
            return;
        }
        // too many pairs to keep: found again at each call
        for k in 0..self.spans.len() {
            let sk = self.spans[k];
            if sk.0 >= sk.1 {
                continue;
            }
            self.weigh_column(ndx, k);
            let mut partners = self.partners(k);
            while partners != 0 {
                let j = partners.trailing_zeros() as usize;
                partners &= partners - 1;
                let sj = self.spans[j];
                let s = self.pair_sum(ndx, j, sj.0.max(sk.0), sj.1.min(sk.1));
                add_pair_entry(ndx, j, k, s, lxx, lux, luu);
            }
        }
    }

    /// Fills [`TermData::row_columns`] from the spans and lists the overlapping pairs in
    /// [`TermData::pairs`] (cached unless there are more than [`PAIR_CACHE`]).
    fn find_pairs(&mut self) {
        self.row_columns.fill(0);
        for (j, &(a, b)) in self.spans.iter().enumerate() {
            for m in &mut self.row_columns[a..b.max(a)] {
                *m |= 1u128 << j;
            }
        }
        self.pairs.clear();
        self.pairs_spans.clear();
        let fits = self.r.len() <= usize::from(u16::MAX);
        for k in 0..self.spans.len() {
            let sk = self.spans[k];
            if sk.0 >= sk.1 || !fits {
                continue;
            }
            let mut partners = self.partners(k);
            while partners != 0 {
                let j = partners.trailing_zeros() as usize;
                partners &= partners - 1;
                let sj = self.spans[j];
                // (indices below 128 columns and 65 535 rows: the casts are exact)
                self.pairs.push(ColumnPair {
                    k: k as u16,
                    j: j as u16,
                    a: sj.0.max(sk.0) as u16,
                    b: sj.1.min(sk.1) as u16,
                });
            }
            if self.pairs.len() > PAIR_CACHE {
                self.pairs.clear();
                return;
            }
        }
        if fits {
            self.pairs_spans.extend_from_slice(&self.spans);
        }
    }

    /// The columns j ≥ k whose span meets column k's (bit j), from `row_columns`.
    fn partners(&self, k: usize) -> u128 {
        let sk = self.spans[k];
        self.row_columns[sk.0..sk.1]
            .iter()
            .fold(0u128, |acc, m| acc | m)
            >> k
            << k
    }

    /// Column `k` (of `rx`, then `ru`) as a slice.
    fn column(&self, ndx: usize, k: usize) -> &[f64] {
        if k < ndx {
            self.rx.col_as_slice(k)
        } else {
            self.ru.col_as_slice(k - ndx)
        }
    }

    /// `weighted[i] = h_i · c_k[i]` over column k's span.
    fn weigh_column(&mut self, ndx: usize, k: usize) {
        let (a, b) = self.spans[k];
        let ck = if k < ndx {
            self.rx.col_as_slice(k)
        } else {
            self.ru.col_as_slice(k - ndx)
        };
        for ((w, h), c) in self.weighted[a..b]
            .iter_mut()
            .zip(&self.arr[a..b])
            .zip(&ck[a..b])
        {
            *w = h * c;
        }
    }

    /// `Σ_{a ≤ i < b} c_j[i] · (h_i · c_k[i])` for the column k last weighed.
    #[inline]
    fn pair_sum(&self, ndx: usize, j: usize, a: usize, b: usize) -> f64 {
        self.column(ndx, j)[a..b]
            .iter()
            .zip(&self.weighted[a..b])
            .map(|(x, w)| x * w)
            .sum()
    }

    /// The nonzero row span of every column of `rx` (the first `ndx` spans), then of `ru`.
    fn find_spans(&mut self, ndx: usize) {
        let (xs, us) = self.spans.split_at_mut(ndx);
        nonzero_spans(self.rx.as_ref(), xs);
        nonzero_spans(self.ru.as_ref(), us);
    }

    /// The blocks of the Hessian against the state columns: `lxx` (both halves) and `lux`.
    fn add_state_hessian(
        &self,
        xs: &[(usize, usize)],
        us: &[(usize, usize)],
        lxx: &mut Mat<f64>,
        lux: &mut Mat<f64>,
    ) {
        let h = &self.arr[..];
        for (k, &sk) in xs.iter().enumerate() {
            if sk.0 >= sk.1 {
                continue;
            }
            let ck = self.rx.col_as_slice(k);
            for (j, &sj) in xs.iter().enumerate().skip(k) {
                if let Some(s) = weighted_dot(&self.rx, j, sj, h, ck, sk) {
                    lxx[(j, k)] += s;
                    if j != k {
                        lxx[(k, j)] += s;
                    }
                }
            }
            for (j, &sj) in us.iter().enumerate() {
                if let Some(s) = weighted_dot(&self.ru, j, sj, h, ck, sk) {
                    lux[(j, k)] += s;
                }
            }
        }
    }

    /// The control block `luu` of the Hessian (both halves).
    fn add_control_hessian(&self, us: &[(usize, usize)], luu: &mut Mat<f64>) {
        let h = &self.arr[..];
        for (k, &sk) in us.iter().enumerate() {
            if sk.0 >= sk.1 {
                continue;
            }
            let ck = self.ru.col_as_slice(k);
            for (j, &sj) in us.iter().enumerate().skip(k) {
                if let Some(s) = weighted_dot(&self.ru, j, sj, h, ck, sk) {
                    luu[(j, k)] += s;
                    if j != k {
                        luu[(k, j)] += s;
                    }
                }
            }
        }
    }
}

/// Adds the sum of the column pair `k ≤ j` to its Hessian entries (both halves of `lxx` and
/// `luu`).
#[inline(always)]
fn add_pair_entry(
    ndx: usize,
    j: usize,
    k: usize,
    s: f64,
    lxx: &mut Mat<f64>,
    lux: &mut Mat<f64>,
    luu: &mut Mat<f64>,
) {
    match (j < ndx, k < ndx) {
        (true, _) => {
            lxx[(j, k)] += s;
            if j != k {
                lxx[(k, j)] += s;
            }
        }
        (false, true) => lux[(j - ndx, k)] += s,
        (false, false) => {
            let (j, k) = (j - ndx, k - ndx);
            luu[(j, k)] += s;
            if j != k {
                luu[(k, j)] += s;
            }
        }
    }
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
