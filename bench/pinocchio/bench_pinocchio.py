#!/usr/bin/env python3
"""Pinocchio micro-benchmarks through the Python binding (reference figures for BENCHMARKS.md).

Setup (installs nothing itself):
    python3 -m venv /tmp/pinvenv && /tmp/pinvenv/bin/pip install pin==4.0.0 crocoddyl==3.2.1 example-robot-data
    /tmp/pinvenv/bin/python bench/pinocchio/bench_pinocchio.py [--calls N] [--repeats R] [--json OUT]

Models: our problems/assets/panda.urdf, and example-robot-data's panda.urdf (copied to a
temporary file) with the two finger joints locked at 0 by buildReducedModel (7 DoF). Both
have the same dynamics (see multibody/tests/fixtures/gen_pinocchio.py); the second line of
figures is there so the comparison in bench/compare uses the very same Pinocchio model.

Timing (process CPU time by default, --clock wall for wall clock): R rounds (--repeats); in
each round every algorithm on every model is timed over one batch of N (--calls) back-to-back
calls at one fixed random state (q within limits). Figure = mean ns per call of the fastest
batch (and of the median batch). Round-robin, so load bursts from other processes on the
shared machine hit all entries alike. Binding overhead is measured two ways:
  * "empty model": the same Python call with the same argument kinds on a Model with no
    joints (nq = 0), so the C++ side does almost nothing; what remains is the cost of the
    Python call, eigenpy argument conversion and result allocation.
  * trivial calls: pin.neutral(model) and a data.oMi[1] access, and the empty Python loop.
"net" = measured - empty-model figure, an estimate of the C++ cost of the algorithm.
"""
import argparse
import json
import os
import platform
import statistics
import sys
import tempfile
import time

import numpy as np
import pinocchio as pin

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from machine import cpu_model  # noqa: E402

REPO = os.path.abspath(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
OUR_PANDA = os.path.join(REPO, "problems", "assets", "panda.urdf")
CLOCK = time.process_time_ns


def erd_panda_locked():
    import example_robot_data as erd
    with open(erd.load("panda").urdf) as fh:
        text = fh.read()
    fd, path = tempfile.mkstemp(prefix="erd_panda_", suffix=".urdf")
    with os.fdopen(fd, "w") as fh:
        fh.write(text)
    full = pin.buildModelFromUrdf(path)
    os.unlink(path)
    lock = [full.getJointId(j) for j in ("panda_finger_joint1", "panda_finger_joint2")]
    return pin.buildReducedModel(full, lock, pin.neutral(full))


def time_calls(fn, n, repeats, clock=None):
    """ns per call: (best, median) over the repeats. clock = time.perf_counter_ns (wall)
    or time.process_time_ns (CPU time of the process: insensitive to other processes
    preempting us on a loaded machine, which is how the figures in BENCHMARKS.md are taken)."""
    clock = clock or CLOCK
    per = []
    for _ in range(repeats):
        t0 = clock()
        for _ in range(n):
            fn()
        per.append((clock() - t0) / n)
    return min(per), statistics.median(per)


def cases(model, data, q, v, a, tau, fid):
    return {
        "rnea": lambda: pin.rnea(model, data, q, v, a),
        "aba": lambda: pin.aba(model, data, q, v, tau),
        "crba": lambda: pin.crba(model, data, q),
        "computeGeneralizedGravity": lambda: pin.computeGeneralizedGravity(model, data, q),
        "nonLinearEffects": lambda: pin.nonLinearEffects(model, data, q, v),
        "forwardKinematics+computeFrameJacobian(panda_hand, LWA)": lambda: (
            pin.forwardKinematics(model, data, q),
            pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)),
        "forwardKinematics+computeFrameJacobian(panda_hand, LOCAL)": lambda: (
            pin.forwardKinematics(model, data, q),
            pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL)),
        "computeRNEADerivatives": lambda: pin.computeRNEADerivatives(model, data, q, v, a),
        "computeABADerivatives": lambda: pin.computeABADerivatives(model, data, q, v, tau),
        "computeMinverse": lambda: pin.computeMinverse(model, data, q),
    }


def setup_cases(model, rng):
    data = model.createData()
    q = rng.uniform(model.lowerPositionLimit, model.upperPositionLimit)
    v, a, tau = (rng.uniform(-1, 1, model.nv) for _ in range(3))
    return cases(model, data, q, v, a, tau, model.getFrameId("panda_hand"))


def empty_cases():
    # a Model with the universe only (nq = 0), plus one frame so computeFrameJacobian has a valid id
    em = pin.Model()
    em.addFrame(pin.Frame("f", 0, 0, pin.SE3.Identity(), pin.FrameType.OP_FRAME))
    z = np.zeros(0)
    return cases(em, em.createData(), z, z, z, z, em.getFrameId("f"))


def bench_all(groups, n, repeats):
    """Round-robin: each round times one batch of n calls of every (group, algorithm), so that
    a burst of load from other processes hits all entries alike; per entry the best and the
    median batch over the rounds are kept."""
    for g in groups.values():
        for fn in g.values():
            for _ in range(200):
                fn()
    per = {(gk, ak): [] for gk, g in groups.items() for ak in g}
    for _ in range(repeats):
        for (gk, ak), lst in per.items():
            fn = groups[gk][ak]
            t0 = CLOCK()
            for _ in range(n):
                fn()
            lst.append((CLOCK() - t0) / n)
    res = {gk: {} for gk in groups}
    for (gk, ak), lst in per.items():
        res[gk][ak] = {"ns_best": min(lst), "ns_median": statistics.median(lst)}
    for gk in groups:
        if gk == "empty":
            continue
        for ak, r in res[gk].items():
            r["empty_model_ns"] = res["empty"][ak]["ns_best"]
            r["net_ns"] = r["ns_best"] - r["empty_model_ns"]
    return res


def overheads(model, n, repeats):
    data = model.createData()
    return {
        "empty python loop (per iteration)": time_calls(lambda: None, n, repeats)[0],
        "pin.neutral(model)": time_calls(lambda: pin.neutral(model), n, repeats)[0],
        "data.oMi[1] access": time_calls(lambda: data.oMi[1], n, repeats)[0],
    }


def machine():
    return {"cpu": cpu_model(), "nproc": os.cpu_count(), "loadavg_at_start": os.getloadavg(), "python": platform.python_version(),
            "pinocchio": pin.__version__, "numpy": np.__version__}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--calls", type=int, default=500)
    ap.add_argument("--repeats", type=int, default=100)
    ap.add_argument("--json", default=None)
    ap.add_argument("--clock", choices=("cpu", "wall"), default="cpu",
                    help="cpu = process CPU time (default), wall = perf_counter")
    args = ap.parse_args()
    global CLOCK
    CLOCK = time.process_time_ns if args.clock == "cpu" else time.perf_counter_ns
    rng = np.random.default_rng(7)
    ours = pin.buildModelFromUrdf(OUR_PANDA)
    erd_m = erd_panda_locked()
    out = {"date_utc": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()), "machine": machine(),
           "calls": args.calls, "repeats": args.repeats, "clock": args.clock,
           "overhead_ns": overheads(ours, args.calls, 10)}
    out.update(bench_all({"ours": setup_cases(ours, rng), "erd_locked": setup_cases(erd_m, rng),
                          "empty": empty_cases()}, args.calls, args.repeats))
    m = out["machine"]
    print(f"# {out['date_utc']}, {m['cpu']}, nproc {m['nproc']}, Python {m['python']}, "
          f"pinocchio {m['pinocchio']}, {args.calls} calls x {args.repeats} repeats, {args.clock} clock, "
          f"load average at start {m['loadavg_at_start'][0]:.2f}, at end {os.getloadavg()[0]:.2f}")
    print("| algorithm | ours: ns/call (best / median) | ERD locked: ns/call (best / median) | empty-model call ns | net ≈ C++ ns (ours / ERD) |")
    print("|---|---|---|---|---|")
    for name in out["ours"]:
        o, e = out["ours"][name], out["erd_locked"][name]
        print(f"| {name} | {o['ns_best']:.0f} / {o['ns_median']:.0f} | {e['ns_best']:.0f} / {e['ns_median']:.0f} "
              f"| {o['empty_model_ns']:.0f} | {o['net_ns']:.0f} / {e['net_ns']:.0f} |")
    print()
    for k, val in out["overhead_ns"].items():
        print(f"- {k}: {val:.0f} ns")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=1)


if __name__ == "__main__":
    main()
