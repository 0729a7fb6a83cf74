#!/usr/bin/env bash
# The wall-clock MuJoCo plant in one command: the venv of run.sh (target/mujoco-venv, pip mujoco,
# numpy, matplotlib), the release `tompc` (built if missing), then Scenario 1, ADMM T = 30
# (run 4), 3 s paced at 1 kHz of real time, 300 us reply budget, the other core kept busy, at
# MPC periods 50, 10 and 5 ms and as fast as the worker can (0). Extra arguments go to
# mujoco_wallclock.py (e.g. --max-misses 0, --budget-us 900, --no-realtime-flag for a binary
# without --realtime). Exit code 1 if the controller missed more than 2 cycles (its own CPU time
# on a reply over half the budget, or no reply; a stall of the machine while it serves a line can
# still land there, once seen at 288 µs of wall clock), if a run missed more than 30 cycles in all (1 %: this
# virtual machine stalls for 0.3-1.5 ms now and then, whatever runs on it), if an ADMM run came
# closer than d_th1, or on a NaN command or an error line.
set -euo pipefail
cd "$(dirname "$0")/../.."
source examples/python/setup.sh
exec "$venv/bin/python" examples/python/mujoco_wallclock.py --scenario obstacle-avoidance \
    --runs 4 --duration 3.0 --budget-us 300 --busy --mpc-periods 0.05,0.01,0.005,0 \
    --max-misses 30 --max-controller-misses 2 --out out/mujoco-wallclock "$@"
