"""Analytic directional derivatives (fmi2GetDirectionalDerivative, tangent Newton-Euler in C)
of der(q1) ... der(qd2), E, tip_x, tip_y with respect to the states q1 q2 qd1 qd2 and the
inputs tau1 tau2.

References, none of them taken from the C code:
- central differences of the same FMU quantities (fmi2GetDerivatives / fmi2GetReal);
- complex-step differentiation of the closed form of docs/model.md (tests/closed_form.py), which
  is exact to rounding: f(x + i h) = f(x) + i h f'(x) + O(h^2) with h = 1e-30 has no
  subtractive cancellation, so Im f(x + i h) / h is f'(x) to a few ulps;
- the linearization at the upright equilibrium derived by hand from docs/model.md.

Scale of an entry. J_ij = d f_i / d z_j mixes units (m, rad, m/s, N, J ...) and ranges
over many orders of magnitude, and many entries vanish (d der(q1) / d q2 = 0, d qdd / d q1
= 0 ...). Every comparison below is therefore relative to

    S_ij = max(|J_ij|, max(1, |f_i|) / max(1, |z_j|)),

the size of the entry in relative coordinates (the derivative of f_i/|f_i| with respect
to z_j/|z_j|, floored at 1 for values below unit size). It is the natural error scale of
any evaluation of the derivative: the rounding of f_i is ~eps |f_i|, that of z_j ~eps |z_j|.
An O(1) error of any term of J (a wrong sign, a missing term, a swapped index) is O(S_ij).

Central differences, step h_j = 1e-6 max(1, |z_j|): truncation error ~h^2 |f'''| / 6 (with
|z_j| <= ~13 and third derivatives of the size of the values, < 1e-10 S), rounding error
~eps |f_i| / h_j = 2.2e-10 |f_i| / max(1, |z_j|) <= 2.2e-10 S_ij. A tolerance of 1e-6 S_ij
leaves a factor of >1000 for the rounding of f inside the FMU (measured: worst 6e-9 over
3000 random points). A floor of 1 alone (|J - J_fd| <= 1e-6 max(1, |J_fd|)) is not a sound
bound: for l = 0.1, m2 = 0.05, qdd2 reaches 1e4..1e5 and the differencing noise alone is
eps 1e5 / 1e-6 = 2e-5 absolute, whatever the entry.

Complex step: both sides are exact to rounding, so 1e-9 S_ij (measured: worst 5e-14).
"""

from __future__ import annotations

from ctypes import POINTER, c_double, c_size_t, c_uint

import numpy as np
import pytest
from fmpy import simulate_fmu
from fmpy.fmi1 import FMICallException

import closed_form as cf
from conftest import central_differences

STATES = ("q1", "q2", "qd1", "qd2")
INPUTS = ("tau1", "tau2")
KNOWNS = STATES + INPUTS
UNKNOWNS = ("der(q1)", "der(q2)", "der(qd1)", "der(qd2)", "E", "tip_x", "tip_y")
N_POINTS = 200
FMI2_OK, FMI2_ERROR = 0, 3


def _ptr(a: np.ndarray):
    return a.ctypes.data_as(POINTER(c_double))


def random_params(rng) -> cf.Params:
    return cf.Params(m1=rng.uniform(0.2, 5), m2=rng.uniform(0.05, 3), l=rng.uniform(0.1, 2),
                     g=rng.uniform(0, 20), fp=rng.uniform(0, 2), fa=rng.uniform(0, 2))


def random_points(seed: int, n: int = N_POINTS):
    """(params, z = [q1, q2, qd1, qd2, tau1, tau2]): positions up to 10 m, angles four turns
    each way, velocities up to 20, forces and torques up to 50."""
    rng = np.random.default_rng(seed)
    for _ in range(n):
        p = random_params(rng)
        z = np.concatenate([[rng.uniform(-10, 10), rng.uniform(-4 * np.pi, 4 * np.pi)],
                            rng.uniform(-20, 20, 2), rng.uniform(-50, 50, 2)])
        yield p, z


def status_of(call, *args) -> int:
    try:
        return call(*args)
    except FMICallException as e:
        return e.status


class Evaluator:
    """An ME instance in continuous-time mode: f(z) and J(z) through the FMI API."""

    def __init__(self, fmu, vr):
        self.fmu, self.vr = fmu, vr
        self.unknown_vr = [vr[u] for u in UNKNOWNS]
        self.known_vr = [vr[k] for k in KNOWNS]
        self.x, self.dx = np.zeros(4), np.zeros(4)

    def initialize(self, p: cf.Params):
        fmu, vr = self.fmu, self.vr
        fmu.reset()
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.setReal([vr[k] for k in cf.PARAMETER_NAMES], list(p.as_array()))
        fmu.exitInitializationMode()
        fmu.newDiscreteStates()
        fmu.enterContinuousTimeMode()

    def set(self, z):
        self.x[:] = z[:4]
        self.fmu.setContinuousStates(_ptr(self.x), 4)
        self.fmu.setReal([self.vr["tau1"], self.vr["tau2"]], [float(z[4]), float(z[5])])

    def f(self, z) -> np.ndarray:
        """der(x) by fmi2GetDerivatives, E and the tip by fmi2GetReal."""
        self.set(z)
        self.fmu.getDerivatives(_ptr(self.dx), 4)
        return np.concatenate([self.dx, self.fmu.getReal(self.unknown_vr[4:])])

    def jacobian(self, z=None) -> np.ndarray:
        """7 x 6, one directional derivative per known (unit seed)."""
        if z is not None:
            self.set(z)
        return np.array([self.fmu.getDirectionalDerivative(self.unknown_vr, [k], [1.0])
                         for k in self.known_vr]).T

    def central_differences(self, z) -> np.ndarray:
        return central_differences(self.f, z, len(UNKNOWNS))


@pytest.fixture
def evaluator(make_instance, vr) -> Evaluator:
    fmu, _ = make_instance("ME", name="jacobian")
    return Evaluator(fmu, vr)


def entry_scale(J_ref, f, z) -> np.ndarray:
    """S_ij of the module docstring."""
    return np.maximum(np.abs(J_ref), np.maximum(1.0, np.abs(f))[:, None] / np.maximum(1.0, np.abs(z))[None, :])


def assert_jacobian_close(J, J_ref, f, z, rtol, what):
    S = entry_scale(J_ref, f, z)
    err = np.abs(J - J_ref) / S
    i, j = np.unravel_index(np.argmax(err), err.shape)
    assert err[i, j] <= rtol, (f"{what}: d {UNKNOWNS[i]} / d {KNOWNS[j]} = {J[i, j]!r}, reference {J_ref[i, j]!r}, "
                               f"error {err[i, j]:.3g} S (S = {S[i, j]:.3g}) > {rtol:g} S")
    return float(err.max())


# ---------------------------------------------------------------------------
# closed form (docs/model.md via tests/closed_form.py), complex-step differentiated
# ---------------------------------------------------------------------------


def closed_form_f(p: cf.Params, z) -> np.ndarray:
    """[der(q1), der(q2), der(qd1), der(qd2), E, tip_x, tip_y] from the closed form; works
    for complex z (closed_form's M, C + f, E and tip are polynomials in sin, cos and z)."""
    q, qd, tau = z[:2], z[2:4], z[4:6]
    qdd = np.linalg.solve(cf.mass_matrix(p, q), tau - cf.bias(p, q, qd))
    tip_x, tip_y = cf.tip(p, q)
    return np.array([qd[0], qd[1], qdd[0], qdd[1], cf.energy(p, q, qd), tip_x, tip_y])


def complex_step_jacobian(p: cf.Params, z) -> np.ndarray:
    h = 1e-30
    J = np.zeros((len(UNKNOWNS), len(KNOWNS)))
    for j in range(len(KNOWNS)):
        zc = z.astype(complex)
        zc[j] += 1j * h
        J[:, j] = closed_form_f(p, zc).imag / h
    return J


def test_closed_form_helper_is_the_spec():
    """closed_form_f (real part) is closed_form's forward dynamics, energy and tip."""
    for p, z in random_points(seed=5, n=20):
        f = closed_form_f(p, z)
        qdd = cf.forward_dynamics(p, z[:2], z[2:4], z[4:])
        assert np.allclose(f[2:4], qdd, rtol=1e-12, atol=1e-12 * np.abs(qdd).max())
        assert f[4] == cf.energy(p, z[:2], z[2:4])
        assert (f[5], f[6]) == cf.tip(p, z[:2])
        # and complex step is exact where the derivative is known by hand: d tip_y / d q2 = -l sin q2
        assert complex_step_jacobian(p, z)[6, 1] == pytest.approx(-p.l * np.sin(z[1]), rel=1e-15)


# ---------------------------------------------------------------------------
# random points
# ---------------------------------------------------------------------------


def test_jacobian_matches_central_differences(evaluator):
    worst, n = 0.0, 0
    for p, z in random_points(seed=1):
        evaluator.initialize(p)
        J = evaluator.jacobian(z)
        f = evaluator.f(z)
        J_fd = evaluator.central_differences(z)
        worst = max(worst, assert_jacobian_close(J, J_fd, f, z, 1e-6, f"p={p}, z={z}"))
        n += 1
    assert n >= 200 and worst < 1e-6


def test_jacobian_matches_complex_step_of_the_closed_form(evaluator):
    worst, n = 0.0, 0
    for p, z in random_points(seed=2):
        evaluator.initialize(p)
        J = evaluator.jacobian(z)
        f = evaluator.f(z)
        worst = max(worst, assert_jacobian_close(J, complex_step_jacobian(p, z), f, z, 1e-9, f"p={p}, z={z}"))
        n += 1
    assert n >= 200 and worst < 1e-9


def test_structure_of_the_jacobian(evaluator):
    """der(q) = qd copies the seed (exactly); the inputs enter neither E nor the tip, and the
    tip does not depend on the velocities (exactly: no such term exists in the tangent pass);
    q1 enters nothing but tip_x (translation invariance of a horizontal rail), to rounding:
    the Newton-Euler pass rotates gravity into the joint frames and back, so the rail
    component of the weight is ~eps m g rather than 0 (hence 1e-12 S, not equality)."""
    for p, z in random_points(seed=3, n=20):
        evaluator.initialize(p)
        J = evaluator.jacobian(z)
        S = entry_scale(J, evaluator.f(z), z)
        assert np.array_equal(J[0:2, :], np.array([[0, 0, 1, 0, 0, 0], [0, 0, 0, 1, 0, 0]], dtype=float))
        assert np.array_equal(J[4:, 4:], np.zeros((3, 2)))
        assert np.array_equal(J[5:, 2:4], np.zeros((2, 2)))
        assert J[5, 0] == 1.0
        rows = [2, 3, 4, 6]
        assert np.all(np.abs(J[rows, 0]) <= 1e-12 * S[rows, 0]), J[rows, 0]


# ---------------------------------------------------------------------------
# linearization at the upright equilibrium
# ---------------------------------------------------------------------------


def closed_form_linearization(p: cf.Params):
    """A, B of x' = A x + B tau at q = 0, qd = 0, tau = 0, from docs/model.md by hand: at the
    equilibrium qdd = 0 and sin q2 = 0, so only -C's gravity row (d/dq2 of m2 g l sin q2 =
    m2 g l) and the friction survive; M's own dependence on q2 multiplies qdd = 0."""
    M0 = np.array([[p.m1 + p.m2, p.m2 * p.l], [p.m2 * p.l, p.m2 * p.l ** 2]])
    Minv = np.linalg.inv(M0)
    A = np.zeros((4, 4))
    A[0:2, 2:4] = np.eye(2)
    A[2:4, 0:2] = Minv @ np.array([[0.0, 0.0], [0.0, p.m2 * p.g * p.l]])
    A[2:4, 2:4] = -Minv @ np.diag([p.fp, p.fa])
    B = np.zeros((4, 2))
    B[2:4, :] = Minv
    return A, B


def assert_matrix_close(X, X_ref, rtol, what):
    """Entrywise, relative to the entry or, for entries that vanish, to the largest entry
    of the same row (the terms of that equation)."""
    row = np.abs(X_ref).max(axis=1, keepdims=True)
    zero_rows = row[:, 0] == 0
    # rows that vanish in the reference (B's der(q) rows) must vanish exactly
    assert np.array_equal(X[zero_rows], X_ref[zero_rows]), f"{what}: {X} vs {X_ref}"
    scale = np.maximum(np.abs(X_ref), row)[~zero_rows]
    err = np.abs(X - X_ref)[~zero_rows] / scale
    assert err.max() <= rtol, f"{what}: {X} vs {X_ref}, relative errors {err}"


def linearization_params(rng, n, frictionless=False):
    for k in range(n):
        p = random_params(rng) if k else cf.Params()  # the defaults first
        if frictionless:
            # g > 0: with g = 0 the upright is not unstable
            p = cf.Params(m1=p.m1, m2=p.m2, l=p.l, g=max(p.g, 0.5), fp=0.0, fa=0.0)
        yield p


def test_linearization_at_upright_matches_closed_form(evaluator):
    """1e-12: A and B are rational in the parameters here (no trigonometry left), so the
    FMU's tangent pass and numpy's 2x2 inverse agree to a few dozen ulps."""
    rng = np.random.default_rng(6)
    for p in linearization_params(rng, 30):
        evaluator.initialize(p)
        J = evaluator.jacobian(np.zeros(6))
        A_ref, B_ref = closed_form_linearization(p)
        assert_matrix_close(J[:4, :4], A_ref, 1e-12, f"A at p={p}")
        assert_matrix_close(J[:4, 4:], B_ref, 1e-12, f"B at p={p}")
        # the equilibrium really is one: der(x) = 0
        assert np.array_equal(evaluator.f(np.zeros(6))[:4], np.zeros(4))


def test_frictionless_upright_has_exactly_one_unstable_eigenvalue(evaluator):
    """Frictionless, det(lambda I - A) = lambda^2 (lambda^2 - (m1+m2) g / (m1 l)): the
    eigenvalues are 0, 0 and +-sqrt((m1+m2) g / (m1 l)). 1e-10 relative: an eigenvalue of a
    4 x 4 real matrix from LAPACK, well separated from the others (the double 0 does not
    perturb the simple +lambda beyond rounding)."""
    rng = np.random.default_rng(7)
    for p in linearization_params(rng, 30, frictionless=True):
        evaluator.initialize(p)
        A = evaluator.jacobian(np.zeros(6))[:4, :4]
        lam_ref = np.sqrt((p.m1 + p.m2) * p.g / (p.m1 * p.l))
        eig = np.linalg.eigvals(A)
        unstable = eig[eig.real > 1e-6 * lam_ref]
        assert len(unstable) == 1, f"p={p}: eigenvalues {eig}"
        assert abs(unstable[0].imag) <= 1e-12 * lam_ref
        assert abs(unstable[0].real - lam_ref) <= 1e-10 * lam_ref, f"p={p}: {unstable[0]} vs {lam_ref}"
        # and the stable mirror image
        assert np.min(np.abs(eig + lam_ref)) <= 1e-10 * lam_ref


# ---------------------------------------------------------------------------
# several knowns, refused seeds
# ---------------------------------------------------------------------------


def test_several_knowns_at_once_is_the_sum_of_single_ones(evaluator):
    """J v with all six knowns seeded at once equals sum_j v_j J e_j up to rounding (1e-12 of
    the scale sum_j |v_j| S_ij of the terms that are summed); scaling the seed by 2 scales
    the result by exactly 2 (the tangent pass is linear in the seed, multiplications by 2 are
    exact); the order of the knowns does not matter."""
    rng = np.random.default_rng(8)
    for p, z in random_points(seed=4, n=40):
        evaluator.initialize(p)
        J = evaluator.jacobian(z)
        f = evaluator.f(z)
        S = entry_scale(J, f, z)
        v = rng.uniform(-3, 3, 6)
        fmu, known, unknown = evaluator.fmu, evaluator.known_vr, evaluator.unknown_vr
        Jv = np.array(fmu.getDirectionalDerivative(unknown, known, list(v)))
        scale = np.abs(v) @ S.T
        assert np.all(np.abs(Jv - J @ v) <= 1e-12 * scale), (Jv, J @ v)
        assert np.array_equal(np.array(fmu.getDirectionalDerivative(unknown, known, list(2 * v))), 2 * Jv)
        order = rng.permutation(6)
        Jv_perm = np.array(fmu.getDirectionalDerivative(unknown, [known[k] for k in order], list(v[order])))
        assert np.all(np.abs(Jv_perm - Jv) <= 1e-12 * scale)
        # a subset of the knowns, and unknowns in another order
        sub = [0, 3, 5]
        Jsub = np.array(fmu.getDirectionalDerivative(unknown[::-1], [known[k] for k in sub], list(v[sub])))
        assert np.all(np.abs(Jsub[::-1] - J[:, sub] @ v[sub]) <= 1e-12 * (np.abs(v[sub]) @ S[:, sub].T))


def raw_directional_derivative(fmu, unknown, known, seed):
    u = (c_uint * max(1, len(unknown)))(*unknown)
    k = (c_uint * max(1, len(known)))(*known)
    dv = (c_double * max(1, len(seed)))(*seed)
    out = (c_double * max(1, len(unknown)))()
    st = status_of(fmu.fmi2GetDirectionalDerivative, fmu.component, u, c_size_t(len(unknown)), k,
                   c_size_t(len(known)), dv, out)
    return st, list(out)[:len(unknown)]


def test_seeds_that_are_not_states_or_inputs_are_refused(make_instance, vr):
    fmu, log = make_instance("ME", name="refusals")
    ev = Evaluator(fmu, vr)
    ev.initialize(cf.Params())
    z = np.array([0.3, 0.4, -1.0, 2.0, 5.0, -0.5])
    J_before = ev.jacobian(z)
    unknown = ev.unknown_vr
    cases = [
        ("parameter m1 as known", unknown, [vr["m1"]], [1.0], "not a continuous state or input"),
        ("parameter g among valid knowns", unknown, [vr["q2"], vr["g"]], [1.0, 1.0], "not a continuous state"),
        ("unknown vr 9999 as known", unknown, [9999], [1.0], "known vr 9999"),
        ("output E as known", unknown, [vr["E"]], [1.0], "not a continuous state or input"),
        ("derivative der(q1) as known", unknown, [vr["der(q1)"]], [1.0], "not a continuous state or input"),
        ("unknown vr 9999 as unknown", [vr["E"], 9999], [vr["q2"]], [1.0], "unknown Real value reference 9999"),
        ("NaN seed", unknown, [vr["q2"]], [float("nan")], "not finite"),
        ("infinite seed", unknown, [vr["tau1"]], [float("inf")], "not finite"),
    ]
    for label, u, k, seed, expected in cases:
        log.clear()
        st, _ = raw_directional_derivative(fmu, u, k, seed)
        assert st == FMI2_ERROR, label
        msgs = [m for s, _, m in log.messages if s == FMI2_ERROR]
        assert len(msgs) == 1 and expected in msgs[0], f"{label}: {log.text()}"
        assert "fmi2GetDirectionalDerivative" in msgs[0]
    # NULL arrays with non-zero counts
    log.clear()
    out = (c_double * 7)()
    assert status_of(fmu.fmi2GetDirectionalDerivative, fmu.component, None, 7, None, 1, None, out) == FMI2_ERROR
    assert "NULL" in log.text()
    # nothing broke: same Jacobian, bit for bit, and the instance is not in the error state
    assert np.array_equal(ev.jacobian(z), J_before)
    # nKnown = 0 is a valid call: the derivative along the zero direction
    st, d = raw_directional_derivative(fmu, unknown, [], [])
    assert st == FMI2_OK and d == [0.0] * 7


# ---------------------------------------------------------------------------
# Co-Simulation
# ---------------------------------------------------------------------------


def test_cs_jacobian_is_available_after_initialization(make_instance, vr, evaluator):
    """In CS there is no fmi2SetContinuousStates: the Jacobian is at the instance's current
    states and inputs, in initialization mode, after initialization and after steps. It is
    the same computation as in ME, so it must agree bit for bit with an ME instance at the
    same point; and it matches the closed form (complex step, 1e-9 S)."""
    from conftest import LogCapture

    log = LogCapture()  # shared by both instances: FMPy's logger proxy is process-global
    cs, _ = make_instance("CS", name="cs-jacobian", logger=log)
    # (the evaluator's instance was made before, so its messages land here as well)
    rng = np.random.default_rng(9)
    p = random_params(rng)
    z0 = np.array([0.5, 2.0, -1.0, 3.0, 4.0, -0.3])
    unknown = [vr[u] for u in UNKNOWNS]
    known = [vr[k] for k in KNOWNS]

    def cs_jacobian():
        return np.array([cs.getDirectionalDerivative(unknown, [k], [1.0]) for k in known]).T

    # refused before initialization (FMI 2.0: not in the instantiated state)
    assert raw_directional_derivative(cs, unknown, known[:1], [1.0])[0] == FMI2_ERROR
    assert "illegal call sequence" in log.text()
    cs.setupExperiment(startTime=0.0)
    cs.enterInitializationMode()
    cs.setReal([vr[k] for k in cf.PARAMETER_NAMES], list(p.as_array()))
    cs.setReal([vr[k] for k in STATES + INPUTS], list(z0))
    J_init = cs_jacobian()  # the parameters just set are applied first
    assert_jacobian_close(J_init, complex_step_jacobian(p, z0), closed_form_f(p, z0), z0, 1e-9, "CS init mode")
    cs.exitInitializationMode()
    assert np.array_equal(cs_jacobian(), J_init)
    evaluator.initialize(p)
    t = 0.0
    for step in range(5):
        z = np.array(cs.getReal([vr[k] for k in STATES + INPUTS]))
        J_cs = cs_jacobian()
        assert np.array_equal(J_cs, evaluator.jacobian(z)), f"step {step}"
        assert_jacobian_close(J_cs, complex_step_jacobian(p, z), closed_form_f(p, z), z, 1e-9, f"CS step {step}")
        cs.setReal([vr["tau1"], vr["tau2"]], list(rng.uniform(-10, 10, 2)))
        cs.doStep(t, 0.05)
        t += 0.05
    assert not [m for s, _, m in log.messages if s == FMI2_ERROR and "illegal" not in m], log.text()


def test_cs_with_cvode_agrees_with_me(unzipdir):
    """integrator = 2 (CVODE BDF, Newton iteration on the analytic Jacobian) at its default tolerance
    against FMPy's ME CVode at rtol 1e-12, 10 s from the declared start: the same trajectory to 1e-5,
    far below the O(1e-2 .. 1) difference of a wrong one. This checks the CVODE path end to end; a
    wrong Jacobian alone would not show here (Newton converges anyway on this non-stiff set): that is
    test_integrators.py::test_cvode_newton_iteration_converges_with_the_analytic_jacobian, on a stiff
    set where the Jacobian decides whether Newton converges."""
    names = list(STATES)
    cs = simulate_fmu(unzipdir, fmi_type="CoSimulation", stop_time=10.0, output=names,
                      start_values={"integrator": 2})
    me = simulate_fmu(unzipdir, fmi_type="ModelExchange", stop_time=10.0, relative_tolerance=1e-12, output=names,
                      output_interval=0.01)
    assert len(cs) == len(me) and cs["time"][-1] == pytest.approx(10.0)
    assert np.allclose(cs["time"], me["time"], rtol=0, atol=1e-9)
    diff = max(np.max(np.abs(cs[n] - me[n])) for n in names)
    assert diff < 1e-5, diff
    # and the pendulum really moved: it fell from q2 = 0.1 (not a trivially constant run)
    assert np.max(np.abs(cs["q2"])) > 1.0
