#!/usr/bin/env bash
# The hardened-FMU checks (issue 7), for CI beside scripts/test.sh:
#   1. the FMUs built with AddressSanitizer + UndefinedBehaviorSanitizer (dist/sanitize/) and every
#      test that runs their C code (all but those marked python_only) against them (FMPy loads
#      them into python: the ASan runtime is preloaded); any sanitizer report, in pytest or in a
#      process it starts, fails the run;
#   2. the libFuzzer harnesses (tests/fuzz/: FMI 2.0 and FMI 3.0 of CartPole, FMI 2.0 of
#      CartPoleController) for FUZZ_SECONDS together (default 60; 40 %, 40 %, 20 % of it, the shares
#      of tools/hardening.py's HARNESSES): any crash, sanitizer report, leak or timeout fails the run.
# Installs what is missing (scripts/setup.sh: clang and its fuzzer runtime among the rest).
#   bash scripts/test-sanitize.sh [pytest arguments]      FUZZ_SECONDS=0 skips the fuzzing
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh

# clang and its libFuzzer runtime: scripts/setup.sh installs them (before the release suite, whose
# clang tests need them too)
command -v clang >/dev/null 2>&1 || { echo "[sanitize] error: clang is missing (scripts/setup.sh installs it)" >&2; exit 1; }

.venv/bin/python build.py --sanitize
# only the tests that run the build's C code: not those marked python_only (pyproject.toml: the
# model descriptions, the packaging and the build's own checks, among them the byte-identical and
# incremental rebuilds of dist/ and the binary's dependencies, which do not apply to the sanitized
# build), nor the cross-compiled Windows DLLs under wine and aarch64 binaries under qemu; on every core (pytest-xdist, a test
# file's tests on one worker: scripts/test.sh)
CARTPOLE_DIST=dist/sanitize .venv/bin/python tools/hardening.py run-sanitized build/sanitize/reports -- \
    .venv/bin/python -m pytest -ra -p no:cacheprovider -n "${CARTPOLE_TEST_WORKERS:-auto}" --dist loadfile \
    -m "not python_only" --ignore tests/test_windows.py --ignore tests/test_aarch64.py "$@" tests

if [ "${FUZZ_SECONDS:-60}" -gt 0 ]; then
    # every harness, each for its share of the seconds
    .venv/bin/python build.py fuzz --harness all --seconds "${FUZZ_SECONDS:-60}"
fi
echo "[sanitize] all clean"
