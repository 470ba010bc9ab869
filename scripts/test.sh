#!/usr/bin/env bash
# The whole test suite: set up, build, run pytest on the release build; then the same suite
# against the AddressSanitizer + UBSan build and a 60 s fuzz run (scripts/test-sanitize.sh).
# About 16 minutes on 2 cores.
#   bash scripts/test.sh [pytest arguments]            the whole suite (what CI runs: .ci/run)
#   bash scripts/test.sh --quick [pytest arguments]    the release suite only (about half of it)
# Fails when any test fails or when no test ran at all (pytest exit code 5, as every non-zero
# exit code, stops the script: set -e). The Windows tests (tests/test_windows.py) fail here, not
# skip, when mingw-w64 or wine is missing (CARTPOLE_REQUIRE_WINDOWS=1), the aarch64 tests
# (tests/test_aarch64.py) when gcc-aarch64-linux-gnu or qemu-aarch64 is (CARTPOLE_REQUIRE_AARCH64=1),
# and so does the documentation test in headless Chromium (tests/test_documentation.py) without chromium.
set -euo pipefail
cd "$(dirname "$0")/.."
quick=0
if [ "${1:-}" = "--quick" ]; then
    quick=1
    shift
fi
bash scripts/setup.sh
.venv/bin/python build.py
export CARTPOLE_REQUIRE_WINDOWS=1 CARTPOLE_REQUIRE_AARCH64=1 CARTPOLE_REQUIRE_CHROMIUM=1
.venv/bin/python -m pytest -ra "$@" tests
if [ "$quick" -eq 1 ]; then
    echo "[test] --quick: release suite only; the sanitizer suite and the fuzzing: bash scripts/test-sanitize.sh"
    exit 0
fi
bash scripts/test-sanitize.sh "$@"
