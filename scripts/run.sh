#!/usr/bin/env bash
# The main job: set up, build the FMUs, simulate them with FMPy and write plots to out/.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
.venv/bin/python build.py
.venv/bin/python examples/simulate.py --out out
