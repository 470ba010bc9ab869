"""The FMI 3.0 FMUs (dist/fmi3/) through their life cycle: validation of parameters and inputs, the
FMI 3.0 state machine, functions that do not apply, DoStep's out-arguments, FMU state. The model
description, the physics and the derivatives: tests/test_fmi3.py."""

from __future__ import annotations

from ctypes import byref, c_size_t, c_uint64

import numpy as np
import pytest
from fmpy.fmi3 import (fmi3Binary, fmi3Boolean, fmi3ClockUpdateCallback, fmi3LockPreemptionCallback,
                       fmi3UnlockPreemptionCallback, fmi3Float32, fmi3Float64, fmi3Int8, fmi3Int16, fmi3Int32,
                       fmi3Int64, fmi3String, fmi3UInt8, fmi3UInt16, fmi3UInt32, fmi3UInt64)

from fmi2_start import start_instance
from fmi3_support import (derivatives, deserialize_status, f64, FMI3_ERROR, FMI3_OK, fmi3LogMessageCallback,
                          FMICallException, get_states, lifecycle, LIFECYCLE, Log3, ptr, restore, serialize,
                          set_states, STATE_NAMES, status_of, to_continuous_time, to_step_mode, vrs)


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
