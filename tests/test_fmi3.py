"""The FMI 3.0 FMUs (dist/fmi3/): model description generated from the FMI 2.0 one, exported API,
physics against the closed form of SPEC.md, identity with the FMI 2.0 FMU (same core), validation
of parameters and inputs, the FMI 3.0 state machine, functions that do not apply, DoStep's
out-arguments, FMU state, directional and adjoint derivatives."""

from __future__ import annotations

import re
import struct
import subprocess
from ctypes import byref, c_size_t, c_uint64
from pathlib import Path

import numpy as np
import pytest
from fmpy import simulate_fmu
from fmpy.fmi3 import (fmi3Binary, fmi3Boolean, fmi3ClockUpdateCallback, fmi3LockPreemptionCallback,
                       fmi3UnlockPreemptionCallback, fmi3Float32, fmi3Float64, fmi3Int8, fmi3Int16, fmi3Int32,
                       fmi3Int64, fmi3String, fmi3UInt8, fmi3UInt16, fmi3UInt32, fmi3UInt64, fmi3ValueReference)
from fmpy.validation import validate_fmu

import closed_form as cf
from conftest import DIST, LogCapture, capturing_callbacks
from fmi2_start import start_instance
from fmi3_support import *  # noqa: F403 (helpers)
from fmi3_support import (FMI3_ERROR, FMI3_OK, STATE_NAMES, Log3, derivatives, deserialize_status, get_states,
                          ptr, restore, serialize, set_states, status_of, to_continuous_time, to_step_mode)
from test_derivatives import check_point
from test_mechanics import random_params

FMI3_HEADER = Path(__import__("fmpy").__file__).parent / "c-code" / "fmi3Functions.h"


def header_functions(header: Path, api: str) -> set[str]:
    """The functions a header declares through its name macros (#define fmi3X fmi3FullName(fmi3X))."""
    return set(re.findall(rf"#define\s+({api}\w+)\s+{api}FullName\(", header.read_text()))


def vrs(*values):
    return (fmi3ValueReference * len(values))(*values)


def f64(*values):
    return (fmi3Float64 * max(len(values), 1))(*values)


def lifecycle(fmu) -> int:
    """The life-cycle state recorded in a snapshot (fmu_state.h's layout)."""
    data = serialize(fmu)
    p = 16
    for _ in range(2):  # model identifier, token
        (n,) = struct.unpack_from("<H", data, p)
        p += 2 + n
    return struct.unpack_from("<I", data, p + 4)[0]


LIFECYCLE = {"instantiated": 1 << 0, "initializationMode": 1 << 1, "eventMode": 1 << 2,
             "continuousTimeMode": 1 << 3, "stepMode": 1 << 4, "terminated": 1 << 7, "error": 1 << 8}


# ---- model description, binaries, exports ----

def test_generated_description_matches_the_fmi2_one(md3, model_description):
    """Names, causality, variability, initial, start, unit, description and structure are those of
    the FMI 2.0 XML; Float64 value references keep their FMI 2.0 numbers, the Enumeration
    `integrator` follows the Reals."""
    v2 = {v.name: v for v in model_description.modelVariables}
    v3 = {v.name: v for v in md3.modelVariables}
    assert set(v3) == set(v2) | {"time"}
    for name, a in v2.items():
        b = v3[name]
        kind = "Enumeration" if a.type == "Enumeration" else "Float64"
        assert (b.type, b.causality, b.variability, b.initial, b.start, b.unit, b.description) == (
            kind, a.causality, a.variability, a.initial, a.start, a.unit, a.description), name
        reals = sum(v.type == "Real" for v in model_description.modelVariables)
        assert b.valueReference == a.valueReference + (reals if kind == "Enumeration" else 0), name
        if kind == "Enumeration":
            assert [(i.name, i.value) for i in b.declaredType.items] == \
                [(i.name, i.value) for i in a.declaredType.items]
    assert md3.instantiationToken == model_description.guid
    assert [d.variable.name for d in md3.derivatives] == [d.variable.name for d in model_description.derivatives]
    assert [d.variable.derivative.name for d in md3.derivatives] == list(STATE_NAMES)

    def structure(unknowns):
        return [(u.variable.name, None if u.dependencies is None else sorted(d.name for d in u.dependencies))
                for u in unknowns]
    for attribute in ("outputs", "derivatives", "initialUnknowns"):
        assert structure(getattr(md3, attribute)) == structure(getattr(model_description, attribute)), attribute

def test_capability_flags(fmu3_path):
    """Read from the XML itself (FMPy 0.3.32 maps providesDirectionalDerivatives to its FMI 2.0 name)."""
    import xml.etree.ElementTree as ET
    import zipfile
    with zipfile.ZipFile(fmu3_path) as z:
        root = ET.fromstring(z.read("modelDescription.xml"))
    for tag in ("ModelExchange", "CoSimulation"):
        flags = root.find(tag).attrib
        assert flags["modelIdentifier"] == "CartPole"
        for name in ("providesDirectionalDerivatives", "providesAdjointDerivatives", "canGetAndSetFMUState",
                     "canSerializeFMUState"):
            assert flags[name] == "true", (tag, name)
    assert root.find("CoSimulation").get("hasEventMode") == "true"
    assert root.find("CoSimulation").get("canHandleVariableCommunicationStepSize") == "true"
    assert root.find("ModelExchange").get("needsCompletedIntegratorStep") == "false"


def test_time_is_the_one_independent_variable(md3, controller_md3):
    for md in (md3, controller_md3):
        independent = [v for v in md.modelVariables if v.causality == "independent"]
        assert [(v.name, v.type, v.valueReference) for v in independent] == [
            ("time", "Float64", len(md.modelVariables) - 1)]
        references = [v.valueReference for v in md.modelVariables]
        assert len(set(references)) == len(references)  # unique over all types (FMI 3.0)


def test_controller_value_references_are_unique_over_types(controller_md3, controller3_path):
    """The controller's Integer `mode` has FMI 2.0 vr 0, like the Real m1: in FMI 3.0 it comes after
    the Float64 variables (Int32 vr = number of Reals + FMI 2.0 vr)."""
    v = {x.name: x for x in controller_md3.modelVariables}
    n_float = sum(x.type == "Float64" and x.name != "time" for x in controller_md3.modelVariables)
    assert v["mode"].type == "Int32" and v["mode"].valueReference == n_float
    assert v["m1"].valueReference == 0
    assert controller_md3.modelExchange is None


@pytest.mark.parametrize("fmu", ["CartPole.fmu", "CartPoleController.fmu", "fmi3/CartPole.fmu",
                                 "fmi3/CartPoleController.fmu"])
def test_fmpy_validation_is_clean(fmu, fmu3_path, controller3_path):
    assert validate_fmu(str(DIST / fmu)) == []


@pytest.mark.parametrize("identifier", ["CartPole", "CartPoleController"])
def test_every_fmi3_function_is_exported_and_nothing_else(identifier, tmp_path):
    import zipfile
    with zipfile.ZipFile(fmi3_path(identifier)) as z:
        so = tmp_path / f"{identifier}.so"
        so.write_bytes(z.read(f"binaries/x86_64-linux/{identifier}.so"))
        names = z.namelist()
    exported = set(subprocess.run(["nm", "-D", "--defined-only", str(so)], capture_output=True, text=True,
                                  check=True).stdout.split()[2::3])
    assert exported == header_functions(FMI3_HEADER, "fmi3")
    assert "sources/buildDescription.xml" in names and "sources/fmi3_api.c" in names
    assert not any(n.endswith("fmi2_api.c") for n in names)


def test_function_prefix_of_a_source_build(unzip3, tmp_path):
    """Compiled with FMI3_FUNCTION_PREFIX (as a tool that links several source FMUs does), every
    API function gets the prefix: the code uses the standard names only through the header macros.
    (FMPy's fmi2Functions.h is patched to never prefix, so FMI 2.0 cannot be checked with it.)"""
    sources = Path(unzip3) / "sources"
    obj = tmp_path / "api.o"
    subprocess.run(["cc", "-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror", "-DFMI3_FUNCTION_PREFIX=CartPole_",
                    f"-I{sources}", f"-I{FMI3_HEADER.parent}", "-c", str(sources / "fmi3_api.c"), "-o", str(obj)],
                   check=True)
    symbols = subprocess.run(["nm", "--defined-only", "-g", str(obj)], capture_output=True, text=True,
                             check=True).stdout.split()[2::3]
    assert set(symbols) == {f"CartPole_{f}" for f in header_functions(FMI3_HEADER, "fmi3")}


# ---- physics ----

def test_derivatives_and_outputs_match_closed_form(make3, vr3):
    fmu, log = make3("ME", name="derivatives")
    rng = np.random.default_rng(300)
    outputs = [vr3["E"], vr3["tip_x"], vr3["tip_y"]]
    n = 0
    for _ in range(60):
        p = random_params(rng)
        fmu.reset()
        fmu.setFloat64([vr3[k] for k in cf.PARAMETER_NAMES], list(p.as_array()))
        to_continuous_time(fmu)
        assert fmu.getFloat64([vr3[k] for k in cf.PARAMETER_NAMES]) == list(p.as_array())
        for _ in range(10):
            q = np.array([rng.uniform(-10, 10), rng.uniform(-4 * np.pi, 4 * np.pi)])
            qd = rng.uniform(-20, 20, 2)
            tau = rng.uniform(-50, 50, 2)
            set_states(fmu, [*q, *qd])
            fmu.setFloat64([vr3["tau1"], vr3["tau2"]], list(tau))
            check_point(p, q, qd, tau, derivatives(fmu), fmu.getFloat64(outputs), f"p={p}, q={q}, qd={qd}")
            n += 1
    assert n == 600 and not log.errors(), log.text()
    assert fmu.getNumberOfContinuousStates() == 4 and fmu.getNumberOfEventIndicators() == 0


def _fmi2_me(make_instance):
    return start_instance(make_instance("ME", name="fmi2")[0])


def test_derivatives_are_those_of_the_fmi2_fmu_bit_for_bit(make3, vr3, make_instance, vr):
    fmu3, _ = make3("ME")
    to_continuous_time(fmu3)
    fmu2 = _fmi2_me(make_instance)
    rng = np.random.default_rng(301)
    dx2 = np.zeros(4)
    for _ in range(200):
        x = np.concatenate([rng.uniform(-5, 5, 1), rng.uniform(-7, 7, 1), rng.uniform(-20, 20, 2)])
        tau = list(rng.uniform(-30, 30, 2))
        set_states(fmu3, x)
        fmu3.setFloat64([vr3["tau1"], vr3["tau2"]], tau)
        fmu2.setContinuousStates(ptr(x), 4)
        fmu2.setReal([vr["tau1"], vr["tau2"]], tau)
        fmu2.getDerivatives(ptr(dx2), 4)
        assert derivatives(fmu3).tobytes() == dx2.tobytes()
        assert fmu3.getFloat64([vr3["E"], vr3["tip_x"], vr3["tip_y"]]) == fmu2.getReal([vr["E"], vr["tip_x"],
                                                                                        vr["tip_y"]])


def test_co_simulation_is_that_of_the_fmi2_fmu_bit_for_bit(make3, vr3, make_instance, vr):
    """The same core and the same CVODE: equal steps, equal bits, also with variable step sizes
    and changing inputs."""
    fmu3, _ = make3("CS")
    fmu2, _ = make_instance("CS", name="fmi2-cs")
    to_step_mode(fmu3, {vr3["q2"]: 2.5})
    start_instance(fmu2, vr, {"q2": 2.5})
    names = [*STATE_NAMES, "E"]
    t = 0.0
    rng = np.random.default_rng(302)
    while t < 5.0:
        h = float(rng.choice([0.005, 0.01, 0.037]))
        tau = [float(np.sin(3 * t)), 0.0]
        fmu3.setFloat64([vr3["tau1"], vr3["tau2"]], tau)
        fmu2.setReal([vr["tau1"], vr["tau2"]], tau)
        out = fmu3.doStep(t, h)
        fmu2.doStep(t, h)
        t += h
        assert out == (False, False, False, t)
        assert fmu3.getFloat64([vr3[n] for n in names]) == fmu2.getReal([vr[n] for n in names]), f"t = {t}"
    assert fmu3.getFloat64([vr3["time"]]) == [t]


@pytest.mark.parametrize("fmi_type", ["ModelExchange", "CoSimulation"])
def test_simulate_fmu_gives_the_fmi2_results(fmi_type, fmu3_path, fmu_path):
    """FMPy's own simulation of both versions: ME (FMPy's CVode on our derivatives) and CS (our
    CVODE), 10 s of the default swing, identical arrays."""
    kwargs = dict(fmi_type=fmi_type, stop_time=10.0, output_interval=0.01, start_values={"q2": 0.3, "tau1": 0.2},
                  output=["q1", "q2", "qd1", "qd2", "E"])
    if fmi_type == "ModelExchange":
        kwargs["relative_tolerance"] = 1e-10
    r2 = simulate_fmu(str(fmu_path), **kwargs)
    r3 = simulate_fmu(str(fmu3_path), **kwargs)
    assert len(r3) == len(r2) == 1001
    for name in ["time", "q1", "q2", "qd1", "qd2", "E"]:
        assert np.array_equal(r3[name], r2[name]), name
    # physics, not only agreement: friction makes the energy fall, the pole swings through hanging down
    assert r3["E"][-1] < r3["E"][0] and r3["q2"].max() > np.pi / 2
    if fmi_type == "CoSimulation":  # the importer uses event mode: the same results again
        r3e = simulate_fmu(str(fmu3_path), use_event_mode=True, **kwargs)
        assert all(np.array_equal(r3e[n], r2[n]) for n in ["time", "q1", "q2", "qd1", "qd2"])


def test_controller_is_that_of_the_fmi2_fmu(make_controller3, controller_md3, controller3_path, tmp_path):
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    fmu3, log = make_controller3()
    md2 = read_model_description(str(DIST / "CartPoleController.fmu"))
    fmu2 = FMU2Slave(guid=md2.guid, unzipDirectory=extract(str(DIST / "CartPoleController.fmu"), str(tmp_path)),
                     modelIdentifier="CartPoleController", instanceName="c2")
    callbacks = capturing_callbacks(LogCapture())  # kept alive (see conftest.py)
    fmu2.instantiate(callbacks=callbacks)
    v2 = {v.name: v.valueReference for v in md2.modelVariables}
    v3 = {v.name: v.valueReference for v in controller_md3.modelVariables}
    to_step_mode(fmu3)
    start_instance(fmu2)
    modes = set()
    try:
        for k in range(400):
            t = 0.01 * k
            x = [0.3 * np.sin(t), np.pi * np.cos(0.4 * t), 0.5 * np.cos(t), -2 * np.sin(0.7 * t)]
            fmu3.setFloat64([v3[n] for n in STATE_NAMES], x)
            fmu2.setReal([v2[n] for n in STATE_NAMES], x)
            assert fmu3.getFloat64([v3["tau1"], v3["energy_error"]]) == fmu2.getReal([v2["tau1"], v2["energy_error"]])
            assert fmu3.getInt32([v3["mode"]]) == fmu2.getInteger([v2["mode"]])
            modes.add(fmu3.getInt32([v3["mode"]])[0])
            fmu3.doStep(t, 0.01)
            fmu2.doStep(t, 0.01)
    finally:
        fmu2.terminate()
        fmu2.freeInstance()
    assert modes == {0, 1} and not log.errors()


# ---- validation and bad input ----

def test_invalid_parameters_are_refused_at_exit_initialization(make3, vr3):
    fmu, log = make3("CS")
    fmu.setFloat64([vr3["m1"], vr3["l"], vr3["fp"]], [0.0, -1.0, float("nan")])
    fmu.enterInitializationMode(startTime=0.0)
    assert status_of(fmu.exitInitializationMode) == FMI3_ERROR
    text = log.text()
    for fragment in ("fmi3ExitInitializationMode", "m1 = 0", "l = -1", "fp = nan"):
        assert fragment in text, text
    assert lifecycle(fmu) == LIFECYCLE["error"]
    log.clear()
    assert status_of(fmu.doStep, 0.0, 0.01) == FMI3_ERROR and "error state" in log.text()
    fmu.reset()  # recovers: defaults again
    to_step_mode(fmu)
    fmu.doStep(0.0, 0.01)
    assert fmu.getFloat64([vr3["m1"]]) == [1.0]


def test_non_finite_inputs_and_states_are_refused(make3, vr3):
    fmu, log = make3("ME")
    to_continuous_time(fmu)
    fmu.setFloat64([vr3["tau1"]], [1.5])
    for bad in (float("nan"), float("inf")):
        assert status_of(fmu.setFloat64, [vr3["tau1"], vr3["tau2"]], [0.0, bad]) == FMI3_ERROR
        assert "tau2" in log.text() and "must be finite" in log.text()
    assert fmu.getFloat64([vr3["tau1"], vr3["tau2"]]) == [1.5, 0.0]  # nothing of the refused call applied
    x = np.array([0.0, float("nan"), 0.0, 0.0])
    assert status_of(fmu.fmi3SetContinuousStates, fmu.component, ptr(x), 4) == FMI3_ERROR
    assert "state q2 = nan refused" in log.text()
    assert lifecycle(fmu) == LIFECYCLE["continuousTimeMode"]


def test_value_references_are_checked(make3, vr3, make_controller3, controller_md3):
    fmu, log = make3("CS")
    to_step_mode(fmu)
    out = f64(0.0, 0.0)
    beyond = max(vr3.values()) + 1   # past every variable, `time` included
    for refs, fragment in (((999,), "unknown value reference 999"),
                           ((vr3["q1"], beyond), f"unknown value reference {beyond}")):
        log.clear()
        assert status_of(fmu.fmi3GetFloat64, fmu.component, vrs(*refs), len(refs), out, len(refs)) == FMI3_ERROR
        assert fragment in log.text()
    # scalars only: nValues must equal nValueReferences
    assert status_of(fmu.fmi3GetFloat64, fmu.component, vrs(vr3["q1"]), 1, out, 2) == FMI3_ERROR
    assert "nValues = 2" in log.text()
    assert status_of(fmu.fmi3GetFloat64, fmu.component, vrs(vr3["q1"]), 1, None, 1) == FMI3_ERROR
    assert "values is NULL" in log.text()
    # a Float64 is not an Int32, and the other way round
    i32 = (fmi3Int32 * 1)()
    assert status_of(fmu.fmi3GetInt32, fmu.component, vrs(vr3["q1"]), 1, i32, 1) == FMI3_ERROR
    assert "q1, a Float64 variable, not Int32" in log.text()
    ctl, clog = make_controller3()
    to_step_mode(ctl)
    v = {x.name: x.valueReference for x in controller_md3.modelVariables}
    assert status_of(ctl.fmi3GetFloat64, ctl.component, vrs(v["mode"]), 1, out, 1) == FMI3_ERROR
    assert "mode, a Int32 variable, not Float64" in clog.text()
    assert ctl.getInt32([v["mode"]]) == [1]  # q2 = 0 (the input's start) is upright: balance
    # time: read, never written
    fmu.doStep(0.0, 0.25)
    assert fmu.getFloat64([vr3["time"], vr3["q1"]])[0] == 0.25
    assert status_of(fmu.setFloat64, [vr3["time"]], [1.0]) == FMI3_ERROR
    assert "independent variable" in log.text()


def _raw_instantiate_me(fmu3_path, unzip3, token, name=b"raw"):
    from fmpy.fmi3 import FMU3Model
    log = Log3()
    fmu = FMU3Model(guid=token, unzipDirectory=unzip3, modelIdentifier="CartPole", instanceName="raw")
    callback = fmi3LogMessageCallback(log)  # noqa: F405
    handle = fmu.fmi3InstantiateModelExchange(name, token.encode(), b"", False, True, None, callback)
    return fmu, handle, log, callback


def test_instantiation_token_mismatch_gives_null(md3, fmu3_path, unzip3):
    fmu, handle, log, _ = _raw_instantiate_me(fmu3_path, unzip3, "{00000000-0000-0000-0000-000000000000}")
    assert not handle
    assert "instantiationToken" in log.text() and md3.instantiationToken in log.text()
    fmu, handle, log, _ = _raw_instantiate_me(fmu3_path, unzip3, md3.instantiationToken, name=b"")
    assert not handle and "instanceName must be a non-empty string" in log.text()
    fmu, handle, log, cb = _raw_instantiate_me(fmu3_path, unzip3, md3.instantiationToken)
    assert handle
    handle2 = fmu.fmi3InstantiateScheduledExecution(b"se", md3.instantiationToken.encode(), b"", False, True, None,
                                                    cb, fmi3ClockUpdateCallback(), fmi3LockPreemptionCallback(),
                                                    fmi3UnlockPreemptionCallback())
    assert not handle2 and "fmi3InstantiateScheduledExecution: not supported" in log.text()
    fmu.fmi3FreeInstance(handle)


def test_controller_has_no_model_exchange(controller_md3, controller_unzip3):
    from fmpy.fmi3 import FMU3Model
    log = Log3()
    fmu = FMU3Model(guid=controller_md3.guid, unzipDirectory=controller_unzip3, modelIdentifier="CartPoleController",
                    instanceName="me")
    handle = fmu.fmi3InstantiateModelExchange(b"me", controller_md3.guid.encode(), b"", False, True, None,
                                              fmi3LogMessageCallback(log))  # noqa: F405
    assert not handle and "does not provide Model Exchange" in log.text()


TYPES_WITHOUT_VARIABLES = [("Float32", fmi3Float32), ("Int8", fmi3Int8), ("UInt8", fmi3UInt8), ("Int16", fmi3Int16),
                           ("UInt16", fmi3UInt16), ("UInt32", fmi3UInt32), ("UInt64", fmi3UInt64),
                           ("String", fmi3String)]


def test_enumeration_is_read_and_written_as_int64(make3, vr3):
    """FMI 3.0 reads an Enumeration with fmi3GetInt64: `integrator` is 1 (explicit) until set; it is
    no Int32, and a Float64 is no Int64; values beyond the C int range are refused, not truncated."""
    fmu, log = make3("CS")
    assert status_of(fmu.fmi3EnterInitializationMode, fmu.component, False, 0.0, 0.0, False, 0.0) == FMI3_OK
    assert fmu.getInt64([vr3["integrator"]]) == [1]
    fmu.setInt64([vr3["integrator"]], [2])
    assert fmu.getInt64([vr3["integrator"]]) == [2]
    for call, ctype, ref, fragment in (
            (fmu.fmi3GetInt32, fmi3Int32, vr3["integrator"], "integrator, a Int64 variable, not Int32"),
            (fmu.fmi3GetInt64, fmi3Int64, vr3["q1"], "q1, a Float64 variable, not Int64")):
        log.clear()
        assert status_of(call, fmu.component, vrs(ref), 1, (ctype * 1)(), 1) == FMI3_ERROR
        assert fragment in log.text()
    log.clear()
    assert status_of(fmu.fmi3SetInt64, fmu.component, vrs(vr3["integrator"]), 1, (fmi3Int64 * 1)(2**40), 1) \
        == FMI3_ERROR
    assert "integrator = 1099511627776 refused: out of range" in log.text()
    assert fmu.getInt64([vr3["integrator"]]) == [2]
    fmu.setInt64([vr3["integrator"]], [3])  # out of the Enumeration: judged with the other parameters
    log.clear()
    assert status_of(fmu.fmi3ExitInitializationMode, fmu.component) == FMI3_ERROR
    assert "parameter integrator = 3 is invalid" in log.text()


@pytest.mark.parametrize("type_name, ctype", TYPES_WITHOUT_VARIABLES)
def test_types_without_variables(type_name, ctype, make3, vr3):
    """Nothing to get or set succeeds; any value reference is refused, naming what it is."""
    fmu, log = make3("CS")
    to_step_mode(fmu)
    values = (ctype * 1)()
    for direction in ("Get", "Set"):
        call = getattr(fmu, f"fmi3{direction}{type_name}")
        assert status_of(call, fmu.component, None, 0, None, 0) == FMI3_OK
        log.clear()
        assert status_of(call, fmu.component, vrs(vr3["q1"]), 1, values, 1) == FMI3_ERROR
        assert f"q1, a Float64 variable: this FMU has no {type_name} variables" in log.text()
        assert status_of(call, fmu.component, vrs(12345), 1, values, 1) == FMI3_ERROR
        assert "unknown value reference 12345" in log.text()
    sizes = (c_size_t * 1)()
    binary = (fmi3Binary * 1)()
    assert status_of(fmu.fmi3GetBinary, fmu.component, vrs(0), 1, sizes, binary, 1) == FMI3_ERROR
    assert status_of(fmu.fmi3SetBinary, fmu.component, None, 0, None, None, 0) == FMI3_OK
    assert lifecycle(fmu) == LIFECYCLE["stepMode"]


def test_functions_that_do_not_apply_say_so(make3):
    fmu, log = make3("CS")
    to_step_mode(fmu)
    clocks = (fmi3Boolean * 1)()
    u64 = (c_uint64 * 1)()
    n = c_size_t()
    calls = [
        ("fmi3GetClock", lambda: fmu.fmi3GetClock(fmu.component, vrs(0), 1, clocks), "no Clock variables"),
        ("fmi3SetClock", lambda: fmu.fmi3SetClock(fmu.component, vrs(0), 1, clocks), "no Clock variables"),
        ("fmi3GetIntervalDecimal", lambda: fmu.fmi3GetIntervalDecimal(fmu.component, vrs(0), 1, f64(0), None),
         "no Clock variables"),
        ("fmi3GetShiftFraction", lambda: fmu.fmi3GetShiftFraction(fmu.component, vrs(0), 1, u64, u64),
         "no Clock variables"),
        ("fmi3ActivateModelPartition", lambda: fmu.fmi3ActivateModelPartition(fmu.component, 0, 0.0),
         "scheduled execution"),
        ("fmi3EvaluateDiscreteStates", lambda: fmu.fmi3EvaluateDiscreteStates(fmu.component),
         "providesEvaluateDiscreteStates is false"),
        ("fmi3EnterConfigurationMode", lambda: fmu.fmi3EnterConfigurationMode(fmu.component),
         "no structural parameters"),
        ("fmi3ExitConfigurationMode", lambda: fmu.fmi3ExitConfigurationMode(fmu.component),
         "no structural parameters"),
        ("fmi3GetNumberOfVariableDependencies",
         lambda: fmu.fmi3GetNumberOfVariableDependencies(fmu.component, 7, byref(n)),
         "providesPerElementDependencies is false"),
        ("fmi3GetOutputDerivatives",
         lambda: fmu.fmi3GetOutputDerivatives(fmu.component, vrs(7), 1, (fmi3Int32 * 1)(1), f64(0), 1),
         "maxOutputDerivativeOrder is 0"),
    ]
    for name, call, fragment in calls:
        log.clear()
        assert status_of(call) == FMI3_ERROR, name
        assert f"{name}: " in log.text() and fragment in log.text(), (name, log.text())
    assert status_of(fmu.fmi3GetClock, fmu.component, None, 0, None) == FMI3_OK
    assert status_of(fmu.fmi3GetOutputDerivatives, fmu.component, None, 0, None, None, 0) == FMI3_OK
    assert lifecycle(fmu) == LIFECYCLE["stepMode"]
    fmu.doStep(0.0, 0.01)  # still usable


# ---- the state machine ----

def in_state(make3, kind, state, event_mode=False):
    fmu, log = make3(kind, name=f"{kind}-{state}", event_mode=event_mode)
    if state != "instantiated":
        fmu.enterInitializationMode(startTime=0.0)
    if state in ("eventMode", "continuousTimeMode", "stepMode", "terminated"):
        fmu.exitInitializationMode()
        if kind == "ME" and state == "continuousTimeMode":
            fmu.enterContinuousTimeMode()
        if kind == "CS" and event_mode and state in ("stepMode", "terminated"):
            fmu.enterStepMode()
        if state == "terminated":
            fmu.terminate()
    assert lifecycle(fmu) == LIFECYCLE[state]
    log.clear()
    return fmu, log


def _call(fmu, name):
    """A call with valid arguments, by name."""
    x = np.zeros(4)
    flags = [fmi3Boolean() for _ in range(5)]
    t = fmi3Float64()
    return {
        "GetFloat64": lambda: fmu.fmi3GetFloat64(fmu.component, vrs(7), 1, f64(0), 1),
        "SetFloat64(tau1)": lambda: fmu.fmi3SetFloat64(fmu.component, vrs(15), 1, f64(0.5), 1),
        "SetFloat64(m1)": lambda: fmu.fmi3SetFloat64(fmu.component, vrs(0), 1, f64(2.0), 1),
        "SetFloat64(q1)": lambda: fmu.fmi3SetFloat64(fmu.component, vrs(7), 1, f64(0.5), 1),
        "SetFloat64(E)": lambda: fmu.fmi3SetFloat64(fmu.component, vrs(17), 1, f64(0.5), 1),
        "EnterInitializationMode": lambda: fmu.fmi3EnterInitializationMode(fmu.component, False, 0.0, 0.0, False, 0.0),
        "ExitInitializationMode": lambda: fmu.fmi3ExitInitializationMode(fmu.component),
        "EnterEventMode": lambda: fmu.fmi3EnterEventMode(fmu.component),
        "Terminate": lambda: fmu.fmi3Terminate(fmu.component),
        "UpdateDiscreteStates": lambda: fmu.fmi3UpdateDiscreteStates(fmu.component, *map(byref, flags), byref(t)),
        "EnterContinuousTimeMode": lambda: fmu.fmi3EnterContinuousTimeMode(fmu.component),
        "CompletedIntegratorStep": lambda: fmu.fmi3CompletedIntegratorStep(fmu.component, True, byref(flags[0]),
                                                                           byref(flags[1])),
        "SetTime": lambda: fmu.fmi3SetTime(fmu.component, 0.0),
        "SetContinuousStates": lambda: fmu.fmi3SetContinuousStates(fmu.component, ptr(x), 4),
        "GetContinuousStateDerivatives": lambda: fmu.fmi3GetContinuousStateDerivatives(fmu.component, ptr(x), 4),
        "GetNumberOfContinuousStates": lambda: fmu.fmi3GetNumberOfContinuousStates(fmu.component, byref(c_size_t())),
        "GetDirectionalDerivative": lambda: fmu.fmi3GetDirectionalDerivative(fmu.component, vrs(13), 1, vrs(8), 1,
                                                                             f64(1.0), 1, f64(0), 1),
        "EnterStepMode": lambda: fmu.fmi3EnterStepMode(fmu.component),
        "DoStep": lambda: fmu.fmi3DoStep(fmu.component, 0.0, 0.01, True, *map(byref, flags[:3]), byref(t)),
    }[name]


ILLEGAL = [
    ("ME", "instantiated", ["GetFloat64", "ExitInitializationMode", "EnterContinuousTimeMode", "UpdateDiscreteStates",
                            "SetContinuousStates", "GetContinuousStateDerivatives", "Terminate", "SetTime",
                            "GetDirectionalDerivative", "SetFloat64(E)"]),
    ("ME", "initializationMode", ["EnterInitializationMode", "EnterContinuousTimeMode", "SetContinuousStates",
                                  "SetTime", "EnterEventMode", "Terminate", "UpdateDiscreteStates"]),
    ("ME", "eventMode", ["SetContinuousStates", "CompletedIntegratorStep", "EnterEventMode", "ExitInitializationMode",
                         "SetFloat64(m1)", "SetFloat64(q1)"]),
    ("ME", "continuousTimeMode", ["UpdateDiscreteStates", "EnterContinuousTimeMode", "EnterInitializationMode",
                                  "SetFloat64(m1)", "SetFloat64(q1)"]),
    ("ME", "terminated", ["SetFloat64(tau1)", "SetTime", "EnterEventMode", "Terminate", "SetContinuousStates"]),
    ("CS", "instantiated", ["DoStep", "EnterStepMode", "GetFloat64", "Terminate"]),
    ("CS", "initializationMode", ["DoStep", "EnterStepMode", "EnterInitializationMode"]),
    ("CS", "stepMode", ["EnterStepMode", "UpdateDiscreteStates", "ExitInitializationMode", "EnterInitializationMode",
                        "SetFloat64(m1)", "SetFloat64(q1)"]),
    ("CS", "terminated", ["DoStep", "SetFloat64(tau1)", "Terminate"]),
]


@pytest.mark.parametrize("kind, state, function",
                         [(k, s, f) for k, s, functions in ILLEGAL for f in functions])
def test_illegal_call_sequence(kind, state, function, make3):
    fmu, log = in_state(make3, kind, state)
    assert status_of(_call(fmu, function)) == FMI3_ERROR
    text = log.text()
    assert "illegal call sequence" in text or "cannot be set in" in text, text
    assert lifecycle(fmu) == LIFECYCLE[state]  # refused: nothing changed


@pytest.mark.parametrize("kind, functions", [
    ("ME", ["DoStep", "EnterStepMode"]),
    ("CS", ["SetTime", "SetContinuousStates", "GetContinuousStateDerivatives", "EnterContinuousTimeMode",
            "CompletedIntegratorStep", "GetNumberOfContinuousStates"]),
])
def test_functions_of_the_other_interface_type(kind, functions, make3):
    fmu, log = in_state(make3, kind, "eventMode" if kind == "ME" else "stepMode")
    for function in functions:
        log.clear()
        assert status_of(_call(fmu, function)) == FMI3_ERROR, function
        assert "not available: the instance was created for" in log.text()


def test_event_mode_of_co_simulation_needs_event_mode_used(make3):
    fmu, log = in_state(make3, "CS", "stepMode")
    assert status_of(fmu.enterEventMode) == FMI3_ERROR and "eventModeUsed = false" in log.text()


@pytest.mark.parametrize("kind, state, function", [
    ("ME", "instantiated", "SetFloat64(m1)"), ("ME", "instantiated", "SetFloat64(q1)"),
    ("ME", "initializationMode", "SetFloat64(q1)"), ("ME", "eventMode", "SetFloat64(tau1)"),
    ("ME", "eventMode", "SetTime"), ("ME", "continuousTimeMode", "SetFloat64(tau1)"),
    ("ME", "continuousTimeMode", "SetContinuousStates"), ("ME", "continuousTimeMode", "CompletedIntegratorStep"),
    ("ME", "eventMode", "GetDirectionalDerivative"), ("ME", "terminated", "GetFloat64"),
    ("ME", "terminated", "GetContinuousStateDerivatives"), ("ME", "instantiated", "GetNumberOfContinuousStates"),
    ("CS", "stepMode", "SetFloat64(tau1)"), ("CS", "stepMode", "GetDirectionalDerivative"),
    ("CS", "terminated", "GetFloat64"),
])
def test_legal_calls(kind, state, function, make3):
    fmu, log = in_state(make3, kind, state)
    assert status_of(_call(fmu, function)) == FMI3_OK, log.text()


def test_model_exchange_life_cycle(make3, vr3):
    fmu, log = make3("ME")
    fmu.setFloat64([vr3["q2"], vr3["m2"]], [0.4, 0.7])
    fmu.enterInitializationMode(tolerance=1e-8, startTime=1.0, stopTime=3.0)
    fmu.setFloat64([vr3["tau1"]], [0.5])
    fmu.exitInitializationMode()
    assert lifecycle(fmu) == LIFECYCLE["eventMode"]
    assert fmu.updateDiscreteStates() == (False, False, False, False, False, 0.0)
    fmu.enterContinuousTimeMode()
    fmu.setTime(1.5)
    assert fmu.getFloat64([vr3["time"]]) == [1.5]
    assert fmu.completedIntegratorStep() == (False, False)
    fmu.enterEventMode()
    fmu.setFloat64([vr3["tau1"]], [-0.5])  # inputs change at events
    fmu.updateDiscreteStates()
    fmu.enterContinuousTimeMode()
    nominals = np.zeros(4)
    fmu.getNominalsOfContinuousStates(ptr(nominals), 4)
    assert list(nominals) == [1.0] * 4
    fmu.terminate()
    assert fmu.getFloat64([vr3["q2"], vr3["m2"], vr3["tau1"]]) == [0.4, 0.7, -0.5]
    fmu.reset()
    assert lifecycle(fmu) == LIFECYCLE["instantiated"]
    to_continuous_time(fmu)
    assert fmu.getFloat64([vr3["q2"], vr3["m2"], vr3["tau1"]]) == [0.1, 0.5, 0.0]  # defaults again
    assert not log.errors()


def test_co_simulation_with_event_mode_life_cycle(make3, vr3):
    fmu, log = make3("CS", event_mode=True)
    fmu.enterInitializationMode(startTime=0.0, stopTime=1.0)
    fmu.exitInitializationMode()
    assert lifecycle(fmu) == LIFECYCLE["eventMode"]
    assert fmu.updateDiscreteStates() == (False, False, False, False, False, 0.0)
    fmu.enterStepMode()
    t = 0.0
    for k in range(10):
        assert fmu.doStep(t, 0.1) == (False, False, False, t + 0.1)
        t += 0.1
        if k == 4:  # an input event
            fmu.enterEventMode()
            fmu.setFloat64([vr3["tau1"]], [2.0])
            fmu.updateDiscreteStates()
            fmu.enterStepMode()
    assert status_of(fmu.doStep, t, 0.1) == FMI3_ERROR and "goes past stopTime" in log.text()
    fmu.terminate()
    assert fmu.getFloat64([vr3["time"], vr3["tau1"]]) == [pytest.approx(1.0, abs=1e-12), 2.0]


def test_do_step_checks_its_arguments(make3, vr3):
    fmu, log = make3("CS")
    to_step_mode(fmu)
    for t, h, fragment in ((0.5, 0.1, "does not match the FMU's time"), (0.0, 0.0, "must be finite and > 0"),
                           (0.0, -0.1, "must be finite and > 0"), (0.0, float("inf"), "must be finite and > 0")):
        log.clear()
        assert status_of(fmu.doStep, t, h) == FMI3_ERROR and fragment in log.text()
    flags = [fmi3Boolean() for _ in range(3)]
    assert status_of(fmu.fmi3DoStep, fmu.component, 0.0, 0.1, True, byref(flags[0]), byref(flags[1]),
                     byref(flags[2]), None) == FMI3_ERROR
    assert "lastSuccessfulTime is NULL" in log.text()
    assert lifecycle(fmu) == LIFECYCLE["stepMode"]
    assert fmu.doStep(0.0, 0.1)[3] == 0.1


def test_failed_step_reports_the_last_successful_time(make3, vr3):
    """States far out of range make the integration fail: fmi3Error, the error state, and
    lastSuccessfulTime stays at the start of the failed step."""
    fmu, log = make3("CS")
    to_step_mode(fmu, {vr3["qd2"]: 1e154, vr3["l"]: 1e-3})
    flags = [fmi3Boolean() for _ in range(3)]
    last = fmi3Float64(-1.0)
    st = status_of(fmu.fmi3DoStep, fmu.component, 0.0, 1.0, True, *map(byref, flags), byref(last))
    assert st == FMI3_ERROR and last.value == 0.0, log.text()
    assert lifecycle(fmu) == LIFECYCLE["error"]


# ---- FMU state ----

def _advance(fmu, vr3, t0, n=50, h=0.02):
    out = []
    for k in range(n):
        fmu.setFloat64([vr3["tau1"]], [np.cos(t0 + k * h)])
        fmu.doStep(t0 + k * h, h)
        out.append(fmu.getFloat64([vr3[s] for s in STATE_NAMES]))
    return out


def test_fmu_state_round_trip_co_simulation(make3, vr3):
    fmu, log = make3("CS")
    to_step_mode(fmu, {vr3["q2"]: 1.0})
    _advance(fmu, vr3, 0.0)
    state = fmu.getFMUState()
    data = fmu.serializeFMUState(state)
    first = _advance(fmu, vr3, 1.0)
    fmu.setFMUState(state)
    assert _advance(fmu, vr3, 1.0) == first
    fmu.freeFMUState(state)
    # into another instance, through the bytes
    other, _ = make3("CS", name="other")
    restore(other, data)
    assert _advance(other, vr3, 1.0) == first
    assert not log.errors()


def test_fmu_state_round_trip_model_exchange(make3, vr3):
    fmu, _ = make3("ME")
    to_continuous_time(fmu)
    set_states(fmu, [0.1, 0.2, 0.3, 0.4])
    fmu.setFloat64([vr3["tau2"]], [0.7])
    data = serialize(fmu)
    dx = derivatives(fmu)
    set_states(fmu, [5.0, 5.0, 5.0, 5.0])
    restore(fmu, data)
    assert list(get_states(fmu)) == [0.1, 0.2, 0.3, 0.4]
    assert derivatives(fmu).tobytes() == dx.tobytes()
    assert lifecycle(fmu) == LIFECYCLE["continuousTimeMode"]


def test_fmi2_state_bytes_restore_in_fmi3(make3, vr3, make_instance, vr):
    """Same core, same format, instantiation token = GUID: a state saved by the FMI 2.0 FMU
    continues in the FMI 3.0 one exactly as in the FMI 2.0 one."""
    from fmpy.fmi2 import fmi2FMUstate
    fmu2, _ = make_instance("CS", name="fmi2")
    start_instance(fmu2, vr, {"q2": 2.0})
    for k in range(20):
        fmu2.doStep(0.05 * k, 0.05)
    state2 = fmu2.getFMUstate()
    data = fmu2.serializeFMUstate(state2)
    fmu2.freeFMUstate(state2)
    fmu3, _ = make3("CS")
    restore(fmu3, data)
    for k in range(20, 40):
        fmu2.doStep(0.05 * k, 0.05)
        fmu3.doStep(0.05 * k, 0.05)
        assert fmu3.getFloat64([vr3[s] for s in STATE_NAMES]) == fmu2.getReal([vr[s] for s in STATE_NAMES])
    assert fmi2FMUstate  # (imported for the type only)


def test_corrupted_or_foreign_states_are_refused(make3, vr3):
    fmu, log = make3("CS")
    to_step_mode(fmu)
    fmu.doStep(0.0, 0.1)
    data = serialize(fmu)
    for bad, fragment in ((data[:-1], "has"), (data[:20], ""), (data[:40] + bytes([data[40] ^ 1]) + data[41:],
                                                                  "checksum"), (b"x" * len(data), "magic")):
        log.clear()
        st, _ = deserialize_status(fmu, bad)
        assert st == FMI3_ERROR and "FMU state refused" in log.text() and fragment in log.text()
    me, mlog = make3("ME", name="me")
    st, _ = deserialize_status(me, data)
    assert st == FMI3_ERROR and "Co-Simulation instance" in mlog.text()
    # a state saved in Co-Simulation's event mode fits only an instance that uses event mode
    with_events, _ = make3("CS", name="with-events", event_mode=True)
    with_events.enterInitializationMode(startTime=0.0)
    with_events.exitInitializationMode()
    event_data = serialize(with_events)
    st, _ = deserialize_status(fmu, event_data)
    assert st == FMI3_ERROR and "life-cycle state" in log.text()
    restore(with_events, event_data)
    assert lifecycle(with_events) == LIFECYCLE["eventMode"]


def test_controller_state_keeps_its_mode(make_controller3, controller_md3):
    v = {x.name: x.valueReference for x in controller_md3.modelVariables}
    fmu, _ = make_controller3()
    to_step_mode(fmu)
    fmu.setFloat64([v["q2"]], [0.05])  # near upright: balance
    fmu.doStep(0.0, 0.01)
    data = serialize(fmu)
    fmu.setFloat64([v["q2"]], [0.6])  # between catch and release: the hysteresis keeps balance
    assert fmu.getInt32([v["mode"]]) == [1]
    fmu.setFloat64([v["q2"]], [3.0])
    fmu.doStep(0.01, 0.01)
    fmu.setFloat64([v["q2"]], [0.6])
    assert fmu.getInt32([v["mode"]]) == [0]  # swing-up committed
    restore(fmu, data)
    fmu.setFloat64([v["q2"]], [0.6])
    assert fmu.getInt32([v["mode"]]) == [1]


# ---- directional and adjoint derivatives ----

KNOWNS = ["q1", "q2", "qd1", "qd2", "tau1", "tau2"]
UNKNOWNS = ["der(q1)", "der(q2)", "der(qd1)", "der(qd2)", "E", "tip_x", "tip_y"]


def jacobians(fmu, vr3):
    """J by forward tangents (one directional derivative per known) and by adjoints (one per unknown)."""
    knowns = [vr3[k] for k in KNOWNS]
    unknowns = [vr3[u] for u in UNKNOWNS]
    forward = np.array([fmu.getDirectionalDerivative(unknowns, knowns, list(np.eye(len(knowns))[j]))
                        for j in range(len(knowns))]).T
    adjoint = np.array([fmu.getAdjointDerivative(unknowns, knowns, list(np.eye(len(unknowns))[i]),
                                                 nSensitivity=len(knowns)) for i in range(len(unknowns))])
    return forward, adjoint


def _random_point(fmu, vr3, rng):
    x = np.concatenate([rng.uniform(-3, 3, 1), rng.uniform(-7, 7, 1), rng.uniform(-10, 10, 2)])
    tau = list(rng.uniform(-20, 20, 2))
    set_states(fmu, x)
    fmu.setFloat64([vr3["tau1"], vr3["tau2"]], tau)
    return x, tau


def test_adjoint_is_the_transpose_of_the_directional_derivative(make3, vr3):
    fmu, log = make3("ME")
    to_continuous_time(fmu)
    rng = np.random.default_rng(303)
    knowns = [vr3[k] for k in KNOWNS]
    unknowns = [vr3[u] for u in UNKNOWNS]
    for _ in range(25):
        _random_point(fmu, vr3, rng)
        forward, adjoint = jacobians(fmu, vr3)
        assert np.array_equal(forward, adjoint)  # the same tangents: exactly
        assert np.all(np.isfinite(forward)) and np.any(forward != 0)
        w, v = rng.normal(size=len(knowns)), rng.normal(size=len(unknowns))
        jw = np.array(fmu.getDirectionalDerivative(unknowns, knowns, list(w)))
        vj = np.array(fmu.getAdjointDerivative(unknowns, knowns, list(v), nSensitivity=len(knowns)))
        assert v @ jw == pytest.approx(vj @ w, rel=1e-12, abs=1e-12 * np.abs(v) @ np.abs(forward) @ np.abs(w))
    assert not log.errors()


def test_derivatives_match_central_differences(make3, vr3):
    fmu, _ = make3("ME")
    to_continuous_time(fmu)
    rng = np.random.default_rng(304)
    unknowns = [vr3[u] for u in UNKNOWNS]
    for _ in range(10):
        x, tau = _random_point(fmu, vr3, rng)
        forward, _ = jacobians(fmu, vr3)
        base = np.array([*x, *tau])
        for j in range(len(KNOWNS)):
            h = 1e-6 * max(1.0, abs(base[j]))
            values = []
            for sign in (1, -1):
                point = base.copy()
                point[j] += sign * h
                set_states(fmu, point[:4])
                fmu.setFloat64([vr3["tau1"], vr3["tau2"]], list(point[4:]))
                values.append(np.array(fmu.getFloat64(unknowns)))
            difference = (values[0] - values[1]) / (2 * h)
            scale = np.abs(forward[:, j]) + 1e-3 * max(1.0, np.abs(forward).max())
            assert np.all(np.abs(difference - forward[:, j]) <= 1e-5 * scale), (KNOWNS[j], difference, forward[:, j])
        set_states(fmu, x)
        fmu.setFloat64([vr3["tau1"], vr3["tau2"]], tau)


def test_derivatives_in_step_mode_and_identity_rows(make3, vr3):
    fmu, _ = make3("CS")
    to_step_mode(fmu, {vr3["q2"]: 0.5})
    fmu.doStep(0.0, 0.1)
    forward, adjoint = jacobians(fmu, vr3)
    assert np.array_equal(forward, adjoint)
    # der(q1) = qd1, der(q2) = qd2: exact rows; and d(state)/d(state) = 1 when asked
    assert list(forward[0]) == [0, 0, 1, 0, 0, 0] and list(forward[1]) == [0, 0, 0, 1, 0, 0]
    assert fmu.getDirectionalDerivative([vr3["q1"]], [vr3["q1"]], [2.0]) == [2.0]


def test_an_overflowing_adjoint_derivative_is_an_error(make3, vr3):
    """Found by the fuzzer (tests/fuzz/fmi3/regressions/adjoint_derivative_overflows): finite seeds
    whose products with the Jacobian overflow gave an infinite sensitivity with fmi3OK."""
    fmu, log = make3("ME")
    to_continuous_time(fmu)
    sens = f64(0)
    unknowns = vrs(vr3["der(qd1)"], vr3["der(qd2)"])
    assert status_of(fmu.fmi3GetAdjointDerivative, fmu.component, unknowns, 2, vrs(vr3["q2"]), 1, f64(1e308, 1e308),
                     2, sens, 1) == FMI3_ERROR
    assert "the adjoint derivative with respect to q2 is not finite" in log.text(), log.text()


def test_derivative_arguments_are_checked(make3, vr3, make_controller3):
    fmu, log = make3("ME")
    to_continuous_time(fmu)
    sens = f64(0, 0)
    cases = [
        (lambda: fmu.fmi3GetDirectionalDerivative(fmu.component, vrs(13), 1, vrs(vr3["m1"]), 1, f64(1), 1, sens, 1),
         "is not a continuous state or input"),
        (lambda: fmu.fmi3GetDirectionalDerivative(fmu.component, vrs(vr3["time"]), 1, vrs(8), 1, f64(1), 1, sens, 1),
         "is not a Float64 variable"),
        (lambda: fmu.fmi3GetDirectionalDerivative(fmu.component, vrs(13), 1, vrs(8), 1, f64(1), 1, sens, 2),
         "nSeed = 1 and nSensitivity = 2"),
        (lambda: fmu.fmi3GetAdjointDerivative(fmu.component, vrs(13, 14), 2, vrs(8), 1, f64(1, 1), 1, sens, 1),
         "nSeed = 1 and nSensitivity = 1 must be 2 and 1"),
        (lambda: fmu.fmi3GetDirectionalDerivative(fmu.component, vrs(13), 1, vrs(8), 1, f64(float("nan")), 1, sens,
                                                  1), "seed[0] = nan is not finite"),
        (lambda: fmu.fmi3GetAdjointDerivative(fmu.component, vrs(13), 1, vrs(8), 1, None, 1, sens, 1), "NULL array"),
    ]
    for call, fragment in cases:
        log.clear()
        assert status_of(call) == FMI3_ERROR and fragment in log.text(), log.text()
    assert lifecycle(fmu) == LIFECYCLE["continuousTimeMode"]
    ctl, clog = make_controller3()
    to_step_mode(ctl)
    assert status_of(ctl.fmi3GetDirectionalDerivative, ctl.component, vrs(24), 1, vrs(21), 1, f64(1), 1, sens,
                     1) == FMI3_ERROR
    assert "providesDirectionalDerivatives is false" in clog.text()


@pytest.mark.parametrize("bit", [1 << 5, 1 << 6], ids=["stepFailed", "stepCanceled"])
def test_an_fmu_state_in_a_state_fmi3_does_not_have_is_refused(make3, vr3, bit):
    """Found by the 30-minute FMI 3.0 fuzz run (tests/fuzz/fmi3/regressions/fmu_state_in_fmi2_step_failed):
    a checksum-valid Co-Simulation state claiming FMI 2.0's stepFailed or stepCanceled was taken by
    fmi3DeserializeFMUState and fmi3SetFMUState, and left the instance in a state where no FMI 3.0
    call was allowed, fmi3FreeFMUState included."""
    from fmu_state_support import crafted, parse_state

    fmu, log = make3("CS")
    to_step_mode(fmu)
    state = fmu.getFMUState()
    valid = bytes(fmu.serializeFMUState(state))
    fmu.freeFMUState(state)
    assert parse_state(valid).lifecycle == 1 << 4   # step mode, as the FMI 2.0 layer's stepComplete
    log.clear()
    with pytest.raises(FMICallException):
        fmu.deserializeFMUState(crafted(valid, lifecycle=bit))
    assert "the life-cycle state is not one of Co-Simulation" in log.text(), log.text()
    fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.01)   # the instance is as it was
