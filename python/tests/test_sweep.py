"""tompc.sweep: a 16-run Monte-Carlo sweep of a short Scenario 1 through Ray (a local instance
with 2 CPUs) and through Rust's thread pool (what `tompc sweep` runs) gives the same rows run
by run; only the wall-clock figures may differ."""

from __future__ import annotations

import csv
import os
import subprocess
from pathlib import Path
from typing import Any

import pytest

import tompc

SWEEP = """
[sweep]
name = "short-scenario1"
base = "obstacle-avoidance"
mode = "monte_carlo"
runs = 16
seed = 3
methods = ["FDDP σ=2 T=10", "ADMM ρ=2 T=30"]
collect = ["min_distance_m", "position_error_rms_m", "avg_iterations", "capped_calls",
           "avg_solve_time_s"]

[set]
"scenario.duration" = 0.5
"scenario.log_every" = 100

[[vary]]
key = "plant.mismatch.mass_scale"
uniform = [0.9, 1.1]
size = 7

[[vary]]
key = "plant.mismatch.viscous_friction"
uniform = [0.3, 0.7]
size = 7

[[vary]]
key = "plant.mismatch.torque_noise_std"
uniform = [0.0, 0.2]

[[vary]]
key = "plant.mismatch.seed"
seed = true
"""


@pytest.fixture(scope="module")
def sweep_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("sweep") / "short.toml"
    path.write_text(SWEEP)
    return path


def without_timing(rows: list[dict[str, Any]], timing: list[str]) -> list[dict[str, Any]]:
    out = []
    for r in rows:
        r = dict(r)
        r["figures"] = {k: v for k, v in r["figures"].items() if k not in timing}
        out.append(r)
    return out


def test_info_and_bad_keys(sweep_file: Path, tmp_path: Path) -> None:
    info = tompc.sweep_info(sweep_file)
    assert info["runs"] == 16
    assert info["methods"] == ["FDDP σ=2 T=10", "ADMM ρ=2 T=30"]
    assert "avg_solve_time_s" in info["timing"]
    bad = tmp_path / "bad.toml"
    bad.write_text(SWEEP.replace("plant.mismatch.seed", "plant.mismatch.sead"))
    with pytest.raises(tompc.InputError, match="plant.mismatch.sead"):
        tompc.sweep_info(bad)


def ray_module() -> Any:
    # CI installs ray (python/ci.sh): there a missing ray is a failure, not a skip
    if os.environ.get("CI"):
        import ray

        return ray
    return pytest.importorskip("ray")


def test_ray_rows_equal_the_thread_pool_rows(sweep_file: Path, tmp_path: Path) -> None:
    ray = ray_module()
    timing = tompc.sweep_info(sweep_file)["timing"]
    local = tompc.sweep(sweep_file, executor="local", num_cpus=2, out_dir=tmp_path / "local")
    try:
        on_ray = tompc.sweep(sweep_file, num_cpus=2, out_dir=tmp_path / "ray")
    finally:
        ray.shutdown()
    assert len(local) == len(on_ray) == 32
    assert [(r["index"], r["run"]) for r in on_ray] == [
        (i, m) for i in range(16) for m in ("FDDP σ=2 T=10", "ADMM ρ=2 T=30")
    ]
    assert all(r["error"] is None for r in on_ray)
    # every figure but the wall-clock ones, to the bit
    assert without_timing(on_ray, timing) == without_timing(local, timing)
    # the runs differ: each got its own plant
    d = [r["figures"]["min_distance_m"] for r in on_ray if r["run"] == "ADMM ρ=2 T=30"]
    assert len(set(d)) == 16
    # the same CSV from both, but for the timing column
    tables = []
    for name in ("local", "ray"):
        with open(tmp_path / name / "sweep.csv", newline="") as f:
            rows = list(csv.DictReader(f))
        tables.append([{k: v for k, v in r.items() if k not in timing} for r in rows])
    assert tables[0] == tables[1]
    assert (tmp_path / "ray" / "summary.json").is_file()


def tompc_binary() -> Path | None:
    # the release `tompc` (.ci/run builds it before the Python bindings' tests)
    given = os.environ.get("TOMPC_BIN")
    path = Path(given) if given else Path(__file__).resolve().parents[2] / "target/release/tompc"
    return path if path.is_file() else None


def test_ray_rows_equal_the_command_line_rows(sweep_file: Path, tmp_path: Path) -> None:
    ray = ray_module()
    binary = tompc_binary()
    if binary is None:
        if os.environ.get("CI"):
            pytest.fail("no release tompc binary (set TOMPC_BIN)")
        pytest.skip("no release tompc binary")
    timing = tompc.sweep_info(sweep_file)["timing"]
    try:
        tompc.sweep(sweep_file, num_cpus=2, out_dir=tmp_path / "ray")
    finally:
        ray.shutdown()
    subprocess.run(
        [str(binary), "sweep", str(sweep_file), "--out", str(tmp_path / "cli"), "--quiet", "-j", "2"],
        check=True,
        stdout=subprocess.DEVNULL,
    )
    tables = []
    for name in ("cli", "ray"):
        with open(tmp_path / name / "sweep.csv", newline="") as f:
            rows = list(csv.DictReader(f))
        tables.append([{k: v for k, v in r.items() if k not in timing} for r in rows])
    assert len(tables[0]) == 32
    assert tables[0] == tables[1]


def test_one_run_is_the_sweeps_row(sweep_file: Path) -> None:
    local = tompc.sweep(sweep_file, executor="local", num_cpus=1)
    timing = tompc.sweep_info(sweep_file)["timing"]
    one = tompc._tompc._sweep_run(str(sweep_file), 5)
    assert without_timing(one, timing) == without_timing(local[10:12], timing)
    with pytest.raises(tompc.InputError, match="no run 16"):
        tompc._tompc._sweep_run(str(sweep_file), 16)
