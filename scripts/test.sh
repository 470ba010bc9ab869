#!/usr/bin/env bash
# The whole test suite: set up, build, run pytest on the release build; then the same suite
# against the AddressSanitizer + UBSan build and a 60 s fuzz run (scripts/test-sanitize.sh).
# Fails when any test fails or when no test ran at all (pytest exit code 5).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
.venv/bin/python build.py
.venv/bin/python -m pytest -ra "$@" tests
bash scripts/test-sanitize.sh "$@"
