"""The FMI 2.0 life cycle (sections 3.2.3 and 4.2.4): calls outside the states in
which the standard allows them are refused with fmi2Error and a message naming the
function; reset, instantiation errors, debug logging, unsupported optional
functions, Co-Simulation status inquiry, the error state and independent instances."""

from __future__ import annotations

import math
from ctypes import POINTER, byref, c_char_p, c_double, c_int, c_size_t, c_uint, c_void_p

import pytest
from conftest import LogCapture, capturing_callbacks
from fmpy.fmi1 import FMICallException

fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal = range(5)
fmi2ModelExchange, fmi2CoSimulation = 0, 1
fmi2DoStepStatus, fmi2PendingStatus, fmi2LastSuccessfulTime, fmi2Terminated = range(4)

STATES = ["q1", "q2", "qd1", "qd2"]
DERIVATIVES = [f"der({s})" for s in STATES]
START = {"m1": 1.0, "m2": 0.5, "l": 0.5, "g": 9.81, "fp": 0.1, "fa": 0.01,
         "q1": 0.0, "q2": 0.1, "qd1": 0.0, "qd2": 0.0, "tau1": 0.0, "tau2": 0.0}

from fmi2_raw import SIGNATURES, doubles, errors, raw, refs  # noqa: E402,F401


def instantiate_raw(fmu, name, fmu_type, guid, callbacks):
    f = fmu.dll["fmi2Instantiate"]
    f.argtypes = [c_char_p, c_int, c_char_p, c_char_p, c_void_p, c_int, c_int]
    f.restype = c_void_p
    return f(name, fmu_type, guid, b"file:///nonexistent", byref(callbacks) if callbacks is not None else None,
             0, 1)


def free_raw(fmu, component):
    f = fmu.dll["fmi2FreeInstance"]
    f.argtypes = [c_void_p]
    f.restype = None
    f(component)


def assert_refused(status, log, function, *fragments):
    """fmi2Error, and exactly one new error message, prefixed by the function name,
    containing every fragment."""
    assert status == fmi2Error
    messages = errors(log)
    assert len(messages) == 1, messages
    assert messages[0].startswith(f"{function}: "), messages[0]
    for fragment in fragments:
        assert fragment in messages[0], messages[0]
    categories = [c for status, c, _ in log.messages if status == fmi2Error]
    assert categories == ["logStatusError"]


def initialized(make_instance, kind, **start):
    fmu, log = make_instance(kind)
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    if start:
        fmu.setReal(list(start), list(start.values()))
    fmu.exitInitializationMode()
    log.clear()
    return fmu, log


def in_state(make_instance, vr, kind, state):
    """An instance in a named life-cycle state, with an empty log."""
    fmu, log = make_instance(kind)
    if state != "instantiated":
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
    if state in ("event", "continuous", "stepComplete", "terminated"):
        fmu.exitInitializationMode()
    if state == "continuous":
        fmu.enterContinuousTimeMode()
    if state == "terminated":
        if kind == "CS":
            fmu.doStep(0.0, 0.01)
        fmu.terminate()
    log.clear()
    return fmu, log


STATE_TEXT = {
    "instantiated": "the instantiated state",
    "initialization": "initialization mode",
    "event": "event mode",
    "continuous": "continuous-time mode",
    "stepComplete": "the step-complete state",
    "terminated": "the terminated state",
}


def _x4():
    return doubles([0.0] * 4)


def _evt():
    from fmpy.fmi2 import fmi2EventInfo
    return byref(fmi2EventInfo())


def _flags():
    return byref(c_int()), byref(c_int())


# (kind, state, function, argument factory): calls FMI 2.0 forbids in that state
ILLEGAL = [
    ("CS", "instantiated", "fmi2DoStep", lambda vr: (0.0, 0.01, 1)),
    ("CS", "initialization", "fmi2DoStep", lambda vr: (0.0, 0.01, 1)),
    ("CS", "terminated", "fmi2DoStep", lambda vr: (0.01, 0.01, 1)),
    ("CS", "instantiated", "fmi2GetReal", lambda vr: (refs([vr["q1"]]), 1, _x4())),
    ("ME", "instantiated", "fmi2GetReal", lambda vr: (refs([vr["q1"]]), 1, _x4())),
    ("CS", "initialization", "fmi2SetupExperiment", lambda vr: (0, 0.0, 0.0, 0, 0.0)),
    ("ME", "event", "fmi2SetupExperiment", lambda vr: (0, 0.0, 0.0, 0, 0.0)),
    ("CS", "initialization", "fmi2EnterInitializationMode", lambda vr: ()),
    ("ME", "event", "fmi2ExitInitializationMode", lambda vr: ()),
    ("CS", "stepComplete", "fmi2ExitInitializationMode", lambda vr: ()),
    ("CS", "instantiated", "fmi2ExitInitializationMode", lambda vr: ()),
    ("ME", "instantiated", "fmi2Terminate", lambda vr: ()),
    ("CS", "initialization", "fmi2Terminate", lambda vr: ()),
    ("ME", "terminated", "fmi2Terminate", lambda vr: ()),
    ("ME", "initialization", "fmi2SetContinuousStates", lambda vr: (_x4(), 4)),
    ("ME", "event", "fmi2SetContinuousStates", lambda vr: (_x4(), 4)),
    ("ME", "instantiated", "fmi2GetDerivatives", lambda vr: (_x4(), 4)),
    ("ME", "instantiated", "fmi2GetContinuousStates", lambda vr: (_x4(), 4)),
    ("ME", "initialization", "fmi2EnterContinuousTimeMode", lambda vr: ()),
    ("ME", "continuous", "fmi2EnterContinuousTimeMode", lambda vr: ()),
    ("ME", "initialization", "fmi2EnterEventMode", lambda vr: ()),
    ("ME", "continuous", "fmi2NewDiscreteStates", lambda vr: (_evt(),)),
    ("ME", "event", "fmi2CompletedIntegratorStep", lambda vr: (1, *_flags())),
    ("ME", "instantiated", "fmi2SetTime", lambda vr: (0.0,)),
    ("ME", "terminated", "fmi2SetTime", lambda vr: (1.0,)),
    ("ME", "terminated", "fmi2SetReal", lambda vr: (refs([vr["tau1"]]), 1, doubles([1.0]))),
    ("CS", "terminated", "fmi2SetReal", lambda vr: (refs([vr["tau1"]]), 1, doubles([1.0]))),
    ("CS", "instantiated", "fmi2GetRealStatus", lambda vr: (fmi2LastSuccessfulTime, _x4())),
    ("CS", "initialization", "fmi2GetBooleanStatus", lambda vr: (fmi2Terminated, byref(c_int()))),
    ("CS", "stepComplete", "fmi2CancelStep", lambda vr: ()),
]


@pytest.mark.parametrize("kind,state,function,arguments", ILLEGAL,
                         ids=[f"{k}-{s}-{f}" for k, s, f, _ in ILLEGAL])
def test_illegal_call_sequence(kind, state, function, arguments, make_instance, vr):
    fmu, log = in_state(make_instance, vr, kind, state)
    status = raw(fmu, function, fmu.component, *arguments(vr))
    assert_refused(status, log, function, "illegal call sequence", STATE_TEXT[state])


# (kind, function, arguments): functions of the other interface type
WRONG_TYPE = [
    ("CS", "fmi2GetDerivatives", lambda vr: (_x4(), 4)),
    ("CS", "fmi2SetContinuousStates", lambda vr: (_x4(), 4)),
    ("CS", "fmi2EnterEventMode", lambda vr: ()),
    ("CS", "fmi2SetTime", lambda vr: (0.0,)),
    ("CS", "fmi2CompletedIntegratorStep", lambda vr: (1, *_flags())),
    ("ME", "fmi2DoStep", lambda vr: (0.0, 0.01, 1)),
    ("ME", "fmi2GetRealStatus", lambda vr: (fmi2LastSuccessfulTime, _x4())),
    ("ME", "fmi2SetRealInputDerivatives",
     lambda vr: (refs([vr["tau1"]]), 1, (c_int * 1)(1), doubles([0.0]))),
]


@pytest.mark.parametrize("kind,function,arguments", WRONG_TYPE, ids=[f"{k}-{f}" for k, f, _ in WRONG_TYPE])
@pytest.mark.parametrize("initialize", [False, True], ids=["before-init", "after-init"])
def test_function_of_the_other_interface_type(kind, function, arguments, initialize, make_instance, vr):
    fmu, log = in_state(make_instance, vr, kind, "event" if initialize and kind == "ME" else
                        "stepComplete" if initialize else "instantiated")
    status = raw(fmu, function, fmu.component, *arguments(vr))
    other = "Model Exchange" if kind == "ME" else "Co-Simulation"
    assert_refused(status, log, function, "not available", f"created for {other}")


def test_refused_calls_leave_the_instance_usable(make_instance, vr):
    """A call refused for the state changes nothing: the regular sequence still works."""
    fmu, log = make_instance("CS")
    assert raw(fmu, "fmi2DoStep", fmu.component, 0.0, 0.01, 1) == fmi2Error
    assert raw(fmu, "fmi2GetDerivatives", fmu.component, _x4(), 4) == fmi2Error
    assert raw(fmu, "fmi2ExitInitializationMode", fmu.component) == fmi2Error
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    assert raw(fmu, "fmi2SetupExperiment", fmu.component, 0, 0.0, 5.0, 0, 0.0) == fmi2Error
    fmu.exitInitializationMode()
    assert raw(fmu, "fmi2ExitInitializationMode", fmu.component) == fmi2Error
    fmu.doStep(0.0, 0.01)  # the refused setupExperiment(startTime=5) did not move time
    assert len(errors(log)) == 5
    assert math.isclose(fmu.getReal([vr["q2"]])[0], 0.1, rel_tol=1e-2)


# ---- setting variables after initialization ----

@pytest.mark.parametrize("kind,state", [("CS", "stepComplete"), ("ME", "event"), ("ME", "continuous")])
@pytest.mark.parametrize("name", ["m1", "m2", "l", "g", "fp", "fa", "rtol", "m_rod"])
def test_fixed_parameter_cannot_be_set_after_initialization(kind, state, name, make_instance, vr):
    fmu, log = in_state(make_instance, vr, kind, state)
    status = raw(fmu, "fmi2SetReal", fmu.component, refs([vr[name]]), 1, doubles([2.0]))
    assert_refused(status, log, "fmi2SetReal", f"variable {name} ", "fixed", "cannot be set")
    assert fmu.getReal([vr[name]])[0] != 2.0


@pytest.mark.parametrize("kind,state", [("CS", "stepComplete"), ("ME", "event"), ("ME", "continuous")])
@pytest.mark.parametrize("name", STATES + ["E", "tip_x"])
def test_outputs_cannot_be_set_after_initialization(kind, state, name, make_instance, vr):
    fmu, log = in_state(make_instance, vr, kind, state)
    before = fmu.getReal([vr[name]])[0]
    status = raw(fmu, "fmi2SetReal", fmu.component, refs([vr[name]]), 1, doubles([3.0]))
    assert_refused(status, log, "fmi2SetReal", f"variable {name} ", "cannot be set")
    assert fmu.getReal([vr[name]])[0] == before


@pytest.mark.parametrize("state", ["instantiated", "initialization"])
@pytest.mark.parametrize("name", ["E", "tip_x", "tip_y"] + DERIVATIVES)
def test_calculated_variables_cannot_be_set_before_initialization(state, name, make_instance, vr):
    fmu, log = in_state(make_instance, vr, "CS", state)
    status = raw(fmu, "fmi2SetReal", fmu.component, refs([vr[name]]), 1, doubles([3.0]))
    assert_refused(status, log, "fmi2SetReal", f"variable {name} ", "cannot be set")


@pytest.mark.parametrize("kind,state", [("CS", "stepComplete"), ("ME", "event"), ("ME", "continuous")])
def test_inputs_can_be_set_after_initialization(kind, state, make_instance, vr):
    fmu, log = in_state(make_instance, vr, kind, state)
    fmu.setReal([vr["tau1"], vr["tau2"]], [1.5, -0.25])
    assert fmu.getReal([vr["tau1"], vr["tau2"]]) == [1.5, -0.25]
    assert errors(log) == []


# ---- reset ----

def _run_cs(fmu, vr, steps=20, h=0.05, tau=0.3):
    fmu.setupExperiment(startTime=0.0, stopTime=steps * h)
    fmu.enterInitializationMode()
    fmu.setReal([vr["m1"], vr["q2"]], [2.0, 0.3])
    fmu.exitInitializationMode()
    names = STATES + ["E", "tip_x", "tip_y"]
    trace, t = [], 0.0
    for _ in range(steps):
        fmu.setReal([vr["tau1"]], [tau])
        fmu.doStep(t, h)
        t += h
        trace.append(fmu.getReal([vr[n] for n in names]))
    return trace


@pytest.mark.parametrize("from_state", ["stepComplete", "terminated", "afterRefusedCalls"])
def test_reset_co_simulation(from_state, make_instance, vr):
    fmu, log = make_instance("CS")
    first = _run_cs(fmu, vr)
    if from_state == "terminated":
        fmu.terminate()
    elif from_state == "afterRefusedCalls":
        assert raw(fmu, "fmi2DoStep", fmu.component, 1.0, 0.5, 1) == fmi2Error  # past stopTime
        fmu.setReal([vr["tau1"]], [0.0])  # still usable: a refused call is not a model failure
        assert raw(fmu, "fmi2SetReal", fmu.component, refs([vr["tau1"]]), 1, doubles([math.nan])) == fmi2Error
    fmu.reset()
    # back in the instantiated state ...
    log.clear()
    status = raw(fmu, "fmi2GetReal", fmu.component, refs([vr["q1"]]), 1, _x4())
    assert_refused(status, log, "fmi2GetReal", "illegal call sequence", "the instantiated state")
    # ... with the start values restored and the experiment forgotten
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    assert fmu.getReal([vr[n] for n in START]) == list(START.values())
    assert fmu.getReal([vr["rtol"]]) == [1e-12]
    fmu.exitInitializationMode()
    fmu.reset()
    second = _run_cs(fmu, vr)
    assert second == first  # bit for bit: no history survives a reset


def test_reset_after_model_failure(make_instance, vr):
    fmu, log = make_instance("CS")
    reference = _run_cs(fmu, vr, steps=5)
    fmu.reset()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.setReal([vr["m1"]], [-1.0])
    assert raw(fmu, "fmi2ExitInitializationMode", fmu.component) == fmi2Error
    log.clear()
    assert_refused(raw(fmu, "fmi2DoStep", fmu.component, 0.0, 0.05, 1), log, "fmi2DoStep",
                   "illegal call sequence", "error state")
    fmu.reset()
    assert _run_cs(fmu, vr, steps=5) == reference


def test_reset_model_exchange(make_instance, vr):
    fmu, log = make_instance("ME")

    def run():
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        fmu.enterContinuousTimeMode()
        dx = doubles([0.0] * 4)
        fmu.setTime(0.5)
        fmu.setContinuousStates(doubles([1.0, 0.4, -0.2, 0.3]), 4)
        fmu.getDerivatives(dx, 4)
        return list(dx)

    first = run()
    fmu.setReal([vr["tau1"]], [5.0])
    fmu.reset()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    assert fmu.getReal([vr[n] for n in START]) == list(START.values())
    fmu.exitInitializationMode()
    fmu.reset()
    assert run() == first
    assert errors(log) == []


# ---- instantiation ----

def test_instantiate_with_wrong_guid(make_instance, model_description):
    fmu, _ = make_instance("ME")
    log = LogCapture()
    callbacks = capturing_callbacks(log)
    wrong = "{00000000-0000-0000-0000-000000000000}"
    for fmu_type in (fmi2ModelExchange, fmi2CoSimulation):
        log.clear()
        assert instantiate_raw(fmu, b"wrong", fmu_type, wrong.encode(), callbacks) is None
        assert len(log.messages) == 1
        status, category, message = log.messages[0]
        assert status == fmi2Error and category == "logStatusError"
        assert message.startswith("fmi2Instantiate: ")
        assert wrong in message and model_description.guid in message


def test_instantiate_with_empty_or_null_name(make_instance, model_description):
    fmu, _ = make_instance("ME")
    log = LogCapture()
    callbacks = capturing_callbacks(log)
    for name in (b"", None):
        log.clear()
        assert instantiate_raw(fmu, name, fmi2CoSimulation, model_description.guid.encode(), callbacks) is None
        assert len(log.messages) == 1 and log.messages[0][0] == fmi2Error
        assert "instanceName" in log.messages[0][2] and "non-empty" in log.messages[0][2]


def test_instantiate_with_invalid_type_or_callbacks(make_instance, model_description):
    fmu, _ = make_instance("ME")
    log = LogCapture()
    callbacks = capturing_callbacks(log)
    assert instantiate_raw(fmu, b"x", 7, model_description.guid.encode(), callbacks) is None
    assert "interface type" in log.text()
    # no callbacks at all: NULL, and no crash
    assert instantiate_raw(fmu, b"x", fmi2CoSimulation, model_description.guid.encode(), None) is None


def test_instantiate_raw_succeeds_and_frees(make_instance, model_description, vr):
    fmu, _ = make_instance("ME")
    log = LogCapture()
    callbacks = capturing_callbacks(log)
    component = instantiate_raw(fmu, b"raw", fmi2CoSimulation, model_description.guid.encode(), callbacks)
    assert component is not None
    try:
        assert raw(fmu, "fmi2SetupExperiment", component, 0, 0.0, 0.0, 0, 0.0) == fmi2OK
        assert raw(fmu, "fmi2EnterInitializationMode", component) == fmi2OK
        assert raw(fmu, "fmi2ExitInitializationMode", component) == fmi2OK
        assert raw(fmu, "fmi2DoStep", component, 0.0, 0.01, 1) == fmi2OK
        out = doubles([0.0])
        assert raw(fmu, "fmi2GetReal", component, refs([vr["q2"]]), 1, out) == fmi2OK
        assert out[0] > 0.1  # the upright pendulum starts to fall toward +q2
    finally:
        free_raw(fmu, component)
    assert "created for Co-Simulation" in log.text()


# ---- debug logging ----

def _categories(names):
    encoded = [n.encode() if n is not None else None for n in names]
    return (c_char_p * len(encoded))(*encoded)


@pytest.mark.parametrize("categories", [["nope"], ["logCalls", "bogus"], [None]])
def test_set_debug_logging_with_unknown_category(categories, make_instance):
    fmu, log = make_instance("CS")
    log.clear()
    status = raw(fmu, "fmi2SetDebugLogging", fmu.component, 1, len(categories), _categories(categories))
    bad = next(c for c in categories if c not in ("logCalls",))
    assert_refused(status, log, "fmi2SetDebugLogging", "unknown log category", str(bad) if bad else "NULL")


def test_set_debug_logging_null_categories(make_instance):
    fmu, log = make_instance("CS")
    log.clear()
    status = raw(fmu, "fmi2SetDebugLogging", fmu.component, 1, 2, None)
    assert_refused(status, log, "fmi2SetDebugLogging", "categories is NULL")


@pytest.mark.parametrize("categories", [[], ["logCalls"], ["logEvents", "logStatusWarning", "logStatusError",
                                                           "logCalls"]])
@pytest.mark.parametrize("on", [0, 1])
@pytest.mark.parametrize("state", ["instantiated", "stepComplete", "terminated"])
def test_set_debug_logging_with_known_categories(categories, on, state, make_instance, vr):
    fmu, log = in_state(make_instance, vr, "CS", state)
    status = raw(fmu, "fmi2SetDebugLogging", fmu.component, on, len(categories),
                 _categories(categories) if categories else None)
    assert status == fmi2OK and log.messages == []
    # errors are still reported after any logging setting
    assert raw(fmu, "fmi2GetReal", fmu.component, refs([9999]), 1, _x4()) == fmi2Error
    expected = "illegal call sequence" if state == "instantiated" else "unknown Real value reference 9999"
    assert len(errors(log)) == 1 and expected in errors(log)[0]


def test_set_debug_logging_through_fmpy(make_instance):
    fmu, log = make_instance("ME")
    fmu.setDebugLogging(True, ["logEvents", "logStatusError"])
    with pytest.raises(FMICallException) as e:
        fmu.setDebugLogging(True, ["logEverything"])
    assert e.value.status == fmi2Error
    assert 'unknown log category "logEverything"' in log.text()


# ---- optional functions this FMU does not offer ----

# Optional capabilities the model description may declare: when it declares them
# false, the functions must refuse; when true, they must work (at least minimally).
CAPABILITY_OF = {
    "fmi2GetFMUstate": "canGetAndSetFMUstate", "fmi2SetFMUstate": "canGetAndSetFMUstate",
    "fmi2FreeFMUstate": "canGetAndSetFMUstate", "fmi2SerializedFMUstateSize": "canSerializeFMUstate",
    "fmi2SerializeFMUstate": "canSerializeFMUstate", "fmi2DeSerializeFMUstate": "canSerializeFMUstate",
    "fmi2GetDirectionalDerivative": "providesDirectionalDerivative",
}
GATED = [
    ("ME", "fmi2GetFMUstate", lambda: (byref(c_void_p()),)),
    ("CS", "fmi2SetFMUstate", lambda: (None,)),
    ("CS", "fmi2FreeFMUstate", lambda: (byref(c_void_p()),)),
    ("ME", "fmi2SerializedFMUstateSize", lambda: (None, byref(c_size_t()))),
    ("CS", "fmi2SerializeFMUstate", lambda: (None, None, 0)),
    ("CS", "fmi2DeSerializeFMUstate", lambda: (None, 0, byref(c_void_p()))),
    ("ME", "fmi2GetDirectionalDerivative", lambda: (refs([13]), 1, refs([8]), 1, doubles([1.0]), doubles([0.0]))),
    ("CS", "fmi2GetDirectionalDerivative", lambda: (refs([13]), 1, refs([8]), 1, doubles([1.0]), doubles([0.0]))),
]
# never offered by this FMU (fixed attributes of <CoSimulation>, and synchronous steps)
UNSUPPORTED = [
    ("CS", "fmi2SetRealInputDerivatives",
     lambda: (refs([15]), 1, (c_int * 1)(1), doubles([1.0])), "canInterpolateInputs"),
    ("CS", "fmi2GetRealOutputDerivatives",
     lambda: (refs([7]), 1, (c_int * 1)(1), doubles([0.0])), "maxOutputDerivativeOrder"),
    ("CS", "fmi2GetStatus", lambda: (fmi2DoStepStatus, byref(c_int())), "asynchronously"),
    ("CS", "fmi2GetIntegerStatus", lambda: (fmi2PendingStatus, byref(c_int())), "no Integer status"),
    ("CS", "fmi2GetStringStatus", lambda: (fmi2PendingStatus, byref(c_char_p())), "no String status"),
    ("CS", "fmi2GetRealStatus", lambda: (fmi2DoStepStatus, doubles([0.0])), "fmi2LastSuccessfulTime"),
    ("CS", "fmi2GetBooleanStatus", lambda: (fmi2DoStepStatus, byref(c_int())), "fmi2Terminated"),
]


def declared(model_description, kind, capability) -> bool:
    element = model_description.modelExchange if kind == "ME" else model_description.coSimulation
    return bool(getattr(element, capability))


@pytest.mark.parametrize("kind,function,arguments,reason", UNSUPPORTED,
                         ids=[f"{k}-{f}" for k, f, _, _ in UNSUPPORTED])
def test_unsupported_optional_function(kind, function, arguments, reason, make_instance, vr):
    fmu, log = in_state(make_instance, vr, kind, "stepComplete")
    fmu.doStep(0.0, 0.01)
    status = raw(fmu, function, fmu.component, *arguments())
    assert_refused(status, log, function, "not supported", reason)
    fmu.doStep(0.01, 0.01)  # no harm done


# A capability declared false must be refused. The framework takes its capability flags from the
# model description (tools/codegen.py: providesDirectionalDerivative, canGetAndSetFMUstate; the
# serialization functions are gated with the FMU state), so the shipped CartPole, which declares
# them all, is built once more from a copy of its XML with all of them false.
CAPABILITIES_OFF = ("canGetAndSetFMUstate", "canSerializeFMUstate", "providesDirectionalDerivative")
GATED_REASON = {"fmi2GetDirectionalDerivative": "providesDirectionalDerivative is false"}


@pytest.fixture(scope="module")
def gated_variant(tmp_path_factory):
    """(model description, extracted folder) of CartPole built with every optional capability off,
    in build/gated-capabilities/ (tools/buildcache.py rebuilds it only when its inputs change)."""
    import dataclasses
    import re

    import fmu_build
    from conftest import ROOT, build_module
    from fmpy import extract, read_model_description

    work = ROOT / "build" / "gated-capabilities"
    work.mkdir(parents=True, exist_ok=True)
    text = (ROOT / "modelDescription.xml").read_text()
    for capability in CAPABILITIES_OFF:
        text, n = re.subn(rf'\b{capability}="true"', f'{capability}="false"', text)
        assert n == 2, f"{capability}: expected on ModelExchange and CoSimulation, replaced {n}"
    xml = work / "modelDescription.xml"
    xml.write_text(text)
    config = build_module().configure().variant(build_dir=work / "build", dist=work / "dist")
    model = dataclasses.replace(config.model("CartPole"), xml=xml)
    parsed, binary, sources, gen_dir = fmu_build.compile_model(config, model)
    fmu = fmu_build.write_fmu(config, model, parsed, binary, sources, gen_dir)
    md = read_model_description(str(fmu))
    return md, extract(str(fmu), unzipdir=str(tmp_path_factory.mktemp("gated")))


@pytest.fixture
def make_gated(gated_variant):
    from conftest import _Instances
    instances = _Instances(*gated_variant)
    yield lambda kind="ME", name="instance", logger=None: instances.make(kind, name, logger)
    instances.free_all()


@pytest.mark.parametrize("kind,function,arguments", GATED, ids=[f"{k}-{f}" for k, f, _ in GATED])
def test_undeclared_capability_is_refused(kind, function, arguments, make_gated, gated_variant, vr):
    md, _ = gated_variant
    assert not declared(md, kind, CAPABILITY_OF[function])
    fmu, log = in_state(make_gated, vr, kind, "event" if kind == "ME" else "stepComplete")
    status = raw(fmu, function, fmu.component, *arguments())
    assert_refused(status, log, function, "not supported", GATED_REASON.get(function, "canGetAndSetFMUstate is false"))
    if kind == "CS":
        fmu.doStep(0.0, 0.01)   # no harm done: the variant still simulates
        assert len(errors(log)) == 1


def test_controller_refuses_directional_derivatives(make_controller_instance, controller_md):
    """The shipped controller declares providesDirectionalDerivative="false"."""
    assert not controller_md.coSimulation.providesDirectionalDerivative
    fmu, log = make_controller_instance()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    status = raw(fmu, "fmi2GetDirectionalDerivative", fmu.component, refs([0]), 1, refs([1]), 1, doubles([1.0]),
                 doubles([0.0]))
    assert_refused(status, log, "fmi2GetDirectionalDerivative", "not supported", "providesDirectionalDerivative is false")


@pytest.mark.parametrize("kind", ["ME", "CS"])
def test_declared_fmu_state_works(kind, make_instance, vr, model_description):
    if not declared(model_description, kind, "canGetAndSetFMUstate"):
        pytest.skip("canGetAndSetFMUstate is false (see test_undeclared_capability_is_refused)")
    fmu, log = in_state(make_instance, vr, kind, "event" if kind == "ME" else "stepComplete")
    names = [vr[n] for n in STATES + ["E"]]
    state = c_void_p()
    assert raw(fmu, "fmi2GetFMUstate", fmu.component, byref(state)) == fmi2OK and state.value
    before = fmu.getReal(names)
    if kind == "CS":
        fmu.doStep(0.0, 0.05)
        after = fmu.getReal(names)
        assert after != before
    else:
        fmu.enterContinuousTimeMode()
        fmu.setContinuousStates(doubles([1.0, 0.5, 0.1, 0.2]), 4)
    assert raw(fmu, "fmi2SetFMUstate", fmu.component, state) == fmi2OK
    assert fmu.getReal(names) == before
    if kind == "CS":
        fmu.doStep(0.0, 0.05)  # time went back with the state
        assert fmu.getReal(names) == after
    assert raw(fmu, "fmi2FreeFMUstate", fmu.component, byref(state)) == fmi2OK
    assert not state.value
    assert errors(log) == []


@pytest.mark.parametrize("kind", ["ME", "CS"])
def test_declared_serialization_works(kind, make_instance, vr, model_description):
    if not declared(model_description, kind, "canSerializeFMUstate"):
        pytest.skip("canSerializeFMUstate is false (see test_undeclared_capability_is_refused)")
    assert declared(model_description, kind, "canGetAndSetFMUstate")  # FMI 2.0 requires it
    fmu, log = in_state(make_instance, vr, kind, "event" if kind == "ME" else "stepComplete")
    state, copy, size = c_void_p(), c_void_p(), c_size_t()
    assert raw(fmu, "fmi2GetFMUstate", fmu.component, byref(state)) == fmi2OK
    assert raw(fmu, "fmi2SerializedFMUstateSize", fmu.component, state, byref(size)) == fmi2OK
    assert size.value > 0
    from ctypes import create_string_buffer
    buffer = create_string_buffer(size.value)
    assert raw(fmu, "fmi2SerializeFMUstate", fmu.component, state, buffer, size.value) == fmi2OK
    assert raw(fmu, "fmi2DeSerializeFMUstate", fmu.component, buffer, size.value, byref(copy)) == fmi2OK
    assert raw(fmu, "fmi2SetFMUstate", fmu.component, copy) == fmi2OK
    for s in (state, copy):
        assert raw(fmu, "fmi2FreeFMUstate", fmu.component, byref(s)) == fmi2OK
    assert errors(log) == []


@pytest.mark.parametrize("kind", ["ME", "CS"])
def test_declared_directional_derivative_works(kind, make_instance, vr, model_description):
    if not declared(model_description, kind, "providesDirectionalDerivative"):
        pytest.skip("providesDirectionalDerivative is false (see test_undeclared_capability_is_refused)")
    fmu, log = in_state(make_instance, vr, kind, "event" if kind == "ME" else "stepComplete")
    out = doubles([-7.0, -7.0])
    # der(q1) = qd1 and der(q2) = qd2: the derivatives along qd1 are exactly 1 and 0
    status = raw(fmu, "fmi2GetDirectionalDerivative", fmu.component, refs([vr["der(q1)"], vr["der(q2)"]]), 2,
                 refs([vr["qd1"]]), 1, doubles([1.0]), out)
    assert status == fmi2OK and list(out) == [1.0, 0.0]
    assert errors(log) == []


def test_cancel_step_is_never_possible(make_instance, vr):
    """Steps are synchronous: there is never a step in progress to cancel."""
    fmu, log = in_state(make_instance, vr, "CS", "stepComplete")
    fmu.doStep(0.0, 0.01)
    assert_refused(raw(fmu, "fmi2CancelStep", fmu.component), log, "fmi2CancelStep", "illegal call sequence")


# ---- Co-Simulation status ----

def test_boolean_status_terminated_after_do_step(make_instance, vr):
    fmu, log = in_state(make_instance, vr, "CS", "stepComplete")
    fmu.doStep(0.0, 0.01)
    value = c_int(42)
    assert raw(fmu, "fmi2GetBooleanStatus", fmu.component, fmi2Terminated, byref(value)) == fmi2OK
    assert value.value == 0  # the FMU never asks to end the simulation
    assert not fmu.getBooleanStatus(fmi2Terminated)  # FMPy's wrapper agrees
    fmu.terminate()
    assert raw(fmu, "fmi2GetBooleanStatus", fmu.component, fmi2Terminated, byref(value)) == fmi2OK
    assert errors(log) == []


def test_real_status_last_successful_time(make_instance, vr):
    fmu, log = make_instance("CS")
    fmu.setupExperiment(startTime=1.5)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    value = c_double(-1.0)
    assert raw(fmu, "fmi2GetRealStatus", fmu.component, fmi2LastSuccessfulTime, byref(value)) == fmi2OK
    assert value.value == 1.5
    t = 1.5
    for h in (0.01, 0.02, 0.03):
        fmu.doStep(t, h)
        t += h
        assert raw(fmu, "fmi2GetRealStatus", fmu.component, fmi2LastSuccessfulTime, byref(value)) == fmi2OK
        assert value.value == pytest.approx(t, abs=1e-12)
    assert fmu.getRealStatus(fmi2LastSuccessfulTime) == pytest.approx(1.56, abs=1e-12)
    # a refused step does not move it
    assert raw(fmu, "fmi2DoStep", fmu.component, t, -1.0, 1) == fmi2Error
    assert raw(fmu, "fmi2GetRealStatus", fmu.component, fmi2LastSuccessfulTime, byref(value)) == fmi2OK
    assert value.value == pytest.approx(1.56, abs=1e-12)
    assert raw(fmu, "fmi2GetRealStatus", fmu.component, fmi2LastSuccessfulTime, None) == fmi2Error
    assert "value is NULL" in log.text()


# ---- the error state ----

def _into_error_state(make_instance, vr, kind):
    fmu, log = make_instance(kind, name=f"failing-{kind}")
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.setReal([vr["m2"]], [0.0])
    assert raw(fmu, "fmi2ExitInitializationMode", fmu.component) == fmi2Error
    assert "m2 = 0" in log.text()
    log.clear()
    return fmu, log


@pytest.mark.parametrize("kind", ["ME", "CS"])
def test_error_state_allows_only_getters_reset_and_free(kind, make_instance, vr):
    fmu, log = _into_error_state(make_instance, vr, kind)
    # getters work, for diagnosis
    assert fmu.getReal([vr["m2"], vr["q2"]]) == [0.0, 0.1]
    # everything that would continue the simulation is refused
    calls = [("fmi2Terminate", ()), ("fmi2EnterInitializationMode", ()),
             ("fmi2SetReal", (refs([vr["tau1"]]), 1, doubles([1.0])))]
    calls += [("fmi2DoStep", (0.0, 0.01, 1))] if kind == "CS" else [("fmi2EnterContinuousTimeMode", ()),
                                                                   ("fmi2SetTime", (0.1,))]
    for function, arguments in calls:
        log.clear()
        assert_refused(raw(fmu, function, fmu.component, *arguments), log, function,
                       "illegal call sequence", "error state")
    # fmi2FreeInstance still works; the fixture must not free it again
    fmu.freeInstance()
    fmu.freeInstance = lambda: None


@pytest.mark.parametrize("kind", ["ME", "CS"])
def test_free_instance_in_every_state(kind, make_instance, vr):
    states = ["instantiated", "initialization", "terminated"] + (["event", "continuous"] if kind == "ME"
                                                                  else ["stepComplete"])
    for state in states:
        fmu, log = in_state(make_instance, vr, kind, state)
        fmu.freeInstance()
        fmu.freeInstance = lambda: None
        assert errors(log) == []


def test_instances_are_independent(make_instance, vr):
    reference, _ = make_instance("CS", name="reference")
    expected = _run_cs(reference, vr, steps=10)

    failing, failing_log = _into_error_state(make_instance, vr, "CS")
    other, other_log = make_instance("CS", name="other")
    broken_me, broken_me_log = _into_error_state(make_instance, vr, "ME")
    # interleave: errors in one instance while the other runs
    other.setupExperiment(startTime=0.0, stopTime=0.5)
    other.enterInitializationMode()
    assert raw(failing, "fmi2DoStep", failing.component, 0.0, 0.05, 1) == fmi2Error
    other.setReal([vr["m1"], vr["q2"]], [2.0, 0.3])
    assert raw(broken_me, "fmi2SetReal", broken_me.component, refs([vr["m1"]]), 1, doubles([5.0])) == fmi2Error
    other.exitInitializationMode()
    trace, t = [], 0.0
    names = STATES + ["E", "tip_x", "tip_y"]
    for k in range(10):
        other.setReal([vr["tau1"]], [0.3])
        other.doStep(t, 0.05)
        t += 0.05
        trace.append(other.getReal([vr[n] for n in names]))
        if k == 4:
            failing.freeInstance()
            failing.freeInstance = lambda: None
    assert trace == expected
    assert errors(other_log) == []
    assert all(m.startswith("fmi2DoStep") for m in errors(failing_log))
    assert errors(broken_me_log) and "fmi2SetReal" in broken_me_log.text()
    # the other instances' parameters are their own
    assert broken_me.getReal([vr["m2"], vr["m1"]]) == [0.0, 1.0]


# ---- values after fmi2Terminate ----

# A bug found and fixed (values after fmi2Terminate were stale), kept for the regression tests below.
STALE_REASON = ("stale values after fmi2Terminate: update_for_reading (fmi2_api.c) skips fmu_update in the "
                "terminated state, so variables that depend on states or inputs changed since the last read "
                "keep their old values; FMI 2.0 (fmi2Terminate) says the final values of all variables can be "
                "inquired after it")


def test_values_after_terminate_model_exchange(make_instance, vr):
    names = DERIVATIVES[2:] + ["E", "tip_x", "tip_y"]
    fresh, _ = make_instance("ME", name="fresh")
    fresh.setupExperiment(startTime=0.0)
    fresh.enterInitializationMode()
    fresh.setReal([vr["q2"], vr["qd2"]], [0.5, 0.2])
    fresh.exitInitializationMode()
    expected = fresh.getReal([vr[n] for n in names])

    fmu, log = in_state(make_instance, vr, "ME", "continuous")
    fmu.setContinuousStates(doubles([0.0, 0.5, 0.0, 0.2]), 4)  # the final states
    fmu.terminate()
    assert fmu.getReal([vr["q2"], vr["qd2"]]) == [0.5, 0.2]
    assert fmu.getReal([vr[n] for n in names]) == pytest.approx(expected, rel=1e-12)


def test_values_after_terminate_co_simulation(make_instance, vr):
    reading, _ = in_state(make_instance, vr, "CS", "stepComplete")
    reading.doStep(0.0, 0.01)
    reading.setReal([vr["tau1"]], [5.0])
    expected = reading.getReal([vr["der(qd1)"], vr["der(qd2)"]])  # read in the step-complete state

    fmu, _ = in_state(make_instance, vr, "CS", "stepComplete")
    fmu.doStep(0.0, 0.01)
    fmu.setReal([vr["tau1"]], [5.0])
    fmu.terminate()
    assert fmu.getReal([vr["der(qd1)"], vr["der(qd2)"]]) == expected
