"""The CartPoleController FMU on its own, outside the loop (tests/test_cosim.py): refused inputs and
parameters, the LQR gain against scipy's, the force limit, the mode hysteresis, angle wrapping."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
import scipy.linalg
from fmpy.fmi1 import FMICallException

STEP = 0.01
U_MAX = 20.0
STATE = ("q1", "q2", "qd1", "qd2")


# ---- fixtures ---------------------------------------------------------------------------

class Controller:
    """A CartPoleController co-simulation instance with its log captured."""

    def __init__(self, fmu, log, vr):
        self.fmu, self.log, self.vr, self.t = fmu, log, vr, 0.0

    def set_state(self, x):
        self.fmu.setReal([self.vr[n] for n in STATE], [float(v) for v in x])

    def tau1(self) -> float:
        return self.fmu.getReal([self.vr["tau1"]])[0]

    def mode(self) -> int:
        return self.fmu.getInteger([self.vr["mode"]])[0]

    def outputs(self, x) -> tuple[int, float, float]:
        self.set_state(x)
        tau1, energy = self.fmu.getReal([self.vr["tau1"], self.vr["energy_error"]])
        return self.mode(), tau1, energy

    def step(self):
        self.fmu.doStep(self.t, STEP)
        self.t += STEP

    def commit(self, x):
        """Enter the mode that the hysteresis gives for x, and commit it with a step."""
        self.set_state(x)
        self.step()

    def gains(self) -> np.ndarray:
        return np.array(self.fmu.getReal([self.vr[f"K_{n}"] for n in STATE]))


@pytest.fixture
def make_controller(make_controller_instance, cvr):
    """make_controller(params, initialize=True) -> Controller, freed afterwards."""

    def make(params: dict | None = None, initialize: bool = True) -> Controller:
        fmu, log = make_controller_instance()
        for name, value in (params or {}).items():
            fmu.setReal([cvr[name]], [value])
        if initialize:
            fmu.setupExperiment(startTime=0.0)
            fmu.enterInitializationMode()
            fmu.exitInitializationMode()
        return Controller(fmu, log, cvr)

    return make


# ---- the controller FMU on its own --------------------------------------------------------------

@pytest.mark.parametrize("name, value", [("q2", math.nan), ("qd1", math.inf), ("q1", -math.inf), ("qd2", math.nan)])
def test_controller_refuses_non_finite_inputs(make_controller, cvr, name, value):
    c = make_controller()
    with pytest.raises(FMICallException) as refused:
        c.fmu.setReal([cvr[name]], [value])
    assert refused.value.status == 3          # fmi2Error
    assert re.search(rf"\b{name} = {'nan' if math.isnan(value) else '-?inf'} refused", c.log.text()), c.log.text()
    c.set_state([0.0, 0.1, 0.0, 0.0])         # the instance still answers afterwards
    assert math.isfinite(c.tau1())


@pytest.mark.parametrize("name, value, shown", [
    ("u_max", 0.0, "u_max = 0"),
    ("u_max", -5.0, "u_max = -5"),
    ("R_tau1", 0.0, "R_tau1 = 0"),
    ("m1", math.nan, "m1 = nan"),
    ("theta_release", 0.2, "theta_release = 0.2"),   # below theta_catch = 0.3
])
def test_controller_refuses_bad_parameters(make_controller, name, value, shown):
    c = make_controller({name: value}, initialize=False)
    c.fmu.setupExperiment(startTime=0.0)
    c.fmu.enterInitializationMode()
    with pytest.raises(FMICallException) as refused:
        c.fmu.exitInitializationMode()
    assert refused.value.function == "fmi2ExitInitializationMode" and refused.value.status == 3
    assert shown in c.log.text(), c.log.text()


def linearization(m1, m2, l, g, fp, fa):
    """A, B of the cart-pole about upright rest, derived from docs/model.md:
    M(q) qdd + C(q, qd) + f(qd) = tau, tau = (tau1, 0). At q2 = 0, qd = 0:
    M0 = [[m1+m2, m2 l], [m2 l, m2 l^2]]; C linearizes to (0, -m2 g l q2) (the qd2^2
    term is second order); f = (fp qd1, fa qd2); so qdd = M0^-1 ((tau1, 0) - f + (0, m2 g l q2))."""
    M0 = np.array([[m1 + m2, m2 * l], [m2 * l, m2 * l * l]])
    Mi = np.linalg.inv(M0)
    stiffness = np.array([[0.0, 0.0], [0.0, m2 * g * l]])       # d(-C)/dq
    damping = -np.diag([fp, fa])                                 # d(-f)/dqd
    A = np.zeros((4, 4))
    A[0:2, 2:4] = np.eye(2)
    A[2:4, 0:2] = Mi @ stiffness
    A[2:4, 2:4] = Mi @ damping
    B = np.zeros((4, 1))
    B[2:4, 0] = Mi[:, 0]
    return A, B


def forward_dynamics(x, tau1, m1, m2, l, g, fp, fa):
    """The nonlinear model of docs/model.md, closed form."""
    q2, qd1, qd2 = x[1], x[2], x[3]
    M = np.array([[m1 + m2, m2 * l * math.cos(q2)], [m2 * l * math.cos(q2), m2 * l * l]])
    C = np.array([-m2 * l * math.sin(q2) * qd2 ** 2, -m2 * g * l * math.sin(q2)])
    f = np.array([fp * qd1, fa * qd2])
    qdd = np.linalg.solve(M, np.array([tau1, 0.0]) - f - C)
    return np.array([qd1, qd2, qdd[0], qdd[1]])


def lqr_gain(A, B, Q, R):
    P = scipy.linalg.solve_continuous_are(A, B, Q, np.array([[R]]))
    return (B.T @ P / R).ravel()


def lqr_parameter_sets():
    rng = np.random.default_rng(7)
    sets = [dict(m1=1.0, m2=0.5, l=0.5, g=9.81, fp=0.1, fa=0.01)]
    for k in range(6):
        p = dict(m1=rng.uniform(0.2, 3), m2=rng.uniform(0.1, 1), l=rng.uniform(0.3, 1), g=rng.uniform(3, 15),
                 fp=rng.uniform(0, 0.3), fa=rng.uniform(0, 0.03))
        if k >= 3:   # other weights too
            p.update(Q_q1=rng.uniform(0.1, 20), Q_q2=rng.uniform(0.1, 50), Q_qd1=rng.uniform(0, 5),
                     Q_qd2=rng.uniform(0, 5), R_tau1=rng.uniform(0.01, 2))
        sets.append(p)
    return sets


@pytest.mark.parametrize("params", lqr_parameter_sets(), ids=lambda p: "m1=%.3g,m2=%.3g,l=%.3g" % (
    p["m1"], p["m2"], p["l"]))
def test_controller_lqr_gain_matches_scipy(make_controller, params):
    physical = {k: params[k] for k in ("m1", "m2", "l", "g", "fp", "fa")}
    A, B = linearization(**physical)
    # the derivation, checked against the nonlinear model by central differences
    eps = 1e-6
    for j in range(4):
        e = np.zeros(4)
        e[j] = eps
        column = (forward_dynamics(e, 0.0, **physical) - forward_dynamics(-e, 0.0, **physical)) / (2 * eps)
        assert np.allclose(A[:, j], column, rtol=1e-6, atol=1e-8)
    column = (forward_dynamics(np.zeros(4), eps, **physical) - forward_dynamics(np.zeros(4), -eps, **physical)) / (2 * eps)
    assert np.allclose(B[:, 0], column, rtol=1e-6, atol=1e-8)

    Q = np.diag([params.get("Q_q1", 1.0), params.get("Q_q2", 10.0), params.get("Q_qd1", 1.0),
                 params.get("Q_qd2", 1.0)])
    R = params.get("R_tau1", 0.1)
    expected = lqr_gain(A, B, Q, R)
    c = make_controller(params)
    K = c.gains()
    assert np.allclose(K, expected, rtol=1e-8, atol=0), f"FMU K = {K}, scipy K = {expected}"
    assert np.all(np.linalg.eigvals(A - B @ K[None, :]).real < 0)
    # and balance uses it: tau1 = -K x near upright
    c.commit([0.0, 0.0, 0.0, 0.0])
    x = np.array([0.01, -0.02, 0.03, 0.05])
    mode, tau1, _ = c.outputs(x)
    assert mode == 1 and tau1 == pytest.approx(-K @ x, rel=1e-12, abs=1e-12)


@pytest.mark.parametrize("u_max", [20.0, 3.0])
def test_controller_force_within_u_max_for_random_inputs(make_controller, u_max):
    """Random states, ordinary ones and huge ones (up to 1e150, where no intermediate
    product of the control law overflows), in both modes."""
    c = make_controller({"u_max": u_max})
    rng = np.random.default_rng(3)
    hit, modes = 0.0, set()
    for i in range(3000):
        x = 10.0 ** rng.uniform(-3, 150, 4) * rng.choice([-1.0, 1.0], 4)
        x[rng.random(4) < 0.3] = 0.0
        if i % 3 == 0:
            x = rng.normal(0, [1, 3, 2, 5])   # ordinary states as well
        if i % 10 == 0:
            x[1] = rng.normal(0, 0.1)         # near upright: balance
        c.set_state(x)
        tau1 = c.tau1()
        assert math.isfinite(tau1) and abs(tau1) <= u_max, f"x = {x}: tau1 = {tau1}"
        hit = max(hit, abs(tau1))
        modes.add(c.mode())
        if i % 5 == 0:
            c.step()
    assert hit == u_max        # the limit is reached, so it is really the limit that holds
    assert modes == {0, 1}


OVERFLOW_REASON = ("controller: for finite inputs whose intermediate products overflow, the FMU refuses with "
                   "fmi2Error from fmi2GetReal ('the control law is not finite for ...') and enters the error "
                   "state, instead of a force within +-u_max: K x = inf - inf in balance when q1 = 1.8e308, "
                   "qd1 = -1.8e308; the energy 0.5 m2 l^2 qd2^2 overflows for |qd2| > ~1e154 (then even the "
                   "balance force, which is finite, is refused because energy_error is inf)")


# regression (OVERFLOW_REASON, fixed: the controller saturates its measured inputs at 1e6)
@pytest.mark.parametrize("x", [(1.7976931348623157e308, 0.0, -1.7976931348623157e308, 0.0),
                               (0.0, 0.1, 0.0, 1e200), (0.0, 3.0, 0.0, 1e160)],
                         ids=["balance-inf-minus-inf", "balance-energy-overflow", "swing-up-energy-overflow"])
def test_controller_force_within_u_max_at_overflowing_inputs(make_controller, x):
    c = make_controller()
    c.set_state(x)
    tau1 = c.tau1()
    assert math.isfinite(tau1) and abs(tau1) <= U_MAX, f"x = {x}: tau1 = {tau1}"


SWING, BALANCE = [0.0, math.pi, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0]


def test_mode_hysteresis(make_controller):
    c = make_controller()   # theta_catch = 0.3, theta_release = 0.8
    c.commit(SWING)
    assert c.mode() == 0
    assert c.outputs([0.0, 0.31, 0.0, 0.0])[0] == 0        # just outside catch: still swing-up
    assert c.outputs([0.0, 0.5, 0.0, 0.0])[0] == 0         # between catch and release: stays
    assert c.outputs([0.0, -0.29, 0.0, 0.0])[0] == 1       # just inside catch: balance
    c.commit([0.0, 0.29, 0.0, 0.0])
    assert c.outputs([0.0, 0.5, 0.0, 0.0])[0] == 1         # between: stays balance
    assert c.outputs([0.0, 0.79, 0.0, 0.0])[0] == 1
    c.commit([0.0, -0.79, 0.0, 0.0])
    assert c.mode() == 1
    assert c.outputs([0.0, 0.81, 0.0, 0.0])[0] == 0        # beyond release: swing-up again
    assert c.outputs([0.0, -0.81, 0.0, 0.0])[0] == 0
    c.commit([0.0, 0.81, 0.0, 0.0])
    assert c.outputs([0.0, 0.5, 0.0, 0.0])[0] == 0         # and stays there in between


def test_mode_is_committed_only_by_a_step(make_controller):
    c = make_controller()
    c.commit(SWING)
    assert c.outputs([0.0, 0.1, 0.0, 0.0])[0] == 1          # would catch ...
    assert c.outputs([0.0, 0.5, 0.0, 0.0])[0] == 0          # ... but without a step nothing was committed


@pytest.mark.parametrize("committed", ["swing-up", "balance"])
@pytest.mark.parametrize("angle", [-0.1, 0.1, -2.0, 2.5, 0.29, -0.29])
def test_wrap_at_both_signs(make_controller, committed, angle):
    """q2 and q2 +- 2 pi (and +- 4 pi) are the same pendulum position."""
    answers = []
    for turns in (0, 1, -1, 2, -2):
        c = make_controller()
        c.commit(SWING if committed == "swing-up" else BALANCE)
        answers.append(c.outputs([0.1, angle + 2 * math.pi * turns, -0.2, 0.7]))
    mode0, tau0, energy0 = answers[0]
    for mode, tau, energy in answers[1:]:
        assert mode == mode0
        assert tau == pytest.approx(tau0, abs=1e-9)
        assert energy == pytest.approx(energy0, abs=1e-12)
    if abs(angle) < 0.3:
        assert mode0 == 1


def test_wrap_2pi_minus_small_is_minus_small(make_controller):
    c = make_controller()
    c.commit(BALANCE)
    near = c.outputs([0.0, 2 * math.pi - 0.1, 0.0, 0.0])
    direct = c.outputs([0.0, -0.1, 0.0, 0.0])
    K = c.gains()
    assert near[0] == direct[0] == 1
    assert near[1] == pytest.approx(direct[1], abs=1e-9)
    assert direct[1] == pytest.approx(-K[1] * -0.1, rel=1e-12)    # tau1 = -K_q2 wrap(q2)
