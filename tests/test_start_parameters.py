"""The plant's start parameters q1_start ... qd2_start: the states take them at
initialization; before initialization a state and its start parameter are one value
(setting either sets both, the last one set counts); afterwards the parameter keeps the
initial value. FMI 2.0 Model Exchange and Co-Simulation, and FMI 3.0."""

from __future__ import annotations

import math

import pytest
from fmpy.fmi1 import FMICallException


STATES = ("q1", "q2", "qd1", "qd2")
DEFAULTS = {"q1": 0.0, "q2": 0.1, "qd1": 0.0, "qd2": 0.0}


def get(fmu, vr, *names):
    return fmu.getReal([vr[n] for n in names])


def initialize(fmu):
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()


def test_declared_as_fixed_parameters_with_the_states_starts(model_description):
    variables = {v.name: v for v in model_description.modelVariables}
    for state in STATES:
        p = variables[f"{state}_start"]
        assert (p.causality, p.variability, p.type) == ("parameter", "fixed", "Real")
        assert float(p.start) == float(variables[state].start) == DEFAULTS[state]
        assert p.unit == variables[state].unit


@pytest.mark.parametrize("kind", ["ME", "CS"])
def test_the_states_take_their_start_parameters(make_instance, vr, kind):
    fmu, _ = make_instance(kind)
    start = {"q1_start": 0.3, "q2_start": 3.0, "qd1_start": -0.2, "qd2_start": 0.5}
    fmu.setReal([vr[n] for n in start], list(start.values()))
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    # before initialization they are the states (FMI 2.0 reads from initialization mode on)
    assert get(fmu, vr, *STATES) == [0.3, 3.0, -0.2, 0.5]
    fmu.exitInitializationMode()
    assert get(fmu, vr, *STATES) == [0.3, 3.0, -0.2, 0.5]
    if kind == "CS":
        fmu.doStep(0.0, 0.1)
        moved = get(fmu, vr, *STATES)
        assert moved[1] != 3.0 and moved[0] != 0.3
        # the parameter keeps the initial value while the state moves on
        assert get(fmu, vr, *(f"{s}_start" for s in STATES)) == [0.3, 3.0, -0.2, 0.5]


@pytest.mark.parametrize("kind", ["ME", "CS"])
def test_setting_a_state_sets_its_start_parameter_and_the_last_one_counts(make_instance, vr, kind):
    fmu, _ = make_instance(kind)
    fmu.setReal([vr["q2"]], [2.0])
    fmu.setReal([vr["qd1_start"]], [0.7])
    fmu.setReal([vr["qd1"]], [0.4])                     # set last: counts
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    assert get(fmu, vr, "q2_start", "qd1", "qd1_start") == [2.0, 0.4, 0.4]
    fmu.setReal([vr["q2_start"]], [1.0])
    assert get(fmu, vr, "q2") == [1.0]
    fmu.setReal([vr["q2"]], [2.5])                      # initialization mode: still one value
    assert get(fmu, vr, "q2_start") == [2.5]
    fmu.exitInitializationMode()
    assert get(fmu, vr, "q2", "q2_start") == [2.5, 2.5]
    # untouched pairs keep the defaults
    assert get(fmu, vr, "q1", "q1_start", "qd2", "qd2_start") == [0.0, 0.0, 0.0, 0.0]


def test_after_initialization_the_start_parameter_is_fixed(make_instance, vr):
    fmu, log = make_instance("CS")
    initialize(fmu)
    with pytest.raises(FMICallException) as refused:
        fmu.setReal([vr["q2_start"]], [1.0])
    assert refused.value.status == 3
    assert "q2_start" in log.text()


def test_reset_restores_both(make_instance, vr):
    fmu, _ = make_instance("CS")
    fmu.setReal([vr["q2_start"]], [3.0])
    initialize(fmu)
    fmu.doStep(0.0, 0.05)
    fmu.reset()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    assert get(fmu, vr, "q2", "q2_start") == [0.1, 0.1]


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
@pytest.mark.parametrize("name", [f"{s}_start" for s in STATES])
def test_non_finite_start_parameter_is_refused(make_instance, vr, name, value):
    fmu, log = make_instance("CS")
    fmu.setReal([vr[name]], [value])
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    with pytest.raises(FMICallException) as refused:
        fmu.exitInitializationMode()
    assert refused.value.status == 3
    shown = "nan" if math.isnan(value) else ("-inf" if value < 0 else "inf")
    assert f"parameter {name} = {shown} is invalid: the initial state must be finite" in log.text(), log.text()


@pytest.mark.parametrize("value", [math.nan, math.inf])
def test_a_non_finite_start_value_never_reaches_the_state(make3, vr3, value):
    """Found by the FMI 3.0 fuzzer (tests/fuzz/fmi3/regressions/non_finite_start_read_as_state): the
    state took q1_start = inf before initialization, and after the refused ExitInitializationMode
    fmi3GetFloat64(q1) handed it out with fmi3OK. The parameter keeps what was set; the state keeps
    its last finite value."""
    fmu, log = make3("CS")
    fmu.setFloat64([vr3["q1"]], [0.25])
    fmu.setFloat64([vr3["q1_start"]], [value])
    fmu.enterInitializationMode(startTime=0.0)
    assert fmu.getFloat64([vr3["q1"]]) == [0.25]
    with pytest.raises(FMICallException):
        fmu.exitInitializationMode()
    assert "parameter q1_start = " in log.text() and "the initial state must be finite" in log.text()
    assert fmu.getFloat64([vr3["q1"]]) == [0.25]


def test_fmi3_the_same(make3, vr3):
    fmu, _ = make3("CS")
    fmu.setFloat64([vr3["q2_start"]], [3.0])
    fmu.setFloat64([vr3["qd2"]], [0.5])
    fmu.enterInitializationMode(startTime=0.0)
    assert fmu.getFloat64([vr3["q2"], vr3["qd2_start"]]) == [3.0, 0.5]
    fmu.exitInitializationMode()
    assert fmu.getFloat64([vr3["q2"], vr3["qd2"]]) == [3.0, 0.5]
    fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.1)
    assert fmu.getFloat64([vr3["q2_start"], vr3["qd2_start"]]) == [3.0, 0.5]
    assert fmu.getFloat64([vr3["q2"]])[0] != 3.0
