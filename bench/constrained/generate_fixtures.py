#!/usr/bin/env python3
"""Reference optima of the constrained Panda reach, from mim-solvers' CSQP and
Crocoddyl's BoxFDDP, written as the test fixture problems/tests/fixtures/constrained_reach.json.

Run by bench/constrained/run.sh (which makes the venv: pin==4.0.0 crocoddyl==3.2.1
mim-solvers==0.3.0 example-robot-data). The tests read the JSON and need no Python.

The problem is the reach of bench/compare/crocoddyl_side.py (imported from there: same model,
costs, dt = 0.05, semi-implicit Euler, warm start xs = [x0]*(T+1), us = [g(q0)]*T), at T = 30,
with inequality bounds that are active at the optimum:
  speed     |v_i| <= 0.5 rad/s, every joint, every knot
  torque    |u|   <= (6, 6, 6, 25, 3, 3, 3) N m, every running knot
  position  q_3   <= 0.8 rad (joint 3, index 2), every knot
  mixed     |v_i| <= 0.8, |u| <= (10, 10, 10, 25, 5, 5, 5), q_3 <= 0.8
(x0 satisfies every state bound, so bounding x_0 too, as Crocoddyl's running models do, is
the same problem as tompc's bounds on x_1..x_T.)

Per variant the fixture holds: the bounds, CSQP's optimum (cost, iterations, its KKT
measure, the largest bound violation and dynamics gap, xs and us), the time CSQP with its
default QP settings needs to reach cost within 1e-4 (relative) with violation <= 1e-4, and, for the torque variant (the only
one a box on u expresses), BoxFDDP's optimum and time. Times are wall-clock seconds of the
solve call (the optimum's: CSQP with tight QP settings), the fastest of several repeats;
they are for BENCHMARKS.md of the session that ran this script. `--timing-only FILE` takes
the optima from an existing fixture and prints only the times (the fixture is not touched).
"""
import argparse
import json
import os
import platform
import subprocess
import sys
import time

import numpy as np
import pinocchio as pin  # before mim_solvers
import crocoddyl
import mim_solvers

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "compare"))
import crocoddyl_side as reach  # noqa: E402

T = 30
TOL = 1e-8
INF = np.inf
VARIANTS = {
    "speed": {"speed": [0.5] * 7, "torque": None, "q_upper": None},
    "torque": {"speed": None, "torque": [6, 6, 6, 25, 3, 3, 3], "q_upper": None},
    "position": {"speed": None, "torque": None, "q_upper": [[2, 0.8]]},
    "mixed": {"speed": [0.8] * 7, "torque": [10, 10, 10, 25, 5, 5, 5], "q_upper": [[2, 0.8]]},
}


def state_bounds(spec, nq, nv):
    lo, hi = np.full(nq + nv, -INF), np.full(nq + nv, INF)
    if spec["speed"] is not None:
        lo[nq:], hi[nq:] = -np.array(spec["speed"]), np.array(spec["speed"])
    for i, b in spec["q_upper"] or []:
        hi[i] = b
    return lo, hi


def build(model, spec, box_controls=False):
    """The reach with the variant's bounds as Crocoddyl constraints (CSQP), or with control
    limits on the action models (BoxFDDP); `spec` may name its own horizon and q0."""
    state = crocoddyl.StateMultibody(model)
    actuation = crocoddyl.ActuationModelFull(state)
    nu, nq, nv = actuation.nu, model.nq, model.nv
    horizon = spec.get("horizon", T)
    base, x0, u0 = reach.build_problem(model, horizon, spec.get("q0"))
    lo, hi = state_bounds(spec, nq, nv)
    has_state = np.isfinite(lo).any() or np.isfinite(hi).any()

    def constraints(running):
        m = crocoddyl.ConstraintModelManager(state, nu)
        if has_state:
            r = crocoddyl.ResidualModelState(state, np.zeros(nq + nv), nu)
            m.addConstraint("state", crocoddyl.ConstraintModelResidual(state, r, lo, hi))
        if running and spec["torque"] is not None and not box_controls:
            lim = np.array(spec["torque"], dtype=float)
            r = crocoddyl.ResidualModelControl(state, nu)
            m.addConstraint("control", crocoddyl.ConstraintModelResidual(state, r, -lim, lim))
        return m

    def remodel(iam, running, dt):
        dam = iam.differential
        new = crocoddyl.DifferentialActionModelFreeFwdDynamics(
            state, actuation, dam.costs, constraints(running))
        if running and box_controls:
            lim = np.array(spec["torque"], dtype=float)
            new.u_lb, new.u_ub = -lim, lim
        return crocoddyl.IntegratedActionModelEuler(new, dt)

    running = remodel(base.runningModels[0], True, reach.DT)
    terminal = remodel(base.terminalModel, False, 0.0)
    problem = crocoddyl.ShootingProblem(x0, [running] * horizon, terminal)
    try:
        problem.nthreads = 1  # one thread, as the tompc side
    except Exception:
        pass
    return problem, x0, u0


def violation(spec, xs, us):
    nq = 7
    lo, hi = state_bounds(spec, nq, 7)
    worst = 0.0
    for x in xs:
        worst = max(worst, np.max(np.maximum(lo - x, x - hi)))
    if spec["torque"] is not None:
        lim = np.array(spec["torque"], dtype=float)
        for u in us:
            worst = max(worst, np.max(np.abs(u) - lim))
    return max(worst, 0.0)


def gap(problem, xs, us):
    problem.calc(xs, us)
    g = 0.0
    for t, d in enumerate(problem.runningDatas):
        g = max(g, np.abs(d.xnext - xs[t + 1]).max())
    return g


def cost_of(problem, xs, us):
    return float(problem.calc(xs, us))


def csqp(problem, x0, u0, maxiter, tight=True):
    """CSQP from the warm start. `tight`: termination 1e-8 and QP tolerance 1e-10 (the
    optimum); otherwise its default QP settings (what a user runs, for the timings)."""
    s = mim_solvers.SolverCSQP(problem)
    s.with_callbacks = False
    if tight:
        s.termination_tolerance = TOL
        s.eps_abs, s.eps_rel = 1e-10, 0.0
        s.max_qp_iters = 10000
    else:
        s.termination_tolerance = 1e-4
    horizon = len(problem.runningModels)
    xs, us = [x0.copy() for _ in range(horizon + 1)], [u0.copy() for _ in range(horizon)]
    c0 = time.perf_counter()
    s.solve(xs, us, maxiter, False)
    return s, time.perf_counter() - c0


def csqp_defaults(problem, x0, u0, maxiter):
    return csqp(problem, x0, u0, maxiter, tight=False)


def boxfddp(problem, x0, u0, maxiter):
    s = crocoddyl.SolverBoxFDDP(problem)
    s.th_stop = 1e-12
    xs, us = [x0.copy() for _ in range(T + 1)], [u0.copy() for _ in range(T)]
    c0 = time.perf_counter()
    s.solve(xs, us, maxiter, False)
    return s, time.perf_counter() - c0


def copy_solution(s):
    return [np.array(x).copy() for x in s.xs], [np.array(u).copy() for u in s.us]


def time_to_accuracy(run, problem, spec, x0, u0, best, repeats=5, most=80):
    """Fewest iterations (at most `most`) whose result is within 1e-4 of the optimum's cost
    (relative) with violation and gap <= 1e-4, and the fastest CPU time of that solve over
    `repeats`; None if `most` iterations do not reach it."""
    for k in range(1, most + 1):
        s, _ = run(problem, x0, u0, k)
        xs, us = copy_solution(s)
        c = cost_of(problem, xs, us)
        if abs(c - best) <= 1e-4 * abs(best) and max(violation(spec, xs, us), gap(problem, xs, us)) <= 1e-4:
            times = [run(problem, x0, u0, k)[1] for _ in range(repeats)]
            return {"iterations": k, "seconds": min(times)}
    return None


def solve_variant(model, name, spec):
    problem, x0, u0 = build(model, spec)
    s, secs = csqp(problem, x0, u0, 1000)
    xs, us = copy_solution(s)
    cost = cost_of(problem, xs, us)
    out = {
        "bounds": spec,
        "csqp": {
            "cost": cost,
            "iterations": int(s.iter),
            "kkt": float(s.KKT),
            "violation": violation(spec, xs, us),
            "gap": gap(problem, xs, us),
            "seconds": secs,
            "to_1e-4": time_to_accuracy(csqp_defaults, problem, spec, x0, u0, cost),
            "xs": [x.tolist() for x in xs],
            "us": [u.tolist() for u in us],
        },
    }
    print(f"{name}: CSQP cost {cost:.10g} after {s.iter} iterations (KKT {s.KKT:.1e}, "
          f"violation {out['csqp']['violation']:.1e}, gap {out['csqp']['gap']:.1e})", file=sys.stderr)
    if spec["torque"] is not None and spec["speed"] is None and spec["q_upper"] is None:
        bproblem, _, _ = build(model, spec, box_controls=True)
        b, bsecs = boxfddp(bproblem, x0, u0, 1000)
        bxs, bus = copy_solution(b)
        bcost = cost_of(problem, bxs, bus)
        out["boxfddp"] = {
            "cost": bcost,
            "iterations": int(b.iter),
            "violation": violation(spec, bxs, bus),
            "gap": gap(problem, bxs, bus),
            "seconds": bsecs,
            "to_1e-4": time_to_accuracy(boxfddp, bproblem, spec, x0, u0, cost),
        }
        print(f"{name}: BoxFDDP cost {bcost:.10g} after {b.iter} iterations", file=sys.stderr)
    active = 0
    lo, hi = state_bounds(spec, 7, 7)
    for x in xs[1:]:
        active += int(np.sum(np.abs(x - lo) <= 1e-6) + np.sum(np.abs(x - hi) <= 1e-6))
    if spec["torque"] is not None:
        lim = np.array(spec["torque"], dtype=float)
        for u in us:
            active += int(np.sum(np.abs(np.abs(u) - lim) <= 1e-6))
    out["csqp"]["active_bounds"] = active
    return out


# Problems of the same kind that the test fixture does not hold (other horizons, tighter
# bounds, other start configurations): the benchmark's held-out set (`--unseen FILE`).
Q0_B = [0.3, -0.5, 0.2, -2.0, 0.1, 1.8, 0.5]
UNSEEN = {
    "speed-T50": {"horizon": 50, "speed": [0.4] * 7, "torque": None, "q_upper": None},
    "torque-T40": {"horizon": 40, "speed": None, "torque": [5, 5, 5, 20, 2.5, 2.5, 2.5],
                   "q_upper": None},
    "position-q0b": {"horizon": 30, "q0": Q0_B, "speed": None, "torque": None,
                     "q_upper": [[2, 0.7]]},
    "mixed-T50": {"horizon": 50, "speed": [0.6] * 7, "torque": [8, 8, 8, 20, 4, 4, 4],
                  "q_upper": [[2, 0.7]]},
    "speed-q0b-T40": {"horizon": 40, "q0": Q0_B, "speed": [0.4] * 7, "torque": None,
                      "q_upper": None},
}


def unseen(model, path):
    """CSQP's optimum (tolerance 1e-8, QP 1e-10: its time is the 1e-8 figure) and its time to
    1e-4 with default QP settings, per held-out case, written to `path`."""
    cases = {}
    for name, spec in UNSEEN.items():
        problem, x0, u0 = build(model, spec)
        s, tight = csqp(problem, x0, u0, 200)
        xs, us = copy_solution(s)
        cost = cost_of(problem, xs, us)
        cases[name] = {
            "bounds": spec,
            "csqp": {"cost": cost, "iterations": int(s.iter), "kkt": float(s.KKT),
                     "violation": violation(spec, xs, us), "gap": gap(problem, xs, us),
                     "seconds_1e-8": tight,
                     "to_1e-4": time_to_accuracy(csqp_defaults, problem, spec, x0, u0, cost)},
        }
        print(json.dumps({"case": name, **cases[name]["csqp"]}), flush=True)
    with open(path, "w") as f:
        json.dump({"generator": "bench/constrained/generate_fixtures.py --unseen",
                   "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
                   "cases": cases}, f, indent=1)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--urdf", required=True)
    ap.add_argument("--out")
    ap.add_argument("--timing-only")
    ap.add_argument("--unseen")
    a = ap.parse_args()
    model = reach.load_model(a.urdf)
    reach.check_integrator(model)
    if a.unseen:
        unseen(model, a.unseen)
        return
    if a.timing_only:
        best = json.load(open(a.timing_only))["variants"]
        for name, spec in VARIANTS.items():
            problem, x0, u0 = build(model, spec)
            cost = best[name]["csqp"]["cost"]
            line = {"variant": name, "csqp": time_to_accuracy(csqp_defaults, problem, spec, x0, u0, cost),
                    "csqp_1e-8_seconds": csqp(problem, x0, u0, 200)[1]}
            if name == "torque":
                bproblem, _, _ = build(model, spec, box_controls=True)
                line["boxfddp"] = time_to_accuracy(boxfddp, bproblem, spec, x0, u0, cost)
            print(json.dumps(line))
        return
    cpu = subprocess.run(["sh", "-c", "lscpu | grep 'Model name' | sed 's/Model name: *//'"],
                         capture_output=True, text=True).stdout.strip()
    fixture = {
        "generator": "bench/constrained/generate_fixtures.py",
        "versions": {"pinocchio": pin.__version__, "crocoddyl": crocoddyl.__version__,
                     "mim_solvers": getattr(mim_solvers, "__version__", "0.3.0")},
        "machine": f"{cpu}, {os.cpu_count()} cores, {platform.python_version()}",
        "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
        "horizon": T,
        "tolerance": TOL,
        "variants": {name: solve_variant(model, name, spec) for name, spec in VARIANTS.items()},
    }
    with open(a.out, "w") as f:
        json.dump(fixture, f, indent=1)


if __name__ == "__main__":
    main()
