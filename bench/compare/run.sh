#!/usr/bin/env bash
# tompc vs Crocoddyl on the same Panda problem. One command from a clean clone:
#     bench/compare/run.sh [--update-reference]
# 1. makes (or reuses) a Python venv with pin==4.0.0 crocoddyl==3.2.1 example-robot-data
#    (newer pin breaks that crocoddyl wheel); override the place with TOMPC_COMPARE_VENV;
# 2. writes the Panda URDF shipped by example-robot-data to a temporary file (never
#    committed; both sides read that same file);
# 3. runs the Crocoddyl side (bench/compare/crocoddyl_side.py) for T in HORIZONS;
# 4. runs the Rust side, if it exists, and prints a table with both figures and ratios.
# --update-reference also rewrites bench/compare/crocoddyl_reference.json.
set -euo pipefail

HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
REPO="$(cd "$HERE/../.." && pwd)"
VENV="${TOMPC_COMPARE_VENV:-/tmp/tompc-compare-venv}"
HORIZONS="${HORIZONS:-10,30,50,100}"
UPDATE_REF=""
[[ "${1:-}" == "--update-reference" ]] && UPDATE_REF="--write-reference"

# ---- 1. Python environment -------------------------------------------------------
if ! "$VENV/bin/python" -c "import pinocchio, crocoddyl, example_robot_data" 2>/dev/null; then
  echo "== creating venv $VENV (pin==4.0.0 crocoddyl==3.2.1 example-robot-data)" >&2
  python3 -m venv "$VENV"
  "$VENV/bin/pip" install -q pin==4.0.0 crocoddyl==3.2.1 example-robot-data
fi
PY="$VENV/bin/python"

# ---- 2. the other project's Panda URDF, in a temporary file ----------------------------
WORK="$(mktemp -d /tmp/tompc-compare.XXXXXX)"
trap 'rm -rf "$WORK"' EXIT
URDF="$WORK/panda.urdf"
"$PY" - "$URDF" <<'PYEOF'
import shutil, sys
import example_robot_data as erd
shutil.copyfile(erd.load("panda").urdf, sys.argv[1])
PYEOF

# ---- 3. Crocoddyl side ----------------------------------------------------------
echo "== machine: $(lscpu | grep 'Model name' | sed 's/Model name: *//'), nproc $(nproc), $(date -u '+%Y-%m-%d %H:%M UTC')" >&2
echo "== Crocoddyl side (crocoddyl_side.py), T in $HORIZONS" >&2
"$PY" "$HERE/crocoddyl_side.py" --urdf "$URDF" --horizons "$HORIZONS" --json "$WORK/crocoddyl.json" $UPDATE_REF >&2

# ---- 4. Rust side -----------------------------------------------------------------
# HOOK: the tompc side. Expected interface of the example (to be written in
# examples/examples/compare.rs):
#   cargo run --release -p tompc-examples --example compare -- \
#       --urdf FILE --horizons 10,30,50,100 --json OUT
# building the problem documented at the top of crocoddyl_side.py and writing
#   {"side": "tompc", "results": [{"T", "iterations", "final_cost",
#     "mean_time_per_iteration_ms", "calc_calcdiff_ms",
#     optional: "cpu_time_per_iteration_ms", "calc_calcdiff_cpu_ms" (process CPU time)}, ...]}
# (same keys as the Crocoddyl side; missing keys are shown as "-").
RUST_JSON="$WORK/tompc.json"
if [[ -f "$REPO/examples/examples/compare.rs" ]]; then
  echo "== tompc side (cargo run --release -p tompc-examples --example compare)" >&2
  (cd "$REPO" && cargo run --release -q -p tompc-examples --example compare -- \
      --urdf "$URDF" --horizons "$HORIZONS" --json "$RUST_JSON") >&2 || {
    echo "== the tompc side failed; Crocoddyl figures only" >&2; rm -f "$RUST_JSON"; }
else
  echo "== tompc side missing (no examples/examples/compare.rs): Crocoddyl figures only" >&2
fi
# END HOOK

"$PY" "$HERE/combine.py" "$WORK/crocoddyl.json" "$RUST_JSON"
