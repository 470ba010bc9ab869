"""The FMI 3.0 FMUs (dist/fmi3/): model description generated from the FMI 2.0 one, exported API,
physics against the closed form (docs/model.md), identity with the FMI 2.0 FMU (same core),
directional and adjoint derivatives. Validation, the state machine and FMU state:
tests/test_fmi3_life_cycle.py."""

from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
import pytest
from fmpy import simulate_fmu
from fmpy.validation import validate_fmu

import closed_form as cf
from conftest import DIST, LogCapture, capturing_callbacks
from fmi2_start import start_instance
from fmi3_support import (derivatives, f64, FMI3_ERROR, FMI3_HEADER, fmi3_path, header_functions,
                          lifecycle, LIFECYCLE, ptr, set_states, STATE_NAMES, status_of, to_continuous_time,
                          to_step_mode, vrs)
from test_derivatives import check_point
from test_mechanics import random_params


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
