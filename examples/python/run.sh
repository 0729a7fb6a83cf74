#!/usr/bin/env bash
# The MuJoCo plant example in one command: a venv with pip mujoco, numpy and matplotlib (made
# once, in target/mujoco-venv), the release `tompc` (built if missing), then Scenario 1 on
# MuJoCo's Panda — ADMM T = 30 (run 4) and FDDP-barrier σ = 2 (run 0). Extra arguments go to
# mujoco_plant.py (e.g. --duration 1.0, --runs 3, --mjcf none). Exit code 1 if a protocol line
# failed, a command was NaN or an ADMM run came closer than d_th1.
set -euo pipefail
cd "$(dirname "$0")/../.."
source examples/python/setup.sh
exec "$venv/bin/python" examples/python/mujoco_plant.py --scenario obstacle-avoidance \
    --runs 4,0 --out out/mujoco-obstacle-avoidance "$@"
