"""Co-simulation of the closed loop (dist/CartPoleLoop.ssp: CartPole + CartPoleController)
with the FMPy master of examples/cosim.py (Gauss-Seidel and Jacobi coupling), with
libcosim, with Ecos and (when installed) with OMSimulator, and the clear errors for bad system
descriptions. The controller FMU on its own: tests/test_cartpole_controller.py."""

from __future__ import annotations

import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import cosim  # examples/cosim.py
from cartpole_fmu import ssp as sspmod
from cartpole_fmu import ssp_writer
from cartpole_fmu.loops import CARTPOLE_LOOP
from conftest import child_env
from cosim_support import declare_loop
from engines import ecos_runner, libcosim_runner, omsimulator_runner  # examples/engines/
import outside_tools  # tests/outside_tools.py: finding OMSimulator

ROOT = Path(__file__).resolve().parents[1]

STEP = 0.01
U_MAX = 20.0
STATE = ("q1", "q2", "qd1", "qd2")
PLANT_PARAMETERS = ("m2", "l", "fp", "fa")


# ---- fixtures ---------------------------------------------------------------------------

# dist/CartPoleLoop.ssp (packed afresh from dist/*.fmu and fmu_src/loops/CartPoleLoop.ssd), one FMPy
# master for the session, and the runs from rest hanging straight down, default parameters, 10 ms
# steps, 12 s, on every engine
declare_loop(globals(), CARTPOLE_LOOP, ROOT / "dist", ("fmu_path", "controller_fmu_path"),
             ssp="ssp_path", master="master", runs="default_runs", stop_time=12.0, step=STEP)


def assert_swings_up_and_holds(r: np.ndarray, catch_by: float, cart_limit: float, u_max: float, what: str):
    caught = cosim.catch_time(r)
    assert caught is not None and caught < catch_by, (
        f"{what}: not caught upright before {catch_by} s (catch time {caught}); final wrap(q2) = "
        f"{cosim.wrap(r['plant.q2'][-1]):+.3g}, qd2 = {r['plant.qd2'][-1]:+.3g}")
    assert r["time"][-1] - caught >= 2.0 - 1e-9, f"{what}: held for less than 2 s"
    tau = r["plant.tau1"]
    assert np.all(np.isfinite(tau)) and np.max(np.abs(tau)) <= u_max, \
        f"{what}: |tau1| reached {np.max(np.abs(tau))} > u_max = {u_max}"
    assert np.max(np.abs(r["plant.q1"])) < cart_limit, \
        f"{what}: cart left +-{cart_limit} m (max |q1| = {np.max(np.abs(r['plant.q1'])):.3f})"
    # and the balance mode is what holds it
    assert np.all(r["controller.mode"][r["time"] >= caught] == 1), f"{what}: not in balance mode after the catch"


# ---- the loop from rest hanging straight down -----------------------------------------------

@pytest.mark.parametrize("runner", ["fmpy-gauss-seidel", "fmpy-jacobi", "libcosim", "ecos"])
def test_swings_up_from_rest_and_holds(default_runs, runner):
    r = default_runs[runner]
    # it starts from the SSP's start values: hanging straight down at rest, exactly
    assert r["plant.q2"][0] == math.pi and r["plant.qd2"][0] == 0.0 and r["plant.qd1"][0] == 0.0
    assert r["plant.q1"][0] == 0.0
    assert len(r) == 1201 and r["time"][-1] == pytest.approx(12.0, abs=1e-12)
    assert np.allclose(np.diff(r["time"]), STEP, atol=1e-12)
    assert_swings_up_and_holds(r, catch_by=10.0, cart_limit=2.0, u_max=U_MAX, what=runner)
    # the swing-up really needs the pumping: the pole went through more than a quarter turn
    assert np.ptp(r["plant.q2"]) > math.pi / 2


# What the README and docs/cosimulation.md state for the default loop (hanging at rest, defaults, 10 ms): the catch
# time of each coupling to +-0.05 s (the swing-up takes a whole number of 10 ms steps; the
# window leaves room for an integrator inside the plant that differs in the last digits) and
# the cart's excursion below 1 m.
README_CATCH = {"fmpy-gauss-seidel": 3.73, "fmpy-jacobi": 3.80, "libcosim": 3.80, "ecos": 3.80}


@pytest.mark.parametrize("runner", list(README_CATCH))
def test_default_loop_as_the_readme_states(default_runs, runner):
    r = default_runs[runner]
    caught = cosim.catch_time(r)
    assert caught == pytest.approx(README_CATCH[runner], abs=0.05), f"{runner}: caught at {caught} s"
    assert np.max(np.abs(r["plant.q1"])) < 1.0, f"{runner}: max |q1| = {np.max(np.abs(r['plant.q1'])):.3f} m"


def test_libcosim_and_fmpy_jacobi_agree(default_runs):
    """Same coupling semantics, different engines: the same trajectory to 1e-9, in every
    connector (Real and the Integer mode)."""
    a, b = default_runs["libcosim"], default_runs["fmpy-jacobi"]
    assert a.dtype == b.dtype
    for name in a.dtype.names:
        gap = np.max(np.abs(a[name].astype(float) - b[name].astype(float)))
        assert gap <= 1e-9, f"{name}: libcosim and the FMPy master (jacobi) differ by {gap:.3g}"
    # libcosim handles the Integer output: both modes appear and it switches once
    assert set(np.unique(a["controller.mode"])) == {0, 1}


def test_ecos_and_libcosim_agree(default_runs):
    """Ecos couples as libcosim does but counts time in doubles (t += h) rather than in
    integer nanoseconds: its time grid is off by ~1e-13 s, the step sizes the FMUs get
    differ in the last bits, and over the chaotic 12 s swing-up the plant's trajectory
    differs by ~1e-11 (measured: 7e-12 in the states, 9e-11 in the force)."""
    a, e = default_runs["libcosim"], default_runs["ecos"]
    assert a.dtype == e.dtype
    gap = np.max(np.abs(a["time"] - e["time"]))
    assert 0.0 < gap < 1e-12, f"time grids differ by {gap:.3g}"
    for name in ("plant.q1", "plant.q2", "plant.qd1", "plant.qd2", "plant.E", "plant.tau1"):
        gap = np.max(np.abs(a[name] - e[name]))
        assert gap <= 1e-9, f"{name}: Ecos and libcosim differ by {gap:.3g}"
    # Ecos records after the transfer: the controller's outputs are already its answer to
    # x_k, which libcosim reads one step later (and the plant applies over the next step)
    assert np.max(np.abs(e["controller.tau1"][:-1] - a["controller.tau1"][1:])) <= 1e-9
    assert np.max(np.abs(e["controller.tau1"][:-1] - e["plant.tau1"][1:])) == 0.0
    assert np.array_equal(e["controller.mode"][:-1], a["controller.mode"][1:])


def test_gauss_seidel_and_jacobi_differ_by_the_one_step_delay(default_runs):
    gs, ja = default_runs["fmpy-gauss-seidel"], default_runs["fmpy-jacobi"]
    f_x0 = gs["controller.tau1"][0]
    # Gauss-Seidel: the force at t_k is the controller's answer to x_k, no delay
    assert gs["plant.tau1"][0] == f_x0 and gs["plant.tau1"][1] != f_x0
    assert np.array_equal(gs["controller.q2"], gs["plant.q2"])
    # Jacobi: initialization settles f(x0); the first two steps apply it, then the force lags one step
    assert ja["plant.tau1"][0] == f_x0 and ja["plant.tau1"][1] == f_x0
    assert ja["plant.tau1"][2] != f_x0
    assert np.array_equal(ja["controller.q2"], ja["plant.q2"])
    # different semantics, visibly different trajectories; both succeed (tests above)
    assert np.max(np.abs(gs["plant.q2"] - ja["plant.q2"])) > 0.1


def test_master_reuses_its_instances(master):
    first = master.run(1.0, STEP, {"plant.q2": 2.0})
    master.run(0.5, STEP, {"plant.q2": -1.0, "controller.u_max": 3.0})
    again = master.run(1.0, STEP, {"plant.q2": 2.0})
    assert np.array_equal(first, again)
    assert first["plant.q2"][0] == 2.0


def test_libcosim_applies_the_ssp_parameter_bindings(ssp_path, tmp_path):
    """libcosim applies the SSP's parameter values itself: with u_max = 12 in the
    controller's binding, the force saturates at 12 N, not at 20 N."""
    variant = ssp_writer.rewrite_ssp(ssp_path, tmp_path / "umax12.ssp",
                                 lambda s: s.replace('name="u_max"><ssv:Real value="20.0"',
                                                     'name="u_max"><ssv:Real value="12.0"'))
    r = libcosim_runner.run_libcosim(variant, 3.0, STEP)
    assert np.max(np.abs(r["plant.tau1"])) == 12.0
    assert np.array_equal(r, cosim.run_fmpy(variant, 3.0, STEP, coupling="jacobi"))


def test_libcosim_applies_the_initial_state_itself(ssp_path):
    """The SSP gives the initial state as the plant's start parameters q1_start ... qd2_start,
    which libcosim applies on its own (it applies bindings to parameters and inputs only):
    straight from libcosim's loader, with no help from the runner, the plant starts
    hanging at q2 = pi, not at the FMU's default q2 = 0.1."""
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimObserver import CosimObserver

    d = sspmod.load_ssp(ssp_path)
    try:
        q2 = d.components["plant"].variables["q2"].value_reference
        assert d.components["plant"].start_values["q2_start"] == math.pi
        assert "q2" not in d.components["plant"].start_values
    finally:
        d.close()
    execution = libcosim_runner.load_execution(ssp_path, STEP)
    plant = {i.name.decode(): i.index for i in execution.slave_infos()}["plant"]
    observer = CosimObserver.create_time_series(buffer_size=4)
    execution.add_observer(observer)
    observer.start_time_series(plant, q2, CosimVariableType.REAL)
    assert execution.step(1)
    values, _ = libcosim_runner._samples(observer, "Real", plant, q2, 2)
    assert values[0] == math.pi


LOADERS = {
    # each engine loads the SSP and initializes it at its most talkative log level
    "libcosim": """
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
log_output_level(CosimLogLevel.TRACE)
execution = CosimExecution.from_ssp_file(SSP, step_size=10_000_000)
assert execution.step(1)
""",
    "ecos": """
from ecospy import EcosLib, EcosSimulation
EcosLib.set_log_level("trace")
sim = EcosSimulation(ssp_path=SSP, step_size=0.01)
assert sim.init(0.0, "start")
sim.step(1)
""",
    "fmpy": """
import cosim
with cosim.FmpyMaster(SSP) as master:
    master.run(0.02, 0.01)
    assert master.log.messages == [], master.log.messages
""",
}


# libcosim reads no FMI 2.0 Enumeration at all and says so once for the plant's `integrator` (the
# Enumeration of docs/variables.md); it then runs with the FMU's default, the explicit integrator.
# That is the engine's limitation, not a problem of the SSP: no other warning is tolerated.
ENGINE_LIMITATION = re.compile(r"FMI 2\.0 Enumeration variable type not supported, variable with name "
                               r"integrator will be ignored")


@pytest.mark.parametrize("engine", list(LOADERS))
def test_loading_the_ssp_is_warning_free(ssp_path, engine):
    """Everything the engines print while they load and initialize the SSP, at their most
    detailed log level: no warning and no error (libcosim once warned 'SSP parameter set
    plant: Non-input causality for variable plant:q1', x4, twice, for an initial state
    bound to the outputs q1 ... qd2)."""
    code = f"SSP = {str(ssp_path)!r}\nROOT = {str(ROOT)!r}\n" + LOADERS[engine] + "print('loaded')\n"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT,
                          env=child_env())
    output = done.stdout + done.stderr
    assert done.returncode == 0 and "loaded" in done.stdout, output
    complaints = [line for line in output.splitlines() if re.search(r"warn|error|non-input", line, re.IGNORECASE)
                  and not ENGINE_LIMITATION.search(line)]
    assert complaints == [], "\n".join(complaints)
    if engine != "fmpy":   # and the log level shows what it would have said: it is really talking
        assert re.search(r"trace|debug", output), output


def test_ecos_applies_the_parameter_sets_and_overrides(ssp_path, tmp_path):
    """Ecos applies the SSP's sets (asked for by their one name) and the overrides written
    into them: the plant starts at the override, the force saturates at the overridden
    u_max, and the run is libcosim's (to the time-grid rounding, see above)."""
    values = {"plant.q2": 3.0, "plant.qd2": 0.5, "controller.u_max": 12.0}
    e = ecos_runner.run_ecos(ssp_path, 3.0, STEP, values)
    assert e["plant.q2"][0] == 3.0 and e["plant.qd2"][0] == 0.5
    assert np.max(np.abs(e["plant.tau1"])) == 12.0
    a = libcosim_runner.run_libcosim(ssp_path, 3.0, STEP, values)
    assert np.max(np.abs(a["plant.q2"] - e["plant.q2"])) <= 1e-9
    # and without asking for the set by name, Ecos would start from the FMU's default q2 = 0.1
    from ecospy import EcosSimulation
    sim = EcosSimulation(ssp_path=str(ssp_path), step_size=STEP)
    try:
        assert sim.init(0.0, None)
        assert sim.get_real("plant::q2") == 0.1
    finally:
        sim.free()


def test_ecos_refuses_parameter_sets_of_different_names(ssp_path, tmp_path):
    bad = broken(ssp_path, tmp_path, '<ssv:ParameterSet version="1.0" name="start">',
                 '<ssv:ParameterSet version="1.0" name="other">')
    with pytest.raises(sspmod.SspError, match=r"Ecos applies one parameter set by name, but the components' "
                                              r"sets are named other, start"):
        ecos_runner.run_ecos(bad, 1.0, STEP)


# ---- OMSimulator --------------------------------------------------------------------------------

@pytest.mark.python_only
def test_ssp_carries_omsimulators_annotation(ssp_path, tmp_path):
    """What OMSimulator's SSD importer requires of the system (without it: '[NewSystem]
    internal error' / 'Unable to add System'), in its own namespace and prefixes (it
    matches qualified names), with the step of the OSP annotation; a different step is
    refused."""
    from xml.etree import ElementTree
    import zipfile
    with zipfile.ZipFile(ssp_path) as z:
        text = z.read("SystemStructure.ssd").decode()
    assert 'xmlns:oms="https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd"' in text
    root = ElementTree.fromstring(text)
    master = root.find("ssd:System/ssd:Annotations/ssc:Annotation[@type='org.openmodelica']/oms:Annotations/"
                       "oms:SimulationInformation/oms:FixedStepMaster", sspmod.NS)
    assert master is not None and float(master.get("stepSize")) == STEP
    assert re.search(r"<ssd:Annotations>\s*<ssc:Annotation type=\"org.openmodelica\">\s*<oms:Annotations>\s*"
                     r"<oms:SimulationInformation>\s*<oms:FixedStepMaster [^>]*stepSize=\"0.01\"", text)
    d = sspmod.load_ssp(ssp_path)
    try:
        assert d.oms_step_size == d.step_size == STEP
    finally:
        d.close()
    bad = broken(ssp_path, tmp_path, 'stepSize="0.01"', 'stepSize="0.02"')
    with pytest.raises(sspmod.SspError, match=r"the step of OMSimulator's annotation \(0.02 s\) differs from the "
                                              r"OSP annotation's \(0.01 s\)"):
        sspmod.load_ssp(bad)


def test_omsimulator_missing_is_said_clearly(ssp_path):
    import os
    done = subprocess.run([sys.executable, str(ROOT / "examples" / "cosim.py"), "--ssp", str(ssp_path),
                           "--engine", "omsimulator"], capture_output=True, text=True,
                          env={**os.environ, "OMSIMULATOR": "/nonexistent/OMSimulator"})
    assert done.returncode == 1
    assert "OMSimulator not found: set OMSIMULATOR or put OMSimulator on PATH" in done.stderr


def test_omsimulator_swings_up_and_holds(ssp_path, default_runs):
    # found as tests/outside_tools.py says (skipped without it, failed where it is required); the
    # omsimulator PyPI package downloads its binaries from OpenModelica's server when it builds
    r, output = omsimulator_runner.run_omsimulator(ssp_path, 12.0, executable=outside_tools.tool("omsimulator"))
    # warning-free here too (OMSimulator prefixes its messages with "warning:" / "error:")
    complaints = [line for line in output.splitlines() if re.match(r"\s*(warning|error)\b", line, re.IGNORECASE)]
    assert complaints == [], output
    # the runner reads OMSimulator's CSV, which prints 12 significant digits (3.14159265359)
    assert abs(r["plant.q2"][0] - math.pi) <= 5e-12 and r["plant.qd2"][0] == 0.0
    assert_swings_up_and_holds(r, catch_by=10.0, cart_limit=2.0, u_max=U_MAX, what="OMSimulator")
    # the same loop, so within a few steps of the FMPy master's catch (its master may order
    # the transfers either way: Gauss-Seidel 3.73 s, Jacobi 3.80 s); tests/test_omsimulator.py
    # compares each loop with the Gauss-Seidel master's in full doubles
    caught = cosim.catch_time(r)
    assert 3.5 <= caught <= 4.0, f"OMSimulator caught at {caught} s; the FMPy master at " \
                                 f"{cosim.catch_time(default_runs['fmpy-gauss-seidel'])} s"


# ---- random cases ---------------------------------------------------------------------------

def random_cases(n: int = 24, seed: int = 12345) -> list[dict]:
    rng = np.random.default_rng(seed)
    cases = []
    for _ in range(n):
        cases.append(dict(q2=rng.uniform(-math.pi, math.pi), qd2=rng.uniform(-2, 2), qd1=rng.uniform(-0.5, 0.5),
                          m2=rng.uniform(0.1, 1), l=rng.uniform(0.3, 1), fp=rng.uniform(0, 0.2),
                          fa=rng.uniform(0, 0.02)))
    return cases


CASES = random_cases()


def start_values(case: dict) -> dict:
    values = {f"plant.{n}": case[n] for n in ("q2", "qd2", "qd1")}
    for name in PLANT_PARAMETERS:                    # the controller is told the plant it drives
        values[f"plant.{name}"] = values[f"controller.{name}"] = case[name]
    return values


def case_text(i: int, case: dict) -> str:
    return f"case {i}: " + ", ".join(f"{k}={v:.4g}" for k, v in case.items())


@pytest.mark.parametrize("i", range(len(CASES)))
def test_random_case_fmpy_gauss_seidel(master, i):
    case = CASES[i]
    r = master.run(17.0, STEP, start_values(case))
    assert r["plant.q2"][0] == case["q2"] and r["plant.qd2"][0] == case["qd2"]
    assert_swings_up_and_holds(r, catch_by=15.0, cart_limit=3.0, u_max=U_MAX, what=case_text(i, case))


# libcosim couples Jacobi-style: the controller acts 10 ms late (see examples/cosim.py)
# Case 16 (m2 = 0.926 kg, l = 0.385 m; q2(0) = 2.409, qd2(0) = 1.789, qd1(0) = -0.473, fp = 0.150,
# fa = 0.0179) once needed 24.45 s under the one-step delay of Jacobi coupling with a_swing = 5 m/s2; the
# default is now 6 m/s2, chosen on 108 other random cases under both couplings.
@pytest.mark.parametrize("i", range(len(CASES)))
def test_random_case_libcosim(ssp_path, i):
    case = CASES[i]
    r = libcosim_runner.run_libcosim(ssp_path, 17.0, STEP, start_values(case))
    assert r["plant.q2"][0] == case["q2"]
    assert_swings_up_and_holds(r, catch_by=15.0, cart_limit=3.0, u_max=U_MAX, what=case_text(i, case))


@pytest.mark.parametrize("i", range(len(CASES)))
def test_random_case_ecos(ssp_path, i):
    case = CASES[i]
    r = ecos_runner.run_ecos(ssp_path, 17.0, STEP, start_values(case))
    assert r["plant.q2"][0] == case["q2"] and r["plant.qd1"][0] == case["qd1"]
    assert_swings_up_and_holds(r, catch_by=15.0, cart_limit=3.0, u_max=U_MAX, what=case_text(i, case))


@pytest.mark.parametrize("i", [1, 16])
def test_random_case_jacobi_engines_agree(master, ssp_path, i):
    """Long chaotic swing-ups too: the FMPy master with jacobi coupling reproduces
    libcosim to 1e-9 (it uses libcosim's nanosecond time grid)."""
    values = start_values(CASES[i])
    a = libcosim_runner.run_libcosim(ssp_path, 17.0, STEP, values)
    b = master.run(17.0, STEP, values, coupling="jacobi")
    for name in ("plant.q1", "plant.q2", "plant.qd1", "plant.qd2", "plant.tau1", "controller.mode"):
        assert np.max(np.abs(a[name].astype(float) - b[name].astype(float))) <= 1e-9, name


# ---- bad system descriptions ----------------------------------------------------------------

def broken(ssp_path, tmp_path, old: str, new: str, count: int = 1) -> Path:
    def edit(text):
        assert old in text, old
        return text.replace(old, new, count)
    return ssp_writer.rewrite_ssp(ssp_path, tmp_path / "broken.ssp", edit)


BAD_DESCRIPTIONS = {
    "unknown variable": (
        'startElement="plant" startConnector="q2"', 'startElement="plant" startConnector="q3"',
        r"connection start plant\.q3: CartPole\.fmu has no variable named 'q3'",
        r"No connector named: 'q3' in Component 'plant'"),
    "unknown component": (
        'endElement="controller" endConnector="qd1"', 'endElement="ctrl" endConnector="qd1"',
        r"no component named 'ctrl'", r"No component named: 'ctrl'"),
    "output to output": (
        'startElement="controller" startConnector="tau1" endElement="plant" endConnector="tau1"',
        'startElement="controller" startConnector="tau1" endElement="plant" endConnector="q1"',
        r"controller\.tau1 -> plant\.q1: causality mismatch, output -> output",
        r"Cannot establish connection between variables controller:tau1 and plant:q1"),
    "input to input": (
        'startElement="plant" startConnector="q1" endElement="controller" endConnector="q1"',
        'startElement="plant" startConnector="tau2" endElement="controller" endConnector="q1"',
        r"plant\.tau2 -> controller\.q1: causality mismatch, input -> input", None),
    "connector kind": (
        '<ssd:Connector name="tau1" kind="output"><ssc:Real unit="N"/></ssd:Connector>',
        '<ssd:Connector name="tau1" kind="input"><ssc:Real unit="N"/></ssd:Connector>',
        r"component 'controller' \(CartPoleController\.fmu\): connector 'tau1' is declared kind='input' but "
        r"the FMU variable has causality 'output'", None),
    "undeclared connector": (
        '<ssd:Connector name="qd2" kind="input"><ssc:Real unit="rad/s"/></ssd:Connector>', '',
        r"'qd2' is not declared as a connector of component 'controller'", r"No connector named: 'qd2'"),
    "unknown parameter": (
        '<ssv:Parameter name="u_max">', '<ssv:Parameter name="u_limit">',
        r"component 'controller' .*parameter binding sets 'u_limit', which names no variable", None),
    "start value of a calculated output": (
        '<ssv:Parameter name="u_max"><ssv:Real value="20.0" unit="N"/></ssv:Parameter>',
        '<ssv:Parameter name="tau1"><ssv:Real value="1.0" unit="N"/></ssv:Parameter>',
        r"controller\.tau1 \(causality output, initial calculated\) cannot be given a start value", None),
    "input fed twice": (
        'startElement="controller" startConnector="tau2" endElement="plant" endConnector="tau2"',
        'startElement="controller" startConnector="tau2" endElement="plant" endConnector="tau1"',
        r"input plant\.tau1 is fed by two connections", None),
    "not SSP 1.0": (
        '<ssd:Connector name="q1" kind="output">', '<ssd:Connector name="q1" kind="sideways">',
        r"does not follow the SSP 1\.0 schema: line \d+: .*'sideways'", None),
}


@pytest.mark.parametrize("problem", list(BAD_DESCRIPTIONS))
def test_bad_description_is_refused_clearly(ssp_path, tmp_path, problem):
    old, new, ours, _ = BAD_DESCRIPTIONS[problem]
    bad = broken(ssp_path, tmp_path, old, new)
    with pytest.raises(sspmod.SspError, match=ours):
        sspmod.load_ssp(bad)
    with pytest.raises(sspmod.SspError, match=ours):      # what the FMPy runner raises
        cosim.run_fmpy(bad, 1.0, STEP)


@pytest.mark.parametrize("problem", [p for p, v in BAD_DESCRIPTIONS.items() if v[3] is not None])
def test_libcosim_refuses_bad_description_clearly(ssp_path, tmp_path, problem):
    """libcosim's own SSP loader errors cleanly too; the runner passes its message on."""
    old, new, _, theirs = BAD_DESCRIPTIONS[problem]
    bad = broken(ssp_path, tmp_path, old, new)
    with pytest.raises(sspmod.SspError, match=theirs):
        libcosim_runner.load_execution(bad, STEP)


def test_missing_fmu_is_refused_clearly(ssp_path, tmp_path):
    bad = ssp_writer.rewrite_ssp(ssp_path, tmp_path / "nofmu.ssp", drop=("resources/CartPoleController.fmu",))
    message = r"component 'controller': its FMU resources/CartPoleController\.fmu is missing from the SSP"
    with pytest.raises(sspmod.SspError, match=message):
        cosim.run_fmpy(bad, 1.0, STEP)
    with pytest.raises(sspmod.SspError, match=r"CartPoleController\.fmu.*No such file"):
        libcosim_runner.load_execution(bad, STEP)


@pytest.mark.python_only
def test_build_ssp_without_fmus_names_them(tmp_path):
    with pytest.raises(sspmod.SspError, match=r"CartPole\.fmu.*not found"):
        ssp_writer.build_ssp(CARTPOLE_LOOP, tmp_path)


@pytest.mark.python_only
def test_build_ssp_is_reproducible(ssp_path, tmp_path):
    import shutil
    import zipfile
    for name in ("CartPole.fmu", "CartPoleController.fmu"):
        shutil.copy(ROOT / "dist" / name, tmp_path / name)
    first = ssp_writer.build_ssp(CARTPOLE_LOOP, tmp_path).read_bytes()
    again = ssp_writer.build_ssp(CARTPOLE_LOOP, tmp_path)
    assert again == tmp_path / "CartPoleLoop.ssp" and again.read_bytes() == first
    with zipfile.ZipFile(again) as z:
        assert sorted(z.namelist()) == ["SystemStructure.ssd", "resources/CartPole.fmu",
                                        "resources/CartPoleController.fmu"]
        assert z.read("resources/CartPole.fmu") == (tmp_path / "CartPole.fmu").read_bytes()
        assert z.read("SystemStructure.ssd") == CARTPOLE_LOOP.ssd.read_bytes()


@pytest.mark.python_only
def test_ssp_describes_the_loop(ssp_path):
    d = sspmod.load_ssp(ssp_path)
    try:
        assert d.component_with_model("CartPole").name == "plant"
        assert d.component_with_model("CartPoleController").name == "controller"
        assert sorted(map(str, d.connections)) == sorted(
            [f"plant.{n} -> controller.{n}" for n in STATE] + ["controller.tau1 -> plant.tau1",
                                                                "controller.tau2 -> plant.tau2"])
        plant, controller = d.components["plant"], d.components["controller"]
        assert plant.start_values["q2_start"] == math.pi and plant.start_values["qd2_start"] == 0.0
        assert plant.start_values["q1_start"] == plant.start_values["qd1_start"] == 0.0
        for name in ("m1", "m2", "l", "g", "fp", "fa"):   # defaults, the same on both sides
            assert plant.start_values[name] == controller.start_values[name] == float(plant.variables[name].start)
        assert controller.start_values["u_max"] == 20.0
        assert d.step_size == STEP and d.stop_time == 10.0
    finally:
        d.close()


@pytest.mark.parametrize("name, value, message", [
    ("plant.nope", 1.0, r"'plant\.nope': CartPole\.fmu has no variable named 'nope'"),
    ("robot.q2", 1.0, r"'robot\.q2': no component named 'robot'"),
    ("plant.E", 1.0, r"plant\.E \(causality output, initial calculated\) cannot be given a start value"),
    ("plant.q2", "abc", r"'abc' is not a valid Real value"),
])
def test_bad_start_values_are_refused_clearly(master, ssp_path, name, value, message):
    with pytest.raises(sspmod.SspError, match=message):
        master.run(1.0, STEP, {name: value})
    with pytest.raises(sspmod.SspError, match=message):
        libcosim_runner.run_libcosim(ssp_path, 1.0, STEP, {name: value})


# ---- command lines ----------------------------------------------------------------------------

def test_cosim_command_line(ssp_path, tmp_path):
    out = tmp_path / "loop.csv"
    done = subprocess.run([sys.executable, str(ROOT / "examples" / "cosim.py"), "--ssp", str(ssp_path),
                           "--stop-time", "10", "--step", "0.01", "--start", "plant.q2=3.0",
                           "--start", "plant.qd2=0.5", "--out", str(out)], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert "FMPy master (gauss-seidel): caught upright at t =" in done.stdout
    header, *rows = out.read_text().splitlines()
    columns = header.split(",")
    assert columns[:3] == ["time", "plant.q1", "plant.q2"] and "controller.mode" in columns
    assert len(rows) == 1001
    first = dict(zip(columns, rows[0].split(",")))
    assert float(first["plant.q2"]) == 3.0 and float(first["plant.qd2"]) == 0.5

    bad = subprocess.run([sys.executable, str(ROOT / "examples" / "cosim.py"), "--ssp", str(ssp_path),
                          "--start", "plant.q9=1"], capture_output=True, text=True)
    assert bad.returncode == 1 and "has no variable named 'q9'" in bad.stderr

    ecos = subprocess.run([sys.executable, str(ROOT / "examples" / "cosim.py"), "--ssp", str(ssp_path),
                           "--engine", "ecos", "--stop-time", "6", "--start", "controller.u_max=15"],
                          capture_output=True, text=True)
    assert ecos.returncode == 0, ecos.stderr
    assert re.search(r"^Ecos \(jacobi\): caught upright at t = [0-9.]+ s, .*max \|tau1\| = 15\.000 N", ecos.stdout)


def test_swingup_command_writes_plot_and_animation(tmp_path):
    done = subprocess.run([sys.executable, str(ROOT / "examples" / "swingup.py"), "--stop-time", "5",
                           "--out", str(tmp_path)], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    caught = re.search(r"caught upright at t = ([0-9.]+) s", done.stdout)
    assert caught and float(caught.group(1)) == pytest.approx(3.72, abs=0.05)
    from PIL import Image
    assert Image.open(tmp_path / "swingup.png").size[0] > 500
    gif = Image.open(tmp_path / "swingup.gif")
    assert gif.n_frames == 101          # 20 fps over 5 s
