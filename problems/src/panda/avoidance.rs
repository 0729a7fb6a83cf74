//! Task-oriented avoidance (paper (20)-(23)) and the linearised distance constraint (14),
//! evaluated once per MPC cycle at the measured state.

use nalgebra::{DMatrix, DVector, Matrix3, Vector3};
use tompc_multibody::{DistanceResult, Model};

/// Goal relaxation ξ(d) of paper (23): 1 outside the repulsive region `d > d_th2`, then
/// `exp(−α (d_th2 − d)/(d_th2 − d_th1))`, so ξ(d_th1) = e^{−α}. Distances below d_th1 keep
/// decreasing ξ (the formula is used as is).
pub fn goal_relaxation(d: f64, d_th1: f64, d_th2: f64, alpha: f64) -> f64 {
    if d > d_th2 {
        1.0
    } else {
        (-alpha * (d_th2 - d) / (d_th2 - d_th1)).exp()
    }
}

/// Repulsive velocity of paper (20): `k_rep (d_th2 − d) n̂` inside the region, zero outside.
pub fn repulsive_velocity(d: f64, normal: &Vector3<f64>, d_th2: f64, k_rep: f64) -> Vector3<f64> {
    if d > d_th2 {
        Vector3::zeros()
    } else {
        normal * (k_rep * (d_th2 - d))
    }
}

/// Linear Jacobian (3 × nv) of a world point `p` rigidly attached to joint `parent`'s body,
/// from the world motion subspaces of the last kinematics pass (`S_j,lin + S_j,ang × p` on the
/// supporting joints).
pub fn point_jacobian(
    model: &Model,
    s: &[tompc_multibody::Vec6],
    parent: Option<usize>,
    p: &Vector3<f64>,
    out: &mut DMatrix<f64>,
) {
    out.fill(0.0);
    let mut j = parent;
    while let Some(i) = j {
        let (lin, ang) = (
            Vector3::new(s[i][0], s[i][1], s[i][2]),
            Vector3::new(s[i][3], s[i][4], s[i][5]),
        );
        let col = lin + ang.cross(p);
        for r in 0..3 {
            out[(r, i)] = col[r];
        }
        j = model.joints()[i].parent;
    }
}

/// Null-space projector of paper (6) for an m × nv task Jacobian (m ≤ nv): `N = I − J̄ J`, with
/// the damped pseudo-inverse `J̄ = Jᵀ (J Jᵀ + λ² I)⁻¹` (λ keeps it bounded near singularities).
pub fn null_space_projector(j_task: &DMatrix<f64>, damping: f64) -> DMatrix<f64> {
    let nv = j_task.ncols();
    let mut jjt = j_task * j_task.transpose();
    for a in 0..jjt.nrows() {
        jjt[(a, a)] += damping * damping;
    }
    let Some(inv) = jjt.try_inverse() else {
        return DMatrix::identity(nv, nv);
    };
    DMatrix::identity(nv, nv) - j_task.transpose() * inv * j_task
}

/// `q̇* = J̄_A v⁺` with `J̄_A = J_Aᵀ (J_A J_Aᵀ + λ² I)⁻¹`: the joint velocity that produces the
/// point velocity `v⁺` of paper (21) at the closest point.
pub fn point_velocity_to_joints(
    j_a: &DMatrix<f64>,
    v_plus: &Vector3<f64>,
    damping: f64,
) -> DVector<f64> {
    let nv = j_a.ncols();
    let mut m = Matrix3::<f64>::zeros();
    for a in 0..3 {
        for b in 0..3 {
            m[(a, b)] = (0..nv).map(|k| j_a[(a, k)] * j_a[(b, k)]).sum();
        }
        m[(a, a)] += damping * damping;
    }
    let w = m
        .try_inverse()
        .map(|inv| inv * v_plus)
        .unwrap_or_else(Vector3::zeros);
    DVector::from_iterator(
        nv,
        (0..nv).map(|k| (0..3).map(|a| j_a[(a, k)] * w[a]).sum()),
    )
}

/// The quadratic form of ℓ_rep (22) over the joint velocities,
/// `½ Σ_i (q̇ − q̇*_i)ᵀ Nᵀ Q_rep N (q̇ − q̇*_i) = ½ q̇ᵀ H q̇ + gᵀ q̇ + const`, summed over the pairs
/// inside the repulsive region. `H` and `g` are overwritten (zero when no pair is inside).
#[derive(Debug, Clone)]
pub struct RepulsionQuadratic {
    /// Hessian over q̇ (nv × nv).
    pub h: DMatrix<f64>,
    /// Gradient over q̇.
    pub g: DVector<f64>,
    /// Number of pairs that contributed.
    pub active_pairs: usize,
    /// The last projector N added (all pairs share it).
    pub projector: DMatrix<f64>,
    /// Sum of the pairs' targets q̇*.
    pub target_sum: DVector<f64>,
}

impl RepulsionQuadratic {
    /// The form as the reference of a [`RepulsionResidual`] (`L` row-major, then `q̇*`), so
    /// that `½‖L(q̇ − q̇*)‖² = ½ q̇ᵀHq̇ + gᵀq̇ + const`: `L = Λ^½ Vᵀ` from the eigenpairs of H,
    /// `q̇* = −H⁺g` (g lies in the range of H for both forms of ℓ_rep). Zero when no pair is
    /// active.
    pub fn residual_form(&self) -> RepulsionTarget {
        let nv = self.g.len();
        let mut form = RepulsionTarget {
            l: DMatrix::zeros(nv, nv),
            target: vec![0.0; nv],
        };
        if self.active_pairs == 0 {
            return form;
        }
        let eig = nalgebra::SymmetricEigen::new(self.h.clone());
        let floor = 1e-12 * eig.eigenvalues.amax().max(f64::MIN_POSITIVE);
        let mut target = DVector::<f64>::zeros(nv);
        for k in 0..nv {
            let lambda = eig.eigenvalues[k];
            if lambda <= floor {
                continue;
            }
            let v = eig.eigenvectors.column(k);
            target += v * (-v.dot(&self.g) / lambda);
            for j in 0..nv {
                form.l[(k, j)] = lambda.sqrt() * v[j];
            }
        }
        form.target.copy_from_slice(target.as_slice());
        form
    }

    /// Zero form for `nv` joints.
    pub fn new(nv: usize) -> Self {
        Self {
            h: DMatrix::zeros(nv, nv),
            g: DVector::zeros(nv),
            active_pairs: 0,
            projector: DMatrix::zeros(nv, nv),
            target_sum: DVector::zeros(nv),
        }
    }

    /// Resets to zero.
    pub fn clear(&mut self) {
        self.h.fill(0.0);
        self.g.fill(0.0);
        self.active_pairs = 0;
        self.target_sum.fill(0.0);
    }

    /// Adds one pair's term with target `q̇*`, projector `N` and diagonal weights `Q_rep`.
    pub fn add(&mut self, n: &DMatrix<f64>, q_rep: &[f64], qd_star: &DVector<f64>) {
        let nv = n.ncols();
        // A = NᵀQN, once: H += A, g −= A q̇*
        for r in 0..nv {
            let mut a_star = 0.0;
            for c in 0..nv {
                let a: f64 = (0..nv).map(|k| n[(k, r)] * q_rep[k] * n[(k, c)]).sum();
                self.h[(r, c)] += a;
                a_star += a * qd_star[c];
            }
            self.g[r] -= a_star;
        }
        self.projector.copy_from(n);
        self.target_sum += qd_star;
        self.active_pairs += 1;
    }

    /// Adds one pair's obstacle-normal term `½ q_rep (aᵀ q̇ − s)²` with `a = N J_Aᵀ n̂` (the
    /// normal speed of the closest point under null-space motion) and target speed `s`.
    pub fn add_normal(&mut self, a: &DVector<f64>, q_rep: f64, s: f64) {
        let nv = a.len();
        for r in 0..nv {
            for c in 0..nv {
                self.h[(r, c)] += q_rep * a[r] * a[c];
            }
            self.g[r] -= q_rep * a[r] * s;
        }
        self.active_pairs += 1;
    }
}

/// `a = N J_Aᵀ n̂`: the joint-space direction whose velocity product `aᵀ q̇` is the normal speed
/// of the point with Jacobian `J_A` when q̇ is first projected by `N` (`N` symmetric).
pub fn null_space_normal_direction(
    n: &DMatrix<f64>,
    j_a: &DMatrix<f64>,
    normal: &Vector3<f64>,
) -> DVector<f64> {
    let nv = j_a.ncols();
    let jtn = DVector::from_iterator(
        nv,
        (0..nv).map(|k| (0..3).map(|r| j_a[(r, k)] * normal[r]).sum()),
    );
    n.transpose() * jtn
}

/// Row of the linearised distance constraint (14) for one pair, linearised at `q̄`:
/// `∂d/∂q · q ≥ d_th1 − d(q̄) + ∂d/∂q · q̄`. Returns the lower bound of `∂d/∂q · q`.
pub fn linearised_lower_bound(
    result: &DistanceResult,
    row: &[f64],
    q_bar: &[f64],
    d_th1: f64,
) -> f64 {
    lower_bound_along(result, row.iter().copied(), q_bar, d_th1)
}

/// [`linearised_lower_bound`] with the row's entries read one by one (from a matrix row).
pub(crate) fn lower_bound_along(
    result: &DistanceResult,
    row: impl Iterator<Item = f64>,
    q_bar: &[f64],
    d_th1: f64,
) -> f64 {
    let jq: f64 = row.zip(q_bar).map(|(a, b)| a * b).sum();
    d_th1 - result.distance + jq
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn goal_relaxation_by_hand() {
        let (d1, d2, a) = (0.02, 0.10, 2.0);
        assert_eq!(goal_relaxation(0.2, d1, d2, a), 1.0);
        assert!((goal_relaxation(d2, d1, d2, a) - 1.0).abs() < 1e-15);
        // halfway: exp(−α/2)
        assert!((goal_relaxation(0.06, d1, d2, a) - (-1.0f64).exp()).abs() < 1e-12);
        assert!((goal_relaxation(d1, d1, d2, a) - (-2.0f64).exp()).abs() < 1e-12);
    }

    #[test]
    fn repulsive_velocity_by_hand() {
        let n = Vector3::new(0.0, 0.6, 0.8);
        assert_eq!(repulsive_velocity(0.2, &n, 0.1, 3.0), Vector3::zeros());
        let v = repulsive_velocity(0.04, &n, 0.1, 3.0);
        assert!((v - n * 0.18).norm() < 1e-12);
    }

    #[test]
    fn projector_annihilates_the_task_and_is_idempotent() {
        let j = DMatrix::from_fn(6, 7, |r, c| {
            (1.3 * r as f64 + 0.7 * (c * c) as f64 + 0.11 * (r * c) as f64).sin()
        });
        let n = null_space_projector(&j, 0.0);
        assert!((&j * &n).amax() < 1e-9, "{}", (&j * &n).amax());
        assert!((&n * &n - &n).amax() < 1e-9);
        assert!(
            (n.trace() - 1.0).abs() < 1e-9,
            "rank-6 task leaves one dimension"
        );
        // a position-only task (3 rows) leaves four
        let n3 = null_space_projector(&j.rows(0, 3).into_owned(), 0.0);
        assert!((n3.trace() - 4.0).abs() < 1e-9);
    }

    #[test]
    fn repulsion_quadratic_by_hand() {
        // N = I, Q = diag(2, 1), target (1, −1): ½ Σ w (q̇ − t)² → H = diag(2, 1), g = (−2, 1)
        let n = DMatrix::<f64>::identity(2, 2);
        let mut rq = RepulsionQuadratic::new(2);
        rq.add(&n, &[2.0, 1.0], &DVector::from_vec(vec![1.0, -1.0]));
        assert_eq!(
            rq.h,
            DMatrix::from_diagonal(&DVector::from_vec(vec![2.0, 1.0]))
        );
        assert_eq!(rq.g, DVector::from_vec(vec![-2.0, 1.0]));
        assert_eq!(rq.active_pairs, 1);
    }

    fn sample_jacobian(rows: usize, seed: f64) -> DMatrix<f64> {
        DMatrix::from_fn(rows, 7, |r, c| {
            (seed + 1.3 * r as f64 + 0.7 * (c * c) as f64 + 0.11 * (r * c) as f64).sin()
        })
    }

    #[test]
    fn normal_form_is_the_squared_normal_speed_error() {
        // ½ q̇ᵀHq̇ + gᵀq̇ + ½ q_rep s² must equal ½ q_rep (aᵀq̇ − s)² for any q̇
        let n = null_space_projector(&sample_jacobian(3, 0.0), 1e-3);
        let j_a = sample_jacobian(3, 2.0);
        let normal = Vector3::new(0.0, 0.6, 0.8);
        let a = null_space_normal_direction(&n, &j_a, &normal);
        let (q_rep, s) = (30.0, 0.05);
        let mut rq = RepulsionQuadratic::new(7);
        rq.add_normal(&a, q_rep, s);
        for k in 0..5 {
            let qd = DVector::from_fn(7, |i, _| ((k * 7 + i) as f64 * 0.37).cos());
            let quad =
                0.5 * (qd.transpose() * &rq.h * &qd)[0] + rq.g.dot(&qd) + 0.5 * q_rep * s * s;
            let direct = 0.5 * q_rep * (a.dot(&qd) - s).powi(2);
            assert!((quad - direct).abs() < 1e-12, "{quad} vs {direct}");
        }
        // aᵀq̇ is the closest point's normal speed under the null-space part N q̇ of q̇
        let qd = DVector::from_fn(7, |i, _| 0.1 * i as f64 - 0.3);
        let speed = normal.dot(&Vector3::from_iterator((&j_a * (&n * &qd)).iter().copied()));
        assert!((a.dot(&qd) - speed).abs() < 1e-12);
    }

    #[test]
    fn residual_reference_reproduces_the_quadratic() {
        // ½‖L(q̇ − q̇*)‖² − (½ q̇ᵀHq̇ + gᵀq̇) must not depend on q̇, for both forms
        let n = null_space_projector(&sample_jacobian(3, 0.0), 1e-3);
        let mut rq = RepulsionQuadratic::new(7);
        rq.add_normal(
            &null_space_normal_direction(&n, &sample_jacobian(3, 2.0), &Vector3::z()),
            30.0,
            0.05,
        );
        rq.add_normal(
            &null_space_normal_direction(&n, &sample_jacobian(3, 5.0), &Vector3::x()),
            30.0,
            0.02,
        );
        let form = rq.residual_form();
        let (l, target) = (form.l, DVector::from_column_slice(&form.target));
        let gap = |qd: &DVector<f64>| {
            let r = &l * (qd - &target);
            0.5 * r.norm_squared() - (0.5 * (qd.transpose() * &rq.h * qd)[0] + rq.g.dot(qd))
        };
        let base = gap(&DVector::zeros(7));
        for k in 0..5 {
            let qd = DVector::from_fn(7, |i, _| ((k * 7 + i) as f64 * 0.37).cos());
            assert!((gap(&qd) - base).abs() < 1e-9, "{} vs {base}", gap(&qd));
        }
        let zero = RepulsionQuadratic::new(7).residual_form();
        assert!(zero.l.iter().chain(&zero.target).all(|v| *v == 0.0));
    }

    #[test]
    fn normal_direction_leaves_the_task_alone() {
        // moving along a (the steepest way to raise the normal speed) does not move the task
        let j_task = sample_jacobian(3, 0.5);
        let n = null_space_projector(&j_task, 1e-6);
        let a = null_space_normal_direction(&n, &sample_jacobian(3, 4.0), &Vector3::z());
        assert!(a.norm() > 1e-3, "a 4-D null space has room to push");
        assert!(
            (&j_task * &a).amax() < 1e-8 * a.norm(),
            "{}",
            (&j_task * &a).amax()
        );
    }
}

/// `L` and `q̇*` of ℓ_rep in residual form `½‖L(q̇ − q̇*)‖²` (see
/// [`RepulsionQuadratic::residual_form`]).
#[derive(Debug, Clone, PartialEq)]
pub struct RepulsionTarget {
    /// `L = Λ^½ Vᵀ` (nv × nv).
    pub l: DMatrix<f64>,
    /// `q̇*` (nv).
    pub target: Vec<f64>,
}

/// ℓ_rep (22) as a shooting-cost residual, `r = L (q̇ − q̇*)` with `LᵀL = Nᵀ Q_rep N`, for the
/// variant that folds task-oriented avoidance into the y-step (see
/// [`AvoidanceConfig::repulsion_in_y_step`](super::AvoidanceConfig)). Updated once per MPC
/// cycle through [`RepulsionResidual::set_target`]; zero until then.
#[derive(Debug, Clone)]
pub struct RepulsionResidual {
    nv: usize,
    l: Vec<f64>,
    target: Vec<f64>,
}

impl RepulsionResidual {
    /// A zero residual for `nv` joints.
    pub fn new(nv: usize) -> Self {
        Self {
            nv,
            l: vec![0.0; nv * nv],
            target: vec![0.0; nv],
        }
    }

    /// Sets `L` (nv × nv) and `q̇*` (nv) of `r = L (q̇ − q̇*)`, e.g. from
    /// [`RepulsionQuadratic::residual_form`].
    pub fn set_target(&mut self, form: &RepulsionTarget) -> Result<(), tompc_core::ModelError> {
        let n = self.nv;
        if form.l.nrows() != n || form.l.ncols() != n || form.target.len() != n {
            return Err(tompc_core::ModelError::Dimension(
                tompc_core::DimensionError::new(
                    "repulsion L (nv × nv) and q̇* (nv)",
                    n,
                    form.target.len(),
                ),
            ));
        }
        if form.l.iter().chain(&form.target).any(|v| !v.is_finite()) {
            return Err(tompc_core::ModelError::NonFinite("repulsion target".into()));
        }
        for i in 0..n {
            for j in 0..n {
                self.l[i * n + j] = form.l[(i, j)];
            }
        }
        self.target.copy_from_slice(&form.target);
        Ok(())
    }
}

impl<S: 'static> tompc_core::Residual<S> for RepulsionResidual {
    fn dim(&self) -> usize {
        self.nv
    }

    fn calc(
        &self,
        _shared: &S,
        x: &[f64],
        _u: &[f64],
        r: &mut [f64],
    ) -> Result<(), tompc_core::ModelError> {
        let n = self.nv;
        for i in 0..n {
            r[i] = (0..n)
                .map(|j| self.l[i * n + j] * (x[n + j] - self.target[j]))
                .sum();
        }
        Ok(())
    }

    fn calc_diff(
        &self,
        _shared: &S,
        _x: &[f64],
        _u: &[f64],
        mut rx: faer::MatMut<'_, f64>,
        mut ru: faer::MatMut<'_, f64>,
    ) -> Result<(), tompc_core::ModelError> {
        let n = self.nv;
        rx.fill(0.0);
        ru.fill(0.0);
        for i in 0..n {
            for j in 0..n {
                rx[(i, n + j)] = self.l[i * n + j];
            }
        }
        Ok(())
    }
}
