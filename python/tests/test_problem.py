"""`tompc.Problem`, a problem assembled from the built-in dynamics and residuals: the Crocoddyl
comparison's reach built term by term gives the Rust `reach_problem_with` cost to 1e-12; the
interaction model, force, gravity-compensated control and distance terms build and solve; bad
terms raise InputError and leave the problem as it was."""

import numpy as np
import pytest

import tompc

DT = 0.05


def target():
    # rpy(pi, 0, 0) at (0.5, 0.2, 0.4): the Crocoddyl comparison's target
    x = np.eye(4)
    x[:3, :3] = np.diag([1.0, -1.0, -1.0])
    x[:3, 3] = [0.5, 0.2, 0.4]
    return x


def reach_by_terms(horizon=30):
    p = tompc.Problem(horizon=horizon, dt=DT)
    p.add_cost("placement", "placement", DT * 100.0, frame="panda_hand", target=target())
    p.add_cost("velocity", "joint_velocity", DT * 1.0)
    p.add_cost("control", "control", DT * 0.01)
    p.add_cost("placement", "placement", 1000.0, terminal=True, frame="panda_hand", target=target())
    p.add_cost("velocity", "joint_velocity", 1.0, terminal=True)
    return p


@pytest.mark.parametrize("method", ["ilqr", "fddp"])
def test_reach_by_terms_equals_the_rust_reach(method, rust_values):
    res = reach_by_terms().solve(method)
    ref = rust_values["reach"][method]
    assert abs(res.cost - ref["cost"]) <= 1e-12, (res.cost, ref["cost"])
    assert res.iterations == ref["iterations"]


def test_reach_by_terms_with_bounds_and_admm(rust_values):
    p = reach_by_terms()
    limits = [6.0, 6.0, 6.0, 25.0, 3.0, 3.0, 3.0]
    p.add_bounds(control=[(i, -l, l) for i, l in enumerate(limits)])
    config = tompc.SolverConfig.from_file(
        __import__("pathlib").Path(__file__).parent / "fixtures" / "admm_reach.toml"
    )
    res = p.solve("admm", config)
    ref = rust_values["reach"]["admm_torque"]
    assert abs(res.cost - ref["cost"]) <= 1e-12, (res.cost, ref["cost"])


def test_contact_force_gravity_and_distance_terms():
    model = tompc.Model.panda()
    q0 = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])
    tool = model.frame_placement(q0, "panda_hand")
    anchor = tool[:3, 3] - [0.0, 0.0, 0.005]
    ball = tompc.Obstacle.sphere(0.05, tool[:3, 3] + [0.0, 0.15, 0.0], name="ball")
    p = tompc.Problem(
        horizon=10,
        interaction={"frame": "panda_hand", "anchor": anchor, "stiffness": [0, 0, 2000.0],
                     "damping": [0, 0, 50.0], "unilateral_normal": [0, 0, 1.0]},
        obstacles=[ball],
    )
    p.add_cost("force", "force", 1e-3, reference=[0.0, 0.0, 5.0])
    p.add_cost("effort", "gravity_compensated_control", 1e-2)
    npairs = len(model.geometry_names)
    p.add_cost("clearance", "distance", 10.0, barrier=(np.full(npairs, 0.05), np.full(npairs, np.inf)))
    p.add_cost("rest", "joint_velocity", 1.0, terminal=True)
    assert [c[0] for c in p.costs] == ["force", "effort", "clearance", "rest"]
    res = p.solve("fddp", max_iterations=20)
    assert np.all(np.isfinite(res.xs)) and res.cost < p.cost(
        np.tile(np.r_[q0, np.zeros(7)], (11, 1)), np.zeros((10, 7)) + model.generalized_gravity(q0)
    ) + 1e-9


def test_bad_terms_are_input_errors_and_change_nothing():
    p = tompc.Problem(horizon=5)
    with pytest.raises(tompc.InputError, match="residual must be one of"):
        p.add_cost("x", "torque")
    with pytest.raises(tompc.InputError, match="needs frame= and target="):
        p.add_cost("x", "placement")
    with pytest.raises(tompc.InputError, match="interaction"):
        p.add_cost("f", "force")
    with pytest.raises(tompc.InputError, match="distance"):
        p.add_cost("d", "distance")
    with pytest.raises(tompc.InputError, match="cost 'u'"):
        p.add_cost("u", "control", weights=[1.0, 2.0])
    with pytest.raises(tompc.InputError, match="cost 'u'"):
        p.add_cost("u", "control", terminal=True)
    with pytest.raises(tompc.InputError, match="weight must be finite"):
        p.add_cost("u", "control", weight=-1.0)
    with pytest.raises(tompc.InputError, match="index 14 out of range"):
        p.add_bounds(state=[(14, -1.0, 1.0)])
    with pytest.raises(tompc.InputError, match="lower <= upper"):
        p.add_bounds(control=[(0, 1.0, -1.0)])
    with pytest.raises(tompc.InputError, match="interaction needs 'anchor'"):
        tompc.Problem(interaction={"frame": "panda_hand"})
    with pytest.raises(tompc.InputError, match="q0: expected dimension 7, got 2"):
        tompc.Problem(q0=[0.0, 0.0])
    assert p.costs == []
    p.add_cost("u", "control", 1e-2)
    assert p.solve("fddp").converged
