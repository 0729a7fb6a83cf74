use super::*;
use crate::residuals::StateResidual;
use tompc_test_kit::thread_allocations_in;

tompc_test_kit::install_counting_allocator!();

/// What a [`Glider`] gets wrong in `calc_diff`.
#[derive(Clone, Copy, PartialEq)]
enum Fault {
    None,
    /// The sign of ∂v'/∂thrust.
    Sign,
    /// NaN for ∂v'/∂thrust.
    Nan,
}

/// x = (position, speed, pitch), u = (thrust, pitch rate per thrust), with quadratic drag:
/// p' = p + 0.1 v, v' = v + 0.1 (u₀ sin θ − 0.5 v²), θ' = θ + 0.1 u₀ u₁. `calc` keeps
/// (sin θ, cos θ) in the data for `calc_diff`, which the check must call at the same point.
struct Glider {
    fault: Fault,
}

impl Dynamics for Glider {
    type Data = (f64, f64);
    fn nx(&self) -> usize {
        3
    }
    fn nu(&self) -> usize {
        2
    }
    fn create_data(&self) -> (f64, f64) {
        (f64::NAN, f64::NAN)
    }
    fn calc(
        &self,
        sin_cos: &mut (f64, f64),
        x: &[f64],
        u: &[f64],
        xn: &mut [f64],
    ) -> Result<(), ModelError> {
        *sin_cos = x[2].sin_cos();
        xn[0] = x[0] + 0.1 * x[1];
        xn[1] = x[1] + 0.1 * (u[0] * sin_cos.0 - 0.5 * x[1] * x[1]);
        xn[2] = x[2] + 0.1 * u[0] * u[1];
        Ok(())
    }
    fn calc_diff(
        &self,
        &mut (sin, cos): &mut (f64, f64),
        x: &[f64],
        u: &[f64],
        mut fx: MatMut<'_, f64>,
        mut fu: MatMut<'_, f64>,
    ) -> Result<(), ModelError> {
        fx.fill(0.0);
        fu.fill(0.0);
        fx[(0, 0)] = 1.0;
        fx[(0, 1)] = 0.1;
        fx[(1, 1)] = 1.0 - 0.1 * x[1];
        fx[(1, 2)] = 0.1 * u[0] * cos;
        fx[(2, 2)] = 1.0;
        fu[(1, 0)] = match self.fault {
            Fault::None => 0.1 * sin,
            Fault::Sign => -0.1 * sin,
            Fault::Nan => f64::NAN,
        };
        fu[(2, 0)] = 0.1 * u[1];
        fu[(2, 1)] = 0.1 * u[0];
        Ok(())
    }
}

const RIGHT: Glider = Glider { fault: Fault::None };

/// A heading on the circle: x = (cos θ, sin θ) (nx = 2, ndx = 1), θ' = θ + 0.1 (u + sin θ).
/// ⊕ rotates, ⊖ is the angle between: adding states as vectors would leave the circle.
struct Heading {
    wrong: bool,
}

fn rotate(x: &[f64], a: f64, out: &mut [f64]) {
    let (s, c) = a.sin_cos();
    out[0] = c * x[0] - s * x[1];
    out[1] = s * x[0] + c * x[1];
}

impl Dynamics for Heading {
    /// sin θ, stored by `calc` for the residual.
    type Data = f64;
    fn nx(&self) -> usize {
        2
    }
    fn ndx(&self) -> usize {
        1
    }
    fn nu(&self) -> usize {
        1
    }
    fn create_data(&self) -> f64 {
        0.0
    }
    fn calc(&self, s: &mut f64, x: &[f64], u: &[f64], xn: &mut [f64]) -> Result<(), ModelError> {
        *s = x[1];
        rotate(x, 0.1 * (u[0] + x[1]), xn);
        Ok(())
    }
    fn calc_diff(
        &self,
        _: &mut f64,
        x: &[f64],
        _: &[f64],
        mut fx: MatMut<'_, f64>,
        mut fu: MatMut<'_, f64>,
    ) -> Result<(), ModelError> {
        // dθ'/dθ = 1 + 0.1 cos θ
        fx[(0, 0)] = 1.0 + if self.wrong { 0.1 } else { 0.1 * x[0] };
        fu[(0, 0)] = 0.1;
        Ok(())
    }
    fn calc_terminal(&self, s: &mut f64, x: &[f64]) -> Result<(), ModelError> {
        *s = x[1];
        Ok(())
    }
    fn state_diff(&self, x0: &[f64], x1: &[f64], dx: &mut [f64]) {
        dx[0] = (x0[0] * x1[1] - x0[1] * x1[0]).atan2(x0[0] * x1[0] + x0[1] * x1[1]);
    }
    fn state_integrate(&self, x: &[f64], dx: &[f64], out: &mut [f64]) {
        rotate(x, dx[0], out);
    }
}

/// r = (sin θ · u, cos θ) with sin θ read from the dynamics' data: `r_x` = (cos θ · u, −sin θ)
/// over the tangent, `r_u` = (sin θ, 0). `wrong` drops the u in `r_x`.
struct Lift {
    wrong: bool,
}

impl Residual<f64> for Lift {
    fn dim(&self) -> usize {
        2
    }
    fn calc(&self, s: &f64, x: &[f64], u: &[f64], r: &mut [f64]) -> Result<(), ModelError> {
        r[0] = s * u.first().copied().unwrap_or(1.0);
        r[1] = x[0];
        Ok(())
    }
    fn calc_diff(
        &self,
        s: &f64,
        x: &[f64],
        u: &[f64],
        mut rx: MatMut<'_, f64>,
        mut ru: MatMut<'_, f64>,
    ) -> Result<(), ModelError> {
        let u0 = u.first().copied().unwrap_or(1.0);
        rx[(0, 0)] = if self.wrong { x[0] } else { x[0] * u0 };
        rx[(1, 0)] = -x[1];
        if !u.is_empty() {
            ru[(0, 0)] = *s;
            ru[(1, 0)] = 0.0;
        }
        Ok(())
    }
}

fn heading(theta: f64) -> [f64; 2] {
    [theta.cos(), theta.sin()]
}

#[test]
fn correct_dynamics_derivatives_pass() {
    let d = RIGHT;
    let mut check = DynamicsCheck::new(&d);
    for (x, u) in [
        ([0.1, -0.3, 0.7], [0.5, 0.2]),
        ([2.0, 1.0, -2.5], [-1.5, 3.0]),
    ] {
        let report = check.check(&x, &u).unwrap();
        assert!(report.max_error() < 1e-9, "{report}");
        assert!(report.largest_abs.abs_error() < 1e-9, "{report}");
        report.check(1e-6).unwrap();
    }
    assert!((check.fx()[(1, 2)] - 0.1 * -1.5 * (-2.5f64).cos()).abs() < 1e-15);
    assert!((check.fu_numeric()[(1, 0)] - 0.1 * (-2.5f64).sin()).abs() < 1e-9);
}

#[test]
fn a_wrong_dynamics_derivative_is_caught_where_it_is() {
    let d = Glider { fault: Fault::Sign };
    let report = check_dynamics(&d, &[0.1, -0.3, 0.7], &[0.5, 0.2]).unwrap();
    let e = report.largest_rel;
    assert_eq!((e.block, e.row, e.col), (Block::Fu, 1, 0));
    let truth = 0.1 * 0.7f64.sin();
    assert!((e.analytic + truth).abs() < 1e-15);
    assert!((e.numeric - truth).abs() < 1e-9);
    // relative to 1 + the largest |entry| of Fu: this one
    assert!((e.scale - (1.0 + truth)).abs() < 1e-9);
    assert!((report.max_error() - 2.0 * truth / e.scale).abs() < 1e-9);
    assert_eq!(report.largest_abs, e);
    let mismatch = report.check(1e-6).unwrap_err();
    assert_eq!(mismatch.entry, e);
    assert!(mismatch.to_string().starts_with("Fu[1, 0]"), "{mismatch}");
    // a tolerance above the error lets it pass: the user's choice
    report.check(1.0).unwrap();
}

#[test]
fn states_are_perturbed_and_compared_on_their_manifold() {
    let (x, u) = (heading(0.8), [0.4]);
    let report = check_dynamics(&Heading { wrong: false }, &x, &u).unwrap();
    assert!(report.max_error() < 1e-9, "{report}");
    let wrong = check_dynamics(&Heading { wrong: true }, &x, &u).unwrap();
    let e = wrong.largest_rel;
    assert_eq!((e.block, e.row, e.col), (Block::Fx, 0, 0));
    assert!((e.numeric - (1.0 + 0.1 * 0.8f64.cos())).abs() < 1e-9);
    assert!(wrong.check(1e-6).is_err());
}

#[test]
fn residuals_are_checked_on_the_data_the_dynamics_wrote() {
    let d = Heading { wrong: false };
    let (x, u) = (heading(-1.1), [0.7]);
    let good = Lift { wrong: false };
    let mut check = ResidualCheck::new(&d, &good);
    let report = check.check(&x, &u).unwrap();
    assert!(report.max_error() < 1e-9, "{report}");
    assert_eq!((check.rx().ncols(), check.ru().ncols()), (1, 1));
    // terminal: calc_terminal fills the data, u is empty, r_u has no column
    let report = check.check_terminal(&x).unwrap();
    assert!(report.max_error() < 1e-9, "{report}");
    assert_eq!((check.ru().ncols(), check.ru_numeric().ncols()), (0, 0));
    assert!(report.largest_rel.block == Block::Rx);
    let bad = Lift { wrong: true };
    let report = check_residual(&d, &bad, &x, &u).unwrap();
    let e = report.largest_rel;
    assert_eq!((e.block, e.row, e.col), (Block::Rx, 0, 0));
    assert!((e.numeric - x[0] * u[0]).abs() < 1e-9);
    assert!(report.check(1e-6).is_err());
    // at the terminal knot the missing u is 1 in this residual: the same Jacobian is right
    assert!(check_terminal_residual(&d, &bad, &x)
        .unwrap()
        .check(1e-6)
        .is_ok());
    // a library residual through a trait object
    let state: &dyn Residual<(f64, f64)> = &StateResidual::new(vec![1.0, 2.0, 3.0]);
    let report = check_residual(&RIGHT, state, &[0.0; 3], &[0.0; 2]).unwrap();
    assert!(report.max_error() < 1e-9, "{report}");
}

#[test]
fn bad_inputs_and_non_finite_values_are_typed_errors() {
    let d = RIGHT;
    let dimension = |e| matches!(e, ModelError::Dimension { .. });
    assert!(dimension(
        check_dynamics(&d, &[0.0; 2], &[0.0; 2]).unwrap_err()
    ));
    assert!(dimension(
        check_dynamics(&d, &[0.0; 3], &[0.0; 1]).unwrap_err()
    ));
    let state = StateResidual::new(vec![0.0; 3]);
    assert!(dimension(
        check_terminal_residual(&d, &state, &[0.0; 4]).unwrap_err()
    ));
    let nan = [0.0, f64::NAN, 0.0];
    let non_finite = |e| matches!(e, ModelError::NonFinite(_));
    assert!(non_finite(check_dynamics(&d, &nan, &[0.0; 2]).unwrap_err()));
    assert!(non_finite(
        check_dynamics(&d, &[0.0; 3], &[f64::INFINITY, 0.0]).unwrap_err()
    ));
    assert!(non_finite(
        check_residual(&d, &state, &nan, &[0.0; 2]).unwrap_err()
    ));
    let nan_fu = Glider { fault: Fault::Nan };
    let e = check_dynamics(&nan_fu, &[0.0; 3], &[1.0; 2]).unwrap_err();
    assert_eq!(e, ModelError::NonFinite("analytic Fu".into()));
    for step in [0.0, -1e-6, f64::NAN, f64::INFINITY] {
        assert!(matches!(
            NumdiffSettings::with_step(step),
            Err(ModelError::Invalid { .. })
        ));
    }
}

#[test]
fn the_step_setting_is_used() {
    // the error of central differences of the glider's sin θ grows as h²
    let d = RIGHT;
    let (x, u) = ([0.0, 0.0, 0.9], [2.0, 0.0]);
    let error = |h: f64| {
        let settings = NumdiffSettings::with_step(h).unwrap();
        assert_eq!(settings.step(), h);
        let mut check = DynamicsCheck::with_settings(&d, settings);
        check.check(&x, &u).unwrap().max_error()
    };
    assert_eq!(NumdiffSettings::default().step(), 1e-6);
    let (coarse, fine) = (error(1e-2), error(1e-3));
    assert!(coarse > 1e-7 && fine < coarse / 50.0, "{coarse:e} {fine:e}");
}

#[test]
fn reports_read_well() {
    let wrong = Glider { fault: Fault::Sign };
    let report = check_dynamics(&wrong, &[0.0, 0.0, 0.7], &[0.5, 0.2]).unwrap();
    let text = report.to_string();
    assert!(
        text.starts_with("largest error 1.2e-1 at Fu[1, 0]"),
        "{text}"
    );
    let empty = compare([
        (
            Block::Rx,
            Mat::<f64>::zeros(0, 2).as_ref(),
            Mat::zeros(0, 2).as_ref(),
        ),
        (
            Block::Ru,
            Mat::<f64>::zeros(0, 0).as_ref(),
            Mat::zeros(0, 0).as_ref(),
        ),
    ])
    .unwrap();
    assert_eq!(empty.max_error(), 0.0);
    assert_eq!(empty.largest_abs.block, Block::Rx);
}

#[test]
fn checks_allocate_nothing_after_setup() {
    let (circle, lift) = (Heading { wrong: false }, Lift { wrong: false });
    let goal = StateResidual::new(vec![3.0, 0.0, 1.0]);
    let mut glider = DynamicsCheck::new(&RIGHT);
    let mut heading_check = DynamicsCheck::new(&circle);
    let mut lift_check = ResidualCheck::new(&circle, &lift);
    let mut goal_check = ResidualCheck::new(&RIGHT, &goal);
    let (allocations, worst) = thread_allocations_in(|| {
        let mut worst = 0.0f64;
        for k in 0..50 {
            let t = 0.1 * k as f64;
            let (x, on_circle) = ([t, -0.5, 0.3], heading(t));
            for report in [
                glider.check(&x, &[0.3, 0.1]),
                heading_check.check(&on_circle, &[0.2]),
                lift_check.check(&on_circle, &[0.2]),
                lift_check.check_terminal(&on_circle),
                goal_check.check_terminal(&x),
            ] {
                let report = report.unwrap();
                report.check(1e-6).unwrap();
                worst = worst.max(report.max_error());
            }
        }
        worst
    });
    assert!(worst < 1e-8, "{worst:e}");
    assert_eq!(allocations, 0, "allocations in 250 checks");
}
