"""Fixtures and helpers for the tests of the CartDoublePole FMU (dist/CartDoublePole.fmu,
dist/fmi3/CartDoublePole.fmu) and of its chain in the test library (tests/c/cartdoublepole_shim.c).

    from double_pole_support import *   # fixtures: double_pole_path, dvr, make_double_pole, ...
"""

from __future__ import annotations

import ctypes
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description

import double_pole_reference as ref
from conftest import DIST, _ensure_built, _Instances, free_instances, value_references
from fmi3_support import _make, fmi3_path

DOUBLE_POLE_FMU = DIST / "CartDoublePole.fmu"
N = 6   # continuous states


@pytest.fixture(scope="session")
def double_pole_path() -> Path:
    _ensure_built()
    return DOUBLE_POLE_FMU


@pytest.fixture(scope="session")
def double_pole_md(double_pole_path):
    return read_model_description(str(double_pole_path))


@pytest.fixture(scope="session")
def double_pole_unzipdir(double_pole_path, tmp_path_factory) -> str:
    return extract(str(double_pole_path), unzipdir=str(tmp_path_factory.mktemp("CartDoublePole")))


@pytest.fixture(scope="session")
def dvr(double_pole_md) -> dict[str, int]:
    """FMI 2.0 value reference by name, from the FMU's own model description."""
    return value_references(double_pole_md)


@pytest.fixture
def make_double_pole(double_pole_md, double_pole_unzipdir):
    """make_double_pole('ME' | 'CS', name=..., logger=...) -> (fmu, logger): an FMI 2.0 instance."""
    instances = _Instances(double_pole_md, double_pole_unzipdir)
    yield lambda kind="ME", name="instance", logger=None: instances.make(kind, name, logger)
    instances.free_all()


@pytest.fixture(scope="session")
def double_pole3_path() -> Path:
    return fmi3_path("CartDoublePole")


@pytest.fixture(scope="session")
def double_pole_md3(double_pole3_path):
    return read_model_description(str(double_pole3_path))


@pytest.fixture(scope="session")
def dvr3(double_pole_md3) -> dict[str, int]:
    return value_references(double_pole_md3)


@pytest.fixture
def make_double_pole3(double_pole_md3, double_pole3_path, tmp_path_factory):
    """make_double_pole3('ME' | 'CS', name=...) -> (fmu, log): an FMI 3.0 instance."""
    unzipdir = extract(str(double_pole3_path), unzipdir=str(tmp_path_factory.mktemp("CartDoublePole3")))
    created = []
    yield lambda kind="ME", name="instance", log=None, event_mode=False: _make(
        created, double_pole_md3, unzipdir, kind, name, log, event_mode)
    free_instances(created)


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


__all__ = ["DOUBLE_POLE_FMU", "N", "double_pole_path", "double_pole_md", "double_pole_unzipdir", "dvr",
           "make_double_pole", "double_pole3_path", "double_pole_md3", "dvr3", "make_double_pole3", "ptr",
           "initialize_me", "me_derivatives", "DoublePoleChain"]
