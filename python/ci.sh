#!/usr/bin/env bash
# CI of the Python bindings, called by .ci/run: formatting and lints of the binding
# crate, the Rust side's reference values (tests/fixtures/rust_values.json, regenerated from the
# tree under test), a venv under target/python-venv with maturin, numpy, pytest, mypy and the
# examples' requirements and Ray, the package built by maturin and installed as a wheel, the stubs
# checked by mypy's stubtest, the three examples of examples/python/ that use the bindings (short
# runs), then pytest (last, so its summary closes the output). Needs only python3 (>= 3.11)
# with venv and pip, and a Rust toolchain; crates.io and PyPI reachable.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
repo="$(cd "$here/.." && pwd)"
cd "$here"
# The repository's own target dir: the dependencies the root workspace built are reused.
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$repo/target}"

cargo fmt --all -- --check
cargo clippy --workspace --all-targets -- -D warnings
# The Rust side's values that the tests compare with (kernels, solves, a recorded closed loop).
cargo run --release -q -p tompc-python-fixtures

venv="${TOMPC_PYTHON_VENV:-$repo/target/python-venv}"
if [ ! -x "$venv/bin/python" ]; then
    python3 -m venv "$venv"
fi
# Ray (with Tune) for tompc.sweep's Ray executor and its test (tests/test_sweep.py) and the
# weight-tuning example; pinned: ~2 min and ~650 MB in a fresh venv.
"$venv/bin/pip" install -q --disable-pip-version-check "maturin>=1.9.4,<2" numpy pytest mypy \
    "ray[tune]==2.60.0" -r "$repo/examples/python/requirements.txt"
rm -rf "$CARGO_TARGET_DIR/wheels"
"$venv/bin/maturin" build --release -q -i "$venv/bin/python" -o "$CARGO_TARGET_DIR/wheels"
"$venv/bin/pip" install -q --disable-pip-version-check --force-reinstall --no-deps \
    "$CARGO_TARGET_DIR"/wheels/tompc-*.whl
# Run from tests/ so `import tompc` is the installed wheel, not the source folder.
cd "$here/tests"
# The stubs (tompc/__init__.pyi) against the module: every name and signature must agree.
"$venv/bin/python" -m mypy.stubtest --ignore-disjoint-bases tompc
# The three examples, briefly: they exit non-zero on a failure of their own checks.
out="$CARGO_TARGET_DIR/python-examples"
"$venv/bin/python" "$repo/examples/python/reach_three_ways.py" --out "$out/reach-three-ways.png"
"$venv/bin/python" "$repo/examples/python/own_mpc.py" --duration 2 --out "$out/own-mpc.png"
"$venv/bin/python" "$repo/examples/python/mujoco_in_process.py" --runs 4 --duration 0.5 \
    --out "$out/mujoco"
exec "$venv/bin/python" -m pytest -q .
