"""The double inverted pendulum on a cart, dist/CartDoublePole.fmu (FMI 2.0) and
dist/fmi3/CartDoublePole.fmu: the cart-pole's Newton-Euler chain with a third joint.

References, none taken from the C code:
- tests/double_pole_reference.py, the Lagrangian of the two poles written out by hand (closed-form
  M(q), C(q, qd), gravity, friction), itself checked against the general-chain Lagrangian of
  tests/closed_form.py (M from body Jacobians, C from Christoffel symbols by complex step);
- MuJoCo: an MJCF of the same chain with explicit inertial elements, qacc of mj_forward, with and
  without joint damping;
- the linearization at upright written out by hand (double_pole_reference.upright_linearization);
- central differences and complex-step differentiation of the reference for the directional
  derivatives; energy conservation without friction.

Tolerances are those of the cart-pole's tests (test_mechanics.py, test_rod.py, test_jacobian.py):
1e-12 of the sum of the magnitudes of the terms (condition-aware for qdd = M^-1 r), 1e-9 of that
scale against MuJoCo, 1e-6 of the entry scale against central differences, 1e-9 against the
complex step.
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from fmpy import simulate_fmu

import closed_form as cf
import double_pole_reference as ref
from conftest import central_differences, mjcf_cart
from double_pole_support import DoublePoleChain, initialize_me, me_derivatives, ptr
from fmi3_support import to_continuous_time, to_step_mode, set_states, serialize, restore
from test_mechanics import assert_close, fd_scale

N_POINTS = 1200
STATES, INPUTS = ref.STATE_NAMES, ref.INPUT_NAMES
KNOWNS = STATES + INPUTS
UNKNOWNS = ("der(q1)", "der(q2)", "der(q3)", "der(qd1)", "der(qd2)", "der(qd3)", "E", "tip2_x", "tip2_y", "tip3_x",
            "tip3_y")
# the chaotic start of the energy test: pole 1 below horizontal, pole 2 folded back, spinning
CHAOTIC = dict(q2=2.0, q3=-1.0, qd2=1.0)


def random_params(rng, k: int) -> ref.Params:
    """Random parameters; the pattern of k zeroes one point mass or rod mass in four sets of five
    and both rods in one set of seven (the point-mass double pendulum)."""
    m = dict(m2=rng.uniform(0.02, 3), m3=rng.uniform(0.02, 3), m_rod2=rng.uniform(0.02, 3), m_rod3=rng.uniform(0.02, 3))
    zero = {0: "m2", 1: "m_rod2", 2: "m3", 3: "m_rod3"}.get(k % 5)
    if zero:
        m[zero] = 0.0
    if k % 7 == 6:
        m.update(m_rod2=0.0, m_rod3=0.0, m2=m["m2"] or 0.5, m3=m["m3"] or 0.5)
    return ref.Params(m1=rng.uniform(0.2, 5), l2=rng.uniform(0.1, 2), l3=rng.uniform(0.1, 2), g=rng.uniform(0, 20),
                      fp=rng.uniform(0, 2), fa2=rng.uniform(0, 2), fa3=rng.uniform(0, 2), **m)


def random_state(rng):
    q = np.array([rng.uniform(-10, 10), *rng.uniform(-4 * np.pi, 4 * np.pi, 2)])
    return q, rng.uniform(-10, 10, 3), rng.uniform(-50, 50, 3), rng.uniform(-50, 50, 3)


def random_points(seed: int, n: int = N_POINTS, per_set: int = 1):
    """(params, q, qd, qdd, tau); a new parameter set every per_set points."""
    rng = np.random.default_rng(seed)
    for k in range(n):
        if k % per_set == 0:
            p = random_params(rng, k // per_set)
        yield (p, *random_state(rng))


def qdd_scale(p, q, qd, tau, qdd) -> np.ndarray:
    M = ref.mass_matrix(p, q)
    return fd_scale(M, np.abs(tau) + ref.id_scale(p, q, qd, np.zeros(3)), qdd)


@pytest.fixture(scope="module")
def chain(test_library) -> DoublePoleChain:
    return DoublePoleChain(test_library)


# ---- the reference against the general-chain Lagrangian -----------------------------------------

def general_chain(p: ref.Params) -> dict:
    """The double pole in serial_chain.h's frames, as closed_form.chain_* takes it. Each pole's
    centre of mass s/a from its hinge and its inertia J - a (s/a)^2 about that centre (the
    parallel-axis theorem on the hinge inertia J = (m + m_rod/3) l^2)."""
    R01 = np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0]], dtype=float)
    c2, c3 = p.s2 / p.a2, p.s3 / p.a3
    I2, I3 = p.J2 - p.a2 * c2 ** 2, p.J3 - p.a3 * c3 ** 2
    return dict(type=[0, 1, 1], axis=[1, 2, 2], R0=[R01, np.eye(3), np.eye(3)],
                p0=[np.zeros(3), np.zeros(3), [p.l2, 0, 0]], mass=[p.m1, p.a2, p.a3],
                com=[np.zeros(3), [c2, 0, 0], [c3, 0, 0]],
                inertia=[np.zeros((3, 3)), np.diag([0, I2, I2]), np.diag([0, I3, I3])],
                damping=[p.fp, p.fa2, p.fa3], gravity=[-p.g, 0, 0])


def test_hand_lagrangian_is_the_general_chain_lagrangian():
    """Two independent derivations of the same mechanism agree: M, C + f, E and the tips."""
    for p, q, qd, _, _ in random_points(seed=150, n=300):
        chain_ = general_chain(p)
        M = ref.mass_matrix(p, q)
        d = np.sqrt(np.diag(M))
        assert_close(cf.chain_mass_matrix(chain_, q), M, np.outer(d, d), f"M at p={p}, q={q}")
        b, b_scale = cf.chain_bias_with_scale(chain_, q, qd)
        assert_close(ref.bias(p, q, qd), b, b_scale, f"bias at p={p}, q={q}, qd={qd}")
        assert_close(cf.chain_energy(chain_, q, qd), ref.energy(p, q, qd), ref.energy_scale(p, q, qd), "E")
        _, origins = cf.chain_poses(chain_, q)
        tips = ref.tips(p, q)
        # the end of pole 2 in the base frame: x0 up, z0 the rail
        end3 = origins[2] + cf.chain_poses(chain_, q)[0][2] @ np.array([p.l3, 0, 0])
        assert_close([end3[2], end3[0]], tips[2:], np.full(2, abs(q[0]) + p.l2 + p.l3), "tip3")
        assert_close([origins[2][2], origins[2][0]], tips[:2], np.full(2, abs(q[0]) + p.l2), "tip2")


def test_hand_linearization_is_the_complex_step_of_the_reference():
    rng = np.random.default_rng(151)
    for k in range(50):
        p = random_params(rng, k)
        A, B = ref.upright_linearization(p)

        def f(z):
            return np.concatenate([z[3:6], ref.forward_dynamics(p, z[:3], z[3:6], z[6:])])
        J = np.array([f(np.eye(9, dtype=complex)[j] * 1e-30j).imag / 1e-30 for j in range(9)]).T
        assert np.allclose(A, J[:, :6], rtol=1e-12, atol=1e-12 * np.abs(A).max())
        assert np.allclose(B, J[:, 6:], rtol=1e-12, atol=1e-12 * np.abs(B).max())


# ---- the C chain (test library) -------------------------------------------------------------------

SHAPES = pytest.mark.parametrize("any_shape", [False, True], ids=["compiled_shape", "any_shape"])


@SHAPES
def test_unit_matches_the_reference(chain, any_shape):
    """M, C + f, qdd and E of the C chain on 1200 random points with random parameters (zero point
    masses, zero rod masses, both rods massless among them): 1e-12 of the scale."""
    for p, q, qd, _, tau in random_points(seed=152):
        M, bias, qdd, E = chain.forward_dynamics(p, q, qd, tau, any_shape=any_shape)
        M_ref = ref.mass_matrix(p, q)
        d = np.sqrt(np.diag(M_ref))
        assert_close(M, M_ref, np.outer(d, d), f"M at p={p}, q={q}")
        assert_close(bias, ref.bias(p, q, qd), ref.id_scale(p, q, qd, np.zeros(3)), f"C + f at p={p}, q={q}, qd={qd}")
        qdd_ref = ref.forward_dynamics(p, q, qd, tau)
        assert_close(qdd, qdd_ref, qdd_scale(p, q, qd, tau, qdd_ref), f"qdd at p={p}, q={q}, qd={qd}, tau={tau}")
        assert_close(E, ref.energy(p, q, qd), ref.energy_scale(p, q, qd), f"E at p={p}, q={q}, qd={qd}")


def test_inverse_dynamics_is_mass_matrix_times_qdd_plus_bias(chain):
    """ID(q, qd, qdd) = M qdd + C on random points (C's M and bias, its inverse dynamics); and the
    reference's ID; M symmetric (exactly) and positive definite; forward dynamics inverts ID."""
    for p, q, qd, qdd, _ in random_points(seed=153):
        tau = chain.inverse_dynamics(p, q, qd, qdd)
        M, bias, qdd_back, _ = chain.forward_dynamics(p, q, qd, tau)
        scale = ref.id_scale(p, q, qd, qdd)
        assert_close(tau, M @ qdd + bias, scale, f"ID vs M qdd + C at p={p}, q={q}")
        assert_close(tau, ref.inverse_dynamics(p, q, qd, qdd), scale, f"ID vs reference at p={p}, q={q}")
        assert np.array_equal(M, M.T)
        assert np.all(np.linalg.eigvalsh(M) > 0)
        assert_close(qdd_back, qdd, fd_scale(M, scale, qdd), f"FD(ID(qdd)) at p={p}, q={q}")


def test_each_shape_runs_its_compiled_code_bit_for_bit(chain):
    """Both rods with mass (the defaults): cartdoublepole_algorithms; both massless: the point-mass
    set; one of each: sc_any_shape. The compiled sets give sc_any_shape's numbers, bit for bit."""
    assert chain.compiled_shape(ref.Params()) == "rods"
    assert chain.compiled_shape(ref.Params(m_rod2=0.0, m_rod3=0.0)) == "point_mass"
    assert chain.compiled_shape(ref.Params(m_rod2=0.0)) is None
    assert chain.compiled_shape(ref.Params(m_rod3=0.0)) is None
    shapes = set()
    for p, q, qd, _, tau in random_points(seed=154, n=400):
        shapes.add(chain.compiled_shape(p))
        fast, general = chain.forward_dynamics(p, q, qd, tau), chain.forward_dynamics(p, q, qd, tau, any_shape=True)
        for a, b in zip(fast, general):
            assert np.array_equal(a, b), (p, q, qd, tau)
    assert shapes == {"rods", "point_mass", None}


# ---- through FMI ------------------------------------------------------------------------------------

def check_fmu_point(p, x, tau, dx, outputs, where):
    q, qd = x[:3], x[3:]
    qdd_ref = ref.forward_dynamics(p, q, qd, tau)
    assert np.array_equal(dx[:3], qd), where
    assert_close(dx[3:], qdd_ref, qdd_scale(p, q, qd, tau, qdd_ref), f"qdd {where}")
    E, tips = outputs[0], outputs[1:]
    assert_close(E, ref.energy(p, q, qd), ref.energy_scale(p, q, qd), f"E {where}")
    assert_close(tips, ref.tips(p, q), np.full(4, abs(q[0]) + p.l2 + p.l3), f"tips {where}")


def test_fmi2_derivatives_and_outputs_match_the_reference(make_double_pole, dvr):
    """1200 points, a new random parameter set every 10: der(x) by fmi2GetDerivatives, E and the
    tips by fmi2GetReal, against the reference at 1e-12 of the scale."""
    fmu, log = make_double_pole("ME")
    outputs = [dvr[k] for k in UNKNOWNS[6:]]
    n = 0
    for k, (p, q, qd, _, tau) in enumerate(random_points(seed=155, per_set=10)):
        if k % 10 == 0:
            initialize_me(fmu, dvr, p)
        x = np.concatenate([q, qd])
        dx = me_derivatives(fmu, dvr, x, tau)
        check_fmu_point(p, x, tau, dx, np.array(fmu.getReal(outputs)), f"at p={p}, x={x}, tau={tau}")
        n += 1
    assert n == N_POINTS and not [m for s, _, m in log.messages if s >= 1], log.text()


def test_fmi3_derivatives_and_outputs_match_the_reference(make_double_pole3, dvr3):
    fmu, log = make_double_pole3("ME")
    outputs = [dvr3[k] for k in UNKNOWNS[6:]]
    dx = np.zeros(6)
    for k, (p, q, qd, _, tau) in enumerate(random_points(seed=156, n=300, per_set=10)):
        if k % 10 == 0:
            fmu.reset()
            fmu.setFloat64([dvr3[name] for name in ref.PARAMETER_NAMES], list(p.as_array()))
            to_continuous_time(fmu)
        x = np.concatenate([q, qd])
        set_states(fmu, x)
        fmu.setFloat64([dvr3[name] for name in INPUTS], list(tau))
        fmu.getContinuousStateDerivatives(ptr(dx), 6)
        check_fmu_point(p, x, tau, dx, np.array(fmu.getFloat64(outputs)), f"FMI 3.0 at p={p}, x={x}")
    assert not log.errors(), log.text()


def test_default_parameters_and_start_values(make_double_pole, dvr, double_pole_md):
    """The defaults of the issue, and the derivatives there are the reference's at the defaults."""
    start = {v.name: v.start for v in double_pole_md.modelVariables}
    expected = dict(m1=1.0, m2=0.1, m3=0.1, m_rod2=0.2, m_rod3=0.2, l2=0.5, l3=0.5, g=9.81, fp=0.1, fa2=0.005,
                    fa3=0.005, q1=0, q2=0.05, q3=0, qd1=0, qd2=0, qd3=0, tau1=0, tau2=0, tau3=0, rtol=1e-12,
                    q1_start=0, q2_start=0.05, q3_start=0, qd1_start=0, qd2_start=0, qd3_start=0)
    assert {k: float(start[k]) for k in expected} == {k: float(v) for k, v in expected.items()}
    assert all(v.initial == "exact" for v in double_pole_md.modelVariables if v.name in STATES)
    fmu, _ = make_double_pole("ME")
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    dx = np.zeros(6)
    fmu.getDerivatives(ptr(dx), 6)
    p, q = ref.Params(), np.array([0.0, 0.05, 0.0])
    qdd = ref.forward_dynamics(p, q, np.zeros(3), np.zeros(3))
    assert_close(dx[3:], qdd, qdd_scale(p, q, np.zeros(3), np.zeros(3), qdd), "defaults")
    assert qdd[1] > 0   # it falls toward +q2


# ---- MuJoCo --------------------------------------------------------------------------------------

def mjcf(p: ref.Params, damping: bool) -> str:
    """The same chain in MuJoCo (conftest.mjcf_cart), pole 2's body at the end of pole 1: each
    pole's combined body at its centre of mass s/a with J - s^2/a across it."""
    def pole(body, joint, damping_, offset, a, s, J):
        c = s / a
        return body, joint, damping_, offset, a, c, J - a * c * c
    fp, fa2, fa3 = (p.fp, p.fa2, p.fa3) if damping else (0.0, 0.0, 0.0)
    return mjcf_cart("cartdoublepole", p.g, p.m1, fp, [pole("pole1", "hinge2", fa2, 0.0, p.a2, p.s2, p.J2),
                                                       pole("pole2", "hinge3", fa3, p.l2, p.a3, p.s3, p.J3)])


@pytest.mark.parametrize("damping", [False, True], ids=["no_damping", "joint_damping"])
def test_mujoco_qacc_is_the_fmu_s_derivatives(make_double_pole, dvr, damping):
    """600 points on 30 parameter sets with rods of mass (a rotational inertia MuJoCo accepts), point
    masses zero in some: qacc of mj_forward against der(qd1..qd3), 1e-9 of the scale."""
    import mujoco
    fmu, log = make_double_pole("ME", name="mujoco")
    rng = np.random.default_rng(157 + damping)
    n = 0
    for k in range(30):
        p = random_params(rng, k)
        p = ref.Params(**{**p.as_dict(), "m_rod2": p.m_rod2 or 0.3, "m_rod3": p.m_rod3 or 0.3})
        if not damping:
            p = p.frictionless()
        model = mujoco.MjModel.from_xml_string(mjcf(p, damping))
        data = mujoco.MjData(model)
        assert model.body_mass[2] == pytest.approx(p.a2, rel=1e-15) and model.body_mass[3] == pytest.approx(p.a3,
                                                                                                             rel=1e-15)
        initialize_me(fmu, dvr, p)
        for _ in range(20):
            q, qd, _, tau = random_state(rng)
            data.qpos[:], data.qvel[:], data.qfrc_applied[:] = q, qd, tau
            mujoco.mj_forward(model, data)
            dx = me_derivatives(fmu, dvr, np.concatenate([q, qd]), tau)
            scale = qdd_scale(p, q, qd, tau, data.qacc)
            assert_close(dx[3:], data.qacc, scale, f"MuJoCo vs FMU at p={p}, q={q}, qd={qd}, tau={tau}", rtol=1e-9)
            n += 1
    assert n == 600 and not [m for s, _, m in log.messages if s >= 1], log.text()


# ---- energy, integrators -------------------------------------------------------------------------

def chaotic_run(unzipdir, fmi_type, **options):
    p = ref.Params().frictionless()
    start = {**p.as_dict(), **CHAOTIC, **options.pop("start", {})}
    r = simulate_fmu(unzipdir, fmi_type=fmi_type, start_values=start, stop_time=10.0, output_interval=0.01,
                     output=[*STATES, "E"], **options)
    return p, r


@pytest.mark.parametrize("fmi_type", ["ModelExchange", "CoSimulation"])
def test_frictionless_energy_is_conserved_from_a_chaotic_start(double_pole_unzipdir, fmi_type):
    """q2 = 2, q3 = -1, qd2 = 1, no friction, no input, 10 s: relative drift of E <= 1e-8 with ME
    (FMPy's CVode at rtol 1e-12), <= 1e-9 in CS (the FMU's explicit integrator at its default
    rtol 1e-12); E is the reference's energy of the states (1e-12 of the scale)."""
    extra = dict(relative_tolerance=1e-12) if fmi_type == "ModelExchange" else {}
    p, r = chaotic_run(double_pole_unzipdir, fmi_type, **extra)
    x = np.column_stack([r[k] for k in STATES])
    E = np.array([ref.energy(p, xi[:3], xi[3:]) for xi in x])
    scale = np.array([ref.energy_scale(p, xi[:3], xi[3:]) for xi in x])
    assert np.all(np.abs(r["E"] - E) <= 1e-12 * scale)
    E0 = ref.energy(p, [0.0, CHAOTIC["q2"], CHAOTIC["q3"]], [0.0, CHAOTIC["qd2"], 0.0])
    drift = np.max(np.abs(r["E"] - E0)) / abs(E0)
    assert drift <= (1e-8 if fmi_type == "ModelExchange" else 1e-9), drift
    # large motion: pole 1 swings through hanging (q2 = pi), pole 2 sweeps more than half a turn
    assert r["q2"].min() < np.pi < r["q2"].max() and np.ptp(r["q2"] + r["q3"]) > np.pi


def test_cs_with_cvode_agrees_with_me(double_pole_unzipdir):
    """integrator = 2 (CVODE BDF on the exact Jacobian) at its default tolerance against FMPy's ME
    CVode at rtol 1e-12, 3 s from the declared start (the poles fall and swing): within 1e-5."""
    cs = simulate_fmu(double_pole_unzipdir, fmi_type="CoSimulation", stop_time=3.0, output=list(STATES),
                      start_values={"integrator": 2})
    me = simulate_fmu(double_pole_unzipdir, fmi_type="ModelExchange", stop_time=3.0, relative_tolerance=1e-12,
                      output=list(STATES), output_interval=0.01)
    assert len(cs) == len(me)
    diff = max(np.max(np.abs(cs[n] - me[n])) for n in STATES)
    assert diff < 1e-5, diff
    assert np.max(np.abs(cs["q2"])) > 1.0


# ---- directional derivatives ---------------------------------------------------------------------

class Evaluator:
    """An FMI 2.0 ME instance in continuous-time mode: f(z) and its Jacobian, z = (x, tau)."""

    def __init__(self, fmu, vr):
        self.fmu, self.vr = fmu, vr
        self.unknown = [vr[u] for u in UNKNOWNS]
        self.known = [vr[k] for k in KNOWNS]

    def f(self, z) -> np.ndarray:
        dx = me_derivatives(self.fmu, self.vr, z[:6], z[6:])
        return np.concatenate([dx, self.fmu.getReal(self.unknown[6:])])

    def jacobian(self, z) -> np.ndarray:
        self.f(z)
        return np.array([self.fmu.getDirectionalDerivative(self.unknown, [k], [1.0]) for k in self.known]).T

    def central_differences(self, z) -> np.ndarray:
        return central_differences(self.f, z, len(UNKNOWNS))


def reference_f(p: ref.Params, z) -> np.ndarray:
    q, qd, tau = z[:3], z[3:6], z[6:]
    return np.concatenate([qd, ref.forward_dynamics(p, q, qd, tau), [ref.energy(p, q, qd)], ref.tips(p, q)])


def complex_step_jacobian(p: ref.Params, z) -> np.ndarray:
    h = 1e-30
    return np.array([reference_f(p, z + 1j * h * np.eye(len(z))[j]).imag / h for j in range(len(z))]).T


def assert_jacobian_close(J, J_ref, f, z, rtol, what) -> float:
    """Entry scale as test_jacobian.py's: max(|J_ref|, max(1, |f_i|) / max(1, |z_j|))."""
    S = np.maximum(np.abs(J_ref), np.maximum(1.0, np.abs(f))[:, None] / np.maximum(1.0, np.abs(z))[None, :])
    err = np.abs(J - J_ref) / S
    i, j = np.unravel_index(np.argmax(err), err.shape)
    assert err[i, j] <= rtol, (f"{what}: d {UNKNOWNS[i]} / d {KNOWNS[j]} = {J[i, j]!r}, reference {J_ref[i, j]!r}, "
                               f"error {err[i, j]:.3g} S")
    return float(err.max())


def jacobian_points(seed: int, n: int):
    rng = np.random.default_rng(seed)
    for k in range(n):
        p = random_params(rng, k)
        q, qd, _, tau = random_state(rng)
        yield p, np.concatenate([q, qd, tau])


@pytest.fixture
def evaluator(make_double_pole, dvr) -> Evaluator:
    fmu, _ = make_double_pole("ME", name="jacobian")
    return Evaluator(fmu, dvr)


def test_fmi2_directional_derivatives_match_central_differences_and_complex_step(evaluator):
    for p, z in jacobian_points(seed=158, n=150):
        initialize_me(evaluator.fmu, evaluator.vr, p)
        J, f = evaluator.jacobian(z), evaluator.f(z)
        assert_jacobian_close(J, evaluator.central_differences(z), f, z, 1e-6, f"central differences, p={p}, z={z}")
        assert_jacobian_close(J, complex_step_jacobian(p, z), f, z, 1e-9, f"complex step, p={p}, z={z}")


def test_fmi3_forward_and_adjoint_derivatives(make_double_pole3, dvr3):
    """FMI 3.0: the forward tangents and the adjoint give the same Jacobian, exactly, and it is the
    complex-step Jacobian of the reference (1e-9 of the entry scale)."""
    fmu, log = make_double_pole3("ME", name="jacobian3")
    knowns, unknowns = [dvr3[k] for k in KNOWNS], [dvr3[u] for u in UNKNOWNS]
    dx = np.zeros(6)
    for p, z in jacobian_points(seed=159, n=40):
        fmu.reset()
        fmu.setFloat64([dvr3[name] for name in ref.PARAMETER_NAMES], list(p.as_array()))
        to_continuous_time(fmu)
        set_states(fmu, z[:6])
        fmu.setFloat64([dvr3[name] for name in INPUTS], list(z[6:]))
        forward = np.array([fmu.getDirectionalDerivative(unknowns, knowns, list(np.eye(9)[j])) for j in range(9)]).T
        adjoint = np.array([fmu.getAdjointDerivative(unknowns, knowns, list(np.eye(11)[i]), nSensitivity=9)
                            for i in range(11)])
        assert np.array_equal(forward, adjoint)
        fmu.getContinuousStateDerivatives(ptr(dx), 6)
        f = np.concatenate([dx, fmu.getFloat64(unknowns[6:])])
        assert_jacobian_close(forward, complex_step_jacobian(p, z), f, z, 1e-9, f"FMI 3.0, p={p}, z={z}")
    assert not log.errors(), log.text()


def test_linearization_at_upright_is_the_hand_derived_one(evaluator):
    """A and B from the FMU's directional derivatives at x = 0, tau = 0 against
    double_pole_reference.upright_linearization (M(0) and the gravity stiffness written out by
    hand): 1e-12 of the largest entry of each block; frictionless, upright has unstable modes."""
    rng = np.random.default_rng(160)
    for k in range(60):
        p = ref.Params() if k == 0 else random_params(rng, k)
        if k == 1:
            p = p.frictionless()
        initialize_me(evaluator.fmu, evaluator.vr, p)
        J = evaluator.jacobian(np.zeros(9))
        A, B = J[:6, :6], J[:6, 6:]
        A_ref, B_ref = ref.upright_linearization(p)
        for X, X_ref, name in ((A, A_ref, "A"), (B, B_ref, "B")):
            assert np.all(np.abs(X - X_ref) <= 1e-12 * np.abs(X_ref).max()), f"{name} at p={p}:\n{X}\n{X_ref}"
        if p.g > 0:
            assert np.max(np.linalg.eigvals(A).real) > 0


# ---- bad input -------------------------------------------------------------------------------------

STRICT = ("m1", "l2", "l3")
NON_NEGATIVE = ("m2", "m3", "m_rod2", "m_rod3", "fp", "fa2", "fa3")
BAD = ([(name, v) for name in STRICT for v in (math.nan, math.inf, -math.inf, 0.0, -1.0)]
       + [(name, v) for name in NON_NEGATIVE for v in (math.nan, math.inf, -math.inf, -1.0, -1e-300)]
       + [("g", v) for v in (math.nan, math.inf, -math.inf)]
       + [("rtol", v) for v in (0.0, 1.0, math.nan, -1e-3)]
       + [(f"{s}_start", v) for s in STATES for v in (math.nan, math.inf)])


def errors(log) -> list[str]:
    return [m for s, _, m in log.messages if s >= 3]


def refused_at_initialization(make, vr, kind, values: dict[str, float]):
    from fmpy.fmi1 import FMICallException
    fmu, log = make(kind)
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.setReal([vr[k] for k in values], list(values.values()))
    with pytest.raises(FMICallException) as refused:
        fmu.exitInitializationMode()
    assert refused.value.status == 3
    return errors(log)


@pytest.mark.parametrize("kind", ["ME", "CS"])
@pytest.mark.parametrize("name, value", BAD, ids=[f"{n}={v:g}" for n, v in BAD])
def test_bad_parameter_refused_naming_it(make_double_pole, dvr, kind, name, value):
    (message,) = refused_at_initialization(make_double_pole, dvr, kind, {name: value})
    shown = "-?nan" if math.isnan(value) else re.escape("%g" % value)
    assert re.search(rf"fmi2ExitInitializationMode.*parameter {name} = {shown} is invalid", message), message


@pytest.mark.parametrize("kind", ["ME", "CS"])
@pytest.mark.parametrize("pole, m, m_rod", [(1, "m2", "m_rod2"), (2, "m3", "m_rod3")])
def test_pole_without_mass_refused_naming_both(make_double_pole, dvr, kind, pole, m, m_rod):
    (message,) = refused_at_initialization(make_double_pole, dvr, kind, {m: 0.0, m_rod: -0.0})
    assert re.search(rf"parameters {m} = -?0 and {m_rod} = -?0 are invalid: pole {pole} has no mass", message), message


def test_every_invalid_parameter_is_named_at_once(make_double_pole, dvr):
    messages = refused_at_initialization(make_double_pole, dvr, "ME", {"m1": -1.0, "l3": 0.0, "fa2": math.nan})
    assert [re.search(r"parameter (\w+) =", m).group(1) for m in messages] == ["m1", "l3", "fa2"]


@pytest.mark.parametrize("values", [dict(m_rod3=1e300, l3=1e10), dict(m3=1e300, l2=1e10), dict(m2=1e-300, m_rod2=0.0,
                                                                                                 l2=1e-20)],
                         ids=["rod3_overflows", "pole2_on_pole1_overflows", "pole1_inertia_underflows"])
def test_out_of_range_products_refused(make_double_pole, dvr, values):
    (message,) = refused_at_initialization(make_double_pole, dvr, "ME", values)
    assert "out of range" in message and all(f"{k} = {v:g}" in message for k, v in values.items()), message


@pytest.mark.parametrize("kind", ["ME", "CS"])
def test_out_of_range_integrator_refused(make_double_pole, double_pole_md, kind):
    from fmpy.fmi1 import FMICallException
    integrator = next(v.valueReference for v in double_pole_md.modelVariables if v.name == "integrator")
    fmu, log = make_double_pole(kind)
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    with pytest.raises(FMICallException):
        fmu.setInteger([integrator], [3])
        fmu.exitInitializationMode()
    assert any("integrator" in m for m in errors(log)), log.text()


def test_non_finite_states_and_inputs_refused(make_double_pole, dvr):
    from fmpy.fmi1 import FMICallException
    fmu, log = make_double_pole("ME")
    initialize_me(fmu, dvr, ref.Params())
    for name in ("tau1", "tau2", "tau3"):
        log.clear()
        with pytest.raises(FMICallException):
            fmu.setReal([dvr[name]], [math.nan])
        assert any(name in m for m in errors(log)), log.text()
    x = np.array([0.0, 0.1, 0.2, math.inf, 0.0, 0.0])
    log.clear()
    with pytest.raises(FMICallException):
        fmu.setContinuousStates(ptr(x), 6)
    assert errors(log), log.text()


# ---- FMU state ---------------------------------------------------------------------------------------

@pytest.mark.parametrize("integrator", [1, 2], ids=["explicit", "cvode"])
def test_fmi2_state_round_trip_continues_bit_for_bit(make_double_pole, dvr, double_pole_md, integrator):
    """A CS instance saved after 0.5 s of the chaotic motion, serialized and restored into another
    instance, continues exactly as the one that saved it."""
    vr_int = next(v.valueReference for v in double_pole_md.modelVariables if v.name == "integrator")
    a, log = make_double_pole("CS", name="a")
    b, _ = make_double_pole("CS", name="b", logger=log)
    for fmu in (a, b):
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.setReal([dvr[k] for k in CHAOTIC], list(CHAOTIC.values()))
        fmu.setInteger([vr_int], [integrator])
        fmu.exitInitializationMode()
    t = 0.0
    for _ in range(50):
        a.setReal([dvr["tau1"]], [math.sin(7 * t)])
        a.doStep(t, 0.01)
        t += 0.01
    state = a.getFMUstate()
    data = a.serializeFMUstate(state)
    a.freeFMUstate(state)
    restored = b.deSerializeFMUstate(data)
    b.setFMUstate(restored)
    b.freeFMUstate(restored)
    outputs = [dvr[k] for k in (*STATES, "E", "tip3_x", "tip3_y")]
    assert b.getReal(outputs) == a.getReal(outputs)
    t0 = t
    runs = []
    for fmu in (a, b):
        t = t0
        for _ in range(50):
            fmu.setReal([dvr["tau1"]], [math.sin(7 * t)])
            fmu.doStep(t, 0.01)
            t += 0.01
        runs.append(fmu.getReal(outputs))
    assert runs[0] == runs[1]
    assert not errors(log), log.text()


def test_fmi3_state_round_trip(make_double_pole3, dvr3):
    a, log = make_double_pole3("CS", name="a3")
    b, _ = make_double_pole3("CS", name="b3", log=log)
    start = {dvr3[k]: v for k, v in CHAOTIC.items()}
    for fmu in (a, b):
        to_step_mode(fmu, start)
    t = 0.0
    for _ in range(30):
        a.doStep(t, 0.01)
        t += 0.01
    data = serialize(a)
    restore(b, data)
    outputs = [dvr3[k] for k in (*STATES, "E")]
    for fmu in (a, b):
        for k in range(30):
            fmu.doStep(t + 0.01 * k, 0.01)
    assert a.getFloat64(outputs) == b.getFloat64(outputs)
    assert not log.errors(), log.text()


# ---- the FMUs as an importer sees them ---------------------------------------------------------------

def test_fmpy_validates_both_fmus(double_pole_path, double_pole3_path):
    from fmpy.validation import validate_fmu
    assert validate_fmu(str(double_pole_path)) == []
    assert validate_fmu(str(double_pole3_path)) == []


def test_model_description_declares_the_issue_s_interface(double_pole_md):
    md = double_pole_md
    assert md.modelName == "CartDoublePole"
    assert md.modelExchange.modelIdentifier == md.coSimulation.modelIdentifier == "CartDoublePole"
    assert md.modelExchange.providesDirectionalDerivative and md.coSimulation.canSerializeFMUstate
    by_name = {v.name: v for v in md.modelVariables}
    assert [d.variable.derivative.name for d in md.derivatives] == list(STATES)
    for name in ref.PARAMETER_NAMES:
        assert by_name[name].causality == "parameter"
    for name in INPUTS:
        assert by_name[name].causality == "input"
    for name in ("E", "tip2_x", "tip2_y", "tip3_x", "tip3_y", *STATES):
        assert by_name[name].causality == "output"
    units = dict(m1="kg", l2="m", g="m/s2", fp="N.s/m", fa2="N.m.s/rad", q2="rad", qd1="m/s", tau1="N", tau3="N.m",
                 E="J", tip3_y="m")
    assert {k: by_name[k].unit for k in units} == units


def test_declared_dependencies_are_the_jacobian_s_structure(evaluator, double_pole_md):
    """ModelStructure: every entry of the Jacobian that is not declared is zero (exactly, or to
    1e-12 of the entry scale for q1, which enters the dynamics only through rounding: gravity is
    rotated into the joint frames and back), and every declared one is non-zero somewhere."""
    by_vr = {v.valueReference: v.name for v in double_pole_md.modelVariables if v.type == "Real"}
    declared = {}
    for unknown in [*double_pole_md.outputs, *double_pole_md.derivatives]:
        declared[unknown.variable.name] = {d.name for d in unknown.dependencies}
    seen = np.zeros((len(UNKNOWNS), len(KNOWNS)), dtype=bool)
    for p, z in jacobian_points(seed=161, n=20):
        initialize_me(evaluator.fmu, evaluator.vr, p)
        J, f = evaluator.jacobian(z), evaluator.f(z)
        S = np.maximum(np.abs(J), np.maximum(1.0, np.abs(f))[:, None] / np.maximum(1.0, np.abs(z))[None, :])
        for i, u in enumerate(UNKNOWNS):
            for j, k in enumerate(KNOWNS):
                if k in declared[u]:
                    seen[i, j] |= J[i, j] != 0.0
                elif k == "q1":
                    assert abs(J[i, j]) <= 1e-12 * S[i, j], (u, k, J[i, j])
                else:
                    assert J[i, j] == 0.0, (u, k, J[i, j])
    expected = np.array([[k in declared[u] for k in KNOWNS] for u in UNKNOWNS])
    assert np.array_equal(seen, expected), [(UNKNOWNS[i], KNOWNS[j]) for i, j in zip(*np.nonzero(seen != expected))]
    assert set(by_vr.values()) >= set(UNKNOWNS)


def test_fmi3_refuses_a_bad_parameter_naming_it(make_double_pole3, dvr3):
    fmu, log = make_double_pole3("CS", name="bad3")
    fmu.setFloat64([dvr3["l3"]], [-0.5])
    with pytest.raises(Exception):
        fmu.enterInitializationMode(startTime=0.0)
        fmu.exitInitializationMode()
    (message,) = log.errors()
    assert re.search(r"fmi3ExitInitializationMode.*parameter l3 = -0.5 is invalid", message), message


def test_overflowing_state_refused_with_a_message_not_a_nan(make_double_pole, dvr):
    """Finite but huge velocities overflow the centrifugal terms: fmi2GetDerivatives refuses with
    the state in the message and hands out nothing (no NaN)."""
    from fmpy.fmi1 import FMICallException
    fmu, log = make_double_pole("ME")
    initialize_me(fmu, dvr, ref.Params())
    huge = np.array([0.0, 0.3, -0.2, 0.0, 1e160, 1e160])
    dx = np.full(6, 7.0)
    fmu.setContinuousStates(ptr(huge), 6)
    with pytest.raises(FMICallException):
        fmu.getDerivatives(ptr(dx), 6)
    assert np.all(dx == 7.0)
    (message,) = errors(log)
    assert "not finite" in message and "qd2 = 1e+160" in message, message
