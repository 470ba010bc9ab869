"""Helpers for the tests of the CartDoublePole FMU (dist/CartDoublePole.fmu,
dist/fmi3/CartDoublePole.fmu) and of its chain in the test library (tests/c/cartdoublepole_shim.c).

    from double_pole_support import *   # helpers; the fixtures double_pole_path, dvr, make_double_pole,
                                        # make_double_pole3, ... are conftest.py's
"""

from __future__ import annotations

import ctypes
from pathlib import Path

import numpy as np

import double_pole_reference as ref
from conftest import DIST

DOUBLE_POLE_FMU = DIST / "CartDoublePole.fmu"
N = 6   # continuous states


def ptr(a: np.ndarray):
    return a.ctypes.data_as(ctypes.POINTER(ctypes.c_double))


def initialize_me(fmu, vr, p: ref.Params, start: dict[str, float] | None = None) -> None:
    """An FMI 2.0 ME instance (fresh or reset) with the parameters p into continuous-time mode."""
    fmu.reset()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.setReal([vr[k] for k in ref.PARAMETER_NAMES], list(p.as_array()))
    if start:
        fmu.setReal([vr[k] for k in start], list(start.values()))
    fmu.exitInitializationMode()
    fmu.newDiscreteStates()
    fmu.enterContinuousTimeMode()


def me_derivatives(fmu, vr, x, tau) -> np.ndarray:
    """der(x) by fmi2SetContinuousStates, fmi2SetReal(tau), fmi2GetDerivatives."""
    x = np.ascontiguousarray(x, dtype=float)
    dx = np.zeros(N)
    fmu.setContinuousStates(ptr(x), N)
    fmu.setReal([vr[k] for k in ref.INPUT_NAMES], [float(t) for t in tau])
    fmu.getDerivatives(ptr(dx), N)
    return dx


_dp = np.ctypeslib.ndpointer(dtype=np.float64, flags="C_CONTIGUOUS")


class DoublePoleChain:
    """ctypes wrapper of the CartDoublePole chain in build/test/libmechanics.so."""

    def __init__(self, path: str | Path):
        lib = ctypes.CDLL(str(path))
        lib.shim_cartdoublepole_compiled_shape.argtypes = [_dp]
        lib.shim_cartdoublepole_compiled_shape.restype = ctypes.c_int
        lib.shim_cartdoublepole_inverse_dynamics.argtypes = [_dp] * 5
        lib.shim_cartdoublepole_inverse_dynamics.restype = None
        lib.shim_cartdoublepole_forward_dynamics.argtypes = [_dp] * 8 + [ctypes.c_int]
        lib.shim_cartdoublepole_forward_dynamics.restype = ctypes.c_int
        self.lib = lib

    @staticmethod
    def _a(x) -> np.ndarray:
        return np.ascontiguousarray(x, dtype=np.float64)

    def compiled_shape(self, p: ref.Params) -> str | None:
        """"rods" (cartdoublepole_algorithms), "point_mass" or None (sc_any_shape)."""
        return {1: "rods", 2: "point_mass", 0: None}[self.lib.shim_cartdoublepole_compiled_shape(p.as_array())]

    def inverse_dynamics(self, p: ref.Params, q, qd, qdd) -> np.ndarray:
        tau = np.zeros(3)
        self.lib.shim_cartdoublepole_inverse_dynamics(p.as_array(), self._a(q), self._a(qd), self._a(qdd), tau)
        return tau

    def forward_dynamics(self, p: ref.Params, q, qd, tau, any_shape: bool = False):
        """(M, bias, qdd, energy) by the FMU's algorithms (or sc_any_shape)."""
        M, b, qdd, e = np.zeros(9), np.zeros(3), np.zeros(3), np.zeros(1)
        if not self.lib.shim_cartdoublepole_forward_dynamics(p.as_array(), self._a(q), self._a(qd), self._a(tau),
                                                             M, b, qdd, e, int(any_shape)):
            raise ValueError("mass matrix not positive definite")
        return M.reshape(3, 3), b, qdd, float(e[0])


__all__ = ["DOUBLE_POLE_FMU", "N", "ptr", "initialize_me", "me_derivatives", "DoublePoleChain"]
