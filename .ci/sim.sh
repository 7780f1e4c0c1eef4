#!/usr/bin/env bash
# Walking on a humanoid model: the [sim] extra (pinocchio, pink, example-robot-data,
# mujoco) in its own virtual env (.venv-sim, so that pinocchio's numpy range does
# not constrain the core env), with the [view] extra beside it (the viewer's humanoid),
# then the sim-marked tests.
# Needs only PyPI at install time; the tests download nothing (the robot files
# come from the installed example-robot-data package).
set -euo pipefail
cd "$(dirname "$0")/.."
PY="${PYTHON:-python3}"
if [ ! -x .venv-sim/bin/python ]; then
  "$PY" -m venv .venv-sim
fi
.venv-sim/bin/python -m pip install --quiet --upgrade pip
.venv-sim/bin/python -m pip install --quiet -e ".[sim,view,test]"
export MPLBACKEND=Agg
export MUJOCO_GL="${MUJOCO_GL:-egl}"
.venv-sim/bin/python -m pytest -m sim tests/test_walk_sim.py tests/test_walk_sim_obstacles.py tests/test_view_humanoid.py -q
