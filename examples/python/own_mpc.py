#!/usr/bin/env python3
"""Your own MPC from Python: a `tompc.Problem` built once, then solved in a loop.

The Panda's hand follows a target that moves along an arc at 0.1 m/s. The problem (hand
placement, joint velocity and, written in Python, a gravity-compensated effort term u - g(q)
with its Jacobian) is built once; every MPC step (50 ms) then
1. `shift()`s the last solution and the per-knot targets one knot ahead and sets the new last
   knot's target (`set_target(..., knot=T-1)`) and the terminal one,
2. `set_x0(measured)`, and
3. `solve(warm=True, max_iterations=3, deadline=...)`, a callback recording each iteration,
and the plan's first control with its feedback gain, u = u0 + K0 (x - x0), drives a simple
simulation of the arm (`Model.aba`, semi-implicit Euler at 5 ms). Prints the hand's tracking
error and the solve figures; with `--out` plots them.

    pip install ./python matplotlib     # or python/ci.sh's venv
    python examples/python/own_mpc.py --duration 4 --out out/own-mpc.png

Exit code 1 if the hand is more than 2 cm from the target after the first second.
"""
import argparse
import sys
import time

import numpy as np

import tompc

DT = 0.05  # knot and MPC step (s)
SUBSTEPS = 10  # simulation steps per MPC step
Q0 = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])


def effort_term(model):
    """u - g(q) and its Jacobian [-dg/dq, 0, I]: the built-in gravity_compensated_control,
    written in Python."""
    nv = model.nv

    def residual(x, u):
        return u - model.generalized_gravity(x[:nv])

    def jacobian(x, u):
        dg_dq = model.rnea_derivatives(x[:nv], np.zeros(nv), np.zeros(nv))[0]
        return np.hstack([-dg_dq, np.zeros((nv, nv)), np.eye(nv)])

    return residual, jacobian


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--horizon", type=int, default=20)
    ap.add_argument("--duration", type=float, default=4.0)
    ap.add_argument("--deadline", type=float, default=0.04, help="per solve (s)")
    ap.add_argument("--out", help="PNG of the tracking error and iterations")
    args = ap.parse_args()

    model = tompc.Model.panda()
    horizon = args.horizon
    hand0 = model.frame_placement(Q0, "panda_hand")

    def target(t):
        m = hand0.copy()
        m[:3, 3] += [0.0, 0.1 * np.sin(t), 0.05 * (1.0 - np.cos(t))]
        return m

    # the problem, once
    p = tompc.Problem(horizon=horizon, dt=DT, q0=Q0)
    hand = p.add_cost("hand", "placement", DT * 100.0, frame="panda_hand", target=hand0)
    p.add_cost("velocity", "joint_velocity", DT * 1.0)
    residual, jacobian = effort_term(model)
    p.add_python_residual("effort", residual, model.nv, jacobian=jacobian, weight=DT * 0.01)
    hand_end = p.add_cost("hand_end", "placement", 1000.0, terminal=True, frame="panda_hand",
                          target=hand0)
    p.add_cost("velocity_end", "joint_velocity", 1.0, terminal=True)
    for k in range(horizon):
        p.set_target(hand, target(k * DT), knot=k)
    p.set_target(hand_end, target(horizon * DT))

    x = np.r_[Q0, np.zeros(model.nv)]
    h = DT / SUBSTEPS
    steps = int(round(args.duration / DT))
    errors, iterations, solve_ms, statuses = [], [], [], {}
    for i in range(steps):
        t = i * DT
        lines = []
        start = time.perf_counter()
        if i == 0:
            res = p.solve("fddp", max_iterations=50, callback=lines.append)  # cold
        else:
            p.shift()
            p.set_target(hand, target(t + (horizon - 1) * DT), knot=horizon - 1)
            p.set_target(hand_end, target(t + horizon * DT))
            p.set_x0(x)
            res = p.solve("fddp", warm=True, max_iterations=3, deadline=args.deadline,
                          callback=lines.append)
        solve_ms.append((time.perf_counter() - start) * 1e3)
        iterations.append(len(lines))
        statuses[res.status] = statuses.get(res.status, 0) + 1
        u0, k0, x_plan = res.us[0], res.gains[0], res.xs[0]
        for _ in range(SUBSTEPS):
            u = u0 + k0 @ (x - x_plan)
            v = x[model.nv:] + h * model.aba(x[: model.nv], x[model.nv:], u)
            x = np.r_[x[: model.nv] + h * v, v]
        tool = model.frame_placement(x[: model.nv], "panda_hand")[:3, 3]
        errors.append(np.linalg.norm(tool - target(t + DT)[:3, 3]))

    errors = np.array(errors)
    settled = errors[int(1.0 / DT):]
    print(f"{steps} MPC steps of {DT * 1e3:.0f} ms, T = {horizon}; statuses {statuses}")
    print(f"hand to target after 1 s: max {settled.max() * 1e3:.1f} mm, "
          f"mean {settled.mean() * 1e3:.1f} mm (the target moves "
          f"{np.ptp([target(t)[1, 3] for t in np.arange(steps) * DT]) * 1e3:.0f} mm in y)")
    print(f"warm solves: {np.mean(iterations[1:]):.2f} iterations, "
          f"median {np.median(solve_ms[1:]):.2f} ms (Python effort term included)")
    if args.out:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        from pathlib import Path

        ts = (np.arange(steps) + 1) * DT
        fig, (a, b) = plt.subplots(1, 2, figsize=(10, 4))
        a.plot(ts, errors * 1e3)
        a.set_xlabel("t [s]")
        a.set_ylabel("hand to target [mm]")
        b.step(ts, iterations, where="post")
        b.set_xlabel("t [s]")
        b.set_ylabel("FDDP iterations per MPC step")
        fig.tight_layout()
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(args.out, dpi=120)
        print(f"wrote {args.out}")
    if settled.max() > 0.02:
        print("FAILED: the hand fell more than 2 cm behind the target", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
