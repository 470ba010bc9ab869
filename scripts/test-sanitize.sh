#!/usr/bin/env bash
# The hardened-FMU checks (issue 7), for CI beside scripts/test.sh:
#   1. the FMUs built with AddressSanitizer + UndefinedBehaviorSanitizer (dist/sanitize/) and the
#      whole pytest suite run against them (FMPy loads them into python: the ASan runtime is
#      preloaded); any sanitizer report, in pytest or in a process it starts, fails the run;
#   2. the libFuzzer harnesses (tests/fuzz/: FMI 2.0 and FMI 3.0 of CartPole, FMI 2.0 of
#      CartPoleController) for FUZZ_SECONDS together (default 60; 40 %, 40 %, 20 % of it, the shares
#      of tools/hardening.py's HARNESSES): any crash, sanitizer report, leak or timeout fails the run.
# Installs what is missing (scripts/setup.sh, then clang and its fuzzer runtime with apt-get).
#   bash scripts/test-sanitize.sh [pytest arguments]      FUZZ_SECONDS=0 skips the fuzzing
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh

# clang with libFuzzer: Debian bookworm packages the runtime apart (libclang-rt-14-dev)
fuzzer_links() {
    printf 'int LLVMFuzzerTestOneInput(const unsigned char *d, unsigned long n) { (void)d; (void)n; return 0; }\n' \
        > build/fuzz-probe.c
    clang -fsanitize=fuzzer,address,undefined build/fuzz-probe.c -o build/fuzz-probe >/dev/null 2>&1
}
mkdir -p build
sudo=""
[ "$(id -u)" -ne 0 ] && sudo="sudo"
if ! command -v clang >/dev/null 2>&1; then
    echo "[sanitize] installing clang"
    $sudo apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends clang
fi
if ! fuzzer_links; then
    major=$(clang --version | sed -n 's/.*clang version \([0-9]*\).*/\1/p' | head -1)
    echo "[sanitize] installing libclang-rt-${major}-dev (libFuzzer)"
    DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "libclang-rt-${major}-dev"
    fuzzer_links || { echo "[sanitize] error: clang cannot link -fsanitize=fuzzer" >&2; exit 1; }
fi
rm -f build/fuzz-probe build/fuzz-probe.c

.venv/bin/python build.py --sanitize
# the release build's own checks (its binary's dependencies, byte-identical and incremental rebuilds
# of dist/, the cross-compiled Windows DLLs under wine and aarch64 binaries under qemu) do not apply
# to the sanitized build
CARTPOLE_DIST=dist/sanitize .venv/bin/python tools/hardening.py run-sanitized build/sanitize/reports -- \
    .venv/bin/python -m pytest -ra -p no:cacheprovider --ignore tests/test_windows.py --ignore tests/test_aarch64.py \
    --deselect tests/test_interface.py::test_binary_needs_only_libc_and_libm \
    --deselect tests/test_interface.py::test_dist_equals_a_fresh_build \
    --deselect tests/test_interface.py::test_build_is_idempotent \
    --deselect tests/test_interface.py::test_unchanged_rebuild_compiles_nothing \
    --deselect tests/test_interface.py::test_changed_source_rebuilds_only_its_binaries \
    "$@" tests

if [ "${FUZZ_SECONDS:-60}" -gt 0 ]; then
    # every harness, each for its share of the seconds
    .venv/bin/python build.py fuzz --harness all --seconds "${FUZZ_SECONDS:-60}"
fi
echo "[sanitize] all clean"
