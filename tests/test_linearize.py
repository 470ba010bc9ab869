"""examples/linearize.py: the plant's state-space model from the FMU's directional
derivatives, against the closed form of docs/model.md (tests/closed_form.py, differentiated
here by complex steps, exact to rounding), and the LQR gain by python-control against
the controller FMU's own K."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import closed_form as cf

import linearize  # examples/linearize.py

ROOT = Path(__file__).resolve().parents[1]

H = 1e-30   # complex step


def closed_form_model(params: dict, x, u):
    """A, B, C, D of the closed form at (x, u): A and C by complex steps of the
    forward dynamics and of the outputs, B = [0; M^-1] (the dynamics are affine in tau),
    D = 0 (no output depends on the inputs)."""
    p = cf.Params(**params)

    def f(z):
        qdd = cf.forward_dynamics(p, z[:2], z[2:], u)
        return np.array([z[2], z[3], qdd[0], qdd[1]])

    def y(z):
        tip_x, tip_y = cf.tip(p, z[:2])
        return np.array([z[0], z[1], z[2], z[3], cf.energy(p, z[:2], z[2:]), tip_x, tip_y])

    x = np.asarray(x, dtype=complex)
    A = np.zeros((4, 4))
    C = np.zeros((7, 4))
    for j in range(4):
        e = np.zeros(4, dtype=complex)
        e[j] = 1j * H
        A[:, j] = f(x + e).imag / H
        C[:, j] = y(x + e).imag / H
    B = np.zeros((4, 2))
    B[2:, :] = np.linalg.inv(cf.mass_matrix(p, np.real(x[:2])))
    return A, B, C, np.zeros((7, 2))


def random_point(seed: int):
    rng = np.random.default_rng(seed)
    params = dict(m1=rng.uniform(0.3, 3), m2=rng.uniform(0.1, 1.5), l=rng.uniform(0.2, 1.2), g=rng.uniform(5, 15),
                  fp=rng.uniform(0, 0.3), fa=rng.uniform(0, 0.05))
    x = [rng.uniform(-1, 1), rng.uniform(-np.pi, np.pi), rng.uniform(-2, 2), rng.uniform(-4, 4)]
    u = [rng.uniform(-5, 5), rng.uniform(-1, 1)]
    return params, x, u


def assert_close(got, want, what, tol=1e-9):
    gap = np.max(np.abs(np.asarray(got) - np.asarray(want)))
    assert gap <= tol * max(1.0, np.max(np.abs(want))), f"{what}: differs by {gap:.3g}\n{got}\n{want}"


def test_upright_at_rest_matches_the_closed_form(fmu_path):
    lin = linearize.linearize(fmu_path)
    assert lin["operating_point"] == dict(q1=0.0, q2=0.0, qd1=0.0, qd2=0.0, tau1=0.0, tau2=0.0)
    A, B, C, D = closed_form_model(cf.Params().as_dict(), np.zeros(4), np.zeros(2))
    for name, want in zip("ABCD", (A, B, C, D)):
        assert lin[name].shape == want.shape
        assert_close(lin[name], want, name)
    # the textbook shape: an unstable pole (the pendulum falls) and a free cart (a pole at 0)
    poles = np.linalg.eigvals(lin["A"])
    assert np.sum(poles.real > 1.0) == 1 and np.min(np.abs(poles)) < 1e-12


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_random_operating_point_matches_the_closed_form(fmu_path, seed):
    params, x, u = random_point(seed)
    start = {**params, **dict(zip(linearize.STATES, x)), **dict(zip(linearize.INPUTS, u))}
    lin = linearize.linearize(fmu_path, start)
    assert lin["parameters"] == pytest.approx(params, rel=0, abs=0)
    A, B, C, D = closed_form_model(params, x, u)
    for name, want in zip("ABCD", (A, B, C, D)):
        assert_close(lin[name], want, f"seed {seed}: {name}")
    # and the random point is a real test: the nonlinear terms are all there
    assert np.count_nonzero(np.abs(A[2:, :]) > 1e-6) >= 6 and np.abs(C[4, 1:]).min() > 0   # E does not depend on q1


def test_state_space_and_lqr_gain_equal_the_controllers(fmu_path, controller_fmu_path):
    import control

    lin = linearize.linearize(fmu_path)
    system = linearize.state_space(lin)
    assert isinstance(system, control.StateSpace)
    assert system.state_labels == list(linearize.STATES) and system.input_labels == list(linearize.INPUTS)
    assert system.output_labels == list(linearize.OUTPUTS)
    assert np.linalg.matrix_rank(control.ctrb(lin["A"], lin["B"][:, :1])) == 4
    design = linearize.controller_design(controller_fmu_path, lin["parameters"])
    assert design["weights"] == dict(Q_q1=1.0, Q_q2=10.0, Q_qd1=1.0, Q_qd2=1.0, R_tau1=0.1)
    K = linearize.lqr_tau1(lin, design["weights"])
    assert_close(K, design["K"], "K", tol=1e-6)
    # tau1 = -K x stabilizes the linearization
    assert np.all(np.linalg.eigvals(lin["A"] - lin["B"][:, :1] @ K[None, :]).real < 0)


def test_lqr_gain_equals_the_controllers_for_another_plant_and_weights(fmu_path, controller_fmu_path):
    plant = dict(m1=2.0, m2=0.3, l=0.8, g=9.81, fp=0.05, fa=0.002)
    weights = dict(Q_q1=5.0, Q_q2=40.0, Q_qd1=0.5, Q_qd2=2.0, R_tau1=0.3)
    lin = linearize.linearize(fmu_path, plant)
    design = linearize.controller_design(controller_fmu_path, lin["parameters"], weights)
    assert design["weights"] == weights
    K = linearize.lqr_tau1(lin, weights)
    assert_close(K, design["K"], "K", tol=1e-6)
    default = linearize.controller_design(controller_fmu_path, cf.Params().as_dict())["K"]
    assert np.max(np.abs(K - default)) > 1.0   # a different design, so the comparison means something


def test_command_line_writes_json_and_bode(tmp_path):
    out, bode = tmp_path / "lin.json", tmp_path / "bode.png"
    done = subprocess.run([sys.executable, str(ROOT / "examples" / "linearize.py"), "--json", str(out),
                           "--bode", str(bode)], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert "controllable with tau1 alone: yes" in done.stdout
    data = json.loads(out.read_text())
    assert data["states"] == ["q1", "q2", "qd1", "qd2"] and data["inputs"] == ["tau1", "tau2"]
    assert np.array(data["A"]).shape == (4, 4) and np.array(data["B"]).shape == (4, 2)
    assert np.array(data["C"]).shape == (7, 4) and np.array(data["D"]).shape == (7, 2)
    assert len(data["K"]) == 4 and np.allclose(data["K"], data["K_controller"], rtol=0, atol=1e-6)
    A, B, _, _ = closed_form_model(cf.Params().as_dict(), np.zeros(4), np.zeros(2))
    assert_close(data["A"], A, "A (json)")
    from PIL import Image
    assert Image.open(bode).size[0] >= 640

    bad = subprocess.run([sys.executable, str(ROOT / "examples" / "linearize.py"), "--start", "m9=1"],
                         capture_output=True, text=True)
    assert bad.returncode == 1 and "no variable named 'm9'" in bad.stderr
    refused = subprocess.run([sys.executable, str(ROOT / "examples" / "linearize.py"), "--start", "m1=-1"],
                             capture_output=True, text=True)
    assert refused.returncode == 1 and "m1 = -1 is invalid" in refused.stderr, refused.stderr
