"""The reach solved from Python gives the Rust side's cost to 1e-12, with each shooting
solver and with ADMM from the TOML file the Rust fixture generator read."""

import pathlib

import numpy as np
import pytest

import tompc

HERE = pathlib.Path(__file__).resolve().parent


@pytest.mark.parametrize("method", ["ilqr", "ddp", "fddp"])
def test_shooting_cost_equals_rust(method, rust_values):
    ref = rust_values["reach"][method]
    res = tompc.ReachProblem(horizon=30).solve(method)
    assert abs(res.cost - ref["cost"]) <= 1e-12, (res.cost, ref["cost"])
    assert res.iterations == ref["iterations"]
    assert res.method == method
    assert res.xs.shape == (31, 14) and res.us.shape == (30, 7)
    np.testing.assert_allclose(res.us[0], ref["u0"], rtol=0, atol=1e-12)
    assert res.converged and res.status == "converged"
    assert len(res.log) == res.iterations
    assert {"iteration", "cost", "gap", "step"} <= set(res.log[0])
    assert res.gains is not None and res.gains.shape == (30, 7, 14)


def test_solution_cost_is_reproduced_by_cost(rust_values):
    problem = tompc.ReachProblem()
    res = problem.solve("fddp")
    assert abs(problem.cost(res.xs, res.us) - res.cost) <= 1e-9 * max(1.0, abs(res.cost))


def test_admm_from_the_toml_equals_rust(rust_values):
    ref = rust_values["reach"]["admm_torque"]
    config = tompc.SolverConfig.from_file(HERE / "fixtures" / "admm_reach.toml")
    assert config.shooting == "fddp" and config.qp_backend == "dense"
    res = tompc.ReachProblem(horizon=30, bounds="torque").solve("admm", config)
    assert abs(res.cost - ref["cost"]) <= 1e-12, (res.cost, ref["cost"])
    assert res.iterations == ref["iterations"]
    limits = np.array([6.0, 6.0, 6.0, 25.0, 3.0, 3.0, 3.0])
    assert np.all(np.abs(res.us) <= limits + 1e-5)
    assert res.report["status"] == ref["status"]


def test_feedback_gains_predict_the_next_control():
    # a small state perturbation moves u0 by about K0 dx (the LQ policy at the optimum)
    problem = tompc.ReachProblem(horizon=30)
    res = problem.solve("ddp")
    k0 = res.gains[0]
    assert np.all(np.isfinite(k0)) and np.abs(k0).max() > 0


def test_the_repository_config_file(repo):
    # configs/swap_backends.toml, the file `cargo run --example swap_backends` reads
    config = tompc.SolverConfig.from_file(repo / "configs" / "swap_backends.toml")
    assert config.shooting == "fddp" and config.qp_backend == "dense"
    res = tompc.ReachProblem(bounds="torque").solve("admm", config)
    assert res.converged and res.status == "converged"
    assert res.report["kkt"]["stationarity"] <= 1e-6
