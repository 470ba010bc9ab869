#!/usr/bin/env bash
# Install the Windows cross toolchain, once: mingw-w64 (x86_64) to cross-compile the win64 DLLs
# and SUNDIALS' CVODE, cmake for that CVODE build, dpkg-dev for `apt-get source` (the SUNDIALS
# sources come from Debian's source package, see tools/cross.py), and wine to run the Windows test
# driver (tests/test_windows.py). Everything is skipped when already installed.
set -euo pipefail
cd "$(dirname "$0")/.."

missing=()
command -v x86_64-w64-mingw32-gcc >/dev/null 2>&1 || missing+=(gcc-mingw-w64-x86-64)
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
echo "[setup-cross] ready: $(x86_64-w64-mingw32-gcc --version | head -1), $(wine --version 2>/dev/null || echo 'wine missing')"
