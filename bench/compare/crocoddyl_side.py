#!/usr/bin/env python3
"""Crocoddyl side of the tompc-vs-Crocoddyl comparison.

Normally started by bench/compare/run.sh, which makes the venv
(pin==4.0.0 crocoddyl==3.2.1 example-robot-data) and writes example-robot-data's Panda
URDF to a temporary file. By hand:
    /tmp/pinvenv/bin/python bench/compare/crocoddyl_side.py --urdf /tmp/panda.urdf [--json OUT]
        [--horizons 10,30,50,100] [--write-reference]

The problem (the Rust side must build exactly this):
  * model: the URDF given, finger joints panda_finger_joint1/2 locked at 0
    (pinocchio.buildReducedModel), 7 DoF, gravity (0, 0, -9.81), full actuation u = tau.
  * dynamics: crocoddyl.DifferentialActionModelFreeFwdDynamics (ABA) integrated by
    crocoddyl.IntegratedActionModelEuler, dt = 0.05. NOTE: Crocoddyl's "Euler" is the
    semi-implicit (symplectic) form
        v+ = v + dt*a,   q+ = q + dt*v + dt^2*a  (= q + dt*v+),   a = ABA(q, v, u),
    not the textbook explicit q+ = q + dt*v. To reproduce the final costs the other side
    must integrate the same way (this script checks the formula at start-up).
  * horizon T running knots + 1 terminal knot, x0 = (q0, 0),
    q0 = (0, -0.785, 0, -2.356, 0, 1.571, 0.785).
  * running cost per knot: dt * [ 100 * 1/2 ||log6(M_ref^-1 M_hand(q))||^2
                                  + 1 * 1/2 ||v||^2 + 0.01 * 1/2 ||u||^2 ]
      - placement: ResidualModelFramePlacement, frame panda_hand,
        M_ref = (R = rpy(pi, 0, 0), t = (0.5, 0.2, 0.4)), log6 = Pinocchio's SE(3) log
        of M_ref^-1 * M (6 residuals, linear first);
      - velocity: ResidualModelState with ActivationModelWeightedQuad, weights 0 on the
        7 configuration rows and 1 on the 7 velocity rows, reference (q0, 0), i.e.
        1/2 ||v||^2;
      - control: ResidualModelControl (reference 0), 1/2 ||u||^2.
    Running costs are multiplied by dt (IntegratedActionModelEuler scales the cost).
  * terminal cost (not scaled by dt): 1000 * 1/2 ||log6(...)||^2 + 1 * 1/2 ||v||^2.
  * warm start: xs = [x0] * (T+1), us = [g(q0)] * T (g = computeGeneralizedGravity),
    solver crocoddyl.SolverFDDP, is_feasible = False, default settings (th_stop 1e-9,
    reg_init = reg_min = 1e-9, th_acceptStep 0.1, ...), maxiter 1000.
    Crocoddyl 3.x stops when |d1 + d2/2| (expected improvement) < th_stop.
Reported per T: iterations, converged flag, final cost, initial cost (warm start, after
calc), mean time per FDDP iteration (total solve time / iterations over repeated solves),
time of one problem.calc + problem.calcDiff over the horizon (model evaluation alone, at the
warm start), and each of them separately; wall-clock means (and minima) and process CPU-time
means (*_cpu_*: insensitive to other processes preempting this one on a loaded machine).
"""
import argparse
import json
import os
import platform
import statistics
import sys
import time

import numpy as np
import pinocchio as pin
import crocoddyl

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from machine import cpu_model  # noqa: E402

Q0 = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])
DT = 0.05
W_PLACE_RUN, W_PLACE_TERM, W_VEL, W_CTRL = 100.0, 1000.0, 1.0, 0.01
M_REF = pin.SE3(pin.rpy.rpyToMatrix(np.pi, 0.0, 0.0), np.array([0.5, 0.2, 0.4]))
HAND = "panda_hand"
MAXITER = 1000


def load_model(urdf):
    full = pin.buildModelFromUrdf(urdf)
    lock = [full.getJointId(j) for j in ("panda_finger_joint1", "panda_finger_joint2") if full.existJointName(j)]
    model = pin.buildReducedModel(full, lock, pin.neutral(full)) if lock else full
    assert model.nq == 7 and model.nv == 7, model
    return model


def build_problem(model, T, q0=None):
    q0 = Q0 if q0 is None else np.asarray(q0, dtype=float)
    state = crocoddyl.StateMultibody(model)
    actuation = crocoddyl.ActuationModelFull(state)
    nu = actuation.nu
    fid = model.getFrameId(HAND)
    x0 = np.concatenate([q0, np.zeros(model.nv)])

    def placement():
        return crocoddyl.CostModelResidual(state, crocoddyl.ResidualModelFramePlacement(state, fid, M_REF, nu))

    def velocity():
        w = np.concatenate([np.zeros(model.nv), np.ones(model.nv)])
        return crocoddyl.CostModelResidual(state, crocoddyl.ActivationModelWeightedQuad(w),
                                           crocoddyl.ResidualModelState(state, x0, nu))

    run_costs = crocoddyl.CostModelSum(state, nu)
    run_costs.addCost("placement", placement(), W_PLACE_RUN)
    run_costs.addCost("velocity", velocity(), W_VEL)
    run_costs.addCost("control", crocoddyl.CostModelResidual(state, crocoddyl.ResidualModelControl(state, nu)), W_CTRL)
    term_costs = crocoddyl.CostModelSum(state, nu)
    term_costs.addCost("placement", placement(), W_PLACE_TERM)
    term_costs.addCost("velocity", velocity(), W_VEL)

    running = crocoddyl.IntegratedActionModelEuler(
        crocoddyl.DifferentialActionModelFreeFwdDynamics(state, actuation, run_costs), DT)
    terminal = crocoddyl.IntegratedActionModelEuler(
        crocoddyl.DifferentialActionModelFreeFwdDynamics(state, actuation, term_costs), 0.0)
    problem = crocoddyl.ShootingProblem(x0, [running] * T, terminal)
    u0 = pin.computeGeneralizedGravity(model, model.createData(), q0)
    return problem, x0, u0


def check_integrator(model):
    problem, x0, u0 = build_problem(model, 1)
    m, d = problem.runningModels[0], problem.runningDatas[0]
    rng = np.random.default_rng(1)
    x = np.concatenate([pin.randomConfiguration(model), rng.uniform(-1, 1, 7)])
    u = rng.uniform(-5, 5, 7)
    m.calc(d, x, u)
    a = pin.aba(model, model.createData(), x[:7], x[7:], u)
    expect = np.concatenate([x[:7] + DT * x[7:] + DT * DT * a, x[7:] + DT * a])
    err = np.abs(d.xnext - expect).max()
    assert err < 1e-12, f"Crocoddyl's Euler step is not the documented semi-implicit form (err {err})"


def solve_once(problem, x0, u0, T):
    solver = crocoddyl.SolverFDDP(problem)
    xs, us = [x0.copy() for _ in range(T + 1)], [u0.copy() for _ in range(T)]
    t0, c0 = time.perf_counter(), time.process_time()
    converged = solver.solve(xs, us, MAXITER, False)
    return solver, converged, time.perf_counter() - t0, time.process_time() - c0


def run_horizon(model, T, min_seconds):
    problem, x0, u0 = build_problem(model, T)
    if hasattr(problem, "nthreads"):
        try:
            problem.nthreads = 1
        except Exception:
            pass
    xs, us = [x0.copy() for _ in range(T + 1)], [u0.copy() for _ in range(T)]
    initial_cost = problem.calc(xs, us)

    solver, converged, _, _ = solve_once(problem, x0, u0, T)  # also warms up
    iters, final_cost, stop = int(solver.iter), float(solver.cost), float(solver.stop)
    xT = solver.xs[-1]
    d = model.createData()
    pin.framesForwardKinematics(model, d, xT[:7])
    hand_T = d.oMf[model.getFrameId(HAND)]

    per_iter, per_iter_cpu, total, reps = [], [], 0.0, 0
    while total < min_seconds or reps < 5:
        s, _, dt, dc = solve_once(problem, x0, u0, T)
        assert int(s.iter) == iters and abs(s.cost - final_cost) <= 1e-12 * abs(final_cost)
        per_iter.append(dt / max(iters, 1))
        per_iter_cpu.append(dc / max(iters, 1))
        total += dt
        reps += 1

    def mean_time(fn, min_s=0.5, batch=10):
        """(wall mean, wall min, CPU mean) seconds per call, over batches of `batch` calls."""
        fn()
        t, wall, cpu = 0.0, [], []
        while t < min_s or len(wall) < 10:
            t0, c0 = time.perf_counter(), time.process_time()
            for _ in range(batch):
                fn()
            dt, dc = (time.perf_counter() - t0) / batch, (time.process_time() - c0) / batch
            wall.append(dt)
            cpu.append(dc)
            t += dt * batch
        return statistics.mean(wall), min(wall), statistics.mean(cpu)

    calc_mean, _, calc_cpu = mean_time(lambda: problem.calc(xs, us))
    diff_mean, _, diff_cpu = mean_time(lambda: problem.calcDiff(xs, us))
    both_mean, both_min, both_cpu = mean_time(lambda: (problem.calc(xs, us), problem.calcDiff(xs, us)))
    return {
        "T": T, "iterations": iters, "converged": bool(converged), "stop": stop,
        "final_cost": final_cost, "initial_cost": float(initial_cost),
        "final_hand_translation": hand_T.translation.tolist(),
        "mean_time_per_iteration_ms": 1e3 * statistics.mean(per_iter),
        "min_time_per_iteration_ms": 1e3 * min(per_iter),
        "cpu_time_per_iteration_ms": 1e3 * statistics.mean(per_iter_cpu),
        "solve_repeats": reps,
        "calc_calcdiff_ms": 1e3 * both_mean, "calc_calcdiff_min_ms": 1e3 * both_min,
        "calc_calcdiff_cpu_ms": 1e3 * both_cpu,
        "calc_ms": 1e3 * calc_mean, "calcdiff_ms": 1e3 * diff_mean,
        "calc_cpu_ms": 1e3 * calc_cpu, "calcdiff_cpu_ms": 1e3 * diff_cpu,
        "nthreads": int(getattr(problem, "nthreads", 1)),
    }


def machine():
    return {"cpu": cpu_model(), "nproc": os.cpu_count(), "python": platform.python_version(),
            "pinocchio": pin.__version__, "crocoddyl": crocoddyl.__version__, "loadavg": list(os.getloadavg())}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--urdf", required=True, help="Panda URDF (example-robot-data's, written to a temp file by run.sh)")
    ap.add_argument("--horizons", default="10,30,50,100")
    ap.add_argument("--min-seconds", type=float, default=2.0, help="minimum total solve time measured per T")
    ap.add_argument("--json", default=None, help="write the full results here")
    ap.add_argument("--write-reference", action="store_true",
                    help="also (re)write bench/compare/crocoddyl_reference.json")
    args = ap.parse_args()
    model = load_model(args.urdf)
    check_integrator(model)
    out = {"side": "crocoddyl", "date_utc": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()), "machine": machine(),
           "problem": {"dt": DT, "q0": Q0.tolist(), "frame": HAND,
                       "M_ref": {"rotation": M_REF.rotation.tolist(), "translation": M_REF.translation.tolist()},
                       "weights": {"placement_running": W_PLACE_RUN, "placement_terminal": W_PLACE_TERM,
                                   "velocity": W_VEL, "control": W_CTRL},
                       "integrator": "crocoddyl IntegratedActionModelEuler: v+ = v + dt*a, q+ = q + dt*v + dt^2*a",
                       "running_cost_scaled_by_dt": True, "solver": "FDDP", "maxiter": MAXITER, "th_stop": 1e-9},
           "results": []}
    for T in (int(t) for t in args.horizons.split(",")):
        r = run_horizon(model, T, args.min_seconds)
        out["results"].append(r)
        print(json.dumps(r), flush=True)
    out["machine"]["loadavg_end"] = list(os.getloadavg())
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=1)
    if args.write_reference:
        ref_path = os.path.join(os.path.dirname(os.path.abspath(__file__)), "crocoddyl_reference.json")
        with open(ref_path, "w") as fh:
            json.dump(out, fh, indent=1)
            fh.write("\n")
        print(f"wrote {ref_path}")


if __name__ == "__main__":
    main()
