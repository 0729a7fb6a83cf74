//! The names statuses and kinds are shown by (`name()`, `Display`) are their serialised names.

use serde::Serialize;
use tompc_admm::AdmmMode;
use tompc_core::qp::QpStatus;
use tompc_core::Status;
use tompc_ddp::ShootingKind;
use tompc_qp_backends::QpBackendKind;

fn serialised(v: impl Serialize) -> String {
    serde_json::to_value(v)
        .ok()
        .and_then(|v| v.as_str().map(str::to_owned))
        .expect("a unit variant serialises to a string")
}

fn check<T: Serialize + std::fmt::Display + Copy>(all: &[T], name: impl Fn(T) -> &'static str) {
    for &v in all {
        assert_eq!(serialised(v), name(v));
        assert_eq!(v.to_string(), name(v));
        assert!(name(v).chars().all(|c| c.is_ascii_lowercase() || c == '_'));
    }
}

#[test]
fn statuses_are_shown_by_their_serialised_names() {
    use QpStatus as Q;
    use Status as S;
    check(
        &[
            S::Converged,
            S::QpConverged,
            S::MaxIterations,
            S::Stalled,
            S::Deadline,
            S::Stopped,
            S::Refused,
        ],
        S::name,
    );
    check(
        &[
            Q::Unsolved,
            Q::Solved,
            Q::SolvedInaccurate,
            Q::PrimalInfeasible,
            Q::DualInfeasible,
            Q::MaxIterations,
            Q::NumericalError,
        ],
        Q::name,
    );
    assert_eq!(S::QpConverged.to_string(), "qp_converged");
}

#[test]
fn kinds_are_shown_by_their_config_names() {
    check(
        &[
            AdmmMode::Paper,
            AdmmMode::Linearized,
            AdmmMode::InteriorPoint,
        ],
        AdmmMode::name,
    );
    check(
        &[ShootingKind::Fddp, ShootingKind::Ddp, ShootingKind::Ilqr],
        ShootingKind::name,
    );
    check(
        &[
            QpBackendKind::Dense,
            QpBackendKind::Clarabel,
            QpBackendKind::Osqp,
        ],
        QpBackendKind::name,
    );
}
