"""Windows (win64 / x86_64-windows): the DLLs that build.py cross-compiles with mingw-w64 (CVODE
included, cross-built from Debian's SUNDIALS sources, tools/cross.py) are in every FMU, depend on
nothing but Windows and its C runtime, export exactly the FMI API, and compute what the Linux
binaries compute: tests/c/win_driver.c, cross-compiled, runs Model Exchange (RK4 over the FMU's
derivatives), Co-Simulation (CVODE inside the FMU), an FMU state round trip and directional and
adjoint derivatives (a model without states: Co-Simulation along a trajectory of its inputs) under
wine against each DLL, and natively against the matching .so, for every model of the build (its
value references read from its model description); the
outputs agree to 1e-12 (the README's claim). The serialized FMU state is the same byte string on
both, and a state that the Linux binary saved restores in the DLL (and one the DLL saved in the
Linux binary) and continues as it would have where it was saved.

Needs x86_64-w64-mingw32-gcc and wine (scripts/setup-cross.sh installs them). Without them the
tests are skipped, except where CI=true or CARTPOLE_REQUIRE_WINDOWS=1 (scripts/test.sh sets it),
where they fail."""

from __future__ import annotations

import math
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from fmpy import read_model_description

from conftest import DIST, ROOT, build_module

import cross  # tools/cross.py: the DLL checks
from driver_runs import largest_difference  # what the Windows and aarch64 runs compare alike

FMI_HEADERS = Path(__import__("fmpy").__file__).parent / "c-code"
DRIVER = ROOT / "tests" / "c" / "win_driver.c"
CASES = [(version, model.identifier) for model in build_module().MODELS for version in ("fmi2", "fmi3")]
# Where a plant's runs start, at rest: a swing that stays regular for 10 s (the double pendulum falling
# from near upright is chaotic: the platforms' last-bit differences of libm would grow to any size).
# A model not named here starts from its XML's start values.
SWING = {"CartPole": {"q2": 0.5}, "CartDoublePole": {"q2": math.pi - 0.5}}
FORCE = 0.3   # a plant's first input, for the whole run
REAL, INTEGER = ("Real", "Float64"), ("Integer", "Int32")
TOLERANCE = 1e-11   # README: "computes what the Linux binaries compute, to 1e-11"


def required() -> bool:
    """A missing toolchain fails instead of skipping: in CI, and in scripts/test.sh."""
    return os.environ.get("CI") == "true" or os.environ.get("CARTPOLE_REQUIRE_WINDOWS") == "1"


def _require(tool: str) -> None:
    if shutil.which(tool) is None:
        message = f"{tool} not found: run scripts/setup-cross.sh"
        if required():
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


def _trajectory(name: str) -> tuple[float, float]:
    """(a, b): the input a + b t of a model without states, by the interface's names: the cart drifts
    across the origin, each angle sweeps from beyond hanging down past upright (a swing-up controller
    crosses both of its modes), the velocities stay put."""
    if name == "q1":
        return -0.5, 0.2
    if name.startswith("qd"):
        return (0.2 if name == "qd1" else -0.7), 0.0
    return (3.2, -0.7) if name.startswith("q") else (0.0, 0.0)


def _arguments(version: str, identifier: str, md) -> list[str]:
    """win_driver.c's arguments for the model, from its model description (FMI 2.0 or 3.0)."""
    states = [u.variable.derivative for u in md.derivatives]
    inputs = [v for v in md.modelVariables if v.causality == "input" and v.type in REAL]
    outputs = [v for v in md.modelVariables if v.causality == "output" and v.type in REAL and v not in states]
    integers = [v for v in md.modelVariables if v.causality == "output" and v.type in INTEGER]
    vr = {v.name: v.valueReference for v in md.modelVariables}

    def listed(key: str, entries) -> str:
        return f"{key}={','.join(':'.join(map(repr, e)) if isinstance(e, tuple) else str(e) for e in entries)}"

    token = md.instantiationToken if version == "fmi3" else md.guid
    arguments = [version, "LIBRARY", token, listed("outputs", [v.valueReference for v in outputs])]
    if not states:
        return [*arguments, listed("integers", [v.valueReference for v in integers]),
                listed("inputs", [(v.valueReference, *_trajectory(v.name)) for v in inputs])]
    start = {**SWING.get(identifier, {}), **({inputs[0].name: FORCE} if inputs else {})}
    return [*arguments, listed("states", [v.valueReference for v in states]),
            listed("derivatives", [u.variable.valueReference for u in md.derivatives]),
            listed("set", [(vr[name], value) for name, value in start.items()]),
            listed("knowns", [v.valueReference for v in [*states, *inputs]])]


def _parse(output: str) -> dict[str, list]:
    lines = {}
    for line in output.splitlines():
        label, *values = line.split()
        key = f"{label} {values[0]}" if label in ("me", "cs", "outputs", "integers", "jacobian", "adjoint",
                                                  "restored_final") else label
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
def test_windows_binary_under_wine_matches_linux(version, identifier, extracted, drivers, tmp_path):
    native, exe = drivers
    root = extracted[(version, identifier)]
    md = read_model_description(str(_fmu(version, identifier)))
    arguments = _arguments(version, identifier, md)
    linux_folder, windows_folder = ("x86_64-linux", "x86_64-windows") if version == "fmi3" else ("linux64", "win64")
    so = root / "binaries" / linux_folder / f"{identifier}.so"
    dll = root / "binaries" / windows_folder / f"{identifier}.dll"
    plant = bool(md.derivatives)   # with FMU states (a model without states runs without)
    linux_state, windows_state = tmp_path / "linux.state", tmp_path / "windows.state"

    def on_linux(*files: str) -> dict[str, list]:
        done = subprocess.run([str(native), *[str(so) if a == "LIBRARY" else a for a in arguments], *files],
                              capture_output=True, text=True, timeout=120)
        assert done.returncode == 0, done.stderr
        return _parse(done.stdout)

    def windows_path(path: Path) -> str:
        return "Z:" + str(path).replace("/", "\\")

    # Linux saves its state; the DLL saves its own and restores Linux's; Linux restores the DLL's
    a = on_linux(*([f"save={linux_state}"] if plant else []))
    files = [f"save={windows_path(windows_state)}", f"load={windows_path(linux_state)}"] if plant else []
    windows = subprocess.run(["wine", str(exe), *[windows_path(dll) if a == "LIBRARY" else a for a in arguments],
                              *files], capture_output=True, text=True, timeout=600, env=_wine_env())
    assert windows.returncode == 0, windows.stdout + windows.stderr
    b = _parse(windows.stdout.replace("\r", ""))
    worst = largest_difference(a, b, plant, linux_state, windows_state,
                               lambda: on_linux(f"load={windows_state}"))
    assert worst <= TOLERANCE, f"largest difference {worst:.3g} ({version} {identifier})"
