#!/usr/bin/env python3
"""MuJoCo's Panda driven by the ToMPC controller in-process, through the Python bindings.

The same plant, scenario and measurements as `mujoco_plant.py` (Scenario 1, ADMM T = 30 and
FDDP-barrier sigma = 2 by default), but the controller is a `tompc.Controller` in this
process instead of a `tompc control` child talking line JSON: one `tick(t, q, v)` per 1 kHz
MuJoCo step, no pipes, no JSON. The plant set-up, the distance pairs and the figures are
mujoco_plant.py's own functions.

    pip install ./python mujoco matplotlib        # or python/ci.sh's venv
    python examples/python/mujoco_in_process.py --runs 4,0 --duration 3
"""
import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import mujoco_plant as mp  # noqa: E402  (build_plant, frame_error, Scene, figures, Urdf)

import tompc  # noqa: E402


def run(args, run_index, urdf):
    """One run: tick the controller, apply its torque, one mj_step; distances on MuJoCo."""
    controller = tompc.Controller(args.scenario, run=run_index)
    hello = controller.info  # the hello line of `tompc control`, as a dict
    model, robot = mp.build_plant(args.mjcf, hello, urdf)
    if (ferr := mp.frame_error(model, urdf, hello)) > 1e-6:
        sys.exit(f"MuJoCo body frames differ from the URDF link frames by {ferr:.2e}")
    plant = "mujoco reference MJCF" if args.mjcf else "mujoco from URDF, armature 0.1, damping 1"
    print(f"run {hello['run']} ({hello['label']}, {hello['method']}): plant = {plant}, in-process controller", flush=True)
    scene = mp.Scene(model, robot, hello, args.duration)
    data, qadr, vadr, pairs, dt, steps = scene.data, scene.qadr, scene.vadr, scene.pairs, scene.dt, scene.steps
    dist, tool, solve, ticks, statuses = [], [], [], [], {}
    rejected = nans = 0
    wall = time.perf_counter()
    for t in scene.times(dist, tool):
        q, v = data.qpos[qadr], data.qvel[vadr]
        t0 = time.perf_counter()
        try:
            tau = controller.tick(t, q, v)
        except tompc.InputError as e:  # the input was not used: hold (gravity compensation)
            rejected += 1
            print(f"  rejected at t = {t:.3f}: {e}", file=sys.stderr)
            tau = controller.hold()
        elapsed = time.perf_counter() - t0
        report = controller.command()["mpc"]  # the MPC call made at this tick, if any
        if report is not None:
            statuses[report["status"]] = statuses.get(report["status"], 0) + 1
            solve.append((t, report["solve_time_s"]))
        else:
            ticks.append(elapsed)
        nans += not np.isfinite(tau).all()
        scene.step(tau)
    wall = time.perf_counter() - wall
    dist, tool = np.array(dist), np.array(tool)
    i, p = np.unravel_index(np.argmin(dist), dist.shape)
    s = {"scenario": hello["scenario"], "run": hello["run"], "label": hello["label"], "method": hello["method"],
         "plant": plant, "duration_s": steps * dt, "steps": steps, "distance_pairs": len(pairs),
         "min_distance_m": float(dist[i, p]), "min_distance_t_s": i * dt,
         "min_distance_pair": f"{model.geom(pairs[p][0]).name} / {model.geom(pairs[p][1]).name}",
         "d_th1": hello["d_th1"], "min_distance_ok": bool(dist[i, p] >= hello["d_th1"]),
         "rejected_inputs": rejected, "nan_commands": nans, "mpc_calls": len(solve), "mpc_status_counts": statuses,
         "tick_median_s": float(np.median(ticks)) if ticks else None,
         "wall_time_s": wall, "controller_summary": controller.stats()}
    print(f"  min distance {s['min_distance_m']:.4f} m ({s['min_distance_pair']}), d_th1 = {s['d_th1']}; "
          f"MPC {statuses}; tick without MPC call median {1e6 * (s['tick_median_s'] or 0):.1f} us; wall {wall:.2f} s", flush=True)
    # figures() reads the protocol example's summary keys; give it what it needs
    return s, dist, tool, solve, [model.geom(g).name for g, _ in pairs], None, hello


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="obstacle-avoidance")
    ap.add_argument("--runs", "--run", default="4,0", help="run indices, e.g. 4,0")
    ap.add_argument("--duration", type=float, default=3.0)
    ap.add_argument("--mjcf", default=str(mp.REFERENCE_MJCF) if mp.REFERENCE_MJCF.exists() else "none")
    ap.add_argument("--out", help="output folder (default: out/mujoco-in-process-<scenario>)")
    args = ap.parse_args()
    args.mjcf = None if args.mjcf.lower() == "none" else Path(args.mjcf)
    urdf = mp.Urdf(mp.URDF)
    results = [run(args, int(r), urdf) for r in args.runs.split(",")]
    out = Path(args.out or f"out/mujoco-in-process-{args.scenario}")
    out.mkdir(parents=True, exist_ok=True)
    for r in results:
        mp.figures(out, *r)
    summaries = [r[0] for r in results]
    (out / "summary.json").write_text(json.dumps(summaries, indent=2) + "\n")
    print(f"wrote {out}/summary.json and figures")
    bad = [s for s in summaries if s["nan_commands"] or s["rejected_inputs"]
           or (s["method"] != "fddp-barrier" and not s["min_distance_ok"])]
    for s in bad:
        print(f"FAIL run {s['run']} ({s['label']})", file=sys.stderr)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
