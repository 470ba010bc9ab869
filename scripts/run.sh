#!/usr/bin/env bash
# The main job: set up, build the FMUs, simulate the plant with FMPy and the closed loop
# (swing-up and balance), writing plots and an animation to out/.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
.venv/bin/python build.py
.venv/bin/python examples/simulate.py --out out
.venv/bin/python examples/swingup.py
