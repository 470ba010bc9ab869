"""Derivatives and outputs of the FMU through the FMI 2.0 Model Exchange API (FMPy
FMU2Model) against SPEC's closed form, on the random points of test_mechanics.

Tolerances as in test_mechanics.py: |a - b| <= 1e-12 * (sum of the magnitudes of the
terms that make up the value), componentwise; for qdd = M^-1 (tau - C - f) the scale
is the first-order rounding bound |M^-1| (|r terms| + |M| |qdd|). The FMU evaluates
the same Newton-Euler code as the shim, so the FMI layer must add nothing but
bookkeeping: a wrong value reference, a stale cache, a parameter not applied or a
state order mix-up would all be O(1) of the scale.
"""

from __future__ import annotations

from ctypes import POINTER, c_double

import numpy as np
import pytest

import closed_form as cf
from fmi2_start import start_instance
from test_mechanics import assert_close, cartpole_id_scale, fd_scale, random_params

N_PARAMETER_SETS = 100
N_STATES_PER_SET = 10
STATE_NAMES = ("q1", "q2", "qd1", "qd2")


def _ptr(a: np.ndarray):
    return a.ctypes.data_as(POINTER(c_double))


@pytest.fixture(scope="module")
def state_order(model_description):
    """The FMU's continuous-state vector, as its model description declares it."""
    return [d.variable.derivative.name for d in model_description.derivatives]


def test_state_vector_is_q1_q2_qd1_qd2(model_description, state_order):
    assert model_description.numberOfContinuousStates == 4
    assert state_order == list(STATE_NAMES)
    # der(q) = qd: the derivative of each position is the matching velocity
    names = {d.variable.name for d in model_description.derivatives}
    assert names == {f"der({n})" for n in STATE_NAMES}


def initialize_me(fmu, vr, p: cf.Params, start_states=None):
    """Reset, set the (fixed) parameters in initialization mode, go to continuous-time mode."""
    values = dict(zip(cf.PARAMETER_NAMES, p.as_array()))
    values.update(zip(STATE_NAMES, start_states if start_states is not None else ()))
    start_instance(fmu, vr, values, reset=True)


def check_point(p, q, qd, tau, dx, outputs, where):
    qdd_ref = cf.forward_dynamics(p, q, qd, tau)
    # der(q) = qd exactly: a copy, no arithmetic
    assert dx[0] == qd[0] and dx[1] == qd[1], f"der(q) != qd at {where}"
    r_scale = np.abs(tau) + cartpole_id_scale(p, q, qd, np.zeros(2))
    assert_close(dx[2:], qdd_ref, fd_scale(cf.mass_matrix(p, q), r_scale, qdd_ref), f"der(qd) at {where}")
    E, tip_x, tip_y = outputs
    assert_close(E, cf.energy(p, q, qd), np.abs(cf.energy_terms(p, q, qd)).sum(), f"E at {where}")
    ref_x, ref_y = cf.tip(p, q)
    # tip_x = q1 + l sin q2: scale |q1| + l; tip_y = l cos q2: scale l (a rotation of [l, 0, 0])
    assert_close(tip_x, ref_x, abs(q[0]) + p.l, f"tip_x at {where}")
    assert_close(tip_y, ref_y, p.l, f"tip_y at {where}")


def test_derivatives_and_outputs_match_closed_form(make_instance, vr, state_order):
    fmu, log = make_instance("ME", name="derivatives")
    rng = np.random.default_rng(100)
    x = np.zeros(4)
    dx = np.zeros(4)
    out_vr = [vr["E"], vr["tip_x"], vr["tip_y"]]
    tau_vr = [vr["tau1"], vr["tau2"]]
    n_checked = 0
    for _ in range(N_PARAMETER_SETS):
        p = random_params(rng)
        initialize_me(fmu, vr, p)
        # the parameters really are those we set
        assert fmu.getReal([vr[k] for k in cf.PARAMETER_NAMES]) == list(p.as_array())
        for _ in range(N_STATES_PER_SET):
            q = np.array([rng.uniform(-10, 10), rng.uniform(-4 * np.pi, 4 * np.pi)])
            qd = rng.uniform(-20, 20, 2)
            tau = rng.uniform(-50, 50, 2)
            x[:] = [q[0], q[1], qd[0], qd[1]]
            fmu.setContinuousStates(_ptr(x), 4)
            fmu.setReal(tau_vr, list(tau))
            fmu.getDerivatives(_ptr(dx), 4)
            check_point(p, q, qd, tau, dx, fmu.getReal(out_vr), f"p={p}, x={x}, tau={tau}")
            n_checked += 1
    assert n_checked == N_PARAMETER_SETS * N_STATES_PER_SET
    assert not [m for m in log.messages if m[0] >= 1], log.text()  # no warning (1) or error (3) on the way


def test_states_and_inputs_set_by_value_reference(make_instance, vr):
    """Same points, but states set with fmi2SetReal in initialization mode and read back in
    initialization mode (fmi2GetDerivatives is allowed there), then in continuous time
    with setReal only for the inputs: derivatives follow every change (no stale cache)."""
    fmu, _ = make_instance("ME", name="by-reference")
    rng = np.random.default_rng(101)
    dx = np.zeros(4)
    for _ in range(20):
        p = random_params(rng)
        q = np.array([rng.uniform(-10, 10), rng.uniform(-4 * np.pi, 4 * np.pi)])
        qd = rng.uniform(-20, 20, 2)
        tau = rng.uniform(-50, 50, 2)
        fmu.reset()
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.setReal([vr[k] for k in cf.PARAMETER_NAMES], list(p.as_array()))
        fmu.setReal([vr[k] for k in STATE_NAMES], [q[0], q[1], qd[0], qd[1]])
        fmu.setReal([vr["tau1"], vr["tau2"]], list(tau))
        fmu.getDerivatives(_ptr(dx), 4)
        where = f"initialization mode, p={p}, q={q}, qd={qd}, tau={tau}"
        check_point(p, q, qd, tau, dx, fmu.getReal([vr["E"], vr["tip_x"], vr["tip_y"]]), where)
        # the derivative variables are also readable by value reference
        assert fmu.getReal([vr[f"der({n})"] for n in STATE_NAMES]) == list(dx)
        fmu.exitInitializationMode()
        fmu.newDiscreteStates()
        fmu.enterContinuousTimeMode()
        for _ in range(3):
            tau = rng.uniform(-50, 50, 2)
            fmu.setReal([vr["tau1"], vr["tau2"]], list(tau))
            fmu.getDerivatives(_ptr(dx), 4)
            check_point(p, q, qd, tau, dx, fmu.getReal([vr["E"], vr["tip_x"], vr["tip_y"]]),
                        f"continuous time, new tau={tau}")
            assert fmu.getReal([vr[n] for n in STATE_NAMES]) == [q[0], q[1], qd[0], qd[1]]


def test_default_parameters_and_start_values(make_instance, vr, model_description):
    """Without setting anything: the derivatives at the declared start state are those of the
    closed form at the declared defaults (read from the model description, not assumed)."""
    start = {v.name: float(v.start) for v in model_description.modelVariables if v.start is not None}
    p = cf.Params(**{k: start[k] for k in cf.PARAMETER_NAMES})
    assert p == cf.Params()  # SPEC's defaults: m1 1, m2 0.5, l 0.5, g 9.81, fp 0.1, fa 0.01
    assert [start[n] for n in STATE_NAMES] == [0.0, 0.1, 0.0, 0.0]
    fmu, _ = make_instance("ME", name="defaults")
    start_instance(fmu)
    dx = np.zeros(4)
    fmu.getDerivatives(_ptr(dx), 4)
    q, qd, tau = np.array([0.0, 0.1]), np.zeros(2), np.zeros(2)
    check_point(p, q, qd, tau, dx, fmu.getReal([vr["E"], vr["tip_x"], vr["tip_y"]]), "defaults")
    # physics, not just agreement: tilted toward +q1 from upright, the pole falls further
    # toward +q1 (qdd2 > 0) and the hinge reaction pushes the cart back (qdd1 < 0)
    assert dx[3] > 0 and dx[2] < 0


def test_reset_restores_defaults(make_instance, vr):
    """After fmi2Reset without setting parameters, the defaults apply again (nothing kept
    from the previous parameter set)."""
    fmu, _ = make_instance("ME", name="reset")
    dx_default, dx = np.zeros(4), np.zeros(4)
    x = np.array([0.2, 0.7, -1.0, 2.0])
    for run, p in enumerate([None, cf.Params(m1=3.0, m2=0.1, l=1.5, g=2.0, fp=1.0, fa=0.5), None]):
        start_instance(fmu, vr, None if p is None else dict(zip(cf.PARAMETER_NAMES, p.as_array())), reset=True)
        fmu.setContinuousStates(_ptr(x), 4)
        fmu.getDerivatives(_ptr(dx), 4)
        pp = p or cf.Params()
        check_point(pp, x[:2], x[2:], np.zeros(2), dx, fmu.getReal([vr["E"], vr["tip_x"], vr["tip_y"]]),
                    f"run {run}, p={pp}")
        if run == 0:
            dx_default[:] = dx
        if run == 2:
            assert np.array_equal(dx, dx_default)
