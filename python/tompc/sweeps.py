"""Sweeps from Python: the runs of a sweep file (docs/sweep.md) as Ray tasks, or on Rust's
thread pool as ``tompc sweep`` runs them.

A run's values depend only on the sweep's seed and the run's index, and each run is one
deterministic closed loop, so every executor gives the same rows run by run; only the
wall-clock figures (``info["timing"]``: solve times) differ between executions.
"""

from __future__ import annotations

import json
import os
from os import PathLike
from typing import Any

from . import _tompc

__all__ = ["sweep", "sweep_info"]


def sweep_info(file: str | PathLike[str]) -> dict[str, Any]:
    """The sweep file's layout: ``name``, ``runs``, ``base``, ``methods`` (run labels),
    ``keys`` (varied), ``collect`` (figures) and ``timing`` (the wall-clock figures)."""
    info: dict[str, Any] = _tompc._sweep_info(os.fspath(file))
    return info


def _run_one(path: str, index: int) -> list[dict[str, Any]]:
    """One run's rows (the body of a Ray task; imports tompc in the worker)."""
    from tompc import _tompc as native

    rows: list[dict[str, Any]] = native._sweep_run(path, index)
    return rows


def sweep(
    file: str | PathLike[str],
    ray_address: str | None = None,
    *,
    executor: str = "ray",
    num_cpus: int | None = None,
    out_dir: str | PathLike[str] | None = None,
) -> list[dict[str, Any]]:
    """Runs a sweep file and returns its rows in run order (one dict per run and method:
    ``index``, ``seed``, ``run``, ``method``, ``values``, ``d_th1``, ``figures``, ``error``).

    ``executor="ray"`` (the default) runs each closed-loop run as a Ray task: on a local
    Ray instance with ``num_cpus`` CPUs (default: all cores) when ``ray_address`` is None, on
    the cluster at ``ray_address`` otherwise (``"auto"``, ``"ray://host:10001"``...; the
    workers need ``tompc`` installed and the sweep file and its base scenario at the same
    path). A Ray instance already started in this process is used as it is.
    ``executor="local"`` runs the sweep on Rust's thread pool (``num_cpus`` threads, default
    one per core), exactly as ``tompc sweep FILE`` does. With ``out_dir`` the rows are also
    written there as ``sweep.csv`` and ``summary.json`` (the same files as ``tompc sweep``'s,
    without its figures).
    """
    path = os.path.abspath(os.fspath(file))
    info = sweep_info(path)
    if executor == "local":
        if ray_address is not None:
            raise _tompc.InputError("ray_address is for executor='ray'")
        rows: list[dict[str, Any]] = _tompc._sweep_local(path, num_cpus or 0)
    elif executor == "ray":
        rows = _ray_rows(path, int(info["runs"]), ray_address, num_cpus)
    else:
        raise _tompc.InputError(f"executor must be 'ray' or 'local', got {executor!r}")
    if out_dir is not None:
        _tompc._sweep_write(path, json.dumps(rows), os.fspath(out_dir))
    return rows


def _ray_rows(
    path: str, runs: int, address: str | None, num_cpus: int | None
) -> list[dict[str, Any]]:
    try:
        import ray
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise _tompc.InputError(
            "tompc.sweep(executor='ray') needs the `ray` package (pip install 'ray[tune]')"
        ) from e
    if not ray.is_initialized():
        if address is None:
            ray.init(
                num_cpus=num_cpus or os.cpu_count() or 1,
                include_dashboard=False,
                log_to_driver=False,
            )
        else:
            ray.init(address=address, log_to_driver=False)
    task = ray.remote(num_cpus=1)(_run_one)
    futures = [task.remote(path, i) for i in range(runs)]
    # ray.get keeps the order of the futures: run order, whichever finished first
    per_run: list[list[dict[str, Any]]] = ray.get(futures)
    return [row for rows in per_run for row in rows]
