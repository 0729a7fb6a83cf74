#!/usr/bin/env python3
"""The Panda reach of the Crocoddyl comparison solved three ways from Python: iLQR, DDP and FDDP.

Each solver starts from the same warm start (x = x0, u = g(q0)); the script prints cost,
iterations and status, and plots the cost per iteration and the hand's path (from the
solved joint trajectories through `Model.frame_placement`) into one PNG. On this problem the
three coincide to printing precision: the Panda dynamics have no analytic second-order term,
so DDP is Gauss-Newton (iLQR's backward pass) unless `finite_difference_second_order` is
set, and FDDP from a dynamically feasible warm start takes single-shooting steps.

    pip install ./python matplotlib     # or python/ci.sh's venv
    python examples/python/reach_three_ways.py --out out/reach-three-ways.png

Exit code 1 if a solver does not converge.
"""
import argparse
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import tompc  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--horizon", type=int, default=30)
    ap.add_argument("--out", default="out/reach-three-ways.png")
    args = ap.parse_args()
    model = tompc.Model.panda()
    problem = tompc.ReachProblem(horizon=args.horizon)
    fig, (ax_cost, ax_path) = plt.subplots(1, 2, figsize=(11, 4.5))
    styles = {"ilqr": ("-", "o", 9), "ddp": ("--", "s", 6), "fddp": (":", "^", 4)}
    failed = []
    for method, (ls, marker, ms) in styles.items():
        res = problem.solve(method)
        print(f"{method:5s}: cost {res.cost:.12f} in {res.iterations} iterations ({res.status})")
        if not res.converged:
            failed.append(method)
        costs = [row["cost"] for row in res.log]
        ax_cost.semilogy(range(1, len(costs) + 1), costs, ls=ls, marker=marker, ms=ms, mfc="none",
                         label=f"{method} ({res.iterations} it., cost {res.cost:.6f})")
        hand = np.array([model.frame_placement(x[: model.nq], "panda_hand")[:3, 3] for x in res.xs])
        ax_path.plot(hand[:, 0], hand[:, 1], ls=ls, marker=marker, ms=ms, mfc="none", label=method)
    ax_path.plot(0.5, 0.2, "g*", ms=14, label="target (0.5, 0.2)")
    ax_cost.set(xlabel="iteration", ylabel="cost", title=f"Panda reach, T = {args.horizon}")
    ax_path.set(xlabel="x [m]", ylabel="y [m]", title="hand path (panda_hand)", aspect="equal")
    ax_cost.legend()
    ax_path.legend()
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    print(f"wrote {out}")
    if failed:
        print(f"FAIL: {', '.join(failed)} did not converge", file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
