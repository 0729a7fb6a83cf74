"""Type stubs of tompc.sweeps."""

from os import PathLike
from typing import Any

__all__ = ["sweep", "sweep_info"]

def sweep_info(file: str | PathLike[str]) -> dict[str, Any]:
    """The sweep file's layout (name, runs, base, methods, keys, collect, timing)."""

def sweep(
    file: str | PathLike[str],
    ray_address: str | None = None,
    *,
    executor: str = "ray",
    num_cpus: int | None = None,
    out_dir: str | PathLike[str] | None = None,
) -> list[dict[str, Any]]:
    """Runs a sweep file (Ray tasks, or Rust's thread pool); its rows in run order."""
