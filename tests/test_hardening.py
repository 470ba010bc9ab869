"""The hardened FMU (issue 7): the C importer tests/c/fmu_driver.c, which dlopen()s the
binary of the FMU under test and drives the FMI 2.0 API directly (life cycles, many
instances, 10 000 instantiate/free cycles, every call in every forbidden state, bad
arguments, 8 threads bit for bit against one, a 10^6-step soak), run plain, under
valgrind and under ThreadSanitizer; the seed corpora and regression inputs of the fuzz
harnesses (FMI 2.0 and FMI 3.0 of CartPole, FMI 2.0 of both controllers) replayed under
ASan + UBSan; and positive controls showing that a sanitizer report
really fails a run.

With CARTPOLE_DIST=dist/sanitize (scripts/test-sanitize.sh) the driver and the binary
are the ASan + UBSan ones; valgrind and TSan then run in the plain suite only."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import DIST, ROOT, SANITIZED, build_module

GROUPS = ["lifecycle", "instances", "cycles", "states", "inputs", "threads", "soak"]
SOAK_STEPS = 100_000 if SANITIZED else 1_000_000   # about 5 s under ASan, 30 s plain
VARIANT = "thread" if DIST.name == "tsan" else "address"


build = build_module()
hardening = build.hardening


@pytest.fixture(scope="session")
def config():
    """The build's configuration (tools/buildconfig.py): compiler, FMI headers, models."""
    return build.configure()


@pytest.fixture(scope="session")
def toolchain(config):
    return config.cc, config.fmi_include


def _stale(binary: Path, *sources: Path) -> bool:
    return not binary.exists() or any(s.stat().st_mtime > binary.stat().st_mtime for s in sources)


@pytest.fixture(scope="session")
def driver(config, fmu_path) -> Path:
    """The driver of the build under test (rebuilt when its source is newer)."""
    root = ROOT / "build" / (DIST.name if SANITIZED else "")
    binary = root / "test" / "fmu_driver"
    if _stale(binary, *hardening.DRIVER_SOURCES, hardening.DRIVER_SOURCE.with_suffix(".h")):
        extra = hardening.VARIANTS[VARIANT][1] if SANITIZED else []
        hardening.build_driver(config.variant(build_dir=root), extra=extra)
    return binary


@pytest.fixture(scope="session")
def cartpole_so(unzipdir) -> Path:
    """The binary shipped in the FMU under test."""
    return Path(unzipdir) / "binaries" / "linux64" / "CartPole.so"


def driver_env() -> dict[str, str]:
    # a sanitized driver carries its runtime; leaks of the FMU count there
    return hardening.sanitizer_env() if SANITIZED else {k: v for k, v in os.environ.items()
                                                        if k not in ("LD_PRELOAD", "ASAN_OPTIONS")}


def run_driver(command: list[str], timeout: float = 600, env: dict[str, str] | None = None):
    out = subprocess.run(command, capture_output=True, text=True, timeout=timeout, env=env or driver_env())
    text = out.stdout + out.stderr
    summary = re.findall(r"^(\d+) passed, (\d+) failed", out.stdout, re.MULTILINE)
    return out, text, (tuple(map(int, summary[-1])) if summary else None)


@pytest.mark.parametrize("group", GROUPS)
def test_driver(group, driver, cartpole_so):
    command = [str(driver), "--only", group, str(cartpole_so)]
    if group == "soak":
        command[1:1] = ["--soak-steps", str(SOAK_STEPS)]
    out, text, summary = run_driver(command)
    print(text)  # the figures (cases, RSS, energy) for -rP / the README
    assert summary is not None, f"no summary line:\n{text}"
    passed, failed = summary
    assert out.returncode == 0 and failed == 0 and passed > 0, text


def test_driver_fails_when_the_fmu_misbehaves(driver, toolchain, tmp_path):
    """The driver's own failure paths: bad usage, a library that is no FMU, and a binary
    that is not CartPole (CartPoleController: instantiation with CartPole's GUID fails)."""
    env = driver_env()
    assert subprocess.run([str(driver)], capture_output=True, env=env).returncode == 2
    assert subprocess.run([str(driver), str(tmp_path / "missing.so")], capture_output=True, env=env).returncode == 2
    controller = ROOT / "build" / (DIST.name if SANITIZED else "") / "CartPoleController" / "binaries" / "linux64" \
        / "CartPoleController.so"
    if not controller.exists():
        pytest.skip(f"{controller} not built")
    out, text, summary = run_driver([str(driver), "--only", "lifecycle,states", str(controller)])
    assert out.returncode == 1 and summary and summary[1] > 0, text


@pytest.mark.skipif(SANITIZED, reason="valgrind cannot run ASan/TSan binaries: it runs in the plain suite")
def test_driver_under_valgrind(driver, cartpole_so):
    """memcheck: zero errors, zero leaks (definite, indirect, possible), over every group with
    --quick (200 cycles, 200 thread steps, 2000 soak steps: valgrind is ~50x slower)."""
    if shutil.which("valgrind") is None:
        pytest.skip("valgrind is not installed (apt-get install valgrind; scripts/setup.sh installs it)")
    command = ["valgrind", "--tool=memcheck", "--leak-check=full", "--show-leak-kinds=definite,indirect,possible",
               "--errors-for-leak-kinds=definite,indirect,possible", "--error-exitcode=99", str(driver), "--quick",
               str(cartpole_so)]
    out, text, summary = run_driver(command, timeout=900)
    print(text)
    assert out.returncode == 0, text
    assert re.search(r"ERROR SUMMARY: 0 errors from 0 contexts", text), text
    assert "All heap blocks were freed" in text or re.search(r"definitely lost: 0 bytes", text), text
    assert summary and summary[1] == 0 and summary[0] > 0, text


@pytest.fixture(scope="session")
def tsan_build() -> Path:
    root = ROOT / "build" / "tsan"
    binary = root / "test" / "fmu_driver"
    sources = [*hardening.DRIVER_SOURCES, hardening.DRIVER_SOURCE.with_suffix(".h"),
               *sorted((ROOT / "fmu_src").rglob("*.[ch]"))]
    if _stale(binary, *sources) or _stale(root / "CartPole" / "binaries" / "linux64" / "CartPole.so", *sources):
        done = subprocess.run([sys.executable, str(ROOT / "build.py"), "--sanitize=thread"], capture_output=True,
                              text=True, timeout=600)
        assert done.returncode == 0, done.stdout + done.stderr
    return root


@pytest.mark.skipif(SANITIZED, reason="ThreadSanitizer runs in the plain suite (it cannot share a process with ASan)")
def test_threads_under_thread_sanitizer(tsan_build):
    """The 8-thread group (and instances, cycles: instantiation in parallel) under TSan:
    no data race between instances, and still bit for bit like a single thread."""
    env = {k: v for k, v in os.environ.items() if k not in ("LD_PRELOAD", "ASAN_OPTIONS")}
    env["TSAN_OPTIONS"] = "halt_on_error=1:abort_on_error=1:second_deadlock_stack=1"
    so = tsan_build / "CartPole" / "binaries" / "linux64" / "CartPole.so"
    out, text, summary = run_driver([str(tsan_build / "test" / "fmu_driver"), "--quick", "--only",
                                     "threads,instances,cycles", str(so)], env=env)
    print(text)
    assert out.returncode == 0 and "ThreadSanitizer" not in text, text
    assert summary and summary[1] == 0, text


@pytest.fixture(scope="session", params=list(hardening.HARNESSES))
def harness(request) -> "hardening.Harness":
    return hardening.HARNESSES[request.param]


def test_fuzz_corpus_and_regressions_replay(harness, config):
    """Every seed and every input that once found a bug runs clean under ASan + UBSan and the
    harness's own checks, for each harness (fmi2, fmi3: CartPole; controller: CartPoleController;
    double_controller: CartDoublePoleController; tests/fuzz/README.md)."""
    binary = hardening.build_replay(config, harness=harness)
    regressions = sorted(p for p in harness.regressions.iterdir() if p.is_file())
    seeds = sorted(p for p in harness.corpus.iterdir() if p.is_file())
    assert regressions and seeds
    out = hardening.replay(binary, [harness.corpus, harness.regressions])
    text = out.stdout + out.stderr
    assert out.returncode == 0, text
    assert f"replayed {len(regressions) + len(seeds)} inputs" in text, text


def test_fmi3_harness_knows_the_model_description(config):
    """What the build tells fuzz_fmi3.c of CartPole (one letter per value reference) agrees
    with the FMI 3.0 model description of the FMU, as FMPy reads it."""
    import fmpy

    fmu = ROOT / "dist" / "fmi3" / "CartPole.fmu"
    if not fmu.exists():
        pytest.skip(f"{fmu} not built")
    md = fmpy.read_model_description(str(fmu))
    defines = dict(d[2:].split("=", 1) for d in hardening._fmi3_defines(config.model("CartPole")))
    letters = defines["FUZZ_VARIABLES"].strip('"')
    expected = {}
    for v in md.modelVariables:
        if v.type == "Float64":
            expected[v.valueReference] = {"parameter": "p", "input": "u", "independent": "t"}.get(v.causality, "f")
        else:
            expected[v.valueReference] = {"Enumeration": "e", "Int64": "e", "Int32": "i", "Boolean": "b"}[v.type]
    assert letters == "".join(expected[k] for k in range(len(expected)))
    assert defines["FUZZ_TOKEN"].strip('"') == md.guid
    assert int(defines["FUZZ_STATES"]) == len(md.derivatives) == 4


@pytest.mark.parametrize("name", list(hardening.HARNESSES))
def test_fuzzer_runs(name, config, tmp_path):
    """A short libFuzzer run of each harness (scripts/test-sanitize.sh fuzzes each for its share of
    60 s)."""
    if hardening.clang() is None:
        pytest.skip("clang is not installed (scripts/setup.sh installs clang and libclang-rt-*-dev; "
                    "scripts/test-sanitize.sh fuzzes for 60 s)")
    harness = hardening.HARNESSES[name]
    binary = hardening.build_fuzzer(config, harness=harness)
    out = subprocess.run([str(binary), "-runs=3000", f"-timeout={hardening.FUZZ_TIMEOUT_SECONDS}",
                          f"-max_len={hardening.FUZZ_MAX_LEN}", f"-artifact_prefix={tmp_path}/", str(tmp_path),
                          str(harness.corpus)], capture_output=True, text=True, timeout=600,
                         env=hardening.sanitizer_env())
    text = out.stdout + out.stderr
    assert out.returncode == 0, text[-4000:]
    assert "Done 3000 runs" in text, text[-4000:]


# ---- positive controls: a sanitizer report fails the run ----

BUGGY = r"""
#include <stdlib.h>
#include <string.h>
int overflow(int n) { char *p = malloc(8); memset(p, 1, (size_t)n); int r = p[n - 1]; free(p); return r; }
int signed_overflow(int n) { return n + 2147483647; }
"""


@pytest.fixture(scope="session")
def buggy_library(toolchain, tmp_path_factory) -> Path:
    cc, _ = toolchain
    out = tmp_path_factory.mktemp("buggy") / "libbuggy.so"
    source = out.with_suffix(".c")
    source.write_text(BUGGY)
    subprocess.run([cc, "-shared", "-fPIC", *hardening.VARIANTS["address"][1], str(source), "-o", str(out)],
                   check=True)
    return out


@pytest.mark.parametrize("call, report", [("overflow(16)", "heap-buffer-overflow"),
                                          ("signed_overflow(2)", "runtime error: signed integer overflow")])
def test_a_sanitizer_report_kills_the_python_process(call, report, buggy_library, toolchain, tmp_path):
    """What scripts/test-sanitize.sh relies on: a python process with the environment of
    hardening.run_sanitized dies at the first report in a library it loads (so pytest, or the
    test that started the process, fails), and an ASan report also lands in the reports
    folder, where run_sanitized finds it even when nobody checked the dead process."""
    cc, _ = toolchain
    env = hardening.python_sanitizer_env(cc, tmp_path)
    code = f"import ctypes; lib = ctypes.CDLL({str(buggy_library)!r}); lib.{call}; print('survived')"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=120)
    reports = "".join(p.read_text(errors="replace") for p in tmp_path.iterdir())
    assert out.returncode != 0 and "survived" not in out.stdout, out.stdout + out.stderr
    # gcc's libubsan ignores log_path and writes to stderr: its reports fail by the death alone
    assert report in (reports if "runtime error" not in report else out.stderr), reports + out.stderr


def test_run_sanitized_fails_on_a_report_even_when_the_command_succeeds(buggy_library, tmp_path):
    """A child process that reports (and dies) while its parent exits 0: still a failure."""
    child = f"import ctypes; ctypes.CDLL({str(buggy_library)!r}).overflow(16)"
    parent = f"import subprocess, sys; subprocess.run([sys.executable, '-c', {child!r}]); sys.exit(0)"
    out = subprocess.run([sys.executable, str(ROOT / "tools" / "hardening.py"), "run-sanitized",
                          str(tmp_path / "reports"), "--", sys.executable, "-c", parent],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode != 0 and "sanitizer report" in out.stdout, out.stdout + out.stderr


@pytest.mark.skipif(not SANITIZED, reason="checks the sanitized build (CARTPOLE_DIST=dist/sanitize)")
def test_the_suite_runs_on_instrumented_code(cartpole_so):
    """Under scripts/test-sanitize.sh the FMU under test is instrumented and this very
    process has the sanitizer runtime loaded."""
    needed = subprocess.run(["readelf", "-d", str(cartpole_so)], capture_output=True, text=True, check=True).stdout
    runtime = "libtsan" if VARIANT == "thread" else "libasan"
    assert runtime in needed
    assert runtime in Path("/proc/self/maps").read_text()
