"""Shared fixtures: the built FMU (built once if missing), its extraction, and
FMPy instances whose log messages are captured for assertions."""

from __future__ import annotations

import os
import subprocess
import sys
from ctypes import byref
from pathlib import Path

import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Model, FMU2Slave

ROOT = Path(__file__).resolve().parents[1]
# CARTPOLE_DIST=dist/sanitize (or dist/tsan): the suite runs against that sanitized build,
# whose test library lives in build/sanitize/test (scripts/test-sanitize.sh, tools/hardening.py)
DIST = (ROOT / os.environ.get("CARTPOLE_DIST", "dist")).resolve()
SANITIZED = DIST != ROOT / "dist"
FMU = DIST / "CartPole.fmu"
TEST_LIBRARY = ROOT / "build" / (DIST.name if SANITIZED else "") / "test" / "libmechanics.so"

sys.path.insert(0, str(Path(__file__).parent))

# builds of copies of the tree (test_interface's rebuild) reuse this tree's SUNDIALS cross build
os.environ.setdefault("CARTPOLE_CROSS_CACHE", str(ROOT / "build" / "cross"))


def _ensure_built() -> None:
    if not FMU.exists() or not TEST_LIBRARY.exists():
        variant = ["--sanitize=" + ("thread" if DIST.name == "tsan" else "address")] if SANITIZED else []
        subprocess.run([sys.executable, str(ROOT / "build.py"), *variant], check=True)


@pytest.fixture(scope="session")
def fmu_path() -> Path:
    _ensure_built()
    return FMU


@pytest.fixture(scope="session")
def test_library() -> Path:
    _ensure_built()
    return TEST_LIBRARY


@pytest.fixture(scope="session")
def unzipdir(fmu_path, tmp_path_factory) -> str:
    return extract(str(fmu_path), unzipdir=str(tmp_path_factory.mktemp("CartPole")))


@pytest.fixture(scope="session")
def model_description(fmu_path):
    return read_model_description(str(fmu_path))


@pytest.fixture(scope="session")
def vr(model_description) -> dict[str, int]:
    """Value reference by variable name, read from the FMU's own model description."""
    return {v.name: v.valueReference for v in model_description.modelVariables}


class LogCapture:
    """A logger for FMU2Model/FMU2Slave(fmiCallLogger=...) that keeps the messages."""

    def __init__(self):
        self.messages: list[tuple[int, str, str]] = []  # (status, category, message)

    def __call__(self, component, instanceName, status, category, message):
        self.messages.append((status, category.decode(), message.decode()))

    def text(self) -> str:
        return "\n".join(m for _, _, m in self.messages)

    def clear(self) -> None:
        self.messages.clear()


def capturing_callbacks(logger: "LogCapture"):
    """FMI callbacks whose logger records into `logger`. FMPy's C proxy formats the
    variadic message (the FMU passes it as "%s", message) before Python sees it."""
    from fmpy import calloc, free
    from fmpy.fmi2 import (fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions,
                           fmi2CallbackLoggerTYPE)
    from fmpy.logging import addLoggerProxy

    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(logger)
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    addLoggerProxy(byref(callbacks))
    return callbacks


@pytest.fixture
def make_instance(model_description, unzipdir):
    """make_instance('ME' | 'CS', name=...) -> (fmu, logger): an instantiated FMPy
    FMU2Model/FMU2Slave whose log messages land in logger (a LogCapture); freed afterwards."""
    created = []

    def make(kind: str = "ME", name: str = "instance", logger: LogCapture | None = None):
        logger = logger or LogCapture()
        cls = FMU2Model if kind == "ME" else FMU2Slave
        fmu = cls(guid=model_description.guid, unzipDirectory=unzipdir,
                  modelIdentifier=model_description.coSimulation.modelIdentifier, instanceName=name)
        fmu._test_callbacks = capturing_callbacks(logger)  # keep the ctypes objects alive
        fmu.instantiate(loggingOn=True, callbacks=fmu._test_callbacks)
        created.append(fmu)
        return fmu, logger

    yield make
    for fmu in created:
        try:
            fmu.freeInstance()
        except Exception:
            pass
