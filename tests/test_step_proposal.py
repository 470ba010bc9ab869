"""The explicit integrator chooses its first step size once: a continued run and a run restored
from an FMU state go on with the step-size proposal they carry (fmu_src/framework/ode.h,
OdeCarry), and never select a starting step again.

A replay test cannot see a proposal dropped at every fmi2DoStep (both runs drop it alike and stay
bit-identical); the work of each step can. Choosing a starting step (Hairer's estimate of the
second derivative) costs one right-hand side besides the first stage, so a step of the explicit
integrator (log category logIntegrator) costs
- 6 per attempted step + 2 when it selects the starting step (the first step of an instance),
- 6 per attempted step + 1 when only its first stage is new (an input was set, a state restored),
- 6 per attempted step when the last stage of the step before serves as the first (first same
  as last).
And a run cut into communication steps takes at most one step per communication point more than
one step over the whole interval (the step shortened to land on t1 leaves the proposal intact),
where a fresh start at every point would grow from the small starting step each time.
"""

from __future__ import annotations

import re

import numpy as np

STATES = ["q1", "q2", "qd1", "qd2"]
H = 0.01
# the communication points as a master that adds H each time reaches them, the FMU's own time
# after each step (a master's k * H can differ from it in the last bit; then fmi2DoStep's
# currentCommunicationPoint resets the time and the first stage is evaluated anew)
T = np.cumsum([0.0] + [H] * 200)


def _counts(log):
    """(steps, rejected, right-hand sides) of the one fmi2DoStep logged since the log was cleared"""
    rows = re.findall(r"explicit: (\d+) steps \((\d+) rejected\), (\d+) right-hand sides", log.text())
    assert len(rows) == 1, log.text()
    return tuple(int(v) for v in rows[0])


def _start(make_instance, vr, name, t0=0.0, x=None):
    fmu, log = make_instance("CS", name=name)
    fmu.setDebugLogging(True, ["logIntegrator"])
    fmu.setupExperiment(startTime=t0)
    fmu.enterInitializationMode()
    fmu.setReal([vr["q2"]], [2.0])   # a large swing: the step size changes along the way
    if x is not None:
        fmu.setReal([vr[s] for s in STATES], list(x))
    fmu.exitInitializationMode()
    return fmu, log


def _step(fmu, log, t, tau=None, vr=None):
    """one fmi2DoStep of H from t (setting tau1 first when given): its (steps, rejected, rhs)"""
    if tau is not None:
        fmu.setReal([vr["tau1"]], [tau])
    log.clear()
    fmu.doStep(t, H)
    return _counts(log)


def test_a_continued_run_selects_its_starting_step_once(make_instance, vr):
    fmu, log = _start(make_instance, vr, "continued")
    steps, rejected, rhs = _step(fmu, log, 0.0)
    assert rhs == 6 * (steps + rejected) + 2   # the first stage and the starting step's estimate
    for k in range(1, 40):
        steps, rejected, rhs = _step(fmu, log, T[k])
        assert rhs == 6 * (steps + rejected), (k, steps, rejected, rhs)
    for k in range(40, 80):   # a new input every step: the first stage is new, nothing else
        steps, rejected, rhs = _step(fmu, log, T[k], tau=np.sin(3.0 * T[k]), vr=vr)
        assert rhs == 6 * (steps + rejected) + 1, (k, steps, rejected, rhs)


def test_a_run_cut_into_communication_steps_keeps_its_step_size(make_instance, vr):
    """100 steps of 10 ms take at most 100 steps more than one step of 1 s (at the default rtol
    1e-12 the integrator's steps are ~3 ms, its starting step ~1 ms)."""
    whole, log = _start(make_instance, vr, "whole")
    log.clear()
    whole.doStep(0.0, T[100])
    one_call = _counts(log)[0]
    cut, log = _start(make_instance, vr, "cut")
    total = sum(_step(cut, log, T[k])[0] for k in range(100))
    assert one_call < total <= one_call + 100, (one_call, total)
    np.testing.assert_allclose(cut.getReal([vr[s] for s in STATES]), whole.getReal([vr[s] for s in STATES]),
                               rtol=0, atol=1e-9)


def test_a_restored_run_goes_on_with_the_carried_proposal(make_instance, vr):
    """Restored from an FMU state (the same instance and a fresh one, through the serialized
    bytes): the first step after it costs 6 per step + 1, no starting-step selection, and every
    step repeats the steps of the run that saved it. A fresh instance given the same states and
    time (no FMU state) must select a starting step: + 2, the count that tells the two apart."""
    fmu, log = _start(make_instance, vr, "saver")
    for k in range(30):
        _step(fmu, log, T[k])
    x = fmu.getReal([vr[s] for s in STATES])
    saved = fmu.getFMUstate()
    serialized = bytes(fmu.serializeFMUstate(saved))
    first = [_step(fmu, log, T[k]) for k in range(30, 40)]

    fmu.setFMUstate(saved)
    again = [_step(fmu, log, T[k]) for k in range(30, 40)]
    other, other_log = _start(make_instance, vr, "restored")
    other.setFMUstate(other.deSerializeFMUstate(serialized))
    elsewhere = [_step(other, other_log, T[k]) for k in range(30, 40)]
    for run in (again, elsewhere):
        steps, rejected, rhs = run[0]
        assert rhs == 6 * (steps + rejected) + 1, run[0]
        assert [c[:2] for c in run] == [c[:2] for c in first], (run, first)
        assert [c[2] for c in run[1:]] == [c[2] for c in first[1:]], (run, first)

    fresh, fresh_log = _start(make_instance, vr, "fresh", t0=T[30], x=x)
    steps, rejected, rhs = _step(fresh, fresh_log, T[30])
    assert rhs == 6 * (steps + rejected) + 2, (steps, rejected, rhs)
