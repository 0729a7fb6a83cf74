//! Typed cost handles: a term is reached through the handle `CostSum::add` returned, with its
//! residual's own type; every setter checks its input, and a handle of another cost is refused.

use tompc_core::{Activation, ControlResidual, CostHandle, CostSum, ModelError, StateResidual};

fn cost() -> (
    CostSum<()>,
    CostHandle<StateResidual>,
    CostHandle<ControlResidual>,
) {
    let mut cost = CostSum::new(2, 1);
    let state = cost
        .add(
            "state",
            StateResidual::new(vec![0.0, 0.0]),
            Activation::unit(2),
            2.0,
        )
        .unwrap();
    let control = add_control(&mut cost);
    (cost, state, control)
}

/// Appends the term `control`: `½ u²` with weight 1.
fn add_control(cost: &mut CostSum<()>) -> CostHandle<ControlResidual> {
    let residual = ControlResidual::new(vec![0.0]);
    cost.add("control", residual, Activation::unit(1), 1.0)
        .unwrap()
}

fn value(cost: &CostSum<()>, x: &[f64], u: &[f64]) -> f64 {
    let mut data = cost.create_data();
    cost.calc(&mut data, &(), x, u).unwrap()
}

#[test]
fn a_handle_reaches_its_residual_with_its_type() {
    let (mut cost, state, control) = cost();
    let (x, u) = ([1.0, 2.0], [3.0]);
    // 2 · ½(1² + 2²) + ½ 3²
    assert!((value(&cost, &x, &u) - 9.5).abs() < 1e-12);
    cost.residual_mut(state)
        .unwrap()
        .set_reference(&[1.0, 2.0])
        .unwrap();
    assert!((value(&cost, &x, &u) - 4.5).abs() < 1e-12);
    assert_eq!(cost.terms()[state.index()].name(), "state");
    assert_eq!(cost.terms()[control.index()].weight(), 1.0);
    assert!(cost.residual(control).is_ok());
}

#[test]
fn setters_check_their_input_and_keep_the_old_value() {
    let (mut cost, state, control) = cost();
    let (x, u) = ([1.0, 2.0], [3.0]);
    for bad in [-1.0, f64::NAN, f64::INFINITY] {
        assert!(cost.set_weight(state, bad).is_err(), "weight {bad}");
    }
    assert_eq!(cost.terms()[state.index()].weight(), 2.0);
    cost.set_weight(state, 0.5).unwrap();
    assert!((value(&cost, &x, &u) - (0.5 * 2.5 + 4.5)).abs() < 1e-12);
    assert!(matches!(
        cost.set_activation_weights(state, &[1.0]),
        Err(ModelError::Dimension { .. })
    ));
    assert!(cost
        .set_activation_weights(state, &[1.0, f64::NAN])
        .is_err());
    assert!(cost.set_activation_weights(state, &[1.0, -2.0]).is_err());
    cost.set_activation_weights(state, &[0.0, 2.0]).unwrap();
    // 0.5 · ½(0·1 + 2·4) + 4.5
    assert!((value(&cost, &x, &u) - 6.5).abs() < 1e-12);
    assert!(cost.set_activation(control, Activation::unit(3)).is_err());
    cost.set_active(control, false).unwrap();
    assert!((value(&cost, &x, &u) - 2.0).abs() < 1e-12);
    assert!(!cost.terms()[control.index()].is_active());
}

#[test]
fn a_handle_of_another_cost_is_refused() {
    let (mut first, state, _) = cost();
    // index 0 of this cost holds a control residual, not a state residual
    let mut other = CostSum::<()>::new(2, 1);
    let control = add_control(&mut other);
    assert!(matches!(
        other.residual_mut(state),
        Err(ModelError::InvalidHandle(_))
    ));
    // index 0 of `first` is a state residual: refused with its type named
    let err = first.set_weight(control, 1.0).unwrap_err();
    assert!(err.to_string().contains("Tracking<true>"), "{err}");
    // past the end
    let mut empty = CostSum::<()>::new(2, 1);
    assert!(empty.set_active(state, true).is_err());
}
