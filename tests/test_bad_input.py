"""The bad-input matrix: invalid parameters, non-finite inputs and states, unknown
value references, NULL pointers, refused step sizes and experiments, CVODE
failures and overflowing states. Each is refused with fmi2Error (never a crash,
never fmi2Discard, never a silent NaN) and a log message that names the culprit.

docs/model.md: m1 and l finite and > 0, m2 and m_rod finite and >= 0 with m2 + m_rod > 0 (tests/test_rod.py),
friction finite and >= 0, g finite."""

from __future__ import annotations

import math
import re
import subprocess
import sys
import textwrap
from ctypes import POINTER, byref, c_char_p, c_double, c_int, c_size_t, c_uint, c_void_p
from pathlib import Path
from xml.etree import ElementTree

import pytest
from fmpy.fmi1 import FMICallException

fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal = range(5)
fmi2LastSuccessfulTime = 2

NAN, INF = math.nan, math.inf
STATES = ["q1", "q2", "qd1", "qd2"]
DERIVATIVES = [f"der({s})" for s in STATES]
ALL_REALS = ["m1", "m2", "l", "g", "fp", "fa", "rtol"] + STATES + DERIVATIVES + ["tau1", "tau2", "E", "tip_x",
                                                                               "tip_y", "m_rod"]

from fmi2_raw import SIGNATURES, doubles, errors, raw, refs  # noqa: E402,F401


def fmt(value: float) -> str:
    """A value as the FMU's messages print it (C's %g)."""
    return "%g" % value


def value_pattern(value: float) -> str:
    return r"-?nan" if math.isnan(value) else re.escape(fmt(value))


def assert_refused(status, log, function, *patterns):
    """fmi2Error (not Discard, not Fatal), one error message from `function` in
    category logStatusError, matching every regular expression."""
    assert status == fmi2Error
    messages = errors(log)
    assert len(messages) == 1, messages
    assert messages[0].startswith(f"{function}: "), messages[0]
    for pattern in patterns:
        assert re.search(pattern, messages[0]), f"{pattern!r} not in {messages[0]!r}"
    assert [c for s, c, _ in log.messages if s == fmi2Error] == ["logStatusError"]


def start(make_instance, kind, state="initialization", setup=True):
    fmu, log = make_instance(kind)
    if setup:
        fmu.setupExperiment(startTime=0.0)
    if state in ("initialization", "event", "continuous", "stepComplete"):
        fmu.enterInitializationMode()
    if state in ("event", "continuous", "stepComplete"):
        fmu.exitInitializationMode()
    if state == "continuous":
        fmu.enterContinuousTimeMode()
    log.clear()
    return fmu, log


def all_finite(fmu, vr):
    return all(math.isfinite(x) for x in fmu.getReal([vr[n] for n in ALL_REALS]))


# ---- parameters: the matrix ----

POSITIVE = [NAN, INF, -INF, 0.0, -0.0, -1.0, -1e300]      # cart mass and length: finite and > 0
NON_NEGATIVE = [NAN, INF, -INF, -1.0, -1e-300]             # tip and rod mass, friction: finite and >= 0
FINITE = [NAN, INF, -INF]                                   # gravity: finite
TOLERANCE = [NAN, INF, -INF, 0.0, -1e-6, 1.0, 2.0]          # rtol: in (0, 1)
INVALID = ([(p, v) for p in ("m1", "l") for v in POSITIVE]
           + [(p, v) for p in ("m2", "m_rod", "fp", "fa") for v in NON_NEGATIVE]
           + [("g", v) for v in FINITE]
           + [("rtol", v) for v in TOLERANCE])


@pytest.mark.parametrize("kind", ["ME", "CS"])
@pytest.mark.parametrize("when", ["instantiated", "initialization"])
@pytest.mark.parametrize("name,value", INVALID, ids=[f"{p}={fmt(v)}" for p, v in INVALID])
def test_invalid_parameter_refused_at_exit_initialization(name, value, when, kind, make_instance, vr):
    fmu, log = start(make_instance, kind, "instantiated")
    if when == "instantiated":
        fmu.setReal([vr[name]], [value])  # parameters are judged as a whole, at exit
    fmu.enterInitializationMode()
    if when == "initialization":
        fmu.setReal([vr[name]], [value])
    assert errors(log) == []
    status = raw(fmu, "fmi2ExitInitializationMode", fmu.component)
    assert_refused(status, log, "fmi2ExitInitializationMode",
                   rf"parameter {name} = {value_pattern(value)} is invalid", "finite" if name != "rtol" else "")
    # the instance is now in the error state: nothing can be computed with it
    log.clear()
    follow_up = ("fmi2DoStep", (0.0, 0.01, 1)) if kind == "CS" else ("fmi2EnterContinuousTimeMode", ())
    assert_refused(raw(fmu, follow_up[0], fmu.component, *follow_up[1]), log, follow_up[0], "error state")
    got = fmu.getReal([vr[name]])[0]  # getters still work, for diagnosis
    assert got == value or (math.isnan(got) and math.isnan(value))


@pytest.mark.parametrize("kind", ["ME", "CS"])
def test_every_invalid_parameter_is_reported(kind, make_instance, vr):
    fmu, log = start(make_instance, kind)
    bad = {"m1": -1.0, "l": 0.0, "fa": NAN, "g": -INF, "rtol": 0.0}
    fmu.setReal([vr[n] for n in bad], list(bad.values()))
    assert raw(fmu, "fmi2ExitInitializationMode", fmu.component) == fmi2Error
    messages = errors(log)
    assert len(messages) == len(bad)
    for name, value in bad.items():
        assert any(re.search(rf"parameter {name} = {value_pattern(value)} is invalid", m) for m in messages), name
    assert not any(re.search(r"parameter (m2|fp) ", m) for m in messages)


def test_fmpy_raises_on_invalid_parameter(make_instance, vr):
    fmu, log = start(make_instance, "CS")
    fmu.setReal([vr["m1"]], [-1.0])
    with pytest.raises(FMICallException) as e:
        fmu.exitInitializationMode()
    assert e.value.status == fmi2Error
    assert "m1 = -1" in log.text()


# ---- parameters: valid edge values ----

def closed_form_accelerations(p, q, qd, tau):
    """docs/model.md, the equations of motion: qdd = M^-1 (tau - f - C)."""
    m1, m2, l, g, fp, fa = (p[k] for k in ("m1", "m2", "l", "g", "fp", "fa"))
    s, c = math.sin(q[1]), math.cos(q[1])
    M = [[m1 + m2, m2 * l * c], [m2 * l * c, m2 * l * l]]
    C = [-m2 * l * s * qd[1] ** 2, -m2 * g * l * s]
    f = [fp * qd[0], fa * qd[1]]
    b = [tau[i] - f[i] - C[i] for i in range(2)]
    det = M[0][0] * M[1][1] - M[0][1] * M[1][0]
    return [(M[1][1] * b[0] - M[0][1] * b[1]) / det, (M[0][0] * b[1] - M[1][0] * b[0]) / det]


DEFAULTS = {"m1": 1.0, "m2": 0.5, "l": 0.5, "g": 9.81, "fp": 0.1, "fa": 0.01}
VALID_EDGES = [{"g": 0.0}, {"g": -9.81}, {"g": -0.0}, {"g": 1e3}, {"fp": 0.0}, {"fa": 0.0},
               {"fp": 0.0, "fa": 0.0}, {"fp": 0.0, "fa": 0.0, "g": 0.0}, {"m1": 1e-3}, {"m2": 1e3},
               {"l": 1e-2}, {"fp": 1e3}]


@pytest.mark.parametrize("edge", VALID_EDGES, ids=[",".join(f"{k}={fmt(v)}" for k, v in e.items())
                                                   for e in VALID_EDGES])
def test_valid_edge_values_model_exchange(edge, make_instance, vr):
    fmu, log = start(make_instance, "ME")
    fmu.setReal([vr[n] for n in edge], list(edge.values()))
    fmu.exitInitializationMode()
    fmu.enterContinuousTimeMode()
    q, qd, tau = [0.3, 0.4], [0.2, -0.5], [0.7, -0.1]
    fmu.setContinuousStates(doubles(q + qd), 4)  # order q1 q2 qd1 qd2
    fmu.setReal([vr["tau1"], vr["tau2"]], tau)
    dx = doubles([0.0] * 4)
    fmu.getDerivatives(dx, 4)
    p = {**DEFAULTS, **edge}
    expected = closed_form_accelerations(p, [q[0], q[1]], qd, tau)
    assert list(dx)[:2] == qd
    assert list(dx)[2:] == pytest.approx(expected, rel=1e-9, abs=1e-12)
    assert errors(log) == []


@pytest.mark.parametrize("edge", VALID_EDGES, ids=[",".join(f"{k}={fmt(v)}" for k, v in e.items())
                                                   for e in VALID_EDGES])
def test_valid_edge_values_co_simulation(edge, make_instance, vr):
    fmu, log = start(make_instance, "CS")
    fmu.setReal([vr[n] for n in edge], list(edge.values()))
    fmu.exitInitializationMode()
    t = 0.0
    for _ in range(10):
        fmu.doStep(t, 0.01)
        t += 0.01
    assert all_finite(fmu, vr)
    assert errors(log) == []


def test_no_gravity_no_force_stays_at_rest(make_instance, vr):
    fmu, _ = start(make_instance, "CS")
    fmu.setReal([vr["g"]], [0.0])
    fmu.exitInitializationMode()
    for k in range(10):
        fmu.doStep(k * 0.1, 0.1)
    assert fmu.getReal([vr[s] for s in STATES]) == pytest.approx([0.0, 0.1, 0.0, 0.0], abs=1e-12)


def test_negative_gravity_makes_upright_stable(make_instance, vr):
    """g < 0 is valid (finite): the pendulum then falls back toward q2 = 0."""
    fmu, _ = start(make_instance, "ME")
    fmu.setReal([vr["g"]], [-9.81])
    fmu.exitInitializationMode()
    assert fmu.getReal([vr["der(qd2)"]])[0] < 0.0


# ---- huge finite parameters: they work, or fail loudly ----

HUGE = [("m1", 1e300), ("m2", 1e300), ("l", 1e300), ("g", 1e300), ("fp", 1e300), ("fa", 1e300),
        ("m1", 1e-300), ("m2", 1e-300), ("l", 1e-300), ("m1", 5e-324), ("l", 1e154)]


@pytest.mark.parametrize("kind", ["ME", "CS"])
@pytest.mark.parametrize("name,value", HUGE, ids=[f"{p}={fmt(v)}" for p, v in HUGE])
def test_huge_or_tiny_valid_parameter_never_gives_silent_nan(name, value, kind, make_instance, vr):
    """Valid per the parameter rules (docs/variables.md), so they may be accepted; but every call either succeeds with
    finite values or returns fmi2Error with a message (never fmi2Discard, never NaN)."""
    fmu, log = start(make_instance, kind)
    fmu.setReal([vr[name]], [value])

    def run():
        fmu.exitInitializationMode()
        assert all_finite(fmu, vr)
        if kind == "ME":
            fmu.enterContinuousTimeMode()
            dx = doubles([0.0] * 4)
            fmu.getDerivatives(dx, 4)
            assert all(math.isfinite(x) for x in dx)
        else:
            t = 0.0
            for _ in range(5):
                fmu.doStep(t, 0.01)
                t += 0.01
                assert all_finite(fmu, vr)

    try:
        run()
        assert errors(log) == []
    except FMICallException as e:
        assert e.status == fmi2Error
        assert errors(log), "fmi2Error without a message"
        assert all(re.match(r"fmi2\w+: ", m) for m in errors(log))


# ---- inputs and states must be finite at once ----

NON_FINITE = [NAN, INF, -INF]
SET_STATES = [("ME", "instantiated"), ("ME", "initialization"), ("ME", "event"), ("ME", "continuous"),
              ("CS", "instantiated"), ("CS", "initialization"), ("CS", "stepComplete")]


@pytest.mark.parametrize("kind,state", SET_STATES, ids=[f"{k}-{s}" for k, s in SET_STATES])
@pytest.mark.parametrize("value", NON_FINITE, ids=fmt)
@pytest.mark.parametrize("name", ["tau1", "tau2"])
def test_non_finite_input_refused_by_set_real(name, value, kind, state, make_instance, vr):
    fmu, log = start(make_instance, kind, state)
    status = raw(fmu, "fmi2SetReal", fmu.component, refs([vr[name]]), 1, doubles([value]))
    assert_refused(status, log, "fmi2SetReal", rf"{name} = {value_pattern(value)} refused", "must be finite")
    if state != "instantiated":
        assert fmu.getReal([vr[name]]) == [0.0]  # unchanged


@pytest.mark.parametrize("kind", ["ME", "CS"])
def test_refused_set_real_writes_nothing(kind, make_instance, vr):
    fmu, log = start(make_instance, kind)
    status = raw(fmu, "fmi2SetReal", fmu.component, refs([vr["tau1"], vr["m1"], vr["tau2"]]), 3,
                 doubles([1.0, 2.0, NAN]))
    assert_refused(status, log, "fmi2SetReal", r"tau2 = -?nan refused")
    assert fmu.getReal([vr["tau1"], vr["m1"], vr["tau2"]]) == [0.0, 1.0, 0.0]


@pytest.mark.parametrize("kind", ["ME", "CS"])
@pytest.mark.parametrize("state", ["instantiated", "initialization"])
@pytest.mark.parametrize("value", NON_FINITE, ids=fmt)
@pytest.mark.parametrize("name", STATES)
def test_non_finite_state_refused_by_set_real(name, value, state, kind, make_instance, vr):
    fmu, log = start(make_instance, kind, state)
    status = raw(fmu, "fmi2SetReal", fmu.component, refs([vr[name]]), 1, doubles([value]))
    assert_refused(status, log, "fmi2SetReal", rf"\b{name} = {value_pattern(value)} refused", "must be finite")
    if state == "instantiated":
        fmu.enterInitializationMode()
    expected = {"q1": 0.0, "q2": 0.1, "qd1": 0.0, "qd2": 0.0}[name]
    assert fmu.getReal([vr[name]]) == [expected]
    fmu.exitInitializationMode()  # still a healthy instance


@pytest.mark.parametrize("value", NON_FINITE, ids=fmt)
@pytest.mark.parametrize("index", range(4), ids=STATES)
def test_non_finite_state_refused_by_set_continuous_states(index, value, make_instance, vr):
    fmu, log = start(make_instance, "ME", "continuous")
    x = [0.5, 0.2, -0.1, 0.3]
    fmu.setContinuousStates(doubles(x), 4)
    attempt = [9.0] * index + [value] + x[index + 1:]  # finite elements before the bad one differ too
    status = raw(fmu, "fmi2SetContinuousStates", fmu.component, doubles(attempt), 4)
    assert_refused(status, log, "fmi2SetContinuousStates",
                   rf"state {STATES[index]} = {value_pattern(value)} refused")
    now = doubles([0.0] * 4)
    fmu.getContinuousStates(now, 4)
    assert list(now) == x  # nothing written, not even the finite elements before the bad one


@pytest.mark.parametrize("function", ["fmi2SetContinuousStates", "fmi2GetContinuousStates", "fmi2GetDerivatives",
                                      "fmi2GetNominalsOfContinuousStates"])
@pytest.mark.parametrize("nx", [0, 3, 5])
def test_state_array_of_the_wrong_size(function, nx, make_instance):
    fmu, log = start(make_instance, "ME", "continuous")
    status = raw(fmu, function, fmu.component, doubles([0.0] * 5), nx)
    assert_refused(status, log, function, rf"has {nx} elements, this model has 4 continuous states")


@pytest.mark.parametrize("function", ["fmi2SetContinuousStates", "fmi2GetContinuousStates", "fmi2GetDerivatives",
                                      "fmi2GetNominalsOfContinuousStates"])
def test_state_array_null(function, make_instance):
    fmu, log = start(make_instance, "ME", "continuous")
    assert_refused(raw(fmu, function, fmu.component, None, 4), log, function, r"is NULL")


def test_event_indicators(make_instance):
    fmu, log = start(make_instance, "ME", "continuous")
    assert raw(fmu, "fmi2GetEventIndicators", fmu.component, None, 0) == fmi2OK
    assert_refused(raw(fmu, "fmi2GetEventIndicators", fmu.component, doubles([0.0]), 1), log,
                   "fmi2GetEventIndicators", "no event indicators")


# ---- value references ----

TYPES = {
    "Real": (c_double, 0.0),
    "Integer": (c_int, 0),
    "Boolean": (c_int, 0),
    "String": (c_char_p, None),
}
# the first Real value reference past the model's (Real vr are dense, 0 .. n - 1); Integer 0 is the
# Enumeration `integrator`, which shares the Integer value references
FIRST_UNKNOWN_REAL = sum(1 for v in ElementTree.parse(Path(__file__).resolve().parents[1] / "modelDescription.xml")
                         .getroot().iter("ScalarVariable") if v.find("Real") is not None)
UNKNOWN = [("Real", 9999), ("Real", FIRST_UNKNOWN_REAL), ("Real", 2**32 - 1), ("Integer", 1), ("Integer", 9999),
           ("Boolean", 0), ("Boolean", 9999), ("String", 0), ("String", 9999)]


@pytest.mark.parametrize("kind", ["ME", "CS"])
@pytest.mark.parametrize("direction", ["Get", "Set"])
@pytest.mark.parametrize("type_,ref", UNKNOWN, ids=[f"{t}-{'first-unknown' if (t, r) == ('Real', FIRST_UNKNOWN_REAL) else r}"
                                                    for t, r in UNKNOWN])
def test_unknown_value_reference(type_, ref, direction, kind, make_instance):
    fmu, log = start(make_instance, kind)
    ctype, fill = TYPES[type_]
    values = (ctype * 1)(fill)
    function = f"fmi2{direction}{type_}"
    status = raw(fmu, function, fmu.component, refs([ref]), 1, values)
    assert_refused(status, log, function, rf"unknown {type_} value reference {ref}\b")


@pytest.mark.parametrize("kind", ["ME", "CS"])
def test_refused_get_real_writes_nothing(kind, make_instance, vr):
    fmu, log = start(make_instance, kind)
    out = doubles([-7.0, -7.0])
    assert raw(fmu, "fmi2GetReal", fmu.component, refs([vr["q2"], 9999]), 2, out) == fmi2Error
    assert list(out) == [-7.0, -7.0]
    assert raw(fmu, "fmi2SetReal", fmu.component, refs([vr["m1"], 9999]), 2, doubles([3.0, 1.0])) == fmi2Error
    assert fmu.getReal([vr["m1"]]) == [1.0]
    assert len(errors(log)) == 2


NVR_ZERO = [(f"fmi2{d}{t}", kind, state) for d in ("Get", "Set") for t in TYPES
            for kind, state in [("ME", "instantiated"), ("ME", "initialization"), ("ME", "event"),
                                ("CS", "initialization"), ("CS", "stepComplete")]
            if not (d == "Get" and state == "instantiated")]  # getters are not allowed there at all


@pytest.mark.parametrize("function,kind,state", NVR_ZERO, ids=[f"{f}-{k}-{s}" for f, k, s in NVR_ZERO])
def test_nvr_zero_is_ok_and_does_nothing(function, kind, state, make_instance, vr):
    fmu, log = start(make_instance, kind, state)
    assert raw(fmu, function, fmu.component, None, 0, None) == fmi2OK
    ctype, fill = TYPES[function[len("fmi2Get"):]]
    assert raw(fmu, function, fmu.component, refs([9999]), 0, (ctype * 1)(fill)) == fmi2OK
    assert log.messages == []


@pytest.mark.parametrize("kind", ["ME", "CS"])
@pytest.mark.parametrize("missing", ["vr", "value"])
@pytest.mark.parametrize("function", [f"fmi2{d}{t}" for d in ("Get", "Set") for t in ("Real", "Integer",
                                                                                        "Boolean")])
def test_null_vr_or_value_with_nvr_refused(function, missing, kind, make_instance, vr):
    fmu, log = start(make_instance, kind)
    ctype, fill = TYPES[function[len("fmi2Get"):]]
    refs_ = None if missing == "vr" else refs([0])
    values = None if missing == "value" else (ctype * 1)(fill)
    status = raw(fmu, function, fmu.component, refs_, 1, values)
    assert_refused(status, log, function, rf"{missing} is NULL with nvr = 1")


@pytest.mark.parametrize("function", ["fmi2GetString", "fmi2SetString"])
def test_null_vr_string_refused(function, make_instance):
    fmu, log = start(make_instance, "CS")
    assert_refused(raw(fmu, function, fmu.component, None, 1, None), log, function, "String")


# ---- a NULL instance ----

def _zero(argtype):
    return {c_int: 0, c_size_t: 0, c_double: 0.0}.get(argtype)


@pytest.mark.parametrize("function", sorted(SIGNATURES))
def test_null_instance_returns_error(function, make_instance):
    fmu, log = make_instance("ME")
    log.clear()
    args = [_zero(t) for t in SIGNATURES[function][1:]]
    assert raw(fmu, function, None, *args) == fmi2Error
    assert log.messages == []  # nobody to log to: a NULL instance has no logger


def test_null_instance_free_and_fmpy_wrapper(make_instance, vr):
    fmu, _ = make_instance("CS")
    free = fmu.dll["fmi2FreeInstance"]
    free.argtypes, free.restype = [c_void_p], None
    free(None)  # no crash
    with pytest.raises(FMICallException) as e:
        fmu.fmi2GetReal(None, refs([vr["q1"]]), 1, doubles([0.0]))
    assert e.value.status == fmi2Error


# ---- fmi2DoStep arguments ----

BAD_STEP_SIZES = [0.0, -0.0, -0.01, NAN, INF, -INF]


@pytest.mark.parametrize("h", BAD_STEP_SIZES, ids=fmt)
def test_do_step_bad_step_size(h, make_instance, vr):
    fmu, log = start(make_instance, "CS", "stepComplete")
    status = raw(fmu, "fmi2DoStep", fmu.component, 0.0, h, 1)
    assert_refused(status, log, "fmi2DoStep", rf"communicationStepSize = {value_pattern(h)} must be finite and > 0")
    fmu.doStep(0.0, 0.01)  # refused, not failed: the instance goes on
    assert fmu.getRealStatus(fmi2LastSuccessfulTime) == pytest.approx(0.01)


@pytest.mark.parametrize("t", [0.5, -0.01, 0.01 + 1e-6, NAN, INF], ids=fmt)
def test_do_step_communication_point_mismatch(t, make_instance, vr):
    fmu, log = start(make_instance, "CS", "stepComplete")
    fmu.doStep(0.0, 0.01)
    log.clear()
    status = raw(fmu, "fmi2DoStep", fmu.component, t, 0.01, 1)
    assert_refused(status, log, "fmi2DoStep", rf"currentCommunicationPoint = .* does not match the FMU's time 0\.01")
    fmu.doStep(0.01, 0.01)


def test_do_step_repeating_a_step_is_refused(make_instance):
    fmu, log = start(make_instance, "CS", "stepComplete")
    fmu.doStep(0.0, 0.01)
    assert_refused(raw(fmu, "fmi2DoStep", fmu.component, 0.0, 0.01, 1), log, "fmi2DoStep", "does not match")


def test_do_step_tolerates_rounding_of_the_master_time(make_instance, vr):
    fmu, log = start(make_instance, "CS", "stepComplete")
    t = 0.0
    for k in range(1, 31):
        fmu.doStep(t, 0.1)
        t = k * 0.1 * (1 + 1e-12)  # the master's accumulated time, slightly off
    assert errors(log) == []


def test_do_step_past_stop_time(make_instance, vr):
    fmu, log = make_instance("CS")
    fmu.setupExperiment(startTime=0.0, stopTime=0.3)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    log.clear()
    assert_refused(raw(fmu, "fmi2DoStep", fmu.component, 0.0, 0.5, 1), log, "fmi2DoStep",
                   r"step to t = 0\.5 goes past stopTime = 0\.(3|29999)")
    t = 0.0
    for _ in range(3):
        fmu.doStep(t, 0.1)  # 0.1 + 0.1 + 0.1 > 0.3 by rounding: still accepted
        t += 0.1
    log.clear()
    assert_refused(raw(fmu, "fmi2DoStep", fmu.component, t, 0.01, 1), log, "fmi2DoStep", "goes past stopTime")


# ---- fmi2SetupExperiment arguments ----

BAD_EXPERIMENTS = [
    # (toleranceDefined, tolerance, startTime, stopTimeDefined, stopTime, message)
    (0, 0.0, 1.0, 1, 0.5, r"stopTime = 0\.5 must be finite and >= startTime = 1"),
    (0, 0.0, 0.0, 1, -1e-9, r"stopTime = -1e-09 must be finite and >= startTime = 0"),
    (0, 0.0, 0.0, 1, NAN, r"stopTime = -?nan must be finite"),
    (0, 0.0, 0.0, 1, INF, r"stopTime = inf must be finite"),
    (0, 0.0, NAN, 0, 0.0, r"startTime = -?nan is not finite"),
    (0, 0.0, -INF, 0, 0.0, r"startTime = -inf is not finite"),
    (1, 0.0, 0.0, 0, 0.0, r"tolerance = 0 must lie in \(0, 1\)"),
    (1, -1e-6, 0.0, 0, 0.0, r"tolerance = -1e-06 must lie in \(0, 1\)"),
    (1, NAN, 0.0, 0, 0.0, r"tolerance = -?nan must lie in \(0, 1\)"),
    (1, INF, 0.0, 0, 0.0, r"tolerance = inf must lie in \(0, 1\)"),
    (1, 1.0, 0.0, 0, 0.0, r"tolerance = 1 must lie in \(0, 1\)"),
]


@pytest.mark.parametrize("kind", ["ME", "CS"])
@pytest.mark.parametrize("tol_defined,tol,t0,stop_defined,stop,message", BAD_EXPERIMENTS,
                         ids=[f"{m.split(' ')[0]}-{i}" for i, (*_, m) in enumerate(BAD_EXPERIMENTS)])
def test_setup_experiment_refused(tol_defined, tol, t0, stop_defined, stop, message, kind, make_instance, vr):
    fmu, log = make_instance(kind)
    log.clear()
    status = raw(fmu, "fmi2SetupExperiment", fmu.component, tol_defined, tol, t0, stop_defined, stop)
    assert_refused(status, log, "fmi2SetupExperiment", message)
    # still in the instantiated state, with no experiment: a valid one is accepted
    fmu.setupExperiment(startTime=0.0, stopTime=1.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()


@pytest.mark.parametrize("kind", ["ME", "CS"])
def test_setup_experiment_ignores_undefined_values(kind, make_instance):
    """Values flagged as not defined are not judged."""
    fmu, log = make_instance(kind)
    assert raw(fmu, "fmi2SetupExperiment", fmu.component, 0, NAN, 0.0, 0, NAN) == fmi2OK
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    if kind == "CS":
        fmu.doStep(0.0, 0.01)
    assert errors(log) == []


def test_setup_experiment_stop_equal_to_start(make_instance):
    fmu, log = make_instance("CS")
    fmu.setupExperiment(startTime=2.0, stopTime=2.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    log.clear()
    assert_refused(raw(fmu, "fmi2DoStep", fmu.component, 2.0, 0.01, 1), log, "fmi2DoStep", "past stopTime")


# ---- integrator failures ----

# the `integrator` parameter, and what its failure messages start with
INTEGRATORS = {1: "", 2: "CVODE"}


@pytest.mark.parametrize("integrator", INTEGRATORS)
@pytest.mark.parametrize("how", ["rtol=1e-300", "rtol=1e-17", "tolerance=1e-300", "tolerance=1e-20"])
def test_integrator_failure_is_an_error_not_a_discard(how, integrator, make_instance, vr):
    which, value = how.split("=")
    fmu, log = make_instance("CS")
    fmu.setupExperiment(tolerance=float(value) if which == "tolerance" else None, startTime=0.0, stopTime=1.0)
    if which == "rtol":
        fmu.setReal([vr["rtol"]], [float(value)])
    fmu.setInteger([vr["integrator"]], [integrator])
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    status = raw(fmu, "fmi2DoStep", fmu.component, 0.0, 0.01, 1)
    assert_refused(status, log, "fmi2DoStep", rf"step from t = 0 with h = 0\.01 failed: {INTEGRATORS[integrator]}",
                   r"too much accuracy requested")
    # the step failed: states stay at its start, and the instance is in the error state
    assert fmu.getReal([vr[s] for s in STATES]) == [0.0, 0.1, 0.0, 0.0]
    log.clear()
    assert_refused(raw(fmu, "fmi2DoStep", fmu.component, 0.0, 0.01, 1), log, "fmi2DoStep", "error state")


def test_setup_experiment_tolerance_takes_precedence_over_rtol(make_instance, vr):
    fmu, log = make_instance("CS")
    fmu.setupExperiment(tolerance=1e-8, startTime=0.0)
    fmu.setReal([vr["rtol"]], [1e-300])
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    fmu.doStep(0.0, 0.01)
    assert errors(log) == []


SIMULATE = textwrap.dedent("""
    import sys, fmpy
    from fmpy.fmi1 import FMICallException
    messages = []
    def logger(env, name, status, category, message):
        messages.append(message.decode())
    try:
        fmpy.simulate_fmu(sys.argv[1], fmi_type="CoSimulation", stop_time=1.0, debug_logging=True,
                          logger=logger, **eval(sys.argv[2]))
        print("RETURNED")
    except FMICallException as e:
        print("RAISED", e.function, e.status)
    except Exception as e:
        print("OTHER", type(e).__name__, e)
    print("\\n".join(messages))
""")


@pytest.mark.parametrize("options", ["{'start_values': {'rtol': 1e-300}}", "{'relative_tolerance': 1e-300}",
                                     "{'start_values': {'rtol': 1e-300, 'integrator': 2}}"])
def test_simulate_fmu_raises_instead_of_hanging(options, fmu_path):
    try:
        out = subprocess.run([sys.executable, "-c", SIMULATE, str(fmu_path), options], capture_output=True,
                             text=True, timeout=60)
    except subprocess.TimeoutExpired:
        pytest.fail("fmpy.simulate_fmu hung on a failing step")
    assert out.returncode == 0, out.stderr
    first, *messages = out.stdout.splitlines()
    assert first == f"RAISED fmi2DoStep {fmi2Error}", out.stdout
    assert any("fmi2DoStep" in m and "too much accuracy" in m for m in messages), out.stdout
    assert any("CVODE" in m for m in messages) == ("'integrator': 2" in options), out.stdout


# ---- overflowing states ----

HUGE_STATES = [("qd1", 1e200), ("qd2", 1e200), ("qd1", -1e160), ("qd2", 1e155)]


@pytest.mark.parametrize("name,value", HUGE_STATES, ids=[f"{n}={fmt(v)}" for n, v in HUGE_STATES])
@pytest.mark.parametrize("kind", ["ME", "CS"])
def test_huge_state_before_initialization(name, value, kind, make_instance, vr):
    fmu, log = start(make_instance, kind)
    fmu.setReal([vr[name]], [value])  # finite: accepted
    status = raw(fmu, "fmi2ExitInitializationMode", fmu.component)
    assert_refused(status, log, "fmi2ExitInitializationMode", "result is not finite",
                   rf"{name} = {re.escape(fmt(value))}")


# the derivatives themselves overflow (qd2^2 terms, or the forces) ...
DERIVATIVES_OVERFLOW = [("qd2", 1e200), ("qd2", 1e155), ("tau1", 1e308), ("tau2", -1e308)]
# ... or only an output does (E ~ qd1^2, while qdd1 ~ fp qd1 / M stays finite)
OUTPUTS_OVERFLOW = [("qd1", 1e200), ("qd1", -1e160)]


def _set_huge(fmu, vr, name, value):
    if name in STATES:
        x = [0.0, 0.1, 0.0, 0.0]
        x[STATES.index(name)] = value
        fmu.setContinuousStates(doubles(x), 4)
    else:
        fmu.setReal([vr[name]], [value])


@pytest.mark.parametrize("name,value", DERIVATIVES_OVERFLOW, ids=[f"{n}={fmt(v)}" for n, v in DERIVATIVES_OVERFLOW])
def test_huge_state_in_continuous_time_mode(name, value, make_instance, vr):
    fmu, log = start(make_instance, "ME", "continuous")
    _set_huge(fmu, vr, name, value)
    dx = doubles([-7.0] * 4)
    status = raw(fmu, "fmi2GetDerivatives", fmu.component, dx, 4)
    assert_refused(status, log, "fmi2GetDerivatives", "result is not finite", rf"{name} = {re.escape(fmt(value))}")
    assert list(dx) == [-7.0] * 4  # no NaN handed out


@pytest.mark.parametrize("name,value", OUTPUTS_OVERFLOW, ids=[f"{n}={fmt(v)}" for n, v in OUTPUTS_OVERFLOW])
def test_huge_state_overflowing_only_an_output(name, value, make_instance, vr):
    """fmi2GetDerivatives computes only the derivatives: finite ones are handed out, and
    the output that overflows is refused when it is read."""
    fmu, log = start(make_instance, "ME", "continuous")
    _set_huge(fmu, vr, name, value)
    dx = doubles([-7.0] * 4)
    assert raw(fmu, "fmi2GetDerivatives", fmu.component, dx, 4) == 0
    assert all(math.isfinite(d) for d in dx) and dx[0] == value   # der(q1) = qd1
    energy = doubles([-7.0])
    status = raw(fmu, "fmi2GetReal", fmu.component, refs([vr["E"]]), 1, energy)
    assert_refused(status, log, "fmi2GetReal", "result is not finite", rf"{name} = {re.escape(fmt(value))}")
    assert list(energy) == [-7.0]


STEP_OVERFLOW = [("qd1", 1e150), ("qd1", 1e154), ("tau1", 1e200), ("tau1", 1e290), ("g", 1e200), ("fp", 1e300),
                 ("fa", 1e300), ("qd2", 1e20)]


@pytest.mark.parametrize("integrator", INTEGRATORS)
@pytest.mark.parametrize("name,value", STEP_OVERFLOW, ids=[f"{n}={fmt(v)}" for n, v in STEP_OVERFLOW])
def test_huge_value_in_co_simulation_step(name, value, integrator, make_instance, vr):
    """Finite at the start, so initialization succeeds; along the step the solution
    overflows or the integrator cannot follow it. The step then fails with fmi2Error and a
    message, in bounded time (qd2 = 1e20 runs into the integrators' step limits), and the
    states stay at the start of the step."""
    import time

    fmu, log = start(make_instance, "CS")
    fmu.setInteger([vr["integrator"]], [integrator])
    fmu.setReal([vr[name]], [value])
    fmu.exitInitializationMode()
    assert all_finite(fmu, vr)
    before = fmu.getReal([vr[s] for s in STATES])
    began = time.monotonic()
    status = raw(fmu, "fmi2DoStep", fmu.component, 0.0, 0.01, 1)
    assert time.monotonic() - began < 30
    if status in (fmi2OK, fmi2Warning):  # the integrator coped: everything is finite and the states moved
        assert all_finite(fmu, vr) and fmu.getReal([vr[s] for s in STATES]) != before
        assert errors(log) == []
    else:
        assert status == fmi2Error
        prefix = f"fmi2DoStep: step from t = 0 with h = 0.01 failed: {INTEGRATORS[integrator]}"
        assert any(m.startswith(prefix) for m in errors(log)), log.text()
        assert fmu.getReal([vr[s] for s in STATES]) == before
        assert fmu.getReal([vr[name]]) == [value]


# A bug found and fixed, kept as the reason for the regression cases below.
NOT_ADVANCED = ("fmi2DoStep returns fmi2OK without integrating: when the derivatives are about 1e300, CVODE's "
                "initial step estimate underflows to 0 and CVode() returns CV_SUCCESS with tret = tout after one "
                "step of size 0 (CVodeGetActualInitStep = CVodeGetLastStep = 0); ode_integrate (ode_cvode.c) "
                "accepts any flag >= 0, so the states stay exactly at their start values")
ADVANCE = [("tau1", 1e3, "qd1"), ("tau1", 1e10, "qd1"), ("g", 1e10, "qd2"),
           # regression (NOT_ADVANCED), fixed in ode_cvode.c
           ("tau1", 1e300, "qd1"), ("tau1", 1e305, "qd1"), ("g", 1e300, "qd2")]


@pytest.mark.parametrize("name,value,moved", ADVANCE)
def test_successful_step_has_advanced_the_states(name, value, moved, make_instance, vr):
    """A large force (or gravity) accelerates `moved` from rest in the positive
    direction: after a step that returns fmi2OK it must be > 0; the alternative is
    fmi2Error with a message, never an OK step that did nothing."""
    fmu, log = start(make_instance, "CS")
    fmu.setReal([vr[name]], [value])
    fmu.exitInitializationMode()
    assert fmu.getReal([vr[f"der({moved})"]])[0] > 0
    status = raw(fmu, "fmi2DoStep", fmu.component, 0.0, 0.01, 1)
    if status == fmi2OK:
        assert fmu.getReal([vr[moved]])[0] > 0, "fmi2DoStep returned fmi2OK, but the states did not move"
        assert fmu.getRealStatus(fmi2LastSuccessfulTime) == pytest.approx(0.01)
    else:
        assert status == fmi2Error and errors(log)


# A bug found and fixed, kept as the reason for the regression tests below.
STALE_NAN = ("silent NaN after a failure: the dependent variables keep the values of the failing evaluation "
             "(model_calculate in cartpole_model.c stores them before its finiteness check, and during a failed "
             "CVODE step they belong to the rejected trial state); in the error state update_for_reading "
             "(fmi2_api.c) skips the update, so fmi2GetReal/fmi2GetDerivatives return fmi2OK with NaN/inf")


def test_no_nan_handed_out_after_an_overflow_model_exchange(make_instance, vr):
    fmu, log = start(make_instance, "ME", "continuous")
    fmu.setContinuousStates(doubles([0.0, 0.1, 0.0, 1e200]), 4)
    dx = doubles([0.0] * 4)
    assert raw(fmu, "fmi2GetDerivatives", fmu.component, dx, 4) == fmi2Error
    status = raw(fmu, "fmi2GetDerivatives", fmu.component, dx, 4)
    assert status == fmi2Error or all(math.isfinite(x) for x in dx), list(dx)
    out = doubles([0.0] * 3)
    status = raw(fmu, "fmi2GetReal", fmu.component, refs([vr["der(qd1)"], vr["der(qd2)"], vr["E"]]), 3, out)
    assert status == fmi2Error or all(math.isfinite(x) for x in out), list(out)


@pytest.mark.parametrize("name,value", [("fp", 1e300), ("fa", 1e300)])
def test_no_nan_handed_out_after_a_failed_step(name, value, make_instance, vr):
    fmu, log = start(make_instance, "CS")
    fmu.setReal([vr[name]], [value])
    fmu.exitInitializationMode()
    assert raw(fmu, "fmi2DoStep", fmu.component, 0.0, 0.01, 1) == fmi2Error
    names = ["der(qd1)", "der(qd2)", "E", "tip_x", "tip_y"]
    out = doubles([0.0] * len(names))
    status = raw(fmu, "fmi2GetReal", fmu.component, refs([vr[n] for n in names]), len(names), out)
    assert status == fmi2Error or all(math.isfinite(x) for x in out), dict(zip(names, out))


# regression: fmi2GetDirectionalDerivative once returned fmi2OK with -inf (a seed of 1e300 along qd1 with
# fp = 1e300); fmu_directional_derivative now checks the tangent
def test_directional_derivative_never_returns_non_finite_with_ok(make_instance, vr, model_description):
    if not model_description.modelExchange.providesDirectionalDerivative:
        pytest.skip("providesDirectionalDerivative is false")
    fmu, log = start(make_instance, "ME")
    fmu.setReal([vr["fp"]], [1e300])
    fmu.exitInitializationMode()
    out = doubles([0.0, 0.0])
    status = raw(fmu, "fmi2GetDirectionalDerivative", fmu.component, refs([vr["der(qd1)"], vr["E"]]), 2,
                 refs([vr["qd1"]]), 1, doubles([1e300]), out)
    assert status == fmi2Error or all(math.isfinite(x) for x in out), list(out)
