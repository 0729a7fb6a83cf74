//! State and control trajectories over a horizon of T knots.

use serde::{Deserialize, Serialize};

/// `xs[0..=T]` and `us[0..T]`: the decision variables of a shooting problem.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Trajectory {
    /// States, T + 1 of them.
    pub xs: Vec<Vec<f64>>,
    /// Controls, T of them.
    pub us: Vec<Vec<f64>>,
}

impl Trajectory {
    /// A trajectory that repeats `x` at every knot and `u` at every running knot.
    pub fn constant(x: &[f64], u: &[f64], horizon: usize) -> Self {
        Self {
            xs: vec![x.to_vec(); horizon + 1],
            us: vec![u.to_vec(); horizon],
        }
    }

    /// Zero states and controls.
    pub fn zeros(nx: usize, nu: usize, horizon: usize) -> Self {
        Self::constant(&vec![0.0; nx], &vec![0.0; nu], horizon)
    }

    /// Number of running knots T.
    pub fn horizon(&self) -> usize {
        self.us.len()
    }

    /// True if every state and control entry is finite.
    pub fn is_finite(&self) -> bool {
        self.xs
            .iter()
            .chain(self.us.iter())
            .all(|v| v.iter().all(|e| e.is_finite()))
    }

    /// Copies `other` into `self` without allocating when the shapes agree.
    pub fn copy_from(&mut self, other: &Trajectory) {
        if self.xs.len() != other.xs.len() || self.us.len() != other.us.len() {
            *self = other.clone();
            return;
        }
        for (a, b) in self
            .xs
            .iter_mut()
            .zip(&other.xs)
            .chain(self.us.iter_mut().zip(&other.us))
        {
            if a.len() == b.len() {
                a.copy_from_slice(b);
            } else {
                *a = b.clone();
            }
        }
    }

    /// Moves every knot one step earlier and repeats the last one: the MPC warm start for the
    /// next cycle. Allocation-free.
    pub fn shift(&mut self) {
        if self.xs.len() > 1 {
            self.xs.rotate_left(1);
            let n = self.xs.len();
            let (head, tail) = self.xs.split_at_mut(n - 1);
            tail[0].copy_from_slice(&head[n - 2]);
        }
        if self.us.len() > 1 {
            self.us.rotate_left(1);
            let n = self.us.len();
            let (head, tail) = self.us.split_at_mut(n - 1);
            tail[0].copy_from_slice(&head[n - 2]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shift_moves_knots_and_repeats_the_last() {
        let mut t = Trajectory {
            xs: vec![vec![0.0], vec![1.0], vec![2.0]],
            us: vec![vec![10.0], vec![11.0]],
        };
        t.shift();
        assert_eq!(t.xs, vec![vec![1.0], vec![2.0], vec![2.0]]);
        assert_eq!(t.us, vec![vec![11.0], vec![11.0]]);
    }

    #[test]
    fn finite_check_sees_nan() {
        let mut t = Trajectory::zeros(2, 1, 3);
        assert!(t.is_finite());
        t.us[2][0] = f64::NAN;
        assert!(!t.is_finite());
    }
}
