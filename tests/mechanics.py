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
