"""The explicit integrator's error estimate (fmu_src/framework/ode_explicit.c, Dormand-Prince
5(4)) tested by itself, through tests/c/ode_explicit_shim.c compiled here, and the work it makes
the integrator do.

An accuracy test cannot see a wrong estimate: a wrong estimate that is too large only makes the
steps smaller, and the results stay accurate. So:

- per step, the estimate y_5 - y_4 is the true local error of the embedded 4th-order solution
  (the closed form, or DOP853 at 1e-13, minus y_4 from the published tableau, Hairer, Norsett,
  Wanner, "Solving ODEs I", table II.5.2), and it scales as h^5 while the 5th-order solution that
  is carried on is closer to the truth than the estimate says;
- on y' = -y the estimate is K h^5 y with K = -97/120000 (the stability polynomials of the pair),
  so the controller, which settles where the weighted error is 0.9^(1/0.13) (its PI law), takes
  T / h* steps of h* = (0.4446 rtol / |K|)^(1/5), and six right-hand sides per step;
- the FMU on the cart-pole in one 10 s step: steps and right-hand sides per simulated second
  (log category logIntegrator) against scipy's RK45 (the same pair and error norm, a plain
  I-controller that settles at 0.9^5: 6 % longer steps) at the same tolerances.
"""

from __future__ import annotations

import ctypes
import math
import os
import re
import shutil
import subprocess
from fractions import Fraction as Fr

import numpy as np
import pytest
from fmpy import extract, read_model_description
from scipy.integrate import solve_ivp

import closed_form as cf
from conftest import ROOT, instantiate

# ---- the published tableau (Hairer, Norsett, Wanner, table II.5.2), for the reference y_4 ----

C_NODES = [Fr(0), Fr(1, 5), Fr(3, 10), Fr(4, 5), Fr(8, 9), Fr(1), Fr(1)]
A = [[], [Fr(1, 5)], [Fr(3, 40), Fr(9, 40)], [Fr(44, 45), Fr(-56, 15), Fr(32, 9)],
     [Fr(19372, 6561), Fr(-25360, 2187), Fr(64448, 6561), Fr(-212, 729)],
     [Fr(9017, 3168), Fr(-355, 33), Fr(46732, 5247), Fr(49, 176), Fr(-5103, 18656)],
     [Fr(35, 384), Fr(0), Fr(500, 1113), Fr(125, 192), Fr(-2187, 6784), Fr(11, 84)]]
B4 = [Fr(5179, 57600), Fr(0), Fr(7571, 16695), Fr(393, 640), Fr(-92097, 339200), Fr(187, 2100), Fr(1, 40)]


def fourth_order_step(f, t, y, h):
    """y_4 of the embedded solution, from the published b* (its last stage is f at y_5)."""
    k = []
    for i in range(7):
        yi = y + h * sum((float(a) * kj for a, kj in zip(A[i], k)), np.zeros_like(y))
        k.append(np.asarray(f(t + float(C_NODES[i]) * h, yi), dtype=float))
    return y + h * sum(float(b) * ki for b, ki in zip(B4, k))


def linear_error_constant() -> Fr:
    """K in y_5 - y_4 = K z^5 y + O(z^6) on y' = lambda y, z = h lambda: the z^5 coefficients of
    the stability polynomials, 1/120 (5th order) minus b*^T A^4 1 (the 4th-order one's)."""
    stages = []   # h k_i / y as polynomial coefficients in z
    for i in range(7):
        acc = [Fr(1)] + [Fr(0)] * 7
        for a, kj in zip(A[i], stages):
            acc = [x + a * c for x, c in zip(acc, kj)]
        stages.append([Fr(0)] + acc[:-1])   # times z
    return Fr(1, 120) - sum(b * s[5] for b, s in zip(B4, stages))


K_LINEAR = linear_error_constant()
# the PI controller (ode_explicit.c: h /= err^0.17 / previous^0.04 / 0.9) is stationary where err = err
# of the step before and the factor is 1: err^0.13 = 0.9
SETTLED_ERROR = 0.9 ** (1.0 / 0.13)

# ---- the shim ----

RHS = ctypes.CFUNCTYPE(ctypes.c_bool, ctypes.c_void_p, ctypes.c_double, ctypes.POINTER(ctypes.c_double),
                       ctypes.POINTER(ctypes.c_double))
_dp = np.ctypeslib.ndpointer(dtype=np.float64, flags="C_CONTIGUOUS")
_lp = np.ctypeslib.ndpointer(dtype=np.int64, flags="C_CONTIGUOUS")


@pytest.fixture(scope="module")
def ode(tmp_path_factory):
    """ode_explicit.c with the shim, compiled warning-free as the FMUs are (C99, -Werror), with the
    cap on the steps of one call at 20000 (far above what any problem here needs, so that a wrong
    estimate fails in a second instead of taking half a million steps through Python)."""
    cc = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc") or shutil.which("clang")
    if cc is None:
        pytest.skip("no C compiler on PATH (cc, gcc or clang): the shim cannot be built")
    out = tmp_path_factory.mktemp("ode_shim") / "libode_explicit_shim.so"
    subprocess.run([cc, "-std=c99", "-O2", "-fPIC", "-shared", "-Wall", "-Wextra", "-Wpedantic", "-Werror",
                    "-DODE_MAX_STEPS_PER_CALL=20000L", "-I", str(ROOT / "fmu_src" / "framework"),
                    str(ROOT / "tests" / "c" / "ode_explicit_shim.c"),
                    "-o", str(out), "-lm"], check=True)
    lib = ctypes.CDLL(str(out))
    lib.ode_shim_step.argtypes = [ctypes.c_size_t, RHS, ctypes.c_void_p, ctypes.c_double, ctypes.c_double, _dp,
                                  ctypes.c_double, _dp, _dp, _dp, _dp]
    lib.ode_shim_step.restype = ctypes.c_bool
    lib.ode_shim_integrate.argtypes = [ctypes.c_size_t, RHS, ctypes.c_void_p, ctypes.c_double, ctypes.c_double,
                                       _dp, ctypes.c_double, _dp, _dp, _lp]
    lib.ode_shim_integrate.restype = ctypes.c_bool
    return lib


def c_rhs(f, n):
    """f(t, y) -> dy as the integrator's OdeRhs"""
    def call(user, t, x, dx):
        d = f(t, np.ctypeslib.as_array(x, (n,)).copy())
        for i in range(n):
            dx[i] = d[i]
        return True
    return RHS(call)


def one_step(ode, f, t, y, h, rtol=1e-6, atol=None):
    """(y_5, the signed estimate y_5 - y_4, its weighted norm) of one step of the integrator"""
    y = np.array(y, dtype=float)
    n = len(y)
    atol = np.full(n, rtol) if atol is None else np.asarray(atol, dtype=float)
    y_new, error, norm = np.zeros(n), np.zeros(n), np.zeros(1)
    assert ode.ode_shim_step(n, c_rhs(f, n), None, t, h, y, rtol, atol, y_new, error, norm)
    return y_new, error, norm[0]


def integrate(ode, f, t0, t1, y, rtol, atol):
    """(x at t1, accepted steps, rejected steps, right-hand sides) of a fresh solver"""
    x = np.array(y, dtype=float)
    counts = np.zeros(3, dtype=np.int64)
    assert ode.ode_shim_integrate(len(x), c_rhs(f, len(x)), None, t0, t1, x, rtol, np.asarray(atol, dtype=float),
                                  np.zeros(2), counts)
    return x, *counts


# ---- known problems: (f, exact flow (t0, y0, t1) -> y(t1)) ----


def _pendulum_flow(t0, y0, t1):
    s = solve_ivp(lambda t, y: [y[1], -math.sin(y[0])], (t0, t1), y0, method="DOP853", rtol=1e-13, atol=1e-15)
    return s.y[:, -1]


PROBLEMS = {
    "decay": (lambda t, y: -y, lambda t0, y0, t1: y0 * math.exp(-(t1 - t0))),
    "rotation": (lambda t, y: np.array([y[1], -y[0]]),
                 lambda t0, y0, t1: np.array([[math.cos(t1 - t0), math.sin(t1 - t0)],
                                              [-math.sin(t1 - t0), math.cos(t1 - t0)]]) @ y0),
    "time-dependent": (lambda t, y: y * math.cos(t), lambda t0, y0, t1: y0 * math.exp(math.sin(t1) - math.sin(t0))),
    "quadratic": (lambda t, y: y * y, lambda t0, y0, t1: y0 / (1.0 - y0 * (t1 - t0))),
    "pendulum": (lambda t, y: np.array([y[1], -math.sin(y[0])]), _pendulum_flow),
}
START = {"decay": (0.0, [1.0]), "rotation": (0.0, [1.0, 0.5]), "time-dependent": (0.3, [2.0]),
         "quadratic": (0.0, [0.5]), "pendulum": (0.0, [2.5, 0.0])}


@pytest.mark.parametrize("problem", PROBLEMS)
@pytest.mark.parametrize("h", [0.08, 0.04, 0.02])
def test_estimate_is_the_true_local_error_of_the_fourth_order_solution(ode, problem, h):
    """y_5 - y_4 against y(t + h) - y_4 with the exact y and the published y_4: they differ by the
    5th-order solution's own local error, O(h^6), so by O(h) relative to the O(h^5) estimate (here
    0.03 h to 1.2 h; bound 2 h)."""
    f, flow = PROBLEMS[problem]
    t0, y0 = START[problem]
    y0 = np.array(y0)
    _, estimate, _ = one_step(ode, f, t0, y0, h)
    true_error = flow(t0, y0, t0 + h) - fourth_order_step(f, t0, y0, h)
    scale = np.max(np.abs(true_error))
    assert scale > 1e-13, scale   # well above roundoff: the comparison means something
    assert np.max(np.abs(estimate - true_error)) <= 2.0 * h * scale, (estimate, true_error)


@pytest.mark.parametrize("problem", PROBLEMS)
def test_estimate_scales_as_h5_and_bounds_the_error_carried_on(ode, problem):
    """Without the tableau: halving h divides the estimate by 2^5 (an estimate of a 4th-order
    method's local error), and the 5th-order result the step hands on is within a fifth of it."""
    f, flow = PROBLEMS[problem]
    t0, y0 = START[problem]
    y0 = np.array(y0)
    sizes = []
    for h in (0.04, 0.02):
        y5, estimate, _ = one_step(ode, f, t0, y0, h)
        size = np.max(np.abs(estimate))
        assert np.max(np.abs(y5 - flow(t0, y0, t0 + h))) <= 0.2 * size, (h, y5, estimate)
        sizes.append(size)
    assert 32 / 1.25 <= sizes[0] / sizes[1] <= 32 * 1.25, sizes


@pytest.mark.parametrize("h", [0.1, 0.05, 0.025])
def test_estimate_on_the_linear_problem_is_the_pair_s_error_constant(ode, h):
    """y' = -y: the estimate is K z^5 y (1 + O(z)), K = -97/120000; its weighted norm is
    |estimate| / (rtol max(|y|, |y_5|) + atol)."""
    assert K_LINEAR == Fr(-97, 120000)
    rtol, atol = 1e-6, 1e-9
    y5, estimate, norm = one_step(ode, PROBLEMS["decay"][0], 0.0, [3.0], h, rtol, [atol])
    z = -h
    leading = float(K_LINEAR) * z ** 5 * 3.0
    assert abs(estimate[0] / leading - 1.0) <= 0.6 * h, (estimate, leading)   # the z^6 term: 39/97 z
    assert norm == pytest.approx(abs(estimate[0]) / (rtol * max(3.0, abs(y5[0])) + atol), rel=1e-12)


def settled_steps(rtol: float, T: float) -> float:
    """T / h*: the steps of the settled controller on y' = -y (weights rtol |y|)"""
    return T / (SETTLED_ERROR * rtol / abs(float(K_LINEAR))) ** 0.2


@pytest.mark.parametrize("rtol", [1e-6, 1e-8, 1e-10])
def test_steps_and_right_hand_sides_per_second_on_the_linear_problem(ode, rtol):
    """Over 20 s of y' = -y (atol negligible, so the weights are rtol |y|): the steps within 10 % of
    the settled controller's T / h* (plus the few of the start), no rejections once settled, and
    right-hand sides 6 per step (first same as last) plus 2 to choose the first step."""
    T = 20.0
    x, steps, rejected, rhs = integrate(ode, PROBLEMS["decay"][0], 0.0, T, [1.0], rtol, [1e-300])
    expected = settled_steps(rtol, T)
    assert 0.9 * expected <= steps <= 1.1 * expected + 5, (steps, expected)
    assert rejected <= 2, rejected
    assert rhs == 6 * (steps + rejected) + 2, (rhs, steps, rejected)
    assert abs(x[0] / math.exp(-T) - 1.0) <= 100 * rtol


# ---- the FMU's work per simulated second against scipy's RK45 ----


def _log_counts(log):
    rows = re.findall(r"explicit: (\d+) steps \((\d+) rejected\), (\d+) right-hand sides", log.text())
    return np.array(rows, dtype=int).sum(axis=0)


@pytest.mark.parametrize("rtol", [1e-6, 1e-9, 1e-12])
def test_fmu_steps_and_right_hand_sides_per_second_against_rk45(fmu_path, tmp_path, rtol):
    """The cart-pole from its default start, one 10 s communication step at tolerance rtol (the
    FMU's absolute tolerance is rtol times the states' nominal 1): its steps per simulated second
    within [0.95, 1.2] of scipy RK45's (the same Dormand-Prince pair and norm; the PI controller
    settles at a weighted error of 0.44 against RK45's 0.59: 6 % more steps), its right-hand sides
    within [0.8, 1.2] of RK45's (at 1e-6 the PI controller rejects fewer steps) and 6 per attempted
    step plus 2. Measured: 198, 758, 3030 steps against RK45's 190, 718, 2862."""
    T = 10.0
    md = read_model_description(str(fmu_path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu, log = instantiate("CS", md, extract(str(fmu_path), str(tmp_path / "fmu")), "work")
    fmu.setDebugLogging(True, ["logIntegrator"])
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.setReal([vr["rtol"]], [rtol])
    fmu.exitInitializationMode()
    fmu.doStep(0.0, T)
    steps, rejected, rhs = _log_counts(log)
    fmu.terminate()
    fmu.freeInstance()

    rk45 = solve_ivp(cf.rhs(cf.Params()), (0.0, T), [0.0, 0.1, 0.0, 0.0], method="RK45", rtol=rtol, atol=rtol)
    assert rk45.success
    reference_steps = len(rk45.t) - 1
    rk45_rhs = rk45.nfev   # 6 per attempted step plus 2, as here
    assert 0.95 <= steps / reference_steps <= 1.2, (steps, reference_steps)
    assert 0.8 <= rhs / rk45_rhs <= 1.2, (rhs, rk45_rhs)
    assert rhs == 6 * (steps + rejected) + 2, (rhs, steps, rejected)
