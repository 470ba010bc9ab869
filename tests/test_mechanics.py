"""The Newton-Euler unit (fmu_src/mechanics) through the ctypes shim, against the
closed form of docs/model.md (tests/closed_form.py) and against independent references for
general chains.

Tolerance: 1e-12 relative, where "relative" is always to the sum of the magnitudes of
the terms that make up the value (|a - b| <= 1e-12 * sum_k |term_k|). That is the
scale of the rounding error of any floating-point evaluation of a sum: each term
carries an error of a few ulps of itself, and a cancellation between terms makes the
result small without making those errors smaller. A scale of |b| alone would fail
spuriously near cancellation; a scale of max(1, |b|) would be meaningless for values
far from 1. 1e-12 is ~4500 ulps: room for the dozens of operations of a Newton-Euler
pass, yet six orders of magnitude below any modelling error (a wrong sign, a missing
term or a swapped index changes the result by O(1) of the scale).
"""

from __future__ import annotations

import numpy as np
import pytest

import closed_form as cf
from mechanics import Mechanics

RTOL = 1e-12
N_POINTS = 1500


@pytest.fixture(scope="module")
def mech(test_library) -> Mechanics:
    return Mechanics(test_library)


def random_params(rng) -> cf.Params:
    return cf.Params(m1=rng.uniform(0.2, 5), m2=rng.uniform(0.05, 3), l=rng.uniform(0.1, 2),
                     g=rng.uniform(0, 20), fp=rng.uniform(0, 2), fa=rng.uniform(0, 2))


def random_points(seed: int, n: int = N_POINTS):
    """(params, q, qd, qdd, tau): angles over four turns each way, velocities up to 20,
    accelerations and forces up to 50."""
    rng = np.random.default_rng(seed)
    for _ in range(n):
        p = random_params(rng)
        q = np.array([rng.uniform(-10, 10), rng.uniform(-4 * np.pi, 4 * np.pi)])
        qd = rng.uniform(-20, 20, 2)
        qdd = rng.uniform(-50, 50, 2)
        tau = rng.uniform(-50, 50, 2)
        yield p, q, qd, qdd, tau


def cartpole_id_scale(p, q, qd, qdd) -> np.ndarray:
    """Per row, the sum of |terms| of M qdd + C + f (the closed form, with the rod's mp, s, J)."""
    c2, s2 = abs(np.cos(q[1])), abs(np.sin(q[1]))
    return np.array([
        (p.m1 + p.mp) * abs(qdd[0]) + p.s * c2 * abs(qdd[1]) + p.s * s2 * qd[1] ** 2
        + p.fp * abs(qd[0]),
        p.s * c2 * abs(qdd[0]) + p.J * abs(qdd[1]) + p.s * abs(p.g) * s2
        + p.fa * abs(qd[1]),
    ])


def fd_scale(M, r_scale, qdd) -> np.ndarray:
    """First-order bound on the error of qdd = M^-1 r when r and M carry relative rounding
    errors: |M^-1| (|r terms| + |M| |qdd|), componentwise (condition-aware, so that a badly
    scaled M, e.g. m2 l^2 << m1 + m2, neither hides nor fakes an error)."""
    Minv = np.linalg.inv(M)
    return np.abs(Minv) @ (r_scale + np.abs(M) @ np.abs(qdd))


def assert_close(actual, expected, scale, what, rtol=RTOL):
    actual, expected, scale = np.asarray(actual), np.asarray(expected), np.asarray(scale)
    err = np.abs(actual - expected)
    bad = err > rtol * scale
    assert not bad.any(), (f"{what}: |diff| {err[bad]} > {rtol:g} * scale {scale[bad]} "
                           f"(actual {actual[bad]}, expected {expected[bad]})")


# ---------------------------------------------------------------------------
# cart-pole against SPEC's closed form
# ---------------------------------------------------------------------------


def test_inverse_dynamics_matches_closed_form(mech):
    worst = 0.0
    for p, q, qd, qdd, _ in random_points(seed=1):
        tau = mech.cartpole_inverse_dynamics(p, q, qd, qdd)
        ref = cf.inverse_dynamics(p, q, qd, qdd)
        scale = cartpole_id_scale(p, q, qd, qdd)
        assert_close(tau, ref, scale, f"ID at p={p}, q={q}, qd={qd}, qdd={qdd}")
        worst = max(worst, float(np.max(np.abs(tau - ref) / scale)))
    assert worst < RTOL


SHAPES = pytest.mark.parametrize("any_shape", [False, True], ids=["cartpole_shape", "any_shape"])


@SHAPES
def test_mass_matrix_bias_energy_match_closed_form(mech, any_shape):
    for p, q, qd, _, tau in random_points(seed=2):
        r = mech.cartpole_forward_dynamics(p, q, qd, tau, any_shape)
        where = f"p={p}, q={q}, qd={qd}"
        # M_ij is bounded by sqrt(M_ii M_jj) (Cauchy-Schwarz for an SPD matrix): its natural scale,
        # also where cos q2 ~ 0 makes M_12 itself vanish.
        M_ref = cf.mass_matrix(p, q)
        d = np.sqrt(np.diag(M_ref))
        assert_close(r.M, M_ref, np.outer(d, d), f"M at {where}")
        bias_scale = cartpole_id_scale(p, q, qd, np.zeros(2))
        assert_close(r.bias, cf.bias(p, q, qd), bias_scale, f"C + f at {where}")
        assert_close(r.energy, cf.energy(p, q, qd), np.abs(cf.energy_terms(p, q, qd)).sum(), f"E at {where}")


@SHAPES
def test_forward_dynamics_matches_closed_form(mech, any_shape):
    for p, q, qd, _, tau in random_points(seed=3):
        r = mech.cartpole_forward_dynamics(p, q, qd, tau, any_shape)
        ref = cf.forward_dynamics(p, q, qd, tau)
        r_scale = np.abs(tau) + cartpole_id_scale(p, q, qd, np.zeros(2))
        assert_close(r.qdd, ref, fd_scale(cf.mass_matrix(p, q), r_scale, ref), f"qdd at p={p}, q={q}, qd={qd}")


def test_forward_dynamics_inverts_inverse_dynamics(mech):
    for p, q, qd, qdd, _ in random_points(seed=4, n=1000):
        tau = mech.cartpole_inverse_dynamics(p, q, qd, qdd)
        back = mech.cartpole_forward_dynamics(p, q, qd, tau).qdd
        r_scale = np.abs(tau) + cartpole_id_scale(p, q, qd, qdd)
        assert_close(back, qdd, fd_scale(cf.mass_matrix(p, q), r_scale, qdd), f"FD(ID(qdd)) at p={p}, q={q}")


def test_every_valid_cartpole_runs_the_code_compiled_for_its_shape(mech):
    """chain_build hands the FMU the version compiled for the cart-pole's shape
    whenever the parameters are valid (the FMU refuses l <= 0), and the general one for a
    chain of another shape (l = 0 puts the pole's mass at the hinge)."""
    rng = np.random.default_rng(11)
    for _ in range(200):
        assert mech.cartpole_has_compiled_shape(random_params(rng))
    assert mech.cartpole_has_compiled_shape(cf.Params(1, 1, 1e-300, 0, 0, 0))
    assert not mech.cartpole_has_compiled_shape(cf.Params(1, 1, 0.0, 9.81, 0, 0))


def test_compiled_shape_gives_the_general_code_s_numbers_bit_for_bit(mech):
    """Both versions run the same operations in the same order (serial_chain_recursion.h);
    the constant shape only removes the branches around them."""
    for p, q, qd, _, tau in random_points(seed=12, n=500):
        fast = mech.cartpole_forward_dynamics(p, q, qd, tau)
        general = mech.cartpole_forward_dynamics(p, q, qd, tau, any_shape=True)
        for name in ("M", "bias", "qdd"):
            np.testing.assert_array_equal(getattr(fast, name), getattr(general, name), err_msg=f"{name} at {p}, {q}")
        assert fast.energy == general.energy


def test_mass_matrix_spd_and_singularity_formula(mech):
    for p, q, qd, _, tau in random_points(seed=5, n=1000):
        M = mech.cartpole_forward_dynamics(p, q, qd, tau).M
        assert M[0, 1] == M[1, 0]
        assert np.all(np.linalg.eigvalsh(M) > 0)
        # det M = m2 l^2 (m1 + m2 sin^2 q2) (SPEC)
        det = p.m2 * p.l ** 2 * (p.m1 + p.m2 * np.sin(q[1]) ** 2)
        assert abs(np.linalg.det(M) - det) <= 1e-12 * M[0, 0] * M[1, 1]


def test_special_configurations(mech):
    """Upright/hanging, zero velocity: exact structure of the closed form."""
    p = cf.Params()
    zero = np.zeros(2)
    for q2, sign in [(0.0, 1.0), (np.pi, -1.0), (-np.pi, -1.0), (2 * np.pi, 1.0)]:
        r = mech.cartpole_forward_dynamics(p, [0.3, q2], zero, zero)
        assert r.M[0, 1] == pytest.approx(sign * p.m2 * p.l, rel=1e-15)
        assert r.energy == pytest.approx(sign * p.m2 * p.g * p.l, rel=1e-15)
        # sin of the rounded angle is at most ~2.5e-16: the gravity term is zero up to that
        assert np.all(np.abs(r.bias) <= 1e-15 * p.m2 * p.g * p.l)
    # horizontal rod: gravity torque is -m2 g l sin q2 = -+ m2 g l, no coupling in M
    for q2 in (np.pi / 2, -np.pi / 2):
        r = mech.cartpole_forward_dynamics(p, [0.0, q2], zero, zero)
        assert abs(r.M[0, 1]) <= 1e-15 * p.m2 * p.l
        assert r.bias[1] == pytest.approx(-p.m2 * p.g * p.l * np.sin(q2), rel=1e-15)
        # tipping over: released horizontal with the tip toward +q1, the pole falls further
        # (qdd2 > 0), the cart is pushed back only through the coupling, which vanishes here
        assert np.sign(r.qdd[1]) == np.sign(q2)


# ---------------------------------------------------------------------------
# general chains (shim_chain_dynamics)
# ---------------------------------------------------------------------------


def random_rotation(rng) -> np.ndarray:
    Q, R = np.linalg.qr(rng.normal(size=(3, 3)))
    Q = Q @ np.diag(np.sign(np.diag(R)))
    if np.linalg.det(Q) < 0:
        Q[:, 0] = -Q[:, 0]
    return Q


def random_inertia(rng) -> np.ndarray:
    """A physically valid rotational inertia (principal moments from second moments of a
    mass distribution, so they satisfy the triangle inequality), randomly rotated."""
    x, y, z = rng.uniform(0.01, 0.3, 3)
    Q = random_rotation(rng)
    return Q @ np.diag([y + z, x + z, x + y]) @ Q.T


def random_chain(rng, n: int) -> dict:
    return dict(
        type=list(rng.integers(0, 2, n)),
        axis=list(rng.integers(0, 3, n)),
        R0=[random_rotation(rng) for _ in range(n)],
        p0=[rng.normal(scale=0.5, size=3) for _ in range(n)],
        mass=list(rng.uniform(0.1, 3, n)),
        com=[rng.normal(scale=0.3, size=3) for _ in range(n)],
        inertia=[random_inertia(rng) for _ in range(n)],
        damping=list(rng.uniform(0, 1, n)),
        gravity=rng.normal(size=3) * rng.uniform(0, 20) / np.sqrt(3),
    )


def random_state(rng, chain):
    n = len(chain["type"])
    q = np.where(np.array(chain["type"]) == 1, rng.uniform(-4 * np.pi, 4 * np.pi, n), rng.uniform(-2, 2, n))
    return q, rng.uniform(-5, 5, n), rng.uniform(-50, 50, n)


def chains(seed: int, count: int):
    rng = np.random.default_rng(seed)
    for k in range(count):
        chain = random_chain(rng, 3 + k % 2)
        for _ in range(5):
            yield chain, *random_state(rng, chain)


def test_chain_id_equals_mass_matrix_times_qdd_plus_bias(mech):
    """ID(q, qd, qdd) = M(q) qdd + bias(q, qd): the three C entry points are consistent."""
    for chain, q, qd, qdd in chains(seed=10, count=100):
        r = mech.chain_dynamics(chain, q, qd, qdd)
        _, bias_scale = cf.chain_bias_with_scale(chain, q, qd)
        scale = np.abs(r.M) @ np.abs(qdd) + bias_scale
        assert_close(r.tau, r.M @ qdd + r.bias, scale, f"ID vs M qdd + bias, chain {chain}, q={q}")


def test_chain_matches_lagrangian_reference(mech):
    """M, bias and ID of random 3- and 4-joint chains (rotated joint frames, offsets, full
    inertia tensors, off-axis centres of mass, damping, arbitrary gravity) against the
    Lagrangian of closed_form.chain_*: M from the Jacobians, C from Christoffel symbols."""
    for chain, q, qd, qdd in chains(seed=11, count=100):
        r = mech.chain_dynamics(chain, q, qd, qdd)
        M_ref = cf.chain_mass_matrix(chain, q)
        d = np.sqrt(np.diag(M_ref))
        assert_close(r.M, M_ref, np.outer(d, d), f"M of chain {chain} at q={q}")
        b_ref, b_scale = cf.chain_bias_with_scale(chain, q, qd)
        assert_close(r.bias, b_ref, b_scale, f"bias of chain {chain} at q={q}, qd={qd}")
        tau_ref = M_ref @ qdd + b_ref
        assert_close(r.tau, tau_ref, np.abs(M_ref) @ np.abs(qdd) + b_scale, f"ID of chain {chain}")


def test_chain_forward_inverts_inverse_and_mass_matrix_spd(mech):
    for chain, q, qd, qdd in chains(seed=12, count=100):
        r = mech.chain_dynamics(chain, q, qd, qdd)
        assert np.array_equal(r.M, r.M.T)
        assert np.all(np.linalg.eigvalsh(r.M) > 0)
        _, bias_scale = cf.chain_bias_with_scale(chain, q, qd)
        r_scale = np.abs(r.M) @ np.abs(qdd) + bias_scale
        assert_close(r.qdd, qdd, fd_scale(r.M, r_scale, qdd), f"FD(ID(qdd)) of chain {chain}")


def test_cartpole_as_general_chain(mech):
    """SPEC's frames as a general chain (0R1 = Rx(+90 deg), joint 1 along y1, joint 2 about
    z2, tip at [l,0,0], gravity -x0) reproduce the closed form: the frame conventions of the
    chain builder are the SPEC's."""
    R01 = np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0]], dtype=float)
    for p, q, qd, qdd, _ in random_points(seed=13, n=200):
        chain = dict(type=[0, 1], axis=[1, 2], R0=[R01, np.eye(3)], p0=[np.zeros(3)] * 2, mass=[p.m1, p.m2],
                     com=[np.zeros(3), [p.l, 0, 0]], inertia=[np.zeros((3, 3))] * 2, damping=[p.fp, p.fa],
                     gravity=[-p.g, 0, 0])
        r = mech.chain_dynamics(chain, q, qd, qdd)
        assert_close(r.tau, cf.inverse_dynamics(p, q, qd, qdd), cartpole_id_scale(p, q, qd, qdd), "ID")


def test_physical_pendulum_closed_form(mech):
    """One revolute joint, hand-derived: a rigid body with inertia tensor I about its centre
    of mass c (link frame), hinged about the unit axis e of the link frame, whose
    orientation is R(theta) = R0 Rot(e, theta). Kinetic energy 1/2 I_e thetad^2 with
    I_e = e.I.e + m (|c|^2 - (e.c)^2) (parallel axes); potential V = -m g.(p0 + R c), so
        tau = I_e thetadd - m g.(R (e x c)) + d thetad
    (d/dtheta R c = R (e x c); the gyroscopic term w x I w has no component along w = thetad e).
    Textbook case: axis z, c = [a, 0, 0], gravity -y, R0 = 1 gives
        tau = (Izz + m a^2) thetadd + m g a cos(theta) + d thetad."""
    rng = np.random.default_rng(20)
    # textbook case, exact formula
    for _ in range(200):
        m, a, Izz, g, d = rng.uniform(0.1, 3), rng.uniform(0.05, 1), rng.uniform(0.01, 1), rng.uniform(0, 20), \
            rng.uniform(0, 1)
        I = np.diag([rng.uniform(0.01, 1), rng.uniform(0.01, 1), Izz])
        th, thd, thdd = rng.uniform(-4 * np.pi, 4 * np.pi), rng.uniform(-20, 20), rng.uniform(-50, 50)
        chain = dict(type=[1], axis=[2], R0=[np.eye(3)], p0=[rng.normal(size=3)], mass=[m], com=[[a, 0, 0]],
                     inertia=[I], damping=[d], gravity=[0, -g, 0])
        r = mech.chain_dynamics(chain, [th], [thd], [thdd])
        terms = np.array([Izz * thdd, m * a * a * thdd, m * g * a * np.cos(th), d * thd])
        assert_close(r.tau, [terms.sum()], [np.abs(terms).sum()], "textbook pendulum")
        assert_close(r.M, [[Izz + m * a * a]], [[Izz + m * a * a]], "pendulum inertia about the hinge")
    # general orientation, full inertia tensor, off-axis centre of mass
    for _ in range(200):
        ax = int(rng.integers(0, 3))
        e = np.eye(3)[ax]
        m, d = rng.uniform(0.1, 3), rng.uniform(0, 1)
        c, I, R0 = rng.normal(scale=0.5, size=3), random_inertia(rng), random_rotation(rng)
        gvec = rng.normal(size=3) * 5
        th, thd, thdd = rng.uniform(-4 * np.pi, 4 * np.pi), rng.uniform(-20, 20), rng.uniform(-50, 50)
        chain = dict(type=[1], axis=[ax], R0=[R0], p0=[rng.normal(size=3)], mass=[m], com=[c], inertia=[I],
                     damping=[d], gravity=gvec)
        r = mech.chain_dynamics(chain, [th], [thd], [thdd])
        Ie = e @ I @ e + m * (c @ c - (e @ c) ** 2)
        Rot = np.eye(3)
        u, v = (ax + 1) % 3, (ax + 2) % 3
        Rot[u, u] = Rot[v, v] = np.cos(th)
        Rot[u, v], Rot[v, u] = -np.sin(th), np.sin(th)
        grav = -m * gvec @ (R0 @ Rot @ np.cross(e, c))
        terms = np.array([Ie * thdd, grav, d * thd])
        scale = (abs(e @ I @ e) + m * (c @ c)) * abs(thdd) + m * np.linalg.norm(gvec) * np.linalg.norm(c) + d * abs(thd)
        assert_close(r.tau, [terms.sum()], [scale], "tilted physical pendulum")


def test_prismatic_on_a_tilted_axis_closed_form(mech):
    """A slider on a fixed tilted rail: no rotation, so tau = m qdd - m g.(R0 e) + d qd,
    whatever the offset, the centre of mass or the inertia tensor."""
    rng = np.random.default_rng(21)
    for _ in range(200):
        ax = int(rng.integers(0, 3))
        R0 = random_rotation(rng)
        m, d = rng.uniform(0.1, 3), rng.uniform(0, 1)
        gvec = rng.normal(size=3) * 5
        s, sd, sdd = rng.uniform(-2, 2), rng.uniform(-20, 20), rng.uniform(-50, 50)
        chain = dict(type=[0], axis=[ax], R0=[R0], p0=[rng.normal(size=3)], mass=[m], com=[rng.normal(size=3)],
                     inertia=[random_inertia(rng)], damping=[d], gravity=gvec)
        r = mech.chain_dynamics(chain, [s], [sd], [sdd])
        terms = np.array([m * sdd, -m * gvec @ R0[:, ax], d * sd])
        assert_close(r.tau, [terms.sum()], [m * abs(sdd) + m * np.linalg.norm(gvec) + d * abs(sd)], "slider")
        assert_close(r.M, [[m]], [[m]], "slider mass")


def test_bead_on_rotating_rod_closed_form(mech):
    """Revolute (about z0) then prismatic along x1 with an offset p0 = [a, 0, 0]: a link of
    mass m1, inertia I1 (any tensor), com at [b, 0, 0] on the rotating arm, and a slider of
    mass m2 and inertia I2 whose centre is at the slider origin, radius r = a + s.
    Planar motion about z, gravity -y0 (hand-derived Lagrangian):
        M = [[I1zz + m1 b^2 + I2zz + m2 r^2, 0], [0, m2]]
        tau1 = M11 thdd + 2 m2 r sd thd + (m1 b + m2 r) g cos th + d1 thd
        tau2 = m2 sdd - m2 r thd^2 + m2 g sin th + d2 sd
    The off-diagonal entries of the inertia tensors must not matter: w stays along z."""
    rng = np.random.default_rng(22)
    for _ in range(300):
        m1, m2, a, b, g = rng.uniform(0.1, 3), rng.uniform(0.1, 3), rng.uniform(-1, 1), rng.uniform(-1, 1), \
            rng.uniform(0, 20)
        d1, d2 = rng.uniform(0, 1, 2)
        I1, I2 = random_inertia(rng), random_inertia(rng)
        th, s = rng.uniform(-4 * np.pi, 4 * np.pi), rng.uniform(-2, 2)
        thd, sd = rng.uniform(-20, 20, 2)
        thdd, sdd = rng.uniform(-50, 50, 2)
        chain = dict(type=[1, 0], axis=[2, 0], R0=[np.eye(3)] * 2, p0=[np.zeros(3), [a, 0, 0]], mass=[m1, m2],
                     com=[[b, 0, 0], np.zeros(3)], inertia=[I1, I2], damping=[d1, d2], gravity=[0, -g, 0])
        r = mech.chain_dynamics(chain, [th, s], [thd, sd], [thdd, sdd])
        rad = a + s
        M11 = I1[2, 2] + m1 * b * b + I2[2, 2] + m2 * rad * rad
        t1 = np.array([M11 * thdd, 2 * m2 * rad * sd * thd, (m1 * b + m2 * rad) * g * np.cos(th), d1 * thd])
        t2 = np.array([m2 * sdd, -m2 * rad * thd ** 2, m2 * g * np.sin(th), d2 * sd])
        scale1 = (I1[2, 2] + m1 * b * b + I2[2, 2] + m2 * rad * rad) * abs(thdd) + np.abs(t1[1:]).sum() \
            + m2 * (abs(a) + abs(s)) ** 2 * abs(thdd)
        scale2 = np.abs(t2).sum() + m2 * (abs(a) + abs(s)) * thd ** 2
        assert_close(r.tau, [t1.sum(), t2.sum()], [scale1, scale2], f"bead on rod, a={a}, s={s}")
        assert_close(r.M, [[M11, 0], [0, m2]], [[M11, np.sqrt(M11 * m2)], [np.sqrt(M11 * m2), m2]], "bead M")
        assert_close(r.qdd, [thdd, sdd], fd_scale(r.M, np.array([scale1, scale2]), np.array([thdd, sdd])),
                     "bead FD(ID)")


# ---------------------------------------------------------------------------
# the shape, and the tangents (shim_chain_shape, shim_chain_tangents)
# ---------------------------------------------------------------------------

# (revolute, axis, rotated, offset, com_offset, inertia) per joint, as tests/c/mechanics_shim.c
# compiles them (SC_DEFINE_ALGORITHMS): two poles in series on a cart, with point masses or rods,
# and a chain with every fixed datum there
COMPILED_SHAPES = {
    "double_pole": [(0, 1, 1, 0, 0, 0), (1, 2, 0, 0, 1, 0), (1, 2, 0, 1, 1, 0)],
    "double_pole_rods": [(0, 1, 1, 0, 0, 0), (1, 2, 0, 0, 1, 1), (1, 2, 0, 1, 1, 1)],
    "everything": [(1, 0, 1, 1, 1, 1), (0, 1, 1, 1, 1, 1), (1, 2, 1, 1, 1, 1)],
}


def chain_of_shape(rng, shape) -> dict:
    """A random chain whose fixed data are zero (or the identity) where the shape says so."""
    chain = random_chain(rng, len(shape))
    for i, (revolute, axis, rotated, offset, com_offset, inertia) in enumerate(shape):
        chain["type"][i], chain["axis"][i] = revolute, axis
        chain["R0"][i] = chain["R0"][i] if rotated else np.eye(3)
        chain["p0"][i] = chain["p0"][i] if offset else np.zeros(3)
        chain["com"][i] = chain["com"][i] if com_offset else np.zeros(3)
        chain["inertia"][i] = chain["inertia"][i] if inertia else np.zeros((3, 3))
    return chain


def tangent_cases(seed: int, count: int):
    """(name, chain or None, params, state and direction): the cart-pole's two shapes (chain
    None: built by chain_build from cartpole_joints), the three compiled three-joint shapes, and general
    chains of any shape."""
    rng = np.random.default_rng(seed)
    for k in range(count):
        p = random_params(rng)
        if k % 2:
            p = cf.Params(p.m1, p.m2, p.l, p.g, p.fp, p.fa, m_rod=rng.uniform(0.01, 2))
        for name, chain in [("cartpole", None), *((s, chain_of_shape(rng, COMPILED_SHAPES[s])) for s in COMPILED_SHAPES),
                            ("any", random_chain(rng, 3 + k % 3))]:
            n = 2 if chain is None else len(chain["type"])
            q = rng.uniform(-4, 4, n)
            x = [q, *rng.uniform(-5, 5, (3, n)), *rng.uniform(-1, 1, (4, n))]   # q qd qdd tau, dq dqd dqdd dtau
            link = int(rng.integers(0, n))
            yield name, chain, p, x, link, rng.normal(size=3)


TANGENT_OF = {"tau": "dtau", "tau_no_gravity": "dtau_no_gravity", "qdd": "dqdd", "E": "dE",
              "position": "dposition"}


def test_shape_is_read_off_the_numbers(mech):
    """sc_add_joint's shape: a datum counts as there when any number of it is not zero
    (-0.0 is zero; the identity is no rotation)."""
    rng = np.random.default_rng(31)
    chain = chain_of_shape(rng, COMPILED_SHAPES["double_pole"])
    chain["R0"][1] = -0.0 * np.ones((3, 3)) + np.eye(3)
    chain["com"][0] = np.array([0.0, -0.0, 0.0])
    assert [tuple(j.values()) for j in mech.chain_shape(chain)] == COMPILED_SHAPES["double_pole"]
    chain["p0"][1] = np.array([0.0, 0.0, 1e-300])          # one tiny number is an offset
    chain["inertia"][2] = np.diag([0.0, 0.0, 5e-324])      # and a rotational inertia
    shape = mech.chain_shape(chain)
    assert shape[1]["offset"] == 1 and shape[2]["inertia"] == 1
    chain["R0"][0] = np.eye(3)                              # the cart's rail, no longer rotated
    assert mech.chain_shape(chain)[0]["rotated"] == 0


def test_tangents_match_central_differences(mech):
    """Every tangent twin, through sc_any_shape and through code compiled for the shape, against
    central differences of the plain algorithms along the same direction (step h = 1e-6:
    truncation ~h^2, rounding ~eps |f| / h ~ 2e-10 |f|; a wrong or missing term is O(1))."""
    h, worst, n = 1e-6, 0.0, 0
    for name, chain, p, x, link, point in tangent_cases(seed=32, count=40):
        q, qd, qdd, tau, dq, dqd, dqdd, dtau = x
        for compiled in ([False] if name == "any" else [False, True]):
            r = mech.chain_tangents(chain, *x, link, point, compiled, p)
            plus = mech.chain_tangents(chain, q + h * dq, qd + h * dqd, qdd + h * dqdd, tau + h * dtau, *x[4:], link,
                                       point, compiled, p)
            minus = mech.chain_tangents(chain, q - h * dq, qd - h * dqd, qdd - h * dqdd, tau - h * dtau, *x[4:], link,
                                        point, compiled, p)
            for value, tangent in TANGENT_OF.items():
                fd = (np.asarray(plus[value]) - np.asarray(minus[value])) / (2 * h)
                scale = 1.0 + np.abs(r[value]) + np.abs(r[tangent])
                err = np.max(np.abs(r[tangent] - fd) / scale)
                assert err < 1e-6, f"{name}, compiled={compiled}: d{value} = {r[tangent]}, differences {fd}"
                worst = max(worst, err)
            n += 1
    assert n == 40 * 9 and worst < 1e-6


def test_compiled_tangents_are_the_general_code_s_bit_for_bit(mech):
    """The tangent twins compiled for a constant shape (the cart-pole's two, and three
    three-joint shapes) run the general code's operations: the same bits. The shim also
    checks that each tangent's primal value is the plain algorithm's, bit for bit."""
    n = 0
    for name, chain, p, x, link, point in tangent_cases(seed=33, count=60):
        if name == "any":
            continue
        fast = mech.chain_tangents(chain, *x, link, point, True, p)
        general = mech.chain_tangents(chain, *x, link, point, False, p)
        for key in fast:
            assert np.asarray(fast[key]).tobytes() == np.asarray(general[key]).tobytes(), f"{name}: {key}"
        n += 1
    assert n == 60 * 4


def test_the_compiled_three_joint_shapes_are_those_of_their_chains(mech):
    """chain_of_shape builds what the shim's compiled shapes declare (else chain_tangents with
    compiled=True refuses), and a chain of another shape finds no compiled set."""
    rng = np.random.default_rng(34)
    for name, shape in COMPILED_SHAPES.items():
        chain = chain_of_shape(rng, shape)
        assert [tuple(j.values()) for j in mech.chain_shape(chain)] == shape, name
        mech.chain_tangents(chain, *rng.uniform(-1, 1, (8, 3)), 2, np.ones(3), compiled=True)
    other = chain_of_shape(rng, COMPILED_SHAPES["double_pole"])
    other["p0"][1] = np.array([0.1, 0.0, 0.0])
    with pytest.raises(ValueError):
        mech.chain_tangents(other, *rng.uniform(-1, 1, (8, 3)), 2, np.ones(3), compiled=True)


def test_edge_parameters_still_run_a_compiled_shape(mech):
    """The cart-pole's shape comes from its one joint list; the numbers only decide whether the
    pole has rotational inertia. Valid parameters at the edges of their ranges must land on one
    of the two compiled shapes, never on the general code."""
    for m_rod, expected in [(0.0, "point_mass"), (-0.0, "point_mass"), (5e-324, "point_mass"),
                            (1e-300, "rod"), (2.0, "rod"), (1e100, "rod")]:
        for m2, l in [(0.5, 0.5), (0.0 if m_rod > 1e-300 else 0.5, 1.0), (1e-100, 1e-100), (3.0, 1e100)]:
            p = cf.Params(1.0, m2, l, 9.81, 0.1, 0.01, m_rod=m_rod)
            got = mech.cartpole_compiled_shape(p)
            assert got is not None, f"m_rod={m_rod}, m2={m2}, l={l}"
            if l == 0.5:
                assert got == expected, f"m_rod={m_rod}"
