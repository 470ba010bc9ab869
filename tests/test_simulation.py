"""Whole simulations of the FMU: Model Exchange through FMPy's CVode (BDF), Co-Simulation
through the FMU's own integrator (Dormand-Prince 5(4), rtol parameter, default 1e-12), against each other,
against an independent scipy DOP853 solution of the closed form, and against physics
(energy balance, equilibria, small-oscillation period).

Accuracy figures quoted below were measured on this FMU (x86-64, FMPy 0.3.32, scipy 1.17):
they explain the tolerances, the tests do not use them as expected values.

  default parameters (friction on), 10 s from q2 = 0.1 (the default start):
    max |x - x_ref| over q1 q2 qd1 qd2: CS (default rtol, 10 ms steps) 3e-11, ME (CVode rtol 1e-12)
    7.4e-8, |CS - ME| 7e-8; the DOP853 reference (rtol = atol = 1e-13) agrees with DOP853 at 1e-14 to 9e-12.
  frictionless, same start: the swing passes within 0.1 rad of the upright (unstable)
    equilibrium twice a period, and each pass amplifies earlier errors; CS 1.1e-6 (in qd2,
    whose range is 10.8 rad/s), ME at rtol 1e-12 8.5e-6, at 1e-13 1.1e-6, at 1e-14 1.1e-7.
    The reference itself is good to 7e-10 there.
"""

from __future__ import annotations

from ctypes import POINTER, c_double

import numpy as np
import pytest
from fmpy import simulate_fmu
from scipy.integrate import simpson, solve_ivp

import closed_form as cf
from fmi2_start import start_instance
from test_mechanics import cartpole_id_scale, fd_scale

STATES = ["q1", "q2", "qd1", "qd2"]
OUTPUTS = STATES + ["E", "tip_x", "tip_y"]
X0 = np.array([0.0, 0.1, 0.0, 0.0])  # the declared start values (checked in test_derivatives)
FRICTIONLESS = dict(fp=0.0, fa=0.0)
STOP = 10.0
DT = 0.01


def _ptr(a):
    return a.ctypes.data_as(POINTER(c_double))


def simulate(unzipdir, fmi_type, start_values=None, stop_time=STOP, output_interval=DT, **kw):
    r = simulate_fmu(unzipdir, fmi_type=fmi_type, start_values=dict(start_values or {}), stop_time=stop_time,
                     output_interval=output_interval, output=OUTPUTS, **kw)
    return r["time"], np.column_stack([r[k] for k in STATES]), r


def reference(p: cf.Params, x0, t, tau=(0.0, 0.0), tol=1e-13):
    """Independent solution: scipy DOP853 on closed_form.rhs, dense output at t."""
    s = solve_ivp(cf.rhs(p, tau), (t[0], t[-1]), np.asarray(x0, dtype=float), method="DOP853", rtol=tol, atol=tol,
                  dense_output=True)
    assert s.success, s.message
    return s.sol(t).T


def energy_of(p, x):
    return np.array([cf.energy(p, xi[:2], xi[2:]) for xi in x])


# ---------------------------------------------------------------------------
# energy
# ---------------------------------------------------------------------------


def test_energy_conserved_model_exchange(unzipdir):
    """Frictionless and unforced, CVode (BDF) at rtol 1e-12: relative drift < 1e-8 over 10 s.
    Measured 2.6e-9; at rtol 1e-10 the drift is 8e-8, so the tolerance must be this tight."""
    p = cf.Params(fp=0.0, fa=0.0)
    t, x, r = simulate(unzipdir, "ModelExchange", FRICTIONLESS, relative_tolerance=1e-12)
    assert t[-1] == pytest.approx(STOP)
    E0 = cf.energy(p, X0[:2], X0[2:])
    # the E output is the closed-form energy of the FMU's own states
    scale = np.array([np.abs(cf.energy_terms(p, xi[:2], xi[2:])).sum() for xi in x])
    assert np.all(np.abs(r["E"] - energy_of(p, x)) <= 1e-12 * scale)
    assert r["E"][0] == pytest.approx(E0, rel=1e-15)
    drift = np.max(np.abs(r["E"] - E0)) / abs(E0)
    assert drift < 1e-8
    # and it did swing: down through the hanging position and up to the other side
    assert np.max(x[:, 1]) > 2 * np.pi - 0.2


def test_energy_conserved_co_simulation(unzipdir):
    """Frictionless and unforced, Co-Simulation with the default tolerance (parameter rtol =
    1e-12): relative drift < 1e-8 over 10 s. Measured 3e-10 (2.4e-9 at rtol 1e-11, 2.2e-8 at
    1e-10, 2.2e-6 at 1e-8): 1e-8 is the ME bound above, ~30x the measurement, and tight
    enough to notice a default tolerance looser than 1e-11. (The brief's 1e-6 would only
    catch a default looser than ~1e-8.)"""
    p = cf.Params(fp=0.0, fa=0.0)
    t, x, r = simulate(unzipdir, "CoSimulation", FRICTIONLESS)
    E0 = cf.energy(p, X0[:2], X0[2:])
    drift = np.max(np.abs(r["E"] - E0)) / abs(E0)
    assert drift < 1e-8
    assert np.max(x[:, 1]) > 2 * np.pi - 0.2


@pytest.mark.parametrize("fmi_type", ["ModelExchange", "CoSimulation"])
def test_energy_never_increases_with_friction(unzipdir, fmi_type):
    """With friction and no forcing, dE/dt = -fp qd1^2 - fa qd2^2 <= 0, so E never rises from
    one output point to the next, up to integrator noise. Margin 1e-9 * m2 g l (the energy
    scale of the pendulum, 2.45 J): the frictionless runs above show a global energy error of
    a few 1e-9 relative accumulated over 10 s, i.e. ~1e-12 J between output points, so
    the margin is hundreds of times the noise yet ~1e-4 of the energy friction removes in
    one 10 ms interval in mid-swing.
    The dissipated energy must also equal the work of the friction forces, integral of
    fp qd1^2 + fa qd2^2, by Simpson's rule on the 10 ms output grid: 1e-7 relative (measured
    2e-9 for ME and 1e-9 for CS; Simpson's error for signals of ~1 Hz sampled at 100 Hz
    is of order (h omega)^4 / 180 ~ 1e-8)."""
    p = cf.Params()
    kw = dict(relative_tolerance=1e-12) if fmi_type == "ModelExchange" else {}
    t, x, r = simulate(unzipdir, fmi_type, **kw)
    E = r["E"]
    margin = 1e-9 * p.m2 * p.g * p.l
    assert np.max(np.diff(E)) <= margin, f"E rises by {np.max(np.diff(E)):.3g} J"
    power = p.fp * x[:, 2] ** 2 + p.fa * x[:, 3] ** 2
    dissipated = simpson(power, x=t)
    assert E[0] - E[-1] > 0.1 * abs(E[0])  # friction did something substantial
    assert E[0] - E[-1] == pytest.approx(dissipated, rel=1e-7)


# ---------------------------------------------------------------------------
# ME, CS and an independent integrator agree
# ---------------------------------------------------------------------------


@pytest.fixture(scope="module")
def default_runs(unzipdir):
    tm, xm, _ = simulate(unzipdir, "ModelExchange", relative_tolerance=1e-12)
    tc, xc, _ = simulate(unzipdir, "CoSimulation")
    assert np.array_equal(tm, tc)
    return tm, xm, xc


def test_me_and_cs_agree(default_runs):
    """Default parameters, 10 s swing from q2 = 0.1: ME (CVode rtol 1e-12) and CS (its
    defaults) agree to 1e-6 (max abs over q1 q2 qd1 qd2 at the 1001 common output points).
    Measured 7e-8: each is ~5e-8 from the true solution (next test)."""
    t, xm, xc = default_runs
    assert len(t) == 1001
    assert np.max(np.abs(xm - xc)) < 1e-6


def test_me_and_cs_agree_with_scipy(default_runs):
    """Both against DOP853 (rtol = atol = 1e-13) of the closed form: 1e-6, the same bound
    (measured: CS 2.7e-8, ME 7.4e-8; the reference is good to ~1e-11)."""
    t, xm, xc = default_runs
    ref = reference(cf.Params(), X0, t)
    assert np.max(np.abs(xc - ref)) < 1e-6
    assert np.max(np.abs(xm - ref)) < 1e-6


def test_frictionless_swing_agrees_with_scipy(unzipdir):
    """Frictionless, the swing grazes the upright equilibrium and amplifies errors (module
    docstring): CS with its defaults is 1.1e-6 off in qd2 (range 10.8 rad/s). Bound: 1e-6 of
    each output's range over the run (CS measured 3.2e-7 of range at worst, in q1), with ME
    at rtol 1e-14 (at 1e-12 FMPy's BDF is 2.5e-6 of range off in q1, above the bound)."""
    p = cf.Params(fp=0.0, fa=0.0)
    tc, xc, _ = simulate(unzipdir, "CoSimulation", FRICTIONLESS)
    tm, xm, _ = simulate(unzipdir, "ModelExchange", FRICTIONLESS, relative_tolerance=1e-14)
    ref = reference(p, X0, tc)
    span = np.max(np.abs(ref), axis=0)
    assert np.all(np.max(np.abs(xc - ref), axis=0) < 1e-6 * span)
    assert np.all(np.max(np.abs(xm - ref), axis=0) < 1e-6 * span)


def test_constant_inputs_agree_with_scipy(unzipdir):
    """Forced motion: constant tau1, tau2 set as start values of the inputs, other parameters
    and start state; CS (defaults) and ME (rtol 1e-12) against DOP853: 1e-6 abs."""
    p = cf.Params(m1=2.0, m2=0.3, l=0.8, g=9.81, fp=0.3, fa=0.05)
    x0 = np.array([0.5, 2.5, -0.3, 1.0])
    tau = (1.5, -0.2)
    sv = dict(p.as_dict(), q1=x0[0], q2=x0[1], qd1=x0[2], qd2=x0[3], tau1=tau[0], tau2=tau[1])
    tc, xc, _ = simulate(unzipdir, "CoSimulation", sv, stop_time=5.0)
    tm, xm, _ = simulate(unzipdir, "ModelExchange", sv, stop_time=5.0, relative_tolerance=1e-12)
    ref = reference(p, x0, tc, tau)
    assert np.max(np.abs(xc - ref)) < 1e-6
    assert np.max(np.abs(xm - ref)) < 1e-6
    # the force matters: the same run unforced differs by O(1)
    assert np.max(np.abs(reference(p, x0, tc) - ref)) > 0.1


# ---------------------------------------------------------------------------
# Co-Simulation step sizes
# ---------------------------------------------------------------------------


def run_cs(fmu, vr, steps, start_values=None, record=STATES):
    """Initialize a CS instance (after fmi2Reset) and take the given communication steps;
    returns the communication points and the recorded values there."""
    start_instance(fmu, vr, start_values, reset=True)
    refs = [vr[k] for k in record]
    t = 0.0
    ts, xs = [t], [fmu.getReal(refs)]
    for h in steps:
        fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        t += h
        ts.append(t)
        xs.append(fmu.getReal(refs))
    return np.array(ts), np.array(xs)


def test_cs_small_and_large_steps_agree(make_instance, vr):
    """10 000 steps of 1 ms against 20 of 0.5 s, default parameters, compared every 0.5 s:
    both are solutions to the same tolerance, so they must agree to the 1e-6 accuracy bound
    used for ME/CS above (test_integrators.py holds the default integrator to 1e-9)."""
    fmu, _ = make_instance("CS", name="steps")
    ts, xs = run_cs(fmu, vr, [1e-3] * 10000)
    tl, xl = run_cs(fmu, vr, [0.5] * 20)
    common = np.arange(0, 10001, 500)
    # the FMU's time accumulates like ours; 10 000 additions of 1e-3 drift by ~1e-13 only
    assert np.max(np.abs(ts[common] - tl)) < 1e-11
    assert np.max(np.abs(xs[common] - xl)) < 1e-6
    ref = reference(cf.Params(), X0, ts)
    assert np.max(np.abs(xs - ref)) < 1e-6
    assert np.max(np.abs(xl - ref[common])) < 1e-6


def test_cs_random_step_sequence(make_instance, vr):
    """A random sequence of step sizes between 0.1 ms and 0.3 s (the last one landing on
    10 s) works and matches the reference at every communication point and the 0.5 s run at
    the end, to the same 1e-6 (measured 7e-9)."""
    rng = np.random.default_rng(7)
    h = rng.uniform(1e-4, 0.3, 400)
    h = h[np.cumsum(h) < STOP - 1e-3]
    steps = list(h) + [STOP - float(np.sum(h))]
    fmu, _ = make_instance("CS", name="random-steps")
    t, x = run_cs(fmu, vr, steps)
    assert t[-1] == pytest.approx(STOP, abs=1e-12)
    assert len(steps) > 50 and min(steps) < 0.01 < 0.2 < max(steps)
    ref = reference(cf.Params(), X0, t)
    assert np.max(np.abs(x - ref)) < 1e-6
    _, xl = run_cs(fmu, vr, [0.5] * 20)
    assert np.max(np.abs(x[-1] - xl[-1])) < 1e-6


def test_cs_one_step_of_ten_seconds(make_instance, vr):
    """A single communication step over the whole run: the integrator takes all the internal steps
    it needs (the step size is the master's business, not a limit on accuracy)."""
    fmu, _ = make_instance("CS", name="one-step")
    t, x = run_cs(fmu, vr, [STOP])
    ref = reference(cf.Params(), X0, t)
    assert np.max(np.abs(x - ref)) < 1e-6


def test_cs_inputs_change_between_steps(make_instance, vr):
    """tau changed between doStep calls takes effect from that communication point on
    (piecewise-constant input); compared with scipy integrating each piece: 1e-6."""
    p = cf.Params()
    pieces = [((0.0, 0.0), 1.0), ((2.0, 0.0), 1.5), ((-1.0, 0.3), 1.0), ((0.0, -0.2), 1.5)]
    fmu, _ = make_instance("CS", name="inputs")
    start_instance(fmu)
    refs = [vr[k] for k in STATES]
    t, x, x_ref = 0.0, X0.copy(), X0.copy()
    h = 0.05
    for tau, duration in pieces:
        fmu.setReal([vr["tau1"], vr["tau2"]], list(tau))
        n = int(round(duration / h))
        tt = t + h * np.arange(n + 1)
        ref = reference(p, x_ref, tt, tau)
        for k in range(n):
            fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
            t += h
            x = np.array(fmu.getReal(refs))
            assert np.max(np.abs(x - ref[k + 1])) < 1e-6, f"t = {t}, tau = {tau}"
        x_ref = ref[-1]
    # the inputs did act: unforced, the cart would be elsewhere
    unforced = reference(p, X0, np.array([0.0, t]))[-1]
    assert abs(unforced[0] - x[0]) > 0.1


def test_cs_tolerance_is_honoured(unzipdir):
    """The rtol parameter sets the integrator's tolerance in Co-Simulation, and a tolerance passed
    to fmi2SetupExperiment (simulate_fmu's relative_tolerance) takes precedence over it, exactly.
    Measured max |x - x_ref| over 10 s with 10 ms steps: 3e-11 at the default 1e-12, 6e-7 at 1e-6."""
    p = cf.Params()

    def run(sv, **kw):
        t, x, _ = simulate(unzipdir, "CoSimulation", sv, **kw)
        return x, np.max(np.abs(x - reference(p, X0, t)))

    tight, tight_error = run({})
    loose, loose_error = run(dict(rtol=1e-6))
    assert tight_error < 1e-9 < loose_error and loose_error > 1000 * tight_error
    assert np.array_equal(run({}, relative_tolerance=1e-6)[0], loose)
    assert np.array_equal(run(dict(rtol=1e-6), relative_tolerance=1e-12)[0], tight)
    # integrator = 2 (CVODE) follows the same tolerance, and the importer's wins there too
    cvode_tight, cvode_tight_error = run(dict(integrator=2))
    cvode_loose, cvode_loose_error = run(dict(integrator=2, rtol=1e-6))
    assert cvode_tight_error < 1e-5 and cvode_loose_error > 100 * cvode_tight_error
    assert np.array_equal(run(dict(integrator=2, rtol=1e-6), relative_tolerance=1e-12)[0], cvode_tight)


# ---------------------------------------------------------------------------
# several instances in one process
# ---------------------------------------------------------------------------

P_A = dict(cf.Params().as_dict(), q2=0.1)
P_B = dict(m1=2.0, m2=0.3, l=0.8, g=3.7, fp=0.05, fa=0.02, q1=-0.4, q2=2.0, qd1=0.5, qd2=-1.0)


class MERk4:
    """Fixed-step RK4 driving an ME instance by setContinuousStates/getDerivatives: a fully
    deterministic ME simulation (FMPy's CVode would be too, but cannot be interleaved)."""

    def __init__(self, fmu, vr, start_values, h=1e-3):
        self.fmu, self.h = fmu, h
        start_instance(fmu, vr, start_values, reset=True)
        self.x = np.zeros(4)
        fmu.getContinuousStates(_ptr(self.x), 4)
        self.t = 0.0
        self._buf = np.zeros(4)
        self._dx = np.zeros(4)

    def f(self, t, x):
        self.fmu.setTime(t)
        self._buf[:] = x
        self.fmu.setContinuousStates(_ptr(self._buf), 4)
        self.fmu.getDerivatives(_ptr(self._dx), 4)
        return self._dx.copy()

    def step(self):
        x, t, h = self.x, self.t, self.h
        k1 = self.f(t, x)
        k2 = self.f(t + h / 2, x + h / 2 * k1)
        k3 = self.f(t + h / 2, x + h / 2 * k2)
        k4 = self.f(t + h, x + h * k3)
        self.x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        self.t = t + h
        return self.x.copy()


class CSRun:
    def __init__(self, fmu, vr, start_values, h=0.01):
        self.fmu, self.h, self.t = fmu, h, 0.0
        self.refs = [vr[k] for k in STATES]
        start_instance(fmu, vr, start_values, reset=True)

    def step(self):
        self.fmu.doStep(self.t, self.h)
        self.t += self.h
        return np.array(self.fmu.getReal(self.refs))


def rk4_closed_form(p, x0, h, n):
    f = cf.rhs(p)
    x, t, out = np.asarray(x0, dtype=float), 0.0, []
    for _ in range(n):
        k1 = f(t, x)
        k2 = f(t + h / 2, x + h / 2 * k1)
        k3 = f(t + h / 2, x + h / 2 * k2)
        k4 = f(t + h, x + h * k3)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        t += h
        out.append(x)
    return np.array(out)


def test_interleaved_instances_equal_single_runs(make_instance, vr):
    """Two ME and three CS instances with two different parameter sets, stepped in turn,
    give bit-identical results to the same runs made alone: no state is shared between
    instances (static caches, solver memory, ...). Different parameters must give different
    results, and the ME runs must reproduce RK4 on the closed form (same algorithm, so only
    the rounding of the derivatives differs: 1e-10)."""
    n_me, n_cs = 1000, 100  # 1 s each

    def single(kind, sv):
        fmu, _ = make_instance(kind, name=f"single-{kind}")
        run = MERk4(fmu, vr, sv) if kind == "ME" else CSRun(fmu, vr, sv)
        n = n_me if kind == "ME" else n_cs
        return np.array([run.step() for _ in range(n)])

    alone = {("ME", "A"): single("ME", P_A), ("ME", "B"): single("ME", P_B),
             ("CS", "A"): single("CS", P_A), ("CS", "B"): single("CS", P_B)}

    specs = [("ME", "A"), ("CS", "B"), ("ME", "B"), ("CS", "A"), ("CS", "A")]
    runs = []
    for k, (kind, which) in enumerate(specs):
        fmu, _ = make_instance(kind, name=f"interleaved-{k}")
        sv = P_A if which == "A" else P_B
        runs.append(MERk4(fmu, vr, sv) if kind == "ME" else CSRun(fmu, vr, sv))
    results = [[] for _ in specs]
    for i in range(n_me):
        for k, (kind, _) in enumerate(specs):
            if kind == "ME" or i % (n_me // n_cs) == 0:
                results[k].append(runs[k].step())
    for (kind, which), res in zip(specs, results):
        assert np.array_equal(np.array(res), alone[(kind, which)]), f"{kind} {which} interleaved differs"

    assert np.max(np.abs(alone[("ME", "A")] - alone[("ME", "B")])) > 0.1
    for which, sv in (("A", P_A), ("B", P_B)):
        p = cf.Params(**{k: sv[k] for k in cf.PARAMETER_NAMES if k in sv})
        x0 = [sv.get(k, 0.0) for k in STATES]
        np.testing.assert_allclose(alone[("ME", which)], rk4_closed_form(p, x0, 1e-3, n_me), rtol=0, atol=1e-10)
        # and the CS runs are the same motion (RK4 at 1 ms is accurate to ~1e-10 here)
        np.testing.assert_allclose(alone[("CS", which)], alone[("ME", which)][9::10], rtol=0, atol=1e-8)


# ---------------------------------------------------------------------------
# equilibria and linearization
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_falls_from_just_off_upright(unzipdir, sign):
    """Upright (q2 = 0) is unstable. Linearized, frictionless, from rest at q2 = eps:
        (m1+m2) qdd1 + m2 l qdd2 = 0,   m2 l qdd1 + m2 l^2 qdd2 - m2 g l q2 = 0
        => qdd2 = lambda^2 q2, lambda^2 = g (m1+m2) / (m1 l),   q2(t) = eps cosh(lambda t).
    With eps = 1e-6 and t <= 1.5 s, q2 stays below 2e-3, where the nonlinear terms are
    O(q2^2) ~ 1e-5 relative (measured 1.2e-5); the integrator's absolute tolerance (1e-12)
    is 1e-6 of eps. So q2 / (eps cosh(lambda t)) = 1 within 1e-4. Then it falls over on the side it leans to."""
    p = cf.Params(fp=0.0, fa=0.0)
    eps = sign * 1e-6
    t, x, _ = simulate(unzipdir, "CoSimulation", dict(FRICTIONLESS, q2=eps), stop_time=4.0)
    lam = cf.small_oscillation_omega(p)  # same expression: lambda^2 = g (m1+m2)/(m1 l)
    early = t <= 1.5
    np.testing.assert_allclose(x[early, 1] / (eps * np.cosh(lam * t[early])), 1.0, rtol=0, atol=1e-4)
    # the cart moves the other way: qd1 = -m2 l cos q2 qd2 / (m1+m2) (zero momentum)
    assert np.all(np.sign(x[early, 0][1:]) == -np.sign(eps))
    # it falls: past horizontal on its own side within 4 s
    assert np.max(sign * x[:, 1]) > np.pi / 2


@pytest.mark.parametrize("q2", [np.pi, -np.pi, 3 * np.pi])
def test_hanging_at_rest_stays_at_rest(make_instance, vr, unzipdir, q2):
    """Hanging down at rest is an equilibrium: the derivatives vanish up to sin(fl(q2))
    (1.2e-16 at fl(pi), 3.7e-16 at fl(3 pi)) times the gravity gain: qdd2 = (m1+m2) g s /
    (l (m1 + m2 s^2)), |qdd1| = (m2/m1) g |s|, both <= gain |s|, gain = (m1+m2) g / (m1 l)
    ~ 30 /s^2 at the defaults: ~1e-15. A 10 s CS run from there stays within 1e-12 of
    the start (the residual acceleration moves the pole by ~1e-16 rad)."""
    p = cf.Params()
    fmu, _ = make_instance("ME", name="hanging")
    start_instance(fmu, vr, {"q2": q2})
    dx = np.zeros(4)
    fmu.getDerivatives(_ptr(dx), 4)
    gain = (p.m1 + p.m2) * p.g / (p.m1 * p.l)
    bound = 2 * gain * abs(np.sin(q2))
    assert bound < 3e-14
    assert np.all(np.abs(dx) <= bound), dx
    assert dx[0] == 0.0 and dx[1] == 0.0
    # and they are the closed form's at the rounded angle, to 1e-12 of the usual scale
    q, zero = np.array([0.0, q2]), np.zeros(2)
    ref = cf.forward_dynamics(p, q, zero, zero)
    assert np.all(np.abs(dx[2:] - ref) <= 1e-12 * fd_scale(cf.mass_matrix(p, q), cartpole_id_scale(p, q, zero, zero), ref))

    t, x, r = simulate(unzipdir, "CoSimulation", dict(q2=q2))
    assert np.max(np.abs(x - [0.0, q2, 0.0, 0.0])) < 1e-12
    assert np.all(np.abs(r["E"] + p.m2 * p.g * p.l) < 1e-12)


def zero_crossing_times(t, y):
    """Times where y changes sign, by linear interpolation between samples. For a sinusoid
    the interpolation error at a crossing is O(h^3 omega^3) (the curvature vanishes there):
    ~1e-9 s for h = 2 ms and omega ~ 5 /s."""
    i = np.nonzero(np.sign(y[:-1]) * np.sign(y[1:]) < 0)[0]
    return t[i] - y[i] * (t[i + 1] - t[i]) / (y[i + 1] - y[i])


@pytest.mark.parametrize("params, fmi_type", [
    (cf.Params(fp=0.0, fa=0.0), "CoSimulation"),
    (cf.Params(fp=0.0, fa=0.0), "ModelExchange"),
    (cf.Params(m1=0.3, m2=2.0, l=1.2, g=9.81, fp=0.0, fa=0.0), "CoSimulation"),  # heavy pole, light cart
    (cf.Params(m1=4.0, m2=0.2, l=0.3, g=3.7, fp=0.0, fa=0.0), "CoSimulation"),   # heavy cart, low gravity
])
def test_small_oscillation_period(unzipdir, params, fmi_type):
    """Small oscillations about the hanging position (frictionless, cart free). With
    q2 = pi + phi: (m1+m2) qdd1 - m2 l phidd = 0 and -m2 l qdd1 + m2 l^2 phidd + m2 g l phi = 0,
    so m2 l^2 (m1/(m1+m2)) phidd = -m2 g l phi:
        omega^2 = g (m1+m2) / (m1 l),  T = 2 pi sqrt(m1 l / ((m1+m2) g))
    (sqrt((m1+m2)/m1) faster than the pendulum on a fixed pivot, since the cart recoils).
    Amplitude 1e-3 rad: the nonlinear period shift is O(phi0^2) ~ 1e-7, crossing times are
    found to ~1e-9 s, so the measured period must match within 1e-4 relative (and the
    fixed-pivot formula 2 pi sqrt(l/g), off by 2.5% or more for these sets, must not)."""
    p = params
    T = 2 * np.pi / cf.small_oscillation_omega(p)
    kw = dict(relative_tolerance=1e-12) if fmi_type == "ModelExchange" else {}
    sv = dict(p.as_dict(), q2=np.pi + 1e-3)
    t, x, _ = simulate(unzipdir, fmi_type, sv, stop_time=8 * T + 0.1 * T, output_interval=T / 500, **kw)
    crossings = zero_crossing_times(t, x[:, 1] - np.pi)
    assert len(crossings) == 16  # 8 periods, two crossings each
    measured = 2 * (crossings[-1] - crossings[0]) / (len(crossings) - 1)
    assert measured == pytest.approx(T, rel=1e-4)
    assert abs(measured - 2 * np.pi * np.sqrt(p.l / p.g)) > 0.02 * T
