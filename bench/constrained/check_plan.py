#!/usr/bin/env python3
"""An independent check of a plan tompc returned for a held-out case: Crocoddyl's own
cost, bound violation and dynamics gaps of the plan, then mim-solvers' CSQP warm-started
from it (termination 1e-8, QP 1e-10, at most --qp-iterations ADMM iterations per QP). If
CSQP takes no step from the plan, the plan is a fixed point of CSQP on Crocoddyl's problem
as well as a KKT point of ours; its KKT measure is taken with its QP's duals, so it falls as
the QP budget grows when that QP converges slowly.

Run by bench/constrained/run.sh --check-plan CASE PLAN.json [--qp-iterations N] (the venv
of that script); the plan is the JSON `{"xs": [...], "us": [...]}` that the
constrained_reach example writes with `--write-plan DIR`.
"""
import argparse
import json

import numpy as np
import pinocchio as pin  # noqa: F401  (before mim_solvers)
import mim_solvers

import generate_fixtures as gen


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--urdf", required=True)
    ap.add_argument("--case", required=True, choices=sorted(gen.UNSEEN))
    ap.add_argument("--plan", required=True)
    ap.add_argument("--iterations", type=int, default=50)
    ap.add_argument("--qp-iterations", type=int, default=10000)
    a = ap.parse_args()
    model = gen.reach.load_model(a.urdf)
    spec = gen.UNSEEN[a.case]
    problem, _, _ = gen.build(model, spec)
    plan = json.load(open(a.plan))
    xs = [np.array(x, dtype=float) for x in plan["xs"]]
    us = [np.array(u, dtype=float) for u in plan["us"]]
    out = {
        "case": a.case,
        "plan": {"cost": gen.cost_of(problem, xs, us), "violation": gen.violation(spec, xs, us),
                 "gap": gen.gap(problem, xs, us)},
    }
    s = mim_solvers.SolverCSQP(problem)
    s.with_callbacks = False
    s.termination_tolerance = gen.TOL
    s.eps_abs, s.eps_rel = 1e-10, 0.0
    s.max_qp_iters = a.qp_iterations
    s.solve([x.copy() for x in xs], [u.copy() for u in us], a.iterations, False)
    cxs, cus = gen.copy_solution(s)
    out["csqp_from_plan"] = {"iterations": int(s.iter), "kkt": float(s.KKT),
                             "qp_iterations": int(s.qp_iters),
                             "cost": gen.cost_of(problem, cxs, cus),
                             "violation": gen.violation(spec, cxs, cus),
                             "gap": gen.gap(problem, cxs, cus),
                             "largest_change": max(float(np.abs(c - x).max())
                                                   for c, x in zip(cxs + cus, xs + us))}
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
