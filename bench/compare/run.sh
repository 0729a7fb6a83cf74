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
# ROUNDS=N (default 1) runs the two sides alternately N times and adds a table of the
# per-round ratios and of the fastest solves over all rounds (for a machine whose load varies).
set -euo pipefail

HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
REPO="$(cd "$HERE/../.." && pwd)"
VENV="${TOMPC_COMPARE_VENV:-/tmp/tompc-compare-venv}"
HORIZONS="${HORIZONS:-10,30,50,100}"
ROUNDS="${ROUNDS:-1}"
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

# ---- 3./4. the two sides, alternately, ROUNDS times -----------------------------
echo "== machine: $(lscpu | grep 'Model name' | sed 's/Model name: *//'), nproc $(nproc), $(date -u '+%Y-%m-%d %H:%M UTC')" >&2
CROC_JSONS=""; RUST_JSONS=""
for round in $(seq 1 "$ROUNDS"); do
  echo "== round $round of $ROUNDS: Crocoddyl side (crocoddyl_side.py), T in $HORIZONS" >&2
  CROC_JSON="$WORK/crocoddyl-$round.json"
  ROUND_REF=""; if [[ $round == 1 ]]; then ROUND_REF="$UPDATE_REF"; fi
  "$PY" "$HERE/crocoddyl_side.py" --urdf "$URDF" --horizons "$HORIZONS" --json "$CROC_JSON" \
      $ROUND_REF >&2
  CROC_JSONS="$CROC_JSONS${CROC_JSONS:+,}$CROC_JSON"
  # The tompc side: examples/examples/compare.rs, the problem documented at the top of
  # crocoddyl_side.py, writing {"side": "tompc", "results": [{"T", "iterations", "final_cost",
  #   "mean_time_per_iteration_ms", "min_time_per_iteration_ms", "calc_calcdiff_ms", ...}]}
  # (the Crocoddyl side's keys; missing keys are shown as "-").
  RUST_JSON="$WORK/tompc-$round.json"
  echo "== round $round of $ROUNDS: tompc side (cargo run --release -p tompc-examples --example compare)" >&2
  (cd "$REPO" && cargo run --release -q -p tompc-examples --example compare -- \
      --urdf "$URDF" --horizons "$HORIZONS" --json "$RUST_JSON") >&2 || {
    echo "== the tompc side failed; Crocoddyl figures only" >&2; rm -f "$RUST_JSON"; }
  if [[ -f "$RUST_JSON" ]]; then RUST_JSONS="$RUST_JSONS${RUST_JSONS:+,}$RUST_JSON"; fi
done

"$PY" "$HERE/combine.py" "$CROC_JSONS" "$RUST_JSONS"
