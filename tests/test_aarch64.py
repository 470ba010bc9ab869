"""Linux on aarch64 (FMI 3.0 ``aarch64-linux``): the shared objects that build.py cross-compiles with
gcc-aarch64-linux-gnu (CVODE included, cross-built from Debian's SUNDIALS sources, tools/cross.py)
are in every model's FMI 3.0 FMU, are aarch64 ELF shared objects, export exactly the FMI 3.0 API that
the x86_64 binary exports, and need nothing but glibc's libc and libm. FMI 2.0 names no platform for
them, so the FMI 2.0 FMUs carry none.

They compute what the x86_64 Linux binaries compute. Two C programs, cross-compiled for aarch64
and run under qemu-aarch64 (user-mode emulation, with the cross toolchain's arm64 glibc as its
root), and compiled natively against the x86_64-linux binary of the same FMU:

- tests/c/win_driver.c runs Model Exchange (RK4 over the FMU's derivatives), 10 s of
  Co-Simulation, an FMU state round trip and directional and adjoint derivatives (the cases and
  argument lists of tests/test_windows.py); an FMU state serialized on one machine restores on the
  other and continues as it would have where it was saved;
- tests/c/cs_swing.c swings each plant for 10 s in Co-Simulation from its default start, with the
  default integrator and with CVODE (the SUNDIALS cross-built into the aarch64 binary).

The outputs must agree to 1e-11, as the Windows DLLs' do (tests/test_windows.py); measured, they are
bit-identical (no multiply-add is fused on either machine, and glibc's libm returned the same results
on both in these runs).

Needs aarch64-linux-gnu-gcc and qemu-aarch64 (scripts/setup-cross.sh installs them). Without them
the tests are skipped, except where CI=true or CARTPOLE_REQUIRE_AARCH64=1 (scripts/test.sh sets it),
where they fail."""

from __future__ import annotations

import os
import shutil
import struct
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from fmpy import read_model_description

from conftest import DIST, ROOT

import build  # build.py: build.MODELS, every model of the build
import cross  # tools/cross.py: the cross compiler, readelf's views of a binary
from fmi3_support import FMI3_HEADER, header_functions  # the API as fmi3Functions.h declares it
from driver_runs import largest_difference  # what the Windows and aarch64 runs compare alike
from test_windows import CASES, _arguments, _parse  # win_driver.c's cases

FMI_HEADERS = Path(__import__("fmpy").__file__).parent / "c-code"
DRIVER = ROOT / "tests" / "c" / "win_driver.c"
SWING = ROOT / "tests" / "c" / "cs_swing.c"
GCC = cross.AARCH64_LINUX.prefix + "gcc"
FOLDER = "aarch64-linux"
MODELS = [model.identifier for model in build.MODELS]
RUN_CASES = [identifier for version, identifier in CASES if version == "fmi3"]
PLANTS = [model.identifier for model in build.MODELS if model.needs_cvode]   # those with CVODE inside
TOLERANCE = 1e-11   # as the Windows DLLs (tests/test_windows.py)
EM_AARCH64 = 183    # the ELF machine number of AArch64 (the ELF for the Arm 64-bit Architecture ABI)


def required() -> bool:
    """A missing toolchain fails instead of skipping: in CI, and in scripts/test.sh."""
    return os.environ.get("CI") == "true" or os.environ.get("CARTPOLE_REQUIRE_AARCH64") == "1"


def _require(found: bool, message: str) -> None:
    if not found:
        if required():
            pytest.fail(message)
        pytest.skip(message)


def _fmu(identifier: str) -> Path:
    return DIST / "fmi3" / f"{identifier}.fmu"


@pytest.fixture(scope="module")
def toolchain():
    _require(shutil.which(GCC) is not None, f"{GCC} not found: run scripts/setup-cross.sh")
    _require(shutil.which(cross.QEMU_AARCH64) is not None,
             f"{cross.QEMU_AARCH64} not found: run scripts/setup-cross.sh (qemu-user)")
    _require((cross.AARCH64_SYSROOT / "lib" / "libc.so.6").exists(),
             f"no arm64 glibc in {cross.AARCH64_SYSROOT}: run scripts/setup-cross.sh (libc6-dev-arm64-cross)")
    if not all(_fmu(identifier).exists() for identifier in MODELS):
        subprocess.run([sys.executable, str(ROOT / "build.py")], check=True)
    for identifier in MODELS:
        with zipfile.ZipFile(_fmu(identifier)) as z:
            if not any(n.startswith(f"binaries/{FOLDER}/") for n in z.namelist()):
                pytest.fail(f"{_fmu(identifier)} has no {FOLDER} binary: dist/ was built without the aarch64 "
                            "cross compiler (run python build.py --platform all)")


@pytest.fixture(scope="module")
def extracted(toolchain, tmp_path_factory) -> dict[str, Path]:
    out = {}
    for identifier in MODELS:
        target = tmp_path_factory.mktemp(f"fmi3-{identifier}")
        with zipfile.ZipFile(_fmu(identifier)) as z:
            z.extractall(target)
        out[identifier] = target
    return out


def _compile_both(source: Path, out: Path) -> tuple[Path, Path]:
    """source compiled for this machine and cross-compiled for aarch64."""
    flags = ["-std=c99", "-O2", "-Wall", "-Wextra", "-Wpedantic", "-Werror", f"-I{FMI_HEADERS}"]
    native, emulated = out / source.stem, out / f"{source.stem}.aarch64"
    subprocess.run(["cc", *flags, str(source), "-o", str(native), "-ldl"], check=True)
    subprocess.run([GCC, *flags, str(source), "-o", str(emulated), "-ldl"], check=True)
    return native, emulated


@pytest.fixture(scope="module")
def drivers(toolchain, tmp_path_factory) -> tuple[Path, Path]:
    return _compile_both(DRIVER, tmp_path_factory.mktemp("driver"))


@pytest.fixture(scope="module")
def swings(toolchain, tmp_path_factory) -> tuple[Path, Path]:
    return _compile_both(SWING, tmp_path_factory.mktemp("swing"))


def _emulated(program: Path) -> list[str]:
    return [cross.QEMU_AARCH64, "-L", str(cross.AARCH64_SYSROOT), str(program)]


def _elf_header(path: Path) -> tuple[bytes, int, int]:
    """(e_ident's class and data bytes, e_type, e_machine), read from the file's first bytes."""
    head = path.read_bytes()[:20]
    assert head[:4] == b"\x7fELF", path
    e_type, e_machine = struct.unpack_from("<HH", head, 16)
    return head[4:6], e_type, e_machine


@pytest.mark.parametrize("identifier", MODELS)
def test_every_fmi3_fmu_carries_a_self_contained_aarch64_binary(identifier, extracted):
    root = extracted[identifier]
    so = root / "binaries" / FOLDER / f"{identifier}.so"
    assert so.exists(), f"{_fmu(identifier)} has no {FOLDER} binary"
    # ELFCLASS64, little-endian; ET_DYN (a shared object); AArch64
    assert _elf_header(so) == (b"\x02\x01", 3, EM_AARCH64)
    # every function fmi3Functions.h declares and nothing else, as the x86_64 binary of the same FMU
    exported = cross.elf_exports(so)
    assert set(exported) == header_functions(FMI3_HEADER, "fmi3") and len(exported) == 75, exported
    x86 = root / "binaries" / "x86_64-linux" / f"{identifier}.so"
    assert _elf_header(x86)[2] == 62   # EM_X86_64: readelf reads both machines' files
    assert exported == cross.elf_exports(x86)
    needed = cross.elf_needed(so)
    assert "libc.so.6" in needed and set(needed) <= {"libc.so.6", "libm.so.6"}, needed


def test_the_build_check_refuses_what_an_fmu_must_not_ship(extracted, tmp_path):
    """tools/cross.py's check of every aarch64 binary build.py makes: another machine's binary, an
    exported helper, a library beyond libc and libm (libgcc_s) and a binary without the API are
    each refused."""
    x86 = extracted["CartPole"] / "binaries" / "x86_64-linux" / "CartPole.so"
    with pytest.raises(cross.CrossError, match="not an aarch64 shared object"):
        cross.check_aarch64_so(x86, "fmi3")
    api, helper = tmp_path / "api.c", tmp_path / "helper.c"
    api.write_text('const char *fmi3GetVersion(void) { return "3.0"; }\n')
    helper.write_text("int helper(void) { return 1; }\n")
    exporting, needing, empty = tmp_path / "exporting.so", tmp_path / "needing.so", tmp_path / "empty.so"
    subprocess.run([GCC, "-shared", "-fPIC", str(api), str(helper), "-o", str(exporting)], check=True)
    with pytest.raises(cross.CrossError, match="other than the FMI API: .'helper'"):
        cross.check_aarch64_so(exporting, "fmi3")
    subprocess.run([GCC, "-shared", "-fPIC", "-Wl,--no-as-needed", str(api), "-o", str(needing), "-lgcc_s"], check=True)
    with pytest.raises(cross.CrossError, match="needs .'libgcc_s.so.1'"):
        cross.check_aarch64_so(needing, "fmi3")
    subprocess.run([GCC, "-shared", "-fPIC", "-fvisibility=hidden", str(api), "-o", str(empty)], check=True)
    with pytest.raises(cross.CrossError, match="exports no fmi3 function"):
        cross.check_aarch64_so(empty, "fmi3")


@pytest.mark.parametrize("identifier", MODELS)
def test_fmi2_fmus_carry_no_aarch64_binary(identifier, toolchain):
    """FMI 2.0 names linux64, win64, darwin64 and their 32-bit kin: no folder an importer would look in."""
    with zipfile.ZipFile(DIST / f"{identifier}.fmu") as z:
        folders = {n.split("/")[1] for n in z.namelist() if n.startswith("binaries/") and n.count("/") >= 2}
    assert "linux64" in folders and folders <= {"linux64", "win64"}, folders


@pytest.mark.parametrize("identifier", RUN_CASES)
def test_aarch64_binary_under_qemu_matches_linux(identifier, extracted, drivers, tmp_path):
    native, emulated = drivers
    root = extracted[identifier]
    md = read_model_description(str(_fmu(identifier)))
    arguments = _arguments("fmi3", identifier, md)
    x86 = root / "binaries" / "x86_64-linux" / f"{identifier}.so"
    so = root / "binaries" / FOLDER / f"{identifier}.so"
    plant = bool(md.derivatives)   # with FMU states (a model without states runs without)
    x86_state, arm_state = tmp_path / "x86_64.state", tmp_path / "aarch64.state"

    def run(command: list[str], library: Path, *files: Path | str, timeout: int) -> dict[str, list]:
        done = subprocess.run([*command, *[str(library) if a == "LIBRARY" else a for a in arguments],
                               *map(str, files)], capture_output=True, text=True, timeout=timeout)
        assert done.returncode == 0, done.stdout + done.stderr
        return _parse(done.stdout)

    def on_x86(*files: Path | str) -> dict[str, list]:
        return run([str(native)], x86, *files, timeout=120)

    # x86_64 saves its state; aarch64 saves its own and restores x86_64's; x86_64 restores aarch64's
    a = on_x86(*([f"save={x86_state}"] if plant else []))
    b = run(_emulated(emulated), so,
            *([f"save={arm_state}", f"load={x86_state}"] if plant else []), timeout=900)
    worst = largest_difference(a, b, plant, x86_state, arm_state, lambda: on_x86(f"load={arm_state}"))
    print(f"aarch64 vs x86_64, {identifier}: largest difference {worst:.3g}")
    assert worst <= TOLERANCE, f"largest difference {worst:.3g} ({identifier})"


def _swing(command: list[str], library: Path, md, integrator: int) -> list[list[float]]:
    """The states at 1, 2, ... 10 s of cs_swing's run (time first)."""
    vr = {v.name: v.valueReference for v in md.modelVariables}
    states = [d.variable.derivative.name for d in md.derivatives]
    done = subprocess.run([*command, str(library), md.instantiationToken, str(vr["integrator"]), str(integrator),
                           *[str(vr[name]) for name in states]], capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stdout + done.stderr
    lines = done.stdout.splitlines()
    assert lines[-1] == "failures 0", lines[-1]
    rows = [[float(v) for v in line.split()[1:]] for line in lines[:-1]]
    assert [row[0] for row in rows] == list(range(1, 11)) and all(len(row) == 1 + len(states) for row in rows)
    return rows


@pytest.mark.parametrize("identifier", PLANTS)
def test_cs_swing_under_qemu_matches_linux_with_either_integrator(identifier, extracted, swings):
    native, emulated = swings
    root = extracted[identifier]
    md = read_model_description(str(_fmu(identifier)))
    assert md.derivatives, f"{identifier} has no continuous states"
    integrators = {item.name: int(item.value) for item in
                   next(v for v in md.modelVariables if v.name == "integrator").declaredType.items}
    x86 = root / "binaries" / "x86_64-linux" / f"{identifier}.so"
    so = root / "binaries" / FOLDER / f"{identifier}.so"
    results = {}
    for name in ("explicit", "cvode"):
        a = _swing([str(native)], x86, md, integrators[name])
        b = _swing(_emulated(emulated), so, md, integrators[name])
        worst = max(abs(u - v) / max(1.0, abs(u)) for p, q in zip(a, b) for u, v in zip(p, q))
        print(f"aarch64 vs x86_64, {identifier} 10 s swing, {name}: largest difference {worst:.3g}")
        assert worst <= TOLERANCE, f"largest difference {worst:.3g} ({identifier}, {name})"
        results[name] = a
    # a swing, not a rest: the pendulum left its start by more than a radian
    q2 = [row[2] for row in results["explicit"]]
    assert max(q2) - min(q2) > 1.0, q2
    # two integrators ran (CVODE is not the default one under another name) on the same problem: at
    # 1 s they differ, by no more than their tolerances allow (later the double pendulum, chaotic,
    # takes their differences of 1e-7 to whole radians)
    gap = max(abs(u - v) for u, v in zip(results["explicit"][0][1:], results["cvode"][0][1:]))
    assert 0.0 < gap < 1e-4, gap
