#!/usr/bin/env bash
# Install what the project needs on a Debian/Ubuntu machine, and nothing twice:
#   - system packages, with apt-get, only when missing: a C compiler, SUNDIALS
#     (static CVODE archives and headers), python3-venv, valgrind, chromium, libtbb12 (Ecos),
#     clang with its libFuzzer runtime (the sanitizer build, the fuzzers and the clang tests of
#     the release suite: all installed here, before any suite runs);
#   - a virtual environment .venv with the pinned packages of requirements.txt,
#     reinstalled only when requirements.txt changes.
set -euo pipefail
cd "$(dirname "$0")/.."

missing=()
command -v cc >/dev/null 2>&1 || missing+=(build-essential)
command -v nm >/dev/null 2>&1 || missing+=(binutils)
if [ ! -f /usr/include/cvode/cvode.h ] || ! ls /usr/lib/*/libsundials_cvode.a >/dev/null 2>&1; then
    missing+=(libsundials-dev)
fi
python3 -c 'import venv, ensurepip' >/dev/null 2>&1 || missing+=(python3-venv)
# memory checks of the C driver and instruction counts of the benchmark
command -v valgrind >/dev/null 2>&1 || missing+=(valgrind)

# Ecos (the ecospy wheel's libecosc.so) links against oneTBB
ls /usr/lib/*/libtbb.so.12 >/dev/null 2>&1 || missing+=(libtbb12)

if [ ${#missing[@]} -gt 0 ]; then
    sudo=""
    [ "$(id -u)" -ne 0 ] && sudo="sudo"
    echo "[setup] installing system packages: ${missing[*]}"
    $sudo apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

stamp=.venv/.requirements.sha256
want=$(sha256sum requirements.txt | cut -d' ' -f1)
if [ ! -x .venv/bin/python ] || [ "$(cat "$stamp" 2>/dev/null)" != "$want" ]; then
    echo "[setup] creating .venv with the pinned packages of requirements.txt"
    python3 -m venv .venv
    .venv/bin/python -m pip install -q --upgrade pip
    .venv/bin/python -m pip install -q -r requirements.txt
    echo "$want" > "$stamp"
fi
# the run-time package cartpole_fmu/ (pyproject.toml), editable: the examples and the tests import
# this checkout's copy, edits included
# (-I: the check must not find ./cartpole_fmu through the current directory)
if ! .venv/bin/python -I -c 'import pathlib, sys, cartpole_fmu; sys.exit(pathlib.Path(cartpole_fmu.__file__).parent != pathlib.Path(sys.argv[1]).resolve())' cartpole_fmu >/dev/null 2>&1; then
    echo "[setup] installing cartpole_fmu/ (editable) into .venv"
    .venv/bin/python -m pip install -q --no-deps -e .
fi
# a real browser for the FMUs' documentation page (tests/test_documentation.py: headless Chromium)
if ! command -v chromium >/dev/null 2>&1; then
    sudo=""
    [ "$(id -u)" -ne 0 ] && sudo="sudo"
    echo "[setup] installing chromium (headless, for the documentation test)"
    $sudo apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends chromium
fi
# clang with libFuzzer (tests/test_hardening.py, scripts/test-sanitize.sh): Debian bookworm packages
# the runtime apart (libclang-rt-14-dev), so a probe that links -fsanitize=fuzzer decides
fuzzer_links() {
    mkdir -p build
    printf 'int LLVMFuzzerTestOneInput(const unsigned char *d, unsigned long n) { (void)d; (void)n; return 0; }\n' \
        > build/fuzz-probe.c
    clang -fsanitize=fuzzer,address,undefined build/fuzz-probe.c -o build/fuzz-probe >/dev/null 2>&1
}
sudo=""
[ "$(id -u)" -ne 0 ] && sudo="sudo"
if ! command -v clang >/dev/null 2>&1; then
    echo "[setup] installing clang (sanitizers, libFuzzer)"
    $sudo apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends clang
fi
if ! fuzzer_links; then
    major=$(clang --version | sed -n 's/.*clang version \([0-9]*\).*/\1/p' | head -1)
    echo "[setup] installing libclang-rt-${major}-dev (libFuzzer)"
    DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "libclang-rt-${major}-dev"
    fuzzer_links || { echo "[setup] error: clang cannot link -fsanitize=fuzzer" >&2; exit 1; }
fi
rm -f build/fuzz-probe build/fuzz-probe.c

# Windows: mingw-w64 (win64 DLLs, CVODE cross build), cmake, dpkg-dev, wine (tests/test_windows.py)
bash scripts/setup-cross.sh

echo "[setup] ready: $(.venv/bin/python --version), $(cc --version | head -1)"
