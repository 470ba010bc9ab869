"""FMU state: fmi2GetFMUstate ... fmi2DeSerializeFMUstate of CartPole (ME and CS) and of
CartPoleController (CS, whose hysteresis mode is model state, not a variable).

What is checked, and why the comparisons are exact:

- A restored instance continues *bit-identically* (float.hex / tobytes equality, no
  tolerance): restoring is a copy of numbers, and a Co-Simulation step is a deterministic
  function of (time, states, inputs, parameters, tolerance, model state). Any difference,
  even of one ulp, means something the step depends on was not saved or not restored.
- The same holds across processes: the serialized bytes are written to a file and a
  fresh Python process (new FMU instance, new CVODE) continues from them.
- The byte string is parsed here with `struct`, from the format documented in
  fmu_src/framework/fmu_state.h (never from the C code), and a Python re-encoder of that
  format must reproduce the FMU's bytes exactly. The crafted corruptions below are built
  with that re-encoder and a fresh CRC-32 (zlib.crc32 is the same IEEE 802.3 CRC), so that
  each one reaches the check it is meant to reach instead of failing the checksum.
- Every invalid byte string is refused with fmi2Error and a logged message, and leaves
  both the instance and an existing FMUstate untouched. A separate process repeats the
  refusals with each byte string placed right before an inaccessible (PROT_NONE) page and
  right after one, so that a read past either end of the buffer is a segmentation fault
  (a non-zero exit of that process), not a silent read of neighbouring heap memory.
"""

from __future__ import annotations

import ctypes
import json
import math
import mmap
import struct
import subprocess
import sys
import zlib
from ctypes import POINTER, byref, c_char, c_double, c_size_t, c_void_p, create_string_buffer
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import fmi2FMUstate, fmi2LastSuccessfulTime

from conftest import CONTROLLER_FMU, LogCapture, child_env, instantiate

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


# ---------------------------------------------------------------------------
# save, run, restore, run again
# ---------------------------------------------------------------------------


def test_restore_repeats_the_run_bit_identically(target):
    fmu = target.fmu
    before = target.values()
    state = fmu.getFMUstate()
    inputs = target.inputs(40, seed=12)
    first, t_end = target.run(fmu, target.t, inputs)
    assert not same_bits(target.values()[0], before[0])  # the run really changed the instance
    fmu.setFMUstate(state)
    assert same_bits(target.values()[0], before[0]) and target.values()[1] == before[1]
    second, t_end2 = target.run(fmu, target.t, inputs)
    assert same_bits(first, second)
    assert t_end2 == t_end
    if target.label == "controller":
        assert set(first[:, -1]) == {0.0, 1.0}  # the run went through both modes
    # the same state can be set again, after yet another (different) run
    target.run(fmu, t_end, target.inputs(5, seed=13))
    fmu.setFMUstate(state)
    third, _ = target.run(fmu, target.t, inputs)
    assert same_bits(first, third)
    assert not errors(target.log), target.log.text()
    if target.kind == "CS":
        # CS: the time is restored too (doStep refuses a currentCommunicationPoint that is not the FMU's)
        assert fmu.getRealStatus(fmi2LastSuccessfulTime) == t_end
        fmu.setFMUstate(state)
        assert fmu.getRealStatus(fmi2LastSuccessfulTime) == target.t
        assert status_of(fmu.fmi2DoStep, fmu.component, t_end, H, 1) == FMI2_ERROR
    fmu.freeFMUstate(state)


def test_restore_into_reset_instance_brings_back_parameters(target, vr, cvr):
    """After fmi2Reset the instance holds the start values; the restored state brings back the
    non-default parameters, states, inputs and time, and the life-cycle state."""
    fmu = target.fmu
    before = target.values()
    state = fmu.getFMUstate()
    inputs = target.inputs(20, seed=14)
    first, _ = target.run(fmu, target.t, inputs)
    fmu.reset()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()  # defaults: another plant (CartPole) and a fresh mode (controller)
    assert not same_bits(target.values()[0], before[0])
    fmu.setFMUstate(state)
    assert same_bits(target.values()[0], before[0])
    if target.label != "controller":
        assert fmu.getReal([vr[k] for k in PARAMS]) == list(PARAMS.values())
    else:
        assert fmu.getReal([cvr[k] for k in CONTROLLER_PARAMS]) == list(CONTROLLER_PARAMS.values())
    second, _ = target.run(fmu, target.t, inputs)
    assert same_bits(first, second)
    fmu.freeFMUstate(state)


def test_me_restore_brings_back_the_life_cycle_state(make_instance, vr):
    """Saved in continuous-time mode, restored in event mode: continuous-time calls work again
    (fmi2SetContinuousStates is allowed in continuous-time mode only)."""
    fmu, log = make_instance("ME", name="me-mode")
    init_cartpole(fmu, vr, "ME")
    state = fmu.getFMUstate()
    fmu.enterEventMode()
    x = np.array(X0)
    assert status_of(fmu.fmi2SetContinuousStates, fmu.component, _ptr(x), 4) == FMI2_ERROR
    assert "illegal call sequence" in log.text()
    fmu.setFMUstate(state)
    assert status_of(fmu.fmi2SetContinuousStates, fmu.component, _ptr(x), 4) == FMI2_OK
    fmu.freeFMUstate(state)


def test_deserialized_state_continues_in_another_instance(target):
    """Serialized, deserialized into a second, fresh instance of the same process: same run."""
    data = snapshot(target.fmu)
    # one logger for both: FMPy's logger proxy is process-global, so messages of every
    # instance go to the logger of the instance created last
    other, log = instantiate(target.kind, target.md, target.unzipdir, "other", target.log)
    try:
        restore(other, data)
        assert same_bits(target.values(other)[0], target.values()[0])
        inputs = target.inputs(30, seed=15)
        a, _ = target.run(target.fmu, target.t, inputs)
        b, _ = target.run(other, target.t, inputs)
        assert same_bits(a, b)
        assert not errors(log), log.text()
    finally:
        other.freeInstance()


# ---------------------------------------------------------------------------
# serialized -> a new process
# ---------------------------------------------------------------------------


def _continue_from_file(config_path: str) -> None:
    """Entry point of the child process: a fresh instance continues from the serialized state."""
    cfg = json.loads(Path(config_path).read_text())
    md = read_model_description(cfg["fmu"])
    target = Target(cfg["label"], cfg["kind"], md, cfg["unzipdir"], None, LogCapture(),
                    float.fromhex(cfg["t"]), cfg["input_vrs"], cfg["real_out"], cfg["int_out"], cfg["m"])
    fmu, log = instantiate(cfg["kind"], md, cfg["unzipdir"], "child-process")
    restore(fmu, Path(cfg["state"]).read_bytes())
    restored = np.array(target.values(fmu)[0])
    rows, t_end = target.run(fmu, target.t, np.load(cfg["inputs"]))
    np.save(cfg["restored"], restored)
    np.save(cfg["rows"], rows)
    Path(cfg["t_end"]).write_text(float(t_end).hex())
    assert not errors(log), log.text()
    fmu.terminate()
    fmu.freeInstance()


def run_child(function: str, config: dict, tmp_path: Path, timeout: float = 60) -> subprocess.CompletedProcess:
    path = tmp_path / f"{function}.json"
    path.write_text(json.dumps(config))
    code = (f"import faulthandler; faulthandler.enable(); "
            f"import test_fmu_state as t; t.{function}({str(path)!r})")
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=timeout,
                          env=child_env())


def test_serialized_state_continues_identically_in_a_new_process(target, tmp_path, fmu_path):
    data = snapshot(target.fmu)
    inputs = target.inputs(60, seed=16)
    (tmp_path / "state.bin").write_bytes(data)
    np.save(tmp_path / "inputs.npy", inputs)
    config = {
        "label": target.label, "kind": target.kind, "unzipdir": str(target.unzipdir),
        "fmu": str(fmu_path if target.label != "controller" else CONTROLLER_FMU),
        "t": float(target.t).hex(), "input_vrs": target.input_vrs, "real_out": target.real_out,
        "int_out": target.int_out, "m": target.m, "state": str(tmp_path / "state.bin"),
        "inputs": str(tmp_path / "inputs.npy"), "restored": str(tmp_path / "restored.npy"),
        "rows": str(tmp_path / "rows.npy"), "t_end": str(tmp_path / "t_end.txt"),
    }
    here, t_end = target.run(target.fmu, target.t, inputs)
    child = run_child("_continue_from_file", config, tmp_path)
    assert child.returncode == 0, child.stdout + child.stderr
    restored = np.load(tmp_path / "restored.npy")
    assert same_bits(restored, parse_state(data).reals)
    there = np.load(tmp_path / "rows.npy")
    assert here.shape == (60, len(target.real_out) + len(target.int_out))
    assert same_bits(here, there), f"max |diff| {np.max(np.abs(here - there))}"
    assert float.fromhex((tmp_path / "t_end.txt").read_text()) == t_end


# ---------------------------------------------------------------------------
# the controller: its hysteresis mode lives in the state
# ---------------------------------------------------------------------------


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


@pytest.mark.parametrize("saved_mode", [1, 0])
def test_controller_mode_is_saved_and_restored(make_controller, cvr, saved_mode):
    """Two controllers at the same inputs (q2 = 0.5, between catch 0.3 and release 0.8) but
    with different committed modes: the state of one, set into the other, makes the other
    behave exactly as the first (mode, force and the following steps)."""
    log = LogCapture()  # shared: FMPy's logger proxy is process-global (the last registered logger)
    a, _ = make_controller("A", log)
    b, _ = make_controller("B", log)
    init_controller(a, cvr)
    init_controller(b, cvr)
    ta = controller_at(a, cvr, saved_mode)
    tb = controller_at(b, cvr, 1 - saved_mode)
    assert ta != tb  # so that b stepping on from ta (below) shows that the time was restored too
    out_a, out_b = controller_outputs(a, cvr), controller_outputs(b, cvr)
    assert out_a[1] == saved_mode and out_b[1] == 1 - saved_mode
    assert out_a[0][0] != out_b[0][0]  # LQR and energy pump ask for different forces here
    data = snapshot(a)
    assert parse_state(data).model_state == [float(saved_mode)]
    assert parse_state(data).integers == [saved_mode]
    restore(b, data)
    assert controller_outputs(b, cvr) == out_a
    ins = [cvr[k] for k in STATE_NAMES]
    seq = np.array([controller_inputs(q2) for q2 in (0.5, 0.7, 0.6, 0.9, 0.5, 0.2, 0.5)])
    ra, _ = cs_run(a, ta, H, ins, seq, [cvr["tau1"], cvr["energy_error"]], [cvr["mode"]])
    rb, _ = cs_run(b, ta, H, ins, seq, [cvr["tau1"], cvr["energy_error"]], [cvr["mode"]])
    assert same_bits(ra, rb)
    assert not errors(log), log.text()


@pytest.mark.parametrize("bad_mode", [2.0, -1.0, 0.5, 1e300, math.inf, math.nan])
def test_controller_refuses_a_state_with_an_unknown_mode(make_controller, cvr, bad_mode):
    fmu, log = make_controller("mode-check")
    init_controller(fmu, cvr)
    t = controller_at(fmu, cvr, 1)
    valid = snapshot(fmu)
    # positive control of the crafting: the same patch with mode 0 is taken and means swing-up
    other, _ = make_controller("mode-0", log)
    init_controller(other, cvr)
    restore(other, crafted(valid, model_state=[0.0]))
    assert controller_outputs(other, cvr)[1] == 0
    # and restoring the genuine balance state puts it back
    restore(other, valid)
    assert controller_outputs(other, cvr)[1] == 1

    before = controller_outputs(fmu, cvr)
    bad = crafted(valid, model_state=[bad_mode])
    assert zlib.crc32(bad[:-4]) == struct.unpack("<I", bad[-4:])[0]
    log.clear()
    st, state = deserialize(fmu, bad)
    if st == FMI2_OK:  # the model's part may also be checked only when the state is set
        st = status_of(fmu.fmi2SetFMUstate, fmu.component, state)
        fmu.freeFMUstate(state)
    assert st == FMI2_ERROR
    assert any("mode" in m for m in errors(log)), log.text()
    # refused means unchanged: same mode, same outputs, same next step
    assert controller_outputs(fmu, cvr) == before
    fmu.doStep(t, H)
    assert controller_outputs(fmu, cvr)[1] == 1


# ---------------------------------------------------------------------------
# getFMUstate / freeFMUstate / sizes
# ---------------------------------------------------------------------------


def test_get_state_overwrites_an_existing_state(target):
    fmu = target.fmu
    state = fmu.getFMUstate()
    first = serialize(fmu, state)
    values_first = target.values()
    _, t2 = target.run(fmu, target.t, target.inputs(5, seed=17))
    values_second = target.values()
    assert fmu.fmi2GetFMUstate(fmu.component, byref(state)) == FMI2_OK  # into the existing one
    second = serialize(fmu, state)
    assert second != first
    assert parse_state(second).reals == values_second[0]
    fresh = fmu.getFMUstate()
    assert serialize(fmu, fresh) == second
    # setting it goes to the second point, not the first
    target.run(fmu, t2, target.inputs(3, seed=18))
    fmu.setFMUstate(state)
    assert same_bits(target.values()[0], values_second[0])
    assert not same_bits(values_second[0], values_first[0])
    fmu.freeFMUstate(fresh)
    fmu.freeFMUstate(state)


def test_free_state_sets_it_to_null(target):
    fmu = target.fmu
    state = fmu.getFMUstate()
    assert state.value is not None
    assert fmu.fmi2FreeFMUstate(fmu.component, byref(state)) == FMI2_OK
    assert state.value is None
    # freeing a NULL state is a no-op, not an error (FMI 2.0: *FMUstate NULL is allowed)
    assert fmu.fmi2FreeFMUstate(fmu.component, byref(state)) == FMI2_OK
    assert state.value is None
    # a deserialized one, too
    st, state = deserialize(fmu, snapshot(fmu))
    assert st == FMI2_OK and state.value is not None
    fmu.freeFMUstate(state)
    assert state.value is None


def test_serialized_size_matches_the_documented_formula(target):
    fmu = target.fmu
    md = target.md
    state = fmu.getFMUstate()
    size = c_size_t()
    assert fmu.fmi2SerializedFMUstateSize(fmu.component, state, byref(size)) == FMI2_OK
    data = serialize(fmu, state)
    formula = expected_size(md.coSimulation.modelIdentifier, md.guid, len(real_vrs(md)), len(int_vrs(md)),
                            len(bool_vrs(md)), target.m)
    assert size.value == len(data) == formula
    # a larger buffer is fine and only the state's bytes are written
    big = create_string_buffer(b"\xa5" * (size.value + 16), size.value + 16)
    assert fmu.fmi2SerializeFMUstate(fmu.component, state, big, size.value + 16) == FMI2_OK
    assert big.raw[:size.value] == data and big.raw[size.value:] == b"\xa5" * 16
    fmu.freeFMUstate(state)


# ---------------------------------------------------------------------------
# the documented fields
# ---------------------------------------------------------------------------


def test_serialized_fields_follow_the_documented_format(target):
    fmu, md = target.fmu, target.md
    data = snapshot(fmu)
    s = parse_state(data)
    assert s.magic == MAGIC
    assert s.version == 2
    assert s.length == len(data)
    assert s.identifier == md.coSimulation.modelIdentifier
    assert s.guid == md.guid
    assert s.interface == (0 if target.kind == "ME" else 1)
    assert s.time == target.t  # the same float accumulation as the FMU's (ME: the setTime value)
    reals, ints = target.values()
    assert len(s.reals) == len(real_vrs(md)) and real_vrs(md) == list(range(len(s.reals)))
    assert same_bits(s.reals, reals)
    assert s.integers == ints
    assert len(s.booleans) == len(bool_vrs(md)) and set(s.booleans) <= {0, 1}
    assert len(s.model_state) == target.m
    assert s.crc == zlib.crc32(data[:-4])
    # the lifecycle field is one FmuState bit
    assert s.lifecycle > 0 and s.lifecycle & (s.lifecycle - 1) == 0
    # the re-encoder reproduces the FMU's bytes: both read the format the same way
    assert encode_state(s) == data
    if target.label != "controller":
        # init_cartpole: setupExperiment(tolerance=1e-9, startTime=0.25, stopTime=50)
        assert s.flags == 0b11
        assert (s.start_time, s.stop_time, s.tolerance) == (0.25, 50.0, 1e-9)
        if target.kind == "CS":
            assert s.last_successful_time == target.t
    else:
        assert s.flags == 0 and s.start_time == 0.0  # setupExperiment(startTime=0) only
        assert s.last_successful_time == target.t


@pytest.mark.parametrize("kind", ["ME", "CS"])
def test_lifecycle_and_experiment_fields_change_with_the_instance(make_instance, vr, kind):
    fmu, _ = make_instance(kind, name="fields")
    fmu.setupExperiment(startTime=1.5)
    fmu.enterInitializationMode()
    init_mode = parse_state(snapshot(fmu))
    fmu.exitInitializationMode()
    if kind == "ME":
        fmu.newDiscreteStates()
        event_mode = parse_state(snapshot(fmu))
        fmu.enterContinuousTimeMode()
        fmu.setTime(2.75)
        later = parse_state(snapshot(fmu))
        assert len({init_mode.lifecycle, event_mode.lifecycle, later.lifecycle}) == 3
        assert later.time == 2.75
    else:
        fmu.doStep(1.5, 0.125)
        later = parse_state(snapshot(fmu))
        assert later.lifecycle != init_mode.lifecycle
        assert later.time == 1.625 and later.last_successful_time == 1.625
    assert init_mode.time == 1.5 and init_mode.start_time == 1.5 and later.start_time == 1.5
    assert init_mode.flags == 0 and later.flags == 0  # neither stop time nor tolerance given


# regression: fmi2GetFMUstate once copied the stored values without bringing the calculated variables up to
# date, so a snapshot right after a set held the derivatives and outputs of the previous inputs
@pytest.mark.parametrize("kind", ["ME", "CS"])
def test_snapshot_reals_are_the_current_values_right_after_a_set(make_instance, vr, model_description, kind):
    """The documented Real block is "Real values by value reference": a reader of the bytes
    (or a tool comparing snapshots) must find the values fmi2GetReal returns at that moment."""
    fmu, _ = make_instance(kind, name="stale")
    init_cartpole(fmu, vr, kind)
    fmu.getReal(real_vrs(model_description))
    fmu.setReal([vr["tau1"], vr["tau2"]], [7.0, -1.0])
    s = parse_state(snapshot(fmu))  # no fmi2GetReal in between
    now = fmu.getReal(real_vrs(model_description))
    names = {v.valueReference: v.name for v in model_description.modelVariables}
    stale = [names[k] for k, (a, b) in enumerate(zip(s.reals, now)) if not same_bits(a, b)]
    assert not stale, f"snapshot values differ from fmi2GetReal for {stale}"


# ---------------------------------------------------------------------------
# refusals
# ---------------------------------------------------------------------------


def refusal_cases(valid: bytes, seed: int) -> list[tuple[str, bytes, str]]:
    """(label, bytes, expected part of the message) for byte strings that must be refused."""
    rng = np.random.default_rng(seed)
    n = len(valid)
    s = parse_state(valid)
    cases = [(f"truncated to {k}", valid[:k], "FMU state refused") for k in range(n)]
    for length in (1, 7, 8, 19, 20, 21, 64, n - 1, n, n + 1, 2 * n, 4096, 1 << 16, 1 << 22):
        cases.append((f"random {length}", rng.bytes(length), "FMU state refused"))
    for length in (20, n - 1, n, n + 1, 4096):
        cases.append((f"magic + random {length}", MAGIC + rng.bytes(length - 8), "FMU state refused"))
    for length in (20, 24, n, 1 << 22):
        head = MAGIC + struct.pack("<II", 2, length)
        body = head + rng.bytes(length - 16)
        cases.append((f"header + random {length}", body, "checksum"))
        cases.append((f"header + random {length}, fresh CRC", with_fresh_crc(body), "FMU state refused"))
    # one flipped bit anywhere: the CRC (or the field check in front of it) catches it
    for k in range(n):
        for bit in range(8):
            b = bytearray(valid)
            b[k] ^= 1 << bit
            cases.append((f"bit {bit} of byte {k} flipped", bytes(b), "FMU state refused"))
    # crafted with length and CRC recomputed, so that the named check is the one that refuses
    cases += [
        ("version 0", crafted(valid, version=0), "version"),
        ("version 1, an earlier release's", crafted(valid, version=1), "format version 1 was written by an earlier"),
        ("version 3", crafted(valid, version=3), "version"),
        ("version 0xffffffff", crafted(valid, version=0xFFFFFFFF), "version"),
        ("length field + 1", with_fresh_crc(valid[:12] + struct.pack("<I", n + 1) + valid[16:]), "bytes"),
        ("length field - 1", with_fresh_crc(valid[:12] + struct.pack("<I", n - 1) + valid[16:]), "bytes"),
        ("length field 0", with_fresh_crc(valid[:12] + struct.pack("<I", 0) + valid[16:]), "bytes"),
        ("other GUID, same length", crafted(valid, guid=s.guid[:-2] + ("0}" if s.guid[-2] != "0" else "1}")),
         "GUID"),
        ("GUID without braces", crafted(valid, guid=s.guid.strip("{}")), "GUID"),
        ("empty GUID", crafted(valid, guid=""), "GUID"),
        ("other identifier, same length", crafted(valid, identifier=s.identifier.swapcase()), "another model"),
        ("identifier with a suffix", crafted(valid, identifier=s.identifier + "X"), "another model"),
        ("other interface", crafted(valid, interface=1 - s.interface), "saved by a"),
        ("interface 7", crafted(valid, interface=7), "saved by a"),
        ("life-cycle 0", crafted(valid, lifecycle=0), "life-cycle"),
        ("life-cycle two bits", crafted(valid, lifecycle=s.lifecycle | (s.lifecycle << 1) | 1), "life-cycle"),
        ("life-cycle 1 << 30", crafted(valid, lifecycle=1 << 30), "life-cycle"),
        ("identifier length 0xffff", crafted(valid, identifier_length=0xFFFF), "another model"),
        ("GUID length 0xffff", crafted(valid, guid_length=0xFFFF), "GUID"),
        ("one Real too few", crafted(valid, reals=s.reals[:-1]), "Real"),
        ("one Real too many", crafted(valid, reals=s.reals + [0.0]), "Real"),
        ("Real count 0xffffffff", crafted(valid, n_real=0xFFFFFFFF), "Real"),
        ("Real count says one more", crafted(valid, n_real=len(s.reals) + 1), "Real"),
        ("Integer count 0xffffffff", crafted(valid, n_integer=0xFFFFFFFF), "Integer"),
        ("one Integer too many", crafted(valid, integers=s.integers + [0]), "Integer"),
        ("Boolean count 0xffffffff", crafted(valid, n_boolean=0xFFFFFFFF), "Boolean"),
        ("one Boolean too many", crafted(valid, booleans=bytes(s.booleans) + b"\x01"), "Boolean"),
        ("model-state count 0xffffffff", crafted(valid, n_model_state=0xFFFFFFFF), "model state"),
        ("one model-state double too many", crafted(valid, model_state=s.model_state + [0.0]), "model state"),
        ("negative step proposal", crafted(valid, integrator_step=-1e-3), "integrator memory"),
        ("NaN step proposal", crafted(valid, integrator_step=float("nan")), "integrator memory"),
        ("infinite step proposal", crafted(valid, integrator_step=float("inf")), "integrator memory"),
        ("NaN controller error", crafted(valid, integrator_error=float("nan")), "integrator memory"),
    ]
    # 8 bytes appended after the integrator's memory, the length field telling the truth: with the old
    # CRC the checksum refuses it; with a fresh one the structure check (4 bytes must remain)
    padded = valid[:12] + struct.pack("<I", n + 8) + valid[16:-4] + b"\0" * 8 + valid[-4:]
    cases.append(("8 bytes after the model state", padded, "checksum"))
    cases.append(("8 bytes after the model state, fresh CRC", with_fresh_crc(padded), "length"))
    return cases


def test_refusal_cases_are_well_formed(model_description, vr, make_instance):
    """The crafting itself: a crafted state with nothing changed is the valid one, and each
    crafted case differs from it (else a refusal test would prove nothing)."""
    fmu, _ = make_instance("CS", name="crafting")
    init_cartpole(fmu, vr, "CS")
    valid = snapshot(fmu)
    assert crafted(valid) == valid
    cases = refusal_cases(valid, seed=1)
    assert all(b != valid for _, b, _ in cases)
    assert len({label for label, _, _ in cases}) == len(cases)


def assert_refused_with_message(fmu, log, data: bytes, expected: str, label: str):
    log.clear()
    st, state = deserialize(fmu, data)
    assert st == FMI2_ERROR, f"{label}: accepted"
    assert state.value is None, f"{label}: a state was returned"
    msgs = errors(log)
    assert len(msgs) == 1, f"{label}: {log.text()}"
    assert "fmi2DeSerializeFMUstate" in msgs[0] and "FMU state refused" in msgs[0], f"{label}: {msgs[0]}"
    assert expected in msgs[0], f"{label}: expected {expected!r} in {msgs[0]!r}"


def test_invalid_byte_strings_are_refused(target):
    """Truncations at every length, random strings (up to 4 MiB), every single-bit flip and
    crafted field errors: fmi2Error, one message saying why, nothing changed; a valid string
    is still accepted afterwards."""
    fmu, log = target.fmu, target.log
    valid = snapshot(fmu)
    before = target.values()
    cases = refusal_cases(valid, seed=2)
    for label, data, expected in cases:
        assert_refused_with_message(fmu, log, data, expected, label)
    assert same_bits(target.values()[0], before[0]) and target.values()[1] == before[1]
    # an existing state is left alone by a refused deserialization
    st, state = deserialize(fmu, valid)
    assert st == FMI2_OK
    address = state.value
    for label, data, _ in cases[:: max(1, len(cases) // 50)]:
        st, state = deserialize(fmu, data, state)
        assert st == FMI2_ERROR and state.value == address, label
    # ... and still works, also after all those refusals
    inputs = target.inputs(10, seed=19)
    a, _ = target.run(fmu, target.t, inputs)
    fmu.setFMUstate(state)
    b, _ = target.run(fmu, target.t, inputs)
    assert same_bits(a, b)
    fmu.freeFMUstate(state)
    restore(fmu, valid)
    assert same_bits(target.values()[0], before[0])


def test_states_of_another_interface_or_model_are_refused(make_instance, make_controller, vr, cvr):
    log = LogCapture()  # shared: FMPy's logger proxy is process-global (the last registered logger)
    me, log_me = make_instance("ME", name="me", logger=log)
    cs, log_cs = make_instance("CS", name="cs", logger=log)
    ctl, log_ctl = make_controller("ctl", log)
    init_cartpole(me, vr, "ME")
    init_cartpole(cs, vr, "CS")
    init_controller(ctl, cvr)
    me_bytes, cs_bytes, ctl_bytes = snapshot(me), snapshot(cs), snapshot(ctl)
    assert_refused_with_message(me, log_me, cs_bytes, "saved by a Co-Simulation instance", "CS into ME")
    assert_refused_with_message(cs, log_cs, me_bytes, "saved by a Model Exchange instance", "ME into CS")
    assert_refused_with_message(cs, log_cs, ctl_bytes, "another model", "controller into CartPole")
    assert_refused_with_message(ctl, log_ctl, cs_bytes, "another model", "CartPole into controller")
    # the same through fmi2SetFMUstate with a state pointer of the other instance
    cs_state = cs.getFMUstate()
    log_me.clear()
    assert status_of(me.fmi2SetFMUstate, me.component, cs_state) == FMI2_ERROR
    assert any("saved by a Co-Simulation instance" in m for m in errors(log_me)), log_me.text()
    cs.freeFMUstate(cs_state)
    # own states still fine
    restore(me, me_bytes)
    restore(cs, cs_bytes)
    restore(ctl, ctl_bytes)


def test_null_pointers_and_short_buffers_are_refused(target):
    fmu, log = target.fmu, target.log
    c = fmu.component
    valid = snapshot(fmu)
    state = fmu.getFMUstate()
    size = c_size_t()
    fmu.fmi2SerializedFMUstateSize(c, state, byref(size))
    n = size.value
    buffer = create_string_buffer(b"\x5a" * n, n)
    calls = [
        ("GetFMUstate(NULL)", fmu.fmi2GetFMUstate, (c, None), "FMUstate is NULL"),
        ("SetFMUstate(NULL)", fmu.fmi2SetFMUstate, (c, None), "FMUstate is NULL"),
        ("FreeFMUstate(NULL)", fmu.fmi2FreeFMUstate, (c, None), "FMUstate is NULL"),
        ("SerializedFMUstateSize(NULL state)", fmu.fmi2SerializedFMUstateSize, (c, None, byref(size)),
         "FMUstate is NULL"),
        ("SerializedFMUstateSize(NULL size)", fmu.fmi2SerializedFMUstateSize, (c, state, None), "size is NULL"),
        ("SerializeFMUstate(NULL state)", fmu.fmi2SerializeFMUstate, (c, None, buffer, n), "FMUstate is NULL"),
        ("SerializeFMUstate(NULL buffer)", fmu.fmi2SerializeFMUstate, (c, state, None, n),
         "serializedState is NULL"),
        ("SerializeFMUstate(size - 1)", fmu.fmi2SerializeFMUstate, (c, state, buffer, n - 1), "too small"),
        ("SerializeFMUstate(size 0)", fmu.fmi2SerializeFMUstate, (c, state, buffer, 0), "too small"),
        ("DeSerializeFMUstate(NULL bytes)", fmu.fmi2DeSerializeFMUstate,
         (c, None, n, byref(fmi2FMUstate())), "NULL"),
        ("DeSerializeFMUstate(NULL state)", fmu.fmi2DeSerializeFMUstate,
         (c, create_string_buffer(valid, n), n, None), "FMUstate is NULL"),
    ]
    for label, function, args, expected in calls:
        log.clear()
        assert status_of(function, *args) == FMI2_ERROR, label
        msgs = errors(log)
        assert len(msgs) == 1 and expected in msgs[0], f"{label}: {log.text()}"
        assert buffer.raw == b"\x5a" * n, f"{label} wrote into the buffer"
    # a NULL instance: fmi2Error, nothing to log through
    for function, args in ((fmu.fmi2GetFMUstate, (None, byref(fmi2FMUstate()))),
                           (fmu.fmi2SetFMUstate, (None, state)),
                           (fmu.fmi2DeSerializeFMUstate, (None, create_string_buffer(valid, n), n,
                                                          byref(fmi2FMUstate())))):
        assert status_of(function, *args) == FMI2_ERROR
    # everything still works
    assert serialize(fmu, state) == valid
    fmu.setFMUstate(state)
    fmu.freeFMUstate(state)
    restore(fmu, valid)


# ---------------------------------------------------------------------------
# C-level: no read outside the given bytes (guard pages, in a child process)
# ---------------------------------------------------------------------------


class GuardedBuffers:
    """Anonymous mappings with an inaccessible page right before and right after the data:
    `place(data, at_end=True)` puts data so that its last byte is the last accessible one
    (at_end=False: its first byte is the first accessible one)."""

    PROT_NONE, PROT_RW = 0, mmap.PROT_READ | mmap.PROT_WRITE

    def __init__(self):
        self.libc = ctypes.CDLL(None, use_errno=True)
        self.libc.mmap.restype = c_void_p
        self.libc.mmap.argtypes = [c_void_p, c_size_t, ctypes.c_int, ctypes.c_int, ctypes.c_int, ctypes.c_long]
        self.libc.munmap.argtypes = [c_void_p, c_size_t]
        self.libc.mprotect.argtypes = [c_void_p, c_size_t, ctypes.c_int]
        self.page = mmap.PAGESIZE
        self.mapping = None

    def place(self, data: bytes, at_end: bool = True):
        self.release()
        pages = max(1, -(-len(data) // self.page))
        total = (pages + 2) * self.page
        flags = mmap.MAP_PRIVATE | getattr(mmap, "MAP_ANONYMOUS", getattr(mmap, "MAP_ANON", 0x20))
        base = self.libc.mmap(None, total, self.PROT_RW, flags, -1, 0)
        assert base not in (None, ctypes.c_void_p(-1).value), ctypes.get_errno()
        assert self.libc.mprotect(base, self.page, self.PROT_NONE) == 0
        assert self.libc.mprotect(base + (pages + 1) * self.page, self.page, self.PROT_NONE) == 0
        self.mapping = (base, total)
        start = base + self.page + (pages * self.page - len(data) if at_end else 0)
        ctypes.memmove(start, data, len(data))
        return ctypes.cast(start, POINTER(c_char))

    def release(self):
        if self.mapping:
            self.libc.munmap(*self.mapping)
            self.mapping = None


def _guarded_refusals(config_path: str) -> None:
    """Entry point of the child process: every refusal case, guarded on both sides."""
    cfg = json.loads(Path(config_path).read_text())
    results = {}
    guard = GuardedBuffers()
    for t in cfg["targets"]:
        md = read_model_description(t["fmu"])
        fmu, log = instantiate(t["kind"], md, t["unzipdir"], "guarded")
        valid = Path(t["state"]).read_bytes()
        statuses = []
        cases = [("valid", valid, "")] + refusal_cases(valid, seed=3)
        for at_end in (True, False):
            for _, data, _ in cases:
                state = fmi2FMUstate()
                pointer = guard.place(data, at_end)
                st = status_of(fmu.fmi2DeSerializeFMUstate, fmu.component, pointer, len(data), byref(state))
                if st == FMI2_OK:
                    fmu.freeFMUstate(state)
                statuses.append(st)
        # serializing into a buffer of exactly the size, guarded after: no byte written past it
        state = fmu.getFMUstate()
        size = c_size_t()
        fmu.fmi2SerializedFMUstateSize(fmu.component, state, byref(size))
        pointer = guard.place(b"\0" * size.value)
        serialize_status = status_of(fmu.fmi2SerializeFMUstate, fmu.component, state, pointer, size.value)
        written = ctypes.string_at(pointer, size.value)
        fmu.freeFMUstate(state)
        results[t["label"]] = {"statuses": statuses, "n_cases": len(cases), "serialize": serialize_status,
                               "serialized_ok": parse_state(written).magic == MAGIC,
                               "n_errors_logged": len(errors(log))}
        fmu.freeInstance()
    guard.release()
    Path(cfg["out"]).write_text(json.dumps(results))


def test_no_read_outside_the_buffer(make_instance, make_controller, vr, cvr, unzipdir, controller_unzipdir, fmu_path,
                                    tmp_path):
    targets = []
    for label in ("ME", "CS", "controller"):
        if label == "controller":
            fmu, _ = make_controller("guard-source")
            init_controller(fmu, cvr)
            controller_at(fmu, cvr, 1)
            where, path, kind = controller_unzipdir, CONTROLLER_FMU, "CS"
        else:
            fmu, _ = make_instance(label, name="guard-source")
            init_cartpole(fmu, vr, label)
            where, path, kind = unzipdir, fmu_path, label
        (tmp_path / f"{label}.bin").write_bytes(snapshot(fmu))
        targets.append({"label": label, "kind": kind, "unzipdir": str(where), "fmu": str(path),
                        "state": str(tmp_path / f"{label}.bin")})
    child = run_child("_guarded_refusals", {"targets": targets, "out": str(tmp_path / "out.json")}, tmp_path)
    assert child.returncode == 0, f"child process died (exit {child.returncode}):\n{child.stdout}\n{child.stderr}"
    results = json.loads((tmp_path / "out.json").read_text())
    for label, r in results.items():
        n = r["n_cases"]
        statuses = r["statuses"]
        assert len(statuses) == 2 * n
        # the valid string is accepted at both ends of the guarded region, everything else refused
        assert statuses[0] == FMI2_OK and statuses[n] == FMI2_OK, label
        bad = [i for i, s in enumerate(statuses) if i % n != 0 and s != FMI2_ERROR]
        assert not bad, f"{label}: cases {bad[:10]} not refused"
        assert r["n_errors_logged"] == 2 * (n - 1), label
        assert r["serialize"] == FMI2_OK and r["serialized_ok"], label


def _guarded_overread(config_path: str) -> None:
    """Entry point of a child process that must die: the FMU is told the buffer holds one
    byte more than it does (length field and size agree, so the checksum loop reads it)."""
    cfg = json.loads(Path(config_path).read_text())
    md = read_model_description(cfg["fmu"])
    fmu, _ = instantiate("CS", md, cfg["unzipdir"], "overread")
    valid = Path(cfg["state"]).read_bytes()
    claimed = valid[:12] + struct.pack("<I", len(valid) + 1) + valid[16:]
    guard = GuardedBuffers()
    pointer = guard.place(claimed)
    state = fmi2FMUstate()
    status_of(fmu.fmi2DeSerializeFMUstate, fmu.component, pointer, len(claimed) + 1, byref(state))
    print("survived")  # not reached when the guard works


def test_guard_pages_catch_a_read_past_the_end(make_instance, vr, unzipdir, fmu_path, tmp_path):
    """Positive control of the harness above: a read one byte past the buffer kills the child."""
    fmu, _ = make_instance("CS", name="overread-source")
    init_cartpole(fmu, vr, "CS")
    (tmp_path / "state.bin").write_bytes(snapshot(fmu))
    config = {"fmu": str(fmu_path), "unzipdir": str(unzipdir), "state": str(tmp_path / "state.bin")}
    child = run_child("_guarded_overread", config, tmp_path)
    assert child.returncode != 0 and "survived" not in child.stdout, child.stdout + child.stderr
    assert "Segmentation fault" in child.stderr  # faulthandler's report: the guard page, not another error


# life-cycle states of FMI 2.0 per interface (fmu_instance.h's FmuState bits, 1 << k, in the
# order of FMI 2.0's state machines: instantiated, initializationMode, eventMode,
# continuousTimeMode, stepComplete, stepFailed, stepCanceled, terminated, error)
ME_ONLY_STATES = {"eventMode": 1 << 2, "continuousTimeMode": 1 << 3}
CS_ONLY_STATES = {"stepComplete": 1 << 4, "stepFailed": 1 << 5, "stepCanceled": 1 << 6}


# regression: fmu_state_check once accepted any known life-cycle state whatever the interface, so a CRC-valid
# ME state claiming stepComplete (or a CS state claiming continuousTimeMode) stranded the instance
@pytest.mark.parametrize("kind", ["ME", "CS"])
def test_life_cycle_state_of_the_other_interface_is_refused(make_instance, vr, kind):
    fmu, log = make_instance(kind, name="foreign-life-cycle")
    init_cartpole(fmu, vr, kind)
    valid = snapshot(fmu)
    # the bit values are those of the genuine snapshots (checked here, not assumed)
    assert parse_state(valid).lifecycle == (ME_ONLY_STATES["continuousTimeMode"] if kind == "ME"
                                            else CS_ONLY_STATES["stepComplete"])
    foreign = CS_ONLY_STATES if kind == "ME" else ME_ONLY_STATES
    accepted = []
    for name, bit in foreign.items():
        st, state = deserialize(fmu, crafted(valid, lifecycle=bit))
        if st == FMI2_OK:
            st = status_of(fmu.fmi2SetFMUstate, fmu.component, state)
            fmu.freeFMUstate(state)
        if st != FMI2_ERROR:
            accepted.append(name)
        restore(fmu, valid)
    assert not accepted, f"{kind} instance took a state in {accepted}"
