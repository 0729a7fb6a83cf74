"""Overhead of calling tompc from Python: one `Model.rnea` and one `Controller.tick` from
Python against the same Rust call timed inside Rust in the same process (`_rust_*` helpers of
the module), back to back; and the other direction, a cost residual written in Python that the
solver calls back (`Problem.add_python_residual`) against the built-in residual it copies.
Writes the figures, the date and the CPU into `python/BENCHMARKS-python.md`. Target: at most
2 µs per call beyond Rust.

    python python/bench_overhead.py          # after `maturin develop --release` or ci.sh
"""

import pathlib
import statistics
import subprocess
import sys
import time

import numpy as np

# This file sits beside the package's Python sources (python/tompc/), which have no native
# module unless `maturin develop` put one there: import the installed package instead.
HERE = pathlib.Path(__file__).resolve().parent
sys.path = [p for p in sys.path if pathlib.Path(p or ".").resolve() != HERE]
import tompc  # noqa: E402

OUT = HERE / "BENCHMARKS-python.md"


def rnea_figures(n: int = 200_000, repeats: int = 5) -> tuple[float, float]:
    """(Python seconds per call, Rust seconds per call), best of `repeats` each."""
    model = tompc.Model.panda()
    rng = np.random.default_rng(1)
    q, v, a = rng.uniform(-1, 1, (3, model.nv))
    rnea = model.rnea
    py, rust = [], []
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(n):
            rnea(q, v, a)
        py.append((time.perf_counter() - start) / n)
        rust.append(model._rust_rnea_seconds(q, v, a, n))
    return min(py), min(rust)


def tick_figures(steps: int = 3000) -> tuple[float, float, int]:
    """Median seconds of a tick without an MPC call, from Python and inside Rust, over the
    same state sequence (Scenario 1, ADMM T = 30); and the number of ticks compared."""
    ref = tompc.Controller("obstacle-avoidance", run=4)
    dt = ref.info["plant_dt"]
    period = ref.info["mpc_period"]
    q0 = np.array(ref.info["q0"])
    ts = np.arange(steps) * dt
    qs = q0 + 0.01 * np.sin(np.outer(ts, np.arange(1, 8)))
    vs = 0.01 * np.cos(np.outer(ts, np.arange(1, 8)))
    # MPC ticks (on the grid k·period) and the one after are left out of both medians
    phase = np.round(ts / dt).astype(int) % int(round(period / dt))
    plain = phase > 1
    clock = time.perf_counter_ns
    gaps = []
    for _ in range(10_000):
        t0 = clock()
        gaps.append(clock() - t0)
    timer = statistics.median(gaps) * 1e-9
    c = tompc.Controller("obstacle-avoidance", run=4)
    per_tick = np.empty(steps)
    tick = c.tick
    # the arguments made before the loop: the figure is the call, not numpy's row indexing
    args = [(float(t), np.ascontiguousarray(q), np.ascontiguousarray(v)) for t, q, v in zip(ts, qs, vs)]
    for k, (t, q, v) in enumerate(args):
        t0 = clock()
        tick(t, q, v)
        per_tick[k] = (clock() - t0) * 1e-9 - timer
    rust = tompc.Controller("obstacle-avoidance", run=4)._rust_tick_seconds(ts, qs, vs)
    return float(np.median(per_tick[plain])), float(np.median(rust[plain])), int(plain.sum())


def python_residual_figures(n: int = 300, repeats: int = 5) -> dict[str, float]:
    """Seconds: one evaluation of u - g(q) (the Panda, nv = 7) as a Python residual called by
    the solver beyond the built-in `gravity_compensated_control` (from `Problem.cost` over
    T = 30 knots, the rest of the knot the same in both), the Python function's own time, and
    a 10-iteration FDDP solve of the reach with the term built in, from Python with its
    Jacobian, and from Python by central differences (42 calls per knot and derivative)."""
    model = tompc.Model.panda()
    nv, dt, horizon = model.nv, 0.05, 30

    def residual(x, u):
        return u - model.generalized_gravity(x[:nv])

    def jacobian(x, u):
        dg_dq = model.rnea_derivatives(x[:nv], np.zeros(nv), np.zeros(nv))[0]
        return np.hstack([-dg_dq, np.zeros((nv, nv)), np.eye(nv)])

    target = np.eye(4)
    target[:3, :3] = np.diag([1.0, -1.0, -1.0])
    target[:3, 3] = [0.5, 0.2, 0.4]

    def problem(kind: str) -> tompc.Problem:
        p = tompc.Problem(horizon=horizon, dt=dt)
        p.add_cost("placement", "placement", dt * 100.0, frame="panda_hand", target=target)
        p.add_cost("velocity", "joint_velocity", dt)
        if kind == "built_in":
            p.add_cost("effort", "gravity_compensated_control", dt * 0.01)
        else:
            p.add_python_residual("effort", residual, nv, weight=dt * 0.01,
                                  jacobian=jacobian if kind == "analytic" else None)
        p.add_cost("placement", "placement", 1000.0, terminal=True, frame="panda_hand",
                   target=target)
        return p

    problems = {k: problem(k) for k in ["built_in", "analytic", "fd"]}
    ref = problems["built_in"].solve("fddp")
    xs, us = ref.xs, ref.us

    def best(f, count: int) -> float:
        times = []
        for _ in range(repeats):
            start = time.perf_counter()
            for _ in range(count):
                f()
            times.append((time.perf_counter() - start) / count)
        return min(times)

    cost_built_in = best(lambda: problems["built_in"].cost(xs, us), n)
    cost_python = best(lambda: problems["analytic"].cost(xs, us), n)
    x, u = np.ascontiguousarray(xs[3]), np.ascontiguousarray(us[3])
    function = best(lambda: residual(x, u), 100 * n)
    solves = {k: best(lambda p=p: p.solve("fddp", max_iterations=10), 3) for k, p in problems.items()}
    return {
        "per_call": (cost_python - cost_built_in) / horizon,
        "function": function,
        "solve_built_in": solves["built_in"],
        "solve_analytic": solves["analytic"],
        "solve_fd": solves["fd"],
    }


def cpu() -> str:
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True, check=True).stdout
        return " ".join(next(l for l in out.splitlines() if "Model name" in l).split())
    except (OSError, subprocess.CalledProcessError, StopIteration):
        return "Model name: (lscpu unavailable)"


def main() -> None:
    r_py, r_rust = rnea_figures()
    t_py, t_rust, n_ticks = tick_figures()
    res = python_residual_figures()
    when = subprocess.run(["date", "-u"], capture_output=True, text=True).stdout.strip()
    us = 1e6
    rows = [
        ("`Model.rnea(q, v, a)` (Panda, nv = 7)", r_py, r_rust),
        (f"`Controller.tick(t, q, v)` without an MPC call (median of {n_ticks})", t_py, t_rust),
    ]
    lines = [
        "# Python bindings: call overhead",
        "",
        "Measured by `python/bench_overhead.py` (`tompc` built by `maturin build --release`):",
        "the Python call and the same Rust call timed inside Rust in the same process, back to",
        "back. RNEA: best of 5 loops of 200 000 calls (the Python figure includes the loop);",
        "tick: Scenario 1's ADMM T = 30 controller over one state sequence, the ticks that",
        "make no MPC call, timer cost subtracted. Target: ≤ 2 µs beyond Rust.",
        "",
        f"- date: {when}",
        f"- CPU: {cpu()}",
        f"- Python {'.'.join(map(str, sys.version_info[:3]))}, numpy {np.__version__}, tompc {tompc.__version__}",
        "",
        "| call | from Python [µs] | in Rust [µs] | overhead [µs] |",
        "|---|---|---|---|",
    ]
    for name, py, rust in rows:
        lines.append(f"| {name} | {py * us:.3f} | {rust * us:.3f} | {(py - rust) * us:.3f} |")
    ms = 1e3
    lines += [
        "",
        "## A cost residual written in Python",
        "",
        "`Problem.add_python_residual`: the solver calls the Python function back at every knot",
        "and evaluation (the GIL held through the solve). Here u − g(q) on the Panda, the copy of",
        "the built-in `gravity_compensated_control`; the extra time per evaluation is measured",
        "through `Problem.cost` over T = 30 knots (best of 5), the solves are the reach with",
        "that term, 10 FDDP iterations (best of 3).",
        "",
        "| | µs |",
        "|---|---|",
        f"| one evaluation beyond the built-in residual (Python call, two arrays in, one out) | {res['per_call'] * us:.2f} |",
        f"| of which the Python function itself (`u - model.generalized_gravity(q)`) | {res['function'] * us:.2f} |",
        "",
        "| 10 FDDP iterations, T = 30 | ms |",
        "|---|---|",
        f"| built-in residual | {res['solve_built_in'] * ms:.2f} |",
        f"| Python residual with its Jacobian | {res['solve_analytic'] * ms:.2f} |",
        f"| Python residual, central differences (2 (nx + nu) = 42 calls per knot and derivative) | {res['solve_fd'] * ms:.2f} |",
        "",
    ]
    text = "\n".join(lines)
    OUT.write_text(text)
    print(text)


if __name__ == "__main__":
    main()
