"""The controllers' LQR weights act in the closed loop as the weights say.

A loop that only has to catch and hold the pole cannot tell Q_q1 = 1 from Q_q1 = 10: both balance.
Here each controller FMU (CartPoleController, CartDoublePoleController, with their default
weights) closes the loop around its plant FMU, and the same plant FMU is run under
tau1 = clamp(-K x) with K from scipy's solve_continuous_are on the same weights and on a
linearization by central differences of the hand-written models (tests/closed_form.py,
tests/double_pole_reference.py): peak angles, peak cart excursion and settling time agree.
Each loop also runs with one weight ten times larger under scipy's gain, which moves these
figures by far more than the agreement allows: the check depends on every weight it names.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg
from fmpy import extract, read_model_description

import closed_form as cf
import double_pole_reference as ref
from conftest import DIST, instantiate

STEP = 0.01
STOP = 8.0


def _start_values(md) -> dict[str, float]:
    return {v.name: float(v.start) for v in md.modelVariables if v.causality == "parameter" and v.start is not None}


def _cart_pole_rhs(p: dict):
    params = cf.Params(**{k: p[k] for k in cf.PARAMETER_NAMES})
    return lambda x, u: np.concatenate([x[2:], cf.forward_dynamics(params, x[:2], x[2:], (u, 0.0))])


def _double_pole_rhs(p: dict):
    params = ref.Params(**{k: p[k] for k in ref.Params.__dataclass_fields__})
    return lambda x, u: np.concatenate([x[3:], ref.forward_dynamics(params, x[:3], x[3:], (u, 0.0, 0.0))])


LOOPS = {
    "CartPole": dict(plant="CartPole.fmu", controller="CartPoleController.fmu", rhs=_cart_pole_rhs,
                     states=("q1", "q2", "qd1", "qd2"), angles=("q2",), start={"q1": 0.3, "q2": 0.1, "qd2": 0.5},
                     set_start=lambda name: name),
    "CartDoublePole": dict(plant="CartDoublePole.fmu", controller="CartDoublePoleController.fmu",
                           rhs=_double_pole_rhs, states=("q1", "q2", "q3", "qd1", "qd2", "qd3"),
                           angles=("q2", "q3"), start={"q1": 0.2, "q2": 0.05, "q3": -0.04},
                           set_start=lambda name: f"{name}_start"),
}


def scipy_gain(rhs, n: int, weights: dict, states) -> np.ndarray:
    """K of the LQR on the central-difference linearization about upright rest"""
    A, B = np.zeros((n, n)), np.zeros((n, 1))
    for j in range(n):
        e = np.zeros(n)
        e[j] = 1e-6
        A[:, j] = (rhs(e, 0.0) - rhs(-e, 0.0)) / 2e-6
    B[:, 0] = (rhs(np.zeros(n), 1e-6) - rhs(np.zeros(n), -1e-6)) / 2e-6
    Q = np.diag([weights[f"Q_{s}"] for s in states])
    R = weights["R_tau1"]
    P = scipy.linalg.solve_continuous_are(A, B, Q, np.array([[R]]))
    return (B.T @ P / R).ravel()


class Plant:
    def __init__(self, loop: dict, tmp_path, name: str):
        path = DIST / loop["plant"]
        md = read_model_description(str(path))
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.fmu, self.log = instantiate("CS", md, extract(str(path), str(tmp_path / name)), name)
        self.states = [self.vr[s] for s in loop["states"]]
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        for name_, value in loop["start"].items():
            self.fmu.setReal([self.vr[loop["set_start"](name_)]], [value])
        self.fmu.exitInitializationMode()

    def x(self) -> np.ndarray:
        return np.array(self.fmu.getReal(self.states))

    def step(self, t: float, tau1: float):
        self.fmu.setReal([self.vr["tau1"]], [tau1])
        self.fmu.doStep(t, STEP)


def run_loop(loop: dict, tmp_path, name: str, law) -> np.ndarray:
    """rows (x..., tau1) at every 10 ms point of a Gauss-Seidel loop: the law's force from the
    plant's outputs, then the plant's step"""
    plant = Plant(loop, tmp_path, name)
    rows, t = [], 0.0
    for _ in range(int(round(STOP / STEP))):
        x = plant.x()
        u = law(t, x)
        rows.append(np.append(x, u))
        plant.step(t, u)
        t += STEP
    rows.append(np.append(plant.x(), np.nan))
    plant.fmu.terminate()
    plant.fmu.freeInstance()
    return np.array(rows)


def controller_fmu_law(loop: dict, tmp_path, weights_out: dict):
    path = DIST / loop["controller"]
    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    weights_out.update(_start_values(md))
    fmu, _ = instantiate("CS", md, extract(str(path), str(tmp_path / "controller")), "controller")
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    inputs = [vr[s] for s in loop["states"]]

    def law(t, x):
        fmu.setReal(inputs, list(x))
        u = fmu.getReal([vr["tau1"]])[0]
        if "mode" in vr:
            assert fmu.getInteger([vr["mode"]])[0] == 1, f"not in balance at t = {t}"   # the LQR acts
        fmu.doStep(t, STEP)
        return u
    return law, fmu


def figures(rows: np.ndarray, loop: dict) -> dict[str, float]:
    """peak |angle| of each pole, peak |q1|, and the settling time: the first time after which
    every angle stays within 5 mrad and the cart within 5 mm (inf: not within the run)"""
    n = len(loop["states"])
    x = rows[:, :n]
    t = np.arange(len(rows)) * STEP
    out = {f"peak {a}": np.max(np.abs(x[:, loop["states"].index(a)])) for a in loop["angles"]}
    out["peak q1"] = np.max(np.abs(x[:, 0]))
    angles = np.column_stack([x[:, loop["states"].index(a)] for a in loop["angles"]])
    outside = np.nonzero((np.max(np.abs(angles), axis=1) > 5e-3) | (np.abs(x[:, 0]) > 5e-3))[0]
    out["settling time"] = t[outside[-1] + 1] if outside[-1] < len(rows) - 1 else math.inf
    return out


def _agree(a: dict, b: dict) -> bool:
    return all(math.isclose(a[k], b[k], rel_tol=1e-6, abs_tol=1e-9) if k != "settling time"
               else a[k] == b[k] or abs(a[k] - b[k]) <= STEP + 1e-12 for k in a)


@pytest.mark.parametrize("name", LOOPS)
def test_closed_loop_follows_the_lqr_weights(name, tmp_path):
    loop = LOOPS[name]
    n = len(loop["states"])
    defaults: dict[str, float] = {}
    law, controller = controller_fmu_law(loop, tmp_path, defaults)
    fmu_loop = run_loop(loop, tmp_path, "with-fmu", law)
    controller.terminate()
    controller.freeInstance()

    rhs = loop["rhs"](defaults)
    u_max = defaults["u_max"]

    def scipy_law(K):
        def law_(t, x):
            wrapped = x.copy()
            for a in loop["angles"]:
                i = loop["states"].index(a)
                wrapped[i] = math.remainder(wrapped[i], 2 * math.pi)
            return float(np.clip(-K @ wrapped, -u_max, u_max))
        return law_

    K = scipy_gain(rhs, n, defaults, loop["states"])
    reference = figures(run_loop(loop, tmp_path, "with-scipy", scipy_law(K)), loop)
    measured = figures(fmu_loop, loop)
    assert reference["settling time"] < STOP - 1.0, reference
    assert _agree(measured, reference), (measured, reference)
    # the force the FMU applied is scipy's -K x wherever the limit does not bind
    x, u = fmu_loop[:-1, :n], fmu_loop[:-1, n]
    free = np.abs(u) < u_max
    assert free.sum() > 0.9 * len(u)
    np.testing.assert_allclose(u[free], -(x[free] @ K), rtol=1e-6, atol=1e-9)

    # every weight matters: ten times one of them gives other figures
    for weight in [f"Q_{s}" for s in loop["states"]] + ["R_tau1"]:
        changed = dict(defaults, **{weight: 10 * defaults[weight]})
        K10 = scipy_gain(rhs, n, changed, loop["states"])
        other = figures(run_loop(loop, tmp_path, f"with-{weight}", scipy_law(K10)), loop)
        assert not _agree(other, reference), (weight, other, reference)
