#!/usr/bin/env bash
# The replay page in headless Chromium: installs Debian's chromium when missing and the test's
# npm client (playwright-core, pinned by package-lock.json), writes the pages of Scenario 1 (all
# of Table I's runs, 3 s) with the release `tompc`, and runs replay_test.mjs on them (and on the
# MuJoCo example's page when examples/python/run.sh wrote one).
#   --shots   also write the screenshots of docs/replay/ (Scenarios 1, 2 and 4)
#   --bench   also print the pages' sizes and times to first frame (BENCHMARKS.md)
set -euo pipefail
cd "$(dirname "$0")/../../.."
if ! command -v chromium >/dev/null 2>&1; then
    apt-get update -qq && apt-get install -y -qq chromium >/dev/null
fi
(cd app/replay/test && npm ci --silent --no-audit --no-fund)
cargo build --release -q -p tompc-app --bin tompc
tompc=$PWD/target/release/tompc
if [ -n "${CARGO_TARGET_DIR:-}" ]; then tompc=$CARGO_TARGET_DIR/release/tompc; fi
out=target/replay-test
rm -rf "$out"
"$tompc" table1 --duration 3 --out "$out/table1" >/dev/null
test=(node app/replay/test/replay_test.mjs --tompc "$tompc")
extra=()
if [[ " $* " == *" --shots "* ]]; then
    "$tompc" scenario task-oriented --out "$out/task-oriented" >/dev/null
    "$tompc" table2 --out "$out/table2" >/dev/null
    extra+=(--shots docs/replay
        "scenario1-admm.png:$out/table1/replay.html:4:60,30"
        "scenario1-fddp-barrier.png:$out/table1/replay.html:0:60,30"
        "scenario1-admm-beside-fddp.png:$out/table1/replay.html:4,0:60,30"
        "scenario2-oampc-beside-tompc.png:$out/task-oriented/replay.html:0,1:60,30"
        "scenario4-oampc-beside-tompc.png:$out/table2/replay.html:0,1:60,30")
fi
if [[ " $* " == *" --bench "* ]]; then
    # one 3 s run alone, and every run of Table I in one page
    "$tompc" replay "$out/table1/replay.json" --out "$out/table1/all.html" >/dev/null
    python3 - "$out/table1/replay.json" "$out/one.json" <<'PY'
import json, sys
log = json.load(open(sys.argv[1]))
log["runs"] = [r for r in log["runs"] if r["run"] == 4]
json.dump(log, open(sys.argv[2], "w"))
PY
    "$tompc" replay "$out/one.json" --out "$out/one.html" >/dev/null
    extra+=(--bench "$out/one.html" "$out/table1/replay.html")
fi
"${test[@]}" --page "$out/table1/replay.html" --log "$out/table1/replay.json" "${extra[@]}"
mujoco=out/mujoco-obstacle-avoidance
if [ -f "$mujoco/replay.html" ]; then
    "${test[@]}" --page "$mujoco/replay.html" --log "$mujoco/replay.json"
fi
