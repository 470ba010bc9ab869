"""The Co-Simulation integrators: `integrator = 1` (explicit, Dormand-Prince 5(4), the default) and
`integrator = 2` (cvode, SUNDIALS CVODE with BDF and the analytic Jacobian, for stiff sets).

- accuracy at the controller's 1 ms and at 10 ms communication steps against an independent
  reference (scipy DOP853 at 1e-13 on the closed form), and frictionless energy drift;
- one step size or another: 1 ms steps agree with 10 ms steps;
- what the integrator carries across steps (its step-size proposal, its controller's memory) is
  part of the FMU state: a run saved mid-way and restored (same instance, another instance,
  another process through the serialized bytes) continues bit for bit, with both integrators;
- the stiff parameter set (fp = 1e5, m1 = 0.05): the explicit integrator says so once, naming
  `integrator = 2 (cvode)`, and still completes; CVODE takes it in far fewer steps (seen in the
  integrator's per-step statistics, log category logIntegrator); out-of-range choices are refused.

Measured here (x86-64): default CS error at 10 s 3e-13 (1 ms) and 3e-11 (10 ms); CVODE BDF 9e-7 and
1.3e-7; frictionless energy drift of the default 2e-12.
"""

from __future__ import annotations

import re
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException

import closed_form as cf
from conftest import child_env, instantiate
from test_simulation import X0, reference

STATES = ["q1", "q2", "qd1", "qd2"]
EXPLICIT, CVODE = 1, 2
STIFF = {"fp": 1e5, "m1": 0.05}


def cs(fmu_path, h, stop=10.0, **start_values):
    r = simulate_fmu(str(fmu_path), fmi_type="CoSimulation", stop_time=stop, output_interval=h,
                     start_values=start_values, output=STATES + ["E"])
    return r["time"], np.column_stack([r[s] for s in STATES]), r


@pytest.fixture(scope="module")
def reference_10s():
    t = np.linspace(0.0, 10.0, 11)
    return reference(cf.Params(), X0, t)[-1]


@pytest.mark.parametrize("h", [1e-3, 1e-2])
@pytest.mark.parametrize("integrator, bound", [(EXPLICIT, 1e-9), (CVODE, 1e-5)])
def test_state_at_10_s_against_an_independent_reference(fmu_path, reference_10s, integrator, bound, h):
    """The swing from q2 = 0.1 amplifies errors about 1e4-fold; the default integrator still ends
    within 1e-9 at rtol 1e-12. BDF restarts at order 1 every step: looser, but within 1e-5."""
    t, x, _ = cs(fmu_path, h, integrator=integrator)
    assert t[-1] == pytest.approx(10.0)
    error = np.max(np.abs(x[-1] - reference_10s))
    assert error <= bound, error


def test_frictionless_energy_drift(fmu_path):
    t, x, r = cs(fmu_path, 1e-2, fp=0.0, fa=0.0)
    drift = np.max(np.abs(r["E"] - r["E"][0]))
    assert drift <= 1e-9 * max(1.0, abs(r["E"][0])), drift
    # the energy the FMU reports is the closed form's at its own states
    p = cf.Params(fp=0.0, fa=0.0)
    assert abs(cf.energy(p, x[-1, :2], x[-1, 2:]) - r["E"][-1]) < 1e-12


def test_one_millisecond_steps_agree_with_ten_millisecond_steps(fmu_path):
    _, fine, _ = cs(fmu_path, 1e-3)
    _, coarse, _ = cs(fmu_path, 1e-2)
    assert np.max(np.abs(fine[::10] - coarse)) <= 1e-9


# ---- what the integrator carries is part of the FMU state ----


def _slave(fmu_path, tmp_path, name):
    """(FMU2Slave with logging on, value references, its LogCapture)"""
    md = read_model_description(str(fmu_path))
    fmu, log = instantiate("CS", md, extract(str(fmu_path), str(tmp_path / name)), name)
    return fmu, {v.name: v.valueReference for v in md.modelVariables}, log


def _start(fmu, vr, integrator):
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.setInteger([vr["integrator"]], [integrator])
    fmu.setReal([vr["q2"]], [2.0])
    fmu.exitInitializationMode()


def _steps(fmu, vr, t0, n, h):
    """n steps of h from t0 with a force that changes every step; the states after each"""
    out = []
    for k in range(n):
        t = t0 + k * h
        fmu.setReal([vr["tau1"]], [np.sin(3.0 * t)])
        fmu.doStep(t, h)
        out.append(fmu.getReal([vr[s] for s in STATES]))
    return np.array(out)


@pytest.mark.parametrize("integrator", [EXPLICIT, CVODE])
def test_restored_state_replays_bit_for_bit(fmu_path, tmp_path, integrator):
    """Save after 0.3 s of 7 ms steps (the integrator's proposal is then not the step size), run on;
    restore the state in the same instance, in a fresh one and, through the serialized bytes, in a
    fresh process: all three continue with exactly the bits of the first run."""
    a, vr, _ = _slave(fmu_path, tmp_path, "a")
    _start(a, vr, integrator)
    h = 0.007
    _steps(a, vr, 0.0, 43, h)
    saved = a.getFMUstate()
    serialized = bytes(a.serializeFMUstate(saved))
    t0 = 43 * h
    first = _steps(a, vr, t0, 40, h)

    a.setFMUstate(saved)
    again = _steps(a, vr, t0, 40, h)
    assert np.array_equal(first, again)

    b, _, _ = _slave(fmu_path, tmp_path, "b")
    _start(b, vr, EXPLICIT if integrator == CVODE else CVODE)   # the state brings the choice along
    b.setFMUstate(b.deSerializeFMUstate(serialized))
    assert np.array_equal(first, _steps(b, vr, t0, 40, h))

    script = textwrap.dedent(f"""
        import sys, numpy as np
        from test_integrators import _slave, _steps
        from pathlib import Path
        c, vr, _ = _slave(Path({str(fmu_path)!r}), Path({str(tmp_path)!r}), "c")
        c.setupExperiment(startTime=0.0)
        c.enterInitializationMode()
        c.exitInitializationMode()
        c.setFMUstate(c.deSerializeFMUstate(bytes.fromhex(sys.stdin.read())))
        np.save("replayed.npy", _steps(c, vr, {t0!r}, 40, {h!r}))
    """)
    # the child saves into a file of its own folder: np.save on a pipe depends on the pipe's buffering
    subprocess.run([sys.executable, "-c", script], input=serialized.hex().encode(), capture_output=True, check=True,
                   cwd=str(tmp_path), env=child_env())
    assert np.array_equal(first, np.load(tmp_path / "replayed.npy"))
    for fmu in (a, b):
        fmu.terminate()
        fmu.freeInstance()


def test_restart_without_the_carried_proposal_differs(fmu_path, tmp_path):
    """The carried proposal matters (else the replay test would prove little): a fresh instance set to
    the same states and time, without the saved FMU state, takes other steps and ends in other bits,
    though within the tolerance."""
    a, vr, _ = _slave(fmu_path, tmp_path, "a")
    _start(a, vr, EXPLICIT)
    h = 0.007
    _steps(a, vr, 0.0, 43, h)
    x = a.getReal([vr[s] for s in STATES])
    first = _steps(a, vr, 43 * h, 40, h)

    b, _, _ = _slave(fmu_path, tmp_path, "b")
    b.setupExperiment(startTime=43 * h)
    b.enterInitializationMode()
    b.setReal([vr[s] for s in STATES], x)
    b.exitInitializationMode()
    fresh = _steps(b, vr, 43 * h, 40, h)
    assert not np.array_equal(first, fresh)
    assert np.max(np.abs(first - fresh)) < 1e-9


# ---- stiffness ----


def _integrator_log(log):
    """(steps, rejected, rhs, jacobians, convergence failures) summed over the logged steps"""
    rows = re.findall(r": (\d+) steps \((\d+) rejected\), (\d+) right-hand sides, (\d+) Jacobians, (\d+) convergence",
                      log.text())
    return np.array(rows, dtype=int).sum(axis=0) if rows else None


def _stiff_run(fmu_path, tmp_path, integrator, name):
    fmu, vr, log = _slave(fmu_path, tmp_path, name)
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.setInteger([vr["integrator"]], [integrator])
    fmu.setReal([vr["fp"], vr["m1"], vr["qd1"]], [STIFF["fp"], STIFF["m1"], 1.0])
    fmu.exitInitializationMode()
    statuses = [fmu.fmi2DoStep(fmu.component, 0.01 * k, 0.01, 1) for k in range(20)]
    x = fmu.getReal([vr[s] for s in STATES])
    fmu.terminate()
    fmu.freeInstance()
    return statuses, np.array(x), log


def test_stiff_set_warns_once_and_cvode_takes_it(fmu_path, tmp_path):
    """fp = 1e5 on a 0.05 kg cart: eigenvalues near -2e6, so the explicit integrator's step is bound
    by stability. It warns once (fmi2Warning from that step, a message naming integrator = 2) and
    still completes every step; CVODE's BDF needs far fewer steps for the same 0.2 s, no warning,
    and both end in the same state."""
    statuses, x_explicit, log = _stiff_run(fmu_path, tmp_path, EXPLICIT, "explicit")
    assert set(statuses) <= {0, 1} and statuses.count(1) == 1, statuses   # fmi2OK, one fmi2Warning
    warnings = [m for status, _, m in log.messages if "stiff" in m and status == 1]
    assert len(warnings) == 1 and "integrator = 2 (cvode)" in warnings[0], log.text()
    explicit = _integrator_log(log)

    statuses, x_cvode, log = _stiff_run(fmu_path, tmp_path, CVODE, "cvode")
    assert statuses == [0] * 20 and "stiff" not in log.text()
    implicit = _integrator_log(log)
    assert implicit[0] * 20 < explicit[0], (implicit, explicit)   # steps
    assert implicit[2] * 5 < explicit[2], (implicit, explicit)    # right-hand sides
    assert np.max(np.abs(x_explicit - x_cvode)) < 1e-6


def test_cvode_newton_iteration_converges_with_the_analytic_jacobian(fmu_path, tmp_path):
    """CVODE's BDF solves each step's implicit equations by Newton iteration on the FMU's exact
    Jacobian (fmi2GetDirectionalDerivative's tangents). In the stiff set |h*lambda| is ~1e4, where a
    wrong Jacobian (a sign or a term off) makes Newton diverge: then the convergence failures pile
    up and the step collapses. With the right one, a handful of failures at most (at the restarts)
    and Jacobians are re-evaluated rarely."""
    _, _, log = _stiff_run(fmu_path, tmp_path, CVODE, "newton")
    steps, rejected, rhs, jacobians, failures = _integrator_log(log)
    assert failures <= 0.02 * steps, (steps, failures)
    assert jacobians <= 0.5 * steps, (steps, jacobians)


@pytest.mark.parametrize("value", [0, 3, -1, 2**31 - 1])
def test_out_of_range_integrator_is_refused(fmu_path, tmp_path, value):
    fmu, vr, log = _slave(fmu_path, tmp_path, "bad")
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.setInteger([vr["integrator"]], [value])
    with pytest.raises(FMICallException) as failure:
        fmu.exitInitializationMode()
    assert failure.value.status == 3
    assert f"parameter integrator = {value} is invalid" in log.text()
    assert "1 (explicit" in log.text() and "2 (cvode" in log.text()
    fmu.freeInstance()


def test_integrator_statistics_are_logged_only_when_asked(fmu_path, tmp_path):
    fmu, vr, log = _slave(fmu_path, tmp_path, "quiet")
    fmu.setDebugLogging(True, ["logStatusError"])
    _start(fmu, vr, EXPLICIT)
    fmu.doStep(0.0, 0.01)
    assert _integrator_log(log) is None
    fmu.setDebugLogging(True, ["logIntegrator"])
    fmu.doStep(0.01, 0.01)
    steps, rejected, rhs, jacobians, failures = _integrator_log(log)
    assert steps >= 1 and jacobians == 0 and failures == 0
    # first same as last: six new stages per step, none for the first (it was the last of the step before)
    assert rhs == 6 * (steps + rejected)
    # a new input changes the right-hand side: the first stage is evaluated anew
    log.clear()
    fmu.setReal([vr["tau1"]], [0.5])
    fmu.doStep(0.02, 0.01)
    steps, rejected, rhs, _, _ = _integrator_log(log)
    assert rhs == 6 * (steps + rejected) + 1
    fmu.freeInstance()


def test_a_normal_step_after_a_tiny_one(fmu_path, tmp_path, integrator=EXPLICIT):
    """Found by the fuzzer (traces of its step_sizes seed): a step of 1e-300 s left a step-size
    proposal that no later interval can resolve, and the next 10 ms step failed with "the step
    size fell to 1e-299". It must estimate afresh and land where a run without the tiny step does.
    (CVODE refuses the 1e-300 s step itself, with fmi2Error and its message "tstop = 1e-300 is
    behind current t = 0".)"""
    runs = []
    for name, tiny in (("with", True), ("without", False)):
        fmu, vr, log = _slave(fmu_path, tmp_path, name)
        _start(fmu, vr, integrator)
        t = 0.0
        if tiny:
            fmu.doStep(0.0, 1e-300)   # FMPy raises on fmi2Error
            t = 1e-300
        fmu.doStep(t, 0.01)
        runs.append(np.array(fmu.getReal([vr[s] for s in STATES])))
        assert "fell to" not in log.text()
        fmu.terminate()
        fmu.freeInstance()
    assert np.max(np.abs(runs[0] - runs[1])) < 1e-9
