"""Source-code FMUs that really build: every FMU's binaries/ is stripped and rebuilt from its sources/
alone with FMPy's build_platform_binary (cmake and the system compiler, the FMI headers of fmpy, the
files the FMI 2.0 <SourceFiles> or the FMI 3.0 sources/buildDescription.xml list; no SUNDIALS), as a
third-party tool would. Then:

- Model Exchange of a rebuilt FMU is bit-identical to the shipped binary (same C code, no integrator);
- Co-Simulation too, with the default integrator (ode_explicit.c, the same source in both), and the
  controller (no continuous states);
- a source build has no CVODE: it refuses `integrator = 2` with a message.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.validation import validate_fmu

from conftest import DIST, LogCapture, capturing_callbacks
from fmi3_support import fmi3_path

FMUS = ["CartPole.fmu", "CartPoleController.fmu", "fmi3/CartPole.fmu", "fmi3/CartPoleController.fmu",
        "CartDoublePole.fmu", "fmi3/CartDoublePole.fmu"]
STATES = ["q1", "q2", "qd1", "qd2"]   # the cart-pole's
# the plants, each with start values that make it swing and the columns compared
PLANTS = {
    "CartPole": ({"q2": 0.3, "m2": 0.4, "tau1": 0.1}, ["q1", "q2", "qd1", "qd2", "E", "tip_x", "tip_y"]),
    "CartDoublePole": ({"q2": 0.3, "q3": -0.2, "m3": 0.3, "tau1": 0.1},
                       ["q1", "q2", "q3", "qd1", "qd2", "qd3", "E", "tip2_x", "tip2_y", "tip3_x", "tip3_y"]),
}
PLANT_FMUS = [name for name in FMUS if Path(name).stem in PLANTS]


def _cmake_on_path() -> None:
    """build_platform_binary runs `cmake`: the system's, or the one of the venv (pip package cmake)."""
    if shutil.which("cmake") is None:
        os.environ["PATH"] = str(Path(sys.executable).parent) + os.pathsep + os.environ.get("PATH", "")
    if shutil.which("cmake") is None:
        pytest.fail("cmake not found: apt-get install cmake (scripts/setup-cross.sh) or pip install cmake")


def _rebuild(fmu: Path, work: Path) -> Path:
    """fmu without binaries/, rebuilt from sources/ by FMPy, packed again as work/<name>."""
    from fmpy.build import build_platform_binary
    unzipdir = work / "unzipped"
    extract(str(fmu), str(unzipdir))
    shutil.rmtree(unzipdir / "binaries")
    build = work / "cmake"
    build.mkdir()
    # -Werror with FMPy's all_warnings (-Wall -Wextra -Wpedantic): the sources build clean as C99
    build_platform_binary(unzipdir, build_dir=build, all_warnings=True, cmake_options={"CMAKE_C_FLAGS": "-Werror"})
    from cartpole_fmu.archive import folder_entries, write_zip  # the build's one zip writer
    return write_zip(work / fmu.name, folder_entries(unzipdir))


@pytest.fixture(scope="module")
def rebuilt(tmp_path_factory) -> dict[str, Path]:
    _cmake_on_path()
    fmi3_path("CartPole")  # dist/ is built
    result = {}
    for name in FMUS:
        work = tmp_path_factory.mktemp(name.replace("/", "-").replace(".fmu", ""))
        result[name] = _rebuild(DIST / name, work)
    return result


@pytest.mark.parametrize("name", FMUS)
def test_sources_are_what_the_descriptions_list(name):
    """sources/ holds the listed C files and the headers they include, nothing else; the lists have the
    explicit integrator and CVODE's stand-in (SUNDIALS cannot travel as source)."""
    with zipfile.ZipFile(DIST / name) as z:
        files = {n[len("sources/"):] for n in z.namelist() if n.startswith("sources/")}
        xml = z.read("modelDescription.xml")
        build_description = z.read("sources/buildDescription.xml") if "buildDescription.xml" in files \
            else None
    if build_description is None:
        listed = {f.get("name") for f in ET.fromstring(xml).iter("File")}
    else:
        listed = {f.get("name") for f in ET.fromstring(build_description).iter("SourceFile")}
        files.discard("buildDescription.xml")
    assert {f for f in files if f.endswith(".c")} == listed
    assert "ode_cvode.c" not in files
    assert {"ode_explicit.c", "ode_cvode_unavailable.c"} <= listed
    assert ("fmi3_api.c" in listed) == name.startswith("fmi3/")


@pytest.mark.parametrize("name", FMUS)
def test_rebuilt_fmu_validates_and_exports_the_api(name, rebuilt):
    assert validate_fmu(str(rebuilt[name])) == []
    api = "fmi3" if name.startswith("fmi3/") else "fmi2"
    folder = "x86_64-linux" if api == "fmi3" else "linux64"
    identifier = Path(name).stem
    with zipfile.ZipFile(rebuilt[name]) as z:
        assert f"binaries/{folder}/{identifier}.so" in z.namelist()
        so = rebuilt[name].parent / "check.so"
        so.write_bytes(z.read(f"binaries/{folder}/{identifier}.so"))
    symbols = set(subprocess.run(["nm", "-D", "--defined-only", str(so)], capture_output=True, text=True,
                                 check=True).stdout.split()[2::3])
    assert len({s for s in symbols if s.startswith(api)}) == (44 if api == "fmi2" else 75)
    needed = subprocess.run(["readelf", "-d", str(so)], capture_output=True, text=True, check=True).stdout
    # no SUNDIALS: neither linked nor compiled in (its API is CVode*, N_V*, SUN*)
    assert "libsundials" not in needed
    assert not [s for s in symbols if s.startswith(("CVode", "N_V", "SUN"))]


@pytest.mark.parametrize("name", PLANT_FMUS)
def test_model_exchange_of_a_source_build_is_bit_identical(name, rebuilt):
    start, columns = PLANTS[Path(name).stem]
    kwargs = dict(fmi_type="ModelExchange", stop_time=10.0, output_interval=0.01, relative_tolerance=1e-10,
                  start_values=start)
    shipped = simulate_fmu(str(DIST / name), **kwargs)
    source = simulate_fmu(str(rebuilt[name]), **kwargs)
    for column in ["time", *columns]:
        assert np.array_equal(shipped[column], source[column]), column


def _cs(fmu: Path, output_interval=0.01, **kwargs):
    return simulate_fmu(str(fmu), fmi_type="CoSimulation", stop_time=10.0, output_interval=output_interval, **kwargs)


@pytest.mark.parametrize("name", PLANT_FMUS)
@pytest.mark.parametrize("output_interval", [1e-3, 1e-2])
def test_co_simulation_of_a_source_build_is_bit_identical(name, output_interval, rebuilt):
    """The default integrator (ode_explicit.c) is the same source in the binaries and in sources/: a
    source build's Co-Simulation is the shipped one, bit for bit, over a 10 s swing."""
    start, columns = PLANTS[Path(name).stem]
    kwargs = dict(output_interval=output_interval, start_values=start)
    shipped, source = _cs(DIST / name, **kwargs), _cs(rebuilt[name], **kwargs)
    for column in ["time", *columns]:
        assert np.array_equal(shipped[column], source[column]), column
    assert source["q2"].max() > np.pi / 2  # it really swung through hanging down


def test_source_build_refuses_cvode_with_a_message(rebuilt, tmp_path):
    """CVODE is not in a source build: integrator = 2 is refused when the parameters are applied,
    naming the parameter and what to use instead; the binaries accept it."""
    from fmpy.fmi1 import FMICallException
    from fmpy.fmi2 import FMU2Slave
    md = read_model_description(str(rebuilt["CartPole.fmu"]))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    for fmu_file, accepted in ((rebuilt["CartPole.fmu"], False), (DIST / "CartPole.fmu", True)):
        fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(fmu_file), str(tmp_path / fmu_file.parent.name)),
                        modelIdentifier="CartPole", instanceName="cvode")
        log = LogCapture()
        callbacks = capturing_callbacks(log)
        fmu.instantiate(callbacks=callbacks)
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.setInteger([vr["integrator"]], [2])
        try:
            fmu.exitInitializationMode()
            status = 0
        except FMICallException as failure:
            status = failure.status
        assert (status == 0) == accepted, log.text()
        if not accepted:
            assert "integrator = 2 (cvode) is not available" in log.text() and "integrator = 1" in log.text()
        fmu.freeInstance()
        assert callbacks


def test_explicit_integrator_follows_its_tolerance(rebuilt):
    """Error control: with communication steps of 0.5 s the integrator chooses its own steps, and the
    error against FMPy's CVode at rtol 1e-13 (Model Exchange, another integrator) falls with rtol."""
    # (output every 10 ms: FMPy's CVode has a budget of internal steps per output interval)
    reference = simulate_fmu(str(DIST / "CartPole.fmu"), fmi_type="ModelExchange", stop_time=10.0,
                             output_interval=0.01, relative_tolerance=1e-13)[::50]
    errors = {}
    for rtol in (1e-4, 1e-6, 1e-8):
        run = _cs(rebuilt["CartPole.fmu"], output_interval=0.5, start_values={"rtol": rtol})
        assert np.allclose(run["time"], reference["time"], rtol=0, atol=1e-9)
        errors[rtol] = max(np.max(np.abs(run[s] - reference[s])) for s in STATES)
    assert errors[1e-4] > 10 * errors[1e-6] > 100 * errors[1e-8], errors
    assert errors[1e-8] < 1e-4 and errors[1e-4] < 1.0, errors


def test_explicit_integrator_reports_a_failed_step(rebuilt, tmp_path):
    """Derivatives that overflow: the step fails with a message, as with CVODE (no hang, no NaN)."""
    from fmpy.fmi1 import FMICallException
    from fmpy.fmi2 import FMU2Slave
    md = read_model_description(str(rebuilt["CartPole.fmu"]))
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(rebuilt["CartPole.fmu"]), str(tmp_path)),
                    modelIdentifier="CartPole", instanceName="fail")
    # our own callbacks, kept alive (FMPy's default logger can dangle once an FMU logs: conftest.py)
    log = LogCapture()
    callbacks = capturing_callbacks(log)
    fmu.instantiate(callbacks=callbacks)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.setReal([vr["qd2"], vr["l"]], [1e154, 1e-3])
    fmu.exitInitializationMode()
    with pytest.raises(FMICallException) as failure:
        fmu.doStep(0.0, 1.0)
    assert failure.value.status == 3
    assert all(np.isfinite(fmu.getReal([vr[s] for s in STATES])))
    fmu.freeInstance()
    assert "fmi2DoStep: step from t = 0 with h = 1 failed" in log.text(), log.text()
    assert callbacks


@pytest.mark.parametrize("name", ["CartPoleController.fmu", "fmi3/CartPoleController.fmu"])
def test_controller_source_build_is_bit_identical(name, rebuilt):
    """No continuous states, no integrator: Co-Simulation of the source build is the shipped one."""
    t = np.linspace(0, 5, 501)
    signals = np.array(list(zip(t, 0.2 * np.sin(t), np.pi * np.cos(0.5 * t), np.cos(t), -np.sin(2 * t))),
                       dtype=[("time", float), ("q1", float), ("q2", float), ("qd1", float), ("qd2", float)])
    runs = [simulate_fmu(str(f), stop_time=5.0, output_interval=0.01, input=signals,
                         output=["tau1", "energy_error", "mode"]) for f in (DIST / name, rebuilt[name])]
    for column in ["tau1", "energy_error", "mode"]:
        assert np.array_equal(runs[0][column], runs[1][column]), column
    assert set(runs[0]["mode"]) == {0, 1}


def test_fmi2_and_fmi3_source_builds_agree_bit_for_bit(rebuilt):
    """Both source builds run the same core with the same integrator."""
    a, b = _cs(rebuilt["CartPole.fmu"]), _cs(rebuilt["fmi3/CartPole.fmu"])
    for s in ["time", *STATES]:
        assert np.array_equal(a[s], b[s]), s
