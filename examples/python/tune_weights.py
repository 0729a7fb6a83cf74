"""Tunes ToMPC's weights on Scenario 2 (task-oriented: a lemniscate next to a ball) with Ray
Tune, on a closed-loop objective over a Monte-Carlo set of plants, then compares the tuned
weights with the defaults on held-out plants.

Each trial is one set of weights run on the same `--seeds` plants (masses ±10 %, friction,
torque and sensor noise: a sweep file, docs/sweep.md); its objective is the mean RMS tool
position error over those runs, if every run kept d ≥ d_th1 and had no capped MPC call and
no failed call; otherwise the trial is infeasible (objective = 1 m + the mean error, so the
tuner still sees which infeasible trials were closer). Ray Tune's random search
(BasicVariantGenerator, no extra package) samples the weights log-uniformly, starting from the
defaults. The defaults and the best trial are then run on `--held-out` plants of another seed.

    python examples/python/tune_weights.py --trials 48 --seeds 12 --held-out 48 --out out/tune

Needs `tompc` (pip install ./python) and `ray[tune]`; prints the held-out table and writes
`results.json` into `--out`.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

import tompc

SCENARIO = "task-oriented"
METHOD = "ToMPC"

# The ToMPC defaults of Scenario 2 (configs/scenarios/task-oriented.toml and TompcConfig):
# the translation and rotation weights of Q_m, Q_s on q̇, and ℓ_rep's weight.
DEFAULTS = {"w_position": 100.0, "w_rotation": 10.0, "w_joint_velocity": 0.1, "q_rep": 30.0}

PLANTS = """
[[vary]]
key = "plant.mismatch.mass_scale"
uniform = [0.9, 1.1]
size = 7

[[vary]]
key = "plant.mismatch.viscous_friction"
uniform = [0.3, 0.7]
size = 7

[[vary]]
key = "plant.mismatch.coulomb_friction"
uniform = [0.15, 0.45]
size = 7

[[vary]]
key = "plant.mismatch.torque_noise_std"
uniform = [0.0, 0.2]

[[vary]]
key = "plant.mismatch.position_noise_std"
uniform = [0.0, 1e-4]

[[vary]]
key = "plant.mismatch.seed"
seed = true
"""


def sweep_text(weights: dict[str, float], runs: int, seed: int) -> str:
    """The sweep file of one set of weights on `runs` plants drawn with `seed`."""
    wp, wr = weights["w_position"], weights["w_rotation"]
    return f"""
[sweep]
name = "tune"
base = "{SCENARIO}"
mode = "monte_carlo"
runs = {runs}
seed = {seed}
methods = ["{METHOD}"]
collect = ["min_distance_m", "position_error_rms_m", "position_error_mean_m", "capped_calls",
           "solver_errors", "avg_solve_time_s"]

[set]
"scenario.log_every" = 1000
"controller.weights.motion" = [{wp!r}, {wp!r}, {wp!r}, {wr!r}, {wr!r}, {wr!r}]
"controller.weights.joint_velocity" = {weights["w_joint_velocity"]!r}
"controller.avoidance.q_rep" = {weights["q_rep"]!r}
{PLANTS}
"""


def evaluate(weights: dict[str, float], runs: int, seed: int, threads: int) -> dict[str, Any]:
    """Runs one set of weights on the plants of `seed`; the objective and its parts."""
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "sweep.toml"
        path.write_text(sweep_text(weights, runs, seed))
        rows = tompc.sweep(path, executor="local", num_cpus=threads)
    errors = [r["figures"]["position_error_rms_m"] for r in rows]
    unsafe = sum(
        1
        for r in rows
        if r["error"] is not None or (r["figures"]["min_distance_m"] or 0.0) < r["d_th1"]
    )
    capped = sum(1 for r in rows if (r["figures"]["capped_calls"] or 0) > 0)
    failed = sum(1 for r in rows if r["error"] is not None or r["figures"]["solver_errors"])
    finite = [e for e in errors if e is not None and math.isfinite(e)]
    mean = statistics.fmean(finite) if finite else math.inf
    feasible = unsafe == 0 and capped == 0 and failed == 0 and len(finite) == len(rows)
    return {
        "objective": mean if feasible else 1.0 + mean,
        "feasible": feasible,
        "mean_rms_error_m": mean,
        "max_rms_error_m": max(finite) if finite else math.inf,
        "min_distance_m": min(r["figures"]["min_distance_m"] or 0.0 for r in rows),
        "runs_below_d_th1": unsafe,
        "runs_with_capped_calls": capped,
        "runs_failed": failed,
        "mean_solve_time_s": statistics.fmean(
            r["figures"]["avg_solve_time_s"] or 0.0 for r in rows
        ),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=48, help="weight sets tried")
    parser.add_argument("--seeds", type=int, default=12, help="plants per trial")
    parser.add_argument("--held-out", type=int, default=48, help="held-out plants")
    parser.add_argument("--seed", type=int, default=11, help="the tuning plants' seed")
    parser.add_argument("--held-out-seed", type=int, default=2027)
    parser.add_argument("--cpus", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--out", type=Path, default=Path("out/tune-weights"))
    args = parser.parse_args()

    import ray
    from ray import tune
    from ray.tune.search.basic_variant import BasicVariantGenerator

    ray.init(num_cpus=args.cpus, include_dashboard=False, log_to_driver=False)
    seeds, seed = args.seeds, args.seed

    def trial(config: dict[str, float]) -> None:
        tune.report(evaluate(config, seeds, seed, threads=1))

    space = {
        "w_position": tune.loguniform(30.0, 1000.0),
        "w_rotation": tune.loguniform(1.0, 100.0),
        "w_joint_velocity": tune.loguniform(0.01, 1.0),
        "q_rep": tune.loguniform(5.0, 150.0),
    }
    start = time.perf_counter()
    tuner = tune.Tuner(
        tune.with_resources(trial, {"cpu": 1}),
        param_space=space,
        tune_config=tune.TuneConfig(
            metric="objective",
            mode="min",
            num_samples=args.trials,
            search_alg=BasicVariantGenerator(points_to_evaluate=[DEFAULTS], random_state=1),
        ),
        run_config=tune.RunConfig(
            storage_path=str((args.out / "ray").resolve()), verbose=0, name="tune-weights"
        ),
    )
    results = tuner.fit()
    tuning_s = time.perf_counter() - start
    best = results.get_best_result()
    tuned = {k: float(best.config[k]) for k in DEFAULTS}
    trials = [
        {"config": r.config, **{k: r.metrics.get(k) for k in ("objective", "feasible")}}
        for r in results
        if r.metrics
    ]
    ray.shutdown()

    print(f"{len(trials)} trials in {tuning_s:.0f} s; best objective {best.metrics['objective']:.5f}")
    print(f"{sum(1 for t in trials if t['feasible'])} of {len(trials)} trials feasible")
    held = {
        name: evaluate(w, args.held_out, args.held_out_seed, threads=args.cpus)
        for name, w in (("defaults", DEFAULTS), ("tuned", tuned))
    }
    header = f"{'weights':<9} {'w_pos':>7} {'w_rot':>7} {'w_qd':>7} {'q_rep':>7} {'RMS err mm (mean/max)':>22} {'min d mm':>9} {'<d_th1':>6} {'capped':>6} {'feasible':>8}"
    print(f"held-out: {args.held_out} plants (seed {args.held_out_seed})")
    print(header)
    for name, w in (("defaults", DEFAULTS), ("tuned", tuned)):
        h = held[name]
        print(
            f"{name:<9} {w['w_position']:>7.1f} {w['w_rotation']:>7.2f} {w['w_joint_velocity']:>7.3f} "
            f"{w['q_rep']:>7.1f} {1e3 * h['mean_rms_error_m']:>12.3f}/{1e3 * h['max_rms_error_m']:<9.3f} "
            f"{1e3 * h['min_distance_m']:>9.2f} {h['runs_below_d_th1']:>6} {h['runs_with_capped_calls']:>6} "
            f"{str(h['feasible']):>8}"
        )
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "results.json").write_text(
        json.dumps(
            {
                "scenario": SCENARIO,
                "method": METHOD,
                "trials": args.trials,
                "plants_per_trial": args.seeds,
                "tuning_seed": args.seed,
                "tuning_seconds": tuning_s,
                "defaults": DEFAULTS,
                "tuned": tuned,
                "best_tuning_objective": best.metrics["objective"],
                "held_out": {"plants": args.held_out, "seed": args.held_out_seed, **held},
                "all_trials": trials,
            },
            indent=2,
        )
    )
    print(f"results in {args.out / 'results.json'}")


if __name__ == "__main__":
    main()
