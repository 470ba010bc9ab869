"""Refusals by what they do, one bad value per test, apart from what they say.

The bad-input tests (tests/test_bad_input.py and the models' own files) assert the status and the
message together, the message first in many: a refusal whose wording changes fails there before
anything checks that the refusal itself still holds. Here every bad value of all four FMUs, FMI 2.0
and (but for fmi2SetupExperiment) FMI 3.0, is its own test of the behaviour alone:
- a bad parameter: fmi2ExitInitializationMode returns fmi2Error, leaves every parameter, input
  and state where it was, and the instance refuses to compute (its next step fails too);
- a non-finite input, and a bad step size or communication point of fmi2DoStep: fmi2Error, not
  one of those values changes, and the instance goes on with a valid call;
- a bad experiment (fmi2SetupExperiment): fmi2Error, and a valid one is accepted after it, with
  the values of an instance that never saw the bad one.
The messages are the bad-input tests' business; here only that there is one.
"""

from __future__ import annotations

import math

import pytest
from fmpy import extract, read_model_description

from conftest import DIST, free_instances, instantiate, value_references
from fmi2_raw import doubles, errors, raw, refs

fmi2OK, fmi2Error = 0, 3
NAN, INF = math.nan, math.inf
NON_FINITE = [NAN, INF, -INF]
POSITIVE = [NAN, INF, -INF, 0.0, -0.0, -1.0, -1e300]     # finite and > 0
NON_NEGATIVE = [NAN, INF, -INF, -1.0, -1e-300]            # finite and >= 0
TOLERANCE = [NAN, INF, -INF, 0.0, -1e-6, 1.0, 2.0]        # in (0, 1)


def _each(names, values):
    return [(n, v) for n in names for v in values]


# (FMU, its kinds, bad parameter values, its real inputs); the rules are docs/model.md's
FMUS = {
    "CartPole": (("ME", "CS"),
                 _each(("m1", "l"), POSITIVE) + _each(("m2", "m_rod", "fp", "fa"), NON_NEGATIVE)
                 + _each(("g",), NON_FINITE) + _each(("rtol",), TOLERANCE),
                 ("tau1", "tau2")),
    "CartDoublePole": (("ME", "CS"),
                       _each(("m1", "l2", "l3"), POSITIVE)
                       + _each(("m2", "m3", "m_rod2", "m_rod3", "fp", "fa2", "fa3"), NON_NEGATIVE)
                       + _each(("g",), NON_FINITE) + _each(("rtol",), [0.0, 1.0, NAN, -1e-3])
                       + _each([f"{s}_start" for s in ("q1", "q2", "q3", "qd1", "qd2", "qd3")], [NAN, INF]),
                       ("tau1", "tau2", "tau3")),
    "CartPoleController": (("CS",),
                           [("u_max", 0.0), ("u_max", -5.0), ("R_tau1", 0.0), ("m1", NAN),
                            ("theta_release", 0.2)],   # below theta_catch
                           ("q1", "q2", "qd1", "qd2")),
    "CartDoublePoleController": (("CS",),
                                 _each(("m1", "l2", "l3"), [0.0, -1.0, NAN, INF])
                                 + _each(("m2", "m3", "m_rod2", "m_rod3", "fp", "fa2", "fa3"), [-0.1, NAN, -INF])
                                 + _each(("g",), [NAN, INF])
                                 + _each([f"Q_{s}" for s in ("q1", "q2", "q3", "qd1", "qd2", "qd3")], [-1.0, NAN])
                                 + _each(("R_tau1",), [0.0, -1.0, INF]) + _each(("u_max",), [0.0, -5.0, NAN]),
                                 ("q1", "q2", "q3", "qd1", "qd2", "qd3")),
}
PARAMETER_CASES = [(fmu, kind, name, value) for fmu, (kinds, bad, _) in FMUS.items() for kind in kinds
                   for name, value in bad]
INPUT_CASES = [(fmu, name, value) for fmu, (_, _, inputs) in FMUS.items() for name in inputs for value in NON_FINITE]


def _id(*parts):
    return "-".join(("%g" % p) if isinstance(p, float) else str(p) for p in parts)


_models: dict[str, tuple] = {}


def _model(name: str, tmp_path_factory):
    """(model description, extraction) of dist/<name>.fmu, once per session"""
    if name not in _models:
        path = DIST / f"{name}.fmu"
        _models[name] = (read_model_description(str(path)),
                         extract(str(path), str(tmp_path_factory.mktemp(name))))
    return _models[name]


@pytest.fixture
def make(fmu_path, tmp_path_factory):
    """make(FMU name, kind) -> (fmu, log, value references, the references of what a refusal must
    leave alone: every Real parameter and input, and the states)"""
    created = []

    def make_(name: str, kind: str):
        md, unzipdir = _model(name, tmp_path_factory)
        fmu, log = instantiate(kind, md, unzipdir, name)
        created.append(fmu)
        return (fmu, log, *_references(md, "Real"))

    yield make_
    free_instances(created)


def _references(md, real_type: str) -> tuple[dict[str, int], list[int]]:
    """The value references by name, and those a refusal must leave alone: every Real (FMI 3.0:
    Float64) parameter and input, and the states."""
    kept = [v.valueReference for v in md.modelVariables if v.type == real_type and (
        v.causality in ("parameter", "input") or (v.causality == "output" and v.initial == "exact"))]
    return value_references(md), kept


def _values(fmu, refs_):
    """the values as bit-comparable tuples (NaN == NaN)"""
    return [v.hex() if isinstance(v, float) else v for v in fmu.getReal(refs_)]


def _initialized(make, name, kind):
    fmu, log, vr, kept = make(name, kind)
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    log.clear()
    return fmu, log, vr, kept


@pytest.mark.parametrize("fmu_name, kind, name, value", PARAMETER_CASES, ids=[_id(*c) for c in PARAMETER_CASES])
def test_bad_parameter_is_refused_and_changes_nothing(make, fmu_name, kind, name, value):
    fmu, log, vr, kept = make(fmu_name, kind)
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.setReal([vr[name]], [value])
    before = _values(fmu, kept)
    assert raw(fmu, "fmi2ExitInitializationMode", fmu.component) == fmi2Error
    assert errors(log), "refused without a message"
    assert _values(fmu, kept) == before
    # the instance is in the error state: it computes nothing more
    follow_up = raw(fmu, "fmi2DoStep", fmu.component, 0.0, 0.01, 1) if kind == "CS" else \
        raw(fmu, "fmi2EnterContinuousTimeMode", fmu.component)
    assert follow_up == fmi2Error
    assert _values(fmu, kept) == before


@pytest.mark.parametrize("fmu_name, name, value", INPUT_CASES, ids=[_id(*c) for c in INPUT_CASES])
def test_non_finite_input_is_refused_and_changes_nothing(make, fmu_name, name, value):
    fmu, log, vr, kept = _initialized(make, fmu_name, "CS")
    fmu.doStep(0.0, 0.01)
    before = _values(fmu, kept)
    assert raw(fmu, "fmi2SetReal", fmu.component, refs([vr[name]]), 1, doubles([value])) == fmi2Error
    assert errors(log), "refused without a message"
    assert _values(fmu, kept) == before
    assert raw(fmu, "fmi2DoStep", fmu.component, 0.01, 0.01, 1) == fmi2OK   # the instance goes on


BAD_STEPS = [(0.01, h) for h in (0.0, -0.0, -0.01, NAN, INF, -INF)] + \
            [(t, 0.01) for t in (0.5, -0.01, 0.01 + 1e-6, NAN, INF, 0.0)]   # 0.0: the step just taken again
STEP_CASES = [(fmu, t, h) for fmu in FMUS for t, h in BAD_STEPS]


@pytest.mark.parametrize("fmu_name, t, h", STEP_CASES, ids=[_id(*c) for c in STEP_CASES])
def test_bad_step_is_refused_and_changes_nothing(make, fmu_name, t, h):
    """after one step to 0.01 s: a step from another time, or of a bad size"""
    fmu, log, vr, kept = _initialized(make, fmu_name, "CS")
    fmu.doStep(0.0, 0.01)
    before = _values(fmu, kept)
    assert raw(fmu, "fmi2DoStep", fmu.component, t, h, 1) == fmi2Error
    assert errors(log), "refused without a message"
    assert _values(fmu, kept) == before
    assert fmu.getRealStatus(2) == 0.01   # fmi2LastSuccessfulTime
    assert raw(fmu, "fmi2DoStep", fmu.component, 0.01, 0.01, 1) == fmi2OK


BAD_EXPERIMENTS = [  # (toleranceDefined, tolerance, startTime, stopTimeDefined, stopTime)
    (0, 0.0, 1.0, 1, 0.5), (0, 0.0, 0.0, 1, -1e-9), (0, 0.0, 0.0, 1, NAN), (0, 0.0, 0.0, 1, INF),
    (0, 0.0, NAN, 0, 0.0), (0, 0.0, -INF, 0, 0.0),
    (1, 0.0, 0.0, 0, 0.0), (1, -1e-6, 0.0, 0, 0.0), (1, NAN, 0.0, 0, 0.0), (1, INF, 0.0, 0, 0.0), (1, 1.0, 0.0, 0, 0.0),
]
EXPERIMENT_CASES = [(fmu, kind, *e) for fmu, (kinds, _, _) in FMUS.items() for kind in kinds for e in BAD_EXPERIMENTS]


@pytest.mark.parametrize("fmu_name, kind, tol_defined, tol, t0, stop_defined, stop", EXPERIMENT_CASES,
                         ids=[_id(*c) for c in EXPERIMENT_CASES])
def test_bad_experiment_is_refused_and_a_valid_one_accepted(make, fmu_name, kind, tol_defined, tol, t0,
                                                            stop_defined, stop):
    fmu, log, vr, kept = make(fmu_name, kind)
    assert raw(fmu, "fmi2SetupExperiment", fmu.component, tol_defined, tol, t0, stop_defined, stop) == fmi2Error
    assert errors(log), "refused without a message"
    assert raw(fmu, "fmi2SetupExperiment", fmu.component, 0, 0.0, 0.0, 1, 1.0) == fmi2OK
    assert raw(fmu, "fmi2EnterInitializationMode", fmu.component) == fmi2OK
    # nothing of the refused experiment stuck: the values are those of an instance that never saw it
    other, _, _, _ = make(fmu_name, kind)
    other.setupExperiment(startTime=0.0, stopTime=1.0)
    other.enterInitializationMode()
    assert _values(fmu, kept) == _values(other, kept)
    assert raw(fmu, "fmi2ExitInitializationMode", fmu.component) == fmi2OK


# ---- the same refusals through FMI 3.0 (dist/fmi3/) ----

_models3: dict[str, tuple] = {}


@pytest.fixture
def make3(tmp_path_factory):
    """make3(FMU name, kind) -> (fmu, log, value references, the references a refusal must leave
    alone) of dist/fmi3/<name>.fmu"""
    from fmpy.fmi3 import FMU3Model, FMU3Slave

    from fmi3_support import Log3, fmi3_path
    created = []

    def make_(name: str, kind: str):
        if name not in _models3:
            path = fmi3_path(name)
            _models3[name] = (read_model_description(str(path)),
                              extract(str(path), str(tmp_path_factory.mktemp(f"{name}3"))))
        md, unzipdir = _models3[name]
        log = Log3()
        cls = FMU3Model if kind == "ME" else FMU3Slave
        fmu = cls(guid=md.guid, unzipDirectory=unzipdir, modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName=name)
        fmu.instantiate(loggingOn=True, logMessage=log)
        fmu._test_log = log
        created.append(fmu)
        return (fmu, log, *_references(md, "Float64"))

    yield make_
    free_instances(created)


def _status(call, *args) -> int:
    from fmpy.fmi1 import FMICallException
    try:
        call(*args)
    except FMICallException as e:
        return e.status
    return fmi2OK


def _values3(fmu, refs_):
    return [v.hex() for v in fmu.getFloat64(refs_)]


@pytest.mark.parametrize("fmu_name, kind, name, value", PARAMETER_CASES, ids=[_id(*c) for c in PARAMETER_CASES])
def test_fmi3_bad_parameter_is_refused_and_changes_nothing(make3, fmu_name, kind, name, value):
    fmu, log, vr, kept = make3(fmu_name, kind)
    fmu.setFloat64([vr[name]], [value])
    fmu.enterInitializationMode(startTime=0.0)
    before = _values3(fmu, kept)
    assert _status(fmu.exitInitializationMode) == fmi2Error
    assert log.errors(), "refused without a message"
    assert _values3(fmu, kept) == before
    follow_up = (fmu.doStep, 0.0, 0.01) if kind == "CS" else (fmu.updateDiscreteStates,)
    assert _status(*follow_up) == fmi2Error
    assert _values3(fmu, kept) == before


def _in_step_mode3(make3, fmu_name):
    fmu, log, vr, kept = make3(fmu_name, "CS")
    fmu.enterInitializationMode(startTime=0.0)
    fmu.exitInitializationMode()
    fmu.doStep(0.0, 0.01)
    log.clear()
    return fmu, log, vr, kept


@pytest.mark.parametrize("fmu_name, name, value", INPUT_CASES, ids=[_id(*c) for c in INPUT_CASES])
def test_fmi3_non_finite_input_is_refused_and_changes_nothing(make3, fmu_name, name, value):
    fmu, log, vr, kept = _in_step_mode3(make3, fmu_name)
    before = _values3(fmu, kept)
    assert _status(fmu.setFloat64, [vr[name]], [value]) == fmi2Error
    assert log.errors(), "refused without a message"
    assert _values3(fmu, kept) == before
    assert _status(fmu.doStep, 0.01, 0.01) == fmi2OK


@pytest.mark.parametrize("fmu_name, t, h", STEP_CASES, ids=[_id(*c) for c in STEP_CASES])
def test_fmi3_bad_step_is_refused_and_changes_nothing(make3, fmu_name, t, h):
    fmu, log, vr, kept = _in_step_mode3(make3, fmu_name)
    before = _values3(fmu, kept)
    assert _status(fmu.doStep, t, h) == fmi2Error
    assert log.errors(), "refused without a message"
    assert _values3(fmu, kept) == before
    assert _status(fmu.doStep, 0.01, 0.01) == fmi2OK
