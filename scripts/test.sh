#!/usr/bin/env bash
# The whole test suite: set up, build, run pytest. Fails when any test fails or
# when no test ran at all (pytest exit code 5).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
.venv/bin/python build.py
.venv/bin/python -m pytest -ra "$@" tests
