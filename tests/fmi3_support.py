"""Helpers for the FMI 3.0 tests: the FMUs of dist/fmi3/, FMPy FMU3Model/FMU3Slave instances whose
log messages are kept, and raw calls that return the status instead of raising.

Imported by tests/test_fmi3*.py (`from fmi3_support import *`; the fixtures md3, make3, ... are conftest.py's)."""

from __future__ import annotations

import os
import re
import struct
from ctypes import POINTER, byref, c_double, c_size_t, cast
from pathlib import Path

import numpy as np
from fmpy.fmi1 import FMICallException
from fmpy.fmi3 import (FMU3Model, FMU3Slave, fmi3Byte, fmi3Float64, fmi3FMUState, fmi3LogMessageCallback,
                       fmi3ValueReference)

from conftest import fmi3_path  # noqa: F401 (part of this module's API)

FMI3_OK, FMI3_WARNING, FMI3_DISCARD, FMI3_ERROR = 0, 1, 2, 3
STATE_NAMES = ("q1", "q2", "qd1", "qd2")


class Log3:
    """A logMessage callback for FMU3Model/FMU3Slave.instantiate that keeps the messages."""

    def __init__(self):
        self.messages: list[tuple[int, str, str]] = []  # (status, category, message)

    def __call__(self, environment, status, category, message):
        self.messages.append((status, category.decode(), message.decode()))

    def text(self) -> str:
        return "\n".join(m for _, _, m in self.messages)

    def errors(self) -> list[str]:
        return [m for s, _, m in self.messages if s >= FMI3_ERROR]

    def clear(self) -> None:
        self.messages.clear()


def status_of(call, *args) -> int:
    """The status of an FMPy-wrapped FMI call, without raising for errors."""
    try:
        result = call(*args)
    except FMICallException as e:
        return e.status
    return result if isinstance(result, int) else FMI3_OK


def _make(created, md, unzipdir, kind, name, log, event_mode, token=None):
    log = log or Log3()
    cls = FMU3Model if kind == "ME" else FMU3Slave
    fmu = cls(guid=token or md.guid, unzipDirectory=unzipdir, modelIdentifier=md.coSimulation.modelIdentifier,
              instanceName=name)
    if kind == "ME":
        fmu.instantiate(loggingOn=True, logMessage=log)
    else:
        fmu.instantiate(loggingOn=True, eventModeUsed=event_mode, logMessage=log)
    fmu._test_log = log
    created.append(fmu)
    return fmu, log




def to_continuous_time(fmu, start: dict[int, float] | None = None, tolerance=None):
    """An instantiated FMU3Model through initialization into continuous-time mode."""
    if start:
        fmu.setFloat64(list(start), list(start.values()))
    fmu.enterInitializationMode(tolerance=tolerance, startTime=0.0)
    fmu.exitInitializationMode()
    fmu.updateDiscreteStates()
    fmu.enterContinuousTimeMode()


def to_step_mode(fmu, start: dict[int, float] | None = None, event_mode=False, stop_time=None):
    if start:
        fmu.setFloat64(list(start), list(start.values()))
    fmu.enterInitializationMode(startTime=0.0, stopTime=stop_time)
    fmu.exitInitializationMode()
    if event_mode:
        fmu.updateDiscreteStates()
        fmu.enterStepMode()


def ptr(a: np.ndarray):
    return a.ctypes.data_as(POINTER(c_double))


def get_states(fmu) -> np.ndarray:
    x = np.zeros(4)
    fmu.getContinuousStates(ptr(x), 4)
    return x


def set_states(fmu, x) -> None:
    x = np.ascontiguousarray(x, dtype=float)
    fmu.setContinuousStates(ptr(x), len(x))


def derivatives(fmu) -> np.ndarray:
    dx = np.zeros(4)
    fmu.getContinuousStateDerivatives(ptr(dx), 4)
    return dx


def serialize(fmu) -> bytes:
    state = fmu.getFMUState()
    data = fmu.serializeFMUState(state)
    fmu.freeFMUState(state)
    return data


def deserialize_status(fmu, data: bytes) -> tuple[int, fmi3FMUState]:
    """Deserialize bytes into a fresh FMU state: (status, state)."""
    from ctypes import create_string_buffer
    state = fmi3FMUState()
    buffer = create_string_buffer(data, size=len(data))
    st = status_of(fmu.fmi3DeserializeFMUState, fmu.component, cast(buffer, POINTER(fmi3Byte)), len(data),
                   byref(state))
    return st, state


def restore(fmu, data: bytes) -> None:
    st, state = deserialize_status(fmu, data)
    assert st == FMI3_OK
    fmu.setFMUState(state)
    fmu.freeFMUState(state)


def float64_array(values):
    return (fmi3Float64 * len(values))(*values)


FMI3_HEADER = Path(__import__("fmpy").__file__).parent / "c-code" / "fmi3Functions.h"


def header_functions(header: Path, api: str) -> set[str]:
    """The functions a header declares through its name macros (#define fmi3X fmi3FullName(fmi3X))."""
    return set(re.findall(rf"#define\s+({api}\w+)\s+{api}FullName\(", header.read_text()))


def vrs(*values):
    return (fmi3ValueReference * len(values))(*values)


def f64(*values):
    return (fmi3Float64 * max(len(values), 1))(*values)


def lifecycle(fmu) -> int:
    """The life-cycle state recorded in a snapshot (fmu_state.h's layout)."""
    data = serialize(fmu)
    p = 16
    for _ in range(2):  # model identifier, token
        (n,) = struct.unpack_from("<H", data, p)
        p += 2 + n
    return struct.unpack_from("<I", data, p + 4)[0]


LIFECYCLE = {"instantiated": 1 << 0, "initializationMode": 1 << 1, "eventMode": 1 << 2,
             "continuousTimeMode": 1 << 3, "stepMode": 1 << 4, "terminated": 1 << 7, "error": 1 << 8}


__all__ = ["FMI3_OK", "FMI3_WARNING", "FMI3_DISCARD", "FMI3_ERROR", "STATE_NAMES", "Log3", "fmi3_path", "status_of",
           "to_continuous_time", "to_step_mode", "ptr", "get_states", "set_states", "derivatives", "serialize",
           "deserialize_status", "restore", "float64_array", "FMICallException", "c_size_t", "os",
           "fmi3LogMessageCallback", "FMI3_HEADER", "header_functions", "vrs", "f64", "lifecycle", "LIFECYCLE"]
