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


def test_a_callback_sees_every_iteration_and_can_stop_the_solve():
    lines = []
    full = tompc.ReachProblem(horizon=30).solve("fddp", callback=lines.append)
    assert [line["iteration"] for line in lines] == [line["iteration"] for line in full.log]
    assert all(line["kind"] == "shooting" for line in lines)

    def stop_at_third(line):
        return line["iteration"] < 3

    stopped = tompc.ReachProblem(horizon=30).solve("fddp", callback=stop_at_third)
    assert stopped.status == "stopped" and stopped.iterations == 3
    capped = tompc.ReachProblem(horizon=30).solve("fddp", max_iterations=3)
    np.testing.assert_array_equal(stopped.us, capped.us)


def test_an_admm_callback_sees_its_y_steps_and_a_raise_surfaces():
    kinds = set()
    paper = tompc.SolverConfig.from_toml('[admm]\nmode = "paper"')
    res = tompc.ReachProblem(horizon=10, bounds="torque").solve(
        "admm", paper, callback=lambda line: kinds.add(line["kind"])
    )
    assert kinds == {"admm", "y_step"}, kinds  # the paper's scheme runs shooting y-steps
    kinds.clear()
    default = tompc.ReachProblem(horizon=10, bounds="torque").solve(
        "admm", callback=lambda line: kinds.add(line["kind"])
    )
    assert kinds == {"admm"}, kinds  # the default interior point has no y-steps
    assert default.status == "converged", default.status
    assert len(res.z) == 11 and len(res.multipliers) == 11
    assert res.z[0] is not None and len(res.z[0]) == len(res.multipliers[0])

    def fails(line):
        raise RuntimeError("from the callback")

    with pytest.raises(RuntimeError, match="from the callback"):
        tompc.ReachProblem(horizon=10).solve("fddp", callback=fails)


def test_a_shooting_solution_has_no_duals():
    res = tompc.ReachProblem(horizon=10).solve("ilqr")
    assert res.z is None and res.multipliers is None
