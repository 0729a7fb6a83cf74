"""Every exception path raises the typed exception with a readable message (the Rust chain)."""

import numpy as np
import pytest

import tompc


def test_hierarchy():
    assert issubclass(tompc.InputError, tompc.TompcError)
    assert issubclass(tompc.SolverError, tompc.TompcError)
    assert issubclass(tompc.TompcError, Exception)


@pytest.mark.parametrize(
    "call, mentions",
    [
        (lambda m: m.rnea(np.zeros(3), np.zeros(7), np.zeros(7)), "q: expected dimension 7, got 3"),
        (lambda m: m.rnea(np.zeros((7, 1)), np.zeros(7), np.zeros(7)), "q must be a 1-D array, got shape (7, 1)"),
        (lambda m: m.aba(np.zeros(7), np.full(7, np.nan), np.zeros(7)), "v[0] is not finite"),
        (lambda m: m.crba(np.array([0, 0, np.inf, 0, 0, 0, 0])), "q[2] is not finite"),
        (lambda m: m.generalized_gravity("seven"), "q must be an array of floats"),
        (lambda m: m.frame_placement(np.zeros(7), "no_such_frame"), "no frame named 'no_such_frame'"),
        (lambda m: m.frame_placement(np.zeros(7), 10_000), "frame index 10000 out of range"),
        (lambda m: m.frame_jacobian(np.zeros(7), "panda_hand", "body"), "reference must be"),
        (lambda m: m.rnea(np.zeros(7), np.zeros(7), np.zeros(7), fext=[("panda_hand", np.zeros(5))]), "fext wrench: expected dimension 6, got 5"),
        (lambda m: m.frame_id("nope"), "no frame named 'nope'"),
        (lambda m: m.distances(np.zeros(6), [tompc.Obstacle.sphere(0.1, [1, 0, 0])]), "q: expected dimension 7, got 6"),
    ],
)
def test_bad_kernel_inputs(panda, call, mentions):
    with pytest.raises(tompc.InputError) as e:
        call(panda)
    assert mentions in str(e.value)


def test_bad_urdf(tmp_path):
    with pytest.raises(tompc.InputError, match="URDF|urdf|robot"):
        tompc.Model.from_urdf_string("<robot name='x'><link name='a'/><joint")
    with pytest.raises(tompc.InputError, match="missing.urdf"):
        tompc.Model.from_urdf(tmp_path / "missing.urdf")


def test_bad_obstacles():
    with pytest.raises(tompc.InputError, match="non-positive"):
        tompc.Obstacle.sphere(-1.0, [0, 0, 0])
    with pytest.raises(tompc.InputError, match="position: expected dimension 3, got 2"):
        tompc.Obstacle.sphere(0.1, [0, 0])
    with pytest.raises(tompc.InputError, match="not orthonormal"):
        tompc.Obstacle.box([0.1, 0.1, 0.1], [0, 0, 0], rotation=np.ones((3, 3)))


def test_bad_configs(tmp_path):
    with pytest.raises(tompc.InputError, match="rho_typo"):
        tompc.SolverConfig.from_toml("[admm]\nrho_typo = 1.0\n")
    with pytest.raises(tompc.InputError, match=r"\[admm\].*rho"):
        tompc.SolverConfig.from_toml("[admm]\nrho = -1.0\n")
    with pytest.raises(tompc.InputError, match="newton"):
        tompc.SolverConfig.from_toml("[admm]\nshooting = \"newton\"\n")
    with pytest.raises(tompc.InputError, match="shootng"):
        tompc.SolverConfig.from_toml("[shootng]\nmax_iterations = 3\n")
    bad = tmp_path / "bad.toml"
    bad.write_text("[qp]\neps_abs = -1.0\n")
    with pytest.raises(tompc.InputError, match=r"bad.toml.*\[qp\]"):
        tompc.SolverConfig.from_file(bad)
    with pytest.raises(tompc.InputError, match="reading"):
        tompc.SolverConfig.from_file(tmp_path / "absent.toml")


def test_bad_problems_and_methods():
    with pytest.raises(tompc.InputError, match="horizon must be from 1 to 100000 knots, got 0"):
        tompc.ReachProblem(horizon=0)
    with pytest.raises(tompc.InputError, match="got 1000000000"):
        tompc.ReachProblem(horizon=10**9)
    with pytest.raises(tompc.InputError, match="horizon must be from 1"):
        tompc.Problem(horizon=0)
    with pytest.raises(tompc.InputError, match="dt must be positive"):
        tompc.Problem(dt=-0.1)
    with pytest.raises(tompc.InputError, match="bounds must be one of"):
        tompc.ReachProblem(bounds="tight")
    with pytest.raises(tompc.InputError, match="no such frame|frame"):
        tompc.ReachProblem(frame="nope")
    with pytest.raises(tompc.InputError, match="q0: expected dimension 7, got 3"):
        tompc.ReachProblem(q0=[0, 0, 0])
    with pytest.raises(tompc.InputError, match="target must have shape"):
        tompc.ReachProblem(target=np.eye(3))
    with pytest.raises(tompc.InputError, match="method must be"):
        tompc.ReachProblem().solve("newton")
    with pytest.raises(tompc.InputError, match="xs must have shape"):
        tompc.ReachProblem().cost(np.zeros((3, 14)), np.zeros((30, 7)))


# Two links, the second massless: M is singular (a massless subtree without armature).
MASSLESS_TIP = """<robot name="two">
  <link name="base"/>
  <link name="arm"><inertial><origin xyz="0 0 -0.5"/><mass value="1"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.001"/></inertial></link>
  <link name="tip"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="arm"/>
    <axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="10" velocity="5"/></joint>
  <joint name="j2" type="revolute"><parent link="arm"/><child link="tip"/><origin xyz="0 0 -1"/>
    <axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="10" velocity="5"/></joint>
</robot>"""


def test_singular_model_in_a_kernel_and_in_a_solve():
    model = tompc.Model.from_urdf_string(MASSLESS_TIP)
    with pytest.raises(tompc.InputError, match="mass matrix is singular.*'j2'"):
        model.aba([0, 0], [0, 0], [0, 0])
    problem = tompc.ReachProblem(model=model, frame="tip", q0=[0.1, 0.2], target=np.eye(4))
    with pytest.raises(tompc.SolverError, match="knot 0: mass matrix is singular.*'j2'"):
        problem.solve("fddp")
    with pytest.raises(tompc.SolverError, match="mass matrix is singular"):
        problem.solve("admm")


def test_non_finite_evaluation_is_a_solver_error():
    problem = tompc.ReachProblem()
    xs, us = np.zeros((31, 14)), np.zeros((30, 7))
    with pytest.raises(tompc.InputError, match=r"xs\[0, 0\] is not finite"):
        problem.cost(np.full((31, 14), np.nan), us)
    with pytest.raises(tompc.SolverError, match="non-finite dynamics at knot 0"):
        problem.cost(xs + 1e300, us)


def test_bad_controller_inputs(tmp_path):
    with pytest.raises(tompc.InputError, match="no scenario `nope`"):
        tompc.Controller("nope")
    with pytest.raises(tompc.InputError, match="no run 99"):
        tompc.Controller("obstacle-avoidance", run=99)
    with pytest.raises(tompc.InputError, match="not both"):
        tompc.Controller("obstacle-avoidance", file=tmp_path / "x.toml")
    with pytest.raises(tompc.InputError, match="reading"):
        tompc.Controller(file=tmp_path / "x.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[scenario]\nname = 1\n")
    with pytest.raises(tompc.InputError, match="bad.toml"):
        tompc.Controller(file=bad)
    c = tompc.Controller("obstacle-avoidance", run=4)
    with pytest.raises(tompc.InputError, match="q: expected dimension 7, got 3"):
        c.tick(0.0, np.zeros(3), np.zeros(7))
    with pytest.raises(tompc.InputError, match=r"v\[1\] is not finite"):
        c.tick(0.0, np.zeros(7), np.array([0, np.nan, 0, 0, 0, 0, 0]))
    with pytest.raises(tompc.InputError, match="1-D"):
        c.tick(0.0, np.zeros((7, 2)), np.zeros(7))
    with pytest.raises(tompc.InputError, match="obstacles must be 1 positions"):
        c.tick(0.0, np.array(c.info["q0"]), np.zeros(7), obstacles=np.zeros((2, 3)))
    assert c.stats()["rejected_inputs"] == 2  # the two the controller itself saw
