#!/usr/bin/env bash
# Builds and runs bench_pinocchio.cpp against the Pinocchio 4.0.0 PyPI wheel's C++ library.
#   VENV=/tmp/tompc-compare-venv bench/pinocchio/run_cpp.sh [calls per batch] [rounds]
# Needs: a venv with pin==4.0.0 (see bench_pinocchio.py), g++, and Eigen 3.4 headers: the
# wheel has none, so EIGEN_INCLUDE points at them (e.g. from the cmeel-eigen 3.4.1 wheel,
# `pip download --no-deps "cmeel-eigen>=3.4.1,<3.5"` and unzip: cmeel.prefix/include/eigen3;
# or Debian's libeigen3-dev: /usr/include/eigen3). Compiled with -O2 and no -march: SSE2,
# like `cargo bench`; the kernels themselves are the wheel's precompiled code.
set -euo pipefail
HERE="$(cd "$(dirname "$0")" && pwd)"
REPO="$(cd "$HERE/../.." && pwd)"
VENV="${VENV:-/tmp/tompc-compare-venv}"
PREFIX="$(ls -d "$VENV"/lib/python3*/site-packages/cmeel.prefix | head -1)"
EIGEN_INCLUDE="${EIGEN_INCLUDE:-/usr/include/eigen3}"
OUT="${OUT:-/tmp/bench_pinocchio_cpp}"
g++ -O2 -std=c++17 -DNDEBUG \
  -DPINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION \
  -DBOOST_MPL_LIMIT_LIST_SIZE=30 -DBOOST_MPL_LIMIT_VECTOR_SIZE=30 \
  -DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS -DBOOST_FUSION_INVOKE_MAX_ARITY=12 \
  -I"$EIGEN_INCLUDE" -I"$PREFIX/include" \
  "$HERE/bench_pinocchio.cpp" -o "$OUT" \
  -L"$PREFIX/lib" -Wl,-rpath,"$PREFIX/lib" \
  -lpinocchio_default -lboost_serialization
"$VENV/bin/python" - "$REPO/problems/assets/panda.urdf" "$OUT.model.txt" <<'PY'
import sys
import pinocchio as pin
m = pin.buildModelFromUrdf(sys.argv[1])
num = lambda xs: " ".join(repr(float(x)) for x in xs)
with open(sys.argv[2], "w") as out:
    for i in range(1, m.njoints):
        x, y = m.jointPlacements[i], m.inertias[i]
        kind = m.joints[i].shortname().replace("JointModel", "")
        out.write(f"joint {m.names[i]} {m.parents[i]} {kind} {num(x.rotation.flatten())} "
                  f"{num(x.translation)} {y.mass!r} {num(y.lever)} {num(y.inertia.flatten())}\n")
    f = m.frames[m.getFrameId("panda_hand")]
    out.write(f"frame panda_hand {f.parentJoint} {num(f.placement.rotation.flatten())} "
              f"{num(f.placement.translation)}\n")
PY
lscpu | grep 'Model name' || true
"$OUT" "$OUT.model.txt" "$@"
