# Sourced by run.sh and run_wallclock.sh: from the repository root, the venv with pip mujoco,
# numpy and matplotlib (made once, in target/mujoco-venv, or $MUJOCO_VENV) and the release
# `tompc` (built if missing). Sets $venv.
venv=${MUJOCO_VENV:-target/mujoco-venv}
if [ ! -x "$venv/bin/python" ]; then
    python3 -m venv "$venv"
fi
"$venv/bin/pip" install -q --disable-pip-version-check -r examples/python/requirements.txt
if [ ! -x target/release/tompc ]; then
    cargo build --release -p tompc-app --bin tompc
fi
