"""Independent numpy reference of the double inverted pendulum on a cart (CartDoublePole).

Written by hand from the Lagrangian of the mechanism (docs/double_pole.md), never from the C code.
Coordinates: q1 the cart on the rail, q2 pole 1's angle from upright (positive tilts it toward
+q1), q3 pole 2's angle relative to pole 1; phi = q2 + q3 is pole 2's absolute angle.

Pole i is a uniform rod of mass m_rod and length l with a point mass m at its end: mass
a = m + m_rod, first moment about its hinge s = (m + m_rod/2) l, inertia about its hinge
J = (m + m_rod/3) l^2. A point at distance r along pole 1 is at (q1 + r sin q2, r cos q2), along
pole 2 at (q1 + l2 sin q2 + r sin phi, l2 cos q2 + r cos phi). Integrating 1/2 v^2 dm over the
bodies gives the kinetic energy 1/2 thd^T M_abs thd in the absolute coordinates th = (q1, q2, phi):

    M_abs = [[m1 + a2 + a3,   B cos q2,             s3 cos phi         ],
             [B cos q2,       J2 + a3 l2^2,         K cos(q2 - phi)    ],
             [s3 cos phi,     K cos(q2 - phi),      J3                 ]]
    B = s2 + a3 l2,  K = s3 l2

and the potential V = g (B cos q2 + s3 cos phi). Euler-Lagrange in th:

    M_abs thdd + c_abs = Q,   c_abs = [-B sin q2 q2d^2 - s3 sin phi phid^2,
                                       K sin(q2 - phi) phid^2 - g B sin q2,
                                       -K sin(q2 - phi) q2d^2 - g s3 sin phi]

With th = T q, T = [[1,0,0],[0,1,0],[0,1,1]] constant, the Lagrangian in q is the same function,
so M = T^T M_abs T and C = T^T c_abs; friction f = (fp qd1, fa2 qd2, fa3 qd3) acts in the joints.

    M(q) qdd + C(q, qd) + f(qd) = tau

Every function takes complex arguments too (complex-step differentiation).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

PARAMETER_NAMES = ("m1", "m2", "m3", "m_rod2", "m_rod3", "l2", "l3", "g", "fp", "fa2", "fa3")
STATE_NAMES = ("q1", "q2", "q3", "qd1", "qd2", "qd3")
INPUT_NAMES = ("tau1", "tau2", "tau3")
T = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 1.0, 1.0]])


@dataclass(frozen=True)
class Params:
    m1: float = 1.0
    m2: float = 0.1
    m3: float = 0.1
    m_rod2: float = 0.2
    m_rod3: float = 0.2
    l2: float = 0.5
    l3: float = 0.5
    g: float = 9.81
    fp: float = 0.1
    fa2: float = 0.005
    fa3: float = 0.005

    # each pole's mass, first moment and inertia about its own hinge
    @property
    def a2(self): return self.m2 + self.m_rod2

    @property
    def a3(self): return self.m3 + self.m_rod3

    @property
    def s2(self): return (self.m2 + self.m_rod2 / 2) * self.l2

    @property
    def s3(self): return (self.m3 + self.m_rod3 / 2) * self.l3

    @property
    def J2(self): return (self.m2 + self.m_rod2 / 3) * self.l2 ** 2

    @property
    def J3(self): return (self.m3 + self.m_rod3 / 3) * self.l3 ** 2

    @property
    def B(self): return self.s2 + self.a3 * self.l2

    @property
    def K(self): return self.s3 * self.l2

    def as_dict(self) -> dict[str, float]:
        return asdict(self)

    def as_array(self) -> np.ndarray:
        """In PARAMETER_NAMES order (the model description's value references 0..10)."""
        return np.array([getattr(self, k) for k in PARAMETER_NAMES], dtype=float)

    def frictionless(self) -> "Params":
        return Params(**{**asdict(self), "fp": 0.0, "fa2": 0.0, "fa3": 0.0})


def mass_matrix_abs(p: Params, q):
    phi = q[1] + q[2]
    c2, cp, c23 = np.cos(q[1]), np.cos(phi), np.cos(q[1] - phi)
    return np.array([[p.m1 + p.a2 + p.a3, p.B * c2, p.s3 * cp],
                     [p.B * c2, p.J2 + p.a3 * p.l2 ** 2, p.K * c23],
                     [p.s3 * cp, p.K * c23, p.J3]])


def mass_matrix(p: Params, q):
    return T.T @ mass_matrix_abs(p, q) @ T


def coriolis_gravity(p: Params, q, qd):
    """C(q, qd): centrifugal and Coriolis terms and gravity, without friction."""
    phi, phid = q[1] + q[2], qd[1] + qd[2]
    s2, sp, s23 = np.sin(q[1]), np.sin(phi), np.sin(q[1] - phi)
    c_abs = np.array([-p.B * s2 * qd[1] ** 2 - p.s3 * sp * phid ** 2,
                      p.K * s23 * phid ** 2 - p.g * p.B * s2,
                      -p.K * s23 * qd[1] ** 2 - p.g * p.s3 * sp])
    return T.T @ c_abs


def friction(p: Params, qd):
    return np.array([p.fp * qd[0], p.fa2 * qd[1], p.fa3 * qd[2]])


def bias(p: Params, q, qd):
    """C + f: the inverse dynamics at qdd = 0."""
    return coriolis_gravity(p, q, qd) + friction(p, qd)


def inverse_dynamics(p: Params, q, qd, qdd):
    return mass_matrix(p, q) @ qdd + bias(p, q, qd)


def forward_dynamics(p: Params, q, qd, tau):
    return np.linalg.solve(mass_matrix(p, q), np.asarray(tau) - bias(p, q, qd))


def potential(p: Params, q):
    return p.g * (p.B * np.cos(q[1]) + p.s3 * np.cos(q[1] + q[2]))


def energy(p: Params, q, qd):
    qd = np.asarray(qd)
    return 0.5 * qd @ mass_matrix(p, q) @ qd + potential(p, q)


def energy_scale(p: Params, q, qd) -> float:
    """Sum of the magnitudes of the terms of E (for relative comparisons)."""
    qd = np.abs(np.asarray(qd, dtype=float))
    return float(0.5 * qd @ np.abs(mass_matrix(p, q)) @ qd + abs(p.g) * (abs(p.B) + abs(p.s3)))


def tips(p: Params, q):
    """(tip2_x, tip2_y, tip3_x, tip3_y): the ends of the poles, heights above the cart's hinge."""
    phi = q[1] + q[2]
    x2, y2 = q[0] + p.l2 * np.sin(q[1]), p.l2 * np.cos(q[1])
    return np.array([x2, y2, x2 + p.l3 * np.sin(phi), y2 + p.l3 * np.cos(phi)])


def id_scale(p: Params, q, qd, qdd) -> np.ndarray:
    """Per row, the sum of |terms| of M qdd + C + f: the scale of a relative comparison."""
    qd, qdd = np.abs(np.asarray(qd)), np.abs(np.asarray(qdd))
    Ma = np.abs(mass_matrix_abs(p, q))
    phid = abs(qd[1]) + abs(qd[2])
    terms_abs = np.array([abs(p.B) * qd[1] ** 2 + p.s3 * phid ** 2,
                          p.K * phid ** 2 + abs(p.g) * p.B,
                          p.K * qd[1] ** 2 + abs(p.g) * p.s3])
    return (np.abs(T.T) @ (Ma @ (np.abs(T) @ qdd) + terms_abs)
            + np.abs(friction(p, qd)))


def upright_linearization(p: Params):
    """A (6x6), B (6x3) of dx/dt = A x + B tau about x = 0, written out by hand: at q = 0 every
    cosine is 1, every sine term is linear in q and the velocity terms are quadratic, so
        M0 qdd + G q + F qd = tau,
    M0 = M(0) (T^T M_abs(0) T multiplied out), G = T^T diag(0, -g B, -g s3) T the gravity
    stiffness (upright is unstable: G is negative semidefinite), F = diag(fp, fa2, fa3)."""
    A3, B, s3, K, J3 = p.m1 + p.a2 + p.a3, p.B, p.s3, p.K, p.J3
    J2h = p.J2 + p.a3 * p.l2 ** 2
    M0 = np.array([[A3, B + s3, s3],
                   [B + s3, J2h + 2 * K + J3, K + J3],
                   [s3, K + J3, J3]])
    G = -p.g * np.array([[0.0, 0.0, 0.0],
                         [0.0, B + s3, s3],
                         [0.0, s3, s3]])
    F = np.diag([p.fp, p.fa2, p.fa3])
    Minv = np.linalg.inv(M0)
    A = np.block([[np.zeros((3, 3)), np.eye(3)], [-Minv @ G, -Minv @ F]])
    Bm = np.vstack([np.zeros((3, 3)), Minv])
    return A, Bm
