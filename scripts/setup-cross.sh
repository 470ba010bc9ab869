#!/usr/bin/env bash
# Install the cross toolchains, once: mingw-w64 (x86_64) to cross-compile the win64 DLLs and
# SUNDIALS' CVODE, gcc-aarch64-linux-gnu (with the arm64 glibc, libc6-dev-arm64-cross) for the
# aarch64-linux shared objects of the FMI 3.0 FMUs and their CVODE, cmake for those CVODE builds,
# dpkg-dev for `apt-get source` (the SUNDIALS sources come from Debian's source package, see
# tools/cross.py), wine to run the Windows test driver (tests/test_windows.py) and qemu-user's
# qemu-aarch64 to run the aarch64 one (tests/test_aarch64.py). Everything is skipped when already
# installed.
set -euo pipefail
cd "$(dirname "$0")/.."

missing=()
command -v x86_64-w64-mingw32-gcc >/dev/null 2>&1 || missing+=(gcc-mingw-w64-x86-64)
command -v aarch64-linux-gnu-gcc >/dev/null 2>&1 || missing+=(gcc-aarch64-linux-gnu)
[ -e /usr/aarch64-linux-gnu/lib/libc.so ] || missing+=(libc6-dev-arm64-cross)
command -v qemu-aarch64 >/dev/null 2>&1 || missing+=(qemu-user)
command -v cmake >/dev/null 2>&1 || missing+=(cmake)
command -v dpkg-source >/dev/null 2>&1 || missing+=(dpkg-dev)
command -v xz >/dev/null 2>&1 || missing+=(xz-utils)
if ! command -v wine >/dev/null 2>&1 || ! { [ -x /usr/lib/wine/wine64 ] || command -v wine64 >/dev/null 2>&1; }; then
    missing+=(wine wine64)
fi

if [ ${#missing[@]} -gt 0 ]; then
    sudo=""
    [ "$(id -u)" -ne 0 ] && sudo="sudo"
    echo "[setup-cross] installing system packages: ${missing[*]}"
    $sudo apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
echo "[setup-cross] ready: $(x86_64-w64-mingw32-gcc --version | head -1), $(wine --version 2>/dev/null || echo 'wine missing')," \
     "$(aarch64-linux-gnu-gcc --version | head -1), $(qemu-aarch64 --version 2>/dev/null | head -1 || echo 'qemu-aarch64 missing')"
