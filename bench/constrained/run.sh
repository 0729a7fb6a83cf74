#!/usr/bin/env bash
# Regenerates problems/tests/fixtures/constrained_reach.json: the constrained Panda
# reach solved by mim-solvers' CSQP and Crocoddyl's BoxFDDP. One command from a clean clone:
#     bench/constrained/run.sh [--timing-only | --unseen | --check-plan CASE PLAN.json]
# Makes (or reuses) the venv of bench/compare/run.sh, with mim-solvers added; the venv's
# place can be overridden with TOMPC_COMPARE_VENV.
set -euo pipefail
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
REPO="$(cd "$HERE/../.." && pwd)"
VENV="${TOMPC_COMPARE_VENV:-/tmp/tompc-compare-venv}"
if ! "$VENV/bin/python" -c "import pinocchio, crocoddyl, mim_solvers, example_robot_data" 2>/dev/null; then
  echo "== creating venv $VENV (pin==4.0.0 crocoddyl==3.2.1 mim-solvers==0.3.0 example-robot-data)" >&2
  python3 -m venv "$VENV"
  "$VENV/bin/pip" install -q pin==4.0.0 crocoddyl==3.2.1 mim-solvers==0.3.0 example-robot-data
fi
export OMP_NUM_THREADS=1  # one thread, as the tompc side
WORK="$(mktemp -d /tmp/tompc-constrained.XXXXXX)"
trap 'rm -rf "$WORK"' EXIT
"$VENV/bin/python" - "$WORK/panda.urdf" <<'PYEOF'
import shutil, sys
import example_robot_data as erd
shutil.copyfile(erd.load("panda").urdf, sys.argv[1])
PYEOF
mkdir -p "$REPO/problems/tests/fixtures"
FIXTURE="$REPO/problems/tests/fixtures/constrained_reach.json"
if [[ "${1:-}" == "--check-plan" ]]; then
  # Crocoddyl's cost, violation and gaps of a tompc plan of a held-out case, and CSQP
  # warm-started from it (check_plan.py)
  "$VENV/bin/python" "$HERE/check_plan.py" --urdf "$WORK/panda.urdf" --case "$2" --plan "$3" "${@:4}"
elif [[ "${1:-}" == "--unseen" ]]; then
  # the held-out cases (other horizons, bounds, starts): CSQP's optima and times
  "$VENV/bin/python" "$HERE/generate_fixtures.py" --urdf "$WORK/panda.urdf" \
    --unseen "$REPO/problems/tests/fixtures/constrained_reach_unseen.json"
elif [[ "${1:-}" == "--timing-only" ]]; then
  # CSQP's and BoxFDDP's time to 1e-4 against the stored optima (the fixture is not touched)
  "$VENV/bin/python" "$HERE/generate_fixtures.py" --urdf "$WORK/panda.urdf" --timing-only "$FIXTURE"
else
  "$VENV/bin/python" "$HERE/generate_fixtures.py" --urdf "$WORK/panda.urdf" --out "$FIXTURE"
fi
