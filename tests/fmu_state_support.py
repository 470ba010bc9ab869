"""What the FMU-state tests share (tests/test_fmu_state.py, tests/test_fmu_state_format.py): the
byte format of fmu_src/framework/fmu_state.h parsed and re-encoded here (never from the C code),
calls that return the status instead of raising, the runs that drive an original, a restored and
another process's instance alike, and the instances under test (the fixtures `target` and
`make_controller`, imported by the test files). Why the comparisons are exact: tests/test_fmu_state.py.
"""

from __future__ import annotations

import json
import struct
import subprocess
import sys
import zlib
from ctypes import POINTER, byref, c_double, c_size_t, create_string_buffer
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import fmi2FMUstate

from conftest import LogCapture, child_env

ROOT = Path(__file__).resolve().parents[1]

FMI2_OK, FMI2_ERROR = 0, 3
MAGIC = b"FMUSTATE"
STATE_NAMES = ("q1", "q2", "qd1", "qd2")
# a non-default plant: a restore that fell back to the defaults would show
PARAMS = {"m1": 1.7, "m2": 0.3, "l": 0.8, "g": 9.5, "fp": 0.05, "fa": 0.02}
X0 = (0.1, 2.5, -0.3, 1.0)  # swinging well away from both equilibria
H = 0.01


# ---------------------------------------------------------------------------
# the documented byte format (fmu_state.h), independently of fmu_state.c
# ---------------------------------------------------------------------------


def expected_size(identifier: str, guid: str, n_real: int, n_integer: int, n_boolean: int, m: int) -> int:
    """The size formula read off the header comment, field by field."""
    return (8 + 4 + 4 + (2 + len(identifier)) + (2 + len(guid)) + 4 + 4 + 4 + 5 * 8
            + (4 + 8 * n_real) + (4 + 4 * n_integer) + (4 + n_boolean) + (4 + 8 * m) + 2 * 8 + 2 * 4 + 4)


@dataclass
class State:
    magic: bytes
    version: int
    length: int
    identifier: str
    guid: str
    interface: int
    lifecycle: int
    flags: int
    time: float
    start_time: float
    stop_time: float
    tolerance: float
    last_successful_time: float
    reals: list
    integers: list
    booleans: bytes
    model_state: list
    integrator_step: float
    integrator_error: float
    stiff_hits: int
    nonstiff_hits: int
    crc: int
    # for crafting: the counts as encoded (default: the lengths of the lists)
    n_real: int | None = None
    n_integer: int | None = None
    n_boolean: int | None = None
    n_model_state: int | None = None
    identifier_length: int | None = None
    guid_length: int | None = None


def parse_state(b: bytes) -> State:
    """Parse per fmu_state.h; fails (AssertionError or struct.error) unless every byte is
    accounted for."""
    pos = 0

    def take(fmt):
        nonlocal pos
        values = struct.unpack_from("<" + fmt, b, pos)
        pos += struct.calcsize("<" + fmt)
        return values

    def string():
        nonlocal pos
        (n,) = take("H")
        s = b[pos:pos + n]
        assert len(s) == n
        pos += n
        return s.decode("ascii")

    magic = b[:8]
    pos = 8
    version, length = take("II")
    identifier = string()
    guid = string()
    interface, lifecycle, flags = take("III")
    time, start, stop, tol, last = take("5d")
    (n,) = take("I")
    reals = list(take(f"{n}d"))
    (n,) = take("I")
    integers = list(take(f"{n}i"))
    (n,) = take("I")
    booleans = b[pos:pos + n]
    assert len(booleans) == n
    pos += n
    (m,) = take("I")
    model_state = list(take(f"{m}d"))
    step, error = take("2d")
    stiff, nonstiff = take("2I")
    (crc,) = take("I")
    assert pos == len(b), f"{len(b) - pos} bytes left after the CRC"
    return State(magic, version, length, identifier, guid, interface, lifecycle, flags, time, start, stop, tol,
                 last, reals, integers, booleans, model_state, step, error, stiff, nonstiff, crc)


def encode_state(s: State, fix_length: bool = True, fix_crc: bool = True) -> bytes:
    """The inverse of parse_state (a second, independent reading of the format)."""
    ident, guid = s.identifier.encode(), s.guid.encode()
    body = bytearray(s.magic)
    body += struct.pack("<II", s.version, s.length)
    body += struct.pack("<H", len(ident) if s.identifier_length is None else s.identifier_length) + ident
    body += struct.pack("<H", len(guid) if s.guid_length is None else s.guid_length) + guid
    body += struct.pack("<III", s.interface, s.lifecycle, s.flags)
    body += struct.pack("<5d", s.time, s.start_time, s.stop_time, s.tolerance, s.last_successful_time)
    body += struct.pack("<I", len(s.reals) if s.n_real is None else s.n_real)
    body += struct.pack(f"<{len(s.reals)}d", *s.reals)
    body += struct.pack("<I", len(s.integers) if s.n_integer is None else s.n_integer)
    body += struct.pack(f"<{len(s.integers)}i", *s.integers)
    body += struct.pack("<I", len(s.booleans) if s.n_boolean is None else s.n_boolean) + bytes(s.booleans)
    body += struct.pack("<I", len(s.model_state) if s.n_model_state is None else s.n_model_state)
    body += struct.pack(f"<{len(s.model_state)}d", *s.model_state)
    body += struct.pack("<2d2I", s.integrator_step, s.integrator_error, s.stiff_hits, s.nonstiff_hits)
    if fix_length:
        struct.pack_into("<I", body, 12, len(body) + 4)
    crc = zlib.crc32(bytes(body)) if fix_crc else s.crc
    return bytes(body) + struct.pack("<I", crc)


def with_fresh_crc(b: bytes) -> bytes:
    return b[:-4] + struct.pack("<I", zlib.crc32(b[:-4]))


def crafted(valid: bytes, **changes) -> bytes:
    """The valid state with some fields changed, length and CRC recomputed."""
    s = parse_state(valid)
    for k, v in changes.items():
        setattr(s, k, v)
    return encode_state(s)


# ---------------------------------------------------------------------------
# calling the FMU: statuses instead of exceptions, raw pointers where FMPy cannot
# ---------------------------------------------------------------------------


def status_of(call, *args) -> int:
    """Status of an FMPy fmi2* function (FMPy raises FMICallException above warning)."""
    try:
        return call(*args)
    except FMICallException as e:
        return e.status


def deserialize(fmu, data: bytes, state: fmi2FMUstate | None = None) -> tuple[int, fmi2FMUstate]:
    state = fmi2FMUstate() if state is None else state
    buffer = create_string_buffer(data, max(1, len(data)))
    return status_of(fmu.fmi2DeSerializeFMUstate, fmu.component, buffer, len(data), byref(state)), state


def serialize(fmu, state) -> bytes:
    size = c_size_t()
    fmu.fmi2SerializedFMUstateSize(fmu.component, state, byref(size))
    buffer = create_string_buffer(size.value)
    fmu.fmi2SerializeFMUstate(fmu.component, state, buffer, size)
    return buffer.raw


def snapshot(fmu) -> bytes:
    state = fmu.getFMUstate()
    try:
        return serialize(fmu, state)
    finally:
        fmu.freeFMUstate(state)


def restore(fmu, data: bytes) -> None:
    """Deserialize and set (both must succeed)."""
    st, state = deserialize(fmu, data)
    assert st == FMI2_OK
    try:
        fmu.setFMUstate(state)
    finally:
        fmu.freeFMUstate(state)


def errors(log: LogCapture) -> list[str]:
    return [m for s, _, m in log.messages if s == FMI2_ERROR]


def _ptr(a: np.ndarray):
    return a.ctypes.data_as(POINTER(c_double))


def real_vrs(md) -> list[int]:
    return sorted(v.valueReference for v in md.modelVariables if v.type == "Real")


def int_vrs(md) -> list[int]:
    """FMI 2.0 Integers and Enumerations share one set of value references and the Integer API."""
    return sorted(v.valueReference for v in md.modelVariables if v.type in ("Integer", "Enumeration"))


def bool_vrs(md) -> list[int]:
    return sorted(v.valueReference for v in md.modelVariables if v.type == "Boolean")


# ---------------------------------------------------------------------------
# runs: the same code drives the original, the restored and the other-process instance
# ---------------------------------------------------------------------------


def cs_run(fmu, t: float, h: float, input_vrs, inputs, real_out, int_out=()) -> tuple[np.ndarray, float]:
    """doStep over the input rows (a NaN row keeps the inputs the instance has, e.g. the
    restored ones); after each step all requested Reals and Integers are recorded."""
    rows = []
    for u in inputs:
        if not np.isnan(u).any():
            fmu.setReal(list(input_vrs), [float(v) for v in u])
        fmu.doStep(t, h)
        t += h
        row = list(fmu.getReal(list(real_out)))
        if int_out:
            row += [float(i) for i in fmu.getInteger(list(int_out))]
        rows.append(row)
    return np.array(rows), t


def me_run(fmu, t: float, h: float, input_vrs, inputs, real_out) -> tuple[np.ndarray, float]:
    """Classical RK4 driven from Python through setTime / setContinuousStates /
    getDerivatives, starting from the instance's own continuous states (so a restored
    instance starts from the restored ones); inputs as in cs_run."""
    x = np.zeros(4)
    fmu.getContinuousStates(_ptr(x), 4)
    dx = np.zeros(4)

    def f(tt, xx):
        xx = np.ascontiguousarray(xx, dtype=float)
        fmu.setTime(tt)
        fmu.setContinuousStates(_ptr(xx), 4)
        fmu.getDerivatives(_ptr(dx), 4)
        return dx.copy()

    rows = []
    for u in inputs:
        if not np.isnan(u).any():
            fmu.setReal(list(input_vrs), [float(v) for v in u])
        k1 = f(t, x)
        k2 = f(t + h / 2, x + h / 2 * k1)
        k3 = f(t + h / 2, x + h / 2 * k2)
        k4 = f(t + h, x + h * k3)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        t = t + h
        fmu.setTime(t)
        fmu.setContinuousStates(_ptr(x), 4)
        fmu.completedIntegratorStep()
        rows.append(fmu.getReal(list(real_out)))
    return np.array(rows), t


def input_sequence(n: int, seed: int, n_inputs: int = 2, keep_first: bool = True, scale=(5.0, 0.5)) -> np.ndarray:
    rng = np.random.default_rng(seed)
    u = rng.uniform(-1, 1, (n, n_inputs)) * np.asarray(scale)[:n_inputs]
    if keep_first:
        u[0] = np.nan  # the first step runs on whatever inputs the instance holds
    return u


def same_bits(a, b) -> bool:
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return a.shape == b.shape and a.tobytes() == b.tobytes()


# ---------------------------------------------------------------------------
# instances
# ---------------------------------------------------------------------------


@pytest.fixture
def make_controller(make_controller_instance):
    """make_controller(name=..., logger=...) -> (fmu, logger), freed afterwards."""
    return make_controller_instance


def init_cartpole(fmu, vr, kind: str, t0: float = 0.25, tolerance=1e-9, stop=50.0):
    fmu.setupExperiment(tolerance=tolerance, startTime=t0, stopTime=stop)
    fmu.enterInitializationMode()
    fmu.setReal([vr[k] for k in PARAMS], list(PARAMS.values()))
    fmu.setReal([vr[k] for k in STATE_NAMES], list(X0))
    fmu.exitInitializationMode()
    if kind == "ME":
        fmu.newDiscreteStates()
        fmu.enterContinuousTimeMode()


CONTROLLER_PARAMS = {"u_max": 15.0, "k_energy": 40.0}  # non-default: a restore must bring them back


def init_controller(fmu, cvr, t0: float = 0.0):
    fmu.setupExperiment(startTime=t0)
    fmu.enterInitializationMode()
    fmu.setReal([cvr[k] for k in CONTROLLER_PARAMS], list(CONTROLLER_PARAMS.values()))
    fmu.exitInitializationMode()


def controller_inputs(q2: float, q1=0.05, qd1=-0.1, qd2=0.2):
    return [q1, q2, qd1, qd2]


@dataclass
class Target:
    """One kind of instance, prepared in the middle of a run, with the run that continues it."""
    label: str
    kind: str                 # "ME" or "CS" (the controller is CS)
    md: object
    unzipdir: str
    fmu: object
    log: LogCapture
    t: float                  # the FMU's time now
    input_vrs: list
    real_out: list
    int_out: list
    m: int                    # number of model-state doubles (documented: 0 CartPole, 1 controller)

    def run(self, fmu, t, inputs):
        if self.kind == "ME":
            return me_run(fmu, t, H, self.input_vrs, inputs, self.real_out)
        return cs_run(fmu, t, H, self.input_vrs, inputs, self.real_out, self.int_out)

    def inputs(self, n, seed):
        if self.label == "controller":
            # sweep q2 through catch (0.3) and release (0.8) angles: the mode switches both ways
            u = np.column_stack([np.full(n, 0.05), 0.6 + 0.7 * np.sin(np.linspace(0, 6 * np.pi, n)),
                                 np.full(n, -0.1), np.linspace(-1, 1, n)])
            u[0] = np.nan
            return u
        return input_sequence(n, seed)

    def values(self, fmu=None):
        fmu = fmu or self.fmu
        r = list(fmu.getReal(real_vrs(self.md)))
        i = list(fmu.getInteger(int_vrs(self.md))) if int_vrs(self.md) else []
        return r, i


def prepare_target(label, make_instance, make_controller, model_description, unzipdir, vr, controller_md,
                   controller_unzipdir, cvr) -> Target:
    if label in ("ME", "CS"):
        fmu, log = make_instance(label, name=f"state-{label}")
        init_cartpole(fmu, vr, label)
        target = Target(label, label, model_description, unzipdir, fmu, log, 0.25,
                        [vr["tau1"], vr["tau2"]], real_vrs(model_description), [], 0)
        # run a little, ending with an input change the state must carry
        _, target.t = target.run(fmu, target.t, input_sequence(7, seed=11, keep_first=False))
        fmu.setReal(target.input_vrs, [1.5, -0.2])
        fmu.getReal(target.real_out)
        return target
    fmu, log = make_controller(name="state-controller")
    init_controller(fmu, cvr)
    ins = [cvr[k] for k in STATE_NAMES]
    target = Target(label, "CS", controller_md, controller_unzipdir, fmu, log, 0.0, ins,
                    [cvr["tau1"], cvr["tau2"], cvr["energy_error"]], [cvr["mode"]], 1)
    rows, target.t = target.run(fmu, 0.0, np.array([controller_inputs(0.1), controller_inputs(0.5)]))
    assert list(rows[:, -1]) == [1.0, 1.0]  # caught at 0.1, kept at 0.5 by the hysteresis
    fmu.setReal(ins, controller_inputs(0.55))
    fmu.getReal(target.real_out)
    return target


@pytest.fixture(params=["ME", "CS", "controller"])
def target(request, make_instance, make_controller, model_description, unzipdir, vr, controller_md,
           controller_unzipdir, cvr) -> Target:
    return prepare_target(request.param, make_instance, make_controller, model_description, unzipdir, vr,
                          controller_md, controller_unzipdir, cvr)


def controller_outputs(fmu, cvr):
    return fmu.getReal([cvr["tau1"], cvr["energy_error"]]), fmu.getInteger([cvr["mode"]])[0]


def controller_at(fmu, cvr, mode: int, q2_now: float = 0.5):
    """Commit `mode` (balance: caught at q2 = 0.1; swing-up: released at q2 = 2), then set
    the inputs to q2_now, inside the hysteresis band where both modes persist."""
    ins = [cvr[k] for k in STATE_NAMES]
    t = 0.0
    for q2 in ((0.1,) if mode == 1 else (0.1, 2.0)):
        fmu.setReal(ins, controller_inputs(q2))
        fmu.doStep(t, H)
        t += H
    fmu.setReal(ins, controller_inputs(q2_now))
    return t


def run_child(module: str, function: str, config: dict, tmp_path: Path,
              timeout: float = 60) -> subprocess.CompletedProcess:
    """Call module.function(path of `config` as JSON) in a new Python process (the tests' import path)."""
    path = tmp_path / f"{function}.json"
    path.write_text(json.dumps(config))
    code = (f"import faulthandler; faulthandler.enable(); "
            f"import {module} as t; t.{function}({str(path)!r})")
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=timeout,
                          env=child_env())
