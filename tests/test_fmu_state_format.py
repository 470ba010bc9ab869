"""FMU state, the byte string: the fields fmi2SerializeFMUstate writes follow the format documented
in fmu_src/framework/fmu_state.h (parsed here with `struct`, tests/fmu_state_support.py), and every
invalid byte string is refused with fmi2Error and a logged message, leaving both the instance and an
existing FMUstate untouched; a separate process repeats the refusals with each byte string right
before and right after an inaccessible (PROT_NONE) page, so that a read past either end is a
segmentation fault, not a silent read of neighbouring memory. The runs and restores:
tests/test_fmu_state.py."""

from __future__ import annotations

import ctypes
import json
import mmap
import struct
import zlib
from ctypes import POINTER, byref, c_char, c_size_t, c_void_p, create_string_buffer
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.fmi2 import fmi2FMUstate

from conftest import CONTROLLER_FMU, LogCapture, instantiate
from fmu_state_support import (bool_vrs, controller_at, crafted, deserialize, encode_state, errors, FMI2_ERROR,
                               FMI2_OK, init_cartpole, init_controller, MAGIC, parse_state, real_vrs, restore,
                               run_child, same_bits, serialize, snapshot, status_of, with_fresh_crc)
from fmu_state_support import make_controller, target  # noqa: F401 (fixtures)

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
    child = run_child(__name__, "_guarded_refusals", {"targets": targets, "out": str(tmp_path / "out.json")}, tmp_path)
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
    child = run_child(__name__, "_guarded_overread", config, tmp_path)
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
