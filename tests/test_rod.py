"""The rod's own mass, m_rod (docs/model.md): the pendulum is the tip mass m2 at l plus a
uniform rod from the hinge to the tip, one rigid body in the Newton-Euler chain.

References, none taken from the C code:
- the general closed form of the contract (tests/closed_form.py: mp = m2 + m_rod,
  s = (m2 + m_rod/2) l, J = (m2 + m_rod/3) l^2), at the level of the C mechanics unit and
  through FMI 2.0 and FMI 3.0, on random points with m_rod > 0, a third of them with m2 = 0;
- Gymnasium's CartPole-v1 itself (its own step function, run with tau = 1 s so that one
  Euler step adds exactly its accelerations to the velocities);
- MuJoCo: an MJCF model of the same cart and rod with explicit inertial elements, qacc
  from mj_forward, with and without joint damping;
- central differences and complex-step differentiation of the closed form for the
  directional derivatives; energy conservation without friction.

Tolerances and scales are those of test_mechanics.py / test_jacobian.py: 1e-12 of the sum of
the magnitudes of the terms (condition-aware for qdd = M^-1 r), 1e-9 of that scale against
MuJoCo (an independent solver: composite rigid body, its own factorization).
"""

from __future__ import annotations

import math
import re
from ctypes import POINTER, c_double
from pathlib import Path

import numpy as np
import pytest

import closed_form as cf
from conftest import mjcf_cart
from fmi3_support import derivatives, set_states, to_continuous_time
from test_derivatives import check_point, initialize_me
from test_jacobian import Evaluator, assert_jacobian_close, complex_step_jacobian
from test_mechanics import RTOL, assert_close, cartpole_id_scale, fd_scale

# Gymnasium's CartPole-v1 in the FMU's terms: its pole is a uniform rod of mass 0.1 kg and
# length 2 * 0.5 m (Gymnasium's `length` is half the pole) with no tip mass
GYM = dict(m1=1.0, m2=0.0, m_rod=0.1, l=1.0, g=9.8, fp=0.0, fa=0.0)
N_POINTS = 1200


def _ptr(a: np.ndarray):
    return a.ctypes.data_as(POINTER(c_double))


def rod_params(rng, k: int) -> cf.Params:
    """Random parameters with a rod that has mass; every third set has no tip mass at all."""
    return cf.Params(m1=rng.uniform(0.2, 5), m2=0.0 if k % 3 == 0 else rng.uniform(0.05, 3),
                     m_rod=rng.uniform(0.02, 3), l=rng.uniform(0.1, 2), g=rng.uniform(0, 20),
                     fp=rng.uniform(0, 2), fa=rng.uniform(0, 2))


def rod_points(seed: int, n: int = N_POINTS):
    """(params, q, qd, qdd, tau) as test_mechanics.random_points, with the rod."""
    rng = np.random.default_rng(seed)
    for k in range(n):
        p = rod_params(rng, k)
        q = np.array([rng.uniform(-10, 10), rng.uniform(-4 * np.pi, 4 * np.pi)])
        yield p, q, rng.uniform(-20, 20, 2), rng.uniform(-50, 50, 2), rng.uniform(-50, 50, 2)


def test_closed_form_reference_reduces_to_the_point_mass_and_to_a_bare_rod():
    """The reference itself: m_rod = 0 gives the seed's M, C, E; a bare rod (m2 = 0) of mass m and
    length l has J = m l^2 / 3 about its end and its centre of mass at l/2 (textbook values)."""
    rng = np.random.default_rng(3)
    for _ in range(50):
        m1, m2, l, g = rng.uniform(0.2, 5), rng.uniform(0.05, 3), rng.uniform(0.1, 2), rng.uniform(0, 20)
        q, qd = rng.uniform(-7, 7, 2), rng.uniform(-10, 10, 2)
        c, s = math.cos(q[1]), math.sin(q[1])
        p = cf.Params(m1=m1, m2=m2, l=l, g=g)
        assert np.allclose(cf.mass_matrix(p, q), [[m1 + m2, m2 * l * c], [m2 * l * c, m2 * l * l]], rtol=1e-15)
        assert np.allclose(cf.coriolis_gravity(p, q, qd), [-m2 * l * s * qd[1] ** 2, -m2 * g * l * s], rtol=1e-15)
        m = rng.uniform(0.05, 3)
        rod = cf.Params(m1=m1, m2=0.0, m_rod=m, l=l, g=g)
        assert rod.J == pytest.approx(m * l * l / 3, rel=1e-15) and rod.s == pytest.approx(m * l / 2, rel=1e-15)
        # det M from its own formula equals the determinant of the matrix
        M = cf.mass_matrix(rod, q)
        det = (rod.m1 * rod.J + rod.m_rod * rod.l ** 2 * (rod.m2 / 3 + rod.m_rod / 12)
               + rod.s ** 2 * math.sin(q[1]) ** 2)
        assert np.linalg.det(M) == pytest.approx(det, rel=1e-12)


# ---- the C mechanics unit ------------------------------------------------------------------

@pytest.fixture(scope="module")
def mech(test_library):
    from mechanics import Mechanics
    return Mechanics(test_library)


@pytest.mark.parametrize("any_shape", [False, True], ids=["cartpole_rod_shape", "any_shape"])
def test_unit_with_rod_matches_closed_form(mech, any_shape):
    n = 0
    for p, q, qd, qdd, tau in rod_points(seed=21):
        where = f"p={p}, q={q}, qd={qd}, tau={tau}"
        r = mech.cartpole_forward_dynamics(p, q, qd, tau, any_shape)
        M = cf.mass_matrix(p, q)
        c, s = abs(math.cos(q[1])), abs(math.sin(q[1]))
        M_scale = np.array([[p.m1 + p.mp, p.s * c], [p.s * c, p.J]]) + 1e-300
        assert_close(r.M, M, M_scale, f"M at {where}")
        assert_close(r.bias, cf.bias(p, q, qd), cartpole_id_scale(p, q, qd, np.zeros(2)), f"C + f at {where}")
        ref = cf.forward_dynamics(p, q, qd, tau)
        assert_close(r.qdd, ref, fd_scale(M, np.abs(tau) + cartpole_id_scale(p, q, qd, np.zeros(2)), ref),
                     f"qdd at {where}")
        assert_close(r.energy, cf.energy(p, q, qd), np.abs(cf.energy_terms(p, q, qd)).sum(), f"E at {where}")
        tau_id = mech.cartpole_inverse_dynamics(p, q, qd, qdd)
        assert_close(tau_id, cf.inverse_dynamics(p, q, qd, qdd), cartpole_id_scale(p, q, qd, qdd), f"ID at {where}")
        n += 1
    assert n >= 1000


def test_rod_runs_its_own_compiled_shape_bit_for_bit(mech):
    """m_rod > 0 runs cartpole_rod_algorithms (the pole has rotational inertia), with the numbers
    of sc_any_shape bit for bit; m_rod = 0 (also -0) keeps the point-mass set."""
    assert mech.cartpole_compiled_shape(cf.Params()) == "point_mass"
    assert mech.cartpole_compiled_shape(cf.Params(m_rod=-0.0)) == "point_mass"
    assert mech.cartpole_compiled_shape(cf.Params(m_rod=1e-300)) == "rod"
    assert mech.cartpole_compiled_shape(cf.Params(**GYM)) == "rod"
    for p, q, qd, _, tau in rod_points(seed=22, n=300):
        assert mech.cartpole_compiled_shape(p) == "rod"
        a = mech.cartpole_forward_dynamics(p, q, qd, tau)
        b = mech.cartpole_forward_dynamics(p, q, qd, tau, any_shape=True)
        assert a.qdd.tobytes() == b.qdd.tobytes() and a.M.tobytes() == b.M.tobytes()
        assert a.bias.tobytes() == b.bias.tobytes() and a.energy == b.energy


def test_point_mass_is_a_rod_of_no_mass_bit_for_bit(mech):
    """m_rod = 0 through the rod's code path (sc_any_shape reads the shape at run time) gives
    the point-mass numbers: the combined body degenerates exactly (centre of mass at l, no inertia)."""
    rng = np.random.default_rng(23)
    for _ in range(200):
        p = cf.Params(m1=rng.uniform(0.2, 5), m2=rng.uniform(0.05, 3), l=rng.uniform(0.1, 2), g=rng.uniform(0, 20),
                      fp=rng.uniform(0, 2), fa=rng.uniform(0, 2))
        q, qd, tau = rng.uniform(-7, 7, 2), rng.uniform(-20, 20, 2), rng.uniform(-50, 50, 2)
        six = np.array([p.m1, p.m2, p.l, p.g, p.fp, p.fa])   # the shim without m_rod at all
        a = mech.cartpole_forward_dynamics(p, q, qd, tau)
        b = mech.cartpole_forward_dynamics(six, q, qd, tau, any_shape=True)
        assert a.qdd.tobytes() == b.qdd.tobytes() and a.energy == b.energy


# ---- through FMI 2.0 and FMI 3.0 ------------------------------------------------------------

def test_fmi2_derivatives_and_outputs_with_rod_match_closed_form(make_instance, vr):
    fmu, log = make_instance("ME", name="rod")
    rng = np.random.default_rng(24)
    x, dx, n = np.zeros(4), np.zeros(4), 0
    for k in range(100):
        p = rod_params(rng, k)
        initialize_me(fmu, vr, p)
        assert fmu.getReal([vr[name] for name in cf.PARAMETER_NAMES]) == list(p.as_array())
        for _ in range(10):
            q = np.array([rng.uniform(-10, 10), rng.uniform(-4 * np.pi, 4 * np.pi)])
            qd, tau = rng.uniform(-20, 20, 2), rng.uniform(-50, 50, 2)
            x[:] = [q[0], q[1], qd[0], qd[1]]
            fmu.setContinuousStates(_ptr(x), 4)
            fmu.setReal([vr["tau1"], vr["tau2"]], list(tau))
            fmu.getDerivatives(_ptr(dx), 4)
            # E with the rod; tip_x, tip_y: the tip is still at l (check_point's cf.tip)
            check_point(p, q, qd, tau, dx, fmu.getReal([vr["E"], vr["tip_x"], vr["tip_y"]]), f"p={p}, x={x}")
            n += 1
    assert n == 1000 and not [m for m in log.messages if m[0] >= 1], log.text()


def test_fmi3_derivatives_and_outputs_with_rod_match_closed_form(make3, vr3):
    fmu, log = make3("ME", name="rod")
    rng = np.random.default_rng(25)
    n = 0
    for k in range(100):
        p = rod_params(rng, k)
        fmu.reset()
        fmu.setFloat64([vr3[name] for name in cf.PARAMETER_NAMES], list(p.as_array()))
        to_continuous_time(fmu)
        for _ in range(10):
            q = np.array([rng.uniform(-10, 10), rng.uniform(-4 * np.pi, 4 * np.pi)])
            qd, tau = rng.uniform(-20, 20, 2), rng.uniform(-50, 50, 2)
            set_states(fmu, [*q, *qd])
            fmu.setFloat64([vr3["tau1"], vr3["tau2"]], list(tau))
            check_point(p, q, qd, tau, derivatives(fmu), fmu.getFloat64([vr3["E"], vr3["tip_x"], vr3["tip_y"]]),
                        f"p={p}, q={q}, qd={qd}")
            n += 1
    assert n == 1000 and not log.errors(), log.text()


# ---- Gymnasium's CartPole-v1 as the reference -------------------------------------------------

def real_gymnasium_cartpole():
    """Gymnasium's cartpole module."""
    from gymnasium.envs.classic_control import cartpole
    return cartpole


def gymnasium_env():
    env = real_gymnasium_cartpole().CartPoleEnv()
    env.reset(seed=0)
    return env


def gymnasium_accelerations(env, x, force):
    """(xacc, thetaacc) of Gymnasium's own step: with tau = 1 s and its Euler integrator,
    x_dot' = x_dot + xacc and theta_dot' = theta_dot + thetaacc. A force of either sign is
    force_mag with action 1 (+) or 0 (-)."""
    env.tau = 1.0
    env.kinematics_integrator = "euler"
    env.force_mag = abs(force)
    env.state = np.array([x[0], x[2], x[1], x[3]], dtype=np.float64)   # Gymnasium: x, x_dot, theta, theta_dot
    env.steps_beyond_terminated = None
    env.step(1 if force >= 0 else 0)
    after = np.asarray(env.state, dtype=np.float64)
    return np.array([after[1] - x[2], after[3] - x[3]])


def gymnasium_parameters(env) -> cf.Params:
    """The mapping of docs/model.md: m1 = masscart, m2 = 0, m_rod = masspole, l = 2 length."""
    return cf.Params(m1=env.masscart, m2=0.0, m_rod=env.masspole, l=2 * env.length, g=env.gravity, fp=0.0, fa=0.0)


def test_gymnasium_own_step_is_the_fmu_s_derivatives(make_instance, vr):
    """Gymnasium's CartPole-v1 (its default pole, then random carts, poles and gravities set on
    its attributes) against the FMU at random states and forces: <= 1e-12 relative to the
    condition-aware scale of qdd (plus eps |velocity|: recovering xacc from x_dot' - x_dot)."""
    env = gymnasium_env()
    assert gymnasium_parameters(env) == cf.Params(**GYM)   # the mapping, on Gymnasium's own numbers
    fmu, log = make_instance("ME", name="gymnasium")
    rng = np.random.default_rng(26)
    x, dx, n = np.zeros(4), np.zeros(4), 0
    for k in range(20):
        if k:
            env.masscart, env.masspole = rng.uniform(0.2, 5), rng.uniform(0.02, 2)
            env.length, env.gravity = rng.uniform(0.05, 1.5), rng.uniform(1, 20)
            env.total_mass = env.masspole + env.masscart
            env.polemass_length = env.masspole * env.length
        p = gymnasium_parameters(env)
        initialize_me(fmu, vr, p)
        for _ in range(60):
            x[:] = [rng.uniform(-2.4, 2.4), rng.uniform(-np.pi, np.pi), rng.uniform(-5, 5), rng.uniform(-10, 10)]
            force = rng.uniform(-20, 20)
            fmu.setContinuousStates(_ptr(x), 4)
            fmu.setReal([vr["tau1"], vr["tau2"]], [force, 0.0])
            fmu.getDerivatives(_ptr(dx), 4)
            gym = gymnasium_accelerations(env, x, force)
            q, qd, tau = x[:2], x[2:], np.array([force, 0.0])
            scale = (fd_scale(cf.mass_matrix(p, q), np.abs(tau) + cartpole_id_scale(p, q, qd, np.zeros(2)), gym)
                     + np.abs(qd))
            assert_close(dx[2:], gym, scale, f"Gymnasium vs FMU at p={p}, x={x}, force={force}")
            n += 1
    assert n == 1200 and not [m for m in log.messages if m[0] >= 1], log.text()


# ---- MuJoCo as the reference ----------------------------------------------------------------

def mjcf(p: cf.Params, damping: bool) -> str:
    """The same cart and pole in MuJoCo (conftest.mjcf_cart): the pole's combined body at its
    centre of mass c, I_com about it across the rod."""
    c = p.s / p.mp
    fp, fa = (p.fp, p.fa) if damping else (0.0, 0.0)
    return mjcf_cart("cartpole", p.g, p.m1, fp, [("pole", "hinge", fa, 0.0, p.mp, c, p.J - p.mp * c * c)])


@pytest.mark.parametrize("damping", [False, True], ids=["no_damping", "joint_damping"])
def test_mujoco_qacc_is_the_fmu_s_derivatives(make_instance, vr, damping):
    import mujoco
    fmu, log = make_instance("ME", name="mujoco")
    rng = np.random.default_rng(27 + damping)
    x, dx, n = np.zeros(4), np.zeros(4), 0
    for k in range(30):
        p = rod_params(rng, k)
        if not damping:
            p = cf.Params(**{**p.as_dict(), "fp": 0.0, "fa": 0.0})
        model = mujoco.MjModel.from_xml_string(mjcf(p, damping))
        data = mujoco.MjData(model)
        assert model.body_mass[2] == pytest.approx(p.mp, rel=1e-15)
        initialize_me(fmu, vr, p)
        for _ in range(20):
            x[:] = [rng.uniform(-10, 10), rng.uniform(-4 * np.pi, 4 * np.pi), rng.uniform(-20, 20),
                    rng.uniform(-20, 20)]
            tau = rng.uniform(-50, 50, 2)
            data.qpos[:] = x[:2]
            data.qvel[:] = x[2:]
            data.qfrc_applied[:] = tau
            mujoco.mj_forward(model, data)
            fmu.setContinuousStates(_ptr(x), 4)
            fmu.setReal([vr["tau1"], vr["tau2"]], list(tau))
            fmu.getDerivatives(_ptr(dx), 4)
            q, qd = x[:2], x[2:]
            scale = fd_scale(cf.mass_matrix(p, q), np.abs(tau) + cartpole_id_scale(p, q, qd, np.zeros(2)), data.qacc)
            assert_close(dx[2:], data.qacc, scale, f"MuJoCo vs FMU at p={p}, x={x}, tau={tau}", rtol=1e-9)
            n += 1
    assert n == 600 and not [m for m in log.messages if m[0] >= 1], log.text()


# ---- energy, directional derivatives ------------------------------------------------------------

ROD = dict(m1=1.0, m2=0.2, m_rod=0.4, l=0.8, g=9.81, fp=0.0, fa=0.0)


@pytest.mark.parametrize("fmi_type", ["ModelExchange", "CoSimulation"])
@pytest.mark.parametrize("params", [ROD, GYM], ids=["tip_and_rod", "gymnasium"])
def test_energy_conserved_with_rod(unzipdir, fmi_type, params):
    """Frictionless, unforced, from q2 = 0.1 (it falls and swings over 10 s): relative drift
    < 1e-8 with ME (FMPy's CVode at rtol 1e-12), < 1e-9 in CS (the FMU's explicit integrator at
    its default tolerance); the E output is the closed-form energy of the states."""
    from fmpy import simulate_fmu
    p = cf.Params(**params)
    extra = dict(relative_tolerance=1e-12) if fmi_type == "ModelExchange" else {}
    r = simulate_fmu(unzipdir, fmi_type=fmi_type, start_values=dict(params), stop_time=10.0, output_interval=0.01,
                     output=["q1", "q2", "qd1", "qd2", "E"], **extra)
    x = np.column_stack([r[k] for k in ("q1", "q2", "qd1", "qd2")])
    E = np.array([cf.energy(p, xi[:2], xi[2:]) for xi in x])
    scale = np.array([np.abs(cf.energy_terms(p, xi[:2], xi[2:])).sum() for xi in x])
    assert np.all(np.abs(r["E"] - E) <= 1e-12 * scale)
    E0 = cf.energy(p, [0.0, 0.1], [0.0, 0.0])
    assert np.max(np.abs(r["E"] - E0)) / abs(E0) < (1e-8 if fmi_type == "ModelExchange" else 1e-9)
    assert np.max(np.abs(x[:, 1])) > np.pi   # it did swing through hanging


def rod_jacobian_points(seed: int, n: int = 200):
    rng = np.random.default_rng(seed)
    for k in range(n):
        p = rod_params(rng, k)
        yield p, np.concatenate([[rng.uniform(-10, 10), rng.uniform(-4 * np.pi, 4 * np.pi)],
                                 rng.uniform(-20, 20, 2), rng.uniform(-50, 50, 2)])


@pytest.fixture
def evaluator(make_instance, vr) -> Evaluator:
    fmu, _ = make_instance("ME", name="jacobian")
    return Evaluator(fmu, vr)


def test_directional_derivatives_with_rod_match_central_differences(evaluator):
    """test_jacobian's bound: 1e-6 of the entry scale."""
    worst = 0.0
    for p, z in rod_jacobian_points(seed=28):
        evaluator.initialize(p)
        J = evaluator.jacobian(z)
        worst = max(worst, assert_jacobian_close(J, evaluator.central_differences(z), evaluator.f(z), z, 1e-6,
                                                 f"p={p}, z={z}"))
    assert worst < 1e-6


def test_directional_derivatives_with_rod_match_complex_step_of_the_closed_form(evaluator):
    worst = 0.0
    for p, z in rod_jacobian_points(seed=29):
        evaluator.initialize(p)
        J = evaluator.jacobian(z)
        worst = max(worst, assert_jacobian_close(J, complex_step_jacobian(p, z), evaluator.f(z), z, 1e-9,
                                                 f"p={p}, z={z}"))
    assert worst < 1e-9


def test_fmi3_directional_and_adjoint_derivatives_with_rod(make3, vr3):
    """FMI 3.0: the forward tangents and the adjoint give the same Jacobian (exactly), and it is the
    complex-step Jacobian of the closed form with the rod (1e-9 of the entry scale)."""
    from test_fmi3 import jacobians
    fmu, log = make3("ME", name="rod-jacobian")
    for p, z in rod_jacobian_points(seed=30, n=40):
        fmu.reset()
        fmu.setFloat64([vr3[name] for name in cf.PARAMETER_NAMES], list(p.as_array()))
        to_continuous_time(fmu)
        set_states(fmu, z[:4])
        fmu.setFloat64([vr3["tau1"], vr3["tau2"]], list(z[4:]))
        forward, adjoint = jacobians(fmu, vr3)
        assert np.array_equal(forward, adjoint)
        f = np.concatenate([derivatives(fmu), fmu.getFloat64([vr3["E"], vr3["tip_x"], vr3["tip_y"]])])
        assert_jacobian_close(forward, complex_step_jacobian(p, z), f, z, 1e-9, f"FMI 3.0, p={p}, z={z}")
    assert not log.errors(), log.text()


# ---- bad values ---------------------------------------------------------------------------------

BAD_ROD = [math.nan, math.inf, -math.inf, -1.0, -1e-300]


def _errors(log) -> list[str]:
    return [m for s, _, m in log.messages if s >= 3]


@pytest.mark.parametrize("kind", ["ME", "CS"])
@pytest.mark.parametrize("value", BAD_ROD, ids=lambda v: "%g" % v)
def test_bad_rod_mass_refused_with_its_name(make_instance, vr, kind, value):
    from fmpy.fmi1 import FMICallException
    fmu, log = make_instance(kind)
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.setReal([vr["m_rod"]], [value])
    with pytest.raises(FMICallException) as refused:
        fmu.exitInitializationMode()
    assert refused.value.status == 3
    (message,) = _errors(log)
    shown = "-?nan" if math.isnan(value) else re.escape("%g" % value)
    assert re.search(rf"parameter m_rod = {shown} is invalid: the rod mass must be finite and >= 0", message), message


@pytest.mark.parametrize("kind", ["ME", "CS"])
@pytest.mark.parametrize("m2, m_rod", [(0.0, 0.0), (-0.0, 0.0), (0.0, -0.0)])
def test_no_pendulum_mass_at_all_refused_naming_both(make_instance, vr, kind, m2, m_rod):
    from fmpy.fmi1 import FMICallException
    fmu, log = make_instance(kind)
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.setReal([vr["m2"], vr["m_rod"]], [m2, m_rod])
    with pytest.raises(FMICallException):
        fmu.exitInitializationMode()
    (message,) = _errors(log)
    assert re.search(r"parameters m2 = -?0 and m_rod = -?0 are invalid: .*m2 \+ m_rod must be > 0", message), message


@pytest.mark.parametrize("kind", ["ME", "CS"])
def test_bare_rod_is_valid(make_instance, vr, kind):
    """m2 = 0 with a rod: accepted, and it moves (CS) or gives the closed form (ME)."""
    fmu, log = make_instance(kind)
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.setReal([vr[k] for k in GYM], list(GYM.values()))
    fmu.exitInitializationMode()
    if kind == "CS":
        for k in range(10):
            fmu.doStep(k * 0.1, 0.1)
        assert abs(fmu.getReal([vr["q2"]])[0]) > 0.2   # it fell from 0.1
    else:
        p = cf.Params(**GYM)
        assert fmu.getReal([vr["der(qd2)"]])[0] == pytest.approx(
            cf.forward_dynamics(p, [0.0, 0.1], [0.0, 0.0], [0.0, 0.0])[1], rel=1e-13)
    assert _errors(log) == []


def test_huge_rod_overflowing_inertia_refused(make_instance, vr):
    """Valid one by one, m_rod = 1e300 and l = 1e10 overflow m_rod l^2: refused, named."""
    from fmpy.fmi1 import FMICallException
    fmu, log = make_instance("ME")
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.setReal([vr["m_rod"], vr["l"]], [1e300, 1e10])
    with pytest.raises(FMICallException):
        fmu.exitInitializationMode()
    (message,) = _errors(log)
    assert "m_rod = 1e+300" in message and "out of range" in message


@pytest.mark.parametrize("value", BAD_ROD + ["both zero"], ids=lambda v: str(v))
def test_controller_refuses_bad_rod_mass(make_controller_instance, cvr, value):
    from fmpy.fmi1 import FMICallException
    fmu, log = make_controller_instance()
    if value == "both zero":
        fmu.setReal([cvr["m2"], cvr["m_rod"]], [0.0, 0.0])
        pattern = r"parameters m2 = 0 and m_rod = 0 are invalid"
    else:
        fmu.setReal([cvr["m_rod"]], [value])
        pattern = rf"parameter m_rod = {'-?nan' if math.isnan(value) else re.escape('%g' % value)} is invalid"
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    with pytest.raises(FMICallException):
        fmu.exitInitializationMode()
    assert re.search(pattern, log.text()), log.text()


# ---- the controller with a rod -----------------------------------------------------------------

def rod_linearization(p: cf.Params):
    """A, B about upright rest from the general closed form: M0 = [[m1 + mp, s], [s, J]], the
    gravity term s g q2 in the hinge row, friction fp, fa."""
    Mi = np.linalg.inv(np.array([[p.m1 + p.mp, p.s], [p.s, p.J]]))
    A = np.zeros((4, 4))
    A[0:2, 2:4] = np.eye(2)
    A[2:4, 0:2] = Mi @ np.array([[0.0, 0.0], [0.0, p.s * p.g]])
    A[2:4, 2:4] = Mi @ -np.diag([p.fp, p.fa])
    B = np.zeros((4, 1))
    B[2:4, 0] = Mi[:, 0]
    return A, B


@pytest.mark.parametrize("k", range(4))
def test_controller_lqr_gain_with_rod_matches_scipy(make_controller_instance, cvr, k):
    import scipy.linalg
    rng = np.random.default_rng(40 + k)
    p = cf.Params(**GYM) if k == 0 else rod_params(rng, k)
    A, B = rod_linearization(p)
    # the linearization, against central differences of the closed form itself
    f = lambda x, u: np.concatenate([x[2:], cf.forward_dynamics(p, x[:2], x[2:], [u, 0.0])])  # noqa: E731
    for j in range(4):
        e = np.zeros(4)
        e[j] = 1e-6
        assert np.allclose(A[:, j], (f(e, 0.0) - f(-e, 0.0)) / 2e-6, rtol=1e-6, atol=1e-8)
    assert np.allclose(B[:, 0], (f(np.zeros(4), 1e-6) - f(np.zeros(4), -1e-6)) / 2e-6, rtol=1e-6, atol=1e-8)
    Q, R = np.diag([1.0, 10.0, 1.0, 1.0]), 0.1   # the controller's default weights
    P = scipy.linalg.solve_continuous_are(A, B, Q, np.array([[R]]))
    expected = (B.T @ P / R).ravel()
    fmu, log = make_controller_instance()
    fmu.setReal([cvr[n] for n in cf.PARAMETER_NAMES], list(p.as_array()))
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    K = np.array(fmu.getReal([cvr[f"K_{n}"] for n in ("q1", "q2", "qd1", "qd2")]))
    assert np.allclose(K, expected, rtol=1e-8, atol=0), f"FMU K = {K}, scipy K = {expected}"


def test_controller_energy_error_with_rod(make_controller_instance, cvr):
    """energy_error = 1/2 J qd2^2 + s g (cos q2 - 1): the closed-form energy of the pendulum
    (cart at rest) minus that of the upright pendulum at rest."""
    p = cf.Params(**GYM)
    fmu, _ = make_controller_instance()
    fmu.setReal([cvr[n] for n in cf.PARAMETER_NAMES], list(p.as_array()))
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    rng = np.random.default_rng(44)
    for _ in range(50):
        x = [rng.uniform(-1, 1), rng.uniform(-np.pi, np.pi), 0.0, rng.uniform(-8, 8)]
        fmu.setReal([cvr[n] for n in ("q1", "q2", "qd1", "qd2")], x)
        expected = cf.energy(p, x[:2], [0.0, x[3]]) - cf.energy(p, [0.0, 0.0], [0.0, 0.0])
        assert fmu.getReal([cvr["energy_error"]])[0] == pytest.approx(expected, rel=1e-12, abs=1e-14)


# ---- the closed loop on Gymnasium's cart-pole ------------------------------------------------------

def gymnasium_loop_values() -> dict:
    """Plant and controller both told Gymnasium's parameters; Gymnasium's force, 10 N."""
    values = {}
    for name, value in GYM.items():
        values[f"plant.{name}"] = values[f"controller.{name}"] = value
    values["controller.u_max"] = 10.0
    return values


@pytest.fixture(scope="module")
def loop_runs(fmu_path, controller_fmu_path):
    import cosim
    from cartpole_fmu import ssp_writer
    from cartpole_fmu.loops import CARTPOLE_LOOP
    from engines import libcosim_runner
    root = Path(__file__).resolve().parents[1]
    ssp = ssp_writer.build_ssp(CARTPOLE_LOOP, root / "dist")
    values = gymnasium_loop_values()
    with cosim.FmpyMaster(ssp) as master:
        runs = {"fmpy-gauss-seidel": master.run(17.0, 0.01, values, coupling="gauss-seidel"),
                "fmpy-jacobi": master.run(17.0, 0.01, values, coupling="jacobi")}
    runs["libcosim"] = libcosim_runner.run_libcosim(ssp, 17.0, 0.01, values)
    return runs


@pytest.mark.parametrize("runner", ["fmpy-gauss-seidel", "fmpy-jacobi", "libcosim"])
def test_gymnasium_cart_pole_swung_up_and_held_within_its_track(loop_runs, runner):
    """From hanging at rest (the SSP's start), 10 ms steps: caught upright within 15 s and held
    (within 0.02 rad and 0.05 rad/s, in balance mode) to the end; |tau1| <= 10 N; the cart never
    leaves Gymnasium's track, |q1| <= 2.4 m."""
    from test_cosim import assert_swings_up_and_holds
    r = loop_runs[runner]
    assert r["plant.q2"][0] == math.pi and r["plant.qd2"][0] == 0.0
    assert_swings_up_and_holds(r, catch_by=15.0, cart_limit=2.4, u_max=10.0, what=runner)


def gymnasium_random_starts(n: int = 8, seed: int = 5) -> list[dict]:
    rng = np.random.default_rng(seed)
    return [dict(q2=rng.uniform(-np.pi, np.pi), qd1=rng.uniform(-0.5, 0.5), qd2=rng.uniform(-2, 2)) for _ in range(n)]


@pytest.mark.parametrize("engine", ["fmpy-gauss-seidel", "libcosim"])
def test_gymnasium_cart_pole_from_random_states(fmu_path, controller_fmu_path, engine):
    """Not only from rest: from 8 random angles and rates, caught within 15 s, |q1| <= 2.4 m."""
    import cosim
    from cartpole_fmu import ssp_writer
    from cartpole_fmu.loops import CARTPOLE_LOOP
    from engines import libcosim_runner
    from test_cosim import assert_swings_up_and_holds
    root = Path(__file__).resolve().parents[1]
    ssp = ssp_writer.build_ssp(CARTPOLE_LOOP, root / "dist")
    with cosim.FmpyMaster(ssp) as master:
        for i, start in enumerate(gymnasium_random_starts()):
            values = {**gymnasium_loop_values(), **{f"plant.{k}": v for k, v in start.items()}}
            r = (master.run(17.0, 0.01, values) if engine == "fmpy-gauss-seidel"
                 else libcosim_runner.run_libcosim(ssp, 17.0, 0.01, values))
            assert r["plant.q2"][0] == start["q2"]
            assert_swings_up_and_holds(r, catch_by=15.0, cart_limit=2.4, u_max=10.0, what=f"start {i}: {start}")


def test_gymnasium_loop_jacobi_engines_agree(loop_runs):
    a, b = loop_runs["libcosim"], loop_runs["fmpy-jacobi"]
    for name in ("plant.q1", "plant.q2", "plant.qd1", "plant.qd2", "plant.tau1", "controller.mode"):
        assert np.max(np.abs(a[name].astype(float) - b[name].astype(float))) <= 1e-9, name


# ---- examples/gymnasium_cartpole.py ----------------------------------------------------------

def test_gymnasium_example_shows_agreement_and_accuracy(fmu_path, tmp_path):
    """The example's own numbers: from Gymnasium's states, one 20 ms step of the FMU is within
    1e-9 of the tight reference while Gymnasium's Euler step is off by > 1e-5, and the two differ
    by Gymnasium's error (to the FMU's); it writes the plot."""
    import gymnasium_cartpole as example   # examples/gymnasium_cartpole.py
    r = example.run(fmu_path, episodes=2, seed=3)
    example.main(["--fmu", str(fmu_path), "--episodes", "1", "--out", str(tmp_path)])
    local = r["local"]   # per step: |Gymnasium - ref|, |FMU - ref|, |Gymnasium - FMU|
    assert len(local) >= 10
    assert local[:, 1].max() < 1e-9 and local[:, 0].min() > 1e-5
    assert np.all(np.abs(local[:, 2] - local[:, 0]) <= local[:, 1] + 1e-15)   # triangle inequality
    for run in r["runs"]:
        assert np.array_equal(run["gym"][0], run["cs"][0])   # the same start
        assert np.max(np.abs(run["cs"] - run["ref"])) < 1e-8
    assert (tmp_path / "gymnasium.png").stat().st_size > 10_000
