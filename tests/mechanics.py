"""ctypes wrapper of build/test/libmechanics.so (tests/c/mechanics_shim.c): the
Newton-Euler unit of the FMU, callable with numpy arrays."""

from __future__ import annotations

import ctypes
from dataclasses import dataclass
from pathlib import Path

import numpy as np

_dp = np.ctypeslib.ndpointer(dtype=np.float64, flags="C_CONTIGUOUS")
_ip = np.ctypeslib.ndpointer(dtype=np.int32, flags="C_CONTIGUOUS")


def _f64(x, n=None) -> np.ndarray:
    a = np.ascontiguousarray(x, dtype=np.float64)
    if n is not None and a.size != n:
        raise ValueError(f"expected {n} values, got {a.size}")
    return a.reshape(-1)


@dataclass
class ForwardResult:
    M: np.ndarray      # 2x2
    bias: np.ndarray   # C + f
    qdd: np.ndarray
    energy: float


@dataclass
class ChainResult:
    tau: np.ndarray    # ID(q, qd, qdd)
    M: np.ndarray      # n x n
    bias: np.ndarray   # C + gravity + damping
    qdd: np.ndarray    # M^-1 (tau - bias): should give back qdd


class Mechanics:
    def __init__(self, path: str | Path):
        lib = ctypes.CDLL(str(path))
        lib.shim_cartpole_inverse_dynamics.argtypes = [_dp, _dp, _dp, _dp, _dp]
        lib.shim_cartpole_inverse_dynamics.restype = None
        lib.shim_cartpole_forward_dynamics.argtypes = [_dp, _dp, _dp, _dp, _dp, _dp, _dp, _dp, ctypes.c_int]
        lib.shim_cartpole_forward_dynamics.restype = ctypes.c_int
        lib.shim_cartpole_has_compiled_shape.argtypes = [_dp]
        lib.shim_cartpole_has_compiled_shape.restype = ctypes.c_int
        lib.shim_chain_dynamics.argtypes = [ctypes.c_int, _ip, _ip] + [_dp] * 14
        lib.shim_chain_dynamics.restype = ctypes.c_int
        lib.shim_chain_shape.argtypes = [ctypes.c_int, _ip, _ip] + [_dp] * 7 + [_ip]
        lib.shim_chain_shape.restype = ctypes.c_int
        lib.shim_chain_tangents.argtypes = ([ctypes.c_int, _ip, _ip] + [_dp] * 8 + [ctypes.c_int] + [_dp] * 8
                                            + [ctypes.c_int, _dp, _dp])
        lib.shim_chain_tangents.restype = ctypes.c_int
        self.lib = lib

    @staticmethod
    def _params(p) -> np.ndarray:
        if hasattr(p, "as_array"):
            return p.as_array()
        if isinstance(p, dict):
            return np.array([p[k] for k in ("m1", "m2", "l", "g", "fp", "fa")] + [p.get("m_rod", 0.0)],
                            dtype=np.float64)
        a = _f64(p)
        if a.size == 6:
            a = np.append(a, 0.0)   # m1 m2 l g fp fa without a rod
        return _f64(a, 7)

    def cartpole_inverse_dynamics(self, p, q, qd, qdd) -> np.ndarray:
        tau = np.zeros(2)
        self.lib.shim_cartpole_inverse_dynamics(self._params(p), _f64(q, 2), _f64(qd, 2), _f64(qdd, 2), tau)
        return tau

    def cartpole_has_compiled_shape(self, p) -> bool:
        """Whether these parameters' chain runs code compiled for one of the cart-pole's shapes
        (cartpole_algorithms or cartpole_rod_algorithms) rather than sc_any_shape."""
        return bool(self.lib.shim_cartpole_has_compiled_shape(self._params(p)))

    def cartpole_compiled_shape(self, p) -> str | None:
        """Which compiled set these parameters' chain runs: "point_mass" (cartpole_algorithms),
        "rod" (cartpole_rod_algorithms) or None (sc_any_shape)."""
        return {1: "point_mass", 2: "rod", 0: None}[self.lib.shim_cartpole_has_compiled_shape(self._params(p))]

    def cartpole_forward_dynamics(self, p, q, qd, tau, any_shape: bool = False) -> ForwardResult:
        """The FMU's forward dynamics and energy, or with any_shape those of sc_any_shape."""
        M = np.zeros(4)
        b = np.zeros(2)
        qdd = np.zeros(2)
        e = np.zeros(1)
        ok = self.lib.shim_cartpole_forward_dynamics(self._params(p), _f64(q, 2), _f64(qd, 2), _f64(tau, 2),
                                                     M, b, qdd, e, int(any_shape))
        if not ok:
            raise ValueError("mass matrix not positive definite")
        return ForwardResult(M.reshape(2, 2), b, qdd, float(e[0]))

    def chain_dynamics(self, chain: dict, q, qd, qdd) -> ChainResult:
        """chain: dict with type, axis, R0 (n 3x3), p0, mass, com, inertia (n 3x3), damping, gravity."""
        n = len(chain["type"])
        tau = np.zeros(n)
        M = np.zeros(n * n)
        b = np.zeros(n)
        qdd_out = np.zeros(n)
        ok = self.lib.shim_chain_dynamics(
            n, np.ascontiguousarray(chain["type"], dtype=np.int32),
            np.ascontiguousarray(chain["axis"], dtype=np.int32),
            _f64(chain["R0"], 9 * n), _f64(chain["p0"], 3 * n), _f64(chain["mass"], n),
            _f64(chain["com"], 3 * n), _f64(chain["inertia"], 9 * n), _f64(chain["damping"], n),
            _f64(chain["gravity"], 3), _f64(q, n), _f64(qd, n), _f64(qdd, n), tau, M, b, qdd_out)
        if not ok:
            raise ValueError("bad chain or mass matrix not positive definite")
        return ChainResult(tau, M.reshape(n, n), b, qdd_out)


    @staticmethod
    def _chain_arrays(chain: dict | None) -> list:
        if chain is None:   # the cart-pole of `params`, built by chain_build from cartpole_joints
            z = np.zeros(9)
            return [0, np.zeros(1, dtype=np.int32), np.zeros(1, dtype=np.int32), z, z, z, z, z, z, z]
        n = len(chain["type"])
        return [n, np.ascontiguousarray(chain["type"], dtype=np.int32),
                np.ascontiguousarray(chain["axis"], dtype=np.int32),
                _f64(chain["R0"], 9 * n), _f64(chain["p0"], 3 * n), _f64(chain["mass"], n),
                _f64(chain["com"], 3 * n), _f64(chain["inertia"], 9 * n), _f64(chain["damping"], n),
                _f64(chain["gravity"], 3)]

    def chain_shape(self, chain: dict) -> list[dict]:
        """The shape sc_add_joint derives for a general chain, joint by joint."""
        n = len(chain["type"])
        shape = np.zeros(6 * n, dtype=np.int32)
        if not self.lib.shim_chain_shape(*self._chain_arrays(chain), shape):
            raise ValueError("bad chain")
        keys = ("revolute", "axis", "rotated", "offset", "com_offset", "inertia")
        return [{k: int(shape[6 * i + j]) for j, k in enumerate(keys)} for i in range(n)]

    def chain_tangents(self, chain: dict | None, q, qd, qdd, tau, dq, dqd, dqdd, dtau, link: int, point,
                       compiled: bool = False, params=None) -> dict:
        """The algorithms' values and directional derivatives (tests/c/mechanics_shim.c,
        shim_chain_tangents) by sc_any_shape or, compiled, by the set compiled for the chain's
        shape; chain None is the cart-pole of params."""
        n = len(q)
        out = np.zeros(6 * n + 8)
        p = self._params(params) if params is not None else np.zeros(7)
        got = self.lib.shim_chain_tangents(*self._chain_arrays(chain), p, int(compiled), _f64(q, n), _f64(qd, n),
                                           _f64(qdd, n), _f64(tau, n), _f64(dq, n), _f64(dqd, n), _f64(dqdd, n),
                                           _f64(dtau, n), link, _f64(point, 3), out)
        if got != n:
            raise ValueError("bad chain, no compiled set for its shape, M not positive definite, "
                             "or a tangent's primal that is not the plain value")
        names = ("tau", "dtau", "tau_no_gravity", "dtau_no_gravity", "qdd", "dqdd")
        r = {name: out[k * n:(k + 1) * n] for k, name in enumerate(names)}
        r.update(E=out[6 * n], dE=out[6 * n + 1], position=out[6 * n + 2:6 * n + 5], dposition=out[6 * n + 5:])
        return r
