"""The double inverted pendulum's controller and closed loop: CartDoublePoleController
(its LQR gain against scipy's on a linearization derived here by hand, its refusals, its
force law) and dist/CartDoublePoleLoop.ssp (CartDoublePole + CartDoublePoleController) on
the FMPy master of examples/cosim.py (Gauss-Seidel and Jacobi coupling), libcosim and Ecos,
against the balance requirement: from q2 = 0.15, q3 = -0.1 rad with a 10 ms zero-order hold,
both angles within 0.01 rad from 5 s on, the cart within 0.2 m, |tau1| <= 17 N; and
examples/double.py."""

from __future__ import annotations

import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import scipy.integrate
import scipy.linalg
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException

import double_pole_reference as ref
from conftest import DIST, value_references

import cosim  # examples/cosim.py
from cartpole_fmu import ssp as sspmod
from cartpole_fmu.loops import DOUBLE_POLE_LOOP
from cosim_support import declare_loop

ROOT = Path(__file__).resolve().parents[1]

PLANT_FMU = DIST / "CartDoublePole.fmu"
CONTROLLER_FMU = DIST / "CartDoublePoleController.fmu"
STEP = 0.01
STATE = ("q1", "q2", "q3", "qd1", "qd2", "qd3")
PHYSICAL = ("m1", "m2", "m3", "m_rod2", "m_rod3", "l2", "l3", "g", "fp", "fa2", "fa3")
DEFAULTS = dict(m1=1.0, m2=0.1, m3=0.1, m_rod2=0.2, m_rod3=0.2, l2=0.5, l3=0.5, g=9.81, fp=0.1, fa2=0.005,
                fa3=0.005)
WEIGHTS = dict(Q_q1=300.0, Q_q2=100.0, Q_q3=100.0, Q_qd1=1.0, Q_qd2=1.0, Q_qd3=1.0, R_tau1=0.5)
START = (0.0, 0.15, -0.1, 0.0, 0.0, 0.0)      # the SSP's initial state
# the requirement
SETTLE_TIME, SETTLE_ANGLE, CART_LIMIT, FORCE_LIMIT = 5.0, 0.01, 0.2, 17.0


# ---- the model, by hand (independent of the C) ------------------------------------------------

def pole_sums(p: dict) -> tuple[float, float, float, float, float]:
    """Each pole a uniform rod with a point mass at its end. Returns the total mass mt; the
    first moment a and inertia b about the first hinge of the first pole with the second
    pole's whole mass at its end; the second pole's first moment s3 and inertia J3 about
    its own hinge."""
    mp3 = p["m3"] + p["m_rod3"]
    mt = p["m1"] + p["m2"] + p["m_rod2"] + mp3
    a = (p["m2"] + p["m_rod2"] / 2) * p["l2"] + mp3 * p["l2"]
    b = (p["m2"] + p["m_rod2"] / 3) * p["l2"] ** 2 + mp3 * p["l2"] ** 2
    s3 = (p["m3"] + p["m_rod3"] / 2) * p["l3"]
    J3 = (p["m3"] + p["m_rod3"] / 3) * p["l3"] ** 2
    return mt, a, b, s3, J3


def forward_dynamics(x, tau, p: dict) -> np.ndarray:
    """x' for x = (q1, q2, q3, qd1, qd2, qd3), from the Lagrangian of the two poles written by
    hand in tests/double_pole_reference.py (never from the C)."""
    qdd = ref.forward_dynamics(ref.Params(**{k: p[k] for k in PHYSICAL}), x[:3], x[3:], tau)
    return np.concatenate([x[3:], qdd])


def linearization(p: dict) -> tuple[np.ndarray, np.ndarray]:
    """A, B (tau1) about upright rest, by hand in the relative coordinates: at q = 0 the mass
    matrix of q = (q1, q2, q3) is T'M0T with phi = q2 + q3 (T = [[1,0,0],[0,1,0],[0,1,1]]),
        M = [[mt, a + s3, s3], [a + s3, b + 2 l2 s3 + J3, l2 s3 + J3], [s3, l2 s3 + J3, J3]],
    gravity pushes with g [[0, 0, 0], [0, a + s3, s3], [0, s3, s3]] q, friction -diag(fp, fa2, fa3) qd."""
    mt, a, b, s3, J3 = pole_sums(p)
    c, g = p["l2"] * s3, p["g"]
    M = np.array([[mt, a + s3, s3], [a + s3, b + 2 * c + J3, c + J3], [s3, c + J3, J3]])
    stiffness = g * np.array([[0, 0, 0], [0, a + s3, s3], [0, s3, s3]])
    friction = np.diag([p["fp"], p["fa2"], p["fa3"]])
    Mi = np.linalg.inv(M)
    A = np.zeros((6, 6))
    A[:3, 3:] = np.eye(3)
    A[3:, :3] = Mi @ stiffness
    A[3:, 3:] = -Mi @ friction
    B = np.zeros((6, 1))
    B[3:, 0] = Mi[:, 0]
    return A, B


def lqr_gain(A, B, weights: dict) -> np.ndarray:
    Q = np.diag([weights[f"Q_{n}"] for n in STATE])
    R = weights["R_tau1"]
    P = scipy.linalg.solve_continuous_are(A, B, Q, np.array([[R]]))
    return (B.T @ P / R).ravel()


def reference_loop(K: np.ndarray, p: dict, x0, stop_time: float, delay: bool, u_max: float = 20.0):
    """The sampled loop on the hand-written model: tau1 = clamp(-K x_k) held over each 10 ms
    step (with delay: the force for x_{k-1}, Jacobi coupling), integrated by scipy's DOP853."""
    x = np.array(x0, dtype=float)
    states, forces = [x.copy()], []
    previous = float(np.clip(-K @ x, -u_max, u_max))
    for _ in range(int(round(stop_time / STEP))):
        now = float(np.clip(-K @ x, -u_max, u_max))
        u = previous if delay else now
        solution = scipy.integrate.solve_ivp(lambda t, y: forward_dynamics(y, (u, 0.0, 0.0), p), (0.0, STEP), x,
                                             method="DOP853", rtol=1e-12, atol=1e-13)
        x = solution.y[:, -1]
        states.append(x.copy())
        forces.append(u)
        previous = now
    return np.array(states), np.array(forces)


def random_plants(n: int, seed: int) -> list[dict]:
    """Random plants, zero point or rod masses among them, some with other weights."""
    rng = np.random.default_rng(seed)
    plants = []
    for k in range(n):
        p = dict(m1=rng.uniform(0.2, 3), m2=rng.uniform(0, 0.5), m3=rng.uniform(0, 0.5), m_rod2=rng.uniform(0, 0.5),
                 m_rod3=rng.uniform(0, 0.5), l2=rng.uniform(0.2, 1.2), l3=rng.uniform(0.2, 1.2),
                 g=rng.uniform(3, 15), fp=rng.uniform(0, 0.3), fa2=rng.uniform(0, 0.02), fa3=rng.uniform(0, 0.02))
        p[("m2", "m_rod2", "m3", "m_rod3")[k % 4]] = 0.0
        if k % 2:
            p.update({f"Q_{n}": rng.uniform(0, 200) for n in STATE}, R_tau1=rng.uniform(0.05, 5))
        plants.append(p)
    return plants


# ---- fixtures ---------------------------------------------------------------------------------

# dist/CartDoublePoleLoop.ssp (packed afresh from dist/*.fmu and fmu_src/loops/CartDoublePoleLoop.ssd),
# one FMPy master for the session, and the SSP's loop, 10 s of 10 ms steps, on every engine
declare_loop(globals(), DOUBLE_POLE_LOOP, DIST, ("double_pole_path", "double_pole_controller_path"),
             ssp="double_ssp", master="double_master", runs="runs", stop_time=10.0, step=STEP)


@pytest.fixture
def make_controller(make_double_pole_controller, dcvr):
    """make_controller(params, initialize=True) -> (fmu, log), a CartDoublePoleController
    Co-Simulation instance, freed afterwards."""

    def make(params: dict | None = None, initialize: bool = True):
        fmu, log = make_double_pole_controller()
        for name, value in (params or {}).items():
            fmu.setReal([dcvr[name]], [value])
        if initialize:
            fmu.setupExperiment(startTime=0.0)
            fmu.enterInitializationMode()
            fmu.exitInitializationMode()
        return fmu, log

    return make


def gains(fmu, dcvr) -> np.ndarray:
    return np.array(fmu.getReal([dcvr[f"K_{n}"] for n in STATE]))


def force(fmu, dcvr, x) -> tuple[float, float, float]:
    fmu.setReal([dcvr[n] for n in STATE], [float(v) for v in x])
    return tuple(fmu.getReal([dcvr["tau1"], dcvr["tau2"], dcvr["tau3"]]))


# ---- the linearization and the gain -----------------------------------------------------------

@pytest.mark.parametrize("p", [DEFAULTS, *random_plants(6, seed=3)], ids=lambda p: "m1=%.3g,l2=%.3g,l3=%.3g" % (
    p["m1"], p["l2"], p["l3"]))
def test_hand_linearization_is_the_lagrangians(p):
    """The hand-derived A, B against central differences of the nonlinear Lagrangian model."""
    physical = {k: p[k] for k in PHYSICAL}
    A, B = linearization(physical)
    eps = 1e-6
    for j in range(6):
        e = np.zeros(6)
        e[j] = eps
        column = (forward_dynamics(e, (0, 0, 0), physical) - forward_dynamics(-e, (0, 0, 0), physical)) / (2 * eps)
        assert np.allclose(A[:, j], column, rtol=1e-7, atol=1e-7), j
    column = (forward_dynamics(np.zeros(6), (eps, 0, 0), physical)
              - forward_dynamics(np.zeros(6), (-eps, 0, 0), physical)) / (2 * eps)
    assert np.allclose(B[:, 0], column, rtol=1e-7, atol=1e-7)


@pytest.mark.parametrize("p", [DEFAULTS, *random_plants(4, seed=5)], ids=lambda p: "m1=%.3g,l2=%.3g,l3=%.3g" % (
    p["m1"], p["l2"], p["l3"]))
def test_hand_linearization_is_the_plant_fmus(p, tmp_path):
    """... and against the plant FMU's exact directional derivatives (Newton-Euler, forward
    mode) at upright rest: the controller designs on the plant it is connected to."""
    from conftest import instantiate
    md = read_model_description(str(PLANT_FMU))
    vr = value_references(md)
    fmu, _ = instantiate("ME", md, extract(str(PLANT_FMU), str(tmp_path)))
    try:
        fmu.setReal([vr[k] for k in PHYSICAL] + [vr[f"{n}_start"] for n in STATE],
                    [p[k] for k in PHYSICAL] + [0.0] * 6)
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        derivatives = [vr[f"der({n})"] for n in STATE]
        A = np.array([fmu.getDirectionalDerivative(derivatives, [vr[n]], [1.0]) for n in STATE]).T
        B = np.array(fmu.getDirectionalDerivative(derivatives, [vr["tau1"]], [1.0]))
    finally:
        fmu.freeInstance()
    A_hand, B_hand = linearization({k: p[k] for k in PHYSICAL})
    scale = np.max(np.abs(A_hand))
    assert np.max(np.abs(A - A_hand)) <= 1e-12 * scale and np.max(np.abs(B - B_hand[:, 0])) <= 1e-12 * scale


@pytest.mark.parametrize("p", [{**DEFAULTS, **WEIGHTS}, *random_plants(8, seed=11)],
                         ids=lambda p: "m1=%.3g,l2=%.3g,l3=%.3g" % (p["m1"], p["l2"], p["l3"]))
def test_controller_gain_is_scipys_lqr(make_controller, dcvr, p):
    """K_* of the FMU (its Riccati solver in C, on its own linearization) against scipy's
    solve_continuous_are on the hand-derived linearization, defaults and random plants and
    weights, zero point or rod masses included; and the force is -K x."""
    A, B = linearization({k: p[k] for k in PHYSICAL})
    expected = lqr_gain(A, B, {**WEIGHTS, **p})
    fmu, _ = make_controller(p)
    K = gains(fmu, dcvr)
    assert np.max(np.abs(K - expected)) <= 1e-8 * np.max(np.abs(expected)), f"FMU K = {K}, scipy K = {expected}"
    assert np.all(np.linalg.eigvals(A - B @ K[None, :]).real < 0)
    x = np.array([0.01, -0.002, 0.003, 0.02, -0.01, 0.015])
    tau1, tau2, tau3 = force(fmu, dcvr, x)
    assert tau1 == pytest.approx(float(np.clip(-K @ x, -20, 20)), rel=1e-12, abs=1e-12)
    assert tau2 == 0.0 and tau3 == 0.0


def test_default_gain_as_python_control_designs_it(make_controller, dcvr):
    """The default K also by python-control's lqr (another solver of the same equation)."""
    import control
    A, B = linearization(DEFAULTS)
    K_control, _, _ = control.lqr(A, B, np.diag([WEIGHTS[f"Q_{n}"] for n in STATE]), WEIGHTS["R_tau1"])
    fmu, _ = make_controller()
    assert np.allclose(gains(fmu, dcvr), np.ravel(K_control), rtol=1e-8, atol=0)


def test_fmi3_controller_computes_the_same(make_controller, dcvr, tmp_path):
    """dist/fmi3/CartDoublePoleController.fmu: the same gain and force, bit for bit."""
    from fmpy.fmi3 import FMU3Slave
    path = DIST / "fmi3" / "CartDoublePoleController.fmu"
    md3 = read_model_description(str(path))
    vr3 = value_references(md3)
    fmu3 = FMU3Slave(guid=md3.guid, unzipDirectory=extract(str(path), str(tmp_path)),
                     modelIdentifier="CartDoublePoleController", instanceName="c3")
    fmu3.instantiate()
    try:
        fmu3.enterInitializationMode(startTime=0.0)
        fmu3.exitInitializationMode()
        x = [0.05, 0.1, -0.08, 0.2, -0.3, 0.4]
        fmu3.setFloat64([vr3[n] for n in STATE], x)
        K3 = fmu3.getFloat64([vr3[f"K_{n}"] for n in STATE])
        tau3 = fmu3.getFloat64([vr3["tau1"]])[0]
        fmu2, _ = make_controller()
        assert list(gains(fmu2, dcvr)) == list(K3)
        assert force(fmu2, dcvr, x)[0] == tau3
    finally:
        fmu3.terminate()
        fmu3.freeInstance()


# ---- the force law ----------------------------------------------------------------------------

@pytest.mark.parametrize("u_max", [20.0, 3.0])
def test_force_within_u_max_for_random_and_huge_inputs(make_controller, dcvr, u_max):
    fmu, _ = make_controller({"u_max": u_max})
    K = gains(fmu, dcvr)
    rng = np.random.default_rng(2)
    saturated = 0
    for _ in range(300):
        x = rng.normal(scale=[1, 2, 2, 2, 5, 5])
        x[1:3] = (x[1:3] + np.pi) % (2 * np.pi) - np.pi     # wrapped, so that -K x is the law
        tau1, tau2, tau3 = force(fmu, dcvr, x)
        assert tau1 == pytest.approx(float(np.clip(-K @ x, -u_max, u_max)), rel=1e-12, abs=1e-12)
        assert (tau2, tau3) == (0.0, 0.0)
        saturated += abs(tau1) == u_max
    assert 0 < saturated < 300
    big = 1.7976931348623157e308
    for x in [(big, 0, 0, -big, 0, 0), (0, big, -big, 0, big, -big), (-big,) * 6]:
        tau1 = force(fmu, dcvr, x)[0]
        assert math.isfinite(tau1) and abs(tau1) <= u_max


def test_angles_are_wrapped(make_controller, dcvr):
    """A pole a whole turn further is the same pole: q2, q3 and q2 +- 2 pi, q3 -+ 2 pi give one force."""
    fmu, _ = make_controller()
    x = np.array([0.02, 0.03, -0.04, 0.0, 0.1, -0.1])
    tau = force(fmu, dcvr, x)[0]
    for turn in ([0, 2 * np.pi, 0, 0, 0, 0], [0, 0, -2 * np.pi, 0, 0, 0], [0, -4 * np.pi, 2 * np.pi, 0, 0, 0]):
        assert force(fmu, dcvr, x + np.array(turn))[0] == pytest.approx(tau, rel=1e-12, abs=1e-9)


# ---- refused input ----------------------------------------------------------------------------

BAD_PARAMETERS = [
    *[(name, value, f"{name} = {shown}") for name in ("m1", "l2", "l3") for value, shown in
      [(0.0, "0"), (-1.0, "-1"), (math.nan, "nan"), (math.inf, "inf")]],
    *[(name, value, f"{name} = {shown}") for name in ("m2", "m3", "m_rod2", "m_rod3", "fp", "fa2", "fa3")
      for value, shown in [(-0.1, "-0.1"), (math.nan, "nan"), (-math.inf, "-inf")]],
    ("g", math.nan, "g = nan"), ("g", math.inf, "g = inf"),
    *[(f"Q_{n}", value, f"Q_{n} = {shown}") for n in STATE for value, shown in [(-1.0, "-1"), (math.nan, "nan")]],
    ("R_tau1", 0.0, "R_tau1 = 0"), ("R_tau1", -1.0, "R_tau1 = -1"), ("R_tau1", math.inf, "R_tau1 = inf"),
    ("u_max", 0.0, "u_max = 0"), ("u_max", -5.0, "u_max = -5"), ("u_max", math.nan, "u_max = nan"),
]


@pytest.mark.parametrize("name, value, shown", BAD_PARAMETERS, ids=[f"{n}={v}" for n, v, _ in BAD_PARAMETERS])
def test_controller_refuses_bad_parameters(make_controller, name, value, shown):
    fmu, log = make_controller({name: value}, initialize=False)
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    with pytest.raises(FMICallException) as refused:
        fmu.exitInitializationMode()
    assert refused.value.function == "fmi2ExitInitializationMode" and refused.value.status == 3
    assert re.search(rf"parameter {re.escape(shown)} is invalid", log.text()), log.text()


@pytest.mark.parametrize("m, rod", [("m2", "m_rod2"), ("m3", "m_rod3")])
def test_controller_refuses_a_pole_without_mass(make_controller, m, rod):
    fmu, log = make_controller({m: 0.0, rod: 0.0}, initialize=False)
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    with pytest.raises(FMICallException) as refused:
        fmu.exitInitializationMode()
    assert refused.value.status == 3
    assert f"parameters {m} = 0 and {rod} = 0 are invalid" in log.text() and f"{m} + {rod} must be > 0" in log.text()


def test_controller_names_every_bad_parameter(make_controller):
    fmu, log = make_controller({"l2": -1.0, "fa3": math.nan, "Q_qd3": -2.0}, initialize=False)
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    with pytest.raises(FMICallException):
        fmu.exitInitializationMode()
    for shown in ("l2 = -1", "fa3 = nan", "Q_qd3 = -2"):
        assert shown in log.text(), log.text()


@pytest.mark.parametrize("name", STATE)
@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_controller_refuses_non_finite_inputs(make_controller, dcvr, name, value):
    fmu, log = make_controller()
    with pytest.raises(FMICallException) as refused:
        fmu.setReal([dcvr[name]], [value])
    assert refused.value.status == 3
    assert re.search(rf"\b{name} = {'nan' if math.isnan(value) else '-?inf'} refused", log.text()), log.text()
    assert math.isfinite(force(fmu, dcvr, [0.0, 0.1, 0.0, 0.0, 0.0, 0.0])[0])   # and still answers


# ---- the closed loop --------------------------------------------------------------------------

def assert_balances(r: np.ndarray, what: str) -> None:
    t = r["time"]
    assert t[0] == 0.0 and t[-1] == pytest.approx(10.0)
    assert (r["plant.q2"][0], r["plant.q3"][0]) == (0.15, -0.1), f"{what}: did not start from the SSP's state"
    late = t >= SETTLE_TIME - 1e-9
    angles = np.abs(cosim.wrap(np.stack([r["plant.q2"], r["plant.q3"]])))
    assert np.max(angles[:, late]) <= SETTLE_ANGLE, f"{what}: angles reach {np.max(angles[:, late])} rad after 5 s"
    assert np.max(np.abs(r["plant.q1"])) <= CART_LIMIT, f"{what}: cart at {np.max(np.abs(r['plant.q1']))} m"
    tau = r["plant.tau1"]
    assert np.all(np.isfinite(tau)) and np.max(np.abs(tau)) <= FORCE_LIMIT, f"{what}: |tau1| = {np.max(np.abs(tau))}"
    assert np.all(r["plant.tau2"] == 0.0) and np.all(r["plant.tau3"] == 0.0)


@pytest.mark.parametrize("runner", ["fmpy-gauss-seidel", "fmpy-jacobi", "libcosim", "ecos"])
def test_loop_balances_as_required(runs, runner):
    """From q2 = 0.15, q3 = -0.1 with a 10 ms hold: both angles within 0.01 rad from 5 s on,
    the cart within 0.2 m, |tau1| <= 17 N; and with the margin the default weights were chosen
    for (measured: within 0.01 rad from 1.74 s Gauss-Seidel, 1.80 s Jacobi, below 3.3e-7 rad
    from 5 s on; cart 0.170 m and 0.167 m; force 14.41 N, the first step's)."""
    r = runs[runner]
    assert_balances(r, runner)
    assert np.max(np.abs(r["plant.q1"])) <= 0.9 * CART_LIMIT and np.max(np.abs(r["plant.tau1"])) <= 0.9 * FORCE_LIMIT
    late = r["time"] >= SETTLE_TIME / 2 - 1e-9
    assert np.max(np.abs(cosim.wrap(np.stack([r["plant.q2"], r["plant.q3"]])))[:, late]) <= SETTLE_ANGLE
    assert cosim.catch_time(r) is not None and cosim.catch_time(r) < 2.0


@pytest.mark.parametrize("runner", ["fmpy-gauss-seidel", "fmpy-jacobi", "libcosim", "ecos"])
def test_catch_time_is_the_loops_criterion(runs, runner):
    """Every runner's catch time is the double loop's one criterion (cartpole_fmu/loops.py): the first
    sample from which both wrapped angles stay within 0.01 rad, computed here from the columns."""
    r = runs[runner]
    angles = np.max(np.abs((np.stack([r["plant.q2"], r["plant.q3"]]) + np.pi) % (2 * np.pi) - np.pi), axis=0)
    outside = np.flatnonzero(angles > 0.01)
    expected = float(r["time"][outside[-1] + 1])
    assert DOUBLE_POLE_LOOP.catch.catch_time(r) == expected
    assert cosim.catch_time(r) == expected
    assert expected == pytest.approx(1.74 if runner == "fmpy-gauss-seidel" else 1.80, abs=0.005)


@pytest.mark.parametrize("coupling", ["gauss-seidel", "jacobi"])
def test_loop_is_the_hand_written_loop(runs, double_master, coupling):
    """The FMPy master's loop against the same sampled loop on the hand-written Lagrangian model
    (scipy DOP853, the FMU's gain, the force held over each step, one step late for Jacobi), 5 s."""
    r = runs[f"fmpy-{coupling}"]
    K = np.array([double_master.fmus["controller"].getReal(
        [double_master.description.components["controller"].variables[f"K_{n}"].value_reference])[0]
        for n in STATE])
    steps = int(round(5.0 / STEP))
    states, forces = reference_loop(K, DEFAULTS, START, 5.0, delay=coupling == "jacobi")
    fmu_states = np.stack([r[f"plant.{n}"][:steps + 1] for n in STATE], axis=1)
    assert np.max(np.abs(fmu_states - states)) <= 1e-8
    assert np.max(np.abs(r["plant.tau1"][:steps] - forces)) <= 1e-6


def test_libcosim_and_fmpy_jacobi_agree(runs):
    a, b = runs["libcosim"], runs["fmpy-jacobi"]
    for name in (*[f"plant.{n}" for n in STATE], "plant.tau1"):
        assert np.max(np.abs(a[name] - b[name])) <= 1e-9, name


def test_ecos_agrees_with_libcosim(runs):
    a, b = runs["ecos"], runs["libcosim"]
    for name in (*[f"plant.{n}" for n in STATE], "plant.tau1"):
        assert np.max(np.abs(a[name] - b[name])) <= 1e-9, name


def test_the_ssp_describes_the_loop(double_ssp):
    d = sspmod.load_ssp(double_ssp)
    try:
        assert {c.model_identifier for c in d.components.values()} == {"CartDoublePole", "CartDoublePoleController"}
        links = {(c.start_element, c.start_connector, c.end_element, c.end_connector) for c in d.connections}
        assert links == {("plant", n, "controller", n) for n in STATE} | {
            ("controller", f"tau{i}", "plant", f"tau{i}") for i in (1, 2, 3)}
        plant, controller = d.components["plant"].start_values, d.components["controller"].start_values
        assert {n: plant[f"{n}_start"] for n in STATE} == dict(zip(STATE, START))
        assert {k: plant[k] for k in PHYSICAL} == DEFAULTS == {k: controller[k] for k in PHYSICAL}
        assert (d.step_size, d.stop_time) == (STEP, 10.0)
    finally:
        d.close()


def test_libcosim_loads_the_ssp_without_a_warning(double_ssp):
    """libcosim at its most talkative: nothing but its one known limitation (it reads no FMI 2.0
    Enumeration, the plant's `integrator`), and it starts from the SSP's state by itself."""
    code = f"""
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
log_output_level(CosimLogLevel.TRACE)
execution = CosimExecution.from_ssp_file({str(double_ssp)!r}, step_size=10_000_000)
assert execution.step(1)
print('loaded')
"""
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    output = done.stdout + done.stderr
    assert done.returncode == 0 and "loaded" in done.stdout, output
    complaints = [line for line in output.splitlines() if re.search(r"warn|error|non-input", line, re.IGNORECASE)
                  and "Enumeration variable type not supported, variable with name integrator" not in line]
    assert complaints == [], "\n".join(complaints)


def test_cosim_command_line_runs_the_double_loop(double_ssp, tmp_path):
    out = tmp_path / "double.csv"
    done = subprocess.run([sys.executable, str(ROOT / "examples" / "cosim.py"), "--ssp", str(double_ssp),
                           "--out", str(out)], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    caught = re.search(r"^FMPy master \(gauss-seidel\): caught upright at t = ([0-9.]+) s, max \|q1\| = 0\.170 m, "
                       r"max \|tau1\| = 14\.41[0-9] N.*; caught: both angles within 0\.01 rad$", done.stdout, re.M)
    assert caught, done.stdout
    # the loop's one criterion (cartpole_fmu/loops.py): the time examples/double.py prints for the same run
    assert float(caught.group(1)) == pytest.approx(1.74, abs=0.005)
    header = out.read_text().splitlines()[0].split(",")
    assert {f"plant.{n}" for n in STATE} | {"controller.tau1", "plant.tau3"} <= set(header)
    libcosim = subprocess.run([sys.executable, str(ROOT / "examples" / "cosim.py"), "--ssp", str(double_ssp),
                               "--engine", "libcosim", "--start", "controller.u_max=12"],
                              capture_output=True, text=True)
    assert libcosim.returncode == 0, libcosim.stderr
    assert re.search(r"^libcosim \(jacobi\): caught upright at t = [0-9.]+ s, .*max \|tau1\| = 12\.000 N",
                     libcosim.stdout), libcosim.stdout


def test_double_command_writes_plot_and_animations(double_ssp, tmp_path):
    done = subprocess.run([sys.executable, str(ROOT / "examples" / "double.py"), "--ssp", str(double_ssp),
                           "--stop-time", "5", "--fall-time", "3", "--out", str(tmp_path)],
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    settled = re.search(r"both angles within 0\.01 rad from t = ([0-9.]+) s, max \|q1\| = ([0-9.]+) m, "
                        r"max \|tau1\| = ([0-9.]+) N", done.stdout)
    assert settled, done.stdout
    assert float(settled.group(1)) == pytest.approx(1.74, abs=0.01)
    assert float(settled.group(2)) <= CART_LIMIT and float(settled.group(3)) <= FORCE_LIMIT
    assert re.search(r"free fall: the first pole passes horizontal at t = [0-9.]+ s", done.stdout), done.stdout
    from PIL import Image
    assert Image.open(tmp_path / "double.png").size[0] > 800
    assert Image.open(tmp_path / "double_balance.gif").n_frames == 101     # 20 fps over 5 s
    assert Image.open(tmp_path / "double_fall.gif").n_frames == 61         # 20 fps over 3 s


@pytest.mark.parametrize("name", ["CartDoublePoleController.fmu", "fmi3/CartDoublePoleController.fmu"])
def test_controller_source_build_is_bit_identical(name, tmp_path):
    """sources/ alone builds (FMPy's build_platform_binary, -Werror), validates, and computes what
    the shipped binary computes, bit for bit."""
    from fmpy import simulate_fmu
    from fmpy.validation import validate_fmu
    from test_source_build import _cmake_on_path, _rebuild
    _cmake_on_path()
    rebuilt = _rebuild(DIST / name, tmp_path)
    assert validate_fmu(str(rebuilt)) == []
    t = np.linspace(0, 5, 501)
    signals = np.array(list(zip(t, 0.2 * np.sin(t), 0.3 * np.cos(0.5 * t), -0.2 * np.sin(t), np.cos(t),
                                -np.sin(2 * t), 0.5 * np.cos(3 * t))),
                       dtype=[("time", float), *[(n, float) for n in STATE]])
    runs = [simulate_fmu(str(f), stop_time=5.0, output_interval=0.01, input=signals, output=["tau1", "tau2", "tau3"])
            for f in (DIST / name, rebuilt)]
    for column in ("tau1", "tau2", "tau3"):
        assert np.array_equal(runs[0][column], runs[1][column]), column
    assert np.max(np.abs(runs[0]["tau1"])) == 20.0 and np.min(np.abs(runs[0]["tau1"])) < 20.0


def test_controller_state_round_trip_and_reset(make_controller, dcvr):
    """No model state of its own: an FMU state (also serialized) restores the inputs and with
    them the force; fmi2Reset returns to the defaults and designs the gain again."""
    fmu, _ = make_controller({"Q_q1": 50.0})
    x = [0.05, 0.02, -0.01, 0.1, 0.0, -0.2]
    tau = force(fmu, dcvr, x)[0]
    K = gains(fmu, dcvr)
    state = fmu.getFMUstate()
    serialized = fmu.serializeFMUstate(state)
    fmu.doStep(0.0, STEP)
    force(fmu, dcvr, [0.0] * 6)
    fmu.setFMUstate(state)
    assert fmu.getReal([dcvr["tau1"]])[0] == tau
    force(fmu, dcvr, [0.0] * 6)
    fmu.setFMUstate(fmu.deSerializeFMUstate(serialized))
    assert fmu.getReal([dcvr["tau1"]])[0] == tau
    fmu.freeFMUstate(state)
    fmu.reset()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    default = gains(fmu, dcvr)
    A, B = linearization(DEFAULTS)
    assert not np.allclose(default, K) and np.allclose(default, lqr_gain(A, B, WEIGHTS), rtol=1e-8, atol=0)
