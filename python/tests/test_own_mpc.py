"""Your own MPC from Python: a `tompc.Problem` built once and solved many times. Warm-started
re-solves take fewer iterations than cold ones and reach the same cost; `set_x0`, per-knot
targets and `shift` under MPC track a moving target in closed loop; a residual written in
Python gives the solution of the built-in residual it copies; a callback stops a solve at the
iteration it chose; the problem's edits are checked and a failed one changes nothing."""

import numpy as np
import pytest

import tompc

from test_problem import DT, reach_by_terms, target

# tight enough that a converged cost is the optimum to ~1e-14 (the default 1e-9 on Σ‖Q_u‖²
# leaves ~5e-10 of cost between two converged solves)
TIGHT = tompc.SolverConfig.from_toml("[shooting]\nstop_tolerance = 1e-14\n")


def moved(dy):
    m = target()
    m[1, 3] += dy
    return m


def test_two_cold_solves_of_one_problem_are_the_same():
    p = reach_by_terms()
    a, b = p.solve("fddp"), p.solve("fddp")
    assert a.iterations == b.iterations and a.cost == b.cost
    np.testing.assert_array_equal(a.us, b.us)
    # and the same as a problem built with the moved target from the start
    p.set_target("placement", moved(0.01))
    fresh = tompc.Problem(horizon=30, dt=DT)
    fresh.add_cost("placement", "placement", DT * 100.0, frame="panda_hand", target=moved(0.01))
    fresh.add_cost("velocity", "joint_velocity", DT * 1.0)
    fresh.add_cost("control", "control", DT * 0.01)
    fresh.add_cost("placement", "placement", 1000.0, terminal=True, frame="panda_hand",
                   target=moved(0.01))
    fresh.add_cost("velocity", "joint_velocity", 1.0, terminal=True)
    edited, built = p.solve("fddp"), fresh.solve("fddp")
    assert edited.cost == built.cost and edited.iterations == built.iterations
    np.testing.assert_array_equal(edited.us, built.us)


@pytest.mark.parametrize("method", ["fddp", "ddp"])
def test_warm_resolves_of_the_reach_take_fewer_iterations_and_reach_the_same_cost(method):
    p = reach_by_terms()
    first = p.solve(method, TIGHT)
    assert first.status == "converged"
    for dy in [0.001, 0.01]:  # the target moves, as between two MPC calls
        p.set_target("placement", moved(dy))
        cold = p.solve(method, TIGHT)
        warm = p.solve(method, TIGHT, init_xs=first.xs, init_us=first.us)
        assert cold.status == warm.status == "converged"
        assert warm.iterations < cold.iterations, (dy, warm.iterations, cold.iterations)
        assert abs(warm.cost - cold.cost) <= 1e-10, (dy, warm.cost - cold.cost)


def test_warm_resolve_from_a_new_x0_and_warm_true():
    p = reach_by_terms()
    first = p.solve("fddp", TIGHT)
    x0 = p.x0.copy()
    x0[7:] += 0.05  # the measured state moved off the plan
    p.set_x0(x0)
    np.testing.assert_array_equal(p.x0, x0)
    cold = p.solve("fddp", TIGHT)
    np.testing.assert_array_equal(cold.xs[0], x0)
    # warm=True starts from the last solution: the cold one just made, so no iteration
    again = p.solve("fddp", TIGHT, warm=True)
    assert again.iterations == 0 and again.cost == cold.cost
    warm = p.solve("fddp", TIGHT, init_xs=first.xs, init_us=first.us)
    assert warm.iterations < cold.iterations
    assert abs(warm.cost - cold.cost) <= 1e-10
    # either init alone: the cold start for the other
    only_us = p.solve("fddp", TIGHT, init_us=first.us)
    assert abs(only_us.cost - cold.cost) <= 1e-10


def test_init_shapes_and_deadline_are_checked():
    p = reach_by_terms(horizon=10)
    with pytest.raises(tompc.InputError, match=r"init_xs must have shape \(11, 14\), got \(10, 14\)"):
        p.solve(init_xs=np.zeros((10, 14)))
    with pytest.raises(tompc.InputError, match=r"init_us must have shape \(10, 7\), got \(10, 6\)"):
        p.solve(init_us=np.zeros((10, 6)))
    with pytest.raises(tompc.InputError, match="init_us"):
        p.solve(init_us=np.full((10, 7), np.nan))
    with pytest.raises(tompc.InputError, match="deadline"):
        p.solve(deadline=-1.0)
    with pytest.raises(tompc.InputError, match="x0: expected dimension 14, got 7"):
        p.set_x0(np.zeros(7))
    assert p.warm_start is None
    # a zero budget ends the solve after its first iteration
    out = p.solve("fddp", deadline=0.0)
    assert out.status == "deadline" and out.iterations == 1
    xs, us = p.warm_start
    np.testing.assert_array_equal(us, out.us)


def test_set_target_and_weight_by_name_and_handle():
    p = tompc.Problem(horizon=5, dt=DT)
    h = p.add_cost("tool", "placement", 1.0, frame="panda_hand", target=target())
    ht = p.add_cost("tool", "placement", 10.0, terminal=True, frame="panda_hand", target=target())
    u = p.add_cost("effort", "control", 1e-2)
    assert (h, ht, u) == (0, 1, 2)
    p.set_target("tool", moved(0.1))  # both terms of that name
    np.testing.assert_array_equal(p.target(h, knot=4), moved(0.1))
    np.testing.assert_array_equal(p.target(ht), moved(0.1))
    p.set_target(h, moved(0.2), knot=3)  # one knot of one term
    np.testing.assert_array_equal(p.target(h, knot=3), moved(0.2))
    np.testing.assert_array_equal(p.target(h, knot=2), moved(0.1))
    p.set_target(u, np.full(7, 0.5))
    np.testing.assert_array_equal(p.target("effort"), np.full(7, 0.5))
    p.set_weight("effort", 0.5)
    p.set_weight(ht, 20.0)
    assert [c[2] for c in p.costs] == [1.0, 20.0, 0.5]
    # the edited problem is the problem built with those values
    fresh = tompc.Problem(horizon=5, dt=DT)
    fresh.add_cost("tool", "placement", 1.0, frame="panda_hand", target=moved(0.1))
    fresh.add_cost("tool", "placement", 20.0, terminal=True, frame="panda_hand", target=moved(0.1))
    fresh.add_cost("effort", "control", 0.5, reference=np.full(7, 0.5))
    fresh.set_target(0, moved(0.2), knot=3)
    a, b = p.solve("fddp"), fresh.solve("fddp")
    assert a.cost == b.cost
    np.testing.assert_array_equal(a.us, b.us)


def test_bad_edits_raise_and_change_nothing():
    p = tompc.Problem(horizon=5, dt=DT)
    h = p.add_cost("tool", "placement", 1.0, frame="panda_hand", target=target())
    p.add_cost("effort", "control", 1e-2)
    before = p.solve("fddp")
    with pytest.raises(tompc.InputError, match="no cost term named 'tol'"):
        p.set_target("tol", target())
    with pytest.raises(tompc.InputError, match="no cost term with handle 7"):
        p.set_weight(7, 1.0)
    with pytest.raises(tompc.InputError, match="weight must be finite"):
        p.set_weight("tool", -1.0)
    with pytest.raises(tompc.InputError, match="knot 6 out of range"):
        p.set_target(h, target(), knot=6)
    with pytest.raises(tompc.InputError, match="no such term at knot 5"):
        p.set_target(h, target(), knot=5)  # a running term has no terminal knot
    with pytest.raises(tompc.InputError, match="target: expected dimension 7, got 3"):
        p.set_target("effort", [1.0, 2.0, 3.0])
    bad = target()
    bad[:3, :3] *= 1.0 + 1e-7  # passes the 4×4 check, refused by the residual's rotation test
    with pytest.raises(tompc.InputError, match="cost 'tool'"):
        p.set_target("tool", bad)
    after = p.solve("fddp")
    assert after.cost == before.cost
    np.testing.assert_array_equal(p.target(h, knot=2), target())


def test_shift_moves_the_solution_and_the_per_knot_targets():
    p = tompc.Problem(horizon=4, dt=DT)
    h = p.add_cost("tool", "placement", 1.0, frame="panda_hand", target=target())
    p.add_cost("effort", "control", 1e-2)
    for k in range(4):
        p.set_target(h, moved(0.01 * k), knot=k)
    res = p.solve("fddp")
    p.shift()
    xs, us = p.warm_start
    np.testing.assert_array_equal(xs[:-1], res.xs[1:])
    np.testing.assert_array_equal(xs[-1], res.xs[-1])
    np.testing.assert_array_equal(us[:-1], res.us[1:])
    np.testing.assert_array_equal(us[-1], res.us[-1])
    for k in range(3):
        np.testing.assert_array_equal(p.target(h, knot=k), moved(0.01 * (k + 1)))
    np.testing.assert_array_equal(p.target(h, knot=3), moved(0.03))


def mpc_problem(model, q0, horizon):
    tool0 = model.frame_placement(q0, "panda_hand")
    p = tompc.Problem(horizon=horizon, dt=DT, q0=q0)
    run = p.add_cost("tool", "placement", DT * 100.0, frame="panda_hand", target=tool0)
    p.add_cost("velocity", "joint_velocity", DT * 1.0)
    p.add_cost("effort", "gravity_compensated_control", DT * 0.01)
    end = p.add_cost("tool_end", "placement", 1000.0, terminal=True, frame="panda_hand",
                     target=tool0)
    p.add_cost("velocity_end", "joint_velocity", 1.0, terminal=True)
    return p, run, end, tool0


def closed_loop(follow_target, steps=80, horizon=20, substeps=10):
    """The tool's distance to a target moving 0.1 m/s, per MPC step, under MPC over the
    simulated Panda (ABA, semi-implicit Euler at DT / substeps, u = u0 + K0 (x - x0_plan))."""
    model = tompc.Model.panda()
    q0 = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])
    p, run, end, tool0 = mpc_problem(model, q0, horizon)

    def goal(t):
        m = tool0.copy()
        m[:3, 3] += [0.0, 0.1 * np.sin(t), 0.05 * (1.0 - np.cos(t))]
        return m

    if follow_target:
        for k in range(horizon):
            p.set_target(run, goal(k * DT), knot=k)
        p.set_target(end, goal(horizon * DT))
    x = np.r_[q0, np.zeros(7)]
    h = DT / substeps
    errors = []
    res = p.solve("fddp", max_iterations=50)
    for i in range(steps):
        t = i * DT
        if i > 0:
            p.shift()
            if follow_target:
                p.set_target(run, goal(t + (horizon - 1) * DT), knot=horizon - 1)
                p.set_target(end, goal(t + horizon * DT))
            p.set_x0(x)
            res = p.solve("fddp", warm=True, max_iterations=3, deadline=0.5)
            assert res.iterations <= 3
        u0, k0, x_plan = res.us[0], res.gains[0], res.xs[0]
        for _ in range(substeps):
            u = u0 + k0 @ (x - x_plan)
            v = x[7:] + h * model.aba(x[:7], x[7:], u)
            x = np.r_[x[:7] + h * v, v]
        tool = model.frame_placement(x[:7], "panda_hand")[:3, 3]
        errors.append(np.linalg.norm(tool - goal(t + DT)[:3, 3]))
    return np.array(errors)


def test_set_x0_and_shift_under_mpc_track_a_moving_target():
    errors = closed_loop(follow_target=True)
    # after 1 s the tool stays within 1.5 cm of a target that moves 11 cm at 0.1 m/s
    assert errors[20:].max() < 0.015, errors[20:].max()
    # the same loop whose targets stay where they started falls behind by far more
    frozen = closed_loop(follow_target=False)
    assert frozen[20:].max() > 0.05, frozen[20:].max()


NV = 7


def gravity_compensated(model):
    """u - g(q) from Python, as the built-in 'gravity_compensated_control' residual."""

    def residual(x, u):
        return u - model.generalized_gravity(x[:NV])

    def jacobian(x, u):
        dg_dq = model.rnea_derivatives(x[:NV], np.zeros(NV), np.zeros(NV))[0]
        return np.hstack([-dg_dq, np.zeros((NV, NV)), np.eye(NV)])

    return residual, jacobian


def reach_without_effort():
    p = tompc.Problem(horizon=30, dt=DT)
    p.add_cost("placement", "placement", DT * 100.0, frame="panda_hand", target=target())
    p.add_cost("velocity", "joint_velocity", DT * 1.0)
    p.add_cost("placement", "placement", 1000.0, terminal=True, frame="panda_hand", target=target())
    p.add_cost("velocity", "joint_velocity", 1.0, terminal=True)
    return p


@pytest.mark.parametrize("analytic", [True, False])
def test_a_python_residual_gives_the_built_in_solution(analytic):
    model = tompc.Model.panda()
    residual, jacobian = gravity_compensated(model)
    built_in = reach_without_effort()
    built_in.add_cost("effort", "gravity_compensated_control", DT * 0.01)
    ref = built_in.solve("fddp", TIGHT)
    mine = reach_without_effort()
    h = mine.add_python_residual("effort", residual, NV, jacobian=jacobian if analytic else None,
                                 weight=DT * 0.01)
    assert mine.costs[h] == ("effort", "python", DT * 0.01, False)
    res = mine.solve("fddp", TIGHT)
    assert res.status == ref.status == "converged"
    np.testing.assert_allclose(res.us, ref.us, rtol=0, atol=1e-8)
    np.testing.assert_allclose(res.xs, ref.xs, rtol=0, atol=1e-8)
    assert abs(res.cost - ref.cost) <= 1e-8
    assert abs(mine.cost(ref.xs, ref.us) - ref.cost) <= 1e-12


def test_a_terminal_python_residual_by_finite_differences():
    # the terminal velocity term from Python (u has length 0 there): the reach's solution
    p = tompc.Problem(horizon=30, dt=DT)
    p.add_cost("placement", "placement", DT * 100.0, frame="panda_hand", target=target())
    p.add_cost("velocity", "joint_velocity", DT * 1.0)
    p.add_cost("control", "control", DT * 0.01)
    p.add_cost("placement", "placement", 1000.0, terminal=True, frame="panda_hand", target=target())
    seen = []

    def velocity(x, u):
        seen.append(u.shape)
        return x[NV:]

    p.add_python_residual("velocity", velocity, NV, weight=1.0, terminal=True)
    assert set(seen) == {(0,)}
    res, ref = p.solve("fddp", TIGHT), reach_by_terms().solve("fddp", TIGHT)
    np.testing.assert_allclose(res.us, ref.us, rtol=0, atol=1e-8)


def test_python_residual_errors():
    p = reach_without_effort()
    with pytest.raises(ValueError, match=r"cost 'short': residual returned shape \(3,\), expected \(7,\)"):
        p.add_python_residual("short", lambda x, u: np.zeros(3), NV)
    with pytest.raises(ValueError, match=r"cost 'j': jacobian returned shape \(7, 14\), expected \(7, 21\)"):
        p.add_python_residual("j", lambda x, u: u, NV, jacobian=lambda x, u: np.zeros((7, 14)))
    with pytest.raises(tompc.InputError, match="must be callable"):
        p.add_python_residual("x", 3.0, NV)
    with pytest.raises(tompc.InputError, match="no target"):
        p.add_python_residual("ok", lambda x, u: u, NV)
        p.set_target("ok", np.zeros(7))
    assert [c[0] for c in p.costs] == ["placement", "velocity", "placement", "velocity", "ok"]

    calls, raised, limit = [], [], [40]

    def fails_later(x, u):
        calls.append(1)
        if len(calls) > limit[0]:
            raised.append(len(calls))
            raise RuntimeError("from my residual")
        return u

    q = reach_without_effort()
    q.add_python_residual("effort", fails_later, NV, weight=1e-3)
    for method in ["fddp", "admm"]:
        with pytest.raises(RuntimeError, match="from my residual"):
            q.solve(method)
        assert len(calls) == raised[-1]  # the solve ended at the raise, calling no more
    # the same problem solves again once its function stops raising
    limit[0] = 10**9
    assert q.solve("fddp", max_iterations=1).iterations == 1


@pytest.mark.parametrize("method", ["fddp", "admm"])
def test_a_callback_stops_a_problem_solve_at_the_iteration_it_chose(method):
    p = reach_by_terms(horizon=20)
    if method == "admm":
        p.add_bounds(control=[(i, -5.0, 5.0) for i in range(7)])
    seen = []

    def stop_after_four(line):
        seen.append(line["iteration"])
        return line["iteration"] < 4

    stopped = p.solve(method, callback=stop_after_four)
    assert stopped.status == "stopped" and stopped.iterations == 4
    assert seen == [1, 2, 3, 4]  # not called again once it said stop
    again = p.solve(method, callback=lambda line: line["iteration"] < 4)
    np.testing.assert_array_equal(stopped.us, again.us)
    if method == "fddp":
        # the iterate of a solve given four iterations, bit for bit
        capped = p.solve(method, max_iterations=4)
        assert capped.status == "max_iterations"
        np.testing.assert_array_equal(stopped.us, capped.us)
        np.testing.assert_array_equal(stopped.xs, capped.xs)


@pytest.mark.parametrize("method", ["fddp", "admm"])
def test_the_mpc_controller_of_a_problem_tracks_a_moving_target(method):
    # the MPC runtime over a Problem of one's own: ticks at 1 kHz, a call every 50 ms
    model = tompc.Model.panda()
    q0 = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])
    horizon = 20
    p, run, end, tool0 = mpc_problem(model, q0, horizon)
    config = None
    if method == "admm":
        p.add_bounds(control=[(i, -40.0, 40.0) for i in range(7)])
        config = tompc.SolverConfig.from_toml('[admm]\nmode = "linearized"\nreal_time_iteration = true\n')
    controller = tompc.MpcController(p, method=method, config=config,
                                     max_iterations=3 if method == "fddp" else None)
    assert controller.horizon == horizon and controller.nv == 7

    def goal(t):
        m = tool0.copy()
        m[:3, 3] += [0.0, 0.1 * np.sin(t), 0.05 * (1.0 - np.cos(t))]
        return m

    x, h, errors = np.r_[q0, np.zeros(7)], 1e-3, []
    for i in range(2500):
        t = i * h
        if controller.mpc_due(t):  # the targets of this call, knot k at t + k dt
            for k in range(horizon):
                controller.set_target(run, goal(t + k * DT), knot=k)
            controller.set_target(end, goal(t + horizon * DT))
        u = controller.tick(t, x[:7], x[7:])
        v = x[7:] + h * model.aba(x[:7], x[7:], u)
        x = np.r_[x[:7] + h * v, v]
        if i % 50 == 49:
            tool = model.frame_placement(x[:7], "panda_hand")[:3, 3]
            errors.append(np.linalg.norm(tool - goal(t + h)[:3, 3]))
    stats = controller.stats()
    assert stats["mpc_calls"] == 50 and stats["refused_calls"] == 0, stats
    assert max(errors[20:]) < 0.015, max(errors[20:])
    xs, us = controller.plan()
    assert xs.shape == (horizon + 1, 14) and us.shape == (horizon, 7)
    # the controller has its own copy: the problem it came from is unchanged
    np.testing.assert_array_equal(p.target(run, knot=3), tool0)


def test_the_mpc_controller_raises_a_python_terms_exception_and_checks_its_inputs():
    p = reach_without_effort()
    fail = [False]

    def effort(x, u):
        if fail[0]:
            raise KeyError("in my term")
        return u

    p.add_python_residual("effort", effort, NV, weight=1e-3)
    controller = tompc.MpcController(p, max_iterations=2)
    q0 = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])
    controller.tick(0.0, q0, np.zeros(7))
    with pytest.raises(tompc.InputError, match="expected dimension 7, got 6"):
        controller.tick(0.001, q0[:6], np.zeros(7))
    with pytest.raises(tompc.InputError, match="no target"):
        controller.set_target("effort", np.zeros(7))
    fail[0] = True
    with pytest.raises(KeyError, match="in my term"):
        controller.tick(0.05, q0, np.zeros(7))  # an MPC call
    with pytest.raises(tompc.InputError, match="method must be"):
        tompc.MpcController(p, method="sqp")
