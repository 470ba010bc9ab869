#!/usr/bin/env bash
# The whole test suite: set up, build once, run pytest on the release build; then the tests that
# run C code again against the AddressSanitizer + UBSan build, and a 60 s fuzz run
# (scripts/test-sanitize.sh).
# Its duration on 2 cores: README.md, "Test command".
#   bash scripts/test.sh [pytest arguments]            the whole suite (what CI runs: .ci/run)
#   bash scripts/test.sh --quick [pytest arguments]    the release suite only
# Both suites run on every core (pytest-xdist; CARTPOLE_TEST_WORKERS=N for N workers), a test
# file's tests on one worker: they share that file's fixtures (the loops' runs, test_interface's one
# fresh build of a copy of the tree) and its order; the files with builds of their own start first
# (tests/conftest.py, SLOW_FIRST). Every worker uses the one build made here. The release suite took
# 22 minutes on 2 cores of a machine shared with other builds (load average 3 to 9): minutes of it
# are builds inside tests (the fresh copy, the source builds, ThreadSanitizer, the fuzzers).
# Fails when any test fails or when no test ran at all (pytest exit code 5, as every non-zero
# exit code, stops the script: set -e). The Windows tests (tests/test_windows.py) fail here, not
# skip, when mingw-w64 or wine is missing (CARTPOLE_REQUIRE_WINDOWS=1), the aarch64 tests
# (tests/test_aarch64.py) when gcc-aarch64-linux-gnu or qemu-aarch64 is (CARTPOLE_REQUIRE_AARCH64=1),
# and so does the documentation test in headless Chromium (tests/test_documentation.py) without chromium; so do the
# tests of the outside FMI tools when ../shared/tools holds them (CARTPOLE_REQUIRE_TOOLS=1).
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
# the outside FMI tools (OMSimulator, the FMU Compliance Checker, fmusim) where a CI machine keeps
# them: on PATH, and their tests (tests/outside_tools.py) then fail instead of skipping without them
if [ -d ../shared/tools ]; then
    for tool in ../shared/tools/*/; do
        if [ -d "$tool/bin" ]; then tool="$tool/bin"; fi
        PATH="$(cd "$tool" && pwd):$PATH"
    done
    export PATH CARTPOLE_REQUIRE_TOOLS=1
fi
.venv/bin/python -m pytest -ra -n "${CARTPOLE_TEST_WORKERS:-auto}" --dist loadfile "$@" tests
if [ "$quick" -eq 1 ]; then
    echo "[test] --quick: release suite only; the sanitizer suite and the fuzzing: bash scripts/test-sanitize.sh"
    exit 0
fi
bash scripts/test-sanitize.sh "$@"
