//! Builders for the constraints most problems need: bounds on chosen state and control
//! entries at every knot, as closed-form boxes (no QP backend involved).

use crate::{BoxSet, DimensionError, KnotConstraint, PolytopeSet, ProblemError};
use faer::Mat;

/// A bound `lower ≤ v[index] ≤ upper` on one state or control entry (either side may be
/// infinite).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bound {
    /// Entry of x or u.
    pub index: usize,
    /// Lower bound.
    pub lower: f64,
    /// Upper bound.
    pub upper: f64,
}

impl Bound {
    /// `lower ≤ v[index] ≤ upper`.
    pub fn new(index: usize, lower: f64, upper: f64) -> Self {
        Self {
            index,
            lower,
            upper,
        }
    }

    /// `|v[index]| ≤ limit`.
    pub fn symmetric(index: usize, limit: f64) -> Self {
        Self::new(index, -limit, limit)
    }
}

/// One constraint per knot (T + 1 entries) bounding the chosen state entries at knots 1..=T
/// (x₀ is given, so knot 0 bounds nothing of it) and the chosen control entries at knots
/// 0..T, each knot a [`BoxSet`] on `z = (selected x, selected u)`. Knots left with nothing to
/// bound get `None`. Indices out of range, NaN bounds and empty ranges are typed errors.
pub fn state_and_control_bounds(
    nx: usize,
    nu: usize,
    horizon: usize,
    state: &[Bound],
    control: &[Bound],
) -> Result<Vec<Option<KnotConstraint>>, ProblemError> {
    for (what, bounds, n) in [("state", state, nx), ("control", control, nu)] {
        for b in bounds {
            if b.index >= n {
                return Err(ProblemError::InvalidSetting {
                    name: "bounds",
                    why: format!(
                        "{what} entry {} does not exist (the {what} has {n})",
                        b.index
                    ),
                });
            }
            if b.lower.is_nan() || b.upper.is_nan() || b.lower > b.upper {
                return Err(ProblemError::InvalidSetting {
                    name: "bounds",
                    why: format!(
                        "{what} entry {}: need lower ≤ upper, got [{}, {}]",
                        b.index, b.lower, b.upper
                    ),
                });
            }
        }
    }
    let mut out = Vec::with_capacity(horizon + 1);
    for t in 0..=horizon {
        let xs: &[Bound] = if t > 0 { state } else { &[] };
        let us: &[Bound] = if t < horizon { control } else { &[] };
        let m = xs.len() + us.len();
        if m == 0 {
            out.push(None);
            continue;
        }
        let nuk = if t < horizon { nu } else { 0 };
        let mut gx = Mat::zeros(m, nx);
        let mut gu = Mat::zeros(m, nuk);
        let (mut lower, mut upper) = (Vec::with_capacity(m), Vec::with_capacity(m));
        for (row, b) in xs.iter().enumerate() {
            gx[(row, b.index)] = 1.0;
            lower.push(b.lower);
            upper.push(b.upper);
        }
        for (k, b) in us.iter().enumerate() {
            gu[(xs.len() + k, b.index)] = 1.0;
            lower.push(b.lower);
            upper.push(b.upper);
        }
        out.push(Some(KnotConstraint::new(
            gx,
            gu,
            Box::new(BoxSet { lower, upper }),
        )));
    }
    Ok(out)
}

/// Knot by knot, the rows of `a` followed by those of `b` as one box constraint (e.g. joint
/// bounds and a linearised half-space on a frame): both lists have T + 1 entries, and where a
/// knot has both, both must be boxes over the same x and u.
pub fn stack_boxes(
    a: Vec<Option<KnotConstraint>>,
    b: Vec<Option<KnotConstraint>>,
) -> Result<Vec<Option<KnotConstraint>>, ProblemError> {
    if a.len() != b.len() {
        return Err(ProblemError::Dimension(DimensionError::new(
            "knots of the second constraint list",
            a.len(),
            b.len(),
        )));
    }
    a.into_iter()
        .zip(b)
        .enumerate()
        .map(|(t, pair)| match pair {
            (None, c) | (c, None) => Ok(c),
            (Some(a), Some(b)) => {
                let (Some((la, ua)), Some((lb, ub))) = (a.set.box_bounds(), b.set.box_bounds())
                else {
                    return Err(ProblemError::InvalidSetting {
                        name: "stack_boxes",
                        why: format!("knot {t}: only box sets can be stacked"),
                    });
                };
                if a.gx.ncols() != b.gx.ncols() || a.gu.ncols() != b.gu.ncols() {
                    return Err(ProblemError::Dimension(DimensionError::new(
                        format!("knot {t}: columns of the second constraint's maps"),
                        a.gx.ncols() + a.gu.ncols(),
                        b.gx.ncols() + b.gu.ncols(),
                    )));
                }
                let (ma, mb) = (a.gx.nrows(), b.gx.nrows());
                let stack = |p: &Mat<f64>, q: &Mat<f64>| {
                    Mat::from_fn(ma + mb, p.ncols(), |i, j| {
                        if i < ma {
                            p[(i, j)]
                        } else {
                            q[(i - ma, j)]
                        }
                    })
                };
                let set = BoxSet {
                    lower: la.iter().chain(lb).copied().collect(),
                    upper: ua.iter().chain(ub).copied().collect(),
                };
                let scale = a.row_scale.iter().chain(&b.row_scale).copied().collect();
                Ok(Some(
                    KnotConstraint::new(stack(&a.gx, &b.gx), stack(&a.gu, &b.gu), Box::new(set))
                        .with_row_scale(scale),
                ))
            }
        })
        .collect()
}

/// The same constraints with every box restated as a polytope (identity rows), so that the
/// z-step goes through the configured QP backend instead of the closed-form clamp: for
/// checking a backend against the clamp, or a set the user will extend with coupled rows.
/// Other sets are kept as they are.
pub fn through_backend(constraints: Vec<Option<KnotConstraint>>) -> Vec<Option<KnotConstraint>> {
    constraints
        .into_iter()
        .map(|c| {
            c.map(|c| {
                let Some((lower, upper)) = c.set.box_bounds() else {
                    return c;
                };
                let n = lower.len();
                let set = PolytopeSet {
                    lower: vec![f64::NEG_INFINITY; n],
                    upper: vec![f64::INFINITY; n],
                    rows: Mat::identity(n, n),
                    row_lower: lower.to_vec(),
                    row_upper: upper.to_vec(),
                    cost: None,
                };
                let scale = c.row_scale.clone();
                KnotConstraint::new(c.gx, c.gu, Box::new(set)).with_row_scale(scale)
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn knots_select_the_bounded_entries() {
        let c = state_and_control_bounds(
            4,
            2,
            3,
            &[Bound::symmetric(1, 0.5)],
            &[Bound::new(0, -2.0, 1.0)],
        )
        .unwrap();
        assert_eq!(c.len(), 4);
        // knot 0: the control only; knots 1, 2: both; the terminal knot: the state only
        let k0 = c[0].as_ref().unwrap();
        assert_eq!((k0.gx.nrows(), k0.gu.ncols()), (1, 2));
        assert_eq!(k0.gu[(0, 0)], 1.0);
        let k1 = c[1].as_ref().unwrap();
        assert_eq!((k1.gx[(0, 1)], k1.gu[(1, 0)]), (1.0, 1.0));
        assert_eq!(k1.row_scale, vec![0.5, 1.5]);
        let kt = c[3].as_ref().unwrap();
        assert_eq!((kt.gx.nrows(), kt.gu.ncols()), (1, 0));
        assert!(state_and_control_bounds(2, 1, 3, &[], &[])
            .unwrap()
            .iter()
            .all(|k| k.is_none()));
    }

    #[test]
    fn boxes_go_through_the_backend_as_polytopes() {
        let c = state_and_control_bounds(2, 1, 2, &[Bound::symmetric(1, 0.5)], &[]).unwrap();
        let p = through_backend(c);
        let k = p[1].as_ref().unwrap();
        assert!(k.set.box_bounds().is_none(), "a polytope, not a box");
        // the clamp is gone: a point outside is not projected in closed form
        assert!(!k.set.has_closed_form());
        assert!((k.set.violation(&[0.7]) - 0.2).abs() < 1e-12);
        assert_eq!(k.row_scale, vec![0.5]);
    }

    #[test]
    fn stacked_boxes_keep_both_row_sets() {
        let a = state_and_control_bounds(2, 1, 2, &[Bound::symmetric(0, 1.0)], &[]).unwrap();
        let b = state_and_control_bounds(2, 1, 2, &[Bound::new(1, 0.0, 2.0)], &[]).unwrap();
        let s = stack_boxes(a, b).unwrap();
        assert!(s[0].is_none());
        let k = s[2].as_ref().unwrap();
        assert_eq!((k.gx[(0, 0)], k.gx[(1, 1)], k.gx[(1, 0)]), (1.0, 1.0, 0.0));
        let (lower, upper) = k.set.box_bounds().unwrap();
        assert_eq!((lower, upper), (&[-1.0, 0.0][..], &[1.0, 2.0][..]));
        assert_eq!(k.row_scale, vec![1.0, 1.0]);
        let short = state_and_control_bounds(2, 1, 1, &[Bound::symmetric(0, 1.0)], &[]).unwrap();
        let a = state_and_control_bounds(2, 1, 2, &[Bound::symmetric(0, 1.0)], &[]).unwrap();
        assert!(stack_boxes(a, short).is_err());
        let a = state_and_control_bounds(2, 1, 2, &[Bound::symmetric(0, 1.0)], &[]).unwrap();
        let poly = through_backend(
            state_and_control_bounds(2, 1, 2, &[Bound::symmetric(1, 1.0)], &[]).unwrap(),
        );
        assert!(matches!(
            stack_boxes(a, poly),
            Err(ProblemError::InvalidSetting { .. })
        ));
    }

    #[test]
    fn bad_bounds_are_typed_errors() {
        let bad_index = state_and_control_bounds(2, 1, 3, &[Bound::symmetric(2, 1.0)], &[]);
        let Err(ProblemError::InvalidSetting {
            name: "bounds",
            why,
        }) = &bad_index
        else {
            panic!("a bound on entry 2 of a 2-state is an InvalidSetting")
        };
        assert_eq!(why, "state entry 2 does not exist (the state has 2)");
        let empty = state_and_control_bounds(2, 1, 3, &[], &[Bound::new(0, 1.0, -1.0)]);
        assert!(matches!(empty, Err(ProblemError::InvalidSetting { .. })));
        let nan = state_and_control_bounds(2, 1, 3, &[Bound::new(0, f64::NAN, 1.0)], &[]);
        assert!(nan.is_err());
    }
}
