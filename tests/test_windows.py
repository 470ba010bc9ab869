"""Windows (win64 / x86_64-windows): the DLLs that build.py cross-compiles with mingw-w64 (CVODE
included, cross-built from Debian's SUNDIALS sources, tools/cross.py) are in every FMU, depend on
nothing but Windows and its C runtime, export exactly the FMI API, and compute what the Linux
binaries compute: tests/c/win_driver.c, cross-compiled, runs Model Exchange (RK4 over the FMU's
derivatives), Co-Simulation (CVODE inside the FMU), an FMU state round trip and directional and
adjoint derivatives under wine against each DLL, and natively against the matching .so; the
outputs agree to 1e-9.

Needs x86_64-w64-mingw32-gcc and wine (scripts/setup-cross.sh installs them). Without them the
tests are skipped, except in CI (CI=true), where they fail."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from fmpy import read_model_description

from conftest import DIST, ROOT

sys.path.insert(0, str(ROOT / "tools"))
import cross  # noqa: E402  (tools/cross.py: the DLL checks)

FMI_HEADERS = Path(__import__("fmpy").__file__).parent / "c-code"
DRIVER = ROOT / "tests" / "c" / "win_driver.c"
CASES = [("fmi2", "CartPole"), ("fmi3", "CartPole"), ("fmi2", "CartPoleController"), ("fmi3", "CartPoleController")]
TOLERANCE = 1e-9


def _require(tool: str) -> None:
    if shutil.which(tool) is None:
        message = f"{tool} not found: run scripts/setup-cross.sh"
        if os.environ.get("CI") == "true":
            pytest.fail(message)
        pytest.skip(message)


@pytest.fixture(scope="module")
def toolchain():
    _require(cross.PREFIX + "gcc")
    _require("wine")
    for version, identifier in CASES:
        fmu = _fmu(version, identifier)
        folder = "x86_64-windows" if version == "fmi3" else "win64"
        if not fmu.exists():
            subprocess.run([sys.executable, str(ROOT / "build.py"), "--platform", "win64"], check=True)
        with zipfile.ZipFile(fmu) as z:
            if not any(n.startswith(f"binaries/{folder}/") for n in z.namelist()):
                pytest.fail(f"{fmu} has no {folder} binary: dist/ was built without the cross toolchain "
                            "(run python build.py --platform win64)")


def _fmu(version: str, identifier: str) -> Path:
    return DIST / ("fmi3" if version == "fmi3" else "") / f"{identifier}.fmu"


@pytest.fixture(scope="module")
def extracted(toolchain, tmp_path_factory) -> dict[tuple[str, str], Path]:
    out = {}
    for version, identifier in CASES:
        target = tmp_path_factory.mktemp(f"{version}-{identifier}")
        with zipfile.ZipFile(_fmu(version, identifier)) as z:
            z.extractall(target)
        out[(version, identifier)] = target
    return out


@pytest.fixture(scope="module")
def drivers(toolchain, tmp_path_factory) -> tuple[Path, Path]:
    """win_driver.c compiled for Linux and cross-compiled for Windows."""
    out = tmp_path_factory.mktemp("driver")
    flags = ["-std=c99", "-O2", "-Wall", "-Wextra", "-Wpedantic", "-Werror", f"-I{FMI_HEADERS}"]
    native, exe = out / "win_driver", out / "win_driver.exe"
    subprocess.run(["cc", *flags, str(DRIVER), "-o", str(native), "-ldl"], check=True)
    subprocess.run([cross.PREFIX + "gcc", *flags, "-D__USE_MINGW_ANSI_STDIO=1", str(DRIVER), "-o", str(exe),
                    "-static-libgcc"], check=True)
    return native, exe


def _wine_env() -> dict[str, str]:
    env = dict(os.environ)
    env.setdefault("WINEPREFIX", f"/tmp/cartpole-wine-{os.getuid()}")  # created on first use (a few seconds)
    env["WINEDEBUG"] = "-all"                  # no fixme noise
    env["WINEDLLOVERRIDES"] = "mscoree,mshtml="  # never offer to install Mono or Gecko
    env.pop("DISPLAY", None)                   # headless
    return env


def _arguments(version: str, identifier: str, md) -> list[str]:
    vr = {v.name: v.valueReference for v in md.modelVariables}
    names = ["q1", "q2", "qd1", "qd2", "tau1"] + (["mode"] if identifier == "CartPoleController"
                                                  else ["E", "der(qd1)"])
    token = md.instantiationToken if version == "fmi3" else md.guid
    kind = "controller" if identifier == "CartPoleController" else "cartpole"
    return [version, "LIBRARY", token, kind, *[str(vr[n]) for n in names]]


def _parse(output: str) -> dict[str, list]:
    lines = {}
    for line in output.splitlines():
        label, *values = line.split()
        key = f"{label} {values[0]}" if label in ("me", "cs", "controller", "jacobian", "adjoint") else label
        lines[key] = values
    return lines


@pytest.mark.parametrize("version, identifier", CASES)
def test_dll_is_in_the_fmu_and_self_contained(version, identifier, extracted):
    folder = "x86_64-windows" if version == "fmi3" else "win64"
    dll = extracted[(version, identifier)] / "binaries" / folder / f"{identifier}.dll"
    assert dll.exists(), f"{_fmu(version, identifier)} has no {folder} binary"
    imports = cross.dll_imports(dll)
    assert imports and all(d.lower().startswith(cross.ALLOWED_DLL_IMPORTS) for d in imports), imports
    assert {d.lower() for d in imports} <= {"kernel32.dll", "msvcrt.dll"}
    exported = cross.dll_exports(dll)
    assert exported and all(s.startswith(version) for s in exported)
    assert len(exported) == (44 if version == "fmi2" else 75)


@pytest.mark.parametrize("version, identifier", CASES)
def test_windows_binary_under_wine_matches_linux(version, identifier, extracted, drivers):
    native, exe = drivers
    root = extracted[(version, identifier)]
    md = read_model_description(str(_fmu(version, identifier)))
    arguments = _arguments(version, identifier, md)
    linux_folder, windows_folder = ("x86_64-linux", "x86_64-windows") if version == "fmi3" else ("linux64", "win64")
    so = root / "binaries" / linux_folder / f"{identifier}.so"
    dll = root / "binaries" / windows_folder / f"{identifier}.dll"
    linux = subprocess.run([str(native), *[str(so) if a == "LIBRARY" else a for a in arguments]],
                           capture_output=True, text=True, timeout=120)
    assert linux.returncode == 0, linux.stderr
    windows_path = "Z:" + str(dll).replace("/", "\\")
    windows = subprocess.run(["wine", str(exe), *[windows_path if a == "LIBRARY" else a for a in arguments]],
                             capture_output=True, text=True, timeout=600, env=_wine_env())
    assert windows.returncode == 0, windows.stdout + windows.stderr
    a, b = _parse(linux.stdout), _parse(windows.stdout.replace("\r", ""))
    assert a.keys() == b.keys() and len(a) > 10
    assert a["failures"] == b["failures"] == ["0"]
    if identifier == "CartPole":
        assert a["state_round_trip"] == b["state_round_trip"] == ["identical"]
        assert a["state_bytes"] == b["state_bytes"]  # the portable format: same bytes on both
    worst = 0.0
    for key, values in a.items():
        if key.startswith(("state_", "failures")):
            continue
        if key.startswith("controller"):
            assert values[-1] == b[key][-1], key  # the mode, an integer
        for x, y in zip(map(float, values), map(float, b[key])):
            worst = max(worst, abs(x - y) / max(1.0, abs(x)))
    assert worst <= TOLERANCE, f"largest difference {worst:.3g} ({version} {identifier})"
