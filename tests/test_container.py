"""Each closed loop as one FMU: dist/CartPoleLoop.fmu and dist/CartDoublePoleLoop.fmu, the
container of fmu-manipulation-toolbox built from the loop's SSP (tools/container_fmu.py).

Against the SSP's own text (read here with ElementTree, not with cartpole_fmu/ssp.py): the container's
parameters and their start values, its outputs (the plant's states, the controller's outputs).
Against the FMPy master of the SSP (examples/cosim.py) with the container's coupling (Jacobi:
every FMU steps from the values of the previous communication point): the same trajectory to
1e-9, from the SSP's start values and with a parameter changed on the container. Then the
container alone in three importers that take one FMU: FMPy's simulate_fmu, fmusim and
OMSimulator, each swinging the pole up from hanging with the master's catch time (+-1
communication step), and the FMU Compliance Checker with no warning and no error of its own.

The outside tools (fmusim, OMSimulator, fmuCheck.linux64) are found through $FMUSIM,
$OMSIMULATOR, $FMUCHECK or on PATH; a test skips, saying so, when its tool is absent, and fails
instead when CARTPOLE_REQUIRE_TOOLS=1 (CI, which has them).
"""

from __future__ import annotations

import csv
import math
import os
import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path
from xml.etree import ElementTree

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu

from conftest import DIST, ROOT, SANITIZED
import outside_tools

import container_fmu  # tools/container_fmu.py
import cosim  # examples/cosim.py
from buildconfig import BuildError
from cartpole_fmu import ssp_writer
from cartpole_fmu.fmi_logging import callbacks
from cartpole_fmu.loops import CARTPOLE_LOOP, LOOPS

# the container wraps the release FMUs, whose C the sanitized suite already runs on its own
pytestmark = pytest.mark.skipif(SANITIZED, reason="the container FMUs are release products: tested in the plain suite")

NS = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
      "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues"}
STEP = 0.01
STOP = 12.0
U_MAX = 20.0
# what the container's runtime logs at every instantiation (docs/container.md says why each is harmless)
RUNTIME_MESSAGES = [(1, "FMUContainer 'V2.0'"), (3, "Solver configure...."),
                    (1, "Container use PARALLEL mode with MONO thread.")]


# ---- fixtures -------------------------------------------------------------------------------

@pytest.fixture(scope="session")
def containers(fmu_path, tmp_path_factory) -> dict[str, Path]:
    """Every loop's SSP and container, built afresh from dist/*.fmu."""
    work = tmp_path_factory.mktemp("container")
    built = {}
    for loop in LOOPS:
        ssp_writer.build_ssp(loop, DIST)
        built[loop.name] = container_fmu.build_container(loop, DIST, work)
    return built


@pytest.fixture(scope="session")
def masters(containers):
    """The FMPy master of each loop's SSP."""
    made = {name: cosim.FmpyMaster(DIST / f"{name}.ssp") for name in containers}
    yield made
    for master in made.values():
        master.close()


@pytest.fixture(scope="session")
def jacobi_runs(masters) -> dict[str, np.ndarray]:
    """Each loop on the FMPy master with the container's coupling, from the SSP's start values."""
    return {name: master.run(STOP, STEP, coupling="jacobi") for name, master in masters.items()}


# ---- the SSP, read here -------------------------------------------------------------------

def ssp_bindings(ssp: Path) -> dict[str, dict[str, float]]:
    """component -> {parameter: value} of the SSP's parameter bindings."""
    with zipfile.ZipFile(ssp) as z:
        root = ElementTree.fromstring(z.read("SystemStructure.ssd"))
    return {c.get("name"): {p.get("name"): float(next(iter(p)).get("value"))   # <ssv:Real value=...>
                            for p in c.iterfind("ssd:ParameterBindings//ssv:Parameter", NS)}
            for c in root.iterfind("ssd:System/ssd:Elements/ssd:Component", NS)}


def variables(fmu: Path) -> dict:
    return {v.name: v for v in read_model_description(str(fmu)).modelVariables}


@pytest.mark.parametrize("loop", LOOPS, ids=lambda loop: loop.name)
def test_parameters_are_the_ssps_bindings(containers, loop):
    """Every bound parameter is one of the container's, with the SSP's value as its start value;
    a name bound to both FMUs with one value is one parameter."""
    bindings = ssp_bindings(DIST / loop.archive)
    expected = {**bindings["controller"], **bindings["plant"]}
    assert all(bindings["controller"][n] == bindings["plant"][n] for n in set(bindings["controller"]) &
               set(bindings["plant"])), "this loop's SSP binds a shared name to two values"
    found = {name: v for name, v in variables(containers[loop.name]).items() if v.causality == "parameter"}
    assert set(found) == set(expected)
    for name, value in expected.items():
        assert float(found[name].start) == value, name
    if loop is CARTPOLE_LOOP:   # hanging straight down, exactly
        assert float(found["q2_start"].start) == math.pi


@pytest.mark.parametrize("loop", LOOPS, ids=lambda loop: loop.name)
def test_outputs_are_the_plants_states_and_the_controllers_outputs(containers, loop):
    plant = read_model_description(str(DIST / f"{loop.plant}.fmu"))
    states = [d.variable.derivative.name for d in plant.derivatives]
    controller = [v.name for v in read_model_description(str(DIST / f"{loop.controller}.fmu")).modelVariables
                  if v.causality == "output"]
    assert "tau1" in controller and {"q1", "q2", "qd1", "qd2"} <= set(states)
    found = [v for v in variables(containers[loop.name]).values() if v.causality == "output"]
    assert [v.name for v in found] == states + controller
    # calculated by the embedded FMUs at initialization: no start value copied from the plant's XML
    assert all(v.initial == "calculated" and v.start is None for v in found)
    # in the units of what they carry (and the parameters too)
    embedded = {**variables(DIST / f"{loop.controller}.fmu"), **variables(DIST / f"{loop.plant}.fmu")}
    for v in variables(containers[loop.name]).values():
        if v.causality in ("output", "parameter") and v.type == "Real":
            assert v.unit == embedded[v.name].unit and v.unit, v.name


@pytest.mark.parametrize("loop", LOOPS, ids=lambda loop: loop.name)
def test_container_is_reproducible(containers, loop, tmp_path):
    """Built again elsewhere, from the same SSP: the same bytes."""
    elsewhere = tmp_path / "dist"
    elsewhere.mkdir()
    shutil.copyfile(DIST / loop.archive, elsewhere / loop.archive)
    again = container_fmu.build_container(loop, elsewhere, tmp_path / "work")
    assert again == elsewhere / f"{loop.name}.fmu" and again.read_bytes() == containers[loop.name].read_bytes()
    md = read_model_description(str(again))
    assert md.coSimulation.modelIdentifier == loop.name and float(md.defaultExperiment.stepSize) == STEP
    with zipfile.ZipFile(again) as z:
        assert {i.date_time for i in z.infolist()} == {(2020, 1, 1, 0, 0, 0)}
        assert b"BSD" in z.read(container_fmu.LICENSE_MEMBER) or b"Redistribution" in z.read(
            container_fmu.LICENSE_MEMBER)


def test_an_unchanged_container_is_not_built_again(containers, tmp_path):
    loop = CARTPOLE_LOOP
    elsewhere = tmp_path / "dist"
    elsewhere.mkdir()
    shutil.copyfile(DIST / loop.archive, elsewhere / loop.archive)
    out = container_fmu.build_container(loop, elsewhere, tmp_path / "work")
    assert container_fmu.up_to_date(loop, elsewhere, tmp_path / "work")
    out.write_bytes(b"changed by hand")
    assert not container_fmu.up_to_date(loop, elsewhere, tmp_path / "work")
    assert container_fmu.build_container(loop, elsewhere, tmp_path / "work").read_bytes() == \
        containers[loop.name].read_bytes()
    with zipfile.ZipFile(elsewhere / loop.archive, "a") as z:   # another SSP: built again
        z.writestr("extra.txt", "x")
    assert not container_fmu.up_to_date(loop, elsewhere, tmp_path / "work")


def test_a_description_the_toolbox_refuses_stops_the_build(containers, tmp_path):
    shutil.copyfile(DIST / f"{CARTPOLE_LOOP.plant}.fmu", tmp_path / "plant.fmu")
    shutil.copyfile(DIST / f"{CARTPOLE_LOOP.controller}.fmu", tmp_path / "controller.fmu")
    (tmp_path / "bad.json").write_text('{"name": "bad.fmu", "fmu": ["plant.fmu", "controller.fmu"], '
                                       '"output": [["plant.fmu", "no_such_port", "x"]]}')
    with pytest.raises(BuildError, match=r"fmu_manipulation_toolbox refused bad.json: .*no_such_port"):
        container_fmu.run_toolbox(tmp_path / "bad.json", tmp_path)


def test_a_missing_toolbox_is_said_clearly(monkeypatch):
    monkeypatch.setitem(sys.modules, "fmu_manipulation_toolbox.version", None)
    with pytest.raises(BuildError, match=r"fmu_manipulation_toolbox is not installed: pip install -r "
                                         r"requirements.txt"):
        container_fmu.toolbox_version()


# ---- the container against the master of its SSP ------------------------------------------

def state_names(result: np.ndarray) -> list[str]:
    return [n.split(".", 1)[1] for n in result.dtype.names if re.fullmatch(r"plant\.qd?\d", n)]


def assert_same_trajectory(master_run: np.ndarray, container_run: np.ndarray, what: str):
    assert len(container_run) == len(master_run)
    assert np.max(np.abs(container_run["time"] - master_run["time"])) <= 1e-9
    for name in state_names(master_run):
        gap = np.max(np.abs(container_run[name] - master_run[f"plant.{name}"]))
        assert gap <= 1e-9, f"{what}: {name} differs from the FMPy master (jacobi) by {gap:.3g}"
    gap = np.max(np.abs(container_run["tau1"] - master_run["controller.tau1"]))
    assert gap <= 1e-9, f"{what}: tau1 differs from the FMPy master (jacobi) by {gap:.3g}"


def simulate(fmu: Path, start_values: dict | None = None) -> np.ndarray:
    md = read_model_description(str(fmu))
    outputs = [v.name for v in md.modelVariables if v.causality == "output"]
    return simulate_fmu(str(fmu), stop_time=STOP, output_interval=STEP, output=outputs,
                        start_values=start_values or {})


@pytest.mark.parametrize("loop", LOOPS, ids=lambda loop: loop.name)
def test_fmpy_runs_the_loop_of_the_ssp(containers, jacobi_runs, loop):
    """simulate_fmu on the container alone: the master's trajectory (jacobi), its catch time."""
    r, m = simulate(containers[loop.name]), jacobi_runs[loop.name]
    assert_same_trajectory(m, r, f"{loop.name} in FMPy")
    caught, expected = cosim.catch_time(r, prefix=""), cosim.catch_time(m)
    assert caught is not None and expected is not None
    assert abs(caught - expected) <= STEP + 1e-9, f"{loop.name}: caught at {caught} s, the master at {expected} s"


def test_the_cart_pole_swings_up_from_hanging(containers):
    r = simulate(containers[CARTPOLE_LOOP.name])
    assert r["q2"][0] == math.pi and r["qd2"][0] == 0.0 and r["q1"][0] == 0.0
    caught = cosim.catch_time(r, prefix="")
    assert caught is not None and caught < 10.0 and STOP - caught >= 2.0
    assert np.ptp(r["q2"]) > math.pi / 2          # it pumped: more than a quarter turn
    assert np.max(np.abs(r["tau1"])) <= U_MAX and np.max(np.abs(r["q1"])) < 2.0
    assert np.all(r["mode"][r["time"] >= caught] == 1)


def test_a_shared_parameter_sets_both_fmus(containers, masters):
    """m1 of the container is the plant's cart mass and the controller's model of it: the
    container with m1 = 2 runs the master's loop with plant.m1 = controller.m1 = 2."""
    r = simulate(containers[CARTPOLE_LOOP.name], {"m1": 2.0, "u_max": 15.0})
    m = masters[CARTPOLE_LOOP.name].run(STOP, STEP, coupling="jacobi",
                                        start_values={"plant.m1": 2.0, "controller.m1": 2.0,
                                                      "controller.u_max": 15.0})
    assert_same_trajectory(m, r, "m1 = 2, u_max = 15")
    assert np.max(np.abs(r["tau1"])) <= 15.0
    only_plant = masters[CARTPOLE_LOOP.name].run(STOP, STEP, coupling="jacobi", start_values={"plant.m1": 2.0})
    assert np.max(np.abs(only_plant["plant.q2"] - r["q2"])) > 1e-3   # the controller's m1 did change


def run_slave(fmu: Path, unzipdir: Path) -> tuple[list[str], list[tuple[int, str]]]:
    """A 12 s run of the container on FMPy's FMU2Slave with this project's callbacks
    (cartpole_fmu/fmi_logging.py): the status of every call (but fmi2Instantiate's, an instance) and
    the messages the instance logged, (status, text)."""
    from fmpy import extract
    from fmpy.fmi2 import FMU2Slave

    calls, messages = [], []
    functions = callbacks(lambda component, instance, status, category, message:
                          messages.append((status, message.decode())))
    _KEPT.append(functions)   # FMPy's proxy keeps forwarding to it (fmpy_prints_again)
    slave = FMU2Slave(guid=read_model_description(str(fmu)).guid, modelIdentifier=fmu.stem,
                      unzipDirectory=extract(str(fmu), unzipdir=str(unzipdir)), instanceName="loop",
                      fmiCallLogger=calls.append)
    slave.instantiate(callbacks=functions)
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    for k in range(round(STOP / STEP)):
        slave.doStep(k * STEP, STEP)
    slave.terminate()
    slave.freeInstance()
    statuses = [call.rsplit("->", 1)[1].strip() for call in calls if "->" in call and "fmi2Instantiate" not in call]
    return statuses, messages


@pytest.fixture(scope="module", autouse=True)
def fmpy_prints_again():
    """FMPy's C logger proxy forwards the messages of every FMU instantiated with FMPy's default
    callbacks to the Python logger of the last callbacks it was given, process-wide; freed, that
    logger crashes the next FMU that logs (the container always does: docs/container.md). So
    run_slave's callbacks are kept alive, and after this file the proxy prints again."""
    yield
    from fmpy.fmi2 import printLogMessage
    _KEPT.append(callbacks(printLogMessage))


_KEPT = []


def test_every_call_returns_ok_despite_the_error_message(containers, tmp_path):
    """The error-level message comes with no error status: instantiation gives an instance and
    every call of a 12 s run returns fmi2OK."""
    statuses, _ = run_slave(containers[CARTPOLE_LOOP.name], tmp_path / "unzipped")
    assert len(statuses) == round(STOP / STEP) + 4 and set(statuses) == {"OK"}


def test_the_runtime_logs_three_known_messages_and_nothing_else(containers, tmp_path):
    """At instantiation the container's runtime logs its version, an error-level trace of its
    Model Exchange solver and its scheduling mode (docs/container.md), whatever loggingOn is
    (here off), and nothing more over the whole run."""
    _, messages = run_slave(containers[CARTPOLE_LOOP.name], tmp_path / "unzipped")
    assert messages == RUNTIME_MESSAGES


# ---- the container in the importers that take one FMU -------------------------------------

def read_csv(path: Path) -> np.ndarray:
    """A result CSV as a structured array of floats; a column that repeats (OMSimulator's time)
    is kept once, a time that repeats (OMSimulator writes each point before and after the step)
    keeps its last row."""
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    header = [name.strip() for name in rows[0]]
    keep = [i for i, name in enumerate(header) if name not in header[:i]]
    data = np.array([[float(row[i]) for i in keep] for row in rows[1:] if row])
    last = np.r_[data[1:, 0] != data[:-1, 0], True]
    return np.rec.fromarrays(data[last].T, names=[header[i] for i in keep])


def assert_catches_as_the_master(r: np.ndarray, jacobi_runs, what: str):
    expected = cosim.catch_time(jacobi_runs[CARTPOLE_LOOP.name])
    assert r["q2"][0] == pytest.approx(math.pi, abs=1e-11), f"{what}: does not start hanging"
    assert r["time"][-1] == pytest.approx(STOP) and len(r) == round(STOP / STEP) + 1
    caught = cosim.catch_time(r, prefix="")
    assert caught is not None and abs(caught - expected) <= STEP + 1e-9, \
        f"{what}: caught at {caught} s, the FMPy master (jacobi) at {expected} s"


def test_fmusim_swings_up(containers, jacobi_runs, tmp_path):
    fmusim = outside_tools.tool("fmusim")
    out = tmp_path / "fmusim.csv"
    done = subprocess.run([fmusim, "--interface-type", "cs", "--output-interval", str(STEP), "--stop-time",
                           str(STOP), "--output-file", str(out), str(containers[CARTPOLE_LOOP.name])],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stdout + done.stderr
    assert_catches_as_the_master(read_csv(out), jacobi_runs, "fmusim")


def test_omsimulator_swings_up(containers, jacobi_runs, tmp_path):
    oms = outside_tools.tool("omsimulator")
    out = tmp_path / "oms.csv"
    done = subprocess.run([oms, "--mode=cs", f"--stopTime={STOP}", f"--intervals={round(STOP / STEP)}",
                           f"--resultFile={out}", f"--tempDir={tmp_path}", str(containers[CARTPOLE_LOOP.name])],
                          capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert done.returncode == 0, done.stdout + done.stderr
    # the only complaints are the runtime's known messages, which OMSimulator passes on
    complaints = [line for line in done.stdout.splitlines() if re.match(r"\s*(warning|error):", line)]
    assert all(any(text in line for _, text in RUNTIME_MESSAGES) for line in complaints), done.stdout
    assert_catches_as_the_master(read_csv(out), jacobi_runs, "OMSimulator")


@pytest.mark.parametrize("loop", LOOPS, ids=lambda loop: loop.name)
def test_compliance_checker_finds_nothing(containers, loop, tmp_path):
    checker = outside_tools.tool("fmucheck")
    done = subprocess.run([checker, "-k", "cs", "-h", str(STEP), "-s", str(STOP), "-o", str(tmp_path / "out.csv"),
                           str(containers[loop.name])], capture_output=True, text=True, timeout=300)
    text = done.stdout + done.stderr
    assert "Simulation finished successfully" in text, text
    assert re.search(r"Checker reported:\s*0 Warning\(s\)\s*0 Error\(s\)", text), text
    # what the FMU itself reported: the runtime's three messages of every instantiation
    assert re.search(r"FMU reported:\s*3 warning\(s\) and error\(s\)", text), text
