"""Independent numpy reference of the cart-pole physics of the contract (docs/model.md).

Written from the closed-form equations of the contract only (never from the C code).
With the pendulum's mass mp = m2 + m_rod, its first moment s = (m2 + m_rod/2) l and its
inertia about the hinge J = (m2 + m_rod/3) l^2 (m_rod = 0: the seed's massless rod):

    M(q) qdd + C(q, qd) + f(qd) = tau

    M = [[m1 + mp,      s cos q2],
         [s cos q2,     J       ]]
    C = [-s sin q2 qd2^2,  -s g sin q2]
    f = [fp qd1,  fa qd2]
    E = 1/2 (m1+mp) qd1^2 + s cos q2 qd1 qd2 + 1/2 J qd2^2 + s g cos q2

Conventions: q2 = 0 is upright, q2 = +-pi hanging down; the state vector of the
ODE is x = [q1, q2, qd1, qd2], as in the FMU.

Besides the cart-pole, `chain_*` is an independent Lagrangian reference of a
general serial chain in the frame convention of serial_chain.h (as documented in
the header, not as implemented): M from the body Jacobians, C from the
Christoffel symbols with dM/dq by complex-step differentiation (exact to rounding),
gravity from the potential's gradient (also complex-step).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np


@dataclass(frozen=True)
class Params:
    m1: float = 1.0
    m2: float = 0.5
    l: float = 0.5  # noqa: E741 (the contract's name)
    g: float = 9.81
    fp: float = 0.1
    fa: float = 0.01
    m_rod: float = 0.0

    @property
    def mp(self) -> float:
        """The pendulum's mass, tip and rod."""
        return self.m2 + self.m_rod

    @property
    def s(self) -> float:
        """Its first moment about the hinge."""
        return (self.m2 + self.m_rod / 2) * self.l

    @property
    def J(self) -> float:
        """Its moment of inertia about the hinge."""
        return (self.m2 + self.m_rod / 3) * self.l ** 2

    def as_dict(self) -> dict[str, float]:
        return asdict(self)

    def as_array(self) -> np.ndarray:
        """In the order m1 m2 l g fp fa m_rod (the order of the C shim)."""
        return np.array([self.m1, self.m2, self.l, self.g, self.fp, self.fa, self.m_rod], dtype=float)


PARAMETER_NAMES = ("m1", "m2", "l", "g", "fp", "fa", "m_rod")


def _p(p) -> Params:
    if isinstance(p, Params):
        return p
    return Params(**{k: float(p[k]) for k in PARAMETER_NAMES if k in p})


def mass_matrix(p, q) -> np.ndarray:
    p = _p(p)
    c2 = np.cos(q[1])
    return np.array([[p.m1 + p.mp, p.s * c2],
                     [p.s * c2, p.J]])


def coriolis_gravity(p, q, qd) -> np.ndarray:
    """C(q, qd): centrifugal plus gravity, without friction."""
    p = _p(p)
    s2 = np.sin(q[1])
    return np.array([-p.s * s2 * qd[1] ** 2,
                     -p.s * p.g * s2])


def friction(p, qd) -> np.ndarray:
    p = _p(p)
    return np.array([p.fp * qd[0], p.fa * qd[1]])


def bias(p, q, qd) -> np.ndarray:
    """C(q, qd) + f(qd), i.e. the inverse dynamics at qdd = 0."""
    return coriolis_gravity(p, q, qd) + friction(p, qd)


def inverse_dynamics(p, q, qd, qdd) -> np.ndarray:
    return mass_matrix(p, q) @ np.asarray(qdd, dtype=float) + bias(p, q, qd)


def forward_dynamics(p, q, qd, tau) -> np.ndarray:
    """qdd = M^-1 (tau - C - f), by Cramer's rule on the 2x2 system (det from the formula)."""
    p = _p(p)
    M = mass_matrix(p, q)
    r = np.asarray(tau, dtype=float) - bias(p, q, qd)
    # det M = m2 l^2 (m1 + m2 sin^2 q2) without a rod; in general (m1 + mp) J - s^2 cos^2 q2, written
    # as a sum of non-negative terms: m1 J + mp J - s^2 + s^2 sin^2 q2, mp J - s^2 = m_rod l^2 (m2/3 + m_rod/12)
    det = (p.m1 * p.J + p.m_rod * p.l ** 2 * (p.m2 / 3 + p.m_rod / 12) + p.s ** 2 * np.sin(q[1]) ** 2)
    return np.array([(M[1, 1] * r[0] - M[0, 1] * r[1]) / det,
                     (M[0, 0] * r[1] - M[1, 0] * r[0]) / det])


def energy(p, q, qd) -> float:
    p = _p(p)
    c2 = np.cos(q[1])
    return (0.5 * (p.m1 + p.mp) * qd[0] ** 2 + p.s * c2 * qd[0] * qd[1]
            + 0.5 * p.J * qd[1] ** 2 + p.s * p.g * c2)


def energy_terms(p, q, qd) -> np.ndarray:
    """The four terms whose sum is E (to scale a relative error)."""
    p = _p(p)
    c2 = np.cos(q[1])
    return np.array([0.5 * (p.m1 + p.mp) * qd[0] ** 2, p.s * c2 * qd[0] * qd[1],
                     0.5 * p.J * qd[1] ** 2, p.s * p.g * c2])


def tip(p, q) -> tuple[float, float]:
    """(horizontal, height above the pivot) of the tip mass."""
    p = _p(p)
    return q[0] + p.l * np.sin(q[1]), p.l * np.cos(q[1])


def rhs(p, tau=(0.0, 0.0)):
    """f(t, x) for scipy.integrate.solve_ivp, x = [q1, q2, qd1, qd2], constant tau."""
    p = _p(p)
    tau = np.asarray(tau, dtype=float)

    def f(t, x):
        qdd = forward_dynamics(p, x[:2], x[2:], tau)
        return np.array([x[2], x[3], qdd[0], qdd[1]])

    return f


def small_oscillation_omega(p) -> float:
    """Angular frequency of small frictionless oscillations about the hanging position.

    With q2 = pi + phi, sin q2 ~ -phi, cos q2 ~ -1, the linearized equations are
        (m1+mp) qdd1 - s phidd = 0
        -s qdd1 + J phidd + s g phi = 0
    The first gives qdd1 = s phidd / (m1+mp); substituted in the second:
        (J - s^2/(m1+mp)) phidd + s g phi = 0
        => omega^2 = s g (m1+mp) / (J (m1+mp) - s^2)
    which is g (m1+m2) / (m1 l) without a rod (the other mode is the free translation, omega = 0).
    """
    p = _p(p)
    if p.m_rod == 0:
        return float(np.sqrt(p.g * (p.m1 + p.m2) / (p.m1 * p.l)))
    return float(np.sqrt(p.s * p.g * (p.m1 + p.mp) / (p.J * (p.m1 + p.mp) - p.s ** 2)))


# ---------------------------------------------------------------------------
# General serial chain (frame convention of serial_chain.h), Lagrangian form.
# ---------------------------------------------------------------------------


def _rot(axis: int, angle):
    c, s = np.cos(angle), np.sin(angle)
    R = np.eye(3, dtype=np.result_type(angle, float))
    u, v = (axis + 1) % 3, (axis + 2) % 3
    R[u, u] = c
    R[u, v] = -s
    R[v, u] = s
    R[v, v] = c
    return R


def _unit(axis: int) -> np.ndarray:
    e = np.zeros(3)
    e[axis] = 1.0
    return e


def chain_poses(chain: dict, q):
    """World rotation and origin of every link frame. chain: dict of lists
    type (0 prismatic, 1 revolute), axis, R0 (3x3), p0, mass, com, inertia (3x3), damping,
    gravity (base frame)."""
    dtype = np.result_type(np.asarray(q), float)
    R = np.eye(3, dtype=dtype)
    o = np.zeros(3, dtype=dtype)
    Rs, os_ = [], []
    for i in range(len(chain["type"])):
        R0 = np.asarray(chain["R0"][i], dtype=float)
        p0 = np.asarray(chain["p0"][i], dtype=float)
        e = _unit(chain["axis"][i])
        if chain["type"][i] == 1:  # revolute: rotation of q about the link-frame axis
            o = o + R @ p0
            R = R @ R0 @ _rot(chain["axis"][i], q[i])
        else:  # prismatic: translation of q along the axis (R0 e in the parent frame)
            o = o + R @ (p0 + R0 @ e * q[i])
            R = R @ R0
        Rs.append(R)
        os_.append(o)
    return Rs, os_


def chain_jacobians(chain: dict, q):
    """For each link: (Jv of its centre of mass, Jw), both 3 x n in the base frame."""
    n = len(chain["type"])
    Rs, os_ = chain_poses(chain, q)
    dtype = Rs[0].dtype
    out = []
    for i in range(n):
        c = os_[i] + Rs[i] @ np.asarray(chain["com"][i], dtype=float)
        Jv = np.zeros((3, n), dtype=dtype)
        Jw = np.zeros((3, n), dtype=dtype)
        for j in range(i + 1):
            z = Rs[j] @ _unit(chain["axis"][j])  # joint axis in the base frame
            if chain["type"][j] == 1:
                Jw[:, j] = z
                Jv[:, j] = np.cross(z, c - os_[j])
            else:
                Jv[:, j] = z
        out.append((Jv, Jw, Rs[i], c))
    return out


def chain_mass_matrix(chain: dict, q):
    n = len(chain["type"])
    M = np.zeros((n, n), dtype=np.result_type(np.asarray(q), float))
    for i, (Jv, Jw, R, _) in enumerate(chain_jacobians(chain, q)):
        Ib = R @ np.asarray(chain["inertia"][i], dtype=float) @ R.T  # plain transpose: complex-step safe
        M = M + chain["mass"][i] * Jv.T @ Jv + Jw.T @ Ib @ Jw
    return M


def chain_potential(chain: dict, q):
    g = np.asarray(chain["gravity"], dtype=float)
    return sum(-chain["mass"][i] * (g @ c) for i, (_, _, _, c) in enumerate(chain_jacobians(chain, q)))


def chain_energy(chain: dict, q, qd) -> float:
    qd = np.asarray(qd, dtype=float)
    return float(0.5 * qd @ chain_mass_matrix(chain, q) @ qd + chain_potential(chain, q))


def _complex_step(fun, q, k, h=1e-30):
    qc = np.asarray(q, dtype=complex).copy()
    qc[k] += 1j * h
    return np.imag(fun(qc)) / h


def chain_bias_with_scale(chain: dict, q, qd) -> tuple[np.ndarray, np.ndarray]:
    """C(q, qd) + gravity + damping by Lagrange,
        c_i = sum_jk (dM_ij/dq_k - 1/2 dM_jk/dq_i) qd_j qd_k + dV/dq_i + d_i qd_i,
    with the derivatives by complex step (no subtractive cancellation, exact to rounding).
    Also returns, per row, the sum of the magnitudes of the terms of that sum: the scale
    against which rounding errors of any implementation are measured."""
    n = len(chain["type"])
    qd = np.asarray(qd, dtype=float)
    dM = np.array([_complex_step(lambda x: chain_mass_matrix(chain, x), q, k) for k in range(n)])  # [k, i, j]
    # dV/dq_i, link by link (the scale sums the magnitude of each link's contribution)
    g = np.asarray(chain["gravity"], dtype=float)
    dV_links = np.array([[-chain["mass"][i] * (g @ Jv[:, k]) for k in range(n)]
                         for i, (Jv, _, _, _) in enumerate(chain_jacobians(chain, np.asarray(q, dtype=float)))])
    dV = dV_links.sum(axis=0)
    c1 = np.einsum("kij,j,k->i", dM, qd, qd)
    c2 = 0.5 * np.einsum("ijk,j,k->i", dM, qd, qd)
    damp = np.asarray(chain["damping"], dtype=float) * qd
    aq = np.abs(qd)
    scale = (np.einsum("kij,j,k->i", np.abs(dM), aq, aq) + 0.5 * np.einsum("ijk,j,k->i", np.abs(dM), aq, aq)
             + np.abs(dV_links).sum(axis=0) + np.abs(damp))
    return c1 - c2 + dV + damp, scale


def chain_bias(chain: dict, q, qd) -> np.ndarray:
    return chain_bias_with_scale(chain, q, qd)[0]


def chain_inverse_dynamics(chain: dict, q, qd, qdd) -> np.ndarray:
    return chain_mass_matrix(chain, q).real @ np.asarray(qdd, dtype=float) + chain_bias(chain, q, qd)
